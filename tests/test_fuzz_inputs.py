"""Property-based tests: mutated profiles, CLI arguments and damaged logs never crash rtctl.

Hypothesis drives the mutators of :mod:`tests.fuzzing` (the same ones
``scripts/fuzz.py`` runs for longer) through the CLI in this process.  Each
input gives a documented exit code and at most one error line, never a
traceback; a mutant profile that validates also runs, and everything it
writes stays inside its channels' limits.  The ``rtctl campaign`` mutants run
inline (1 trial of 20 ms); the ``rtctl hil`` ones stop at the emulator's start
(stubbed: nothing starts).  Plus the issue's named cases, one by one.
"""

from __future__ import annotations

import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rtctl.log import fileformat
from tests import fuzzing

FAST = settings(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
                derandomize=True)


def _clean(outcome: fuzzing.Outcome, what: str) -> None:
    assert outcome.crash is None, f"{what}: {type(outcome.crash).__name__}: {outcome.crash}"
    assert outcome.clean, f"{what}: exit {outcome.code}, stderr {outcome.err!r}"


@settings(FAST, max_examples=40)
@given(rng=st.randoms(use_true_random=False))
def test_mutated_profiles_validate_cleanly_and_run_when_valid(tmp_path, rng):
    path = fuzzing.write_mutant(rng, tmp_path, 0)
    outcome = fuzzing.call(["validate", str(path)])
    _clean(outcome, f"validate {path.read_bytes()[:2000]!r}")
    if outcome.code == 0:
        run = fuzzing.call(["run", "--profile", str(path), "--fast", "--duration", "0.1", "--no-hmi"])
        _clean(run, "run --fast of a profile that validated")
        assert run.code in (0, 4), f"validate ok but run exit {run.code}: {run.err}"
        assert fuzzing.written_inside_limits(path)


@settings(FAST, max_examples=60)
@given(rng=st.randoms(use_true_random=False))
def test_bad_run_arguments_are_one_line_and_a_documented_exit(tmp_path, rng):
    argv = fuzzing.run_arguments(rng, tmp_path)
    _clean(fuzzing.call(argv), "rtctl " + " ".join(argv))


@settings(FAST, max_examples=25)
@given(rng=st.randoms(use_true_random=False))
def test_bad_campaign_arguments_are_one_line_and_a_documented_exit(tmp_path, rng):
    """``rtctl campaign`` mutants (inline, 1 trial of 20 ms): exit 0, 1 (a trial failed to run) or 2, never a traceback."""
    argv = fuzzing.campaign_arguments(rng, tmp_path)
    outcome = fuzzing.call(argv)
    _clean(outcome, "rtctl " + " ".join(argv))
    assert outcome.code in (0, 1, 2), f"rtctl {' '.join(argv)}: exit {outcome.code}"


@settings(FAST, max_examples=150)
@given(rng=st.randoms(use_true_random=False))
def test_bad_hil_arguments_are_one_line_and_exit_2_or_reach_the_start(tmp_path, rng):
    """``rtctl hil serve|test`` mutants, the start stubbed (nothing starts): refused in one line (exit 2; 3 for a
    port in use), or accepted."""
    argv = fuzzing.hil_arguments(rng, tmp_path)
    with fuzzing.hil_not_started() as started:
        outcome = fuzzing.call(argv)
    _clean(outcome, "rtctl " + " ".join(argv))
    assert (outcome.code, len(started)) in ((0, 1), (2, 0), (3, 0)), f"rtctl {' '.join(argv)}: exit {outcome.code}"


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    """A CSV and an .rlog of a short cp1h-cart run, as bytes."""
    directory = tmp_path_factory.mktemp("logs")
    sources = {}
    for fmt in ("csv", "rlog"):
        path = directory / f"source.{fmt}"
        assert fuzzing.call(["run", "--profile", "cp1h-cart", "--fast", "--duration", "0.3", "--log", str(path)]).code == 0
        sources[fmt] = path.read_bytes()
    return sources


@settings(FAST, max_examples=150)
@given(rng=st.randoms(use_true_random=False), fmt=st.sampled_from(["csv", "rlog"]))
def test_damaged_logs_are_reported_or_refused_in_one_line(tmp_path, logs, rng, fmt):
    path = tmp_path / f"damaged.{fmt}"
    path.write_bytes(fuzzing.mutate_log(rng, logs[fmt], fmt))
    _clean(fuzzing.call(["report", str(path), "--no-plots"]), f"report of {path.read_bytes()[:300]!r}")


@pytest.mark.parametrize("cut", range(1, 8))
def test_an_rlog_cut_at_any_byte_offset_is_read_up_to_its_last_record(tmp_path, logs, cut):
    path = tmp_path / "cut.rlog"
    path.write_bytes(logs["rlog"][:-cut])
    outcome = fuzzing.call(["report", str(path), "--no-plots"])
    _clean(outcome, "cut rlog")
    whole = tmp_path / "whole.rlog"
    whole.write_bytes(logs["rlog"])
    record = 8 * len(fileformat.read(str(whole))[1]["columns"])
    assert outcome.code == 0 and f"partial last record ({record - cut} of {record} bytes) dropped" in outcome.out


def test_garbage_csv_rows_are_counted_and_an_end_marker_that_disagrees_is_flagged(tmp_path, logs):
    lines = logs["csv"].split(b"\n")
    lines[5:5] = [b"garbage", b"1,2,3"]
    end = next(i for i, line in enumerate(lines) if line.startswith(b"# end "))
    lines[end] = b'# end {"complete": true, "rows": 99999, "dropped": 0, "state": "stopped", "reason": "duration reached"}'
    path = tmp_path / "bad.csv"
    path.write_bytes(b"\n".join(lines))
    outcome = fuzzing.call(["report", str(path), "--no-plots"])
    assert outcome.code == 0
    assert "log damaged: 2 malformed rows dropped (first at line 6)" in outcome.out
    assert "log damaged: the end marker says 99999 rows, 31 read" in outcome.out


@pytest.mark.parametrize("content, message", [
    (None, "cannot read log: No such file or directory"),
    ("dir", "cannot read log: Is a directory"),
    (b"", "expected an rtctl CSV log"),
    (b"# rtctl-log {not json\n", "not valid JSON"),
    (b"# rtctl-log {\"period\": 0.01}\n", "names no columns"),
    ("\u00e9t\u00e9".encode("utf-16"), "expected an rtctl CSV log"),
])
def test_files_that_are_not_logs_are_one_line_and_exit_2(tmp_path, content, message):
    path = tmp_path / "x.csv"
    if content == "dir":
        path.mkdir()
    elif content is not None:
        path.write_bytes(content)
    outcome = fuzzing.call(["report", str(path)])
    assert outcome.code == 2 and message in outcome.err and outcome.err.count("\n") == 1


@pytest.mark.parametrize("text, message", [
    ("\u00e9".encode("utf-16"), "found UTF-16"),
    (b"name: caf\xe9\n", "found byte 0xe9"),
    (b"\x00\x01\x02binary", "found a binary file"),
    (b"name: !foo bar\n", "tag '!foo'"),
    (b"name: " + b"[" * 5000 + b"\n", "levels of nesting"),
    (b"a: &a [x, x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
     b"c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
     b"e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\nf: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e, *e]\n",
     "YAML values"),
])
def test_unreadable_profiles_are_one_line(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_bytes(text)
    outcome = fuzzing.call(["validate", str(path)])
    assert outcome.code == 2 and message in outcome.err and outcome.err.count("\n") == 1, outcome.err


def test_yaml_merge_keys_work(tmp_path, minimal_text):
    from rtctl.profile.loader import load_profile

    path = tmp_path / "merge.yaml"
    path.write_text(minimal_text.replace(
        "plant:\n", "plant:\n  disturbances:\n    - &kick {kind: step, target: voltage, start: 1 s, amplitude: 1 V}\n"
        "    - {<<: *kick, start: 2 s}\n", 1))
    first, second = load_profile(str(path)).plant.disturbances
    assert (first.start, second.start) == (1.0, 2.0) and second.amplitude == first.amplitude == 1.0


@pytest.mark.parametrize("mutation, message", [
    (("scan", "period", ".nan"), "scan.period: expected a finite number"),
    (("scan", "period", "1e400"), "scan.period: expected a finite number, found '1e400'"),
    (("scan", "watchdog", "hard_limit", ".nan"), "hard_limit: expected a finite number"),
    (("plant", "max_step", ".inf"), "max_step: expected a finite number"),
    (("plant", "params", "cart_mass", ".nan"), "cart_mass: expected a finite number"),
    (("controllers", "lqr-reference", "params", "fall_angle", ".nan"), "fall_angle: expected a finite number"),
    (("controllers", "lqr-reference", "params", "R", "-1"), "R: expected a value > 0"),
    (("io", "fault", "reconnect_min", "10 s"), "reconnect_max: expected a value >= reconnect_min"),
    (("io", "outputs", 0, "safe", "1000000"), "safe: expected a value inside the channel's limits"),
    (("io", "outputs", 0, "safe", "-.inf"), "safe: expected a finite number"),
    (("io", "outputs", 0, "limits", "[100000, 0]"), "limits: expected limits in order"),
    (("io", "inputs", 1, "scaling", "raw", "[5, 5]"), "scaling.raw: expected a range of two different values"),
    (("io", "inputs", "[]"), "io.inputs: expected at least one channel"),
    (("io", "outputs", "[]"), "io.outputs: expected at least one channel"),
    (("io", "fault", "fault_cycles", "99999999999"), "fault_cycles: expected a value <= 2.14748e+09"),
])
def test_the_issues_invalid_profiles_are_refused(tmp_path, mutation, message):
    import yaml

    data = fuzzing.profile_data("cp1h-cart")
    *path, value = mutation
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = yaml.safe_load(value)
    file = tmp_path / "p.yaml"
    file.write_text(yaml.safe_dump(data))
    outcome = fuzzing.call(["validate", str(file)])
    assert outcome.code == 2 and message in outcome.err and outcome.err.count("\n") == 1, outcome.err


def test_a_failing_design_is_one_line_naming_the_controller_and_weights(tmp_path):
    import yaml

    data = fuzzing.profile_data("quanser-rip")
    data["controllers"]["stand-in"]["params"]["Q"] = [-1.0, -1.0, -1.0, -1.0]
    file = tmp_path / "p.yaml"
    file.write_text(yaml.safe_dump(data))
    outcome = fuzzing.call(["validate", str(file)])
    assert outcome.code == 2 and outcome.err.count("\n") == 1, outcome.err
    assert "controllers.stand-in (state-feedback): design failed" in outcome.err
    assert "Q = diag[-1, -1, -1, -1]" in outcome.err and "not positive semidefinite" in outcome.err


def test_validate_runs_the_checks_run_runs(tmp_path):
    """A register naming a parameter the program lacks is refused by validate, not first by run."""
    import yaml

    data = fuzzing.profile_data("cp1h-cart")
    data["hmi"] = {"port": 0, "registers": [{"address": 0, "name": "x", "source": "param:no_such_parameter"}]}
    file = tmp_path / "p.yaml"
    file.write_text(yaml.safe_dump(data))
    outcome = fuzzing.call(["validate", str(file)])
    assert outcome.code == 2 and "no_such_parameter" not in outcome.out and "online parameters" in outcome.err


@pytest.mark.parametrize("flag, value, message", [
    ("--duration", "1e400", "a finite number"),
    ("--io", "serial:///dev/null?baud=0", "io.links.serial is required"),
    ("--io", "modbus-tcp://[::1", "malformed"),
    ("--io", "modbus-tcp://", "expected a host or a device"),
    ("--io", "modbus-tcp://127.0.0.1:0", "port must be 1-65535"),
    ("--io", "modbus-tcp://127.0.0.1:99999", "port must be 1-65535"),
    ("--io", "modbus-rtu:///dev/null?baud=0", "?baud=0: expected a value >= 300"),
    ("--log", "{missing}/dir/x.csv", "no such directory"),
    ("--stats-json", "{missing}/x.json", "no such directory"),
])
def test_the_issues_bad_flags_are_one_line_and_exit_2_before_anything_starts(flag, value, message, tmp_path):
    value = value.format(missing=tmp_path / "missing")  # a folder that is not there (not one at / that may be)
    outcome = fuzzing.call(["run", "--profile", "cp1h-cart", "--duration", "1", flag, value])
    assert outcome.code == 2 and message in outcome.err and outcome.err.count("\n") == 1, outcome.err
    assert outcome.out == ""  # not even the start line


def test_the_fuzz_script_counts(tmp_path):
    """The long run's script works end to end (a few of each kind)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("fuzz", fuzzing.REPO / "scripts" / "fuzz.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    tmp = tmp_path
    profiles, runs = module.fuzz_profiles(random.Random(3), 5, tmp)
    assert profiles.tried == 5 and profiles.crashes == 0 and profiles.unsafe == 0
    assert "tracebacks 0" in profiles.line()


# -- plugin references --------------------------------------------------------------------------

#: a reference string: the generator of tests.fuzzing (names, module:attr, ./file.py:attr, separators,
#: unicode and control characters, huge), or any text at all
REFERENCES = st.one_of(st.builds(fuzzing.reference, st.randoms(use_true_random=False)), st.text(max_size=300),
                       st.text(alphabet="./\\:_aZé~ \x00\n", max_size=40))
#: where each kind's reference sits in the tank profile
REFERENCE_KEYS = {"plant": ("plant", "model"), "program": ("controllers", "pi", "kind"),
                  "transport": ("io", "backend")}


@pytest.fixture(scope="module")
def tank_folder(tmp_path_factory):
    from tests.user_code.package import write_folder

    return write_folder(tmp_path_factory.mktemp("fuzz-tank") / "tank").parent


@settings(FAST, max_examples=300)
@given(reference=REFERENCES, kind=st.sampled_from(sorted(REFERENCE_KEYS)))
def test_any_reference_resolves_or_is_one_plugin_error_line(tank_folder, reference, kind):
    from rtctl import plugins
    from rtctl.errors import ConfigError

    origin = tank_folder / "tank.yaml"
    for lookup in (plugins.find, plugins.resolve, plugins.params_type):
        try:
            lookup(kind, reference, origin)
        except ConfigError as exc:
            text = str(exc)
            assert text and "\n" not in text and len(text) < 2000, f"{lookup.__name__}({kind}, {reference!r}): {text!r}"


@settings(FAST, max_examples=60)
@given(reference=REFERENCES, kind=st.sampled_from(sorted(REFERENCE_KEYS)))
def test_a_profile_naming_any_reference_validates_or_is_one_line_and_exit_2(tank_folder, reference, kind):
    import yaml

    from tests.user_code.package import FILES, profile_text

    data = yaml.safe_load(profile_text(FILES))
    *parents, key = REFERENCE_KEYS[kind]
    node = data
    for part in parents:
        node = node[part]
    node[key] = reference
    path = tank_folder / f"fuzz-{kind}.yaml"
    path.write_text(yaml.safe_dump(data, allow_unicode=True))
    outcome = fuzzing.call(["validate", str(path)])
    _clean(outcome, f"validate with {'.'.join(REFERENCE_KEYS[kind])} = {reference!r}")
    assert outcome.code in (0, 2), outcome.err
    assert outcome.code == 0 or len(outcome.err.splitlines()) == 1, outcome.err


# -- web dashboard requests -----------------------------------------------------------------------

#: a write's body: the mutators of tests.fuzzing, or any bytes at all
WEB_BODIES = st.one_of(st.builds(fuzzing.web_body, st.randoms(use_true_random=False)), st.binary(max_size=300))
#: a URL query: the mutators of tests.fuzzing, or any text (percent-encoded but for = & %)
WEB_QUERIES = st.one_of(st.builds(fuzzing.web_query, st.randoms(use_true_random=False)), st.text(max_size=60))


@pytest.fixture(scope="module")
def dashboard(tmp_path_factory):
    from tests.web import live

    stderr = tmp_path_factory.mktemp("web-fuzz") / "web.err"
    with live.serving(stderr) as (run, dashboard, page):
        yield run, page, lambda: live.tracebacks(stderr)


def _answered(response, what: str) -> None:
    """Never a 500 (503 is the documented busy answer), a refusal in JSON with its reason, no traceback."""
    status = response.status_code
    assert status < 500 or status == 503, f"{what}: {status} {response.text[:300]}"
    if response.status_code >= 400:
        refusal = response.json()
        assert refusal["status"] == response.status_code and refusal["refused"], f"{what}: {refusal}"


@settings(FAST, max_examples=150)
@given(body=WEB_BODIES, path=st.sampled_from(["/api/params", "/api/ack"]))
def test_any_write_body_is_answered_or_refused_with_a_reason_never_500(dashboard, body, path):
    run, page, tracebacks = dashboard
    _answered(page.http.post(path, content=body, headers=page.headers), f"POST {path} {body[:200]!r}")
    assert run.executor.state.value == "active" and not tracebacks()


@settings(FAST, max_examples=150)
@given(query=WEB_QUERIES, path=st.sampled_from(fuzzing.WEB_PATHS))
def test_any_url_query_is_answered_or_refused_with_a_reason_never_500(dashboard, query, path):
    from urllib.parse import quote

    run, page, tracebacks = dashboard
    url = f"{path}?{quote(query, safe='=&;%')}"
    if path in ("/api/params", "/api/ack"):
        response = page.http.post(url, json={"values": {"gain": 2.0}} if path == "/api/params" else {"id": 1},
                                  headers=page.headers)
    else:
        response = page.http.get(url, timeout=5)
    _answered(response, f"{path} ?{query!r}")
    assert run.executor.state.value == "active" and not tracebacks()

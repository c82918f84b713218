"""rtctl doctor: each check against fake /sys and /proc trees, the verdict, and the command on this machine."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from rtctl.scan import doctor_checks as checks
from rtctl.scan.clock import SimulatedClock
from rtctl.scan.latency_test import LatencyResult, measure_latency, verdict

REPO = Path(__file__).resolve().parents[2]

LIMITS = """Limit                     Soft Limit           Hard Limit           Units
Max cpu time              unlimited            unlimited            seconds
Max locked memory         {memlock}              {memlock}              bytes
Max realtime priority     {rtprio}                    {rtprio}                    
Max realtime timeout      unlimited            unlimited            us
"""


def make_root(tmp_path: Path, files: dict[str, str]) -> Path:
    for relative, text in files.items():
        path = tmp_path / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text + "\n")
    return tmp_path


def status(capeff: int) -> str:
    return f"Name:\tpython\nCapInh:\t0000000000000000\nCapEff:\t{capeff:016x}\n"


# ---------------------------------------------------------------- kernel

def test_kernel_realtime_flag(tmp_path):
    root = make_root(tmp_path, {"sys/kernel/realtime": "1", "proc/sys/kernel/version": "#1 SMP PREEMPT",
                                "proc/sys/kernel/osrelease": "6.6.31-rt31-v8+"})
    result = checks.kernel(root)
    assert (result.status, result.figure) == ("ok", "6.6.31-rt31-v8+ PREEMPT_RT")


def test_kernel_realtime_from_version_string(tmp_path):
    root = make_root(tmp_path, {"proc/sys/kernel/version": "#1 SMP PREEMPT_RT Debian 6.1.90-1",
                                "proc/sys/kernel/osrelease": "6.1.0-21-rt-arm64"})
    assert checks.kernel(root).status == "ok"


@pytest.mark.parametrize("version, model", [
    ("#1 SMP PREEMPT Debian 1:6.6.31-1+rpt1", "PREEMPT (low-latency desktop)"),
    ("#1 SMP PREEMPT_DYNAMIC Debian 6.1.90-1", "PREEMPT_DYNAMIC"),
    ("#1 SMP Debian 6.1.90-1", "no forced preemption"),
])
def test_kernel_without_preempt_rt_warns_and_names_the_model(tmp_path, version, model):
    root = make_root(tmp_path, {"proc/sys/kernel/version": version, "proc/sys/kernel/osrelease": "6.6.31"})
    result = checks.kernel(root)
    assert result.status == "warn"
    assert model in result.figure and "not PREEMPT_RT" in result.figure
    assert "PREEMPT_RT kernel" in result.advice


def test_kernel_unreadable_is_skipped(tmp_path):
    assert checks.kernel(tmp_path).status == "skip"


# ---------------------------------------------------------------- limits

def test_rtprio_limit_below_the_priority_warns(tmp_path):
    root = make_root(tmp_path, {"proc/self/limits": LIMITS.format(memlock=65536, rtprio=0),
                                "proc/self/status": status(0)})
    result = checks.rtprio_limit(root, priority=80)
    assert result.status == "warn"
    assert result.figure == "soft limit 0 < priority 80"
    assert "LimitRTPRIO=80" in result.advice


def test_rtprio_limit_enough_or_capability(tmp_path):
    root = make_root(tmp_path, {"proc/self/limits": LIMITS.format(memlock=65536, rtprio=99),
                                "proc/self/status": status(0)})
    assert checks.rtprio_limit(root, priority=80).status == "ok"
    root = make_root(tmp_path, {"proc/self/limits": LIMITS.format(memlock=65536, rtprio=0),
                                "proc/self/status": status(1 << checks.CAP_SYS_NICE)})
    result = checks.rtprio_limit(root, priority=80)
    assert (result.status, result.figure) == ("ok", "soft limit 0, CAP_SYS_NICE held")


def test_memlock_limit(tmp_path):
    root = make_root(tmp_path, {"proc/self/limits": LIMITS.format(memlock=8388608, rtprio=0),
                                "proc/self/status": status(0)})
    result = checks.memlock_limit(root)
    assert (result.status, result.figure) == ("warn", "soft limit 8 MiB")
    assert "LimitMEMLOCK=infinity" in result.advice
    root = make_root(tmp_path, {"proc/self/limits": LIMITS.format(memlock="unlimited", rtprio=0)})
    assert checks.memlock_limit(root).status == "ok"
    assert checks.memlock_limit(tmp_path / "absent").status == "skip"


# ---------------------------------------------------------------- CPUs

def governors(tmp_path: Path, *names: str) -> Path:
    return make_root(tmp_path, {f"sys/devices/system/cpu/cpu{i}/cpufreq/scaling_governor": name
                                for i, name in enumerate(names)})


def test_governor_performance_everywhere_is_ok(tmp_path):
    result = checks.cpu_governor(governors(tmp_path, "performance", "performance", "performance", "performance"))
    assert (result.status, result.figure) == ("ok", "cpu 0-3: performance")


def test_governor_powersave_warns_and_lists_cpus(tmp_path):
    result = checks.cpu_governor(governors(tmp_path, "ondemand", "ondemand", "powersave", "performance"))
    assert result.status == "warn"
    assert result.figure == "cpu 0-1: ondemand; cpu 3: performance; cpu 2: powersave"
    assert "scaling_governor" in result.advice


def test_governor_absent_is_skipped(tmp_path):
    assert checks.cpu_governor(tmp_path).status == "skip"


@pytest.mark.parametrize("text, cpus", [("", set()), ("3", {3}), ("1,3-5", {1, 3, 4, 5}), ("0-7:2/4", {0, 2, 4, 6})])
def test_cpu_lists(text, cpus):
    assert checks.parse_cpu_list(text) == cpus


def test_format_cpu_list():
    assert checks.format_cpu_list({5, 1, 2, 3, 7}) == "1-3,5,7"
    assert checks.format_cpu_list([]) == ""


def test_isolated_cpu_that_the_profile_pins_is_ok(tmp_path):
    root = make_root(tmp_path, {"sys/devices/system/cpu/isolated": "3", "sys/devices/system/cpu/nohz_full": "3",
                                "sys/devices/system/cpu/present": "0-3"})
    result = checks.isolated_cpus(root, cpu=3)
    assert result.status == "ok"
    assert result.figure == "isolated: 3; nohz_full: 3; present: 0-3; scan CPU 3 isolated"


def test_isolated_cpu_not_used_by_the_profile_warns(tmp_path):
    root = make_root(tmp_path, {"sys/devices/system/cpu/isolated": "2-3", "sys/devices/system/cpu/present": "0-3"})
    assert "not isolated" in checks.isolated_cpus(root, cpu=1).figure
    unpinned = checks.isolated_cpus(root, cpu=None)
    assert unpinned.status == "warn" and "scan.realtime.cpu" in unpinned.advice


def test_no_isolated_cpu_warns_with_the_boot_options(tmp_path):
    root = make_root(tmp_path, {"sys/devices/system/cpu/isolated": "", "sys/devices/system/cpu/present": "0-3",
                                "proc/cmdline": "console=serial0 root=/dev/mmcblk0p2"})
    result = checks.isolated_cpus(root)
    assert result.status == "warn"
    assert result.figure == "isolated: none; nohz_full: none; present: 0-3"
    assert "isolcpus=3 nohz_full=3 rcu_nocbs=3" in result.advice


def test_isolcpus_from_the_command_line_with_flags(tmp_path):
    root = make_root(tmp_path, {"sys/devices/system/cpu/present": "0-3",
                                "proc/cmdline": "quiet isolcpus=nohz,domain,2-3 nohz_full=2-3 -- isolcpus=0"})
    result = checks.isolated_cpus(root, cpu=3)
    assert result.status == "ok"
    assert result.figure.startswith("isolated: 2-3; nohz_full: 2-3")


def test_timer_slack_against_the_spin_and_the_period(tmp_path):
    root = make_root(tmp_path, {"proc/self/timerslack_ns": "50000"})
    absorbed = checks.timer_slack(root, period=1e-3, spin=2e-4, settable=True)
    assert absorbed.status == "ok"
    assert absorbed.figure == "50 µs against a 200 µs spin (5.00% of the period); PR_SET_TIMERSLACK to 1 ns works"
    assert checks.timer_slack(root, period=0.01, spin=0.0, settable=False).status == "ok"  # 0.5 % of 10 ms
    late = checks.timer_slack(root, period=1e-3, spin=2e-5, settable=False)
    assert late.status == "warn" and "raise scan.realtime.spin above 50 µs" in late.advice
    assert checks.timer_slack(tmp_path / "absent", period=1e-3, settable=True).status == "skip"


# ---------------------------------------------------------------- devices

LINKS = {
    "modbus-rtu": {"port": "/dev/ttyUSB0", "baudrate": 115200, "registers": {"position": 0}},
    "can": {"interface": "socketcan", "channel": "can0", "bitrate": 1000000},
    "serial": {"port": "/dev/ttyAMA0"},
    "socketcand": {"interface": "socketcand", "host": "127.0.0.1", "channel": "can1"},
}


def test_named_devices_from_links_and_urls():
    named = checks.named_devices(LINKS, backend="modbus-rtu")
    assert named == [("serial", "/dev/ttyUSB0", True), ("can", "can0", False), ("serial", "/dev/ttyAMA0", False)]
    named = checks.named_devices(LINKS, backend="modbus-rtu", urls=["can://can0?bitrate=500000"])
    assert ("can", "can0", True) in named and ("serial", "/dev/ttyUSB0", False) in named
    assert checks.named_devices(None, backend="serial:///dev/ttyS1?baud=115200") == [("serial", "/dev/ttyS1", True)]
    assert checks.named_devices({}, backend="sim") == []


def test_missing_device_of_the_active_link_fails(tmp_path):
    results = {r.name: r for r in checks.devices(LINKS, "modbus-rtu", root=tmp_path)}
    assert results["device /dev/ttyUSB0"].status == "fail"
    assert results["device /dev/ttyUSB0"].figure == "not present"
    assert results["device /dev/ttyAMA0"].status == "warn"  # configured, not in use
    assert results["CAN can0"].status == "warn"


def test_present_devices(tmp_path):
    root = make_root(tmp_path, {"dev/ttyUSB0": "", "sys/class/net/can0/type": "280",
                                "sys/class/net/can0/operstate": "up"})
    results = {r.name: r for r in checks.devices(LINKS, "modbus-rtu", urls=["can://can0", "serial:///dev/ttyUSB0"],
                                                root=root)}
    assert results["CAN can0"].status == "ok"
    if os.geteuid() == 0 or os.access(root / "dev/ttyUSB0", os.R_OK | os.W_OK):
        assert results["device /dev/ttyUSB0"].status == "ok"


def test_unreadable_serial_device_names_the_group(tmp_path):
    if os.geteuid() == 0:
        pytest.skip("root may open any file; the permission path needs a non-root user")
    root = make_root(tmp_path, {"dev/ttyUSB0": ""})
    (root / "dev/ttyUSB0").chmod(0)
    result = checks.serial_device("/dev/ttyUSB0", used=True, root=root)
    assert result.status == "fail" and "usermod -aG" in result.advice


def test_can_interface_down_or_not_can(tmp_path):
    root = make_root(tmp_path, {"sys/class/net/can0/type": "280", "sys/class/net/can0/operstate": "down",
                                "sys/class/net/eth0/type": "1"})
    down = checks.can_interface("can0", root=root)
    assert down.status == "fail" and "ip link set can0 up type can" in down.advice
    assert "not CAN" in checks.can_interface("eth0", root=root).figure


def test_sim_backend_names_no_device(tmp_path):
    [result] = checks.devices({"sim": {}}, "sim", root=tmp_path)
    assert (result.name, result.status) == ("devices", "skip")


# ---------------------------------------------------------------- virtualisation

def test_virtualisation(tmp_path):
    assert checks.virtualisation(tmp_path).status == "ok"
    root = make_root(tmp_path, {"proc/cpuinfo": "processor\t: 0\nflags\t\t: fpu vme hypervisor lahf_lm\n"})
    flagged = checks.virtualisation(root)
    assert flagged.status == "warn" and "cpuinfo flag" in flagged.figure
    assert checks.virtualisation(root, vm="kvm", container="docker").figure == "virtual machine: kvm; in a container (docker)"
    assert checks.virtualisation(tmp_path / "absent", vm="none", container="docker").figure == "bare metal; in a container (docker)"
    xen = make_root(tmp_path / "xen", {"sys/hypervisor/type": "xen"})
    assert checks.virtualisation(xen).figure == "virtual machine: xen"


# ---------------------------------------------------------------- permissions on this machine

def test_permission_probes_leave_the_process_as_it_was():
    policy = os.sched_getscheduler(0)
    for result in (checks.sched_fifo(10), checks.memory_lock()):
        assert result.status in ("ok", "warn", "skip")
        assert result.figure
    assert os.sched_getscheduler(0) == policy
    vmlck = [line for line in Path("/proc/self/status").read_text().splitlines() if line.startswith("VmLck:")]
    assert vmlck == ["VmLck:\t       0 kB"]


# ---------------------------------------------------------------- latency test and verdict



def measured(period: float, p999_us: float, max_us: float | None = None, cycles: int = 5000,
             host: int = 0, own: int = 0, fault: str | None = None) -> LatencyResult:
    worst = p999_us if max_us is None else max_us
    latency = {"count": cycles, "min": 0.0, "median": 1.0, "p99": p999_us / 2, "p99.9": p999_us, "max": worst,
               "mean": 2.0}
    return LatencyResult(period=period, duration=cycles * period, cycles=cycles, latency=latency, cycle=latency,
                         overruns_host=host, overruns_runtime=own, missed_slots=host + own, fault=fault)


@pytest.mark.parametrize("p999_us, grade, status", [
    (15.0, "fine", "ok"), (20.0, "fine", "ok"), (35.0, "usable", "ok"), (50.0, "usable", "ok"),
    (200.0, "marginal", "warn"), (500.0, "marginal", "warn"), (501.0, "unusable", "fail"),
])
def test_verdict_grades_follow_linuxcnc_at_1_ms(p999_us, grade, status):
    judged = verdict(measured(1e-3, p999_us))
    assert (judged.grade, judged.status) == (grade, status)
    assert judged.figures["thresholds_us"] == pytest.approx({"fine": 20.0, "usable": 50.0, "unusable": 500.0})
    assert f"p99.9 wake-up latency {p999_us:.0f} µs" in judged.text


def test_verdict_scales_with_the_period():
    assert verdict(measured(10e-3, 150.0)).grade == "fine"         # 1.5 % of 10 ms
    assert verdict(measured(100e-6, 15.0)).grade == "marginal"     # 15 % of 100 µs
    assert verdict(measured(10e-3, 150.0)).figures["thresholds_us"]["unusable"] == pytest.approx(5000.0)


def test_verdict_counts_the_work_against_the_margin():
    judged = verdict(measured(1e-3, 15.0), compute=650e-6, exchange=350e-6)
    assert judged.status == "fail"
    assert judged.figures["margin_us"] == pytest.approx(1000.0 - 1000.0 - 15.0)
    assert verdict(measured(1e-3, 15.0), compute=100e-6).status == "ok"


def test_verdict_overruns_and_watchdog():
    rare = verdict(measured(1e-3, 15.0, max_us=4000.0, host=2, cycles=5000))  # 0.04 %: still holds
    assert rare.status == "ok" and "2 host stalls, 0 the loop's own" in rare.text
    frequent = verdict(measured(1e-3, 15.0, max_us=4000.0, host=10, own=1, cycles=5000))
    assert frequent.status == "warn"
    faulted = verdict(measured(1e-3, 15.0, fault="watchdog: 3 consecutive overruns of the 1 ms period"))
    assert faulted.status == "fail" and "watchdog ended the test" in faulted.text
    assert verdict(measured(1e-3, 15.0, cycles=0)).status == "fail"


class ExactWallClock(SimulatedClock):
    """A wall clock as the executor sees it (its statistics are kept) that wakes exactly at each release."""

    simulated = False


def test_latency_test_runs_the_executor_on_an_injected_clock():
    result = measure_latency(1e-3, 0.25, realtime=None, clock=ExactWallClock())
    assert result.cycles == 250
    assert result.latency["max"] == 0.0  # the clock wakes exactly at each release
    assert (result.overruns_host, result.overruns_runtime, result.fault) == (0, 0, None)
    assert verdict(result).grade == "fine"


# ---------------------------------------------------------------- the command, on this machine

def doctor(*options: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "rtctl", "doctor", *options], capture_output=True, text=True,
                          timeout=60, cwd=REPO, env={**os.environ, "PYTHONPATH": str(REPO)})


def test_doctor_json_on_this_machine():
    done = doctor("--json", "--latency-seconds", "0.2")
    assert done.returncode in (0, 1, 2), done.stderr
    report = json.loads(done.stdout)
    assert report["exit_code"] == done.returncode
    assert report["period_s"] == 1e-3 and report["profile"] is None
    names = [c["name"] for c in report["checks"]]
    assert names[:9] == ["kernel", "SCHED_FIFO", "RLIMIT_RTPRIO", "mlockall", "RLIMIT_MEMLOCK", "CPU governor",
                         "isolated CPUs", "timer slack", "virtualisation"]
    assert all(set(c) == {"name", "status", "figure", "advice"} and c["status"] in ("ok", "warn", "fail", "skip")
               for c in report["checks"])
    latency = report["latency"]
    assert latency["cycles"] > 0
    assert set(latency["wake_up_us"]) == {"count", "min", "median", "p99", "p99.9", "max", "mean", "resolution"}
    assert {"overruns_host", "overruns_runtime", "missed_slots", "host_steal_ms"} <= set(latency)
    assert report["verdict"]["status"] in ("ok", "warn", "fail")
    assert report["verdict"]["grade"] in ("fine", "usable", "marginal", "unusable")
    worst = max({"ok": 0, "skip": 0, "warn": 1, "fail": 2}[s]
                for s in [c["status"] for c in report["checks"]] + [report["verdict"]["status"]])
    assert report["exit_code"] == worst


def test_doctor_text_without_the_latency_test_names_every_check():
    done = doctor("--latency-seconds", "0", "--io", "serial:///dev/rtctl-doctor-absent?baud=115200")
    assert done.returncode == 2  # the --io device is missing
    assert "fail  device /dev/rtctl-doctor-absent" in done.stdout
    for name in ("kernel", "SCHED_FIFO", "mlockall", "CPU governor", "isolated CPUs", "timer slack", "virtualisation"):
        assert f" {name} " in done.stdout
    assert "latency test" not in done.stdout and "verdict" not in done.stdout


def test_doctor_rejects_a_bad_duration():
    done = doctor("--latency-seconds", "soon")
    assert done.returncode == 2 and "a number of seconds" in done.stderr


@pytest.mark.parametrize("url, expected", [
    ("modbus-rtu:///dev/ttyUSB0?baud=115200", [("serial", "/dev/ttyUSB0", True)]),
    ("serial:///dev/ttyACM0?baud=115200", [("serial", "/dev/ttyACM0", True)]),
    ("can://socketcan/can0", [("can", "can0", True)]),
    ("can://socketcand/127.0.0.1:29536/can0", []),  # a CAN bus reached over TCP: no local interface
    ("can://virtual/bus0", []),
    ("modbus-tcp://127.0.0.1:5020", []),
])
def test_named_devices_of_the_field_link_urls(url, expected):
    assert checks.named_devices(None, backend="sim", urls=[url]) == expected


def test_verdict_names_the_hypervisors_steal_time():
    stolen = LatencyResult(**{**measured(1e-3, 15.0).__dict__, "host_steal_ms": 90.0})
    judged = verdict(stolen)
    assert judged.figures["host_steal_ms"] == 90.0
    assert "the hypervisor took 90 ms of CPU time" in judged.text
    assert "host_steal_ms" not in verdict(measured(1e-3, 15.0)).figures


def test_doctor_priority_and_cpu_override_the_realtime_set_up():
    done = doctor("--json", "--latency-seconds", "0", "--priority", "42", "--cpu", "0")
    report = json.loads(done.stdout)
    assert report["realtime"]["priority"] == 42 and report["realtime"]["cpu"] == 0
    fifo = next(c for c in report["checks"] if c["name"] == "SCHED_FIFO")
    assert fifo["figure"].startswith("priority 42 ")
    bad = doctor("--priority", "0")
    assert bad.returncode == 2 and "a SCHED_FIFO priority 1-99, got '0'" in bad.stderr

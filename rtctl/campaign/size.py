"""What a campaign will hold in memory, estimated before it starts, and the bound it must stay under.

The estimate counts what the engine really keeps:

* in this process, the rows: every row is kept for the summary as it comes
  back, and those already in the results are read when it resumes
  (``trials x columns`` cells, :data:`CELL_BYTES` each as an Arrow table and
  its Python rows), keyed by trial id (:data:`TRIAL_BYTES` per trial);
  the trials themselves are built one at a time and only a few are in flight;
* in each worker process on this machine (``--workers``; 1 inline or on a
  ``--scheduler`` cluster, whose workers are on other machines), one trial's
  recorded run: ``duration / scan.period`` cycles x its signals (time, inputs,
  outputs and what was applied, plant states, the program's trace, compute
  time), :data:`RECORD_BYTES` per value: the recorder's arrays, their copy in
  the result and the metrics' temporaries.

The bound is the spec's ``max_memory`` (``--max-memory``), by default
:data:`DEFAULT_FRACTION` of this machine's physical memory.  The figures were
measured on this VM (tracemalloc and ``ru_maxrss``), rounded up; see
docs/campaigns.md.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from rtctl.campaign.execute import columns_of
from rtctl.campaign.runner import design
from rtctl.campaign.spec import Campaign
from rtctl.campaign.trials import setup_of
from rtctl.errors import ConfigError
from rtctl.plant import build

#: bytes per result cell in this process: 8 in Arrow, 55-63 as a Python row (measured), rounded up
CELL_BYTES = 80
#: bytes per trial in this process beside its cells: its id in the finished set and in the summary's index
TRIAL_BYTES = 300
#: bytes per recorded value in a worker: 8 recorded, copied into the result, metrics (22-28 measured), rounded up
RECORD_BYTES = 32
#: the default bound: this fraction of the machine's physical memory
DEFAULT_FRACTION = 0.5


@dataclass(frozen=True)
class Estimate:
    """A campaign's memory, bytes: in this process (``rows``) and in its workers here (``records``)."""

    trials: int
    columns: int
    workers: int
    rows: float
    records: float

    @property
    def total(self) -> float:
        return self.rows + self.records


def machine_memory() -> float | None:
    """This machine's physical memory, bytes (None where the OS does not say)."""
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def signals_per_cycle(campaign: Campaign) -> int:
    """The most values one recorded cycle of the campaign's trials holds (over its controllers).

    Each controller's program is the trials' own design (:func:`rtctl.campaign.runner.design`, cached in this
    process), so worker processes forked after this inherit it instead of designing it again at their first trial.
    """
    profile = campaign.profile
    setup = setup_of(campaign)
    traces = []
    for controller in campaign.controllers:
        try:
            traces.append(len(design(setup, controller)[1].trace_names))
        except Exception:   # its trials fail at their design, before they record anything
            traces.append(0)
    states = len(build(profile).state_names)
    return 2 + len(profile.io.inputs) + 2 * len(profile.io.outputs) + states + max(traces)


def estimate(campaign: Campaign, trials: int, workers: int) -> Estimate:
    """The memory of ``trials`` result rows and of ``workers`` trials recording at once, bytes."""
    columns = len(columns_of(campaign))
    cycles = campaign.spec.duration / campaign.profile.scan.period + 1
    return Estimate(trials, columns, workers, rows=trials * (columns * CELL_BYTES + TRIAL_BYTES),
                    records=workers * cycles * signals_per_cycle(campaign) * RECORD_BYTES)


def check_memory(campaign: Campaign, trials: int, workers: int) -> Estimate:
    """The estimate of :func:`estimate`; ConfigError (one line) when it exceeds the bound."""
    spec = campaign.spec
    bound = spec.max_memory
    if bound is None:
        physical = machine_memory()
        bound = DEFAULT_FRACTION * physical if physical else None
    found = estimate(campaign, trials, workers)
    if bound is not None and found.total > bound:
        source = "max_memory, --max-memory" if spec.max_memory is not None else \
            f"{DEFAULT_FRACTION:.0%} of this machine's memory; set max_memory or --max-memory"
        raise ConfigError(f"{campaign.path}: expected a campaign of at most {_mib(bound)} ({source}), found an "
                          f"estimate of {_mib(found.total)}: {trials} rows of {found.columns} columns {_mib(found.rows)}, "
                          f"{workers} worker(s) recording {spec.duration:g} s each {_mib(found.records)}")
    return found


def _mib(value: float) -> str:
    return f"{value / 2 ** 20:.0f} MiB"

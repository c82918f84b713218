"""``rtctl sim --campaign SPEC.yaml --trial N``: one trial of a campaign again, in this process.

The spec's seeded stream gives trial N the same parameters and seed as in the
campaign, so the run is the one the results hold (bit-identical metrics); it
prints the parameters and metrics and can plot the run like ``rtctl sim
--plot``.
"""

from __future__ import annotations

import json
import math

from rtctl.campaign.metrics import succeeded, trial_metrics
from rtctl.campaign.runner import simulate_trial
from rtctl.campaign.spec import load_campaign
from rtctl.campaign.summary import format_value
from rtctl.campaign.trials import expand
from rtctl.errors import ConfigError


def rerun(spec: str, index: int, plot: str | None = None, json_path: str | None = None,
          trials: int | None = None) -> int:
    """Run trial ``index`` of ``spec``; exit code 0 when it met its goal (balanced, settled, completed), 1 when not."""
    campaign = load_campaign(spec)
    stream = expand(campaign, trials if trials is not None else max(campaign.spec.trials, 1))
    if not 0 <= index < len(stream):
        raise ConfigError(f"--trial {index}: {spec} has trials 0..{len(stream) - 1}")
    trial = stream[index]
    result = simulate_trial(trial)
    row = trial_metrics(result, trial.setup, trial.controller)
    print(f"{campaign.spec.name} trial {index} (id {trial.id}): {trial.controller} on {campaign.profile.name}, "
          f"{trial.setup.duration:g} s, seed {trial.seed}")
    for name, value in dict(trial.applied, **dict(trial.values)).items():
        print(f"  {name:<28} {format_value(name, value)}")
    for name, value in row.items():
        shown = format_value(name, value) if isinstance(value, float) else value
        print(f"  {name:<28} {shown}")
    if json_path:
        metrics = {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in row.items()}
        payload = {"id": trial.id, "controller": trial.controller, "seed": trial.seed,
                   "values": dict(trial.values), "applied": dict(trial.applied), "metrics": metrics}
        text = json.dumps(payload, indent=2, default=float)
        if json_path == "-":
            print(text)
        else:
            with open(json_path, "w", encoding="utf-8") as handle:
                handle.write(text)
    if plot:
        from rtctl.log.plots import plot_results

        plot_results({f"trial {index} {trial.controller}": result}, plot)
        print(f"plot written to {plot}")
    return 0 if succeeded({"status": "ok", **row}) else 1

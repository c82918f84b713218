"""Seed 000's figure of a campaign trial: the S / MS / US score of Table II and the angle amplitude behind it.

Filled for programs with a zoning ``region`` trace (both PLC flows); the
score is judged over the last :data:`WINDOW` s of the trial.
"""

from __future__ import annotations

import math
from typing import Any

#: s at the end of a trial the score judges (as the stability trials)
WINDOW = 3.0
COLUMNS = {"score": "str", "amplitude_deg": "float"}


def trial_metrics(result, setup, controller: str) -> dict[str, Any]:
    """``score`` (S, MS or US) and ``amplitude_deg`` (deg) of one trial, or nothing for a program without zoning."""
    if "region" not in result.trace:
        return {}
    from rtctl.machines.cp1h_cart.experiments import score

    grade, amplitude = score(result, WINDOW)
    return {"score": grade, "amplitude_deg": math.degrees(amplitude)}

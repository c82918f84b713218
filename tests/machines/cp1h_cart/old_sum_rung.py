"""cp1h-cart's plc-flow with the sum rung as it was before ``block_span`` (issue 25's push row).

Each PID(190) block's MV spanned the drive's ±2 m/s on its own (``block_span`` 1, the P words 129 and 1022 for
the same gains): a 3 rad/s push from upright pins both blocks near the rail, the rod falls and is caught
again.  Tests of the verdict's falls and catches use it, the one fall-and-catch run of that flow on record.
"""

from pathlib import Path

#: the plc-flow params that restore it (a profile override under controllers.plc-flow.params)
PARAMS = {"block_span": 1, "angle": {"proportional_gain": 7.746}, "cart": {"proportional_gain": 0.9787}}

#: the same as override YAML text
YAML = ("controllers:\n  plc-flow:\n    params:\n      block_span: 1\n"
        "      angle: {proportional_gain: 7.746}\n      cart: {proportional_gain: 0.9787}\n")


def profile_file(directory: Path) -> Path:
    """cp1h-cart's profile with the old sum rung, written to ``directory``: for a campaign spec's ``profile:``."""
    text = (Path(__file__).resolve().parents[3] / "firmware_profiles" / "cp1h-cart.yaml").read_text()
    for new, old in (("block_span: 2", "block_span: 1"), ("proportional_gain: 3.873", "proportional_gain: 7.746"),
                     ("proportional_gain: 0.48935", "proportional_gain: 0.9787")):
        assert text.count(new) == 1, new
        text = text.replace(new, old)
    path = directory / "cp1h-cart-old-sum-rung.yaml"
    path.write_text(text)
    return path

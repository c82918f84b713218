"""Trend samples for the pages as one binary block: float64 columns, base64 inside an update's JSON.

``{"rows": N, "f64": BASE64}`` holds N rows of (t, signal ...) as the
little-endian float64 bytes of its columns one after another: N values of t
(s of scan time), then N of each trend signal as displayed.  The page decodes
it into one ``Float64Array`` and takes each column as a view of it: no JS
object per sample.  Non-finite values stay NaN or ±inf (the JSON history of
``/api/history`` says null).
"""

from __future__ import annotations

import base64

import numpy as np


def frame(rows: np.ndarray) -> dict:
    """The block of ``rows`` (N x (1 + signals), t first) for an update's ``samples``."""
    columns = np.ascontiguousarray(np.asarray(rows, dtype="<f8").T)
    return {"rows": int(columns.shape[1]), "f64": base64.b64encode(columns.tobytes()).decode("ascii")}


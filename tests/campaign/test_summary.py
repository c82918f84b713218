"""The summary's median is numpy's, value for value, without numpy.ma (which numpy.median imports at its first call)."""

import math
import struct
import subprocess
import sys

import numpy as np
from hypothesis import example, given
from hypothesis import strategies as st

from rtctl.campaign.summary import median


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=40))
@example([-0.0])
@example([-0.0, -0.0])
@example([-1.0, -0.0, -0.0, 1.0])
def test_the_median_is_numpys(values):
    ours, theirs = median(values), float(np.median(values))
    assert (math.isnan(ours) and math.isnan(theirs)) or struct.pack("<d", ours) == struct.pack("<d", theirs)


def test_the_summary_imports_no_numpy_ma():
    code = "import sys; from rtctl.campaign.summary import median; median([1.0, 2.0]); print('numpy.ma' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split() \
        == ["False"]

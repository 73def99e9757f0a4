"""The design optimizers give the same bits whatever the process imported before them."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

SCRIPT = """
import numpy as np
from fault_tolerance.design import design_null_space
first = design_null_space(9, 3, 3, seed=0, starts=2).matrix  # scipy not imported yet
import scipy.optimize  # noqa: F401
again = design_null_space(9, 3, 3, seed=0, starts=2).matrix
print(np.array_equal(first, again), float(abs(first @ first.T - again @ again.T).max()))
"""


@pytest.mark.slow
def test_first_call_in_a_fresh_process_equals_a_later_one():
    # The first numerical design in a process used to run scipy's OpenBLAS multi-threaded
    # (its library was mapped after single_threaded_blas looked for it): other rounding,
    # and with more starts another null space (|P_N - P_N'| = 0.46 for n = 9, K = 3).
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    env["OPENBLAS_NUM_THREADS"] = "2"  # threads available, as on a user's machine
    # a subprocess: the point is a fresh interpreter (nothing imported before the design)
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                         text=True, timeout=120, check=True).stdout.split()
    assert out[0] == "True", f"the first design differs from the next by {out[1]}"

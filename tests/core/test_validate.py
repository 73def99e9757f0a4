"""core.validate: the shared argument checks."""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft


def test_check_whole_bounds_and_their_messages():
    """One whole-number check for every count: open, one-sided or closed bounds (the
    design's and the FTW's checks are this one now, with the messages they had)."""
    from fault_tolerance.core.validate import check_whole

    assert check_whole(np.int64(3), "k", 0, 3) == 3 and check_whole(-5, "k", None) == -5
    cases = [((7.0, "n", None), "n must be a whole number, got 7.0"),
             ((4, "max_failures", 0, 3), r"max_failures must be a whole number in \[0, 3\], "
                                         "got 4"),
             ((True, "k"), "k must be a whole number >= 0, got True"),
             ((9, "k", None, 8), "k must be a whole number <= 8, got 9")]
    for args, message in cases:
        with pytest.raises(ft.InputError, match=message):
            check_whole(*args)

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


def test_check_max_failures_is_the_one_k_rule_with_its_bounds_and_reasons():
    """Audit 39 U item 4: K = 2.0 is 2 everywhere; one wording for each bound, a reason
    where an entry point's range differs (ftw from 0, rank and design up to r)."""
    from fault_tolerance.core.validate import check_max_failures

    assert check_max_failures(2.0, 4) == 2 and type(check_max_failures(2.0, 4)) is int
    assert check_max_failures(np.int64(3), None) == 3  # no n yet: only the lower bound
    assert check_max_failures(0, 3, least=0) == 0
    cases = [((1.5, 4), "max_failures must be a whole number >= 1, got 1.5"),
             ((np.True_, 4), "max_failures must be a whole number >= 1, got np.True_"),
             (("2", None), "max_failures must be a whole number >= 1, got '2'"),
             ((0, 4), "max_failures must be >= 1, got 0"),
             ((5, 4), r"max_failures must be <= 4 \(cannot fail 5 of 4 joints\), got 5"),
             ((-1, 3), r"max_failures must be >= 0 \(0: none\), got -1", {"least": 0,
                                                                          "least_why": "0: none"}),
             ((3, 7), r"max_failures must be <= 1 \(r = 1\), got 3", {"most": 1,
                                                                      "most_why": "r = 1"})]
    for case in cases:
        args, message, kw = (*case, {}) if len(case) == 2 else case
        with pytest.raises(ft.InputError, match=f"^{message}$"):
            check_max_failures(*args, **kw)
    with pytest.raises(ft.DesignError, match="must be <= 4"):
        check_max_failures(5, 4, error=ft.DesignError)


def test_every_entry_point_takes_an_integral_float_k_and_words_k_above_n_alike():
    """Audit 39 U item 4: map, ftw and theory refused max_failures=1.0 that analyze,
    worst_case and search take, and map said 'must be <= n = 4' where the others say
    'must be <= 4 (cannot fail 5 of 4 joints)'."""
    from fault_tolerance.mapping.settings import MapSettings
    from fault_tolerance.ranking.settings import RankSettings
    from fault_tolerance.workspaces.tasks import check_failure_count

    assert MapSettings(samples=4, max_failures=2.0).max_failures == 2
    assert RankSettings(max_failures=2.0).max_failures == 2
    assert check_failure_count(1.0, 3) == 1 and check_failure_count(0, 3) == 0
    assert ft.theory(4, 2, max_failures=2.0).levels[-1].f == 2
    m = ft.load("planar4r", task="planar-position")
    with pytest.raises(ft.InputError,
                       match=r"^max_failures must be <= 4 \(cannot fail 5 of 4 joints\), got 5$"):
        ft.map(m, samples=4, max_failures=5)
    with pytest.raises(ft.InputError, match=r"^max_failures must be <= 3 \(cannot fail 4 of 3"):
        check_failure_count(4, 3)
    with pytest.raises(ft.InputError, match=r"^max_failures must be >= 0 \(0: no joint fails"):
        check_failure_count(-1, 3)
    with pytest.raises(ft.InputError, match="max_failures must be a whole number >= 1, got 1.5"):
        MapSettings(max_failures=1.5)

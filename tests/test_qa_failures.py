"""QA pass: --rho-min is checked against what rho can be, and says when it does nothing."""

from __future__ import annotations

import pytest

P = ("--failure-probability", "0.1,0.1,0.1,0.1,0.1,0.1,0.1")


@pytest.mark.parametrize("value", ["2", "1.5"])
def test_rho_min_above_one_is_an_error(run_cli, value):
    # Before: accepted; every "P(rho >= rho_min)" was silently 0.
    code, out, err = run_cli("analyze", "table2-7r", *P, "--rho-min", value)
    assert code == 2 and out == ""
    assert err.startswith("error: --rho-min must be a number in [0, 1]")


def test_rho_min_without_probabilities_warns(run_cli):
    code, out, err = run_cli("analyze", "table2-7r", "--rho-min", "0.3")
    assert code == 0
    assert "warning: --rho-min only changes the --failure-probability summaries" in err
    code, out, err = run_cli("analyze", "table2-7r", *P, "--rho-min", "0.3")
    assert code == 0 and "warning" not in err

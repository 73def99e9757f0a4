"""Claims of the paper that the analysis did not check: the printed realizations carry the
printed null spaces (Tables II and IV), and Section VI's mean index (27) for Theorem 5."""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.design.null_space import equal_norm_frame, half_circle
from tests.helpers import ROOT


def projector_of(name: str) -> np.ndarray:
    N = ft.null_space(ft.load(name).jacobian())
    return N @ N.T


@pytest.mark.parametrize(
    "table, equation, within",
    [
        ("table2-7r", "eq11-jacobian", 8.6e-4),  # the DH arm of Table II at q = 0, eq. (11)
        ("table4-8r", "eq26-jacobian", 3.6e-4),  # the DH arm of Table IV at q = 0, eq. (26)
        ("table1-gsp7", "eq11-jacobian", 4.3e-4),
        ("table3-gsp8", "eq26-jacobian", 3.8e-4),
    ],
)
def test_printed_realizations_have_the_printed_null_spaces(table, equation, within):
    # P_N = N N^T is basis- and frame-independent; the tables print three decimals, so the
    # projectors agree to the rounding, entry by entry.
    diff = np.abs(projector_of(table) - projector_of(equation)).max()
    assert diff < within
    assert diff > 1e-5  # rounded digits, not the same numbers


def test_a_wrong_digit_would_be_seen(tmp_path):
    # Table II with one value changed in its third decimal (alpha_3 1.712 -> 1.717) moves the
    # null space beyond the tolerance: the check can fail.
    text = (ROOT / "fault_tolerance" / "robot" / "data" / "table2-7r.csv").read_text()
    assert "1.712,1.319" in text
    bad = tmp_path / "bad7r.csv"
    bad.write_text(text.replace("1.712,1.319", "1.717,1.319"))
    N = ft.null_space(ft.load(str(bad)).jacobian())
    assert np.abs(N @ N.T - projector_of("eq11-jacobian")).max() > 8.6e-4


def test_eq26_null_space_is_eq25():
    N25 = half_circle(8)
    assert np.abs(projector_of("eq26-jacobian") - N25 @ N25.T).max() < 1e-3


def mean_pair_index(N: np.ndarray) -> float:
    return float(ft.rho_from_null_space(N, 2).mean())


@pytest.mark.parametrize("n", [4, 5, 6, 7, 8, 9])
def test_theorem5_rows_are_also_optimal_for_the_mean_index(n):
    # Section VI: with r = 2 the half circle (eq. 24) also maximizes the mean index (27) of two
    # failures among the null spaces optimal for one failure (equal row norms).
    from scipy.optimize import minimize  # here, not at collection (0.4 s of imports)

    best = mean_pair_index(half_circle(n))
    rng = np.random.default_rng(n)
    frames = equal_norm_frame(rng.standard_normal((100, n, 2)))  # 100 frames, one pass
    sampled = float(ft.rho_from_null_space(frames, 2).mean(axis=1).max())
    assert sampled <= best + 1e-12

    def negative_mean(phi):
        iu = np.triu_indices(n, 1)
        return -(2 / n) * np.abs(np.sin(phi[:, None] - phi[None, :])[iu]).mean()

    cons = [{"type": "eq", "fun": lambda p: np.array([np.cos(2 * p).sum(), np.sin(2 * p).sum()])}]
    local = []
    for _ in range(12):
        res = minimize(negative_mean, rng.uniform(0, np.pi, n), constraints=cons,
                       method="SLSQP")
        if res.success:
            local.append(-res.fun)
    assert local and max(local) <= best + 1e-9
    assert max(local) == pytest.approx(best, abs=1e-6)  # the optimizer finds it too
    # and the level-1 mean equals the bound (9) exactly for equal row norms
    assert ft.rho_from_null_space(half_circle(n), 1).mean() == pytest.approx(ft.bound(n, 2, 1))


def test_a_good_mean_does_not_imply_a_good_worst_case():
    # Section VI: eq. (12) has a mean pair index of 1/7 but a worst case of 0.
    rep = ft.analyze(ft.load("fig4-gsp8").jacobian(), max_failures=2)
    assert rep.levels[1].mean == pytest.approx(1 / 7, abs=1e-12)
    assert rep.levels[1].worst < 1e-12


@pytest.mark.parametrize(
    "name, lo, hi, pair, speed",
    [
        ("table2-7r", 0.3775, 0.3784, None, 0.8501),
        ("eq11-jacobian", 0.3772, 0.3786, None, 0.8500),
        ("table1-gsp7", 0.3777, 0.3783, None, 0.8502),
        ("table4-8r", 0.4997, 0.5004, 0.0955, 0.6760),
        ("eq26-jacobian", 0.4997, 0.5003, 0.0955, 0.6761),
        ("table3-gsp8", 0.4996, 0.5005, 0.0952, 0.6758),
    ],
)
def test_the_value_ranges_quoted_in_docs_analyze(name, lo, hi, pair, speed):
    # docs/analyze.md, "The paper, reproduced": the ranges and speeds of the printed designs.
    mech = ft.load(name)
    rep = ft.analyze(mech.jacobian(), max_failures=2 if mech.n == 8 else 1)
    rho = rep.levels[0].rho
    assert lo <= rho.min() < lo + 1e-4 and hi - 1e-4 < rho.max() <= hi
    top = rep.levels[-1]
    if pair is not None:
        assert top.worst == pytest.approx(pair, abs=5e-5)
    assert top.mean_speed_ratio == pytest.approx(speed, abs=5e-5)

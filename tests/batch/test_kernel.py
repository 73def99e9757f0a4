"""The batch kernel ft.worst_case against the column-deletion oracle."""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.batch import kernel as batch_kernel
from fault_tolerance.batch import sigma_min as smallest_singular
from fault_tolerance.batch.factor import factor
from fault_tolerance.batch.reference import deletion_rho, worst_case_reference
from fault_tolerance.core import numerics as ft_numerics
from fault_tolerance.core import validate
from fault_tolerance.core.minors import principal_minors
from tests.oracles import all_rho_by_deletion

#: The session fixtures of conftest for the built-in robots these tests use (loaded once).
_FIXTURE = {"panda": "panda", "table2-7r": "table2", "table4-8r": "table4"}


def _robot(request, name: str):
    """The session fixture's Mechanism for ``name`` (no second load)."""
    return request.getfixturevalue(_FIXTURE[name])


@pytest.mark.parametrize("name,K", [("panda", 1), ("table4-8r", 2)])
def test_worst_case_matches_deletion_oracle(name, K, request):
    mech = _robot(request, name)
    rng = np.random.default_rng(1)
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    qs = rng.uniform(lo, hi, size=(60, mech.n))
    wc = ft.worst_case(mech, qs, max_failures=K, chunk_size=17)
    for b, q in enumerate(qs):
        J = mech.jacobian(q)
        for f in range(1, K + 1):
            rho = _deletion(J, f)
            assert wc.worst[b, f - 1] == pytest.approx(rho.min(), abs=1e-9)
            assert rho[wc.worst_subset[b, f - 1]] == pytest.approx(rho.min(), abs=1e-9)
        np.testing.assert_allclose(wc.rho1[b], _deletion(J, 1), atol=1e-9)
        s = np.linalg.svd(J, compute_uv=False)
        assert wc.sigma_min[b] == pytest.approx(s[-1], rel=1e-9)
        assert wc.manipulability[b] == pytest.approx(np.prod(s), rel=1e-9)
    assert not wc.singular.any()


def test_chunk_size_does_not_change_results(table2):
    mech = table2
    qs = np.random.default_rng(2).uniform(-np.pi, np.pi, size=(101, 7))
    a = ft.worst_case(mech, qs, 1, chunk_size=7)
    b = ft.worst_case(mech, qs, 1, chunk_size=1000)
    np.testing.assert_array_equal(a.worst, b.worst)
    np.testing.assert_array_equal(a.worst_subset, b.worst_subset)


def test_singular_members_are_nan_and_scale_free():
    J = np.random.default_rng(3).normal(size=(4, 6, 8))
    J[1, 5] = 0.0  # a lost row: rank 5
    J[2, :3] *= 1e-9  # tiny lengths are not a singularity
    J[3, 3:] *= 1e8
    wc = batch_kernel.worst_case_jacobians(J, 2)
    assert wc.singular.tolist() == [False, True, False, False]
    assert np.isnan(wc.worst[1]).all() and wc.worst_subset[1].tolist() == [-1, -1]
    assert np.isfinite(wc.worst[[0, 2, 3]]).all()


@pytest.mark.parametrize("singular_values", [True, False])
def test_manipulability_of_singular_and_non_finite_members(singular_values):
    """w(J) is ~0 for a rank-deficient member and NaN for a member with a NaN entry, with or
    without sigma_min (the pivots of a NaN member's placeholder rows said w = 1)."""
    J = np.random.default_rng(31).normal(size=(5, 6, 8))
    J[1, 4] = 0.5 * J[1, 0] - J[1, 2]  # rank 5
    J[2, 5] = 0.0  # a zero row
    J[3, 1, 3] = np.nan
    J[4, 0, 0] = np.inf
    wc = batch_kernel.worst_case_jacobians(J, 1, singular_values=singular_values)
    assert wc.singular.tolist() == [False, True, True, True, True]
    s = np.linalg.svd(J[[0, 1, 2]], compute_uv=False)
    assert wc.manipulability[0] == pytest.approx(np.prod(s[0]), rel=1e-12)
    assert abs(wc.manipulability[1]) < 1e-12 * np.prod(s[1, :5]) and wc.manipulability[2] == 0
    assert np.isnan(wc.manipulability[3:]).all()


# ------------------------------------------------------------------ fast paths vs oracles
def _svd_oracle(J: np.ndarray, K: int):
    """rho^2 for every f-subset, f <= K, from N of one batched full SVD: (B, C) per level.

    The minors of P = N N^T by the Leibniz sum over permutations (no LAPACK call per
    block); f > r is 0 by counting (the reduced Jacobian has fewer than m columns).
    """
    import itertools

    B, m, n = J.shape
    _, s, vt = np.linalg.svd(J, full_matrices=True)
    N = np.ascontiguousarray(vt[:, m:, :])  # (B, r, n)
    P = (np.ascontiguousarray(np.swapaxes(N, 1, 2)) @ N).reshape(B, n * n)

    def entries(rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        return np.take(P, rows * n + cols, axis=1)  # (B, C) entries P[:, rows, cols]

    out = []
    for f in range(1, K + 1):
        idx = ft.subsets(n, f)
        if f > n - m:
            out.append(np.zeros((B, idx.shape[0])))
            continue
        det = 0.0
        for perm in itertools.permutations(range(f)):
            term = entries(idx[:, 0], idx[:, perm[0]])
            for a in range(1, f):
                term *= entries(idx[:, a], idx[:, perm[a]])
            inversions = sum(a > b for a, b in itertools.combinations(perm, 2))
            det = det - term if inversions % 2 else det + term
        out.append(det)
    return out, s


def _sigma_by_eigvalsh(J: np.ndarray) -> np.ndarray:
    """sigma_min(J) = 1 / sqrt(lambda_max(M^-T M^-1)) of the kernel's factor, by eigvalsh."""
    fac = factor(J)
    M = np.moveaxis(fac.lower, -1, 0)
    X = np.linalg.inv(M)
    return 1.0 / np.sqrt(np.linalg.eigvalsh(np.swapaxes(X, 1, 2) @ X)[:, -1])


def _deletion(J: np.ndarray, f: int) -> np.ndarray:
    """Eq. (2) for every f-subset by column deletion: the reference's w(J_-F) / w(J).

    (C,) for one (m, n) J, (B, C) for a stack (:func:`fault_tolerance.batch.reference.
    deletion_rho`: an SVD of each reduced Jacobian).
    """
    stack = J[None] if J.ndim == 2 else J
    w = np.prod(np.linalg.svd(stack, compute_uv=False), axis=1)
    rho = deletion_rho(stack, w, f)
    return rho[0] if J.ndim == 2 else rho


def _stack(request, name: str, count: int, seed: int) -> np.ndarray:
    """Random Jacobians of a built-in robot, or of a random 6 x 12 matrix ('random6x12')."""
    rng = np.random.default_rng(seed)
    if name == "random6x12":
        return rng.normal(size=(count, 6, 12))
    mech = _robot(request, name)
    return mech.jacobians(rng.uniform(-np.pi, np.pi, size=(count, mech.n)))


def _with_hard_members(
    J: np.ndarray, seed: int, near_mask: bool = False
) -> tuple[np.ndarray, ...]:
    """Plant exactly rank-deficient and near-singular members; return (J, expected singular).

    With ``near_mask`` also the mask of the planted near-singular members.
    """
    rng = np.random.default_rng(seed)
    J = J.copy()
    B, m, n = J.shape
    singular = np.zeros(B, dtype=bool)
    k = rng.choice(B, size=60, replace=False)
    exact, zero_row, near, nonfinite = k[:20], k[20:30], k[30:50], k[50:]
    # a row that is a combination of two others: rank m - 1 exactly (up to rounding)
    J[exact, 0] = 0.3 * J[exact, 1] - 0.7 * J[exact, 2]
    J[zero_row, 3] = 0.0
    J[nonfinite, 2, 1] = np.nan
    singular[exact] = singular[zero_row] = singular[nonfinite] = True
    # near-singular but regular: row 0 moved 1e-4 (relative) off a combination of rows 1, 2
    comb2 = 0.3 * J[near, 1] - 0.7 * J[near, 2]
    noise = rng.normal(size=comb2.shape)
    J[near, 0] = comb2 + 1e-4 * np.linalg.norm(comb2, axis=-1, keepdims=True) * noise / (
        np.linalg.norm(noise, axis=-1, keepdims=True))
    if near_mask:
        mask = np.zeros(B, dtype=bool)
        mask[near] = True
        return J, singular, mask
    return J, singular


@pytest.mark.slow
@pytest.mark.parametrize("name,K", [("panda", 2), ("table4-8r", 3), ("random6x12", 2)])
def test_fast_kernel_matches_svd_oracle_on_1e5(name, K, request):
    J, expect = _with_hard_members(_stack(request, name, 100_000, 7), 8)
    wc = batch_kernel.worst_case_jacobians(J, K)
    np.testing.assert_array_equal(wc.singular, expect)
    ok = ~expect
    minors, s = _svd_oracle(J[ok], K)
    for f in range(1, K + 1):
        sq = minors[f - 1]
        want2 = np.clip(np.where(sq < 1e-14, 0.0, sq), 0.0, 1.0).min(axis=1)
        want = np.sqrt(want2)
        # rho^2 (the minors) agree to 1e-12 everywhere; rho to 1e-10 where rho > 1e-6 (at
        # rho ~ 1e-7 the minor is ~1e-14, at the rounding floor of any float64 method)
        np.testing.assert_allclose(wc.worst[ok, f - 1] ** 2, want2, atol=1e-12, rtol=1e-9)
        big = want > 1e-6
        np.testing.assert_allclose(wc.worst[ok, f - 1][big], want[big], atol=1e-10, rtol=0)
        # the reported subset attains the worst case
        got = np.take_along_axis(sq, wc.worst_subset[ok, f - 1 : f], axis=1)[:, 0]
        np.testing.assert_allclose(got, want2, atol=1e-12, rtol=1e-9)
        assert np.isnan(wc.worst[expect, f - 1]).all()
        assert (wc.worst_subset[expect, f - 1] == -1).all()
    rho1 = np.sqrt(np.clip(np.where(minors[0] < 1e-14, 0.0, minors[0]), 0.0, 1.0))
    np.testing.assert_allclose(wc.rho1[ok], rho1, atol=1e-10, rtol=0)
    # sigma_min: against the SVD of J to 1e-9 (both lose ~ eps cond(J), and random Panda
    # configurations reach cond ~ 1e7), and, on the 1e5 Panda configurations, to 1e-10
    # against eigvalsh of the same m x m factor W = M^-T M^-1 (the fast path is the
    # certified power iteration of _lambda_max)
    np.testing.assert_allclose(wc.sigma_min[ok], s[:, -1], rtol=1e-9)
    if name == "panda":
        np.testing.assert_allclose(wc.sigma_min[ok], _sigma_by_eigvalsh(J[ok]), rtol=1e-10)
    np.testing.assert_allclose(wc.manipulability[ok], np.prod(s, axis=1), rtol=1e-9)
    # worst_case_batch (the analysis API) is the same kernel (a slice: same code path)
    np.testing.assert_array_equal(ft.worst_case_batch(J[:3000], K), wc.worst[:3000, K - 1])


@pytest.mark.parametrize("name,K", [("panda", 2), ("table4-8r", 2), ("random6x12", 2)])
def test_kernel_matches_the_numpy_svd_reference(name, K, request):
    """worst_case_jacobians against worst_case_reference (an SVD per configuration, rho by
    column deletion): on random configurations rho to 1e-12 where rho >= 1e-3 and rho^2 to
    1e-14 + 1e-12 relative everywhere (a minor's rounding of ~1e-16 is ~1e-16 / 2 rho on a
    small rho; the reference's deletion has none), the same worst subsets, sigma_min and w
    to 1e-11 relative. With planted singular and near-singular members (cond ~1e5: both methods
    lose ~eps cond): the same singular members, NaN and -1 there in both, and 1e-9."""
    J = _stack(request, name, 2000, 11)
    wc, ref = batch_kernel.worst_case_jacobians(J, K), worst_case_reference(J, K)
    assert not ref.singular.any() and not wc.singular.any()
    big = ref.worst >= 1e-3
    np.testing.assert_allclose(wc.worst[big], ref.worst[big], atol=1e-12, rtol=0)
    np.testing.assert_allclose(wc.worst**2, ref.worst**2, atol=1e-14, rtol=1e-12)
    np.testing.assert_allclose(wc.rho1[ref.rho1 >= 1e-3], ref.rho1[ref.rho1 >= 1e-3],
                               atol=1e-12, rtol=0)
    np.testing.assert_array_equal(wc.worst_subset, ref.worst_subset)
    np.testing.assert_allclose(wc.sigma_min, ref.sigma_min, rtol=1e-11)
    np.testing.assert_allclose(wc.manipulability, ref.manipulability, rtol=1e-11)
    np.testing.assert_array_equal(wc.bounds, ref.bounds)
    if name == "panda":  # f = 2 > r = 1: every subset has rho = 0, subset 0
        assert (ref.worst[:, 1] == 0).all() and (ref.worst_subset[:, 1] == 0).all()

    J, expect = _with_hard_members(J, 12)
    wc, ref = batch_kernel.worst_case_jacobians(J, K), worst_case_reference(J, K)
    np.testing.assert_array_equal(ref.singular, expect)
    np.testing.assert_array_equal(wc.singular, expect)
    for got in (wc, ref):
        assert np.isnan(got.worst[expect]).all() and (got.worst_subset[expect] == -1).all()
        assert np.isnan(got.rho1[expect]).all()
    ok = ~expect
    np.testing.assert_allclose(wc.worst[ok] ** 2, ref.worst[ok] ** 2, atol=1e-9, rtol=0)
    np.testing.assert_allclose(wc.sigma_min, ref.sigma_min, rtol=1e-9)  # NaN where non-finite
    np.testing.assert_allclose(wc.manipulability[ok], ref.manipulability[ok], rtol=1e-9)


def test_reference_keeps_the_kernel_contract():
    """The reference refuses what the kernel refuses, and handles B = 0, B = 1 and
    singular_values=False as the kernel does."""
    J = np.random.default_rng(18).normal(size=(3, 4, 7))
    for bad, error in ((J[0], ft.InputError), (J[:, :, :4], ft.NotRedundantError),
                       (J + 0j, ft.InputError)):
        for fn in (batch_kernel.worst_case_jacobians, worst_case_reference):
            with pytest.raises(error):
                fn(bad, 1)
    for K in (0, 8, 1.5):
        with pytest.raises(ft.InputError, match="max_failures"):
            worst_case_reference(J, K)
    empty = worst_case_reference(J[:0], 2)
    assert empty.worst.shape == (0, 2) and empty.rho1.shape == (0, 7) and len(empty) == 0
    one = worst_case_reference(J[:1], 3, singular_values=False)
    whole = batch_kernel.worst_case_jacobians(J[:1], 3, singular_values=False)
    assert np.isnan(one.sigma_min).all() and np.isnan(whole.sigma_min).all()
    np.testing.assert_allclose(one.worst, whole.worst, atol=1e-12)
    np.testing.assert_array_equal(one.worst_subset, whole.worst_subset)
    # the worst subset attains the worst rho of every subset by column deletion
    rho = _deletion(J[0], 3)
    assert rho[one.worst_subset[0, 2]] == rho.min() == one.worst[0, 2]


def test_lambda_max_certified_against_eigvalsh():
    """The squaring/Rayleigh-quotient lambda_max equals eigvalsh to 1e-10, including
    repeated and nearly repeated top eigenvalues (the eigvalsh fallback) and spectra over
    30 decades (near-singular Jacobians)."""
    rng = np.random.default_rng(16)
    B = 20_000
    Q = np.linalg.qr(rng.normal(size=(B, 6, 6)))[0]
    lam = 10.0 ** rng.uniform(-15, 15, size=(B, 6))
    top = lam.max(axis=1)
    lam[: B // 4, 1] = top[: B // 4]  # repeated
    gap = 10.0 ** rng.uniform(-12, -1, size=B // 4)
    lam[B // 4 : B // 2, 1] = top[B // 4 : B // 2] * (1.0 - gap)  # nearly repeated
    W = np.einsum("bij,bj,bkj->bik", Q, lam, Q)
    W = 0.5 * (W + np.swapaxes(W, 1, 2))
    want = np.linalg.eigvalsh(W)[:, -1]
    got = smallest_singular._lambda_max(W.copy())
    np.testing.assert_allclose(got, want, rtol=1e-10)


def test_small_rho_has_no_cancellation():
    """A joint whose column is almost in the row space: rho_i ~ 1e-6, exact to 1e-16."""
    rng = np.random.default_rng(4)
    N = np.linalg.qr(rng.normal(size=(7, 1)))[0][:, 0]
    N[3] = 1e-6
    N /= np.linalg.norm(N)
    # J with null space N: rows orthogonal to N
    J = np.linalg.svd(N[None, :])[2][1:]  # (6, 7)
    wc = batch_kernel.worst_case_jacobians(J[None], 1)
    np.testing.assert_allclose(wc.rho1[0], np.abs(N), rtol=1e-9, atol=1e-17)


@pytest.mark.parametrize("scale", [1e-9, 1e8])
def test_singular_rule_is_scale_free_everywhere(scale, table2):
    mech = table2
    J = mech.jacobian(np.full(7, 0.3))
    ref = ft.analyze(J, 1)
    scaled = J.copy()
    scaled[:3] *= scale  # lengths in other units
    rep = ft.analyze(scaled, 1)
    np.testing.assert_allclose(rep.level(1).rho, ref.level(1).rho, atol=1e-12)
    assert rep.manipulability == pytest.approx(ref.manipulability * scale**3, rel=1e-10)
    assert not ft.singular_mask(np.stack([J, scaled, J * scale])).any()
    with pytest.raises(ft.SingularConfigurationError):
        bad = scaled.copy()
        bad[0] = 2.0 * bad[1]
        ft.analyze(bad, 1)


def test_singular_mask_matches_reference_svd_rule():
    """The pivot-based decision equals the SVD rule, also in the band near rtol."""
    rng = np.random.default_rng(5)
    J = rng.normal(size=(400, 6, 8))
    t = np.logspace(-12, -6, 400)
    J[:, 0] = J[:, 1] + t[:, None] * rng.normal(size=(400, 8))
    norms = np.linalg.norm(J, axis=2, keepdims=True)
    s = np.linalg.svd(J / norms, compute_uv=False)
    ref = s[:, -1] <= ft_numerics.RANK_RTOL * s[:, 0]
    assert 0 < ref.sum() < 400
    np.testing.assert_array_equal(ft.singular_mask(J), ref)


def test_one_bad_member_does_not_poison_the_batch():
    J = np.random.default_rng(6).normal(size=(5, 6, 9))
    clean = batch_kernel.worst_case_jacobians(J, 2)
    J[2, 1, 4] = np.inf
    dirty = batch_kernel.worst_case_jacobians(J, 2)
    keep = [0, 1, 3, 4]
    np.testing.assert_array_equal(dirty.worst[keep], clean.worst[keep])
    np.testing.assert_array_equal(dirty.sigma_min[keep], clean.sigma_min[keep])
    assert dirty.singular.tolist() == [False, False, True, False, False]
    assert np.isnan(dirty.worst[2]).all() and np.isnan(dirty.sigma_min[2])


@pytest.mark.slow
@pytest.mark.parametrize("chunks", [(1, 50, 4096), (3, 64, 1000)])
def test_chunk_size_independent_both_jacobian_methods(chunks, panda):
    mech = panda
    qs = np.random.default_rng(9).uniform(-2, 2, size=(150, 7))  # >= 100: the chain
    results = [ft.worst_case(mech, qs, 2, chunk_size=c) for c in chunks]
    for other in results[1:]:
        for field in ("worst", "worst_subset", "rho1", "sigma_min", "manipulability"):
            np.testing.assert_array_equal(getattr(other, field), getattr(results[0], field))


# ----------------------------------------------------------- Mechanism.jacobians (batched)
def _arm_with_every_joint_type():
    """A pin.Model with a floating base, unaligned revolute/prismatic, continuous, fixed."""
    import pinocchio as pin

    from fault_tolerance.robot.loaders.urdf import mechanism_from_model

    rng = np.random.default_rng(10)

    def se3():
        R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        return pin.SE3(R * np.sign(np.linalg.det(R)), rng.normal(size=3) * 0.3)

    model = pin.Model()
    inertia = pin.Inertia(1.0, np.zeros(3), np.eye(3) * 1e-2)
    axis = np.array([0.2, -0.6, 0.77])
    joints = [
        pin.JointModelFreeFlyer(),
        pin.JointModelRX(),
        pin.JointModelRevoluteUnaligned(axis / np.linalg.norm(axis)),
        pin.JointModelRUBZ(),
        pin.JointModelPY(),
        pin.JointModelPrismaticUnaligned(axis[::-1] / np.linalg.norm(axis)),
        pin.JointModelRZ(),
        pin.JointModelRY(),
        pin.JointModelSpherical(),
        pin.JointModelRX(),
    ]
    parent, prev = 0, 0
    for k, jm in enumerate(joints):
        parent = model.addJoint(parent, jm, se3(), f"j{k}")
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        jf = model.addJointFrame(parent, prev)
        prev = model.addBodyFrame(f"link{k}", parent, pin.SE3.Identity(), jf)
    # a fixed joint between the last link and the tool frame
    fixed = model.addFrame(pin.Frame("flange", parent, prev, se3(), pin.FrameType.FIXED_JOINT))
    model.addFrame(pin.Frame("tool", parent, fixed, se3(), pin.FrameType.OP_FRAME))
    base = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
    base = pin.normalize(model, base)
    names = ["j1", "j2", "j3", "j4", "j5", "j6", "j7", "j9"]  # j8 (spherical) held fixed
    return mechanism_from_model(model, name="every-joint", source="urdf", tip="tool",
                                joints=names, task="spatial", base_q=base)


@pytest.mark.parametrize("reference", ["local_world_aligned", "world", "local"])
@pytest.mark.parametrize("task", ["spatial", "position", "orientation"])
def test_jacobians_match_pinocchio_for_every_joint_type(reference, task):
    mech = _arm_with_every_joint_type().with_task(task)
    assert mech.chain is not None
    assert set(mech.joint_types) == {"revolute", "continuous", "prismatic"}
    qs = np.random.default_rng(11).uniform(-3, 3, size=(150, mech.n))
    want = np.stack([mech.jacobian(q, reference) for q in qs])
    for method in ("chain", "pinocchio"):
        got = mech.jacobians(qs, reference, method=method)
        np.testing.assert_allclose(got, want, atol=1e-12, rtol=0)
    want_p = np.array([mech.tip_pose(q).translation for q in qs])
    np.testing.assert_allclose(mech.tip_positions(qs), want_p, atol=1e-12, rtol=0)


@pytest.mark.parametrize("name", ["panda", "table2-7r", "tiago_no_hand"])
def test_jacobians_match_pinocchio_on_loaded_robots(name, request):
    mech = _robot(request, name) if name in _FIXTURE else ft.load(name, geometry=False)
    qs = np.random.default_rng(12).uniform(-3, 3, size=(120, mech.n))
    want = np.stack([mech.jacobian(q) for q in qs])
    np.testing.assert_allclose(mech.jacobians(qs, method="chain"), want, atol=1e-12, rtol=0)
    np.testing.assert_allclose(mech.jacobians(qs[:5]), want[:5], atol=1e-12, rtol=0)


def test_jacobians_joint_off_the_chain_is_a_zero_column():
    with pytest.warns(ft.errors.FaultToleranceWarning, match="does not move the tip"):
        mech = ft.load("talos", geometry=False, tip="gripper_left_base_link", joints=[
            "arm_left_1_joint", "arm_left_2_joint", "arm_left_3_joint", "arm_left_4_joint",
            "arm_left_5_joint", "arm_left_6_joint", "arm_left_7_joint", "arm_right_1_joint"])
    qs = np.random.default_rng(13).uniform(-1, 1, size=(110, mech.n))
    got = mech.jacobians(qs, method="chain")
    assert np.all(got[:, :, -1] == 0.0)
    np.testing.assert_allclose(got, np.stack([mech.jacobian(q) for q in qs]), atol=1e-12)


def test_jacobians_validate_once_and_name_the_joints(panda):
    mech = panda
    qs = np.zeros((3, 7))
    qs[1, 4] = np.nan
    with pytest.raises(ft.ConfigurationError, match="panda_joint5"):
        mech.jacobians(qs)
    with pytest.raises(ft.ConfigurationError, match=r"\(B, 7\)"):
        mech.jacobians(np.zeros((3, 6)))
    assert mech.jacobians(np.zeros((0, 7))).shape == (0, 6, 7)


# ------------------------------------------------------------------- analyze internals
@pytest.mark.parametrize("n,K", [(9, 7), (14, 5)])
def test_bordered_minors_match_lu_determinants(n, K, monkeypatch):
    """level_minors (each adj(A) shared by the subsets bordered from it, in slices) equals
    LU determinants, and equals minors() subset by subset bit for bit, for one matrix and
    for every member of an (n, n, B) stack (the kernel's layout)."""
    from fault_tolerance.core import minors

    rng = np.random.default_rng(n)
    N = np.linalg.qr(rng.normal(size=(n, 6)))[0]
    P = N @ N.T
    whole = minors.level_minors(P, K)
    monkeypatch.setattr(validate, "SUBSET_SLICE_BYTES", 20_000)  # several slices
    stack = np.linalg.qr(rng.normal(size=(3, n, 6)))[0]
    stack = np.ascontiguousarray(np.moveaxis(stack @ np.swapaxes(stack, 1, 2), 0, -1))
    stack[:, :, 1] = P
    for f, (idx, mi) in enumerate(minors.level_minors(P, K), start=1):
        np.testing.assert_array_equal(idx, ft.subsets(n, f))
        np.testing.assert_array_equal(mi, whole[f - 1][1])
        ref = np.linalg.det(P[idx[:, :, None], idx[:, None, :]])
        np.testing.assert_allclose(mi, ref, atol=1e-15)
        np.testing.assert_array_equal(minors.minors(P, idx[::-1]), mi[::-1])
        batch = minors.minors(stack, idx)
        assert batch.shape == (len(idx), 3)
        np.testing.assert_array_equal(batch[:, 1], mi)
        # the public (B, n, n) form: one minors() routine for each layout
        np.testing.assert_array_equal(
            principal_minors(np.moveaxis(stack, -1, 0), f, idx), batch.T)


def test_subsets_are_lexicographic_and_read_only():
    import itertools

    # (20, 10): 1.8M entries, past the cache limit (built from the cached 8-subsets)
    for n, f in [(7, 1), (9, 4), (12, 12), (20, 10), (5, 0), (3, 5)]:
        got = ft.subsets(n, f)
        combos = list(itertools.combinations(range(n), f))
        want = np.array(combos, dtype=int).reshape(len(combos), f)
        np.testing.assert_array_equal(got, want)
        assert not got.flags.writeable


@pytest.mark.parametrize("n,K", [(7, 1), (12, 4), (16, 5)])
def test_analyze_matches_column_deletion(n, K):
    J = np.random.default_rng(n).normal(size=(6, n))
    rep = ft.analyze(J, K)
    for lvl in rep.levels:
        rho = _deletion(J, lvl.f)
        if lvl.f == 1:  # conftest's determinant ratios lose ~cond(J)^2 digits
            np.testing.assert_allclose(rho, all_rho_by_deletion(J, 1), rtol=0, atol=1e-9)
        np.testing.assert_allclose(lvl.rho, rho, atol=1e-10)
        assert lvl.worst == pytest.approx(rho.min(), abs=1e-10)
        assert lvl.mean == pytest.approx(rho.mean(), abs=1e-10)
        assert lvl.sum_squares == pytest.approx(comb_(n - 6, lvl.f), abs=1e-9)
        d = lvl.to_dict()
        assert [e["joints"] for e in d["indices"][:3]] == [
            [f"q{i + 1}" for i in s] for s in lvl.subsets[:3]]
        assert [e["rho"] for e in d["indices"]] == lvl.rho.tolist()


def comb_(a: int, b: int) -> int:
    from math import comb

    return comb(a, b)


@pytest.mark.parametrize("name,K", [("table4-8r", 3), ("panda", 1)])
def test_streamed_json_equals_the_dict(name, K, monkeypatch, request):
    import io
    import json

    import fault_tolerance.io.documents as docs
    from fault_tolerance.failures import failure_report

    monkeypatch.setattr(docs, "CHUNK", 7)
    mech = _robot(request, name)
    rep = failure_report(ft.analyze_mechanism(mech, mech.q0 + 0.1, max_failures=K))
    buf = io.StringIO()
    docs.write_json(rep.to_document(mech, mech.q0 + 0.1, indices=False), buf, rep.json_levels)
    whole = rep.to_document(mech, mech.q0 + 0.1)
    assert json.loads(buf.getvalue()) == json.loads(docs.to_json(whole))
    assert buf.getvalue().count("\n") == 1


def test_worst_case_tip_positions_from_the_same_pass(panda):
    mech = panda
    qs = np.random.default_rng(14).uniform(-2, 2, size=(150, 7))
    wc = ft.worst_case(mech, qs, 1, chunk_size=64, tip_positions=True)
    want = np.array([mech.tip_pose(q).translation for q in qs])
    np.testing.assert_allclose(wc.tip_positions, want, atol=1e-12)
    plain = ft.worst_case(mech, qs, 1, chunk_size=64)
    assert plain.tip_positions is None
    np.testing.assert_array_equal(plain.worst, wc.worst)
    J, P = mech.jacobians_and_tips(qs[:3])
    np.testing.assert_allclose(J, np.stack([mech.jacobian(q) for q in qs[:3]]), atol=1e-12)
    np.testing.assert_allclose(P, want[:3], atol=1e-12)


@pytest.mark.parametrize("scale", [1e-200, 1e-130, 1e-9, 1e8, 1e130, 1e200])
def test_kernel_is_scale_free_to_extreme_units(scale):
    J = np.random.default_rng(15).normal(size=(50, 6, 9))
    ref = batch_kernel.worst_case_jacobians(J, 2)
    scaled = J.copy()
    scaled[:, :3] *= scale  # the linear rows in other units
    wc = batch_kernel.worst_case_jacobians(scaled, 2)
    assert not wc.singular.any()
    np.testing.assert_allclose(wc.worst, ref.worst, atol=1e-12)
    np.testing.assert_array_equal(wc.worst_subset, ref.worst_subset)
    # sigma_min in task units: mixing 1e-9 and 1 makes cond(J) ~ 1e9, and any float64
    # method (the SVD too) is accurate to ~ eps cond(J) relative
    s = np.linalg.svd(scaled, compute_uv=False)
    cond = s[:, 0] / s[:, -1]
    assert np.all(np.abs(wc.sigma_min / s[:, -1] - 1.0) <= np.maximum(1e-9, 1e-14 * cond))


def test_kernel_leaves_its_input_alone():
    """The factorization works on a private copy, also when the input is a (m, n, B) view."""
    rng = np.random.default_rng(17)
    base = rng.normal(size=(6, 9, 40))  # batch-last memory, passed as a (B, m, n) view
    base[:, :, 3] = np.nan
    base[1, :, 5] = 0.0
    view = np.moveaxis(base, -1, 0)
    before = base.copy()
    wc = batch_kernel.worst_case_jacobians(view, 2)
    np.testing.assert_array_equal(base, before)
    again = batch_kernel.worst_case_jacobians(np.ascontiguousarray(view), 2)
    np.testing.assert_array_equal(wc.worst, again.worst)
    assert wc.singular[[3, 5]].all() and wc.singular.sum() == 2
    # the rank test alone, on the same view and on a single member (whose moved axes
    # are already C-contiguous memory): neither input is written to
    mask = ft.singular_mask(view)
    np.testing.assert_array_equal(base, before)
    np.testing.assert_array_equal(mask, wc.singular)
    one = np.ascontiguousarray(view[:1])
    kept = one.copy()
    ft.singular_mask(one)
    np.testing.assert_array_equal(one, kept)


# ------------------------------------------------- the chain's constants, cos/sin, layouts
def test_cos_sin_split_of_half_pi():
    """D1 + D2 + D3 is pi / 2 to half an ulp of D3 (1.5e-33), D1 and D2 have 25 significant
    bits (so k D1 and k D2 are exact for |k| < 2^28), and 2 / pi and the rounding constant
    are what they say."""
    from decimal import Decimal, getcontext

    from fault_tolerance.core import trig

    getcontext().prec = 60
    pi = Decimal("3.14159265358979323846264338327950288419716939937510582097494")
    split = Decimal(trig.D1) + Decimal(trig.D2) + Decimal(trig.D3)
    assert abs(split - pi / 2) <= Decimal(float(np.spacing(trig.D3))) / 2
    for part in (trig.D1, trig.D2):
        mantissa = int(part.hex().split(".")[1].split("p")[0], 16)
        assert mantissa % (1 << 28) == 0  # 52 - 24 trailing zero bits: 25 significant
    assert float(2 / pi) == trig.TWO_OVER_PI
    assert trig.ROUND == 1.5 * 2.0**52


def test_cos_sin_accuracy_and_special_values():
    """The chain's cos and sin are within 1.6 ulp of the value and 0.8 eps of an 80-bit
    reference (1.4e5 values, |q| < 6.7e7), exact at 0, odd and even, libm's own beyond
    REDUCED (without an overflow warning), of any shape."""
    from fault_tolerance.core.trig import REDUCED, cos_sin

    rng = np.random.default_rng(30)
    q = np.concatenate([rng.uniform(-np.pi, np.pi, 100_000), rng.uniform(-1e4, 1e4, 20_000),
                        rng.uniform(-REDUCED, REDUCED, 20_000),
                        [np.pi, -np.pi, np.pi / 2, -np.pi / 2, 3 * np.pi, 1e-300, 5e-324]])
    c, s = cos_sin(q)
    if np.finfo(np.longdouble).eps < 1e-18:  # an extended or quad reference
        ql = q.astype(np.longdouble)
        for got, want in ((c, np.cos(ql)), (s, np.sin(ql))):
            err = np.abs(got - want).astype(float)
            assert err.max() <= 0.8 * np.finfo(float).eps
            assert (err <= 1.6 * np.spacing(np.abs(want).astype(float))).all()
    np.testing.assert_allclose(c, np.cos(q), rtol=0, atol=2.5e-16)
    np.testing.assert_allclose(s, np.sin(q), rtol=0, atol=2.5e-16)
    np.testing.assert_allclose(s[-2:], q[-2:], rtol=1e-16)  # sin q = q near 0
    c0, s0 = cos_sin(np.zeros(3))
    assert (c0 == 1.0).all() and (s0 == 0.0).all()
    np.testing.assert_array_equal(cos_sin(-q)[0], c)
    np.testing.assert_array_equal(cos_sin(-q)[1], -s)
    far = np.array([REDUCED, -REDUCED * 3, 1e12, -1e300])
    np.testing.assert_array_equal(cos_sin(far)[0], np.cos(far))
    np.testing.assert_array_equal(cos_sin(far)[1], np.sin(far))
    shaped = q[:600].reshape(2, 3, 100)  # any shape
    np.testing.assert_array_equal(cos_sin(shaped)[1], s[:600].reshape(2, 3, 100))


def test_chain_plan_folds_only_what_it_must(panda, table2):
    """Panda's fixed rotations (multiples of 90 degrees) never reach the running product;
    a DH twist is folded in before its joint. Both still match Pinocchio (large angles
    too: the chain does not reduce them)."""
    plan = panda.chain.plan
    assert all(step.fold is None and step.principal is not None for step in plan.steps)
    assert all(step.fold is not None for step in table2.chain.plan.steps[1:])
    qs = np.random.default_rng(31).uniform(-60, 60, size=(150, 7))
    for mech in (panda, table2):
        want = np.stack([mech.jacobian(q) for q in qs])
        np.testing.assert_allclose(mech.jacobians(qs, method="chain"), want, atol=1e-12, rtol=0)


@pytest.mark.parametrize("source", ["panda", "table2-7r", "prismatic", "struts", "loop"])
def test_batch_last_is_the_same_jacobians(source, panda, table2, tmp_path):
    """``batch_last=True`` is the (m, n, B) transpose of the (B, m, n) result, for the
    chain, the Pinocchio loop, a length-scaled prismatic column and constant Jacobians;
    and the kernel gives bit-identical results from either layout."""
    if source == "prismatic":
        from fault_tolerance.robot.loaders.dh import format_dh_table

        rng = np.random.default_rng(35)
        path = tmp_path / "rprr.csv"
        path.write_text(format_dh_table(
            rng.uniform(-3, 3, 8), rng.uniform(-1, 1, 8), rng.uniform(-3, 3, 8),
            rng.uniform(-1, 1, 8), types=list("RPRRPRRR"), convention="standard",
            name="rprr"))
        mech = ft.load(str(path)).with_length_scale(0.5)
        assert mech.column_scale is not None
    elif source == "struts":
        mech = ft.load("table1-gsp7")
        assert mech.model is None
    else:
        mech = {"panda": panda, "table2-7r": table2, "loop": panda}[source]
    lo = np.where(np.isfinite(mech.lower), mech.lower, -1.0)
    hi = np.where(np.isfinite(mech.upper), mech.upper, 1.0)
    qs = np.random.default_rng(32).uniform(lo, hi, size=(130, mech.n))
    method = "pinocchio" if source == "loop" else None
    first = mech.jacobians(qs, method=method)
    last = mech.jacobians(qs, method=method, batch_last=True)
    assert last.shape == (mech.m, mech.n, len(qs))
    np.testing.assert_array_equal(np.moveaxis(last, -1, 0), first)
    if mech.r >= 1:
        a = batch_kernel.worst_case_jacobians(first, 1)
        b = batch_kernel.worst_case_batch_last(last, 1)
        for field in ("worst", "rho1", "sigma_min", "manipulability", "singular"):
            np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_temple_certificate_refuses_a_bad_vector():
    """The certificate is rigorous: a power iterate pointing at the second eigenvector
    (or a near tie) is never certified, whatever its Rayleigh quotient."""
    rng = np.random.default_rng(33)
    B, m = 400, 6
    V = np.linalg.qr(rng.normal(size=(B, m, m)))[0]
    mu = np.sort(10.0 ** rng.uniform(-4, 0, size=(B, m)), axis=1)[:, ::-1]
    mu /= mu.sum(axis=1, keepdims=True)
    A0 = np.einsum("bij,bj,bkj->bik", V, mu, V)
    # a fake "A" whose largest-diagonal column is the second eigenvector direction
    v2 = V[:, :, 1]
    fake = np.einsum("bi,bj->bij", v2, v2) * 10.0 + np.eye(m) * 1e-3
    theta, ok = smallest_singular._temple(A0, fake, 16)
    assert not ok.any()
    # the real A0^16: where certified, theta is within the certificate of eigvalsh
    A = np.linalg.matrix_power(A0, 16)
    theta, ok = smallest_singular._temple(A0, A, 16)
    want = np.linalg.eigvalsh(A0)[:, -1]
    assert ok.mean() > 0.3
    assert np.all(theta <= want * (1 + 1e-14))
    assert np.all(want[ok] - theta[ok] <= smallest_singular.CERTIFY * theta[ok])


def test_kernel_work_arrays_never_leak_into_results(panda):
    """The reused per-thread work arrays of sigma_min: a result is not changed by later
    calls, and concurrent threads get the serial results."""
    import threading

    rng = np.random.default_rng(34)
    qs = [rng.uniform(panda.lower, panda.upper, size=(700, 7)) for _ in range(4)]
    serial = [ft.worst_case(panda, q, 1) for q in qs]
    kept = [wc.sigma_min.copy() for wc in serial]
    ft.worst_case(panda, rng.uniform(panda.lower, panda.upper, size=(900, 7)), 1)
    for wc, before in zip(serial, kept):
        np.testing.assert_array_equal(wc.sigma_min, before)
    out: list = [None] * len(qs)

    def work(k: int) -> None:
        for _ in range(3):
            out[k] = ft.worst_case(panda, qs[k], 1)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(len(qs))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for got, want in zip(out, serial):
        np.testing.assert_array_equal(got.sigma_min, want.sigma_min)
        np.testing.assert_array_equal(got.worst, want.worst)


@pytest.mark.parametrize("name,f", [("panda", 1), ("table4-8r", 1), ("table4-8r", 2),
                                    ("random6x12", 3), ("table4-8r", 3)])
def test_worst_case_batch_is_the_kernel_worst_bit_for_bit(name, f, request):
    """ft.worst_case_batch (the lean path: no argmin, no other levels) gives exactly the
    kernel's worst column, singular members NaN, for every batch size and block split
    (f = 3 on table4-8r is beyond r = 2: 0 for every regular member)."""
    J, expect = _with_hard_members(_stack(request, name, 4200, 41), 42)
    want = batch_kernel.worst_case_jacobians(J, f, singular_values=False).worst[:, f - 1]
    got = ft.worst_case_batch(J, f)
    np.testing.assert_array_equal(got, want)
    assert np.isnan(got[expect]).all() and np.isfinite(got[~expect]).all()
    if name == "table4-8r" and f == 3:
        assert (got[~expect] == 0.0).all()
    for sl in (slice(0, 1), slice(5, 7), slice(100, 2149)):
        np.testing.assert_array_equal(ft.worst_case_batch(J[sl], f), want[sl])


# ------------------------------------------------------------------ ft.worst_case takes a mechanism
def test_worst_case_of_an_array_says_it_takes_a_mechanism():
    with pytest.raises(ft.InputError, match="takes a Mechanism.*ft.worst_case_batch"):
        ft.worst_case(np.zeros((6, 7)), 1)


@pytest.mark.parametrize("seed", range(5))
def test_all_above_is_every_sigma_min_over_its_floor(seed):
    """all_above(J, floor2): True exactly when sigma_min(J_b)^2 > floor2_b for every member
    (a shared number or one per member), against the SVD; margins of 1 % either side."""
    rng = np.random.default_rng(seed)
    J = rng.normal(size=(20, 6, 7))
    s2 = np.linalg.svd(J, compute_uv=False)[:, -1] ** 2
    assert smallest_singular.all_above(J, 0.99 * s2)
    assert smallest_singular.all_above(J, 0.99 * s2.min())
    assert not smallest_singular.all_above(J, 0.99 * s2 + np.eye(20)[seed] * 0.02 * s2)
    assert not smallest_singular.all_above(J, 1.01 * s2.min())


def _tied_stack(count: int = 200) -> np.ndarray:
    """eq. (12)'s Jacobian in random frames: every rho tied in exact arithmetic, the ties
    broken differently by rounding in each member (B, 6, 8)."""
    from scipy.stats import special_ortho_group

    J = ft.load("eq12-jacobian").jacobian()
    frames = special_ortho_group.rvs(J.shape[0], size=count, random_state=4)
    return np.einsum("bij,jk->bik", frames, J)


def test_ties_name_the_subset_analyze_names():
    """A tie that rounding breaks names the first tied subset in every kernel, as
    ft.analyze's worst_subset does (first_worst), not whichever rounding made smallest."""
    stack = _tied_stack()
    K = 2
    want = np.array([[ft.analyze(J, K).level(f).subsets.tolist().index(
        list(ft.analyze(J, K).level(f).worst_subset)) for f in (1, 2)] for J in stack[:20]])
    assert (want == want[0]).all()  # the same first subset in every frame
    for got in (batch_kernel.worst_case_jacobians(stack, K),
                worst_case_reference(stack, K)):
        assert (got.worst_subset == want[0]).all(), got.worst_subset
    rho = batch_kernel.worst_case_jacobians(stack, 1).rho1
    assert np.ptp(rho, axis=1).max() > 0.0  # rounding does break the ties
    nudge = np.zeros(rho.shape[1])
    nudge[3] = -1e-13  # within TIE_TOL: still a tie, the first joint named
    assert (ft_numerics.first_worst(rho + nudge) == 0).all()
    nudge[3] = -1e-11  # beyond it: joint 4 is the worst
    assert (ft_numerics.first_worst(rho + nudge) == 3).all()


def chained_ties() -> np.ndarray:
    """A 2 x 4 Jacobian whose pair rho of (0, 1), (0, 2), (0, 3) fall 0.7e-12 apart in turn
    (audit 39, U7): (0, 1) is within TIE_TOL of (0, 2) but not of the smallest, (0, 3)."""
    def cols(d: float) -> np.ndarray:
        y3, y2, x3 = 1 - d, 1 - 2 * d, 0.3
        return np.array([[0, 1, (1 + x3 * y2) / y3, x3], [-5, 0, y2, y3]], float)

    w = np.sqrt(np.linalg.det(cols(0.0) @ cols(0.0).T))
    return cols(0.7e-12 * w)


def test_a_chain_of_near_ties_names_the_first_within_tie_tol_of_the_smallest(monkeypatch):
    """The numpy kernel's slices kept a later subset only if smaller than the smallest so
    far by more than TIE_TOL, so a chain of near-ties across slices named a subset 1.4e-12
    above the worst it reported; analyze names the first within TIE_TOL of the worst."""
    J = chained_ties()
    level = ft.analyze(J, 2).level(2)
    rho = level.rho
    want = int(ft_numerics.first_worst(rho))
    assert rho[0] - rho.min() > ft_numerics.TIE_TOL >= rho[want] - rho.min()  # a real chain
    assert tuple(level.worst_subset) == tuple(level.subsets[want])
    one = batch_kernel.worst_case_jacobians(J[None], 2)
    assert one.worst_subset[0, 1] == want  # one slice: first_worst over all
    from fault_tolerance.core import minors as minor_ops

    def single(P, idx):  # every subset a slice of its own
        for s in range(idx.shape[0]):
            yield s, minor_ops.minors(P, idx[s:s + 1])

    monkeypatch.setattr(batch_kernel, "minor_slices", single)
    sliced = batch_kernel.worst_case_jacobians(np.stack([J, J, J]), 2)
    assert (sliced.worst_subset[:, 1] == want).all()
    assert (sliced.worst[:, 1] == one.worst[0, 1]).all()

"""Free-swinging failures (oracle: Pinocchio forward dynamics) and failure probabilities."""

from __future__ import annotations

import itertools
from math import comb

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fault_tolerance as ft
from fault_tolerance.errors import InputError, ModelError
from fault_tolerance.failures import (
    analyze_failures,
    exactly_probabilities,
    failure_probabilities,
    free_swinging_jacobian,
    free_swinging_rho,
    set_probabilities,
)
from fault_tolerance.failures.model import FailureModel
from fault_tolerance.robot import mechanism as ft_mechanism

pin = pytest.importorskip("pinocchio")

ROBOTS = ("panda", "xarm7", "baxter")


@pytest.fixture
def panda(load_robot):
    """The Panda without meshes (the inertias and kinematics are the same)."""
    return load_robot("panda")


def _reduced(mech):
    """Oracle model: the full model with every non-analyzed joint locked, gravity off."""
    model = mech.model
    lock = [j for j in range(1, model.njoints) if j not in mech.joint_ids]
    return model, lock


def _tip_acceleration(mech, q, tau_analyzed):
    """Oracle: aba on the reduced model (v = 0, no gravity), then the tip frame acceleration.

    Returns (tip acceleration (6,) [linear; angular] in world axes at the tip point,
    joint accelerations (n,) in the mechanism's joint order).
    """
    model, lock = _reduced(mech)
    full = mech.configuration(q)
    rmodel = pin.buildReducedModel(model, lock, full)
    rmodel.gravity.setZero()
    rdata = rmodel.createData()
    rids = [rmodel.getJointId(name) for name in mech.joint_names]
    qr = np.zeros(rmodel.nq)
    for name, rid in zip(mech.joint_names, rids, strict=True):
        fj = model.joints[model.getJointId(name)]
        rj = rmodel.joints[rid]
        qr[rj.idx_q: rj.idx_q + rj.nq] = full[fj.idx_q: fj.idx_q + fj.nq]
    vi = np.array([rmodel.joints[r].idx_v for r in rids])
    tau = np.zeros(rmodel.nv)
    tau[vi] = tau_analyzed
    v0 = np.zeros(rmodel.nv)
    qdd = pin.aba(rmodel, rdata, qr, v0, tau)
    pin.forwardKinematics(rmodel, rdata, qr, v0, qdd)
    fid = ft_mechanism.frame_index(rmodel, mech.tip_frame)
    acc = pin.getFrameAcceleration(rmodel, rdata, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    return np.array(acc.vector), np.asarray(qdd)[vi]


def _random_q(mech, rng):
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    return rng.uniform(lo, hi)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("f", [1, 2])
def test_free_swinging_matches_forward_dynamics(robot, f, load_robot):
    """J qdd from aba with tau_F = 0 equals J_free qdd_-F (to 1e-9 relative)."""
    mech = load_robot(robot)
    rng = np.random.default_rng(13 + f)
    for _ in range(3):
        q = _random_q(mech, rng)
        J = mech.jacobian(q)
        M = mech.mass_matrix(q)
        failed = sorted(rng.choice(mech.n, size=f, replace=False).tolist())
        working = [k for k in range(mech.n) if k not in failed]
        tau = rng.normal(size=mech.n)
        tau[failed] = 0.0
        acc, qdd = _tip_acceleration(mech, q, tau)
        scale = max(1.0, float(np.abs(acc).max()))
        # the oracle's tip acceleration is J qdd (v = 0: no J-dot term)
        np.testing.assert_allclose(J @ qdd, acc, rtol=0, atol=1e-9 * scale)
        Jf = free_swinging_jacobian(J, M, failed)
        assert Jf.shape == (6, mech.n - f)
        np.testing.assert_allclose(Jf @ qdd[working], acc, rtol=0, atol=1e-9 * scale)
        # and the failed joints follow qdd_F = -M_FF^-1 M_F,-F qdd_-F
        rhs = M[np.ix_(failed, working)] @ qdd[working]
        pred = -np.linalg.solve(M[np.ix_(failed, failed)], rhs)
        np.testing.assert_allclose(qdd[failed], pred, rtol=0,
                                   atol=1e-9 * max(1.0, np.abs(qdd).max()))


def test_mass_matrix_is_the_locked_reduced_model(load_robot):
    """The analyzed block of crba equals crba of the model with the other joints locked."""
    mech = load_robot("baxter")  # 19 joints, 7 analyzed
    q = _random_q(mech, np.random.default_rng(1))
    model, lock = _reduced(mech)
    rmodel = pin.buildReducedModel(model, lock, mech.configuration(q))
    rdata = rmodel.createData()
    rids = [rmodel.getJointId(name) for name in mech.joint_names]
    qr = np.zeros(rmodel.nq)
    full = mech.configuration(q)
    for name, rid in zip(mech.joint_names, rids, strict=True):
        qr[rmodel.joints[rid].idx_q] = full[model.joints[model.getJointId(name)].idx_q]
    Mr = pin.crba(rmodel, rdata, qr)
    Mr = np.triu(Mr) + np.triu(Mr, 1).T
    vi = [rmodel.joints[r].idx_v for r in rids]
    np.testing.assert_allclose(mech.mass_matrix(q), Mr[np.ix_(vi, vi)], rtol=1e-12, atol=1e-12)


def test_batched_subsets_equal_one_at_a_time(panda):
    mech = panda
    q = _random_q(mech, np.random.default_rng(2))
    J, M = mech.jacobian(q), mech.mass_matrix(q)
    idx = ft.subsets(mech.n, 2)
    batch = free_swinging_jacobian(J, M, idx)
    assert batch.shape == (len(idx), 6, mech.n - 2)
    for k, sub in enumerate(idx):
        np.testing.assert_allclose(batch[k], free_swinging_jacobian(J, M, list(sub)), atol=1e-14)
    rho = free_swinging_rho(J, M, 2)
    w = np.prod(np.linalg.svd(J, compute_uv=False))
    direct = [np.sqrt(max(np.linalg.det(A @ A.T), 0)) / w for A in batch]
    np.testing.assert_allclose(rho, np.where(np.array(direct) < 1e-7, 0, direct), rtol=1e-9)
    # stacked configurations: (B, m, n), (B, n, n) -> (B, C)
    q2 = _random_q(mech, np.random.default_rng(3))
    Js = np.stack([J, mech.jacobian(q2)])
    Ms = np.stack([M, mech.mass_matrix(q2)])
    both = free_swinging_rho(Js, Ms, 2)
    np.testing.assert_allclose(both[0], rho)
    np.testing.assert_allclose(both[1], free_swinging_rho(Js[1], Ms[1], 2))


def _spd(rng, n):
    A = rng.normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1), st.integers(1, 4), st.integers(1, 3))
def test_decoupled_inertia_gives_locked_rho(seed, m, f):
    """M_F,-F = 0 (the failed joints are inertially decoupled): free == locked."""
    rng = np.random.default_rng(seed)
    n = m + f + int(rng.integers(0, 3))
    J = rng.normal(size=(m, n)) + np.eye(m, n)
    failed = np.sort(rng.choice(n, size=f, replace=False))
    working = np.setdiff1d(np.arange(n), failed)
    M = np.zeros((n, n))
    M[np.ix_(failed, failed)] = _spd(rng, f)
    M[np.ix_(working, working)] = _spd(rng, n - f)
    np.testing.assert_allclose(free_swinging_jacobian(J, M, failed), J[:, working], atol=1e-12)
    rho_free = free_swinging_rho(J, M, f, failed.reshape(1, f))[0]
    assert rho_free == pytest.approx(ft.relative_manipulability(J, failed.tolist()), abs=1e-9)
    # a diagonal M decouples every joint: the whole level equals the locked one
    D = np.diag(rng.uniform(0.1, 10, size=n))
    np.testing.assert_allclose(free_swinging_rho(J, D, f), ft.analyze(J, f).level(f).rho,
                               atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_free_rho_invariances(seed):
    """Task-frame rotation and a joint permutation (of J and M) leave free rho unchanged."""
    rng = np.random.default_rng(seed)
    m, n = 3, 6
    J = rng.normal(size=(m, n)) + np.eye(m, n)
    M = _spd(rng, n)
    R, _ = np.linalg.qr(rng.normal(size=(m, m)))
    np.testing.assert_allclose(free_swinging_rho(R @ J, M, 2), free_swinging_rho(J, M, 2),
                               rtol=1e-8, atol=1e-12)
    perm = rng.permutation(n)
    rho_p = free_swinging_rho(J[:, perm], M[np.ix_(perm, perm)], 1)
    np.testing.assert_allclose(rho_p, free_swinging_rho(J, M, 1)[perm], rtol=1e-8, atol=1e-12)
    # scaling M (another mass unit) changes nothing
    np.testing.assert_allclose(free_swinging_rho(J, 7.5 * M, 2), free_swinging_rho(J, M, 2),
                               rtol=1e-9, atol=1e-12)


def test_free_rho_can_exceed_one_and_is_zero_when_too_few_joints():
    J = np.array([[1.0, 1.0]])
    M = np.array([[1.0, -0.9], [-0.9, 1.0]])
    # qdd_2 = 0.9 qdd_1, so the tip acceleration is 1.9 qdd_1: w = 1.9 vs w(J) = sqrt 2
    assert free_swinging_rho(J, M, 1, np.array([[1]]))[0] == pytest.approx(1.9 / np.sqrt(2))
    J3 = np.eye(2, 3)
    assert np.all(free_swinging_rho(J3, np.eye(3), 2) == 0)


def test_free_input_errors():
    J = np.eye(2, 3)
    with pytest.raises(InputError, match="inertia matrix must be"):
        free_swinging_jacobian(J, np.eye(2), 0)
    with pytest.raises(InputError, match="symmetric"):
        free_swinging_jacobian(J, np.triu(np.ones((3, 3))), 0)
    with pytest.raises(InputError, match="positive definite"):
        free_swinging_jacobian(J, -np.eye(3), 0)
    with pytest.raises(InputError, match="distinct indices"):
        free_swinging_jacobian(J, np.eye(3), [1, 1])
    with pytest.raises(InputError, match="distinct indices"):
        free_swinging_jacobian(J, np.eye(3), 3)


@pytest.mark.parametrize("robot", ["table2-7r", "table1-gsp7", "eq11-jacobian"])
def test_mass_matrix_needs_inertias(robot, load_robot):
    mech = load_robot(robot)
    with pytest.raises(ModelError, match="no link masses or inertias"):
        mech.mass_matrix()


# ------------------------------------------------------------------- probabilities
probs = st.lists(st.floats(0, 1), min_size=1, max_size=8)


@settings(max_examples=80, deadline=None)
@given(probs)
def test_exactly_f_is_the_poisson_binomial_law(p):
    p = np.array(p)
    n = p.size
    dist = exactly_probabilities(p)
    by_sets = [set_probabilities(p, ft.subsets(n, f)).sum() if f else np.prod(1 - p)
               for f in range(n + 1)]
    np.testing.assert_allclose(dist, by_sets, atol=1e-12)
    assert dist.sum() == pytest.approx(1.0, abs=1e-12)
    assert dist @ np.arange(n + 1) == pytest.approx(p.sum(), abs=1e-12)  # mean = sum p_i


@settings(max_examples=60, deadline=None)
@given(st.floats(0.001, 0.999), st.integers(2, 8))
def test_equal_probabilities_binomial_identity(p, n):
    for f in range(n + 1):
        P = set_probabilities(np.full(n, p), ft.subsets(n, f)) if f else [(1 - p) ** n]
        assert np.sum(P) == pytest.approx(comb(n, f) * p**f * (1 - p) ** (n - f), rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(1e-4, 0.999))
def test_equal_probabilities_reproduce_the_mean(seed, p):
    """Equal p_i: the expected rho given f failures is the mean rho of eq. (27), 1e-12."""
    rng = np.random.default_rng(seed)
    m = int(rng.integers(1, 5))
    n = m + int(rng.integers(1, 4))
    J = rng.normal(size=(m, n)) + np.eye(m, n)
    rep = ft.analyze(J, max_failures=min(n, 3))
    pr = failure_probabilities(rep.levels, np.full(n, p), rep.joint_names)
    for lvl, plvl in zip(rep.levels, pr.levels, strict=True):
        assert abs(plvl.expected_rho - lvl.mean) <= 1e-12
        assert plvl.probability == pytest.approx(
            comb(n, lvl.f) * p**lvl.f * (1 - p) ** (n - lvl.f), rel=1e-12)


def _expected_by_enumeration(levels, p):
    """Oracle: E = P(empty) + sum_S P(S) rho(S), P(S) from its definition, set by set."""
    total = float(np.prod(1 - p))
    for lvl in levels:
        for sub, rho in zip(lvl.subsets, lvl.rho, strict=True):
            s = set(sub.tolist())
            total += rho * np.prod([p[i] if i in s else 1 - p[i] for i in range(len(p))])
    return total


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_importance_is_the_drop_when_p_doubles(seed):
    rng = np.random.default_rng(seed)
    m, n = 2, 5
    J = rng.normal(size=(m, n)) + np.eye(m, n)
    rep = ft.analyze(J, max_failures=3)
    p = rng.uniform(0, 0.5, size=n)
    pr = failure_probabilities(rep.levels, p, rep.joint_names)
    assert pr.expected_rho == pytest.approx(_expected_by_enumeration(rep.levels, p), abs=1e-12)
    for i in range(n):
        doubled = p.copy()
        doubled[i] *= 2
        drop = pr.expected_rho - _expected_by_enumeration(rep.levels, doubled)
        assert pr.importance[i] == pytest.approx(drop, abs=1e-12)
        h = 1e-6
        up, down = p.copy(), p.copy()
        up[i] += h
        down[i] -= h
        fd = (_expected_by_enumeration(rep.levels, up)
              - _expected_by_enumeration(rep.levels, down)) / (2 * h)
        assert pr.gradient[i] == pytest.approx(fd, abs=1e-7)


def test_keep_probability_by_enumeration(load_robot):
    rep = ft.analyze(load_robot("table4-8r").jacobian(), max_failures=2)
    p = np.linspace(0.01, 0.2, 8)
    rho_min = 0.3
    pr = failure_probabilities(rep.levels, p, rep.joint_names, rho_min=rho_min)
    kept = np.prod(1 - p)
    for lvl in rep.levels:
        for sub, rho in zip(lvl.subsets, lvl.rho, strict=True):
            if rho >= rho_min:
                kept += np.prod([p[i] if i in sub else 1 - p[i] for i in range(8)])
    assert pr.keep_probability == pytest.approx(kept, abs=1e-14)
    beyond = sum(
        np.prod([p[i] if i in c else 1 - p[i] for i in range(8)])
        for f in range(3, 9) for c in itertools.combinations(range(8), f)
    )
    assert pr.beyond_probability == pytest.approx(beyond, abs=1e-14)
    # default threshold: half the bound of each level
    default = failure_probabilities(rep.levels, p, rep.joint_names)
    assert [lvl.rho_min for lvl in default.levels] == pytest.approx(
        [0.5 * lvl.bound for lvl in rep.levels])


def test_probability_errors():
    rep = ft.analyze(np.eye(2, 4))
    with pytest.raises(InputError, match="3 failure probabilities for 4 joints"):
        failure_probabilities(rep.levels, [0.1, 0.1, 0.1], rep.joint_names)
    with pytest.raises(InputError, match=r"in \[0, 1\]; got 1.5 for q2"):
        failure_probabilities(rep.levels, [0.1, 1.5, 0.1, 0.1], rep.joint_names)
    with pytest.raises(InputError, match=r"in \[0, 1\]"):
        failure_probabilities(rep.levels, [0.1, np.nan, 0.1, 0.1], rep.joint_names)
    with pytest.raises(InputError, match="rho_min"):
        failure_probabilities(rep.levels, [0.1] * 4, rep.joint_names, rho_min=-1)


def test_one_probability_for_every_joint_only_where_asked():
    """Audit 39 U item 3: the one check of every --failure-probability and of ft.ftw; one
    number for all joints with ``one_for_all`` (the commands' option), else one per joint."""
    from fault_tolerance.failures import check_probabilities

    names = ("a", "b", "c")
    assert check_probabilities(0.1, 3, names, one_for_all=True).tolist() == [0.1] * 3
    assert check_probabilities([0.2], 3, names, one_for_all=True).tolist() == [0.2] * 3
    assert check_probabilities([0, 0, 0], 3, names, one_for_all=True).tolist() == [0.0] * 3
    with pytest.raises(InputError) as e:
        check_probabilities(1.5, 3, names, one_for_all=True)
    assert str(e.value) == "failure probabilities must be in [0, 1]; got 1.5 for every joint"
    assert e.value.parameter == "failure_probability"
    with pytest.raises(InputError, match=r"^2 failure probabilities for 3 joints \(a, b, c\); "
                       r"give one per joint \(or one for every joint\)$"):
        check_probabilities([0.1, 0.2], 3, names, one_for_all=True)
    with pytest.raises(InputError, match=r"^1 failure probabilities for 3 joints \(a, b, c\); "
                       "give one per joint$"):
        check_probabilities(0.1, 3, names)


def test_ftw_checks_its_failure_probability_with_the_shared_check():
    """ft.ftw had a checker of its own (workspaces.completion.check_probabilities) with its
    own messages; it now uses failures.check_probabilities (one number for every joint)."""
    from tests.helpers import DATA

    arm, kw = str(DATA / "planar3r-equal.csv"), dict(task="planar-position",
                                                     tasks=[[1.5, 0.0]])
    with pytest.raises(InputError) as e:
        ft.ftw(arm, "-2:2,0:3,-1:1", failure_probability=[0.1, 1.5, 0.1], **kw)
    assert str(e.value) == "failure probabilities must be in [0, 1]; got 1.5 for joint2"
    one = ft.ftw(arm, "-2:2,0:3,-1:1", failure_probability=0.1, **kw).completion
    each = ft.ftw(arm, "-2:2,0:3,-1:1", failure_probability=[0.1] * 3, **kw).completion
    assert one.probabilities.tolist() == [0.1] * 3
    assert one.probability == each.probability


def test_complex_probabilities_are_refused_not_cast():
    # an array with imaginary parts was cast to its real part (a ComplexWarning only): the
    # expected rho was that of p = 0.1 while p + 0.9j was asked for
    J = np.random.default_rng(1).normal(size=(3, 5))
    p = np.full(5, 0.1)
    assert analyze_failures(J, 1, probabilities=p).locked_probabilities.expected_rho == \
        pytest.approx(0.78288690184133)
    with pytest.raises(InputError, match="^failure probabilities must be real; got complex"):
        analyze_failures(J, 1, probabilities=p + 0.9j)
    with pytest.raises(InputError, match="^failure probabilities must be real") as e:
        FailureModel(probabilities=tuple(p + 0.5j))
    assert e.value.parameter == "probabilities"


@pytest.mark.parametrize("which", ["J", "M"])
def test_free_swinging_refuses_complex_input(which):
    # the imaginary part was dropped: the same rho as for the real matrices
    J = np.random.default_rng(1).normal(size=(3, 5))
    M = np.eye(5)
    J, M = (J + 1j, M) if which == "J" else (J, M + 1j * np.ones((5, 5)))
    what = "the Jacobian" if which == "J" else "the inertia matrix"
    for call in (lambda: free_swinging_rho(J, M, 1), lambda: free_swinging_jacobian(J, M, 1)):
        with pytest.raises(InputError, match=f"^{what} must be real; got complex values$"):
            call()


# ------------------------------------------------------------------- the report
def test_analyze_failures_modes(panda):
    mech = panda
    q = _random_q(mech, np.random.default_rng(5))
    J, M = mech.jacobian(q), mech.mass_matrix(q)
    locked = ft.analyze(J, 2, mech.joint_names)
    default = analyze_failures(J, 2, mech.joint_names)
    assert default.free is None and default.probabilities is None
    d = default.to_dict()
    assert d["failure_mode"] == "locked" and d["probabilities"] is None
    assert {k: v for k, v in d.items() if k not in ("failure_mode", "probabilities")} == (
        locked.to_dict())
    both = analyze_failures(J, 2, mech.joint_names, mass_matrix=M, failure_mode="both",
                            probabilities=[0.01, 0.01, 0.01, 0.1, 0.01, 0.01, 0.01])
    np.testing.assert_allclose(both.free[1].rho, free_swinging_rho(J, M, 2))
    d = both.to_dict()
    assert d["failures"] == locked.to_dict()["failures"]
    assert d["free_swinging"]["failures"][0]["worst"] == both.free[0].worst
    assert set(d["probabilities"]) == {"p", "locked", "free"}
    free = analyze_failures(J, 2, mech.joint_names, mass_matrix=M, failure_mode="free").to_dict()
    assert free["failures"][1]["indices"][0]["rho"] == pytest.approx(both.free[1].rho[0])
    with pytest.raises(InputError, match="needs the joint-space inertia matrix"):
        analyze_failures(J, 2, failure_mode="free")
    with pytest.raises(InputError, match="unknown failure mode"):
        analyze_failures(J, 2, failure_mode="swinging")


def test_singular_jacobian_gives_nan_rows():
    rng = np.random.default_rng(4)
    good = rng.normal(size=(3, 5))
    bad = good.copy()
    bad[2] = bad[0] + bad[1]  # rank 2
    M = _spd(rng, 5)
    rho = free_swinging_rho(np.stack([good, bad]), np.stack([M, M]), 1)
    assert np.all(np.isfinite(rho[0])) and np.all(np.isnan(rho[1]))
    np.testing.assert_allclose(rho[0], free_swinging_rho(good, M, 1))


def _planar_dh(tmp_path, masses, lengths, izz, name="planar"):
    rows = "\n".join(f"0,{a},0,0,{m},{a / 2},0,0,{i}" for m, a, i in
                     zip(masses, lengths, izz, strict=True))
    path = tmp_path / f"{name}.csv"
    path.write_text("# convention: standard\nalpha,a,theta,d,mass,com_x,com_y,com_z,inertia_zz\n"
                    + rows + "\n")
    return path


def test_dh_inertia_columns_give_the_textbook_two_link_mass_matrix(tmp_path):
    """Planar 2R arm, links of length l_i with the COM at l_i / 2 (Spong's M(q))."""
    m1, m2, l1, l2, i1, i2 = 2.0, 1.5, 0.8, 0.6, 0.05, 0.03
    mech = ft.load(str(_planar_dh(tmp_path, [m1, m2], [l1, l2], [i1, i2])))
    c1, c2 = l1 / 2, l2 / 2
    for q2 in (0.0, 0.7, -2.1):
        c = np.cos(q2)
        expected = np.array([
            [m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * c) + i1 + i2,
             m2 * (c2**2 + l1 * c2 * c) + i2],
            [m2 * (c2**2 + l1 * c2 * c) + i2, m2 * c2**2 + i2],
        ])
        np.testing.assert_allclose(mech.mass_matrix([0.4, q2]), expected, rtol=1e-12)


def test_dh_free_swinging_cli_and_oracle(tmp_path, run_cli):
    path = _planar_dh(tmp_path, [2.0, 1.5, 1.0, 0.5], [0.8, 0.6, 0.5, 0.3],
                      [0.05, 0.03, 0.02, 0.01])
    mech = ft.load(str(path), task="planar")
    q = np.array([0.3, 0.8, -0.6, 1.1])
    J, M = mech.jacobian(q), mech.mass_matrix(q)
    tau = np.array([0.7, -0.2, 0.0, 0.4])  # joint 3 free
    acc, qdd = _tip_acceleration(mech, q, tau)
    planar = acc[list(mech.task_rows)]
    np.testing.assert_allclose(free_swinging_jacobian(J, M, 2) @ qdd[[0, 1, 3]], planar,
                               atol=1e-12 * max(1, np.abs(planar).max()))
    code, out, err = run_cli("analyze", str(path), "--task", "planar", "--q",
                             ",".join(map(str, q)), "--failure-mode", "free", "--json")
    assert code == 0, err
    import json

    got = [i["rho"] for i in json.loads(out)["failures"][0]["indices"]]
    np.testing.assert_allclose(got, free_swinging_rho(J, M, 1), rtol=1e-12)


def test_dh_inertia_errors(tmp_path, run_cli):
    path = tmp_path / "bad.csv"
    path.write_text("alpha,a,theta,d,com_x\n0,1,0,0,0.5\n0,1,0,0,0.5\n")
    code, _, err = run_cli("analyze", str(path))
    assert code == 2 and "column 'com_x' needs a 'mass' column" in err
    path.write_text("alpha,a,theta,d,mass\n0,1,0,0,0\n0,1,0,0,1\n")
    code, _, err = run_cli("analyze", str(path))
    assert code == 2 and "mass must be > 0 kg" in err
    path.write_text("alpha,a,theta,d,mass,inertia_xx\n0,1,0,0,1,-1\n0,1,0,0,1,0\n")
    code, _, err = run_cli("analyze", str(path))
    assert code == 2 and "positive semi-definite" in err


def test_mass_matrices_batch(load_robot):
    mech = load_robot("xarm7")
    rng = np.random.default_rng(9)
    qs = np.stack([_random_q(mech, rng) for _ in range(3)])
    Ms = mech.mass_matrices(qs)
    assert Ms.shape == (3, 7, 7)
    for q, M in zip(qs, Ms, strict=True):
        np.testing.assert_array_equal(M, mech.mass_matrix(q))
        assert np.allclose(M, M.T) and np.linalg.eigvalsh(M)[0] > 0
    with pytest.raises(ModelError):
        load_robot("table2-7r").mass_matrices(np.zeros((2, 7)))


@pytest.mark.parametrize("robot", ROBOTS)
def test_free_last_joint_is_exactly_critical(robot, load_robot):
    """tau_n = s_n^T I_n a_n = 0 constrains the tip link's acceleration: rank 5, rho = 0.

    Also a precision check: the index of an exact zero stays at rounding level (a Gram
    determinant would leave about sqrt(eps) and miss the ZERO_TOL cut).
    """
    mech = load_robot(robot)
    rng = np.random.default_rng(21)
    qs = np.stack([_random_q(mech, rng) for _ in range(40)])
    rho = free_swinging_rho(mech.jacobians(qs), mech.mass_matrices(qs), 1)
    assert np.all(rho[:, -1] == 0.0)
    assert np.all(rho[:, :-1] > 0)


@pytest.mark.parametrize("robot", ["panda", "table2-7r"])
def test_expected_single_objective_gradient(robot, load_robot):
    """E1 = sum_i w_i rho_i: value against analyze(), gradient against central differences."""
    from fault_tolerance.failures.objectives import expected_single

    mech = load_robot(robot)
    rng = np.random.default_rng(17)
    q = np.clip(mech.q0 + rng.uniform(-0.4, 0.4, mech.n), mech.lower, mech.upper)
    p = rng.uniform(0.01, 0.2, mech.n)
    value, grad = expected_single(mech, q, p)
    rep = ft.analyze(mech.jacobian(q), 1)
    ref = failure_probabilities(rep.levels, p, rep.joint_names).levels[0].expected_rho
    assert value == pytest.approx(ref, abs=1e-12)
    h = 1e-6
    fd = np.array([(expected_single(mech, q + h * e, p)[0]
                    - expected_single(mech, q - h * e, p)[0]) / (2 * h) for e in np.eye(mech.n)])
    np.testing.assert_allclose(grad, fd, atol=1e-6)


def test_length_scale_scales_the_inertia_consistently(load_robot):
    """Prismatic joints in units of L: J' = J S and M' = S M S, so J'_free = J_free S_-F."""
    mech = load_robot("tiago_no_hand")  # torso_lift_joint is prismatic
    assert "prismatic" in mech.joint_types
    q = mech.q0
    scaled = mech.with_length_scale(0.25)
    S = np.where(np.array(mech.joint_types) == "prismatic", 0.25, 1.0)
    M, Ms = mech.mass_matrix(q), scaled.mass_matrix(q)
    np.testing.assert_allclose(Ms, M * np.outer(S, S), rtol=1e-14)
    Jf = free_swinging_jacobian(mech.jacobian(q), M, [2])
    Jfs = free_swinging_jacobian(scaled.jacobian(q), Ms, [2])
    np.testing.assert_allclose(Jfs, Jf * np.delete(S, 2), rtol=1e-12, atol=1e-14)


def test_mass_matrix_derivative_with_a_length_scale(load_robot):
    """dM/dq of S M S (q in metres) against central differences, prismatic torso included."""
    from fault_tolerance.failures.gradients import mass_matrix_derivative

    mech = load_robot("tiago_no_hand").with_length_scale(0.25)
    q = np.clip(mech.q0 + np.random.default_rng(8).uniform(-0.3, 0.3, mech.n), mech.lower,
                mech.upper)
    M, dM = mass_matrix_derivative(mech, q)
    h = 1e-6
    fd = np.stack([(mech.mass_matrix(q + h * e) - mech.mass_matrix(q - h * e)) / (2 * h)
                   for e in np.eye(mech.n)], -1)
    np.testing.assert_allclose(dM, fd, atol=1e-7 * max(1.0, np.abs(fd).max()))
    assert np.abs(dM[0]).max() > 0  # the prismatic row moves


def test_free_levels_count_ties_and_name_the_first():
    """eq. (12)'s Jacobian in a rotated frame with M = I: rounding breaks the exact ties of
    the free-swinging index; the level counts them and names the first (as locked levels)."""
    from scipy.stats import special_ortho_group

    from fault_tolerance.failures.report import free_levels

    J = special_ortho_group.rvs(6, random_state=2) @ ft.load("eq12-jacobian").jacobian()
    for lvl in free_levels(J, np.eye(8), 2, [f"j{i}" for i in range(8)]):
        tied = np.flatnonzero(lvl.rho <= lvl.rho.min() + 1e-12)
        assert tied.size > 1 and lvl.worst_ties == tied.size
        assert lvl.worst_subset == tuple(lvl.subsets[tied[0]])
        assert lvl.worst == lvl.rho.min() and lvl.to_dict()["worst_ties"] == tied.size


@pytest.mark.slow  # loads a robot (~0.5 s)
def test_the_report_documents_the_call_that_adds_the_robot():
    # Report.to_document's docstring named ft.analyze_mechanism(...).to_document(mech, q),
    # a TypeError (a Report takes no mechanism): the documented call is the one that works
    doc = ft.Report.to_document.__doc__
    assert "analyze_mechanism(...).to_document(mech, q)" not in doc
    call = "ft.analyze_failures(mech.jacobian(q), K, mech.joint_names).to_document(mech, q)"
    assert call in " ".join(doc.split())
    mech = ft.load("planar4r", task="planar-position")
    q, K = np.array([0.1, 0.2, 0.3, 0.4]), 1
    full = eval(call, {"ft": ft, "mech": mech, "q": q, "K": K})
    bare = ft.analyze_mechanism(mech, q, max_failures=K).to_document()
    assert (full["robot"], full["task"], full["q"]) == ("planar4r", "planar-position",
                                                         q.tolist())
    assert full["schema"] == bare["schema"] and full["failures"] == bare["failures"]

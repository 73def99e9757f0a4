"""Real robots through Pinocchio: chains, columns, frames, tasks, cross-checked by deletion."""

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import fault_tolerance as ft
from tests.helpers import DATA, ROOT
from tests.oracles import all_rho_by_deletion

PLANAR = DATA / "planar4_continuous.urdf"


def random_q(mech, rng):
    lo = np.where(np.isfinite(mech.lower), mech.lower, -np.pi)
    hi = np.where(np.isfinite(mech.upper), mech.upper, np.pi)
    return rng.uniform(lo, hi)


def fd_position_jacobian(mech, q, h=1e-6):
    cols = []
    for k in range(mech.n):
        dq = np.zeros(mech.n)
        dq[k] = h
        plus, minus = mech.tip_pose(q + dq), mech.tip_pose(q - dq)
        cols.append((plus.translation - minus.translation) / (2 * h))
    return np.array(cols).T


@pytest.mark.parametrize(
    "name, tip, joints",
    [
        ("panda", None, [f"panda_joint{i}" for i in range(1, 8)]),
        ("baxter", None, ["left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1",
                          "left_w2"]),
        ("baxter", "right_gripper", ["right_s0", "right_s1", "right_e0", "right_e1", "right_w0",
                                     "right_w1", "right_w2"]),
        ("xarm7", None, [f"joint{i}" for i in range(1, 8)]),
    ],
)
def test_arm_chains_and_rho_cross_check(name, tip, joints):
    mech = ft.load(name, tip=tip, geometry=False)
    assert list(mech.joint_names) == joints  # fingers, head and the other arm excluded
    assert mech.source == "example-robot-data" and mech.n == 7 and mech.m == 6
    rng = np.random.default_rng(7)
    for _ in range(3):
        q = random_q(mech, rng)
        J = mech.jacobian(q)
        np.testing.assert_allclose(J[:3], fd_position_jacobian(mech, q), atol=1e-6)
        rep = ft.analyze(J, joint_names=mech.joint_names)
        np.testing.assert_allclose(rep.level(1).rho ** 2, all_rho_by_deletion(J, 1) ** 2,
                                   atol=1e-10)
        assert rep.level(1).sum_squares == pytest.approx(1.0, abs=1e-9)


def test_panda_urdf_file_same_as_robot_data():
    erd = ft.load("panda", geometry=False)
    urdf = ft.load(erd.urdf_path, geometry=False)
    assert urdf.source == "urdf" and urdf.joint_names == erd.joint_names
    assert urdf.tip_frame == "panda_hand_tcp"
    q = np.array([0.1, -0.4, 0.2, -2.1, 0.3, 1.7, 0.5])
    np.testing.assert_allclose(urdf.jacobian(q), erd.jacobian(q), atol=1e-12)
    assert np.isfinite(urdf.lower).all() and (urdf.lower < urdf.upper).all()


def test_explicit_joints_and_tip():
    mech = ft.load("panda", tip="panda_link8", joints=["panda_joint7", "panda_joint1",
                                                         "panda_joint2", "panda_joint3",
                                                         "panda_joint4", "panda_joint5",
                                                         "panda_joint6"], geometry=False)
    assert mech.joint_names[0] == "panda_joint7"
    ref = ft.load("panda", tip="panda_link8", geometry=False)
    q_ref = np.array([0.1, -0.4, 0.2, -2.1, 0.3, 1.7, 0.5])
    q = np.r_[q_ref[6], q_ref[:6]]
    np.testing.assert_allclose(mech.jacobian(q), ref.jacobian(q_ref)[:, [6, 0, 1, 2, 3, 4, 5]],
                               atol=1e-12)


def test_continuous_joints_planar_arm():
    mech = ft.load(PLANAR, task="planar", geometry=False)
    assert mech.joint_types == ("continuous",) * 4
    assert mech.model.nq == 8 and mech.model.nv == 4
    assert mech.tip_frame == "tool" and (mech.n, mech.m) == (4, 3)
    q = np.array([0.3, 0.5, -0.4, 0.9])
    full = mech.configuration(q)
    np.testing.assert_allclose(full[:2], [np.cos(0.3), np.sin(0.3)])
    J = mech.jacobian(q)
    np.testing.assert_allclose(J[:2], fd_position_jacobian(mech, q)[:2], atol=1e-6)
    np.testing.assert_allclose(J[2], 1.0)  # every joint turns the yaw
    rep = ft.analyze(J, max_failures=2)
    np.testing.assert_allclose(rep.level(2).rho ** 2, all_rho_by_deletion(J, 2) ** 2, atol=1e-10)
    assert np.all(mech.periodic)
    with pytest.raises(ft.NotRedundantError, match="task='planar'"):
        ft.analyze_mechanism(mech.with_task("spatial"), q)


def test_spatial_rho_independent_of_reference_frame_and_tip_point():
    mech = ft.load("panda", geometry=False)
    q = np.array([0.4, -0.3, 0.2, -1.9, -0.3, 1.5, 0.9])
    reps = [ft.analyze(mech.jacobian(q, reference=ref), max_failures=1).level(1).rho
            for ref in ("local_world_aligned", "world", "local")]
    np.testing.assert_allclose(reps[1], reps[0], atol=1e-10)
    np.testing.assert_allclose(reps[2], reps[0], atol=1e-10)
    other_tip = ft.load("panda", tip="panda_link7", geometry=False)
    np.testing.assert_allclose(ft.analyze(other_tip.jacobian(q)).level(1).rho, reps[0],
                               atol=1e-10)
    # ...whereas the position task depends on the tip point
    pos = ft.load("panda", task="position", geometry=False)
    pos7 = ft.load("panda", task="position", tip="panda_link7", geometry=False)
    a = ft.analyze(pos.jacobian(q), max_failures=1).level(1).rho
    b = ft.analyze(pos7.jacobian(q), max_failures=1).level(1).rho
    assert np.abs(a - b).max() > 1e-3


def test_task_rows():
    mech = ft.load("panda", geometry=False)
    q = np.array([0.4, -0.3, 0.2, -1.9, -0.3, 1.5, 0.9])
    J6 = mech.jacobian(q)

    def task(name):
        return ft.load("panda", task=name, geometry=False)

    np.testing.assert_allclose(task("position").jacobian(q), J6[:3])
    np.testing.assert_allclose(task("orientation").jacobian(q), J6[3:])
    with pytest.raises(ft.InputError, match="planar task needs a planar arm.*panda_joint2"):
        task("planar")  # its planar angle is not the integral of the z rotation row
    arm = ft.load("planar4r", geometry=False)
    np.testing.assert_allclose(ft.load("planar4r", task="planar").jacobian(q[:4]),
                               arm.jacobian(q[:4])[[0, 1, 5]])
    rep = ft.analyze(task("position").jacobian(q), max_failures=4)
    assert rep.r == 4 and rep.level(4).sum_squares == pytest.approx(1.0)


def test_floating_base_held_fixed_and_continuous_joints_pr2():
    mech = ft.load("pr2", geometry=False)
    assert mech.model.joints[1].shortname() == "JointModelFreeFlyer"
    assert all(mech.model.joints[j].nv == 1 for j in mech.joint_ids)
    assert mech.joint_names[0] == "torso_lift_joint" and mech.n == 8
    assert "continuous" in mech.joint_types  # forearm and wrist roll: nq = 2, nv = 1
    rng = np.random.default_rng(0)
    q = random_q(mech, rng)
    J = mech.jacobian(q)
    np.testing.assert_allclose(J[:3], fd_position_jacobian(mech, q), atol=1e-6)
    rep = ft.analyze(J, max_failures=2, joint_names=mech.joint_names)
    np.testing.assert_allclose(rep.level(2).rho ** 2, all_rho_by_deletion(J, 2) ** 2, atol=1e-10)
    np.testing.assert_allclose(mech.configuration(q)[:7], mech.base_q[:7])  # base unchanged


def test_pinocchio_version_pitfall_getframeid():
    mech = ft.load("panda", geometry=False)
    assert mech.model.getFrameId("no_such") == mech.model.nframes  # why we check existFrame
    with pytest.raises(ft.FrameNotFound) as e:
        ft.load("panda", tip="no_such", geometry=False)
    assert "panda_hand_tcp" in e.value.frames
    assert pin.__version__


def test_duplicate_frame_names_z1():
    """z1 has a joint frame and a body frame named alike; getFrameId would raise."""
    mech = ft.load("z1", task="position", geometry=False)
    assert mech.tip_frame == "gripperStator" and mech.n == 6
    assert mech.model.frames[mech.frame_id].type == pin.FrameType.BODY
    J = mech.jacobian([0.1, 0.5, -0.6, 0.3, 0.2, 0.4])
    rep = ft.analyze(J, max_failures=2)
    np.testing.assert_allclose(rep.level(2).rho ** 2, all_rho_by_deletion(J, 2) ** 2, atol=1e-10)


def test_the_repository_robot_links_resolve_to_the_package_data():
    import fault_tolerance

    repo = ROOT / "robots"
    data = Path(fault_tolerance.__file__).parent / "robot" / "data"
    links = sorted(repo.glob("*.csv"))
    assert links
    for link in links:
        assert link.exists(), f"{link.name} is a broken link"
        assert link.read_bytes() == (data / link.name).read_bytes()

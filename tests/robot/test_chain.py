"""The analyzed chain is what the user means: mimic joints, default tips, warnings, input checks."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.robot.loaders.urdf import default_tip, is_gripper_joint, name_words

AXES = ("0 0 1", "0 1 0", "0 0 1", "0 1 0", "0 0 1", "0 1 0", "0 0 1", "0 1 0")


def chain_urdf(path, n=8, mimic=None, extra="", tip_links=()):
    """A serial URDF j1..jn (alternating z/y axes); ``mimic`` = (joint, master, mult, offset)."""
    links = "".join(f'<link name="l{i}"/>' for i in range(n + 1))
    links += "".join(f'<link name="{name}"/>' for name, _ in tip_links)
    joints = ""
    for i in range(1, n + 1):
        tag = ""
        if mimic and mimic[0] == f"j{i}":
            tag = f'<mimic joint="{mimic[1]}" multiplier="{mimic[2]}" offset="{mimic[3]}"/>'
        joints += (
            f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
            f'<origin xyz="0.1 0.02 0.3" rpy="0.1 0.2 0.3"/><axis xyz="{AXES[(i - 1) % 8]}"/>'
            f'<limit lower="-3" upper="3" effort="1" velocity="1"/>{tag}</joint>'
        )
    for name, parent in tip_links:
        joints += (
            f'<joint name="{name}_joint" type="fixed"><parent link="{parent}"/>'
            f'<child link="{name}"/><origin xyz="0 0 0.1"/></joint>'
        )
    path.write_text(f'<robot name="chain">{links}{joints}{extra}</robot>')
    return path


@pytest.fixture(scope="module")
def mimic_urdf(tmp_path_factory):
    return chain_urdf(tmp_path_factory.mktemp("mimic") / "mimic8.urdf",
                      mimic=("j8", "j6", 2.0, 0.1))


def test_mimic_joint_follows_its_master(mimic_urdf, tmp_path):
    mech = ft.load(mimic_urdf)
    assert mech.joint_names == tuple(f"j{i}" for i in range(1, 8))
    assert (mech.n, mech.m, mech.r) == (7, 6, 1)
    # Oracle: the same chain with j8 independent; j8 = 2 j6 + 0.1, so column j6 of the
    # coupled Jacobian is J6 + 2 J8 (chain rule) and the other columns are unchanged.
    free = ft.load(chain_urdf(tmp_path / "free8.urdf"))
    assert free.n == 8
    q = np.linspace(-0.4, 0.8, 7)
    J = mech.jacobian(q)
    Jf = free.jacobian(np.r_[q, 2 * q[5] + 0.1])
    expected = Jf[:, :7].copy()
    expected[:, 5] += 2.0 * Jf[:, 7]
    np.testing.assert_allclose(J, expected, atol=1e-12)
    np.testing.assert_allclose(mech.tip_positions(q[None])[0],
                               free.tip_positions(np.r_[q, 2 * q[5] + 0.1][None])[0], atol=1e-12)


def test_mimic_joint_is_not_a_column(mimic_urdf, run_cli):
    code, out, err = run_cli("analyze", str(mimic_urdf), "--json")
    assert code == 0, err
    import json

    data = json.loads(out)
    assert data["n"] == 7 and data["r"] == 1
    assert "j8" not in data["joints"]
    code, out, err = run_cli("analyze", str(mimic_urdf), "--joints", "j1,j2,j3,j4,j5,j6,j8")
    assert code == 2 and out == ""
    assert err.startswith("error: joint 'j8' is a mimic joint")


def test_mimic_of_a_missing_joint_is_an_error(tmp_path, run_cli):
    path = chain_urdf(tmp_path / "bad.urdf", mimic=("j8", "nope", 1.0, 0.0))
    with pytest.raises(ft.ModelError, match="joint 'j8' mimics joint 'nope'"):
        ft.load(path)
    code, out, err = run_cli("analyze", str(path))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("error: joint 'j8' mimics joint 'nope'")
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("name", "words", "gripper"),
    [
        ("left_knee_joint", ["left", "knee", "joint"], False),
        ("jointGripper", ["joint", "gripper"], True),
        ("bravo_finger2_joint", ["bravo", "finger", "joint"], True),
        ("Right_GRIPPER_X2", ["right", "gripper", "x"], True),
        ("panda_joint7", ["panda", "joint"], False),
        ("left_hand_index_0_joint", ["left", "hand", "index", "joint"], True),
        ("wrist_roll", ["wrist", "roll"], False),
    ],
)
def test_gripper_joint_names(name, words, gripper):
    assert name_words(name) == words
    assert is_gripper_joint(name) is gripper


def test_ee_link_pattern_needs_a_separator(tmp_path):
    # "*ee_link" used to match "knee_link": a knee is not an end effector.
    path = chain_urdf(tmp_path / "knee.urdf", n=7,
                      tip_links=(("knee_link", "l2"), ("arm_ee_link", "l7")))
    mech = ft.load(path)
    assert mech.tip_frame == "arm_ee_link" and mech.n == 7


def test_default_tip_stops_before_the_gripper(tmp_path):
    # j7 is named like a jaw joint: the arm is j1..j6 and the tip the body it is mounted on.
    text = chain_urdf(tmp_path / "g.urdf", n=7).read_text()
    text = text.replace('name="j7"', 'name="jaw_joint"').replace('name="l7"', 'name="jaw"')
    text = text.replace('<child link="l7"/>', '<child link="jaw"/>')
    (tmp_path / "g.urdf").write_text(text)
    mech = ft.load(tmp_path / "g.urdf")
    assert mech.tip_frame == "l6"
    assert mech.joint_names == tuple(f"j{i}" for i in range(1, 7))
    # An explicit tip is taken as given.
    assert ft.load(tmp_path / "g.urdf", tip="jaw").n == 7


def test_joints_off_the_tip_chain_warn(mimic_urdf, run_cli):
    with pytest.warns(ft.errors.FaultToleranceWarning, match="joint j5 does not move the tip"):
        mech = ft.load(mimic_urdf, tip="l3", joints=["j1", "j2", "j3", "j5"])
    assert np.all(mech.jacobian(np.zeros(4))[:, 3] == 0)
    code, out, err = run_cli("analyze", str(mimic_urdf), "--tip", "l4",
                             "--joints", "j1,j2,j3,j4,j5,j6,j7", "--failures", "1")
    # Three joints beyond l4: the warning names them; the analysis still runs (n = 7).
    assert "warning: joints j5, j6, j7 do not move the tip frame 'l4'" in err
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ft.load(mimic_urdf, tip="l8", joints=["j1", "j2", "j3", "j4", "j5", "j6", "j7"])


def test_joints_naming_a_floating_or_fixed_joint_say_what_it_is(tmp_path, run_cli):
    """--joints with the floating base said "unknown joint 'float'", though it exists."""
    extra = ('<link name="world"/><joint name="float" type="floating"><parent link="world"/>'
             '<child link="l0"/></joint>')
    path = chain_urdf(tmp_path / "float7.urdf", n=7, extra=extra, tip_links=[("tool", "l7")])
    valid = "j1, j2, j3, j4, j5, j6, j7"
    with pytest.raises(ft.InputError) as info:
        ft.load(path, joints=["float", "j1", "j2", "j3", "j4", "j5", "j6"])
    assert str(info.value) == (
        "joint 'float' is a floating joint (6 degrees of freedom, FreeFlyer), which cannot be "
        "analyzed: it is held fixed at the nominal configuration; the 1-DoF joints that can "
        f"be analyzed: {valid}")
    code, out, err = run_cli("analyze", str(path), "--joints", "tool_joint,j1,j2,j3,j4,j5,j6")
    assert code == 2 and out == ""
    assert err == ("error: joint 'tool_joint' is a fixed joint: it does not move, so it cannot "
                   f"fail; the 1-DoF joints that can be analyzed: {valid}\n")
    with pytest.raises(ft.JointNotFound, match=f"unknown joint 'universe'; valid joints: {valid}"):
        ft.load(path, joints=["universe", "j1"])


def test_missing_package_dir_is_an_error(mimic_urdf, tmp_path, run_cli):
    missing = tmp_path / "no-such-dir"
    with pytest.raises(ft.InputError, match="does not exist"):
        ft.load(mimic_urdf, package_dirs=[str(missing)])
    code, out, err = run_cli("analyze", str(mimic_urdf), "--package-dir", str(missing))
    assert (code, out) == (2, "")
    assert err == f"error: package directory {str(missing)!r} does not exist\n"
    afile = tmp_path / "file.txt"
    afile.write_text("x")
    code, out, err = run_cli("analyze", "table2-7r", "--package-dir", str(afile))
    assert code == 2 and "is not a directory" in err


@pytest.mark.parametrize("q", ["0,,0,0,0,0,0", "0,0,0,0,0,0,", ",0,0,0,0,0,0", "0, ,0,0,0,0,0"])
def test_empty_q_field_is_an_error(q, run_cli):
    code, out, err = run_cli("analyze", "table2-7r", "--q", q)
    assert (code, out) == (2, "")
    assert err.startswith("error: --q has an empty value") and q in err
    assert err.count("\n") == 1


def test_text_output_names_tip_and_joints(run_cli):
    code, out, err = run_cli("analyze", "table4-8r", "--failures", "1")
    assert code == 0, err
    line = out.splitlines()[1]
    assert line == ("tip frame tip; analyzed joints (8): joint1, joint2, joint3, joint4, "
                    "joint5, joint6, joint7, joint8")
    code, out, err = run_cli("analyze", "table1-gsp7")
    assert code == 0, err
    assert out.splitlines()[1] == ("analyzed struts (7): strut1, strut2, strut3, strut4, "
                                   "strut5, strut6, strut7")


def test_search_text_output_names_tip_and_joints(run_cli):
    code, out, err = run_cli("search", "table2-7r", "--starts", "2", "--failures", "1",
                             "--screen", "256", "--quiet")
    assert code == 0, err
    assert out.splitlines()[1] == ("tip frame tip; analyzed joints (7): joint1, joint2, "
                                   "joint3, joint4, joint5, joint6, joint7")


def test_text_output_names_a_urdf_tip(mimic_urdf, run_cli):
    code, out, err = run_cli("analyze", str(mimic_urdf), "--failures", "1")
    assert code == 0, err
    assert out.splitlines()[1] == ("tip frame l8; analyzed joints (7): j1, j2, j3, j4, j5, "
                                   "j6, j7")


#: Every arm of example-robot-data with the joint count of the arm itself (its data sheet;
#: torso joints that move the tip count, gripper/finger/jaw joints do not) and, where the
#: default used to be wrong, the tip frame.
ARMS = {
    "panda": 7, "panda_collision": 7, "xarm7": 7, "baxter": 7,
    "kinova": 6, "anymal_kinova": 6,
    "ur3": 6, "ur3_limited": 6, "ur3_gripper": 6, "ur5": 6, "ur5_limited": 6,
    "ur5_gripper": 6, "ur10": 6, "ur10_limited": 6,
    "z1": 6, "b1_z1": 6,
    "bravo7_gripper": 6, "bravo7_no_ee": 6, "bluevolta_bravo7_gripper": 6,
    "bluevolta_bravo7_no_ee": 6, "falcon_bravo7_gripper": 6, "falcon_bravo7_no_ee": 6,
    "talos_arm": 6,  # example-robot-data's talos_arm has arm_left_2..7 (no arm_left_1)
    "so100": 5, "so101": 5,
    "tiago": 8, "tiago_no_hand": 8, "pr2": 8,  # torso lift + 7 arm joints
    "finger_edu": 3, "double_pendulum": 2, "asr_twodof": 2,
}
TIPS = {
    "b1_z1": "gripperStator", "z1": "gripperStator",
    "bravo7_gripper": "bravo_finger_jaws_base_link",
    "bluevolta_bravo7_gripper": "bravo_finger_jaws_base_link",
    "falcon_bravo7_gripper": "bravo_finger_jaws_base_link",
    "so101": "gripper_link",
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(ARMS))
def test_every_example_robot_data_arm_has_its_real_joint_count(name):
    if name not in ft.robot_names():
        pytest.skip(f"{name} is not in this example-robot-data")
    mech = ft.load(name, geometry=False)
    assert mech.n == ARMS[name], (mech.tip_frame, mech.joint_names)
    if name != "finger_edu":  # a finger robot: its joints are finger joints
        assert not [j for j in mech.joint_names if is_gripper_joint(j)]
    if name in TIPS:
        assert mech.tip_frame == TIPS[name]


def test_g1_tip_is_a_hand_not_a_knee():
    mech = ft.load("g1", geometry=False)
    assert "knee" not in mech.tip_frame and mech.tip_frame.endswith("hand")
    assert mech.n == 10  # 3 waist + 7 arm joints
    assert all("leg" not in j and "knee" not in j for j in mech.joint_names)


@pytest.mark.slow  # loads the meshes (~0.6 CPU-s)
def test_kinematics_only_load_is_the_same_robot(panda_meshes):
    light = ft.load("panda", geometry=False)
    full = panda_meshes
    assert light.visual_model is None and full.visual_model is not None
    assert light.joint_names == full.joint_names and light.tip_frame == full.tip_frame
    np.testing.assert_array_equal(light.q0, full.q0)
    np.testing.assert_array_equal(light.lower, full.lower)
    q = np.array([0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.6])
    np.testing.assert_allclose(light.jacobian(q), full.jacobian(q), atol=1e-14)


def test_default_tip_of_a_model_without_bodies_is_an_error():
    import pinocchio as pin

    model = pin.Model()
    with pytest.raises(ft.ModelError):
        default_tip(model)


def test_search_gradients_on_a_mimic_chain(mimic_urdf, tmp_path):
    """Pinocchio's kinematic Hessian rejects mimic joints: dJ/dq comes from central
    differences of Pinocchio's Jacobian, and search works on such a model."""
    from fault_tolerance.robot.gradients import jacobian_derivative, rho_squared_gradient

    mech = ft.load(mimic_urdf)
    q = np.linspace(-0.5, 0.6, mech.n)
    J, dJ = jacobian_derivative(mech, q)
    np.testing.assert_allclose(J, mech.jacobian(q), atol=1e-14)
    # Oracle: the analytic Hessian of the same chain with j8 independent. With j8 = 2 j6 +
    # 0.1, J(q) = J_free(phi(q)) A and phi(q) = A q + c, so dJ = H_free[:, A, A].
    free = ft.load(chain_urdf(tmp_path / "free8.urdf"))
    A = np.eye(8, 7)
    A[7, 5] = 2.0
    Jf, Hf = jacobian_derivative(free, np.r_[q, 2 * q[5] + 0.1])
    np.testing.assert_allclose(J, Jf @ A, atol=1e-12)
    np.testing.assert_allclose(dJ, np.einsum("sil,ij,lk->sjk", Hf, A, A), atol=1e-9)
    assert np.abs(dJ[:, :, 5]).max() > 0.1  # j6 also moves its mimic j8
    rho2, grad = rho_squared_gradient(J, dJ, 1)
    h, eye = 1e-6, np.eye(mech.n)
    fd = np.stack([(ft.analyze(mech.jacobian(q + h * eye[k])).levels[0].rho ** 2
                    - ft.analyze(mech.jacobian(q - h * eye[k])).levels[0].rho ** 2) / (2 * h)
                   for k in range(mech.n)], axis=-1)
    np.testing.assert_allclose(grad, fd, atol=1e-7)
    res = ft.search(mech, max_failures=1, starts=2, seed=0, explore=0, screen=64,
                    robust_radius=0)
    assert 0 < res.levels[0].worst <= ft.bound(7, 1, 1) + 1e-12


def planar_mimic_urdf(path, mimic_limit=(-0.5, 0.9), multiplier=-2.0, offset=0.1):
    """A planar arm j1..j4 (z axes, links 1, 1, 1, 0.5 m) and j5 = multiplier * j4 + offset.

    j4's own limits are [-1.2, 1.2]; j5's are ``mimic_limit``.
    """
    lengths = (0.0, 1.0, 1.0, 1.0, 0.5)
    limits = ((-2.5, 2.5),) * 3 + ((-1.2, 1.2), mimic_limit)
    links = "".join(f'<link name="l{i}"/>' for i in range(6)) + '<link name="tool0"/>'
    joints = ""
    for i in range(1, 6):
        lo, hi = limits[i - 1]
        tag = (f'<mimic joint="j4" multiplier="{multiplier}" offset="{offset}"/>'
               if i == 5 else "")
        joints += (
            f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/>'
            f'<child link="l{i}"/><origin xyz="{lengths[i - 1]} 0 0"/><axis xyz="0 0 1"/>'
            f'<limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/>{tag}</joint>'
        )
    joints += ('<joint name="jtip" type="fixed"><parent link="l5"/><child link="tool0"/>'
               '<origin xyz="0.5 0 0"/></joint>')
    path.write_text(f'<robot name="pmimic">{links}{joints}</robot>')
    return path


def test_mimic_limits_narrow_the_master(tmp_path):
    """A mimic joint's own <limit> was ignored: j4 could move j5 past its hard stop."""
    # j5 = -2 j4 + 0.1 in [-0.5, 0.9]  <=>  j4 in [(0.9 - 0.1) / -2, (-0.5 - 0.1) / -2]
    mech = ft.load(planar_mimic_urdf(tmp_path / "neg.urdf"), task="planar")
    np.testing.assert_allclose(mech.lower, [-2.5, -2.5, -2.5, -0.4], atol=1e-15)
    np.testing.assert_allclose(mech.upper, [2.5, 2.5, 2.5, 0.3], atol=1e-15)
    assert mech.lower[3] <= mech.q0[3] <= mech.upper[3]
    # A positive multiplier; j4's own limit stays where it is the tighter one.
    mech = ft.load(planar_mimic_urdf(tmp_path / "pos.urdf", (-0.5, 3.0), 1.0, 0.0))
    np.testing.assert_allclose([mech.lower[3], mech.upper[3]], [-0.5, 1.2])
    # Without limits on the mimic (0, 0: the URDF default) j4 keeps its own.
    mech = ft.load(planar_mimic_urdf(tmp_path / "free.urdf", (0, 0)))
    np.testing.assert_allclose([mech.lower[3], mech.upper[3]], [-1.2, 1.2])


def test_constant_or_impossible_mimic_is_refused(tmp_path):
    # Multiplier 0: j5 stays at its offset; inside its limits j4 keeps its own box.
    mech = ft.load(planar_mimic_urdf(tmp_path / "c.urdf", (-0.5, 0.9), 0.0, 0.2))
    np.testing.assert_allclose([mech.lower[3], mech.upper[3]], [-1.2, 1.2])
    with pytest.raises(ft.ModelError, match=r"joint 'j5' mimics 'j4' with multiplier 0, so it "
                       r"stays at its offset 1, outside its limits \[-0.5, 0.9\]"):
        ft.load(planar_mimic_urdf(tmp_path / "out.urdf", (-0.5, 0.9), 0.0, 1.0))
    # j5 = j4 + 3 in [-0.5, 0.9] needs j4 in [-3.5, -2.1], outside j4's [-1.2, 1.2].
    with pytest.raises(ft.ModelError, match=r"need j4 in \[-3.5, -2.1\], which does not "
                       r"overlap j4's limits \[-1.2, 1.2\]"):
        ft.load(planar_mimic_urdf(tmp_path / "far.urdf", (-0.5, 0.9), 1.0, 3.0))


@pytest.mark.slow
def test_self_motion_and_search_keep_the_mimic_inside_its_limits(tmp_path, run_cli):
    path = planar_mimic_urdf(tmp_path / "m.urdf", (-0.5, 0.5), 1.0, 0.0)
    mech = ft.load(path, task="planar")
    motion = ft.self_motion(mech, [2.0, 1.0, 0.8], seeds=16)
    qs = [lv.q for _, lv in motion.best_levels(within_limits=True)]
    assert qs and all(-0.5 <= q[3] <= 0.5 for q in qs)
    result = ft.search(mech, starts=2, screen=64, max_failures=1)
    assert -0.5 - 1e-12 <= result.q[3] <= 0.5 + 1e-12
    code, out, err = run_cli("smm", str(path), "--task", "planar", "--target", "2,1,0.8",
                             "--seeds", "16", "--json")
    assert code == 0, err
    import json

    doc = json.loads(out)
    assert doc["limits"]["lower"][3] == -0.5 and doc["limits"]["upper"][3] == 0.5

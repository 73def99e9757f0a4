"""The DH builder (Pinocchio model) against an independent numpy product of DH matrices."""

import warnings

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.errors import FaultToleranceWarning
from fault_tolerance.robot.loaders.dh import format_dh_table
from tests.oracles import rx, rz, tr


def oracle(alpha, a, theta, d, types, q, convention, base=np.eye(4)):
    """Tip pose and geometric Jacobian (tip point, world axes) by numpy DH products."""
    T = base.copy()
    axes = []
    for i in range(len(alpha)):
        th = theta[i] + (q[i] if types[i] == "R" else 0.0)
        di = d[i] + (q[i] if types[i] == "P" else 0.0)
        if convention == "standard":
            axes.append(T.copy())
            T = T @ rz(th) @ tr(0, 0, di) @ tr(a[i], 0, 0) @ rx(alpha[i])
        else:
            T = T @ rx(alpha[i]) @ tr(a[i], 0, 0)
            axes.append(T.copy())
            T = T @ rz(th) @ tr(0, 0, di)
    p = T[:3, 3]
    cols = []
    for A, kind in zip(axes, types):
        z, o = A[:3, 2], A[:3, 3]
        cols.append(np.r_[np.cross(z, p - o), z] if kind == "R" else np.r_[z, np.zeros(3)])
    return T, np.array(cols).T


def write_table(tmp_path, rng, n, convention, types, base=None):
    alpha = rng.uniform(-np.pi, np.pi, n)
    a = rng.uniform(-1, 1, n)
    theta = rng.uniform(-np.pi, np.pi, n)
    d = rng.uniform(-1, 1, n)
    text = format_dh_table(alpha, a, theta, d, types=types, convention=convention, base=base,
                           name="random")
    path = tmp_path / f"arm_{convention}.csv"
    path.write_text(text)
    return path, (alpha, a, theta, d)


@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("types", ["RRRRRRR", "RRPRRRR", "PRRRPRRR"])
def test_dh_model_matches_numpy_product(tmp_path, convention, types):
    rng = np.random.default_rng(len(types) + (convention == "modified"))
    n = len(types)
    base = np.r_[rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3)]
    path, (alpha, a, theta, d) = write_table(tmp_path, rng, n, convention, list(types), base)
    mech = ft.load(path)
    assert mech.source == "dh" and mech.n == n and mech.dh["convention"] == convention
    assert mech.joint_types == tuple("revolute" if t == "R" else "prismatic" for t in types)
    B = np.eye(4)
    import pinocchio as pin

    B[:3, :3] = pin.rpy.rpyToMatrix(*base[3:])
    B[:3, 3] = base[:3]
    for _ in range(3):
        q = rng.uniform(-1, 1, n)
        T, J = oracle(alpha, a, theta, d, types, q, convention, B)
        pose = mech.tip_pose(q)
        np.testing.assert_allclose(pose.homogeneous, T, atol=1e-12)
        np.testing.assert_allclose(mech.jacobian(q), J, atol=1e-12)


def test_table2_and_table4_jacobian_match_oracle():
    for name in ("table2-7r", "table4-8r"):
        mech = ft.load(name)
        dh = mech.dh
        q = np.linspace(-0.3, 0.4, mech.n)
        _, J = oracle(dh["alpha"], dh["a"], dh["theta"], dh["d"], dh["type"], q, "standard")
        np.testing.assert_allclose(mech.jacobian(q), J, atol=1e-12)


def test_dh_limits_names_and_roundtrip(tmp_path):
    text = (
        "# name: limited\n# convention: standard\n"
        "theta,d,a,alpha,type,lower,upper,name\n"
        "0,0.3,0,1.5707963267948966,R,-2.5,2.5,shoulder\n"
        "0,0,0.4,0,R,,,elbow\n"
        "0,0.1,0,0,P,0,0.5,slide\n"
        "0,0,0.2,0,R,-1,1,wrist\n"
    )
    path = tmp_path / "limited.csv"
    path.write_text(text)
    mech = ft.load(path, task="position")
    assert mech.name == "limited"
    assert mech.joint_names == ("shoulder", "elbow", "slide", "wrist")
    np.testing.assert_array_equal(mech.lower, [-2.5, -np.inf, 0.0, -1.0])
    np.testing.assert_array_equal(mech.upper, [2.5, np.inf, 0.5, 1.0])
    assert list(mech.periodic) == [False, True, False, False]
    model = mech.model
    assert np.all(np.isfinite(model.lowerPositionLimit)) and np.all(
        np.isfinite(model.upperPositionLimit))
    import pinocchio as pin

    assert np.all(np.isfinite(pin.randomConfiguration(model)))
    assert mech.outside_limits([3.0, 0, 0.2, 0]) == ("shoulder",)
    text2 = format_dh_table(mech.dh["alpha"], mech.dh["a"], mech.dh["theta"], mech.dh["d"],
                            types=mech.dh["type"], names=mech.joint_names, lower=mech.lower,
                            upper=mech.upper)
    path2 = tmp_path / "again.csv"
    path2.write_text(text2)
    mech2 = ft.load(path2, task="position")
    q = [0.3, -0.2, 0.1, 0.5]
    np.testing.assert_allclose(mech2.jacobian(q), mech.jacobian(q), atol=0)
    np.testing.assert_array_equal(mech2.lower, mech.lower)


@pytest.mark.parametrize(("limits", "side", "other"), [("0.5,", "lower", "upper"),
                                                       (",2", "upper", "lower")])
def test_a_revolute_joint_with_one_limit_is_refused(tmp_path, limits, side, other):
    """A one-sided revolute limit was kept by analyze and search but mapped as periodic."""
    path = tmp_path / "half.csv"
    path.write_text("alpha,a,theta,d,type,lower,upper,name\n"
                    "1.5707963267948966,0,0,0.3,R,,,base\n"
                    f"0,0.4,0,0,R,{limits},elbow\n"
                    "0,0.2,0,0,R,-1,1,wrist\n")
    with pytest.raises(ft.InputError) as info:
        ft.load(path, task="position")
    message = str(info.value)
    assert message.startswith(f"{path}:3: revolute joint 'elbow' has a {side} limit")
    assert f"no {other} limit" in message
    assert "a revolute joint's limits are both or neither" in message


def test_a_prismatic_joint_with_one_limit_is_refused(tmp_path):
    """A one-sided prismatic limit: analyze clipped q to it, map sampled the joint below it
    and search ended outside it (audit 38); a URDF needs both limits too."""
    path = tmp_path / "half.csv"
    path.write_text("alpha,a,theta,d,type,lower,upper\n"
                    "1.5707963267948966,0,0,0.3,R,,\n"
                    "0,0.4,0,0,P,0.2,\n"
                    "0,0.2,0,0,R,-1,1\n")
    with pytest.raises(ft.InputError) as info:
        ft.load(path, task="position")
    assert str(info.value).startswith(f"{path}:3: prismatic joint 'joint2' has a lower limit "
                                      "(0.2 m) but no upper limit")
    both = tmp_path / "both.csv"
    both.write_text(path.read_text().replace("P,0.2,", "P,0.2,0.5"))
    np.testing.assert_array_equal(ft.load(both, task="position").lower[1], 0.2)


DEGREES = ("alpha,a,theta,d\n122.441,1.438,-11.746,0.0\n111.555,-0.528,56.264,1.329\n"
           "98.090,1.319,-123.702,1.325\n121.467,0.124,-84.511,1.084\n"
           "145.130,1.3,-51.910,-0.817\n84.970,1.407,54.717,-1.119\n0.000,0.875,-155.845,-0.88\n")


def test_a_table_in_degrees_warns(tmp_path):
    """table2-7r with alpha and theta in degrees loaded silently as another robot."""
    path = tmp_path / "deg.csv"
    path.write_text(DEGREES)
    with pytest.warns(FaultToleranceWarning) as caught:
        ft.load(path)
    (message,) = [str(w.message) for w in caught]
    assert message.startswith(f"{path}: the angle columns alpha (largest 145.13), theta "
                              "(largest -155.845) have values beyond 2 pi in magnitude: DH "
                              "angles are radians")


def test_revolute_limits_in_degrees_warn_but_prismatic_ones_and_radians_do_not(tmp_path):
    limited = tmp_path / "lim.csv"
    limited.write_text("alpha,a,theta,d,type,lower,upper\n1.5,0.3,0,0,R,-170,170\n"
                       "0,0.2,0,0,P,-10,10\n0,0.2,0,0,R,-6.2832,6.2832\n")
    with pytest.warns(FaultToleranceWarning) as caught:
        ft.load(limited, task="position")
    (message,) = [str(w.message) for w in caught]
    assert "the angle columns lower (largest -170), upper (largest 170) have" in message
    plain = tmp_path / "rad.csv"  # prismatic limits of 10 m and +-2 pi (rounded) are fine
    plain.write_text("alpha,a,theta,d,type,lower,upper\n1.5,0.3,-3.1,0,R,-6.2832,6.2832\n"
                     "0,0.2,0,0,P,-10,10\n0,0.2,3.1,0,R,,\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ft.load(plain, task="position")


def test_the_degrees_warning_is_a_warning_line_of_the_cli(tmp_path, run_cli):
    path = tmp_path / "deg.csv"
    path.write_text(DEGREES)
    code, out, err = run_cli("analyze", str(path))
    assert code == 0 and "w(J) = 7.36657" in out
    assert err.startswith(f"warning: {path}: the angle columns alpha (largest 145.13)")

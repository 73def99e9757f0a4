"""The Fig. 4 platform (eq. 12), strut attachment points, and design --null-space."""

from __future__ import annotations

import json
from itertools import combinations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.design.null_space import given_null_space
from fault_tolerance.errors import DesignError, TableFormatError
from fault_tolerance.robot.loaders.struts import (
    attachment_points,
    format_strut_table,
    struts_from_points,
)
from fault_tolerance.viewer import colors, geometry
from fault_tolerance.viewer.marks import compute_marks
from tests.viewer.pages import object_colors, rgb_int, scene_commands

#: eq. (12) of the paper.
N12 = 0.5 * np.array([[1, 0], [0, 1], [-1, 0], [0, -1]] * 2, dtype=float)


def plucker(base: np.ndarray, top: np.ndarray) -> np.ndarray:
    """Oracle: columns [d; b x d] of the struts from base to top points, shape (6, n)."""
    d = (top - base) / np.linalg.norm(top - base, axis=1, keepdims=True)
    return np.vstack([d.T, np.cross(base, d).T])


def test_fig4_platform_has_the_null_space_of_eq_12():
    mech = ft.load("fig4-gsp8")
    J = mech.jacobian()
    assert J.shape == (6, 8) and np.linalg.matrix_rank(J) == 6
    assert np.allclose(J @ N12, 0, atol=1e-12)
    rep = ft.analyze(J, max_failures=2)
    assert rep.levels[0].rho == pytest.approx(np.full(8, 0.5), abs=1e-12)
    pairs = {tuple(s): rho for s, rho in zip(rep.levels[1].subsets, rep.levels[1].rho)}
    for (i, j), rho in pairs.items():
        if (i - j) % 2 == 0:  # two struts of the same parity: rho = 0 (Section III)
            assert rho < 1e-12
        else:
            assert rho > 0.1
    assert len(pairs) == 28


def test_fig4_attachment_points_build_the_platform():
    mech = ft.load("fig4-gsp8")
    assert mech.struts.shape == (8, 8)
    base, top, length = attachment_points(mech.struts)
    np.testing.assert_allclose(np.linalg.norm(base[:, :2], axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(base[:, 2], 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(top[:, :2], axis=1), 0.8, atol=1e-12)
    np.testing.assert_allclose(top[:, 2], 0.6, atol=1e-12)
    np.testing.assert_allclose(length, np.linalg.norm(top - base, axis=1), atol=1e-12)
    assert np.ptp(length) < 1e-12 and length[0] == pytest.approx(0.88, abs=5e-3)
    # the Jacobian from the attachment points (independent Plücker oracle)
    np.testing.assert_allclose(mech.jacobian(), plucker(base, top), atol=1e-12)
    # 4-fold symmetry about z: strut k + 2 is strut k turned by 90 degrees
    Rz = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(base[2:], base[:-2] @ Rz.T, atol=1e-12)


def test_attachment_table_round_trips(tmp_path):
    rng = np.random.default_rng(2)
    B, P = rng.standard_normal((7, 3)), rng.standard_normal((7, 3)) + [0, 0, 2]
    S = struts_from_points(B, P)
    b2, p2, L = attachment_points(S)
    np.testing.assert_allclose(b2, B, atol=1e-12)
    np.testing.assert_allclose(p2, P, atol=1e-12)
    np.testing.assert_allclose(np.sum(S[:, 3:6] * S[:, :3], axis=1), 0, atol=1e-12)  # r . n = 0
    f = tmp_path / "lines.csv"
    f.write_text(format_strut_table(S, name="rt"))
    assert "tb,tp" in f.read_text()
    m1 = ft.load(str(f))
    np.testing.assert_allclose(m1.struts, S, atol=1e-12)
    g = tmp_path / "points.csv"
    g.write_text("bx,by,bz,px,py,pz\n" + "\n".join(
        ",".join(repr(float(v)) for v in np.r_[b, p]) for b, p in zip(B, P)) + "\n")
    m2 = ft.load(str(g))
    np.testing.assert_allclose(m2.jacobian(), plucker(B, P), atol=1e-12)
    np.testing.assert_allclose(m2.jacobian(), m1.jacobian(), atol=1e-12)


def test_bad_attachment_tables(tmp_path):
    f = tmp_path / "half.csv"
    f.write_text("nx,ny,nz,rx,ry,rz,tb\n0,0,1,1,0,0,-1\n" * 1)
    with pytest.raises(TableFormatError, match="tp"):
        ft.load(str(f))
    g = tmp_path / "zero.csv"
    g.write_text("bx,by,bz,px,py,pz\n0,0,0,0,0,0\n1,0,0,1,0,1\n")
    with pytest.raises(TableFormatError, match="strut 1 has coincident"):
        ft.load(str(g))


def test_viewer_draws_the_finite_struts(tmp_path, run_cli):
    mech = ft.load("fig4-gsp8")
    marks = compute_marks(mech, mech.q0, ["strut1", "strut3"])
    _, gm, _ = geometry.strut_geometry(mech, marks)
    objs = {o.name: o for o in gm.geometryObjects}
    base, top, length = attachment_points(mech.struts)
    for i, name in enumerate(mech.joint_names):
        obj = objs[f"strut_{name}"]
        np.testing.assert_allclose(obj.placement.translation, (base[i] + top[i]) / 2, atol=1e-12)
        assert 2 * obj.geometry.halfLength == pytest.approx(length[i], abs=1e-12)
        np.testing.assert_allclose(objs[f"base_{name}"].placement.translation, base[i])
        np.testing.assert_allclose(objs[f"platform_{name}"].placement.translation, top[i])
    out = tmp_path / "fig4.html"
    code, stdout, err = run_cli("view", "fig4-gsp8", "--failed", "strut1,strut3", "--html",
                                str(out))
    assert code == 0 and stdout == ""
    assert "rho = 0.0000" in err
    cols = object_colors(scene_commands(out.read_text()))
    assert [c for p, c in cols.items() if p.endswith("/strut_strut1")] == [rgb_int(colors.FAILED)]
    assert [c for p, c in cols.items() if p.endswith("/strut_strut2")] == [rgb_int(colors.JOINT)]


def test_given_null_space_is_orthonormalized_and_checked():
    ns = given_null_space(N12 @ np.array([[2.0, 1.0], [0.0, 3.0]]), failures=2)
    assert np.allclose(ns.matrix @ ns.matrix.T, N12 @ N12.T, atol=1e-12)  # same space
    assert ns.worst == pytest.approx([0.5, 0.0], abs=1e-12)
    with pytest.raises(DesignError, match="linearly dependent"):
        given_null_space(np.column_stack([N12[:, 0], N12[:, 0]]))
    with pytest.raises(DesignError, match=r"max_failures must be <= 2 \(r = 2 degrees of "
                       r"redundancy: any 3 failures leave rho = 0"):
        given_null_space(N12, failures=3)


def test_design_null_space_realizes_eq_12(tmp_path, run_cli):
    ns = tmp_path / "eq12.csv"
    ns.write_text("# eq. (12)\n" + "\n".join(f"{a},{b}" for a, b in N12) + "\n")
    out = tmp_path / "gsp.csv"
    code, stdout, err = run_cli("design", "--null-space", str(ns), "--failures", "2",
                                "--synthesis-starts", "1", "--struts-out", str(out), "--json")
    assert code == 0
    d = json.loads(stdout)
    assert (d["n"], d["m"], d["r"]) == (8, 6, 2) and d["method"] == "given"
    assert d["failures"][0]["worst"] == pytest.approx(0.5)
    assert d["failures"][1]["worst"] < 1e-12 and d["failures"][1]["zero_subsets"] == 12
    assert "given null space has worst rho 0 (12 of 28" in err
    J = ft.load(str(out)).jacobian()
    assert np.allclose(J @ N12, 0, atol=1e-10)
    assert ft.analyze(J, max_failures=1).levels[0].worst == pytest.approx(0.5, abs=1e-10)
    same = [(i, j) for i, j in combinations(range(8), 2) if (i - j) % 2 == 0]
    assert len(same) == 12


@pytest.mark.parametrize(
    "text, argv, message",
    [
        (None, ["--null-space", "MISSING"], "cannot read"),
        ("a,b\n1,2\n3,4\n5,6\n", [], "header"),
        ("1,0\n0,1\n", [], "n > r"),
        ("1,0\n0,1\n1,1\n0,0\n0,0\n0,0\n0,0\n1,2\n", ["--n", "9"], "does not match"),
        (None, [], "give --n"),
    ],
)
def test_design_null_space_bad_input(tmp_path, run_cli, text, argv, message):
    path = tmp_path / "ns.csv"
    args = ["design", *[str(tmp_path / "nope.csv") if a == "MISSING" else a for a in argv]]
    if text is not None:
        path.write_text(text)
        args += ["--null-space", str(path)]
    code, stdout, err = run_cli(*args)
    assert code == 2 and stdout == ""
    assert err.startswith("error:") and message in err and "Traceback" not in err

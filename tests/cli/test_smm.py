"""``fault-tolerance smm`` and its outputs: the document, the table, the figure, the page.

The oracle is the planar 3R arm of tests/test_manifolds.py (closed forms in
benchmarks/oracles.py): the counts and the critical values the command prints, writes to
JSON and to the station table are the closed-form ones; every station reaches the target;
the target forms and the units (degrees) agree with each other; the animation keeps the tip
on the target while the joints move and shows each joint's halo at its critical points.
"""

from __future__ import annotations

import json
import re
import sys

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.core.schema import LEVEL_KEYS
from fault_tolerance.io.documents import to_json
from fault_tolerance.io.tables import read_table
from fault_tolerance.manifolds.inputs import TARGET_COLUMNS, read_limits, read_targets
from fault_tolerance.robot.task import TARGET_FORMS, task_coordinates, task_residuals, task_targets
from tests.helpers import DATA, ROOT, expect_error, write
from tests.viewer.pages import scene_commands

P3 = str(DATA / "planar3r.csv")
sys.path.insert(0, str(ROOT / "benchmarks"))
from oracles import (  # noqa: E402 - the planar 3R closed forms
    planar3r_component_count,
    planar3r_critical_values,
    wrap_pi,
)

#: Targets on both sides of the count changes (radius 0.3, 0.7, 1.3).
TARGETS = np.array([[0.2, 0.05], [0.45, -0.2], [1.0, 0.3], [-1.2, 1.0]])


@pytest.fixture(scope="module")
def planar3r():
    return ft.load(P3, task="planar-position")


def _json(run_cli, *argv):
    code, out, err = run_cli("smm", *argv, "--json")
    assert code == 0, err
    return json.loads(out)


def _targets_file(tmp_path, header, rows, name="targets.csv"):
    path = tmp_path / name
    path.write_text(header + "\n" + "\n".join(",".join(repr(float(v)) for v in r)
                                              for r in rows) + "\n")
    return str(path)


def _check_level(lv, f):
    assert tuple(lv)[: len(LEVEL_KEYS)] == LEVEL_KEYS
    assert lv["f"] == f and lv["gap"] == lv["bound"] - lv["worst"]
    assert len(lv["worst_joints"]) == f and lv["gap"] >= -1e-12


@pytest.mark.slow
def test_json_counts_and_critical_values_are_the_closed_form_ones(run_cli, tmp_path):
    path = _targets_file(tmp_path, "x,y", TARGETS)
    d = _json(run_cli, P3, "--task", "planar-position", "--targets", path, "--limits", "none")
    assert list(d)[:2] == ["schema", "version"] and d["schema"] == "fault-tolerance/smm/1"
    assert (d["robot"], d["task"], d["n"], d["m"], d["r"]) == ("planar3r", "planar-position",
                                                              3, 2, 1)
    assert d["limits"] == {"kind": "none", "lower": [None] * 3, "upper": [None] * 3}
    assert [t["count"] for t in d["targets"]] == planar3r_component_count(TARGETS).tolist()
    assert [t["count"] for t in d["targets"]] == [2, 1, 2, 1]
    for t, x in zip(d["targets"], TARGETS):
        assert t["target"] == x.tolist() and t["target_form"] == "x,y (m)"
        exact = planar3r_critical_values(x)
        for j in range(3):
            got = np.sort(wrap_pi([c["value"] for comp in t["components"]
                                   for c in comp["critical"] if c["joint"] == f"joint{j + 1}"]))
            assert got.size == exact[j].size
            assert np.abs(wrap_pi(got - exact[j])).max(initial=0) < 1e-9
        for comp in t["components"]:
            assert comp["closed"] and not comp["sampled"] and comp["residual"] < 1e-10
            assert comp["length"] > 0 and comp["stations"] > 10
            assert all(c["rho"] < 1e-10 for c in comp["critical"])
            assert comp["runs"][0]["start"] is None  # no limits: the whole component
            _check_level(comp["failures"][0], 1)
        best = t["failures"][0]
        _check_level(best, 1)
        assert best["worst"] == max(c["failures"][0]["worst"] for c in t["components"])
        assert t["components"][best["component"]]["failures"][0]["worst"] == best["worst"]


def test_the_point_oracle_is_exact_on_the_manifold_and_sees_a_step_off_it(planar3r):
    from oracles import planar3r_point_error

    sm = ft.self_motion(planar3r, [0.684147, 0.0], limits="none")  # passes by q2 = pi
    for comp in sm.components:
        assert planar3r_point_error([0.684147, 0.0], comp.points) < 1e-10
        _, J = task_residuals(planar3r, comp.points, task_targets(planar3r, [0.684147, 0.0]))
        normal = J[:, 0, :] / np.linalg.norm(J[:, 0, :], axis=1, keepdims=True)
        off = comp.points + 1e-6 * normal  # off the manifold: the tip moves by 1e-6 |J n|
        assert planar3r_point_error([0.684147, 0.0], off) > 2e-7


def test_best_level_is_the_kernel_at_its_station(planar3r):
    sm = ft.self_motion(planar3r, [1.0, 0.3], limits="none", max_failures=2)
    (i, lv1), (_, lv2) = sm.best_levels()
    comp = sm.components[i]
    assert lv1.worst == np.nanmax(comp.worst[:, 0]) == sm.best(1)[0]
    wc = ft.worst_case(planar3r, lv1.q[None], max_failures=1)
    assert wc.worst[0, 0] == pytest.approx(lv1.worst, abs=1e-14)
    assert lv1.worst_joints == (planar3r.joint_names[int(np.argmin(wc.rho1[0]))],)
    assert lv1.bound == ft.bound(3, 1, 1) and lv2.worst == 0.0 and lv2.bound == 0.0
    assert np.array_equal(lv1.q, comp.points[lv1.station]) and lv1.arc == comp.arc[lv1.station]


def test_out_table_has_every_station_on_the_target(run_cli, tmp_path, planar3r):
    out = tmp_path / "stations.csv"
    code, _, err = run_cli("smm", P3, "--task", "planar-position", "--target", "1.0,0.3",
                           "--out", str(out), "--failures", "2", "--limits", "none")
    assert code == 0, err
    cols, meta = read_table(out)
    assert meta["schema"] == "fault-tolerance/smm/1" and meta["joints"] == "joint1,joint2,joint3"
    assert list(cols) == ["target", "component", "station", "arc", "q_joint1", "q_joint2",
                          "q_joint3", "rho_joint1", "rho_joint2", "rho_joint3", "worst_f1",
                          "worst_f2", "sigma_min", "manipulability", "inside_limits"]
    sm = ft.self_motion(planar3r, [1.0, 0.3], limits="none", max_failures=2)
    assert len(cols["arc"]) == sum(c.points.shape[0] for c in sm.components)
    q = np.column_stack([cols[f"q_joint{j}"] for j in (1, 2, 3)])
    e, _ = task_residuals(planar3r, q, task_targets(planar3r, [1.0, 0.3]))
    assert np.abs(e).max() < 1e-10
    assert np.array_equal(np.unique(cols["component"]), [0, 1]) and cols["inside_limits"].all()
    rho = np.column_stack([cols[f"rho_joint{j}"] for j in (1, 2, 3)])
    np.testing.assert_allclose(rho.min(axis=1), cols["worst_f1"], atol=1e-12)
    assert np.all(cols["worst_f2"] == 0.0)  # f = 2 > r = 1


def test_a_limits_file_cuts_runs_that_end_on_the_limits(run_cli, tmp_path, planar3r):
    limits = tmp_path / "limits.csv"
    limits.write_text("joint,lower,upper\njoint1,-0.5,1.2\njoint2,-3.0,2.0\n")
    lim = read_limits(planar3r, limits)
    assert lim[0].tolist() == [-0.5, 1.2] and lim[1].tolist() == [-3.0, 2.0]
    assert np.all(np.isinf(lim[2]))  # joint3: the DH table has no limits
    d = _json(run_cli, P3, "--task", "planar-position", "--target", "1.0,0.3", "--limits",
              str(limits))
    assert d["limits"]["kind"] == "given" and d["limits"]["lower"][:2] == [-0.5, -3.0]
    ends = 0
    for comp in d["targets"][0]["components"]:
        for run in comp["runs"]:
            for key in ("start", "end"):
                lim_end = run[f"{key}_limit"]
                if lim_end is None:
                    continue
                j = int(lim_end["joint"][-1]) - 1
                value = {"lower": lim[j, 0], "upper": lim[j, 1]}[lim_end["limit"]]
                rng = run["ranges"][j]
                assert min(abs(rng["lower"] - value), abs(rng["upper"] - value)) < 1e-9
                ends += 1
    assert ends >= 2
    q0 = np.array([0.2, 1.2, -0.4])
    inside = ft.self_motion(planar3r, task_coordinates(planar3r, q0[None])[0], limits=lim)
    assert any(run.ranges[0].contains(0.2, True, 1e-9) for c in inside.components
               for run in c.runs)


@pytest.mark.slow
def test_degrees_and_the_three_pose_forms_agree(run_cli, tmp_path):
    import pinocchio as pin

    mech = ft.load("table2-7r")
    q = np.array([0.3, -0.4, 0.5, 1.1, -0.2, 0.6, 0.1])
    rpy = task_coordinates(mech, q[None])[0]
    M = mech.tip_pose(q)
    forms = {
        "rpy": ("x,y,z,roll,pitch,yaw", rpy, []),
        "deg": ("yaw,x,y,z,roll,pitch", np.r_[np.rad2deg(rpy[5]), rpy[:3],
                                              np.rad2deg(rpy[3:5])], ["--degrees"]),
        "quat": ("x,y,z,qx,qy,qz,qw", np.r_[M.translation, pin.Quaternion(M.rotation).coeffs()],
                 []),
        "matrix": (",".join(TARGET_COLUMNS["spatial"][16]), M.homogeneous.reshape(-1), []),
    }
    docs = {}
    for key, (header, row, extra) in forms.items():
        path = _targets_file(tmp_path, header, [row], f"{key}.csv")
        docs[key] = _json(run_cli, "table2-7r", "--targets", path, *extra)["targets"][0]
    ref = docs["rpy"]
    for key, t in docs.items():
        assert t["count"] == ref["count"] >= 1, key
        for a, b in zip(t["components"], ref["components"]):
            assert a["length"] == pytest.approx(b["length"], abs=1e-8), key
            for ra, rb in zip(a["ranges"], b["ranges"]):
                assert ra["lower"] == pytest.approx(rb["lower"], abs=1e-8), key
    assert read_targets(mech, tmp_path / "deg.csv", degrees=True)[0] == pytest.approx(rpy)


def test_target_columns_cover_every_form():
    assert {t: set(f) for t, f in TARGET_COLUMNS.items()} == \
        {t: set(f) for t, f in TARGET_FORMS.items()}
    for task, forms in TARGET_COLUMNS.items():
        for k, cols in forms.items():
            assert len(cols) == k == len(set(cols)), (task, k)
            if k < 9:  # the named forms: the columns are the words of the description
                assert TARGET_FORMS[task][k].startswith(",".join(cols)), (task, k)


def test_text_summary_prints_units_ranges_and_critical_points(run_cli):
    code, out, err = run_cli("smm", P3, "--task", "planar-position", "--target", "1.0,0.3",
                             "--degrees", "--limits", "none")
    assert code == 0 and err == "", err
    flat = " ".join(out.split())
    assert "2 components" in flat and "component 1: closed, length" in flat
    assert "joint1 (deg)" in flat and "full circle" in flat and "certified" in flat
    assert "no joint limits (--limits none): the whole component" in flat
    assert "best worst-case ρ for f = 1:" in flat and "bound (9) 0.5774" in flat
    exact = np.rad2deg(planar3r_critical_values([1.0, 0.3])[1])  # joint2, in degrees
    printed = [float(v) for v in re.findall(r"(-?\d+\.\d\d) (?:max|min) @", out)]
    for v in exact:
        assert min(abs(v - p) for p in printed) < 0.006 or \
            min(abs(v + 360 - p) for p in printed) < 0.006


@pytest.mark.slow
def test_open_components_are_said_open_and_the_coverage_estimate_left_out(run_cli):
    code, out, err = run_cli("smm", P3, "--task", "planar-position", "--target", "1.5,0.5",
                             "--step", "1e-4", "--seeds", "4")
    assert code == 0, err
    flat = " ".join(out.split())
    assert "of them open (traced in part: one curve's pieces may be counted" in flat
    assert "no estimate of a missed component" in flat and "would have escaped" not in flat


def test_many_targets_print_an_overview(run_cli, tmp_path):
    path = _targets_file(tmp_path, "y,x", TARGETS[:, ::-1])
    code, out, err = run_cli("smm", P3, "--task", "planar-position", "--targets", path,
                             "--limits", "none")
    assert code == 0, err
    assert "smm planar3r: 4/4 targets" in err  # the progress line (stderr is not a terminal)
    assert "targets" in out and out.count("target ") >= 4
    code, _, err = run_cli("smm", P3, "--task", "planar-position", "--targets", path,
                           "--limits", "none", "--quiet")
    assert code == 0 and err == ""


def test_the_document_is_the_librarys(run_cli, planar3r):
    d = _json(run_cli, P3, "--task", "planar-position", "--target", "0.45,-0.2")
    sm = ft.self_motion(planar3r, [0.45, -0.2])
    lib = json.loads(to_json(sm.to_document(planar3r)))
    assert lib == d
    assert isinstance(sm, ft.SelfMotion) and isinstance(sm.components[0], ft.Component)


def test_animation_keeps_the_tip_on_the_target_and_lights_critical_joints(planar3r, tmp_path):
    from fault_tolerance.viewer.animation import (
        FPS,
        SECONDS,
        component_frames,
        write_self_motion_html,
    )

    x = [1.0, 0.3]
    sm = ft.self_motion(planar3r, x, limits="none")
    path = write_self_motion_html(sm, planar3r, tmp_path / "smm.html")
    page = path.read_text()
    assert "<title>planar3r self-motion - fault-tolerance</title>" in page
    assert 'id="ft-legend"' in page and "orange halo" in page and "critical at arc" in page
    (anim,) = [c for c in scene_commands(page) if c["type"] == "set_animation"]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert anim["options"]["play"] and all(c["fps"] == FPS for c in clips.values())
    tool = next(c for p, c in clips.items() if p.endswith("/visuals/tool"))
    track = next(t for t in tool["tracks"] if t["name"] == ".position")
    times = np.array([k["time"] for k in track["keys"]]) / FPS
    assert times[0] == 0 and times[-1] == pytest.approx(SECONDS)
    tip = np.array([k["value"] for k in track["keys"]])
    # the stations and critical points are on the manifold; between them, joint-space
    # interpolation leaves the tip O(step^2) off the target
    assert np.abs(tip[:, :2] - x).max() < 5e-3
    assert np.median(np.abs(tip[:, :2] - x)) < 1e-3
    moved = clips["/meshcat/planar3r/visuals/joint_joint3"]
    pos = np.array([k["value"] for k in next(
        t for t in moved["tracks"] if t["name"] == ".position")["keys"]])
    assert np.ptp(pos, axis=0).max() > 0.1  # the arm moves
    best = (sm.best_levels(within_limits=True) or sm.best_levels())[0][0]
    lit = set()
    for k in range(3):
        halo = clips[f"/meshcat/planar3r_critical/joint{k + 1}"]
        shown = [key["value"] for t in halo["tracks"] if t["name"] == ".visible"
                 for key in t["keys"]]
        if any(shown):
            lit.add(k)
        assert not all(shown)
    assert lit == {c.joint for c in sm.components[best].critical}
    every = component_frames(sm, "all")  # one after another, at one speed
    assert [fr.component for fr in every] == list(range(len(sm.components)))
    longest = max(c.length for c in sm.components)
    for fr in every:
        assert fr.time[-1] == pytest.approx(SECONDS * sm.components[fr.component].length
                                            / longest)
        assert np.all(np.diff(fr.time) > 0)


@pytest.mark.slow
def test_sampled_manifold_of_a_planar_4r(run_cli):
    d = _json(run_cli, "planar4r", "--task", "planar-position", "--target", "1.2,0.8",
              "--failures", "2")
    assert d["r"] == 2
    (t,) = d["targets"]
    for comp in t["components"]:
        assert comp["sampled"] and comp["length"] is None and not comp["closed"]
        assert comp["residual"] < 1e-10
        for lv, f in zip(comp["failures"], (1, 2)):
            _check_level(lv, f)
            assert lv["arc"] is None  # NaN: no arc length on a sampled component
    code, out, _ = run_cli("smm", "planar4r", "--task", "planar-position", "--target",
                           "1.2,0.8")
    assert code == 0 and "sampled (r = 2)" in out


@pytest.mark.slow
def test_sampled_ranges_are_said_to_be_inner_approximations(run_cli):
    """r >= 2: a sampled range's certified ends are local extremes of the climbs, not the
    range's ends (audit 38 G, 5: the Panda's joint 3 reached -2.843 inside the limits below a
    "certified" -2.567). JSON: ``exact`` false beside ``certified`` true; text: the ends are
    ``local extremes`` and the component line says the ranges are inner approximations.
    r = 1: a closed curve's ranges are exact."""
    d = _json(run_cli, "planar4r", "--task", "planar-position", "--target", "3.0,0.3")
    (comp,) = d["targets"][0]["components"]
    assert comp["sampled"] and len(comp["ranges"]) == 4
    for r in comp["ranges"]:
        assert not r["full"] and r["certified"] is True and r["exact"] is False
    for jr in d["targets"][0]["joint_ranges"]:
        assert all(r["exact"] is False for r in jr["within_limits"] + jr["whole"])
    code, out, _ = run_cli("smm", "planar4r", "--task", "planar-position", "--target",
                           "3.0,0.3")
    flat = " ".join(out.split())
    assert code == 0 and "inner approximations, the true ranges can be wider" in flat
    rows = [line for line in out.splitlines() if line.startswith("joint")][1:]
    assert len(rows) == 4 and all("local extremes" in row and "certified" not in row
                                  for row in rows)
    d = _json(run_cli, P3, "--task", "planar-position", "--target", "1.0,0.3", "--limits",
              "none")
    for comp in d["targets"][0]["components"]:
        assert comp["closed"] and all(r["exact"] is True for r in comp["ranges"])


@pytest.mark.slow
def test_panda_pose_every_output(run_cli, tmp_path):
    files = {k: tmp_path / f"smm.{k}" for k in ("parquet", "png", "html")}
    pytest.importorskip("pyarrow")
    d = _json(run_cli, "panda", "--target", "0.4,0.1,0.5,3.1416,0,0", "--failures", "2",
              "--out", str(files["parquet"]), "--plot", str(files["png"]), "--html",
              str(files["html"]))
    (t,) = d["targets"]
    assert t["count"] >= 2 and all(c["closed"] for c in t["components"])
    for comp in t["components"]:
        assert [lv["f"] for lv in comp["failures"]] == [1, 2]
        _check_level(comp["failures"][0], 1)
        assert comp["failures"][1]["worst"] == 0.0  # f = 2 > r = 1
    cols, _ = read_table(files["parquet"])
    assert len(cols["arc"]) == sum(c["stations"] for c in t["components"])
    assert files["png"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "set_animation" in [c["type"] for c in scene_commands(files["html"].read_text())]


# ------------------------------------------------------------------ bad targets and malformed files
P3_ARGS = ("smm", P3, "--task", "planar-position")


def _smm_files(tmp_path):
    return ["--out", str(tmp_path / "s.csv"), "--plot", str(tmp_path / "s.png"),
            "--html", str(tmp_path / "s.html")]


@pytest.mark.parametrize(
    "argv, match",
    [
        (P3_ARGS + ("--target", "5,0"),
         "--target (5,0) is unreachable: the closest the tip came from 64 seeds is 2.7 away"),
        (P3_ARGS + ("--target", "2.3,0"),
         "--target (2.3,0) is at a singular point: every configuration found that reaches it "
         "(64 of 64 seeds) is singular"),
        (("smm", P3, "--task", "planar", "--target", "1,0.5,0.2"),
         "not redundant: 3 joints for a 3-dimensional task (need n > m); rho is 0 for any "
         "failure; target (1,0.5,0.2) is reached by a finite set of configurations, not a "
         "self-motion manifold: 2 distinct configurations found from 64 seeds"),
        (P3_ARGS + ("--target", "1,2,3"),
         "a planar-position --target takes 2 numbers: x,y (m); got 3 numbers"),
        (P3_ARGS + ("--target", "1,x"), "--target must be comma-separated numbers"),
        (P3_ARGS + ("--target", "1,,2"), "--target has an empty value (position 2 of 3)"),
        (("smm", "table2-7r", "--target", "0.3,0,0.5,0,0,0,2"),
         "a quaternion --target must have unit norm"),
        (("smm", "eq26-jacobian", "--target", "0,0,0,0,0,0"),
         "eq26-jacobian (jacobian) has a constant Jacobian: it has no task coordinates"),
        (("smm", "table1-gsp7", "--target", "0,0,0,0,0,0"),
         "table1-gsp7 (struts) has a constant Jacobian: it has no task coordinates"),
        (P3_ARGS, "one of the arguments --target --targets is required"),
        (P3_ARGS + ("--target", "1,0.3", "--step", "0"), "--step must be a finite number > 0"),
        (P3_ARGS + ("--target", "1,0.3", "--seeds", "0"), "--seeds must be >= 1, got 0"),
    ],
)
def test_smm_bad_targets_are_one_line_and_write_nothing(run_cli, tmp_path, argv, match):
    expect_error(run_cli, *argv, *_smm_files(tmp_path), match=match)
    assert list(tmp_path.iterdir()) == []  # no partial file, no staged file


@pytest.mark.parametrize(
    "name, text, match",
    [
        ("targets", "1.0,0.3\n", "a targets file needs a header row naming its columns; for "
                                 "the planar-position task: x,y"),
        ("targets", "x,z\n1.0,0.3\n", "columns x,z name no planar-position target; expected "
                                      "x,y (in any order)"),
        ("targets", "x,y\n1.0,abc\n", ":2: non-numeric value 'abc' in column 'y'"),
        ("targets", "x,y\n1.0,0.3,2\n", ":2: ragged row: 3 values where 2 are expected"),
        ("targets", "x,y\n", "the table has no data rows"),
        ("limits", "joint,lower,upper\nelbow,0,1\n",
         ":2: unknown joint 'elbow'; valid joints: joint1, joint2, joint3"),
        ("limits", "joint,lower,upper\njoint2,1,-1\n",
         ":2: lower limit 1 of joint2 is above its upper limit -1"),
        ("limits", "joint,lower,upper\njoint2,0,1\njoint2,0,2\n", "joint joint2 is listed twice"),
        ("limits", "name,min,max\njoint2,0,1\n",
         "a limits file needs the header joint,lower,upper (found: name,min,max)"),
        ("limits", "joint,lower,upper\njoint2,0,inf\n", "value 'inf' in column 'upper' is not "
                                                        "finite"),
    ],
)
def test_smm_malformed_files_are_one_line(run_cli, tmp_path, name, text, match):
    path = write(tmp_path, f"{name}.csv", text)
    chosen = ["--targets", path] if name == "targets" else ["--target", "1.0,0.3", "--limits",
                                                            path]
    line = expect_error(run_cli, *P3_ARGS, *chosen, "--out", str(tmp_path / "s.npz"),
                        match=match)
    assert path in line
    assert not (tmp_path / "s.npz").exists()


def test_smm_missing_limits_file(run_cli, tmp_path):
    expect_error(run_cli, *P3_ARGS, "--target", "1,0.3", "--limits", str(tmp_path / "no.csv"),
                 match="cannot read")


def _inside(sm, comp):
    from fault_tolerance.manifolds.torus import inside_limits

    return inside_limits(comp.points, sm.lower, sm.upper, sm.periodic).all(axis=1)


@pytest.mark.parametrize("name", [pytest.param("panda", marks=pytest.mark.slow), "planar4r"])
def test_best_within_the_limits_is_the_best_station_inside_them(name):
    """Per component, the best level within the limits is the station of largest worst-case
    rho among those inside the limits (brute force), the kernel's value there; the same
    level where the overall best is inside; the target's is the best of its components'."""
    if name == "panda":
        mech = ft.load("panda")
        x = [0.4, 0.1, 0.5, 3.1416, 0.0, 0.0]
        sm = ft.self_motion(mech, x, max_failures=2)
    else:  # r = 2: sampled components, the levels of with_best_levels
        mech = ft.load(str(DATA / "planar4r.csv"), task="planar-position")
        sm = ft.self_motion(mech, [1.2, 0.9], limits=np.column_stack(
            [np.full(4, -2.0), np.full(4, 2.0)]))  # about a tenth of the samples inside
    outside = 0
    for comp in sm.components:
        ins = _inside(sm, comp)
        if not ins.any():
            assert comp.best_levels_within == ()
            continue
        for lv, lw in zip(comp.best_levels, comp.best_levels_within):
            f = lw.f
            assert lw.inside_limits and ins[lw.station]
            assert lw.worst == np.nanmax(np.where(ins, comp.worst[:, f - 1], -np.inf))
            assert lw.worst == pytest.approx(
                ft.worst_case(mech, lw.q[None], max_failures=f).worst[0, f - 1], abs=1e-14)
            if lv.inside_limits:
                assert lw is lv
            else:
                outside += 1
                assert lw.worst <= lv.worst
    within = sm.best_levels(within_limits=True)
    assert within and within[0][1].worst == max(
        c.best_levels_within[0].worst for c in sm.components if c.best_levels_within)
    assert outside  # the best stations of some components are outside the limits
    if name == "panda":
        assert not sm.best_levels()[0][1].inside_limits
        d = sm.to_dict()
        assert d["failures_within_limits"][0]["inside_limits"] is True
        assert d["failures_within_limits"][0]["worst"] == within[0][1].worst


def test_summary_names_the_best_within_the_limits(run_cli):
    """Where the best station is outside the limits, the summary says the best inside."""
    code, out, err = run_cli("smm", "panda", "--target", "0.4,0.1,0.5,3.1416,0,0")
    assert code == 0, err
    lines = out.splitlines()
    head = next(k for k, line in enumerate(lines) if line.startswith("best worst-case"))
    assert "outside the limits" in lines[head]
    assert lines[head + 1].startswith("within the limits, best worst-case ρ for f = 1: ")
    assert "inside the limits" in lines[head + 1]


@pytest.mark.slow
def test_refine_finds_the_optimum_search_pose_finds(run_cli):
    """``--refine``: the most fault-tolerant configuration within the limits, refined along
    the components, is the optimum of ``search --pose`` at the same target (to 1e-9; here
    they agree to about 1e-14), inside the limits, on the target, and not below the best
    station within the limits."""
    from fault_tolerance.manifolds.torus import inside_limits

    x = [0.4, 0.1, 0.5, 3.1416, 0.0, 0.0]
    d = _json(run_cli, "panda", "--target", ",".join(map(str, x)), "--refine")
    (ref,) = d["targets"][0]["refined_within_limits"]
    station = d["targets"][0]["failures_within_limits"][0]["worst"]
    panda = ft.load("panda")
    q = np.array(ref["q"])
    assert ref["f"] == 1 and ref["worst"] >= station
    assert inside_limits(q, panda.lower, panda.upper, np.ones(7, dtype=bool)).all()
    e, _ = task_residuals(panda, q[None], task_targets(panda, x))
    assert np.linalg.norm(e) < 1e-10
    assert ft.worst_case(panda, q[None]).worst[0, 0] == pytest.approx(ref["worst"], abs=1e-12)
    found = ft.search(panda, pose=x, max_failures=1, starts=40, min_manipulability=0)
    assert ref["worst"] == pytest.approx(found.level(1).worst, abs=1e-9)
    code, out, err = run_cli("smm", "panda", "--target", ",".join(map(str, x)), "--refine")
    assert code == 0, err
    assert f"refined within the limits, f = 1: worst-case ρ {ref['worst']:.6f}" in out
    # the refined best overall: on the target, at least the best station anywhere and the
    # refined best within the limits; here outside the limits, on another component than
    # the best station (which the station spacing alone would have headlined)
    (top,) = d["targets"][0]["refined"]
    qt = np.array(top["q"])
    e, _ = task_residuals(panda, qt[None], task_targets(panda, x))
    assert np.linalg.norm(e) < 1e-10
    assert ft.worst_case(panda, qt[None]).worst[0, 0] == pytest.approx(top["worst"], abs=1e-12)
    best_station = d["targets"][0]["failures"][0]
    assert top["worst"] >= best_station["worst"] and top["worst"] >= ref["worst"]
    assert not inside_limits(qt, panda.lower, panda.upper, np.ones(7, dtype=bool)).all()
    assert (f"refined, f = 1: worst-case ρ {top['worst']:.6f} on component "
            f"{top['component'] + 1} (outside the limits)") in out


def test_refine_needs_traced_components(run_cli):
    expect_error(run_cli, "smm", "panda", "--task", "position", "--target", "0.4,0.1,0.5",
                 "--refine", match="--refine refines along traced components (r = 1)")


@pytest.mark.slow
def test_sampled_pieces_inside_the_limits_are_told_by_their_ranges(run_cli):
    """r = 4 (Panda, position): the pieces of a sampled component inside the limits are
    listed with their joint ranges, not each as "the whole component" (audit 38)."""
    code, out, err = run_cli("smm", "panda", "--task", "position", "--target", "0.1,-0.5,0.3")
    assert code == 0, err
    assert "pieces inside the limits (physical): 5 (joint ranges of each)" in out
    assert "  piece 2: panda_joint1 [" in out and "the whole component" not in out

"""What people look at says what it shows (the viewer audit, /tmp/audit/viewer items 1-8).

The analysis plot marks critical joints visibly and names the worst; joint labels merge only
where origins coincide or the labels would overlap, and the key says which; the map page's
key gives no advice that cannot help there; mesh robots get blue collars for the working
joints the key lists; --worst F > r says on the page that every set has rho = 0; the smm
plot's title and arc axes carry units; rank --html accepts .htm like every --html.
"""

from __future__ import annotations

import argparse
import html
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.colors import to_hex

import fault_tolerance as ft
from fault_tolerance.viewer import colors
from fault_tolerance.viewer.labels import merge_labels
from fault_tolerance.viewer.marks import compute_marks
from tests.helpers import DATA
from tests.viewer.pages import object_colors, rgb_int, scene_commands


def _labels(page: str) -> dict[str, str]:
    """Label node name -> text of every joint-number sprite of a page."""
    out = {}
    for c in scene_commands(page):
        if c["type"] == "set_object" and c["object"].get("textures"):
            out[c["path"].rsplit("/", 1)[-1]] = c["object"]["textures"][0]["text"]
    return out


# --- 1. analyze --plot ---------------------------------------------------------------------

def test_analysis_plot_draws_critical_joints_and_names_them(panda):
    from fault_tolerance.plots.analysis import CRITICAL_COLOR, report_figure

    rep = ft.analyze(panda.jacobian(), 1, joint_names=panda.joint_names)
    assert rep.critical_joints == ("panda_joint2", "panda_joint4", "panda_joint6")
    ax = report_figure(rep).axes[0]
    marks = [ln for ln in ax.get_lines() if ln.get_marker() == "X"]
    assert len(marks) == 1  # one red marker per critical joint, at rho = 0 on the axis
    np.testing.assert_array_equal(marks[0].get_xdata(), [1, 3, 5])
    np.testing.assert_array_equal(marks[0].get_ydata(), [0.0, 0.0, 0.0])
    assert to_hex(marks[0].get_color()) == CRITICAL_COLOR
    red_ticks = [t.get_text() for t in ax.get_xticklabels()
                 if to_hex(t.get_color()) == CRITICAL_COLOR]
    assert red_ticks == list(rep.critical_joints)
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["critical (ρ = 0 when it fails)", "other joints", "bound (9) = 0.3780"]
    assert ax.get_title() == ("single failures (worst 0.0000: panda_joint2, panda_joint4, "
                              "panda_joint6)")


def test_analysis_plot_keys_the_worst_joint_in_orange(table4):
    from fault_tolerance.plots.analysis import WORST_COLOR, report_figure

    rep = ft.analyze(table4.jacobian(), 1, joint_names=table4.joint_names)
    ax = report_figure(rep).axes[0]
    worst = rep.level(1).worst_joints
    assert worst == ("joint7",)
    orange = [t.get_text() for t in ax.get_xticklabels() if to_hex(t.get_color()) == WORST_COLOR]
    assert orange == ["joint7"]
    bar = ax.patches[6]
    assert to_hex(bar.get_facecolor()) == WORST_COLOR
    assert bar.get_height() == pytest.approx(rep.level(1).worst)
    assert "worst case" in [t.get_text() for t in ax.get_legend().get_texts()]
    assert ax.get_title() == f"single failures (worst {rep.level(1).worst:.4f}: joint7)"


# --- 3. joint labels ------------------------------------------------------------------------

def test_labels_merge_only_coincident_or_overlapping_and_the_key_says_which():
    pts = [("1", np.zeros(3)), ("2", np.array([0.0, 0.0, 1e-5])),  # one point
           ("3", np.array([1.0, 0.0, 0.0])), ("4", np.array([1.05, 0.0, 0.0])),  # overlap
           ("5", np.array([2.0, 0.0, 0.0]))]  # 0.95 from 4: apart
    merged = merge_labels(pts, coincide=1e-3, overlap=0.07)
    assert merged.texts == ("1,2", "", "3,4", "", "5")
    assert merged.coincident == ("1,2",)
    assert merged.key() == (
        "numbers: joint (Jacobian column) numbers; '1,2': joints whose origins coincide "
        "(one label); '3,4': joints closer together than a label, so their labels would "
        "overlap (one label, at the first)")
    apart = merge_labels(pts, coincide=1e-6, overlap=1e-6)
    assert apart.texts == ("1", "2", "3", "4", "5") and apart.key("strut", ", at r_i") == (
        "numbers: strut (Jacobian column) numbers, at r_i")


@pytest.mark.slow  # builds the table4-8r page (~0.4 CPU s)
def test_table4_joints_half_a_metre_apart_keep_their_numbers(table4):
    s = ft.viewer.scene(table4, worst=2)
    assert sorted(_labels(s.html).values(), key=int) == [str(k) for k in range(1, 9)]
    assert "coincide" not in s.html and "overlap" not in s.html


# --- 4. map key -----------------------------------------------------------------------------

@pytest.mark.slow  # a small map and its page (~1 CPU s)
def test_map_page_key_gives_no_package_dir_hint(load_robot):
    from fault_tolerance.viewer.workspace import MAP_LINKS, workspace_html

    res = ft.map("panda", samples=256, voxel=0.3)
    page = workspace_html(res, load_robot("panda", geometry=True))
    key = page.split('id="ft-legend"', 1)[1]
    assert "package-dir" not in page and html.escape(MAP_LINKS) in key


# --- 5. working joints on mesh robots -------------------------------------------------------

def test_mesh_robot_collars_every_joint_in_its_key_colour(panda):
    from fault_tolerance.viewer import geometry

    marks = compute_marks(panda, panda.q0, failed=["panda_joint4"])
    gm, _ = geometry.joint_markers(panda, marks, geometry.chain_reach(panda))
    got = {o.name: tuple(o.meshColor) for o in gm.geometryObjects if o.name != "tool"}
    assert got == {f"marker_{n}": marks.role_of(n).rgba for n in panda.joint_names}
    blue = sorted(n for n in panda.joint_names if marks.role_of(n) is colors.JOINT)
    assert blue == ["panda_joint1", "panda_joint3", "panda_joint5", "panda_joint7"]
    assert dict(marks.key_lines())[colors.JOINT] == "working: " + ", ".join(blue)


@pytest.mark.slow  # the Panda with its meshes (~1.5 CPU s)
def test_panda_page_draws_blue_collars(panda_meshes):
    s = ft.viewer.scene(panda_meshes, failed=["panda_joint4"])
    cols = object_colors(scene_commands(s.html))
    collars = {p.rsplit("marker_", 1)[1]: c for p, c in cols.items() if "marker_" in p}
    assert collars == {n: rgb_int(colors.JOINT) for n in ("panda_joint1", "panda_joint3",
                                                          "panda_joint5", "panda_joint7")} | {
        "panda_joint2": rgb_int(colors.CRITICAL), "panda_joint4": rgb_int(colors.FAILED),
        "panda_joint6": rgb_int(colors.CRITICAL)}
    assert _labels(s.html) == {"label0": "1,2", "label2": "3,4", "label4": "5,6,7"}


# --- 6. --worst F > r -----------------------------------------------------------------------

def test_worst_beyond_r_says_every_set_has_rho_zero(table2):
    marks = compute_marks(table2, table2.q0, worst=2)
    assert marks.r == 1 and marks.worst_is_structural
    red = dict(marks.key_lines())[colors.FAILED]
    assert red == ("every set of 2 joints has rho = 0 (f = 2 > r = n - m = 1); the red set is "
                   "one of them, not a worst case: joint1, joint2")
    assert "worst case of" not in marks.legend_html()
    one = compute_marks(table2, table2.q0, worst=1)
    assert not one.worst_is_structural
    assert dict(one.key_lines())[colors.FAILED].startswith("worst case of 1 failure: ")


# --- 7. smm --plot --------------------------------------------------------------------------

def test_smm_title_shows_the_target_angles_in_the_chosen_unit():
    from fault_tolerance.plots.smm import _target_text

    sm = SimpleNamespace(task="spatial", target=np.array([0.4, 0.1, 0.5, np.pi, 0.0, 0.0]))
    assert _target_text(sm, degrees=True) == "0.4,0.1,0.5,180,0,0) (angles in deg)"
    assert _target_text(sm, degrees=False) == "0.4,0.1,0.5,3.142,0,0) (angles in rad)"
    pos = SimpleNamespace(task="planar-position", target=np.array([1.0, 0.3]))
    assert _target_text(pos, degrees=True) == "1,0.3)"


@pytest.mark.slow  # traces a self-motion and draws it twice (~0.6 CPU s)
def test_smm_arc_axes_have_units(load_robot):
    from fault_tolerance.plots.smm import smm_figure

    planar3r = load_robot(str(DATA / "planar3r.csv"), task="planar-position")
    sm = ft.self_motion(planar3r, [1.0, 0.3], limits="none")
    rad = smm_figure(sm)
    deg = smm_figure(sm, degrees=True)
    k = len(sm.components)  # the q axis and the rho axis of each component, then the planes
    arcs_rad = [ax.get_xlabel() for ax in rad.axes[1:2 * k:2]]
    arcs_deg = [ax.get_xlabel() for ax in deg.axes[1:2 * k:2]]
    assert set(arcs_rad) == {"arc length (rad)"} and set(arcs_deg) == {"arc length (deg)"}
    line = rad.axes[0].get_lines()[0]
    np.testing.assert_allclose(deg.axes[0].get_lines()[0].get_xdata(),
                               np.rad2deg(line.get_xdata()))


# --- 8. rank --html -------------------------------------------------------------------------

def test_rank_html_accepts_htm_like_every_html(tmp_path):
    from fault_tolerance.cli.rank import _check_outputs
    from fault_tolerance.errors import InputError

    args = argparse.Namespace(out=None, plot=None, html=str(tmp_path / "x.htm"),
                              dh_out_dir=None)
    _check_outputs(args)  # no error
    args.html = str(tmp_path / "x.txt")
    with pytest.raises(InputError, match=r"\.html"):
        _check_outputs(args)


# --- 6. meshes that are not found ------------------------------------------------------------

_MESH_URDF = """<?xml version="1.0"?>
<robot name="meshy"><link name="base"/>
<link name="l1"><visual><geometry><mesh filename="{one}"/></geometry></visual></link>
<link name="l2"><visual><geometry><mesh filename="{two}"/></geometry></visual></link>
<link name="l3"/><link name="tool0"/>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.3"/>
<axis xyz="0 0 1"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/>
<axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.3 0 0"/>
<axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
<joint name="tip" type="fixed"><parent link="l3"/><child link="tool0"/>
<origin xyz="0.1 0 0"/></joint></robot>
"""


def test_a_missing_mesh_is_named_in_the_key(tmp_path):
    """One mesh not found drops every mesh (Pinocchio loads them whole or not at all): the
    key names the missing file and where it looked, and suggests --package-dir only for
    package:// meshes (it suggested it even when it was given, audit 38)."""
    from fault_tolerance.robot.loaders.meshes import missing_meshes
    from fault_tolerance.viewer.scene import generated_links_key

    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "box.stl").write_text("solid box\nendsolid box\n")
    path = tmp_path / "arm.urdf"
    path.write_text(_MESH_URDF.format(one="meshes/box.stl", two="missing/l2.dae"))
    mech = ft.load(str(path))
    assert mech.visual_model is None
    assert missing_meshes(path, mech.package_dirs) == ("missing/l2.dae",)
    key = generated_links_key(mech)
    assert "1 mesh file(s) not found (missing/l2.dae; searched " in key
    assert str(tmp_path.resolve()) in key and "package-dir" not in key
    path.write_text(_MESH_URDF.format(one="package://pkg/meshes/box.stl",
                                      two="package://pkg/none.dae"))
    mech = ft.load(str(path), package_dirs=[str(tmp_path)])
    assert missing_meshes(path, mech.package_dirs) == ("package://pkg/none.dae",)
    assert "give --package-dir DIR" in generated_links_key(mech)
    bare = tmp_path / "bare.urdf"
    bare.write_text(_MESH_URDF.replace('<visual><geometry><mesh filename="{one}"/></geometry>'
                                       '</visual>', "").replace(
        '<visual><geometry><mesh filename="{two}"/></geometry></visual>', ""))
    assert generated_links_key(ft.load(str(bare))) == (
        "links: generated (the description has no meshes)")

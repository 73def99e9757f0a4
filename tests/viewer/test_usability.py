"""Viewer pages a new user can read: joint numbers apart, the camera outside the robot, the
map's voxels where the tip reaches them (a small page), an honest colour key.

Checked on the meshcat commands embedded in the static pages (no browser).
"""

from __future__ import annotations

import numpy as np
import pytest

import fault_tolerance as ft
from fault_tolerance.viewer.labels import merge_coincident
from fault_tolerance.viewer.marks import compute_marks
from tests.viewer.pages import scene_commands


def _labels(cmds):
    out = []
    for c in cmds:
        if c["type"] == "set_object" and c["object"].get("textures"):
            text = c["object"]["textures"][0].get("text")
            if text is not None:
                out.append(text)
    return out


def test_merge_coincident_joins_labels_at_one_point():
    pts = [("1", np.zeros(3)), ("2", np.array([0.0, 0.0, 0.001])), ("3", np.ones(3)),
           ("4", np.array([1.0, 1.0, 1.02]))]
    assert merge_coincident(pts, 0.05) == ["1,2", "", "3,4", ""]  # label k stays joint k's
    assert merge_coincident(pts, 0.0001) == ["1", "2", "3", "4"]


@pytest.mark.slow
def test_panda_joint_numbers_at_one_origin_are_one_label(panda_meshes):
    s = ft.viewer.scene(panda_meshes)
    labels = _labels(scene_commands(s.html))
    # joints 1 and 2 share their origin, and 5, 6 (and 7 next to them) the wrist's
    assert "1,2" in labels and any(t.startswith("5,6") for t in labels)
    assert sorted(int(k) for t in labels for k in t.split(",")) == list(range(1, 8))


def test_camera_is_outside_every_mesh(load_robot):
    import importlib

    scene_mod = importlib.import_module("fault_tolerance.viewer.scene")
    pr2 = load_robot("pr2", geometry=True)
    center, radius = scene_mod.body_sphere(pr2, pr2.configuration(pr2.q0))
    s = ft.viewer.scene(pr2)
    assert np.linalg.norm(s.info.camera - center) > radius  # not inside the robot
    # and it still looks at the analyzed chain (the arm), not at the whole robot
    np.testing.assert_allclose(s.info.center, 0.5 * (
        scene_mod._chain_points(pr2, pr2.q0).min(axis=0)
        + scene_mod._chain_points(pr2, pr2.q0).max(axis=0)), atol=1e-9)


def test_key_says_when_criticality_was_not_computed(load_robot):
    xarm = load_robot("xarm7")
    marks = compute_marks(xarm, xarm.q_reference)  # singular: nothing to say about critical
    text = marks.legend()
    assert "not computed here" in text and "critical (rho = 0 when it fails alone): none" \
        not in text
    regular = compute_marks(xarm, xarm.q0)
    assert "not computed" not in regular.legend()


@pytest.mark.slow
def test_map_page_draws_voxels_where_they_are(tmp_path):
    from fault_tolerance.viewer.workspace import write_workspace_html

    res = ft.map("panda", samples=2048, voxel=0.1)
    mech = ft.load("panda", geometry=True)
    out = write_workspace_html(res, mech, tmp_path / "map.html")
    page = out.read_text()
    cmds = scene_commands(page)
    cloud = [c for c in cmds if c["type"] == "set_object" and c["path"].endswith("_workspace")]
    assert len(cloud) == 1
    geom = cloud[0]["object"]["geometries"][0]["data"]["attributes"]["position"]
    data = geom["array"]
    pos = np.frombuffer(getattr(data, "data", data), dtype=np.float32).reshape(-1, 3)
    keep = ~np.isnan(res.workspace.best)
    np.testing.assert_allclose(pos, res.workspace.centers[keep], atol=1e-6)  # no shift
    mat = cloud[0]["object"]["materials"][0]
    assert mat["transparent"] is True and 0 < mat["opacity"] < 1
    assert "hide them in the controls" in page and "shifted" not in page
    assert len(page) < 3_000_000  # the generated chain, not 15 MB of meshes

"""Put a mechanism into a meshcat scene: geometry through Pinocchio, colours, camera.

:func:`populate` draws into any ``meshcat.Visualizer`` (a live server's or the in-memory
recorder of :mod:`.export`), so the served page and the standalone HTML show the same
scene. Geometry is placed by Pinocchio's forward kinematics of the mechanism's model
(``pinocchio.visualize.MeshcatVisualizer``).

Camera (meshcat 0.3.2): ``MeshcatVisualizer.setCameraPosition`` fails ("'Visualizer'
object has no attribute 'set_cam_pos'"), and the viewer's orbit controls always look at
the world origin, even when ``/Cameras/default`` is translated. So the scene root
``/meshcat`` is shifted to put the mechanism's centre at the origin, and the camera is
placed with the ``position`` property of ``/Cameras/default/rotated/<object>`` (three.js
coordinates, y up) at a distance that fits the mechanism's bounding sphere.
"""

from __future__ import annotations

import math
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.errors import ViewerError
from fault_tolerance.viewer import colors, geometry
from fault_tolerance.viewer.labels import (
    COINCIDENT,
    OVERLAP,
    MergedLabels,
    add_labels,
    merge_labels,
)
from fault_tolerance.viewer.marks import JointMarks

#: Vertical field of view of meshcat's default camera, degrees.
CAMERA_FOV = 75.0
#: Direction from the target to the camera in the world (z up): the oblique view of the
#: Robotics Toolbox figures (azimuth -37.5 deg, elevation 30 deg).
VIEW_DIRECTION = np.array([0.527, -0.687, 0.5])


@dataclass(frozen=True, eq=False)
class SceneInfo:
    """What :func:`populate` drew.

    Attributes:
        kind: ``"chain"`` (generated arm), ``"meshes"`` (URDF meshes) or ``"struts"``.
        center: world point at the centre of the view, shape (3,), metres.
        radius: radius of the bounding sphere around ``center``, metres.
        camera: camera position in the world, shape (3,), metres.
        extra: legend lines (role, text) for the parts other than joints.
        root: meshcat path of the mechanism's geometry.
        visualizers: Pinocchio's ``MeshcatVisualizer`` of each drawn geometry model (the
            arm, and its joint markers over meshes): what an animation moves.
        label_lift: world offset (3,) of the joint-number labels from the joint origins
            (labels ``<root>_labels/label<k>``), or None for a strut platform.
    """

    kind: str
    center: np.ndarray
    radius: float
    camera: np.ndarray
    extra: tuple[tuple[colors.Role, str], ...]
    root: str
    visualizers: tuple[Any, ...] = ()
    label_lift: np.ndarray | None = None


def node_name(name: str) -> str:
    """A meshcat-safe node name (letters, digits, '_' and '-')."""
    return re.sub(r"[^A-Za-z0-9_-]+", "_", name) or "robot"


def _visualizer(model: Any, visual_model: Any, vis: Any, root: str) -> Any:
    from pinocchio.visualize import MeshcatVisualizer

    viz = MeshcatVisualizer(model, None, visual_model)
    viz.initViewer(viewer=vis)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        viz.loadViewerModel(rootNodeName=root)
    return viz


def _has_meshes(mech: Any) -> bool:
    return mech.visual_model is not None and len(mech.visual_model.geometryObjects) > 0


def _recolour_failed_links(viz: Any, mech: Any, marks: JointMarks) -> int:
    """Draw the meshes of each failed joint's body red; returns how many were recoloured.

    meshcat draws Collada (.dae) meshes with their own materials, so a red ``meshColor``
    does not show; the mesh is re-sent as a plain triangle mesh with a red material.
    """
    import coal
    import meshcat.geometry as mg
    import pinocchio as pin
    from pinocchio.visualize.meshcat_visualizer import loadMesh

    red_ids = {int(j) for n, j in zip(mech.joint_names, mech.joint_ids) if n in marks.red}
    count = 0
    for obj in viz.visual_model.geometryObjects:
        if obj.parentJoint not in red_ids:
            continue
        if not isinstance(obj.geometry, coal.BVHModelBase) or not np.allclose(obj.meshScale, 1):
            continue
        mesh = loadMesh(obj.geometry)
        material = mg.MeshPhongMaterial(color=0xDB1414)
        node = viz.viewer[viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)]
        node.set_object(mesh, material)
        count += 1
    return count


def _chain_points(mech: Any, q: np.ndarray) -> np.ndarray:
    """World positions of the base, the analyzed joint origins and the tip at q, (n + 2, 3)."""
    import pinocchio as pin

    model = mech.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, mech.configuration(q))
    pts = [np.zeros(3)] + [np.array(data.oMi[j].translation) for j in mech.joint_ids]
    pts.append(np.array(data.oMf[mech.frame_id].translation))
    return np.array(pts)


def body_sphere(mech: Any, full_q: np.ndarray) -> tuple[np.ndarray, float] | None:
    """(centre (3,), radius) of a sphere around every visual geometry of the robot.

    ``full_q``: the model's full configuration (nq,) (:meth:`Mechanism.configuration`).

    Each geometry's local bounding sphere (coal's AABB centre and radius, scaled), placed by
    Pinocchio's forward kinematics; None without visual geometry.
    """
    import pinocchio as pin

    vm = mech.visual_model
    if vm is None or not len(vm.geometryObjects):
        return None
    data, gdata = mech.model.createData(), pin.GeometryData(vm)
    pin.forwardKinematics(mech.model, data, full_q)
    pin.updateGeometryPlacements(mech.model, data, vm, gdata)
    centers, radii = [], []
    for k, obj in enumerate(vm.geometryObjects):
        geom = obj.geometry
        geom.computeLocalAABB()
        scale = np.asarray(obj.meshScale, dtype=float)
        centers.append(gdata.oMg[k].act(np.asarray(geom.aabb_center) * scale))
        radii.append(float(geom.aabb_radius) * float(np.max(np.abs(scale))))
    c, r = np.array(centers), np.array(radii)
    mid = 0.5 * ((c - r[:, None]).min(axis=0) + (c + r[:, None]).max(axis=0))
    return mid, float(np.max(np.linalg.norm(c - mid, axis=1) + r))


def _frame_camera(vis: Any, points: np.ndarray, pad: float,
                  body: tuple[np.ndarray, float] | None = None
                  ) -> tuple[np.ndarray, float, np.ndarray]:
    """Shift the scene and place the camera so that ``points`` (k, 3) fill the view.

    ``body``: a sphere (centre, radius) around the whole robot (:func:`body_sphere`): the
    camera, on the ray from the chain's centre along :data:`VIEW_DIRECTION`, stays outside
    it, so it never sits inside the robot when the analyzed chain is one arm of a larger one.
    """
    import meshcat.transformations as tf

    lo, hi = points.min(axis=0), points.max(axis=0)
    center = 0.5 * (lo + hi)
    radius = float(np.max(np.linalg.norm(points - center, axis=1))) + pad
    radius = max(radius, 1e-3)
    distance = 1.0 * radius / math.sin(math.radians(CAMERA_FOV / 2))
    u = VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION)
    if body is not None:
        distance = max(distance, 1.05 * _exit_distance(center, u, body[0], body[1] + pad))
    offset = distance * u
    vis["/meshcat"].set_transform(tf.translation_matrix(-center))
    cam = vis["/Cameras/default/rotated/<object>"]
    # three.js (y up) coordinates of the world offset (x, y, z): (x, z, -y).
    cam.set_property("position", [float(offset[0]), float(offset[2]), float(-offset[1])])
    cam.set_property("near", float(max(1e-3, 0.01 * radius)))
    cam.set_property("far", float(max(100.0, 10 * distance)))
    return center, radius, center + offset


def _exit_distance(start: np.ndarray, u: np.ndarray, center: np.ndarray, radius: float
                   ) -> float:
    """Distance along the unit ray start + t u at which it leaves the sphere (center, radius)."""
    d = start - center
    b = float(d @ u)
    c = float(d @ d) - radius * radius
    disc = b * b - c
    return max(0.0, -b + math.sqrt(disc)) if disc > 0 else 0.0


def _number(vis: Any, root: str, positions: Any, size: float, reach: float) -> MergedLabels:
    """Label the joints 1..n at their world positions (k, 3); coinciding ones as one.

    Labels whose origins coincide (within :data:`~.labels.COINCIDENT` of the arm's
    ``reach``, metres) are one label, and so are labels closer than
    :data:`~.labels.OVERLAP` of a label's ``size`` (they would overlap on screen); the
    result says which is which, for the key.
    """
    labels = [(str(k + 1), p) for k, p in enumerate(np.asarray(positions, float))]
    merged = merge_labels(labels, COINCIDENT * reach, OVERLAP * size)
    add_labels(vis, f"/meshcat/{root}_labels",
               [(t, p) for t, (_, p) in zip(merged.texts, labels)], size)
    return merged


def _setup_background(vis: Any, grid: bool) -> None:
    vis["/Background"].set_property("top_color", list(colors.BACKGROUND_TOP))
    vis["/Background"].set_property("bottom_color", list(colors.BACKGROUND_BOTTOM))
    vis["/Grid"].set_property("visible", bool(grid))
    vis["/Axes"].set_property("visible", False)


def _populate_meshes(vis: Any, mech: Any, marks: JointMarks, root: str, full_q: np.ndarray,
                     points: np.ndarray) -> SceneInfo:
    """:func:`populate` for a robot with meshes: its meshes, the joint collars, the tool."""
    viz = _visualizer(mech.model, mech.visual_model.copy(), vis, root)
    recoloured = _recolour_failed_links(viz, mech, marks)
    reach = geometry.chain_reach(mech)
    gm, _ = geometry.joint_markers(mech, marks, reach)
    markers = _visualizer(mech.model, gm, vis, f"{root}_markers")
    viz.display(full_q)
    markers.display(full_q)
    center, radius, camera = _frame_camera(vis, points, 0.12 * reach, body_sphere(mech, full_q))
    numbers = _number(vis, root, points[1:-1], 0.12 * reach, reach)
    extra = [(colors.LINK, "links: the robot's own meshes")]
    if recoloured:
        extra.append((colors.FAILED, "the link each failed joint drives (its own body's meshes)"))
    extra.append((colors.TOOL, f"tool (tip frame {mech.tip_frame})"))
    extra.append((colors.LABEL, numbers.key()))
    return SceneInfo("meshes", center, radius, camera, tuple(extra), f"/meshcat/{root}",
                     (viz, markers), np.zeros(3))


def generated_links_key(mech: Any) -> str:
    """The key's line for generated links of a URDF robot: why its own meshes are not drawn.

    Names the mesh files that were not found (Pinocchio loads all of a robot's meshes or
    none) and the directories searched, or says the description has no meshes.
    """
    from fault_tolerance.robot.loaders.meshes import mesh_files, missing_meshes

    if mech.urdf_path is None or not mesh_files(mech.urdf_path):
        return "links: generated (the description has no meshes)"
    missing = missing_meshes(mech.urdf_path, mech.package_dirs)
    if not missing:
        return "links: generated, its meshes could not be loaded"
    shown = ", ".join(missing[:3]) + (f" and {len(missing) - 3} more" if len(missing) > 3
                                      else "")
    here = Path(mech.urdf_path).resolve().parent
    searched = ", ".join(dict.fromkeys([str(here)] + [str(Path(d).resolve())
                                                       for d in mech.package_dirs]))
    hint = ("; for package:// meshes give --package-dir DIR (the folder holding the package)"
            if any(n.startswith("package://") for n in missing) else "")
    return (f"links: generated, every mesh dropped: {len(missing)} mesh file(s) not found "
            f"({shown}; searched {searched}){hint}")


def populate(vis: Any, mech: Any, q: np.ndarray, marks: JointMarks, *, grid: bool = False,
             links: str = "") -> SceneInfo:
    """Draw ``mech`` at configuration ``q`` into the meshcat visualizer ``vis``.

    Args:
        vis: a ``meshcat.Visualizer``.
        mech: the mechanism (DH, URDF, example-robot-data or strut source).
        q: configuration, shape (n,) (ignored for struts).
        marks: highlighted joints.
        grid: show meshcat's ground grid (hidden by default; the scene is shifted to
            centre the mechanism, so the grid would not be at the floor).
        links: the key's line for the links of a generated chain of a URDF robot (default:
            no meshes were loaded, with the --package-dir hint).

    Raises:
        ViewerError: a Jacobian-matrix source (it has no geometry).
    """
    root = node_name(str(mech.name))
    _setup_background(vis, grid)
    if mech.source == "struts":
        model, gm, sizes = geometry.strut_geometry(mech, marks)
        viz = _visualizer(model, gm, vis, root)
        viz.display(np.zeros(model.nq))
        base, top, _ = geometry.strut_endpoints(mech.struts)
        center, radius, camera = _frame_camera(vis, np.vstack([base, top]), sizes.marker_radius)
        lift = np.array([0.0, 0.0, 2.5 * sizes.marker_radius])
        numbers = _number(vis, root, [r + lift for r in mech.struts[:, 3:6]],
                          0.45 * sizes.scale, 2 * sizes.scale)
        extra = (
            (colors.BASE, "base attachment points (strut ends)"),
            (colors.TOOL, "platform attachment points (strut ends)"),
            (colors.LINK, "closest points r_i and the origin"),
            (colors.LABEL, numbers.key("strut", ", at r_i")),
        )
        return SceneInfo("struts", center, radius, camera, extra, f"/meshcat/{root}")
    if mech.model is None:
        raise ViewerError(
            f"{mech.name} is a {mech.source} source (a Jacobian matrix) and has no geometry "
            "to draw; view a DH table, a strut table, a URDF or an example-robot-data robot"
        )
    full_q = mech.configuration(q)
    points = _chain_points(mech, q)
    if _has_meshes(mech):
        return _populate_meshes(vis, mech, marks, root, full_q, points)
    gm, sizes = geometry.chain_geometry(mech, marks)
    viz = _visualizer(mech.model, gm, vis, root)
    viz.display(full_q)
    center, radius, camera = _frame_camera(vis, points, sizes.joint_length)
    lift = np.array([0.0, 0.0, 1.6 * sizes.joint_radius])
    numbers = _number(vis, root, points[1:-1] + lift, 0.6 * sizes.scale,
                      geometry.chain_reach(mech))
    if mech.source == "dh":
        links = "links: offsets d_i along each joint axis, then common normals a_i"
    else:
        links = links or generated_links_key(mech)
    extra = (
        (colors.LINK, links),
        (colors.BASE, "base"),
        (colors.TOOL, f"tool (tip frame {mech.tip_frame})"),
        (colors.LABEL, numbers.key()),
    )
    return SceneInfo("chain", center, radius, camera, extra, f"/meshcat/{root}", (viz,), lift)

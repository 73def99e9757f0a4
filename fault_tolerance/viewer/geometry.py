"""Generated geometry: DH arms, joint markers on URDF robots, and strut platforms.

A DH table (or a URDF without meshes) has no geometry, so it is drawn as in the paper's
Figs. 3 and 7: each joint axis as a cylinder along the joint's z axis at the joint origin
(a box for a prismatic joint), the links as capsules along the offsets d_i (first, along
the joint axis) and the common normals a_i, a base disc and a tool sphere. A strut table
is drawn as in Figs. 1, 2, 5 and 6: each strut as a segment of its line around the closest
point r_i, with base and platform attachment markers.

Everything is a ``pin.GeometryModel`` whose objects are fixed in the bodies of the
mechanism's Pinocchio model, so Pinocchio's forward kinematics places them
(:class:`pinocchio.visualize.MeshcatVisualizer`). Sizes scale with the mechanism.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.viewer import colors
from fault_tolerance.viewer.marks import JointMarks

#: Segments shorter than this fraction of the length scale are not drawn.
MIN_SEGMENT = 1e-6


@dataclass(frozen=True)
class Sizes:
    """Marker sizes for one mechanism, all proportional to its length scale (metres).

    Attributes:
        scale: the length scale (mean length of the non-zero link segments).
        joint_radius: radius of a joint-axis cylinder.
        joint_length: length of a joint-axis cylinder.
        link_radius: radius of a link capsule or strut.
        marker_radius: radius of the tool and attachment spheres.
    """

    scale: float

    @property
    def joint_radius(self) -> float:  # noqa: D102
        return 0.13 * self.scale

    @property
    def joint_length(self) -> float:  # noqa: D102
        return 0.55 * self.scale

    @property
    def link_radius(self) -> float:  # noqa: D102
        return 0.05 * self.scale

    @property
    def marker_radius(self) -> float:  # noqa: D102
        return 0.09 * self.scale


def _segment_placement(p0: np.ndarray, p1: np.ndarray) -> tuple[Any, float]:
    """SE3 of a z-aligned primitive centred between p0 and p1, and the segment length."""
    import pinocchio as pin

    d = np.asarray(p1, float) - np.asarray(p0, float)
    length = float(np.linalg.norm(d))
    rot = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), d / length).matrix()
    return pin.SE3(rot, 0.5 * (np.asarray(p0, float) + np.asarray(p1, float))), length


def _axis_placement(origin: np.ndarray, axis: np.ndarray) -> Any:
    """SE3 at ``origin`` whose z axis is ``axis``."""
    import pinocchio as pin

    a = np.asarray(axis, float)
    rot = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), a / np.linalg.norm(a)).matrix()
    return pin.SE3(rot, np.asarray(origin, float))


def _add(gm: Any, name: str, joint: int, placement: Any, shape: Any, role: colors.Role) -> None:
    import pinocchio as pin

    obj = pin.GeometryObject(name, int(joint), placement, shape)
    obj.meshColor = role.array
    gm.addGeometryObject(obj)


def _link_paths(model: Any, joint_ids: tuple[int, ...], tip_frame_id: int) -> list[tuple]:
    """Each link as (parent joint, [points]) in that joint's frame: along z first, then across.

    The path from a joint origin to the next joint origin (or the tip) goes first along the
    joint axis (the DH offset d_i) and then across (the common normal a_i), which is exact
    for both DH conventions. The first path starts at the world origin (the base).
    """
    paths = []
    chain = [0, *joint_ids]
    for parent, child in itertools.pairwise(chain):
        t = np.array(model.jointPlacements[child].translation)
        paths.append((parent, [np.zeros(3), np.array([0.0, 0.0, t[2]]), t]))
    frame = model.frames[int(tip_frame_id)]
    t = np.array(frame.placement.translation)
    paths.append((int(frame.parentJoint), [np.zeros(3), np.array([0.0, 0.0, t[2]]), t]))
    return paths


def _scale(paths: list[tuple]) -> float:
    lengths = [
        float(np.linalg.norm(b - a)) for _, pts in paths for a, b in itertools.pairwise(pts)
    ]
    total = max(lengths, default=0.0)
    nonzero = [x for x in lengths if x > MIN_SEGMENT * max(total, 1e-12)]
    return float(np.mean(nonzero)) if nonzero else 0.1


def chain_sizes(mech: Any) -> Sizes:
    """Marker sizes of a serial mechanism, from its link lengths."""
    return Sizes(_scale(_link_paths(mech.model, tuple(mech.joint_ids), mech.frame_id)))


def joint_axes(mech: Any) -> list[np.ndarray]:
    """Each analyzed joint's axis in its own joint frame, shape (3,) each.

    Read from Pinocchio's joint Jacobian (motion subspace) in the joint's LOCAL frame:
    the angular part for revolute joints, the linear part for prismatic ones.
    """
    import pinocchio as pin

    model, data = mech.model, model_data(mech)
    q = mech.configuration(mech.q0)
    axes = []
    for jid, kind in zip(mech.joint_ids, mech.joint_types):
        J = np.asarray(pin.computeJointJacobian(model, data, q, int(jid))).reshape(6, model.nv)
        col = J[:, model.joints[jid].idx_v]
        vec = col[:3] if kind == "prismatic" else col[3:]
        axes.append(np.array(vec) / np.linalg.norm(vec))
    return axes


def model_data(mech: Any) -> Any:
    """A fresh ``pin.Data`` for the mechanism's model (not the mechanism's cached one)."""
    return mech.model.createData()


def chain_geometry(mech: Any, marks: JointMarks) -> tuple[Any, Sizes]:
    """Generated geometry of a serial arm (DH table, or URDF without meshes).

    Returns:
        (geometry model, sizes): a ``pin.GeometryModel`` on ``mech.model`` with one
        cylinder (box when prismatic) per analyzed joint coloured by its role, link
        capsules, a base disc and a tool sphere.
    """
    import coal
    import pinocchio as pin

    model = mech.model
    paths = _link_paths(model, tuple(mech.joint_ids), mech.frame_id)
    sizes = Sizes(_scale(paths))
    gm = pin.GeometryModel()
    _add(gm, "base", 0, pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.5 * sizes.link_radius])),
         coal.Cylinder(2.2 * sizes.joint_radius, sizes.link_radius), colors.BASE)
    min_len = MIN_SEGMENT * sizes.scale
    for k, (parent, pts) in enumerate(paths):
        for s, (a, b) in enumerate(itertools.pairwise(pts)):
            if np.linalg.norm(b - a) <= min_len:
                continue
            placement, length = _segment_placement(a, b)
            _add(gm, f"link{k}_{s}", parent, placement,
                 coal.Capsule(sizes.link_radius, length), colors.LINK)
    for name, jid, kind, axis in zip(mech.joint_names, mech.joint_ids, mech.joint_types,
                                     joint_axes(mech)):
        role = marks.role_of(name)
        placement = _axis_placement(np.zeros(3), axis)
        if kind == "prismatic":
            w = 1.6 * sizes.joint_radius
            shape = coal.Box(w, w, sizes.joint_length)
        else:
            shape = coal.Cylinder(sizes.joint_radius, sizes.joint_length)
        _add(gm, f"joint_{name}", jid, placement, shape, role)
    tip = model.frames[mech.frame_id]
    _add(gm, "tool", tip.parentJoint, tip.placement, coal.Sphere(sizes.marker_radius),
         colors.TOOL)
    return gm, sizes


def joint_markers(mech: Any, marks: JointMarks, reach: float) -> tuple[Any, Sizes]:
    """A collar around every joint of a meshed (URDF) robot, coloured by its role; the tool.

    Failed joints red, critical ones orange, the working ones blue (slimmer and longer), as
    in the key.

    Args:
        mech: the mechanism (with a Pinocchio model).
        marks: which joints are highlighted.
        reach: the arm's length scale in metres (sets the collar size).
    """
    import coal
    import pinocchio as pin

    sizes = Sizes(reach)
    gm = pin.GeometryModel()
    for name, jid, axis in zip(mech.joint_names, mech.joint_ids, joint_axes(mech)):
        role = marks.role_of(name)
        # a working joint's collar is slimmer and longer: the failed and critical ones stand
        # out, and it still shows past a highlighted collar at the same origin
        kr, kl = (0.7, 1.6) if role is colors.JOINT else (1.0, 1.0)
        _add(gm, f"marker_{name}", jid, _axis_placement(np.zeros(3), axis),
             coal.Cylinder(kr * 0.065 * reach, kl * 0.07 * reach), role)
    model = mech.model
    tip = model.frames[mech.frame_id]
    _add(gm, "tool", tip.parentJoint, tip.placement, coal.Sphere(0.02 * reach), colors.TOOL)
    return gm, sizes


def chain_reach(mech: Any) -> float:
    """Sum of the distances between consecutive joint origins and the tip (metres)."""
    paths = _link_paths(mech.model, tuple(mech.joint_ids), mech.frame_id)
    total = sum(float(np.linalg.norm(pts[-1])) for _, pts in paths[1:])
    return total if total > 0 else 1.0


def strut_endpoints(struts: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Base and platform ends of each strut segment, shapes (n, 3) and (n, 3), and its half length.

    Strut i lies on the line through r_i with direction n_i. With attachment positions
    (rows [n_i, r_i, tb_i, tp_i], shape (n, 8)) the segment is the finite strut from
    r_i + tb_i n_i (base) to r_i + tp_i n_i (platform), and the half length is half the longest
    strut; otherwise it is r_i -+ s n_i with s = 0.75 max_i |r_i| (base end first).
    """
    arr = np.asarray(struts, float)
    n_dir = arr[:, :3] / np.linalg.norm(arr[:, :3], axis=1, keepdims=True)
    r = arr[:, 3:6]
    if arr.shape[1] >= 8:
        base, top = r + arr[:, 6:7] * n_dir, r + arr[:, 7:8] * n_dir
        half = 0.5 * float(np.max(np.linalg.norm(top - base, axis=1)))
        return base, top, half if half > 0 else 1.0
    radius = float(np.max(np.linalg.norm(r, axis=1)))
    s = 0.75 * (radius if radius > 0 else 1.0)
    return r - s * n_dir, r + s * n_dir, s


def strut_geometry(mech: Any, marks: JointMarks) -> tuple[Any, Any, Sizes]:
    """Geometry of a strut table (rows [n_i, r_i]) on a model with no joints.

    Returns:
        (model, geometry model, sizes): an empty ``pin.Model`` (the world only) and a
        ``pin.GeometryModel`` with one cylinder per strut coloured by its role, base and
        platform attachment spheres, the closest points r_i and the platform origin.
    """
    import coal
    import pinocchio as pin

    base, top, s = strut_endpoints(mech.struts)
    sizes = Sizes(s)
    gm = pin.GeometryModel()
    for i, name in enumerate(mech.joint_names):
        placement, length = _segment_placement(base[i], top[i])
        _add(gm, f"strut_{name}", 0, placement,
             coal.Cylinder(0.6 * sizes.link_radius, length), marks.role_of(name))
        _add(gm, f"base_{name}", 0, pin.SE3(np.eye(3), base[i]),
             coal.Sphere(sizes.marker_radius), colors.BASE)
        _add(gm, f"platform_{name}", 0, pin.SE3(np.eye(3), top[i]),
             coal.Sphere(sizes.marker_radius), colors.TOOL)
        _add(gm, f"closest_{name}", 0, pin.SE3(np.eye(3), mech.struts[i, 3:6]),
             coal.Sphere(0.45 * sizes.marker_radius), colors.LINK)
    _add(gm, "origin", 0, pin.SE3.Identity(), coal.Sphere(0.7 * sizes.marker_radius), colors.LINK)
    return pin.Model(), gm, sizes

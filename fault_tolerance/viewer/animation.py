"""An arm moving along its self-motion: a standalone meshcat page with an animation.

The arm is drawn by :func:`.scene.populate` at the first frame; every geometry object, the
joint-number labels and one orange halo per joint are then keyed, frame by frame, in a
``meshcat.animation.Animation`` (recorded by the in-memory recorder of :mod:`.export`, so the
static page plays it: ``set_animation``). The tip stays on the target while the joints move.

Frames follow a traced component (r = 1) at a uniform speed along its arc length: the
stations, interpolated in joint space to about :data:`FRAME_STEP` apart (at most
SECONDS * FPS frames), and the critical points themselves. A joint's halo is shown for
:data:`HIGHLIGHT_SECONDS` around each of its critical points (rho_i = 0: the joint turns
back there, and its failure alone would leave rho = 0); the key names where each joint is
critical. A sampled component (r >= 2) is shown
sample after sample (no arc, no halos). By default the component with the best worst-case
rho_1 is animated; ``component="all"`` plays every component one after another.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.manifolds.torus import difference
from fault_tolerance.viewer import colors, export
from fault_tolerance.viewer.marks import JointMarks, legend_box
from fault_tolerance.viewer.scene import _chain_points, _frame_camera, node_name, populate
from fault_tolerance.viewer.view import ViewScene

#: Frames per second of the animation.
FPS = 30
#: Seconds for the longest animated component.
SECONDS = 10.0
#: Smallest joint-space step between two frames (rad, m); a component longer than
#: SECONDS * FPS of them gets SECONDS * FPS frames.
FRAME_STEP = 0.05
#: Seconds a joint's halo is shown around each of its critical points.
HIGHLIGHT_SECONDS = 0.4
#: Frames of a sampled component at most (the samples are thinned evenly).
MAX_SAMPLE_FRAMES = 600
#: Seconds the last frame of a component is held before the next one starts.
HOLD_SECONDS = 0.5


@dataclass(frozen=True, eq=False)
class Frames:
    """The frames of one animated component.

    Attributes:
        component: the component's index.
        q: (T, n) configurations (continuous, not wrapped).
        time: (T,) seconds from the component's start.
        critical: (T, n) True where joint j is shown as critical.
    """

    component: int
    q: np.ndarray
    time: np.ndarray
    critical: np.ndarray


def _unwrapped(points: np.ndarray, periodic: np.ndarray) -> np.ndarray:
    """Stations (K, n) made continuous: each one the previous plus the torus difference."""
    steps = difference(points[1:], points[:-1], periodic)
    return np.vstack([points[:1], points[:1] + np.cumsum(steps, axis=0)])


def traced_frames(comp: Any, index: int, periodic: np.ndarray, speed: float) -> Frames:
    """Frames along a traced component at ``speed`` (arc length per second)."""
    P, arc = _unwrapped(comp.points, periodic), comp.arc
    step = max(FRAME_STEP, comp.length / (SECONDS * FPS))
    pieces = [arc[:1]]
    for k in range(arc.size - 1):
        sub = max(1, int(np.ceil(np.linalg.norm(P[k + 1] - P[k]) / step)))
        pieces.append(np.linspace(arc[k], arc[k + 1], sub + 1)[1:])
    crit_arcs = np.array([c.arc for c in comp.critical])
    s = np.unique(np.concatenate([*pieces, crit_arcs]))
    q = np.column_stack([np.interp(s, arc, P[:, j]) for j in range(P.shape[1])])
    critical = np.zeros(q.shape, dtype=bool)
    window = 0.5 * HIGHLIGHT_SECONDS * speed
    for c in comp.critical:
        t = int(np.argmin(np.abs(s - c.arc)))
        q[t] += difference(c.q, q[t], periodic)  # the critical configuration itself
        critical[np.abs(s - c.arc) <= window, c.joint] = True
    critical[:, list(comp.stationary)] = True  # a joint that does not move: critical all along
    return Frames(index, q, (s - s[0]) / speed, critical)


def sampled_frames(comp: Any, index: int) -> Frames:
    """Frames of a sampled component: its samples in order, thinned, at FPS."""
    K = comp.points.shape[0]
    keep = np.unique(np.linspace(0, K - 1, min(K, MAX_SAMPLE_FRAMES)).round().astype(int))
    q = comp.points[keep]
    return Frames(index, q, np.arange(keep.size) / FPS, np.zeros(q.shape, dtype=bool))


def component_frames(sm: Any, component: int | str = "best") -> list[Frames]:
    """The frames to animate: one component (an index, or ``"best"``) or ``"all"``.

    ``"best"``: the component with the best worst-case rho_1 within the joint limits (where
    the arm can work), or over the whole manifold where no station is inside them.
    """
    comps = sm.components
    if component == "all":
        chosen = list(range(len(comps)))
    elif component == "best":
        best = (sm.best_levels(within_limits=True) or sm.best_levels()) if comps else ()
        chosen = [best[0][0]] if best else [0]
    else:
        chosen = [int(component)]
    lengths = [comps[i].length for i in chosen if not comps[i].sampled]
    speed = max(lengths, default=1.0) / SECONDS or 1.0
    return [sampled_frames(comps[i], i) if comps[i].sampled
            else traced_frames(comps[i], i, sm.periodic, speed) for i in chosen]


def _placements(viz: Any, full_q: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """(meshcat node, 4x4 world placement) of every geometry object of a visualizer at q.

    The placement without the mesh scale: the animation keys position and rotation, and
    the scale set by the static scene stays.
    """
    import pinocchio as pin

    pin.forwardKinematics(viz.model, viz.data, full_q)
    pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
    out = []
    for obj in viz.visual_model.geometryObjects:
        M = viz.visual_data.oMg[viz.visual_model.getGeometryId(obj.name)]
        out.append((viz.getViewerNodeName(obj, pin.GeometryType.VISUAL), M.homogeneous))
    return out


def halo_radius(mech: Any, info: Any) -> float:
    """The radius of a joint's halo: a sphere around the joint's drawn cylinder (metres).

    Generated geometry: 1.15 times the sphere enclosing a joint cylinder; over meshes:
    0.1 of the arm's reach (the meshes' joints are about that size).
    """
    from fault_tolerance.viewer import geometry

    if info.kind == "chain":
        sizes = geometry.chain_sizes(mech)
        return 1.15 * float(np.hypot(sizes.joint_radius, 0.5 * sizes.joint_length))
    return 0.1 * geometry.chain_reach(mech)


def _halos(vis: Any, root: str, n: int, size: float) -> list[str]:
    """One hidden orange halo per joint (animated); their meshcat paths."""
    import meshcat.geometry as g

    rgb = colors.CRITICAL.rgba
    color = int(255 * rgb[0]) << 16 | int(255 * rgb[1]) << 8 | int(255 * rgb[2])
    paths = []
    for k in range(n):
        path = f"{root}_critical/joint{k + 1}"
        vis[path].set_object(g.Sphere(size), g.MeshLambertMaterial(
            color=color, opacity=0.55, transparent=True))
        vis[path].set_property("visible", False)
        paths.append(path)
    return paths


def _key_frames(anim: Any, vis: Any, mech: Any, info: Any, halos: list[str],
                frames: list[Frames]) -> np.ndarray:
    """Key every frame into ``anim``; returns the chain points of every frame (for the camera)."""
    import meshcat.transformations as tf

    root = info.root.removeprefix("/meshcat/")
    points, start = [], 0.0
    for fr in frames:
        for t, q in enumerate(fr.q):
            frame = anim.at_frame(vis, (start + fr.time[t]) * FPS)
            full = mech.configuration(q)
            for viz in info.visualizers:
                for name, T in _placements(viz, full):
                    frame[name].set_transform(T)
            chain = _chain_points(mech, q)
            points.append(chain)
            for k, p in enumerate(chain[1:-1]):
                frame[halos[k]].set_transform(tf.translation_matrix(p))
                frame[halos[k]].set_property("visible", "boolean", bool(fr.critical[t, k]))
                if info.label_lift is not None:
                    frame[f"{root}_labels/label{k}"].set_transform(
                        tf.translation_matrix(p + info.label_lift))
        start += float(fr.time[-1]) + HOLD_SECONDS
    return np.vstack(points)


def _key_lines(mech: Any, sm: Any, frames: list[Frames]) -> list[tuple[colors.Role, str]]:
    """The colour key: the halo, where each joint is critical, what is played."""
    rows = [(colors.JOINT, "joints (numbered 1..n); the arm moves along its self-motion, "
                           "the tip stays on the target")]
    if any(fr.critical.any() for fr in frames):
        rows.append((colors.CRITICAL, "orange halo: the joint is critical here (rho_i = 0: "
                                      "it turns back; its failure alone leaves rho = 0)"))
    for fr in frames:
        comp = sm.components[fr.component]
        what = "sampled" if comp.sampled else f"length {comp.length:.2f}"
        best = comp.best_levels[0] if comp.best_levels else None
        at = "" if best is None else (
            f", best worst-case rho_1 {best.worst:.3f}"
            + ("" if comp.sampled else f" at arc {best.arc:.2f}"))
        rows.append((colors.LABEL, f"component {fr.component + 1} of {len(sm.components)} "
                                   f"({what}{at}), {fr.time[-1]:.1f} s"))
        for j, name in enumerate(mech.joint_names):
            arcs = [f"{c.arc:.2f}" for c in comp.critical if c.joint == j and np.isfinite(c.arc)]
            if arcs:
                rows.append((colors.CRITICAL, f"{name} critical at arc {', '.join(arcs)}"))
    return rows


def self_motion_scene(sm: Any, mech: Any, component: int | str = "best") -> ViewScene:
    """``mech`` moving along the self-motion ``sm``, as a standalone page (see the module).

    In a notebook the returned :class:`~fault_tolerance.viewer.view.ViewScene` renders
    inline (an ``<iframe srcdoc>``); ``save(path)`` writes the page.

    Args:
        sm: a :class:`~fault_tolerance.manifolds.result.SelfMotion` of ``mech``.
        mech: the mechanism (loaded with its geometry for meshes).
        component: a component index, ``"best"`` (the best worst-case rho_1) or ``"all"``.
    """
    frames = component_frames(sm, component)
    vis = export.recording_visualizer()  # imports meshcat without its pyzmq warning
    from meshcat.animation import Animation

    marks = JointMarks(robot=str(mech.name), joint_names=tuple(mech.joint_names))
    info = populate(vis, mech, frames[0].q[0], marks)
    size = halo_radius(mech, info)
    halos = _halos(vis, node_name(str(mech.name)), mech.n, size)
    anim = Animation(default_framerate=FPS)
    points = _key_frames(anim, vis, mech, info, halos, frames)
    _frame_camera(vis, points, size)
    vis.set_animation(anim, play=True, repetitions=1000)
    target = ",".join(f"{v:.4g}" for v in sm.target)
    legend = legend_box(f"{mech.name}: self-motion of ({target})",
                        [*_key_lines(mech, sm, frames), *info.extra])
    page = export.finish_html(vis.static_html(), f"{mech.name} self-motion - fault-tolerance",
                              legend)
    return ViewScene(mech, frames[0].q[0], marks, info, page)


def self_motion_html(sm: Any, mech: Any, component: int | str = "best") -> str:
    """The standalone page of :func:`self_motion_scene`."""
    return self_motion_scene(sm, mech, component).html


def write_self_motion_html(sm: Any, mech: Any, path: str | os.PathLike,
                           component: int | str = "best") -> Path:
    """Write :func:`self_motion_html` to ``path`` (.html) atomically."""
    export.check_html_path(path)
    return export.write_html(path, self_motion_html(sm, mech, component))


__all__ = [
    "FPS",
    "Frames",
    "component_frames",
    "sampled_frames",
    "self_motion_html",
    "self_motion_scene",
    "traced_frames",
    "write_self_motion_html",
]

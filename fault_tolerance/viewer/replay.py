"""A standalone HTML replay of a path plan: the planned motion, then one failure's recovery.

Two copies of the arm are drawn into one recorded meshcat scene (:mod:`.export`): the
planned arm (the usual colours) and the failed arm (the locked joint red, as ``view
--failed`` draws it). Both are keyed at every frame by the self-motion animation's keying
(:mod:`.animation`: every geometry object, the joint numbers and the joints' halos, here
shown where a joint of the plan is critical, rho_i ~ 0): the planned arm moves along the
plan, one station per frame at :data:`STATIONS_PER_SECOND`; then it shrinks away (meshcat
animates transforms, not visibility: each node's scale is keyed) and the failed arm
appears at the failure's station and follows the recovery of the remaining joints to where
it ends. Every node is keyed over the whole timeline, because meshcat loops each node's
clip on its own duration. The legend names the event and its outcome.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.viewer import colors, export
from fault_tolerance.viewer.animation import FPS, Frames, _halos, _key_frames, halo_radius
from fault_tolerance.viewer.marks import compute_marks
from fault_tolerance.viewer.scene import _frame_camera, node_name, populate

#: Stations per second of the replay.
STATIONS_PER_SECOND = 8.0
#: Scale of a hidden copy of the arm.
HIDDEN = 1e-6
#: A joint is shown critical (its halo) where its rho is below this.
CRITICAL_RHO = 1e-3
#: Times the replay plays.
REPEAT = 1000


def _arm(vis: Any, mech: Any, q: np.ndarray, failed: tuple[str, ...]) -> tuple[Any, Any, list]:
    """(marks, scene info, halo paths) of one copy of the arm drawn at q."""
    marks = compute_marks(mech, q, failed, None)
    info = populate(vis, mech, q, marks)
    return marks, info, _halos(vis, node_name(str(mech.name)), mech.n, halo_radius(mech, info))


def _visibility(anim: Any, vis: Any, info: Any, shown: np.ndarray, time: np.ndarray) -> None:
    """Key the scale of an arm's nodes (its geometry and its numbers): 1 shown, tiny hidden."""
    root = info.root.removeprefix("/meshcat/")
    nodes = [viz.viewerRootNodeName for viz in info.visualizers] + [f"{root}_labels"]
    for t, on in zip(time, shown):
        frame = anim.at_frame(vis, t * FPS)
        for node in nodes:
            frame[node].set_property("scale", "vector3", [1.0 if on else HIDDEN] * 3)


def replay_html(res: Any, mech: Any) -> str:
    """The standalone page of a :class:`~fault_tolerance.paths.result.PathPlan` replay."""
    from meshcat.animation import Animation

    plan, rec = res.plan, res.recovery
    K = plan.reached
    vis = export.recording_visualizer()
    marks, info, halos = _arm(vis, mech, plan.q[0], ())
    after = [] if rec is None else list(range(rec.station, rec.reached + 1))
    time = np.arange(K + 1 + len(after)) / STATIONS_PER_SECOND
    planned = np.vstack([plan.q[: K + 1], np.repeat(plan.q[K][None], len(after), axis=0)])
    critical = np.zeros(planned.shape, dtype=bool)
    critical[: K + 1] = np.nan_to_num(plan.rho1[: K + 1], nan=1.0) < CRITICAL_RHO
    anim = Animation(default_framerate=FPS)
    points = [_key_frames(anim, vis, mech, info, halos, [Frames(0, planned, time, critical)])]
    shown = np.arange(time.size) <= K
    if rec is not None:
        failed = dataclasses.replace(mech, name=f"{mech.name}-failed")
        marks, finfo, fhalos = _arm(vis, failed, plan.q[rec.station],
                                    (mech.joint_names[rec.joint],))
        recovering = np.vstack([np.repeat(plan.q[rec.station][None], K + 1, axis=0),
                                rec.q[after]])
        points.append(_key_frames(anim, vis, failed, finfo, fhalos, [Frames(
            0, recovering, time, np.zeros(recovering.shape, dtype=bool))])[(K + 1) * (mech.n + 2):])
        _visibility(anim, vis, finfo, ~shown, time)
    _visibility(anim, vis, info, shown, time)
    _frame_camera(vis, np.vstack(points), halo_radius(mech, info))
    vis.set_animation(anim, play=True, repetitions=REPEAT)
    extra = [*info.extra, (colors.TOOL, _caption(res))]
    return export.finish_html(vis.static_html(), f"{mech.name} path - fault-tolerance",
                              marks.legend_html(extra))


def _caption(res: Any) -> str:
    """The legend line naming the replayed motions."""
    plan = res.plan
    text = (f"planned motion: {plan.reached + 1} stations, "
            f"{100 * plan.events.fraction():.1f} % of the failure events tolerated")
    rec = res.recovery
    if rec is None:
        return text
    name = res.joint_names[rec.joint]
    outcome = ("the others finish the path" if rec.finished else
               f"impossible after station {rec.reached} ({rec.reason})")
    return f"{text}; then {name} locks at station {rec.station}: {outcome}"


def write_replay(res: Any, mech: Any, path: str | os.PathLike) -> Path:
    """Write the replay page to ``path`` (.html) atomically."""
    return export.write_html(path, replay_html(res, mech))


__all__ = ["replay_html", "write_replay"]

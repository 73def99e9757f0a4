"""Figures of a self-motion: joint values and rho along each component, joint projections.

For up to :data:`MAX_COMPONENTS` components (those with the best worst-case rho_1 first):
the joint values q_i along the arc length (the runs inside the joint limits shaded, the
critical points, where rho_i = 0 and q_i turns back, marked), and rho_i with the worst-case
rho_1 along it (the critical points marked on the axis, the best station dotted). Below,
every component in a few joint-angle planes. A sampled component (r >= 2) has no arc
length: its samples are drawn as points against their index, with the ends of each range
(local extremes: an inner approximation) as dotted lines. Revolute joints are drawn
wrapped to [-pi, pi) (the lines are broken where they wrap), in rad or deg. Render only:
the figure is returned.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: Components drawn along their arc length (the others only in the projections).
MAX_COMPONENTS = 4
#: Joint-angle planes drawn (pairs of joints).
MAX_PAIRS = 4


def _xy(x: np.ndarray, y: np.ndarray, periodic: bool) -> tuple[np.ndarray, np.ndarray]:
    """(x, y) with NaN inserted where a wrapped y jumps by more than pi (a line break)."""
    v = np.asarray(y, dtype=float)
    if not periodic or v.size < 2:
        return np.asarray(x, float), v
    jump = np.flatnonzero(np.abs(np.diff(v)) > np.pi) + 1
    return np.insert(np.asarray(x, float), jump, np.nan), np.insert(v, jump, np.nan)


def joint_pairs(n: int) -> list[tuple[int, int]]:
    """The joint planes drawn: (0, 1), (2, 3), ... and the last joint with its neighbour."""
    pairs = [(i, i + 1) for i in range(0, n - 1, 2)]
    if n % 2 and n > 1:
        pairs.append((n - 2, n - 1))
    return pairs[:MAX_PAIRS]


def _scale(sm: Any, degrees: bool) -> np.ndarray:
    """(n,) factor from rad (m) to the plotted unit per joint."""
    return np.where(sm.periodic & degrees, 180.0 / np.pi, 1.0)


def _unit(sm: Any, j: int, degrees: bool) -> str:
    if not sm.periodic[j]:
        return "m"
    return "deg" if degrees else "rad"


def _arc_factor(sm: Any, degrees: bool) -> float:
    """From the arc length (a joint-space norm, rad and m) to the plotted unit.

    In deg with ``degrees`` only when every joint is an angle (as the text output prints it).
    """
    return 180.0 / np.pi if degrees and np.asarray(sm.periodic, dtype=bool).all() else 1.0


def _arc_unit(sm: Any, degrees: bool) -> str:
    """The unit of the plotted arc length: deg, rad, m, or "rad, m" for a mixed arm."""
    periodic = np.asarray(sm.periodic, dtype=bool)
    if _arc_factor(sm, degrees) != 1.0:
        return "deg"
    return "rad" if periodic.all() else ("m" if not periodic.any() else "rad, m")


def _target_text(sm: Any, degrees: bool) -> str:
    """The target's numbers for the title: its angles in deg with ``degrees``."""
    from fault_tolerance.manifolds.inputs import angle_mask

    v = np.array(sm.target, dtype=float).ravel()
    mask = angle_mask(sm.task, v.size)
    if degrees and mask.size == v.size:
        v[mask] = np.rad2deg(v[mask])
    unit = (" (angles in deg)" if degrees else " (angles in rad)") if mask.any() else ""
    return ",".join(f"{x:.4g}" for x in v) + ")" + unit


def _shade_runs(ax: Any, comp: Any, f: float = 1.0) -> None:
    """Shade the arcs of a traced component that lie inside the joint limits (arc times f)."""
    for run in comp.runs:
        if run.start is None:
            ax.axvspan(0, f * comp.length, color="#2ca02c", alpha=0.08, lw=0)
        elif run.end >= run.start:
            ax.axvspan(f * run.start, f * run.end, color="#2ca02c", alpha=0.12, lw=0)
        else:  # through the start of a closed component
            ax.axvspan(f * run.start, f * comp.length, color="#2ca02c", alpha=0.12, lw=0)
            ax.axvspan(0, f * run.end, color="#2ca02c", alpha=0.12, lw=0)


def _along(ax_q: Any, ax_rho: Any, sm: Any, i: int, comp: Any, degrees: bool) -> None:
    """q_i and rho_i along one component (against the sample index when sampled)."""
    scale = _scale(sm, degrees)
    colors = [f"C{j % 10}" for j in range(sm.n)]
    f = _arc_factor(sm, degrees)
    x = np.arange(comp.points.shape[0]) if comp.sampled else f * comp.arc
    for j, name in enumerate(sm.joint_names):
        if comp.sampled:
            ax_q.plot(x, comp.points[:, j] * scale[j], ".", ms=1.5, color=colors[j], label=name)
            ax_rho.plot(x, comp.rho[:, j], ".", ms=1.5, color=colors[j])
            r = comp.ranges[j]
            if not r.full:
                for v in (r.lower, r.upper):
                    ax_q.axhline(v * scale[j], color=colors[j], ls=":", lw=0.8)
            continue
        xs, ys = _xy(x, comp.points[:, j], bool(sm.periodic[j]))
        ax_q.plot(xs, ys * scale[j], lw=1.2, color=colors[j], label=name)
        ax_rho.plot(x, comp.rho[:, j], lw=1.0, color=colors[j])
    for c in comp.critical:
        if np.isfinite(c.arc):
            ax_q.plot(f * c.arc, c.q[c.joint] * scale[c.joint], "o", ms=4, mfc="none",
                      color=colors[c.joint])
            ax_rho.plot(f * c.arc, c.rho, "x", ms=5, color=colors[c.joint])
    ax_rho.plot(x, comp.worst[:, 0], "k--" if not comp.sampled else "k.", lw=1.0,
                ms=1.5, label="worst-case ρ₁")
    if comp.best_levels:
        lv = comp.best_levels[0]
        where = lv.station if comp.sampled else f * lv.arc
        ax_rho.axvline(where, color="k", ls=":", lw=0.8)
        ax_rho.axhline(lv.bound, color="#888888", ls="-.", lw=0.8, label="bound (9)")
    if not comp.sampled:
        _shade_runs(ax_q, comp, f)
        _shade_runs(ax_rho, comp, f)
    what = "sampled" if comp.sampled else ("closed" if comp.closed else comp.reason)
    ax_q.set_title(f"component {i + 1} ({what})", fontsize=10)
    ax_q.set_ylabel("q" + (" (deg)" if degrees else " (rad)"))
    ax_rho.set_ylabel("ρᵢ (o, x: critical, ρᵢ = 0)")
    ax_rho.set_xlabel("sample" if comp.sampled else f"arc length ({_arc_unit(sm, degrees)})")
    ax_rho.set_ylim(-0.02, 1.02)


def _projection(ax: Any, sm: Any, pair: tuple[int, int], degrees: bool) -> None:
    """Every component in the plane of two joints, the limits as a box."""
    a, b = pair
    scale = _scale(sm, degrees)
    for i, comp in enumerate(sm.components):
        pa, pb = comp.points[:, a] * scale[a], comp.points[:, b] * scale[b]
        if comp.sampled:
            ax.plot(pa, pb, ".", ms=1.5, color=f"C{i % 10}", label=f"component {i + 1}")
            continue
        jump = np.zeros(pa.size - 1, dtype=bool)
        for j, p in ((a, pa), (b, pb)):
            if sm.periodic[j]:
                jump |= np.abs(np.diff(p / scale[j])) > np.pi
        cut = np.flatnonzero(jump) + 1
        ax.plot(np.insert(pa, cut, np.nan), np.insert(pb, cut, np.nan), lw=1.0,
                color=f"C{i % 10}", label=f"component {i + 1}")
        for c in comp.critical:
            if c.joint in pair:
                ax.plot(c.q[a] * scale[a], c.q[b] * scale[b], "o", ms=3, mfc="none",
                        color=f"C{i % 10}")
    lo, hi = sm.lower[[a, b]] * scale[[a, b]], sm.upper[[a, b]] * scale[[a, b]]
    if np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)):
        ax.add_patch(_box(lo, hi))
    ax.set_xlabel(f"{sm.joint_names[a]} ({_unit(sm, a, degrees)})")
    ax.set_ylabel(f"{sm.joint_names[b]} ({_unit(sm, b, degrees)})")


def _box(lo: np.ndarray, hi: np.ndarray) -> Any:
    from matplotlib.patches import Rectangle

    return Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fill=False, ls="--",
                     lw=0.8, color="#2ca02c", label="joint limits")


def shown_components(sm: Any) -> list[int]:
    """The components drawn along their arc: the best worst-case rho_1 first."""
    def key(i: int) -> float:
        levels = sm.components[i].best_levels
        return -float(np.nan_to_num(levels[0].worst, nan=-1.0)) if levels else 0.0

    return sorted(range(len(sm.components)), key=key)[:MAX_COMPONENTS]


def smm_figure(sm: Any, degrees: bool = False, title: str = "") -> Any:
    """The figure of one target's self-motion (see the module docstring).

    Args:
        sm: a :class:`~fault_tolerance.manifolds.result.SelfMotion`.
        degrees: revolute joint values in degrees.
        title: the figure's title (default: the robot, the target, the count).
    """
    from matplotlib.figure import Figure

    shown = shown_components(sm)
    pairs = joint_pairs(sm.n)
    cols = max(len(shown), len(pairs), 1)
    fig = Figure(figsize=(3.6 * cols, 9.0), layout="constrained")
    grid = fig.add_gridspec(3, cols)
    for col, i in enumerate(shown):
        ax_q = fig.add_subplot(grid[0, col])
        ax_rho = fig.add_subplot(grid[1, col], sharex=ax_q)
        _along(ax_q, ax_rho, sm, i, sm.components[i], degrees)
        if col == 0:
            ax_q.legend(fontsize=6, loc="upper right", ncol=2)
            ax_rho.legend(fontsize=6, loc="upper right")
    for col, pair in enumerate(pairs):
        ax = fig.add_subplot(grid[2, col])
        _projection(ax, sm, pair, degrees)
        if col == 0:
            ax.legend(fontsize=6, loc="upper right")
    count = len(sm.components)
    more = f", {len(shown)} drawn along their arc" if count > len(shown) else ""
    target = _target_text(sm, degrees)
    fig.suptitle(title or f"{sm.mechanism}: self-motion of ({target}, {count} component"
                 f"{'s' if count != 1 else ''}{more}", fontsize=11)
    return fig


__all__ = ["MAX_COMPONENTS", "MAX_PAIRS", "joint_pairs", "shown_components", "smm_figure"]

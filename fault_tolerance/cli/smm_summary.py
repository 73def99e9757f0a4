"""The text summary of ``fault-tolerance smm``: per target its components, per joint its range.

Per target: the count of components and where along them the worst-case rho is best; per
component: closed or not, its length, seeds and stations, a table of the joints (range, an
interval or the full circle; ends certified, local extremes or sampled; the critical points
where rho_i = 0 with their kind and certificate), the runs inside the joint limits and the
singular points.
Joint values are printed in rad (m for prismatic joints) or, with ``--degrees``, in deg.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from fault_tolerance.cli.common import console as make_console
from fault_tolerance.cli.terminal import markup_safe

#: Targets printed in detail (the others in the overview table only).
DETAILED_TARGETS = 10


class Units:
    """How joint values and arc lengths are printed: rad (m) or deg.

    Args:
        mech: the mechanism (its joint types).
        degrees: revolute values in degrees.
    """

    def __init__(self, mech: Any, degrees: bool) -> None:
        """See the class docstring."""
        from fault_tolerance.core.units import revolute_mask

        self.revolute = revolute_mask(mech)
        self.degrees = bool(degrees)
        # an arc length is a joint-space norm: in deg only when every joint is an angle
        self.arc_factor = 180 / np.pi if self.degrees and self.revolute.all() else 1.0
        mixed = not self.revolute.all()
        self.arc_unit = "deg" if self.arc_factor != 1.0 else ("rad, m" if mixed else "rad")

    def unit(self, j: int) -> str:
        """The unit of joint j."""
        if not self.revolute[j]:
            return "m"
        return "deg" if self.degrees else "rad"

    def value(self, j: int, v: float) -> str:
        """Joint j's value ``v`` (rad or m) as printed."""
        if self.degrees and self.revolute[j]:
            return f"{np.rad2deg(v):.2f}"
        return f"{v:.4f}"

    def target(self, task: str, values: np.ndarray) -> str:
        """A target's numbers as printed: its angles in deg with ``degrees``."""
        from fault_tolerance.manifolds.inputs import angle_mask

        v = np.array(values, dtype=float)
        if self.degrees:
            mask = angle_mask(task, v.size)
            v[mask] = np.rad2deg(v[mask])
        return ",".join(f"{x:g}" for x in v)

    def arc(self, s: float | None) -> str:
        """An arc length as printed (``-`` for none)."""
        if s is None or not np.isfinite(s):
            return "-"
        return f"{s * self.arc_factor:.3f}" if self.arc_factor != 1.0 else f"{s:.4f}"


def _range_text(r: Any, u: Units, sampled: bool = True) -> tuple[str, str, str]:
    """(interval, width, ends) of a :class:`JointRange` (of a sampled or a traced component).

    Certified ends of an inner approximation (a sampled component, r >= 2) are ``local
    extremes``: critical points or limits the climbs reached, which the true range can
    exceed. Uncertified ends are ``sampled`` (r >= 2) or ``traced part`` (an open curve:
    the range of what was traced, the component may reach further).
    """
    ends = ("certified" if r.exact else "local extremes") if r.certified else \
        "sampled" if sampled else "traced part"
    if r.full:
        return "full circle", "", ends
    return (f"[{u.value(r.joint, r.lower)}, {u.value(r.joint, r.upper)}]",
            u.value(r.joint, r.width), ends)


def _critical_text(points: Sequence[Any], r: Any, u: Units) -> tuple[str, str]:
    """(the critical points of one joint as ``value kind @ arc``, the largest rho there)."""
    if not points:
        return "-", ""
    rot = bool(u.revolute[r.joint])
    parts = [f"{u.value(c.joint, r.unwrap(c.value, rot))} {c.kind}"
             + ("" if not np.isfinite(c.arc) else f" @ {u.arc(c.arc)}") for c in points]
    return "; ".join(parts), f"{max(c.rho for c in points):.1e}"


def _joint_table(mech: Any, comp: Any, u: Units) -> Any:
    from rich.table import Table

    table = Table(show_edge=False, pad_edge=False, box=None)
    for col in ("joint", "range", "width", "ends", "critical points (value kind @ arc)",
                "ρᵢ there ≤"):
        table.add_column(col, justify="left" if col in ("joint", "critical points (value "
                                                        "kind @ arc)", "ends") else "right")
    for j, name in enumerate(mech.joint_names):
        interval, width, ends = _range_text(comp.ranges[j], u, comp.sampled)
        crit, rho = _critical_text([c for c in comp.critical if c.joint == j],
                                   comp.ranges[j], u)
        if j in comp.stationary:
            crit, rho = "constant along the component: critical everywhere", "0"
        table.add_row(f"{markup_safe(name)} ({u.unit(j)})", interval, width, ends, crit, rho)
    return table


def _limit_name(mech: Any, lim: Any) -> str:
    return "" if lim is None else f"{markup_safe(mech.joint_names[lim[0]])} {lim[1]}"


def _runs_lines(mech: Any, sm: Any, comp: Any, u: Units) -> list[str]:
    if sm.limits == "none":
        return ["no joint limits (--limits none): the whole component"]
    if not comp.runs:
        return ["runs inside the limits: none (the component lies outside them)"]
    if comp.sampled:
        return _sampled_runs_lines(mech, sm, comp, u)
    out = [f"runs inside the limits ({sm.limits}): {len(comp.runs)}"]
    for run in comp.runs:
        if run.start is None:
            length = "" if comp.sampled else f" (length {u.arc(run.length)} {u.arc_unit})"
            out.append(f"  the whole component{length}")
            continue
        through = " (through the start)" if run.end < run.start else ""
        ends = " to ".join(x for x in (_limit_name(mech, run.start_limit) or "the start",
                                       _limit_name(mech, run.end_limit) or "the end"))
        out.append(f"  arc {u.arc(run.start)} → {u.arc(run.end)} {u.arc_unit}{through}, "
                   f"length {u.arc(run.length)}: from {ends}")
    return out


def _sampled_runs_lines(mech: Any, sm: Any, comp: Any, u: Units) -> list[str]:
    """The pieces of a sampled (r >= 2) component inside the limits, each by its ranges.

    A sampled component has no arc length: a piece is not "the whole component" (audit 38:
    five pieces each printed so), it is told by the joint ranges it spans.
    """
    if len(comp.runs) == 1 and all(r.full or not np.isfinite(sm.lower[r.joint])
                                   for r in comp.runs[0].ranges):
        return [f"inside the limits ({sm.limits}): the whole component"]
    out = [f"pieces inside the limits ({sm.limits}): {len(comp.runs)} (joint ranges of each)"]
    for k, run in enumerate(comp.runs, start=1):
        spans = ", ".join(
            f"{markup_safe(mech.joint_names[r.joint])} "
            + ("full circle" if r.full else
               f"[{u.value(r.joint, sm.sheet.range(r).lower)}, "
               f"{u.value(r.joint, sm.sheet.range(r).upper)}]")
            for r in run.ranges)
        out.append(f"  piece {k}: {spans}")
    return out


def _open_text(sm: Any) -> str:
    """``", 3 of them open (...)"``: components traced only in part (the count may be off)."""
    k = sm.open_components
    if not k:
        return ""
    return (f", {'all' if k == len(sm.components) else k} of them open (traced in part: "
            "one curve's pieces may be counted as several components)")


def _coverage_lines(sm: Any) -> list[str]:
    """How likely a component escaped the seeds (:attr:`SelfMotion.miss_probabilities`)."""
    if not sm.components:
        return []
    if sm.open_components:
        return ["  no estimate of a missed component: with open components the count itself "
                "is not certain"]
    average, smallest = sm.miss_probabilities
    total = sum(c.seeds for c in sm.components)
    fewest = min(c.seeds for c in sm.components)
    line = (f"  a component as large as the average found one would have escaped all {total} "
            f"solutions with probability {average:.1g}")
    if len(sm.components) > 1:
        line += f", one as small as the smallest ({fewest}) with {smallest:.1g}"
    return [line + " (independent seeds; --seeds for more)"]


def _best_lines(levels: Sequence[Any], r: int, u: Units,
                where: Sequence[int] | None = None, label: str = "best") -> list[str]:
    out = []
    for k, lv in enumerate(levels):
        if lv.f > r:
            out.append(f"{label} worst-case ρ for f = {lv.f}: every ρ = 0 (f > r = {r})")
            continue
        joints = ", ".join(lv.worst_joints or ()) or "-"
        on = "" if where is None else f" on component {where[k] + 1}"
        at = f" at arc {u.arc(lv.arc)} {u.arc_unit}" if np.isfinite(lv.arc) else \
            f" at sample {lv.station + 1}"
        inside = "inside" if lv.inside_limits else "outside"
        out.append(f"{label} worst-case ρ for f = {lv.f}: {lv.worst:.4f} (bound (9) "
                   f"{lv.bound:.4f}, gap {lv.gap:.4f}){on}{at} ({inside} the limits); "
                   f"worst joints there: {markup_safe(joints)}")
    return out


def print_component(out: Any, mech: Any, sm: Any, i: int, comp: Any, u: Units) -> None:
    """One component: its line, its joint table, its runs, singular points and best levels."""
    if comp.sampled:
        what = (f"sampled (r = {sm.r}), {comp.points.shape[0]} samples, {comp.seeds} seeds; "
                "ranges climbed from the samples to local extremes (critical points or "
                "limits): inner approximations, the true ranges can be wider")
    else:
        state = "closed" if comp.closed else f"open (tracing stopped: {comp.reason})"
        if comp.reason == "steps":  # the step cap, not the manifold: say what to change
            state = (f"open (tracing stopped after {comp.points.shape[0] - 1:,} steps; its "
                     f"ranges are the traced part's: a larger --step traces it whole)")
        what = (f"{state}, length {u.arc(comp.length)} {u.arc_unit}, "
                f"{comp.points.shape[0]} stations, {comp.seeds} seeds")
    out.print(f"[bold]component {i + 1}[/bold]: {what}, residual ≤ {comp.residual:.1e}")
    out.print(_joint_table(mech, comp, u))
    for line in _runs_lines(mech, sm, comp, u):
        out.print(line)
    if comp.singular:
        arcs = ", ".join(u.arc(s.arc) for s in comp.singular)
        out.print(f"singular points (J loses rank) at arc {arcs} {u.arc_unit}")
    for line in _best_lines(comp.best_levels, sm.r, u):
        out.print(line)
    if comp.best_levels and not comp.best_levels[0].inside_limits and comp.best_levels_within:
        for line in _best_lines(comp.best_levels_within, sm.r, u, label="within the limits, best"):
            out.print(line)


def _refined_line(label: str, f: int, found: Any, u: Units, sheet: Any, where: str = "",
                  none: str = "no station") -> str:
    """One f's refined best (``found``: (component, :class:`~.best.Best`), or None: ``none``).

    ``sheet``: the target's :class:`~fault_tolerance.manifolds.result.Sheet` (q as commanded).
    """
    if found is None:
        return f"{label}, f = {f}: {none}"
    i, best = found
    q = ", ".join(u.value(j, float(v)) for j, v in enumerate(sheet.q(best.q)))
    return (f"{label}, f = {f}: worst-case ρ {best.value:.6f} on component {i + 1}{where}, "
            f"w(J) {best.manipulability:.4g}, at q = ({q})")


def _refined_lines(refined: Any, sm: Any, u: Units) -> list[str]:
    """``smm --refine``'s lines, per f up to r (above it every rho is 0).

    The refined best overall (and whether it is inside the limits), then the refined best
    within the limits where the overall one is not.
    """
    from fault_tolerance.manifolds.torus import inside_limits

    if refined is None:
        return []
    overall, within = refined
    out = []
    for f, (top, lim) in enumerate(zip(overall[:sm.r], within[:sm.r]), start=1):
        inside = top is not None and bool(inside_limits(top[1].q, sm.lower, sm.upper,
                                                        sm.periodic).all())
        where = " (inside the limits)" if inside else " (outside the limits)"
        out.append(_refined_line("refined", f, top, u, sm.sheet,
                                 where if top is not None else ""))
        if not inside:
            out.append(_refined_line("refined within the limits", f, lim, u, sm.sheet,
                                     none="no station inside the limits"))
    return out


def print_target(out: Any, mech: Any, sm: Any, b: int, total: int, u: Units,
                 refined: Sequence[Any] | None = None) -> None:
    """One target: its line, the best levels over the manifold, every component.

    ``refined``: (overall, within the limits), each per f the refined best (``--refine``),
    or None.
    """
    from fault_tolerance.robot.task import TARGET_FORMS

    form = TARGET_FORMS.get(sm.task, {}).get(sm.target.size, "")
    if u.degrees:
        form = form.replace("rad", "deg")
    values = u.target(sm.task, sm.target)
    out.print(f"[bold]target {b + 1} of {total}[/bold]: {values} ({markup_safe(form)}); "
              f"{sm.converged} of {sm.seeds} seeds reached it: [bold]{len(sm.components)} "
              f"component{'s' if len(sm.components) != 1 else ''}[/bold]{_open_text(sm)}")
    if sm.singular_seeds:
        out.print(f"  {sm.singular_seeds} of them landed where the Jacobian loses rank "
                  "(a singular set of configurations, not traced)")
    for line in _coverage_lines(sm):
        out.print(line)
    best = sm.best_levels()
    for line in _best_lines([lv for _, lv in best], sm.r, u, [i for i, _ in best]):
        out.print(line)
    if best and not best[0][1].inside_limits:
        within = sm.best_levels(within_limits=True)
        for line in _best_lines([lv for _, lv in within], sm.r, u, [i for i, _ in within],
                                label="within the limits, best"):
            out.print(line)
        if not within:
            out.print(f"within the limits ({sm.limits}): no station of any component")
    for line in _refined_lines(refined, sm, u):
        out.print(line)
    for i, comp in enumerate(sm.components):
        print_component(out, mech, sm, i, comp, u)


def _overview(out: Any, motions: Sequence[Any], u: Units) -> None:
    from rich.table import Table

    table = Table(title="targets", title_justify="left", show_edge=False)
    for col in ("target", "values", "components", "closed", "best ρ₁", "on component",
                "at arc", "best ρ₁ within limits"):
        table.add_column(col, justify="left" if col == "values" else "right")
    for b, sm in enumerate(motions):
        best = sm.best_levels()
        i, lv = best[0] if best else (None, None)
        within = sm.best_levels(within_limits=True)
        table.add_row(str(b + 1), u.target(sm.task, sm.target),
                      str(len(sm.components)), str(sum(c.closed for c in sm.components)),
                      "-" if lv is None else f"{lv.worst:.4f}",
                      "-" if i is None else str(i + 1),
                      "-" if lv is None else u.arc(lv.arc),
                      "-" if not within else f"{within[0][1].worst:.4f}")
    out.print(table)


def print_summary(mech: Any, motions: Sequence[Any], degrees: bool = False,
                  refined: Sequence[Any] | None = None) -> None:
    """The summary of every target's self-motion (``refined``: per target, ``--refine``'s).

    With more than one target an overview table first; the first :data:`DETAILED_TARGETS`
    targets in detail.
    """
    out = make_console()
    u = Units(mech, degrees)
    first = motions[0]
    out.print(f"[bold]{markup_safe(mech.name)}[/bold]: {mech.n} joints, task {mech.task} "
              f"(m = {mech.m}), self-motions of dimension r = {first.r}; joint limits "
              f"{first.limits}; {len(motions)} target{'s' if len(motions) != 1 else ''}")
    if len(motions) > 1:
        _overview(out, motions, u)
    for b, sm in enumerate(motions[:DETAILED_TARGETS]):
        print_target(out, mech, sm, b, len(motions), u,
                     None if refined is None else refined[b])
    if len(motions) > DETAILED_TARGETS:
        out.print(f"(targets {DETAILED_TARGETS + 1} to {len(motions)}: in the overview "
                  "above; every detail with --json, every station with --out)")

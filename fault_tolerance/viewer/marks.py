"""Which joints the viewer highlights: failed, worst-case and critical joints, and the key.

Every rho comes from :mod:`fault_tolerance.core.analysis` (no second implementation here).
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.core.analysis import analyze, relative_manipulability
from fault_tolerance.core.printable import visible
from fault_tolerance.core.validate import short_int
from fault_tolerance.errors import FaultToleranceError, InputError, JointNotFound
from fault_tolerance.viewer import colors


@dataclass(frozen=True)
class JointMarks:
    """The highlighted joints of one view and the colour key that explains them.

    Attributes:
        robot: the mechanism's display name.
        joint_names: every analyzed joint (or strut), in Jacobian column order.
        failed: joints given as failed (``--failed``), in column order.
        failed_rho: rho of the failed set, or None (no failures, or not computable).
        worst: the worst-case set of ``worst_f`` failures (``--worst F``), or ().
        worst_f: F of ``--worst F``, or None.
        worst_rho: rho of the worst-case set, or None.
        critical: joints whose single failure gives rho = 0.
        r: the degree of redundancy n - m, or None (not computed).
        notes: why something could not be computed (for example a singular configuration).
    """

    robot: str
    joint_names: tuple[str, ...]
    failed: tuple[str, ...] = ()
    failed_rho: float | None = None
    worst: tuple[str, ...] = ()
    worst_f: int | None = None
    worst_rho: float | None = None
    critical: tuple[str, ...] = ()
    r: int | None = None
    notes: tuple[str, ...] = ()

    @property
    def worst_is_structural(self) -> bool:
        """``--worst F`` with F > r: every set of F joints has rho = 0, the red one of many."""
        return self.worst_f is not None and self.r is not None and self.worst_f > self.r

    @property
    def red(self) -> tuple[str, ...]:
        """Joints drawn red: the failed ones and the worst-case set, in column order."""
        marked = set(self.failed) | set(self.worst)
        return tuple(name for name in self.joint_names if name in marked)

    def role_of(self, name: str) -> colors.Role:
        """The colour role of one joint: failed (red), critical (orange) or working (blue)."""
        if name in self.red:
            return colors.FAILED
        if name in self.critical:
            return colors.CRITICAL
        return colors.JOINT

    def key_lines(self) -> list[tuple[colors.Role, str]]:
        """The colour key as (role, text) pairs, one per colour in use."""
        lines: list[tuple[colors.Role, str]] = []
        red_parts = []
        if self.failed:
            rho = f", rho = {self.failed_rho:.4f}" if self.failed_rho is not None else ""
            red_parts.append(f"failed: {', '.join(self.failed)}{rho}")
        if self.worst_is_structural:
            red_parts.append(
                f"every set of {self.worst_f} joints has rho = 0 (f = {self.worst_f} > r = "
                f"n - m = {self.r}); the red set is one of them, not a worst case: "
                f"{', '.join(self.worst)}"
            )
        elif self.worst_f is not None:
            rho = f", rho = {self.worst_rho:.4f}" if self.worst_rho is not None else ""
            red_parts.append(
                f"worst case of {self.worst_f} failure{'s' if self.worst_f > 1 else ''}: "
                f"{', '.join(self.worst)}{rho}"
            )
        if red_parts:
            lines.append((colors.FAILED, "; ".join(red_parts)))
        critical = [c for c in self.critical if c not in self.red]
        unknown = [n for n in self.notes if n.startswith("critical joints not computed")]
        if unknown:
            lines.append((colors.CRITICAL, "critical (rho = 0 when it fails alone): not "
                          "computed here (see the note)"))
        elif self.critical:
            also = [c for c in self.critical if c in self.red]
            text = "critical (rho = 0 when it fails alone): " + ", ".join(critical or also)
            if critical and also:
                text += f" (also critical, drawn red: {', '.join(also)})"
            elif also:
                text += " (drawn red: failed)"
            lines.append((colors.CRITICAL if critical else colors.FAILED, text))
        else:
            lines.append((colors.CRITICAL, "critical (rho = 0 when it fails alone): none"))
        working = [n for n in self.joint_names if self.role_of(n) is colors.JOINT]
        lines.append((colors.JOINT, f"working: {', '.join(working) if working else 'none'}"))
        return lines

    def legend(self, extra: Sequence[tuple[colors.Role, str]] = ()) -> str:
        """The printed colour key (several lines, no trailing newline).

        Args:
            extra: more (role, text) lines, for the parts of the scene (links, base, tool).
        """
        out = [f"colour key for {self.robot}:"]
        for r, text in [*self.key_lines(), *extra]:
            out.append(f"  {r.name:<9} {text}")
        out.extend(f"  note: {note}" for note in self.notes)
        return "\n".join(visible(line) for line in out)  # names are printed to a terminal

    def legend_html(self, extra: Sequence[tuple[colors.Role, str]] = (),
                    notes: Sequence[str] = ()) -> str:
        """The colour key as a small HTML box (for the standalone export).

        ``notes``: lines without a colour of their own, after the marks' notes.
        """
        return legend_box(self.robot, [*self.key_lines(), *extra], (*self.notes, *notes))


def legend_box(title: str, rows: Sequence[tuple[colors.Role, str]],
               notes: Sequence[str] = ()) -> str:
    """A colour key as a small HTML box: a title, (colour, text) rows, notes in italics.

    The box has the id ``ft-legend`` (hidden by the page's ``#nolegend``).
    """
    items = "".join(
        f'<div><span style="display:inline-block;width:0.9em;height:0.9em;'
        f'background:{r.hex};margin-right:0.4em;vertical-align:-0.1em"></span>'
        f"{html.escape(text)}</div>"
        for r, text in rows
    )
    extra = "".join(f"<div><i>{html.escape(n)}</i></div>" for n in notes)
    return (
        '<div id="ft-legend" style="position:absolute;left:8px;bottom:8px;max-width:46%;'
        "background:rgba(255,255,255,0.85);border:1px solid #bbb;border-radius:4px;"
        'padding:5px 7px;font:11px sans-serif;color:#222">'
        f"<div><b>{html.escape(title)}</b></div>{items}{extra}</div>"
    )


def resolve_joints(names: Sequence[str | int], joint_names: Sequence[str]) -> tuple[str, ...]:
    """Joint names (or 0-based column indices) as names in column order, without repeats.

    Raises:
        JointNotFound: a name that is not an analyzed joint (the error lists the valid ones).
        InputError: an index out of range.
    """
    chosen = set()
    for item in names:
        if isinstance(item, (int, np.integer)) and not isinstance(item, bool):
            if not 0 <= int(item) < len(joint_names):
                raise InputError(
                    f"joint index {item} out of range 0..{len(joint_names) - 1}; "
                    f"joints: {', '.join(joint_names)}"
                )
            chosen.add(joint_names[int(item)])
        elif str(item) in joint_names:
            chosen.add(str(item))
        else:
            raise JointNotFound(str(item), joint_names)
    return tuple(name for name in joint_names if name in chosen)


def compute_marks(
    mech: Any, q: np.ndarray, failed: Sequence[str | int] = (), worst: int | None = None
) -> JointMarks:
    """Failed, worst-case and critical joints of a mechanism at configuration ``q``.

    Args:
        mech: a :class:`~fault_tolerance.robot.mechanism.Mechanism`.
        q: configuration, shape (n,).
        failed: failed joint names (or 0-based indices).
        worst: F: mark the worst-case set of F failures (from :func:`analyze`).

    Raises:
        JointNotFound: an unknown joint in ``failed``.
        InputError: ``worst`` < 1 or > n.
        SingularConfigurationError, NotRedundantError: ``worst`` was asked for but the
            Jacobian has no worst case (critical joints are skipped with a note instead).
    """
    names = tuple(mech.joint_names)
    failed_names = resolve_joints(failed, names)
    if worst is not None:
        if isinstance(worst, bool) or int(worst) != worst or not 1 <= int(worst) <= len(names):
            raise InputError(
                f"worst must be a number of failures in 1..{len(names)}, got "
                f"{short_int(worst) if isinstance(worst, int) else repr(worst)}",
                parameter="worst",
            )
        worst = int(worst)
    J = mech.jacobian(q)
    notes: list[str] = []
    worst_set: tuple[str, ...] = ()
    worst_rho = None
    critical: tuple[str, ...] = ()
    r = None
    if worst is not None:
        report = analyze(J, max_failures=worst, joint_names=names)
        level = report.level(worst)
        worst_set, worst_rho = tuple(level.worst_joints), float(level.worst)
        critical, r = report.critical_joints, int(report.r)
    else:
        try:
            critical = analyze(J, max_failures=1, joint_names=names).critical_joints
        except FaultToleranceError as e:
            notes.append(f"critical joints not computed: {e}")
    failed_rho = None
    if failed_names:
        try:
            failed_rho = relative_manipulability(J, [names.index(n) for n in failed_names])
        except FaultToleranceError as e:
            if not notes:
                notes.append(f"rho of the failed set not computed: {e}")
    return JointMarks(
        robot=str(mech.name),
        joint_names=names,
        failed=failed_names,
        failed_rho=failed_rho,
        worst=worst_set,
        worst_f=worst,
        worst_rho=worst_rho,
        critical=tuple(critical),
        r=r,
        notes=tuple(notes),
    )

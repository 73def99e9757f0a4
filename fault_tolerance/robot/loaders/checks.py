"""Checks of a robot description before Pinocchio sees it: size, tree, inertial values.

Pinocchio trusts its input: a URDF link with two parent joints (a kinematic loop) gives a
corrupt model (joint names doubled) or a segmentation fault, a model of n joints takes
about 52 n^3 bytes per ``createData`` (4 GB for 400 joints), and inertial values its
parser cannot read (``nan``, ``inf``, text) become 0 without a word. These checks read the
XML (or the row count of a table) first:

* :func:`check_joint_count`: at most :data:`MAX_JOINTS` moving joints.
* :func:`check_tree`: unique names, every joint between declared links, each link the
  child of at most one joint, one root, every link reachable from it.
* :func:`inertial_problems`: per link, the inertial values that are not finite numbers or
  not physical (negative mass, an inertia tensor that is not positive semi-definite or
  breaks the triangle inequality). They are not an error at load (a locked-joint analysis
  needs no inertia); the free-swinging analysis refuses the model naming them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from fault_tolerance.errors import ModelError

#: Most moving joints a model may have: Pinocchio's data takes about 52 n^3 bytes (300
#: joints: 1.4 GB, built once per mechanism).
MAX_JOINTS = 300
#: Bytes per n^3 of one Pinocchio data (fitted to its size at 200 and 300 joints:
#: benchmarks/README.md).
DATA_BYTES_PER_CUBE = 52
#: Relative tolerance of the inertia checks (URDF values carry a few digits).
INERTIA_TOL = 1e-6


def check_joint_count(count: int, source: str) -> None:
    """Refuse a model of more than :data:`MAX_JOINTS` moving joints before it is built.

    Raises:
        ModelError: names the count and the memory Pinocchio would take.
    """
    if count <= MAX_JOINTS:
        return
    gib = DATA_BYTES_PER_CUBE * count**3 / 2**30
    raise ModelError(
        f"{source} has {count:,} moving joints; at most {MAX_JOINTS} are supported "
        f"(Pinocchio's data for {count:,} joints takes about {gib:,.1f} GiB and seconds to "
        "build); analyze a part of the robot (a file with the arm only)")


def moving_joints(root: Any) -> int:
    """The number of URDF joints that are not ``fixed`` (each adds Pinocchio velocities)."""
    return sum(1 for j in root.iter("joint") if j.get("type", "") != "fixed")


def _end_link(joint: Any, tag: str, declared: set[str], source: str) -> str:
    """The declared link that a URDF joint's ``<parent>`` or ``<child>`` element names.

    Raises:
        ModelError: the element is missing, names no link, or one not declared.
    """
    element = joint.find(tag)
    link = element.get("link") if element is not None else None
    if link is None or link not in declared:
        raise ModelError(f"{source}: joint {joint.get('name')!r} has {tag} link {link!r}, "
                         "which is not a declared <link>")
    return link


def check_tree(root: Any, source: str) -> None:
    """Refuse a URDF whose links and joints are not one tree.

    Raises:
        ModelError: a duplicate name, a joint naming an undeclared link or none, a link
            with two parent joints, several roots, or links not reachable from the root.
    """
    links = [link.get("name") for link in root.findall("link")]
    _unique(links, "link", source)
    joints = root.findall("joint")
    _unique([j.get("name") for j in joints], "joint", source)
    declared = set(links)
    parent_of: dict[str, str] = {}
    children: dict[str, list[str]] = {}
    for j in joints:
        name = j.get("name")
        parent, child = (_end_link(j, tag, declared, source) for tag in ("parent", "child"))
        if child in parent_of:
            raise ModelError(
                f"{source}: link {child!r} is the child of two joints ({parent_of[child]!r} "
                f"and {name!r}): a kinematic loop; URDF describes a tree, where each link "
                "has one parent joint")
        parent_of[child] = name
        children.setdefault(parent, []).append(child)
    roots = [link for link in links if link not in parent_of]
    if len(roots) != 1:
        raise ModelError(f"{source}: a URDF tree has one root link (no parent joint), this "
                         f"one has {len(roots)}: {', '.join(map(repr, roots[:5])) or 'none'}")
    reached, todo = {roots[0]}, [roots[0]]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in reached:
                reached.add(child)
                todo.append(child)
    lost = [link for link in links if link not in reached]
    if lost:
        raise ModelError(f"{source}: links {', '.join(map(repr, lost[:5]))} are not reachable "
                         f"from the root {roots[0]!r} (their joints form a cycle)")


def _unique(names: list[str | None], kind: str, source: str) -> None:
    seen: set[str | None] = set()
    for name in names:
        if name is None:
            raise ModelError(f"{source}: a <{kind}> has no name")
        if name in seen:
            raise ModelError(f"{source}: two {kind}s are named {name!r}")
        seen.add(name)


_INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def inertial_problems(root: Any) -> tuple[str, ...]:
    """Per moving link, what is wrong with its ``<inertial>`` (empty when nothing is).

    The root link is skipped: it is fixed, and its inertia never enters the joint-space
    inertia matrix.
    """
    problems: list[str] = []
    children = {c.get("link") for c in root.iter("child")}
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if inertial is None or link.get("name") not in children:  # the root does not move
            continue
        name = link.get("name")
        values = {"mass": _attribute(inertial.find("mass"), "value")}
        values.update({k: _attribute(inertial.find("inertia"), k) for k in _INERTIA})
        bad = [f"{k}={v!r}" for k, v in values.items() if v is not None and not _finite(v)]
        if bad:
            problems.append(f"link {name!r}: {', '.join(bad)} is not a finite number "
                            "(Pinocchio reads it as 0)")
            continue
        problems.extend(f"link {name!r}: {p}" for p in _physical(values))
    return tuple(problems)


def _attribute(element: Any, key: str) -> str | None:
    return None if element is None else element.get(key)


def _finite(text: str) -> bool:
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False


def _physical(values: dict[str, str | None]) -> list[str]:
    """The physical-consistency problems of one link's mass and inertia tensor."""
    v = {k: float(x) if x is not None else 0.0 for k, x in values.items()}
    if v["mass"] < 0:
        return [f"negative mass {v['mass']:g}"]
    inertia = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]],
                        [v["ixz"], v["iyz"], v["izz"]]])
    scale = max(float(np.max(np.abs(inertia))), 1e-300)
    moments = np.linalg.eigvalsh(inertia / scale) * scale
    tol = INERTIA_TOL * scale
    if moments[0] < -tol:
        return [f"the inertia tensor is not positive semi-definite (principal moment "
                f"{moments[0]:.3g})"]
    if moments[2] > moments[0] + moments[1] + tol:
        return [f"the principal moments {moments[0]:.3g}, {moments[1]:.3g}, {moments[2]:.3g} "
                "break the triangle inequality (the largest is above the sum of the others: "
                "no rigid body has them)"]
    return []


__all__ = [
    "DATA_BYTES_PER_CUBE",
    "INERTIA_TOL",
    "MAX_JOINTS",
    "check_joint_count",
    "check_tree",
    "inertial_problems",
    "moving_joints",
]

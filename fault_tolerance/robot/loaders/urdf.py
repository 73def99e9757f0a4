"""URDF robots: a Pinocchio model, its geometry, and the 1-DoF joint chain to the tip frame.

The analyzed joints are the 1-DoF joints (revolute, continuous, prismatic) that support
the tip frame; joints not on that chain (fingers, the other arm, the head) and any floating
base are held fixed at the nominal configuration. A mimic joint (URDF ``<mimic>``) follows
its master: it is no column of its own, and the master's column includes its motion.
"""

from __future__ import annotations

import fnmatch
import os
import re
import tempfile
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.core.invariant import InternalError
from fault_tolerance.errors import (
    FaultToleranceWarning,
    FrameNotFound,
    InputError,
    JointNotFound,
    ModelError,
    undecodable,
)

#: Conventional end-effector frame names, tried in order (shell patterns) for the default tip.
#: A pattern with a leading ``*`` needs a separator before the name (``*_ee_link``), so that
#: "ee_link" does not match "left_knee_link".
TIP_PATTERNS = (
    "*hand_tcp", "tool0", "*_tcp", "tcp", "ee_link", "*_ee_link", "*end_effector*",
    "link_eef", "*_eef", "left_gripper", "*_gripper", "gripper", "*flange", "*_tool*",
    "*_hand_palm_link", "*_hand",
)

#: Words that name a gripper, finger or jaw joint (the hand, not the arm): the default tip
#: stops at the body these joints are mounted on.
GRIPPER_WORDS = frozenset({
    "finger", "fingers", "gripper", "jaw", "jaws", "thumb", "knuckle", "claw", "hand",
    "grasp",
})


def name_words(name: str) -> list[str]:
    """The lower-case words of a joint or frame name (split at ``_``, digits and camelCase)."""
    return [w.lower() for w in re.findall(r"[A-Z]+(?![a-z])|[A-Z]?[a-z]+", name)]


def is_gripper_joint(name: str) -> bool:
    """True for a joint whose name says it moves a gripper, a finger or a jaw."""
    return any(w in GRIPPER_WORDS for w in name_words(name))


def _joint_kind(joint: Any) -> str | None:
    """'revolute', 'continuous', 'prismatic' for a 1-DoF joint model, else None."""
    name = joint.shortname()
    if joint.nv != 1 or "Mimic" in name:
        return None
    if "RUB" in name:
        return "continuous"
    if name.startswith("JointModelP"):
        return "prismatic"
    if name.startswith("JointModelR"):
        return "revolute"
    return None


def _is_mimic(joint: Any) -> bool:
    return "Mimic" in joint.shortname()


def _joint_list(names: Sequence[str]) -> str:
    """'joint a does' / 'joints a, b do'."""
    if len(names) == 1:
        return f"joint {names[0]} does"
    return f"joints {', '.join(names)} do"


def one_dof_joints(model: Any) -> list[str]:
    """Names of the 1-DoF joints of a model (the joints that can be analyzed)."""
    return [model.names[j] for j in range(1, model.njoints) if _joint_kind(model.joints[j])]


def _pattern_hit(name: str, pattern: str) -> bool:
    """``fnmatch`` where ``*`` must not end inside a word: ``*_tcp`` matches "panda_tcp"."""
    return fnmatch.fnmatchcase(name, pattern) or fnmatch.fnmatchcase(name.lower(), pattern)


def _named_tip(model: Any) -> str | None:
    """The first frame (bodies before other frames) with a conventional end-effector name."""
    import pinocchio as pin

    bodies = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    others = [f.name for f in model.frames if f.type != pin.FrameType.BODY]
    for names in (bodies, others):
        for pattern in TIP_PATTERNS:
            hits = [n for n in names if _pattern_hit(n, pattern)]
            if hits:
                return hits[0]
    return None


def _deepest_body(model: Any) -> str | None:
    """The body frame supported by the most 1-DoF joints (the last one on ties)."""
    import pinocchio as pin

    best, depth = None, -1
    for f in model.frames:
        if f.type != pin.FrameType.BODY:
            continue
        k = sum(1 for j in model.supports[f.parentJoint] if _joint_kind(model.joints[j]))
        if k >= depth:
            best, depth = f.name, k
    return best


def arm_tip(model: Any, frame: str) -> str:
    """The last body before the gripper: ``frame`` itself unless a gripper joint moves it.

    When a finger, jaw or gripper joint (:func:`is_gripper_joint`) supports ``frame`` after
    at least one arm joint, the tip becomes the body that the first such joint of the chain
    is mounted on, so that the analyzed chain is the arm. (A robot that is all fingers, such
    as a hand, keeps ``frame``.)
    """
    from fault_tolerance.robot.mechanism import frame_index

    arm = 0
    for j in model.supports[model.frames[frame_index(model, frame)].parentJoint]:
        if j == 0 or not _joint_kind(model.joints[j]):
            continue
        if not is_gripper_joint(model.names[j]):
            arm += 1
            continue
        if arm == 0:
            return frame
        joint_frames = [f for f in model.frames
                        if f.parentJoint == j and f.name == model.names[j]]
        if not joint_frames:
            return frame
        return model.frames[joint_frames[0].parentFrame].name
    return frame


def default_tip(model: Any, preferred: str | None = None) -> str:
    """The default tip frame, chosen by the chain.

    The candidate is ``preferred`` (a known robot's tip) when the model has it, else the
    first frame with a conventional end-effector name (:data:`TIP_PATTERNS`), else the
    deepest body frame; then :func:`arm_tip` stops it before any gripper, finger or jaw
    joint.

    Raises:
        ModelError: the model has no body frame.
    """
    if preferred is not None and model.existFrame(preferred):
        candidate: str | None = preferred
    else:
        candidate = _named_tip(model) or _deepest_body(model)
    if candidate is None:
        raise ModelError("the model has no body frame to use as the tip; give a tip frame")
    return arm_tip(model, candidate)


def chain_joints(model: Any, tip: str) -> list[int]:
    """Joint ids of the 1-DoF joints that support frame ``tip``, root first."""
    from fault_tolerance.robot.mechanism import frame_index

    fid = frame_index(model, tip)
    return [j for j in model.supports[model.frames[fid].parentJoint] if
            j > 0 and _joint_kind(model.joints[j])]


def _no_joints(model: Any, tip_name: str) -> InputError:
    """The error for a tip frame that no 1-DoF joint supports (or a model without any)."""
    if not one_dof_joints(model):  # a quadrotor (example-robot-data's hector, iris): no arm
        return InputError(f"{model.name or 'the model'} has no 1-DoF joint at all (only a "
                          "free-flying or fixed base): there is nothing whose failure to "
                          "analyze")
    return InputError(f"no 1-DoF joint supports the tip frame {tip_name!r}; choose another "
                      "tip=FRAME or give joints=NAMES")


def mechanism_from_model(
    model: Any,
    *,
    name: str,
    source: str,
    tip: str | None,
    joints: Sequence[str] | None,
    task: str,
    base_q: np.ndarray,
    visual_model: Any = None,
    collision_model: Any = None,
    package_dirs: Sequence[str] = (),
    urdf_path: str | None = None,
    default: str | None = None,
    inertia_problems: tuple[str, ...] = (),
    mimics: Mapping[str, Mimic] | None = None,
) -> Any:
    """Build a :class:`Mechanism` from a Pinocchio model: pick the tip and the joints.

    ``mimics`` (:func:`mimic_joints`): the limits of the mimic joints narrow their masters'.
    """
    from fault_tolerance.robot.mechanism import Mechanism

    frames = [f.name for f in model.frames]
    tip_name = tip or default_tip(model, default)
    # getFrameId returns nframes for a missing frame, and using that id segfaults: check first.
    if not model.existFrame(tip_name):
        raise FrameNotFound(tip_name, frames)
    ids = _named_joints(model, joints, tip_name) if joints else chain_joints(model, tip_name)
    if not ids:
        raise _no_joints(model, tip_name)
    kinds = tuple(kind for j in ids if (kind := _joint_kind(model.joints[j])) is not None)
    if len(kinds) != len(ids):
        raise InternalError("the analyzed joints are 1-DoF joints (one_dof_joints)")
    lower, upper, q0 = _joint_limits(model, ids, kinds, base_q)
    lower, upper = narrow_to_mimics([model.names[j] for j in ids], lower, upper, mimics or {})
    base = np.array(base_q, dtype=float, copy=True)
    from fault_tolerance.robot.nominal import with_regular_nominal

    mech = Mechanism(
        name=name,
        source=source,
        joint_names=tuple(model.names[j] for j in ids),
        joint_types=kinds,
        q0=q0,
        lower=lower,
        upper=upper,
        task=task,
        model=model,
        visual_model=visual_model,
        collision_model=collision_model,
        tip_frame=tip_name,
        joint_ids=tuple(ids),
        base_q=base,
        package_dirs=tuple(package_dirs),
        urdf_path=urdf_path,
        inertia_problems=tuple(inertia_problems),
    )
    _check_axes(model, ids, base, mech.data)  # the mechanism's data: built once (O(n^3))
    return with_regular_nominal(mech)


def _named_joints(model: Any, joints: Sequence[str], tip_name: str) -> list[int]:
    """The Pinocchio joint ids of ``joints`` (1-DoF, no mimic, no repeats).

    Warns about a named joint that does not move the tip frame (a zero column).
    """
    from fault_tolerance.robot.mechanism import frame_index

    valid = one_dof_joints(model)
    ids = []
    for j in joints:
        if j not in valid:
            raise _not_analyzable(model, j, valid)
        ids.append(model.getJointId(j))
    if len(set(ids)) != len(ids):
        raise InputError(f"the joint list names a joint twice: {', '.join(joints)}")
    supports = set(model.supports[model.frames[frame_index(model, tip_name)].parentJoint])
    idle = [model.names[j] for j in ids if j not in supports]
    if idle:
        warnings.warn(
            f"{_joint_list(idle)} not move the tip frame {tip_name!r} (a zero column "
            "of the Jacobian)",
            FaultToleranceWarning,
            stacklevel=4,
        )
    return ids


def _not_analyzable(model: Any, name: str, valid: Sequence[str]) -> InputError:
    """The error for a ``joints`` name that is no 1-DoF joint of the model.

    A mimic joint, a joint of several degrees of freedom (a floating base) and a fixed
    joint are named as what they are; any other name is unknown (:class:`JointNotFound`).
    """
    import pinocchio as pin

    listed = f"the 1-DoF joints that can be analyzed: {', '.join(valid)}"
    jid = model.getJointId(name) if model.existJointName(name) else 0
    if jid > 0 and _is_mimic(model.joints[jid]):
        return InputError(f"joint {name!r} is a mimic joint: it follows its master joint and "
                          f"is analyzed through it; {listed}")
    if jid > 0:
        joint = model.joints[jid]
        kind = "floating" if "FreeFlyer" in joint.shortname() else "multi-DoF"
        return InputError(f"joint {name!r} is a {kind} joint ({joint.nv} degrees of freedom, "
                          f"{joint.shortname().removeprefix('JointModel')}), which cannot be "
                          f"analyzed: it is held fixed at the nominal configuration; {listed}")
    fixed = [f for f in model.frames if f.name == name and f.type == pin.FrameType.FIXED_JOINT]
    if fixed and name != "universe":
        return InputError(f"joint {name!r} is a fixed joint: it does not move, so it cannot "
                          f"fail; {listed}")
    return JointNotFound(name, valid)


def _joint_limits(model: Any, ids: Sequence[int], kinds: tuple[str, ...], base_q: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(lower, upper, q0) of the analyzed joints, (n,) each (rad or m; +-inf: no limit).

    A continuous joint's value is the angle of its (cos, sin) pair; q0 is the reference
    configuration ``base_q`` (the nominal rule clips it later).
    """
    lower = np.full(len(ids), -np.inf)
    upper = np.full(len(ids), np.inf)
    q0 = np.zeros(len(ids))
    for k, j in enumerate(ids):
        jm = model.joints[j]
        if kinds[k] == "continuous":
            c, s = base_q[jm.idx_q : jm.idx_q + 2]
            q0[k] = np.arctan2(s, c)
            continue
        lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
        # Pinocchio's "no limit" is +-max double; URDF files without limits give 0, 0.
        if lo >= hi and not lo == hi == 0:
            raise ModelError(
                f"joint {model.names[j]!r} has lower limit {lo:g} >= upper limit {hi:g}; "
                "a joint needs lower < upper (or no limits)"
            )
        if np.isfinite(lo) and np.isfinite(hi) and lo < hi and max(abs(lo), abs(hi)) < 1e300:
            lower[k], upper[k] = lo, hi
        q0[k] = base_q[jm.idx_q]
    return lower, upper, q0


def _check_axes(model: Any, ids: Sequence[int], q: np.ndarray, data: Any) -> None:
    """Raise ModelError for an analyzed joint whose axis is zero (it cannot move anything)."""
    import pinocchio as pin

    for j in ids:
        J = np.asarray(pin.computeJointJacobian(model, data, q, int(j))).reshape(6, model.nv)
        if not np.linalg.norm(J[:, model.joints[j].idx_v]) > 0:
            raise ModelError(f"joint {model.names[j]!r} has a zero axis (axis xyz='0 0 0'); "
                             "give it a unit axis")


def _parse_quietly(func: Any, *args: Any) -> tuple[Any, str]:
    """Call ``func`` while capturing what the C++ parser prints on file descriptor 2."""
    with tempfile.TemporaryFile(mode="w+b") as capture:
        saved = os.dup(2)
        os.dup2(capture.fileno(), 2)
        try:
            result = func(*args)
            error = None
        except (ValueError, RuntimeError) as e:
            result, error = None, e
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        capture.seek(0)
        printed = capture.read().decode("utf-8", "replace")
    if error is not None:
        reason = " ".join(line.strip() for line in printed.splitlines() if line.strip())
        raise ModelError(f"{reason or error}") from error
    return result, printed


def check_package_dirs(package_dirs: Sequence[str | Path]) -> None:
    """Every mesh directory must exist.

    Raises:
        InputError: a directory does not exist or is not a directory.
    """
    for d in package_dirs:
        path = Path(d).expanduser()
        if not path.exists():
            raise InputError(f"package directory {str(d)!r} does not exist")
        if not path.is_dir():
            raise InputError(f"package directory {str(d)!r} is not a directory")


@dataclass(frozen=True)
class Mimic:
    """A URDF ``<mimic>``: joint = multiplier * master + offset, and the joint's own limits.

    Attributes:
        joint: the mimic joint's name.
        master: the joint it follows.
        multiplier: rad/rad, m/m (or m/rad, rad/m between kinds), URDF default 1.
        offset: rad or m, URDF default 0.
        lower: the mimic joint's lower limit (rad or m), ``-inf`` without a limit.
        upper: its upper limit, ``+inf`` without a limit.
    """

    joint: str
    master: str
    multiplier: float
    offset: float
    lower: float
    upper: float

    def master_range(self) -> tuple[float, float]:
        """The interval of master values that keep the mimic joint inside its limits.

        ``(-inf, inf)`` when the mimic has no limits or a zero multiplier (a constant
        joint, checked by :meth:`check_constant`).
        """
        c, d = self.multiplier, self.offset
        if c == 0 or not (np.isfinite(self.lower) or np.isfinite(self.upper)):
            return -np.inf, np.inf
        a, b = (self.lower - d) / c, (self.upper - d) / c
        return (a, b) if c > 0 else (b, a)

    def check_constant(self) -> None:
        """Refuse a zero-multiplier mimic whose constant value is outside its limits.

        Raises:
            ModelError: ``offset`` is outside [lower, upper].
        """
        if self.multiplier == 0 and not self.lower <= self.offset <= self.upper:
            raise ModelError(
                f"joint {self.joint!r} mimics {self.master!r} with multiplier 0, so it stays "
                f"at its offset {self.offset:g}, outside its limits [{self.lower:g}, "
                f"{self.upper:g}]; give an offset inside the limits (or other limits)"
            )


def _number(tag: ET.Element, key: str, default: float, where: str) -> float:
    """The float attribute ``key`` of ``tag`` (``default`` when absent).

    Raises:
        ModelError: the attribute is not a finite number.
    """
    text = tag.get(key)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        value = np.nan
    if not np.isfinite(value):
        raise ModelError(f"{where}: {key}={text!r} is not a finite number")
    return value


def _mimic_limits(joint: ET.Element, name: str) -> tuple[float, float]:
    """(lower, upper) of a mimic joint's own ``<limit>``, +-inf without one.

    As for the analyzed joints (:func:`_joint_limits`), a continuous joint and a limit of
    0, 0 (the URDF default) mean no limit.

    Raises:
        ModelError: lower >= upper.
    """
    limit = joint.find("limit")
    if joint.get("type") == "continuous" or limit is None:
        return -np.inf, np.inf
    where = f"joint {name!r} <limit>"
    lo, hi = _number(limit, "lower", 0.0, where), _number(limit, "upper", 0.0, where)
    if lo == hi == 0:
        return -np.inf, np.inf
    if lo >= hi:
        raise ModelError(f"joint {name!r} has lower limit {lo:g} >= upper limit {hi:g}; "
                         "a joint needs lower < upper (or no limits)")
    return lo, hi


def mimic_joints(path: str | Path) -> dict[str, Mimic]:
    """The mimic joints of a URDF file, by name: the joint each follows, how, its limits.

    Raises:
        ModelError: a ``<mimic>`` names a joint the file does not have (or none at all),
            a multiplier, offset or limit is not a number, or a constant mimic
            (multiplier 0) is outside its limits.
    """
    try:
        root = ET.parse(str(path)).getroot()
    except (ET.ParseError, OSError):
        return {}  # Pinocchio's parser reports what is wrong with the file
    joints = {name: j for j in root.iter("joint") if (name := j.get("name")) is not None}
    out: dict[str, Mimic] = {}
    for name, joint in joints.items():
        tag = joint.find("mimic")
        if tag is None:
            continue
        master = tag.get("joint")
        if not master:
            raise ModelError(f"joint {name!r} has a <mimic> without a joint attribute")
        if master not in joints:
            raise ModelError(
                f"joint {name!r} mimics joint {master!r}, which {str(path)!r} does not have; "
                f"joints: {', '.join(n for n in joints if n)}"
            )
        where = f"joint {name!r} <mimic>"
        out[name] = Mimic(name, master, _number(tag, "multiplier", 1.0, where),
                          _number(tag, "offset", 0.0, where), *_mimic_limits(joint, name))
        out[name].check_constant()
    return out


def narrow_to_mimics(names: Sequence[str], lower: np.ndarray, upper: np.ndarray,
                     mimics: Mapping[str, Mimic]) -> tuple[np.ndarray, np.ndarray]:
    """The analyzed joints' limits intersected with the ranges their mimic joints allow.

    A mimic joint is no column: its limits constrain its master (mimic = multiplier *
    master + offset must stay inside them), so the master's box is narrowed to
    :meth:`Mimic.master_range`.

    Args:
        names: the analyzed joints, (n,).
        lower: their lower limits (n,), rad or m, -inf where unlimited.
        upper: their upper limits (n,), rad or m, +inf where unlimited.
        mimics: the model's mimic joints (:func:`mimic_joints`).

    Returns:
        (lower, upper), new (n,) arrays.

    Raises:
        ModelError: no master value keeps a mimic joint inside its limits.
    """
    lo, hi = np.array(lower, dtype=float), np.array(upper, dtype=float)
    for mimic in mimics.values():
        if mimic.master not in names:
            continue
        k = list(names).index(mimic.master)
        a, b = mimic.master_range()
        new_lo, new_hi = max(lo[k], a), min(hi[k], b)
        if not new_lo < new_hi:
            raise ModelError(
                f"joint {mimic.joint!r} mimics {mimic.master!r} ({mimic.joint} = "
                f"{mimic.multiplier:g} * {mimic.master} + {mimic.offset:g}): its limits "
                f"[{mimic.lower:g}, {mimic.upper:g}] need {mimic.master} in [{a:g}, {b:g}], "
                f"which does not overlap {mimic.master}'s limits [{lo[k]:g}, {hi[k]:g}]; "
                "fix the limits or the multiplier and offset"
            )
        lo[k], hi[k] = new_lo, new_hi
    return lo, hi


def _mimic_builder(mimics: dict[str, Mimic]) -> Any:
    """``buildModelFromUrdf(path, mimic=True)``, or a clear error on a Pinocchio without it."""
    import pinocchio as pin

    def build(path: str) -> Any:
        try:
            return pin.buildModelFromUrdf(path, mimic=True)
        except TypeError as e:  # Boost.Python.ArgumentError: no ``mimic`` argument
            pairs = ", ".join(f"{k} follows {v.master}" for k, v in mimics.items())
            raise ModelError(
                f"the URDF has mimic joints ({pairs}) and Pinocchio {pin.__version__} cannot "
                "load them as mimic joints; install a Pinocchio whose buildModelFromUrdf "
                "takes mimic=True (pin >= 3.5)"
            ) from e

    return build


def load_urdf(
    path: str | Path,
    *,
    tip: str | None = None,
    joints: Sequence[str] | None = None,
    task: str = "spatial",
    package_dirs: Sequence[str] = (),
    geometry: bool = True,
) -> Any:
    """Load a URDF file (fixed base) into a :class:`Mechanism`, with its visual geometry.

    Missing meshes do not prevent the analysis: the visual model is then ``None`` (as with
    ``geometry=False``, which does not load them).
    """
    import pinocchio as pin

    p = Path(path)
    if not p.is_file():
        raise InputError(f"URDF file not found: {str(p)!r}")
    check_package_dirs(package_dirs)
    check_urdf_text(p)
    problems = _check_description(p)
    mimics = mimic_joints(p)
    build = pin.buildModelFromUrdf
    if mimics:
        build = _mimic_builder(mimics)
    try:
        model, _ = _parse_quietly(build, str(p))
    except ModelError as e:
        raise ModelError(f"{str(p)!r} is not a valid URDF model ({URDF_EXPECTED}): "
                         f"{_parser_detail(str(e))}") from e
    dirs = [str(d) for d in package_dirs] or [str(p.parent), str(p.parent.parent)]
    visual = collision = None
    if geometry:
        try:
            (visual, collision), _ = _parse_quietly(_geometry, model, str(p), dirs)
        except ModelError:
            visual = collision = None
    base_q = pin.neutral(model)
    return mechanism_from_model(
        model,
        name=model.name or p.stem,
        source="urdf",
        tip=tip,
        joints=joints,
        task=task,
        base_q=base_q,
        visual_model=visual,
        collision_model=collision,
        package_dirs=dirs,
        urdf_path=str(p),
        inertia_problems=problems,
        mimics=mimics,
    )


#: What a URDF file is, for the messages about one that is not.
URDF_EXPECTED = "a URDF is XML text in UTF-8 with a <robot> root element"


def check_urdf_text(path: Path) -> None:
    """Refuse an empty file and one that is not UTF-8 text before the XML parsers read it.

    (urdfdom reports both with its internal error codes, and Pinocchio cannot return the
    names of a file that is not UTF-8.)

    Raises:
        ModelError: the file is empty (or only whitespace) or not UTF-8 text.
        InputError: it cannot be read.
    """
    try:
        data = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read {str(path)!r}: {e.strerror or e}") from e
    if not data.strip():
        raise ModelError(f"{str(path)!r} is empty; {URDF_EXPECTED}")
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ModelError(f"{str(path)!r} is not a UTF-8 XML text file ({undecodable(e)}); "
                         f"{URDF_EXPECTED}") from e


def _parser_detail(message: str) -> str:
    """The URDF parser's message in user terms: the XML error and its line, not its source.

    ``Error:   Error=XML_ERROR_PARSING ErrorID=15 (0xf) Line number=5 at line 103 in
    /project/urdfdom/.../model.cpp`` becomes ``malformed XML (XML_ERROR_PARSING) at line
    5``; other messages are kept without the parser's source location.
    """
    text = re.sub(r"\s*at line \d+ in \S+\.(?:cpp|hpp|h)\b", "", message).strip()
    xml = re.search(r"Error=(XML_\w+).*?Line number=(\d+)", text)
    if xml:
        return f"malformed XML ({xml.group(1)}) at line {xml.group(2)}"
    return re.sub(r"^Error:\s*", "", text) or message


def _check_description(path: Path) -> tuple[str, ...]:
    """Size and tree checks before Pinocchio reads the file; the inertial problems.

    A file that is not XML is left to Pinocchio's parser (its message names the line).
    """
    from fault_tolerance.robot.loaders.checks import (
        check_joint_count,
        check_tree,
        inertial_problems,
        moving_joints,
    )

    try:
        root = ET.parse(str(path)).getroot()
    except (ET.ParseError, OSError):
        return ()
    tag = root.tag.rsplit("}", 1)[-1]  # without a default namespace
    if tag != "robot":
        raise ModelError(f"{str(path)!r} is not a valid URDF model: its root element is "
                         f"<{tag}>; {URDF_EXPECTED}")
    check_joint_count(moving_joints(root), repr(str(path)))
    check_tree(root, f"{str(path)!r} is not a valid URDF model")
    return inertial_problems(root)


def _geometry(model: Any, path: str, dirs: list[str]) -> tuple[Any, Any]:
    import pinocchio as pin

    visual = pin.buildGeomFromUrdf(model, path, pin.GeometryType.VISUAL, package_dirs=dirs)
    collision = pin.buildGeomFromUrdf(model, path, pin.GeometryType.COLLISION, package_dirs=dirs)
    return visual, collision

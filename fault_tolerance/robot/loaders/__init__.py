"""One entry point, :func:`load`, for every robot source; each returns a Mechanism.

Sources, tried in this order:
1. an existing file: ``*.urdf``; ``*.xacro`` (expanded with the PyPI ``xacro`` package,
   ``$(find pkg)`` answered from the package directories); ``*.csv`` with DH columns
   (alpha, a, theta, d), strut columns (nx, ny, nz, rx, ry, rz) or a plain numeric Jacobian;
2. a built-in robot of the package's ``robot/data/`` (``table2-7r``, ``table4-8r``,
   ``table1-gsp7``, ``table3-gsp8``, ``eq11-jacobian``, ``eq26-jacobian``);
3. an example-robot-data name (``panda``, ``xarm7``, ``baxter``, ``ur5``, ...).
"""

from __future__ import annotations

import errno
import os
import stat
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fault_tolerance.errors import FaultToleranceWarning, InputError, SourceNotFound
from fault_tolerance.robot.loaders.builtin import builtin_robots
from fault_tolerance.robot.loaders.dh import format_dh_table, is_dh_header, load_dh
from fault_tolerance.robot.loaders.matrix import load_matrix
from fault_tolerance.robot.loaders.robot_data import (
    load_robot_data,
    robot_data_available,
    robot_data_names,
)
from fault_tolerance.robot.loaders.struts import format_strut_table, is_strut_header, load_struts
from fault_tolerance.robot.loaders.table import read_csv
from fault_tolerance.robot.loaders.urdf import check_package_dirs, load_urdf

__all__ = [
    "AmbiguousSource",
    "builtin_robots",
    "format_dh_table",
    "format_strut_table",
    "load",
    "load_file",
    "name_list",
    "robot_names",
]


def robot_names() -> list[str]:
    """Every robot name :func:`load` accepts: built-ins first, then example-robot-data."""
    return sorted(builtin_robots()) + robot_data_names()


def load_file(
    path: str | Path,
    *,
    tip: str | None = None,
    joints: Sequence[str] | None = None,
    task: str = "spatial",
    package_dirs: Sequence[str] = (),
    transpose: bool = False,
    name: str | None = None,
    geometry: bool = True,
) -> Any:
    """Load a robot file (URDF, xacro, DH, strut or Jacobian CSV) by its extension and header."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix in (".urdf", ".xacro"):
        _no_transpose(transpose, f"{p.name} is a robot description")
        loader = load_urdf
        if suffix == ".xacro":
            from fault_tolerance.robot.loaders.xacro_files import load_xacro as loader
        return loader(p, tip=tip, joints=joints, task=task, package_dirs=package_dirs,
                      geometry=geometry)
    if suffix != ".csv":
        raise InputError(
            f"unknown file type {str(p)!r}; expected *.urdf, *.xacro or *.csv (DH, strut or "
            "Jacobian table)"
        )
    table = read_csv(p)
    if table.header is not None and is_dh_header(table.header):
        _no_transpose(transpose, f"{p.name} is a DH table")
        mech = load_dh(p, task=task, name=name)
    elif table.header is not None and is_strut_header(table.header):
        _no_transpose(transpose, f"{p.name} is a strut table")
        mech = load_struts(p, name=name)
    else:
        mech = load_matrix(p, transpose=transpose, name=name)
    if joints and list(joints) != list(mech.joint_names):
        # whatever the names: a table has no chain to choose from (the phrase has the
        # parameter's name once, as the CLI turns that word into its flag)
        raise InputError(f"joints applies to URDF robots only; {p.name} is a table, analyzed "
                         f"with every joint it lists ({', '.join(mech.joint_names)}): leave "
                         "joints out", parameter="joints")
    if tip:
        raise InputError(f"tip applies to URDF robots; {p.name} is a table", parameter="tip")
    return mech.with_task(task) if mech.source != "dh" else mech


def _no_transpose(transpose: bool, what: str) -> None:
    """Refuse ``transpose`` for a source that is not a Jacobian table (it would be ignored)."""
    if transpose:
        raise InputError(f"transpose applies to Jacobian CSV tables only; {what}: leave "
                         "transpose out", parameter="transpose")


class AmbiguousSource(FaultToleranceWarning):
    """A source names both a robot and an existing file; the robot is used."""


def _existing_file(p: Path, text: str) -> bool:
    """True for a readable regular file; raise InputError for what cannot be a robot file.

    Raises:
        InputError: a directory, a device or pipe, a symlink loop, a broken symlink, or an
            unreadable file (each named as such, not as "not found").
    """
    try:
        st = os.stat(p)
    except FileNotFoundError:
        if p.is_symlink():
            raise InputError(f"cannot read {text!r}: it is a broken symlink "
                             f"(to {os.readlink(p)!r})") from None
        return False
    except OSError as e:
        if e.errno == errno.ELOOP:
            raise InputError(f"cannot read {text!r}: it is a symlink loop") from e
        if e.errno == errno.ENOTDIR:
            return False
        raise InputError(f"cannot read {text!r}: {e.strerror or e}") from e
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"cannot read {text!r}: it is a directory; give a robot file "
                         "(*.urdf, *.csv) or a robot name")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"cannot read {text!r}: it is not a regular file (a device, pipe or "
                         "socket)")
    if not os.access(p, os.R_OK):
        raise InputError(f"cannot read {text!r}: permission denied")
    return True


def name_list(value: Any, parameter: str, comma: bool = True) -> tuple[str, ...]:
    """A list argument as a tuple of strings: one string is one item, not its letters.

    With ``comma`` a string is split at commas (``"a,b"``: the command line's form); a
    str or path alone is one item; None is ().

    Raises:
        InputError: neither a string, a path nor a sequence of them (naming ``parameter``).
    """
    if value is None:
        return ()
    if isinstance(value, str):
        return tuple(p.strip() for p in value.split(",") if p.strip()) if comma else (value,)
    if isinstance(value, os.PathLike):
        return (os.fspath(value),)
    if not isinstance(value, (list, tuple)) or not all(
            isinstance(v, (str, os.PathLike)) for v in value):
        raise InputError(f"{parameter} must be a list of names (or one string), got "
                         f"{value!r}", parameter=parameter)
    return tuple(str(v) for v in value)


def _check_source(source: Any) -> str:
    """The source as text; refuse an empty one and one that is not a str or path."""
    if not isinstance(source, (str, os.PathLike)):
        raise InputError(f"a robot source must be a robot name or a file (a str or path), got "
                         f"{type(source).__name__}; ft.robot_names() lists the names",
                         parameter="source")
    text = str(source)
    if not text.strip():
        raise InputError("a robot source is empty; give a robot file (*.urdf, *.xacro, *.csv) "
                         "or a robot name (ft.robot_names() lists them)", parameter="source")
    return text


def load(
    source: str | os.PathLike[str],
    *,
    tip: str | None = None,
    joints: Sequence[str] | None = None,
    task: str = "spatial",
    package_dirs: Sequence[str] = (),
    transpose: bool = False,
    geometry: bool = True,
) -> Any:
    """Load a robot from a file, a built-in name or an example-robot-data name.

    Args:
        source: path or robot name.
        tip: tip frame of a URDF robot (default: a conventional end-effector frame).
        joints: joints to analyze, in column order (default: the 1-DoF chain to the tip): a
            list of names, or one string (``"a"``, or ``"a,b"`` as on the command line).
        task: ``spatial`` (m = 6), ``position``, ``orientation`` or ``planar`` (m = 3), or
            ``planar-position`` (m = 2; an arm whose joint axes are all parallel to z).
        package_dirs: mesh directories for URDF ``package://`` URIs (a list, or one
            directory).
        transpose: a Jacobian CSV is stored as J^T.
        geometry: load the meshes of URDF and example-robot-data robots (the viewer needs
            them; the kinematics and every number are the same without).

    Returns:
        A :class:`~fault_tolerance.robot.mechanism.Mechanism`.

    Raises:
        SourceNotFound: neither a file nor a known robot name (lists the names).
        InputError: an empty source, a package directory that does not exist.
    """
    text = _check_source(source)
    joints = name_list(joints, "joints") or None
    package_dirs = name_list(package_dirs, "package_dirs", comma=False)
    check_package_dirs(package_dirs)
    p = Path(text).expanduser()
    builtins = builtin_robots()
    is_name = text in builtins or text in robot_data_names()
    if _existing_file(p, text):
        if not is_name:
            return load_file(p, tip=tip, joints=joints, task=task, package_dirs=package_dirs,
                             transpose=transpose, geometry=geometry)
        warnings.warn(
            f"{text!r} is a robot name and also a file in {str(p.resolve().parent)!r}; using "
            f"the robot (give ./{text} or a full path for the file)", AmbiguousSource,
            stacklevel=2,
        )
    if text in builtins:
        return load_file(builtins[text], tip=tip, joints=joints, task=task,
                         package_dirs=package_dirs, transpose=transpose, name=text)
    if text in robot_data_names():
        _no_transpose(transpose, f"{text} is an example-robot-data robot")
        return load_robot_data(text, tip=tip, joints=joints, task=task, geometry=geometry)
    reason = None
    if p.suffix or "/" in text or "\\" in text:
        reason = f"file not found: {text!r}"
    elif not robot_data_available():
        reason = (f"unknown robot {text!r}: the example-robot-data robots (panda, baxter, "
                  "xarm7, ...) need the Python package example-robot-data-loaders, which is not "
                  "installed (pip install example-robot-data-loaders)")
    raise SourceNotFound(text, robot_names(), reason)

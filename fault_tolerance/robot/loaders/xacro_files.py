"""Xacro robot descriptions (``*.xacro``, ``*.urdf.xacro``), expanded to URDF without ROS.

The PyPI ``xacro`` package (the ``xacro`` extra) expands the macros, properties and
includes; ``$(find pkg)``, which ROS answers from its package index, is answered here from
the package directories (``package_dirs``, ``--package-dir``): the directory ``D/pkg`` of the
first D that has one, or D itself when it is called ``pkg``. The expanded URDF is loaded as
any URDF (:func:`~fault_tolerance.robot.loaders.urdf.load_urdf`), its ``package://`` meshes
found in the same directories. Xacro arguments (``$(arg x)``) take their defaults.
"""

from __future__ import annotations

import contextlib
import io
import tempfile
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from fault_tolerance.errors import FaultToleranceWarning, InputError, ModelError

__all__ = ["check_xacro_available", "expand_xacro", "find_package", "is_xacro", "load_xacro"]


def is_xacro(path: str | Path) -> bool:
    """True for a ``*.xacro`` file name (``robot.urdf.xacro`` included)."""
    return Path(path).suffix.lower() == ".xacro"


def find_package(name: str, package_dirs: Sequence[str | Path]) -> str:
    """The directory of ROS package ``name``: ``D/name`` or a D called ``name``.

    Raises:
        InputError: no package directory holds it (the message names the directories).
    """
    for d in package_dirs:
        base = Path(d).expanduser()
        if (base / name).is_dir():
            return str((base / name).resolve())
        if base.name == name and base.is_dir():
            return str(base.resolve())
    where = ", ".join(repr(str(d)) for d in package_dirs) or "none given"
    raise InputError(f"$(find {name}): no package directory holds a directory {name!r} "
                     f"(package directories: {where}); add its parent directory to "
                     "package_dirs", parameter="package_dirs")


@contextlib.contextmanager
def _find_in(package_dirs: Sequence[str | Path]) -> Iterator[None]:
    """Answer xacro's ``$(find pkg)`` (and ``find()`` in expressions) from the directories."""
    from xacro import substitution_args as sa

    saved, saved_eval = sa._eval_find, sa._eval_dict.get("find")

    def find(pkg: str) -> str:
        return find_package(pkg, package_dirs)

    sa._eval_find = find
    sa._eval_dict["find"] = find
    try:
        yield
    finally:
        sa._eval_find = saved
        sa._eval_dict["find"] = saved_eval


def expand_xacro(path: str | Path, package_dirs: Sequence[str | Path] = ()) -> str:
    """The URDF text of a xacro file (what ``xacro FILE`` prints in ROS).

    Raises:
        ModelError: xacro cannot expand the file (the message is xacro's).
        InputError: a ``$(find pkg)`` that no package directory answers.
        ModelError: also when the ``xacro`` package is not installed (naming the extra:
            ``pip install 'fault-tolerance[xacro]'``; stop 37's audit: the library raised a
            bare ModuleNotFoundError).
    """
    try:
        import xacro
    except ImportError as e:
        raise ModelError(f"{str(path)!r} is a xacro file, which needs the xacro package: "
                         "pip install 'fault-tolerance[xacro]'") from e

    printed = io.StringIO()
    try:
        with _find_in(package_dirs), contextlib.redirect_stderr(printed), \
                contextlib.redirect_stdout(printed):
            doc = xacro.process_file(str(path))
    except InputError:
        raise
    except Exception as e:  # xacro raises XacroException and assorted parse errors
        cause = e.__cause__ or getattr(e, "exc", None)
        if isinstance(cause, InputError):
            raise cause from e
        raise ModelError(f"xacro cannot expand {str(path)!r}: {e}") from e
    for line in printed.getvalue().splitlines():
        if line.strip():
            warnings.warn(f"xacro: {line.strip()}", FaultToleranceWarning, stacklevel=3)
    return doc.toprettyxml(indent="  ")


def load_xacro(path: str | Path, *, package_dirs: Sequence[str] = (), **options: Any) -> Any:
    """Expand a xacro file and load the URDF (the options of ``load_urdf``)."""
    from fault_tolerance.robot.loaders.urdf import load_urdf

    p = Path(path)
    dirs = [str(d) for d in package_dirs] or [str(p.parent), str(p.parent.parent)]
    text = expand_xacro(p, dirs)
    with tempfile.TemporaryDirectory(prefix="ft-xacro-") as tmp:
        urdf = Path(tmp) / (p.name[: -len(".xacro")] if p.name.lower().endswith(".xacro")
                            else p.name)
        if urdf.suffix.lower() != ".urdf":
            urdf = urdf.with_suffix(".urdf")
        urdf.write_text(text, encoding="utf-8")
        mech = load_urdf(urdf, package_dirs=dirs, **options)
    import dataclasses

    return dataclasses.replace(mech, urdf_path=str(p))


def check_xacro_available() -> None:
    """Raise the missing-extra error before any work when ``xacro`` is not installed."""
    from importlib.util import find_spec

    if find_spec("xacro") is None:
        raise ModuleNotFoundError("No module named 'xacro'", name="xacro")

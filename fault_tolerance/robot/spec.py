"""Which robot a command analyzes: :class:`RobotSpec`, the arguments of ``ft.load`` as a value.

A spec is small, frozen and picklable: it crosses to Dask workers in place of the mechanism (a
loaded Panda pickles to 250 MB with its meshes), and each worker loads the mechanism once
(:meth:`RobotSpec.cached`). :meth:`RobotSpec.absolute` gives a source file and the package
directories as absolute paths, so that the workers find them wherever they run (at the same
absolute paths); a robot name stays a name (also when a file of that name is in the current
directory, as :func:`fault_tolerance.load` decides).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.core.cache import cached
from fault_tolerance.errors import InputError
from fault_tolerance.robot.mechanism import Mechanism, check_length_scale

__all__ = ["RobotSpec", "check_no_load_options"]


def _given(value: Any) -> bool:
    """An option counts as given unless None, false (``np.False_`` too) or empty."""
    if value is None or isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, np.ndarray):
        return value.size > 0
    if isinstance(value, (str, tuple, list)):
        return len(value) > 0
    return True


def check_no_load_options(source: Any, **options: Any) -> None:
    """Refuse load options (``tip=``, ``joints=``, ...) given with a loaded Mechanism.

    They choose what :func:`fault_tolerance.load` builds from a name or a file; a loaded
    Mechanism already is one, so they would be ignored (stop 37's audit: ``ft.map(mech,
    joints=["zz"])`` mapped every joint without a word). ``options``: each option's value;
    None, False and empty ones count as not given.

    Raises:
        InputError: a Mechanism with some option given (naming them).
    """
    if not isinstance(source, Mechanism):
        return
    given = sorted(k for k, v in options.items() if _given(v))
    if given:
        raise InputError(f"load options ({', '.join(given)}) apply to a source name or file, "
                         f"not to a loaded Mechanism ({source.name}): pass its source, or "
                         "leave them out", parameter=given[0])


def _absolute(text: str) -> str:
    """A source file as its absolute path; a robot name, or anything else, as given."""
    from fault_tolerance.robot.loaders import builtin_robots, robot_data_names

    if text in builtin_robots() or text in robot_data_names():
        return text
    p = Path(text).expanduser()
    try:
        return str(p.resolve()) if p.is_file() else text
    except OSError:
        return text


@dataclass(frozen=True)
class RobotSpec:
    """A robot source and the options that choose its analyzed chain.

    Attributes:
        source: a built-in or example-robot-data name, or a file's absolute path.
        tip: the tip frame of a URDF arm (None: a conventional end-effector frame).
        joints: the analyzed joints in column order (None: the chain to the tip).
        task: the task space (``"spatial"``, ``"position"``, ...; see ``ft.load``).
        package_dirs: absolute mesh directories for URDF ``package://`` URIs.
        transpose: a Jacobian CSV is stored as J^T.
        length_scale: L, metres per radian of the prismatic columns (None: the loaded
            mechanism's, 1).
    """

    source: str
    tip: str | None = None
    joints: tuple[str, ...] | None = None
    task: str = "spatial"
    package_dirs: tuple[str, ...] = ()
    transpose: bool = False
    length_scale: float | None = None

    def __post_init__(self) -> None:
        """Check the types (the loader checks the values against the robot)."""
        for name in ("source", "task"):
            if not isinstance(getattr(self, name), str):
                raise InputError(f"{name} must be a string, got {getattr(self, name)!r}",
                                 parameter=name)
        if self.tip is not None and not isinstance(self.tip, str):
            raise InputError(f"tip must be a frame name, got {self.tip!r}", parameter="tip")
        if self.length_scale is not None:  # the check of the Mechanism it makes
            object.__setattr__(self, "length_scale", check_length_scale(self.length_scale))

    @classmethod
    def of(cls, source: Any, *, tip: str | None = None, joints: Sequence[str] | None = None,
           task: str = "spatial", package_dirs: Sequence[str] = (), transpose: bool = False,
           length_scale: float | None = None) -> RobotSpec:
        """The spec of ``ft.load``'s keyword arguments (paths as text, lists as tuples).

        One string is one item (``joints`` split at commas, as by ``ft.load``).

        Raises:
            InputError: a value of the wrong type, or a length scale that is not positive.
        """
        from fault_tolerance.robot.loaders import name_list

        names = name_list(joints, "joints")  # one string is one joint ("a,b": two)
        return cls(
            source=str(source), tip=tip, joints=names or None, task=task,
            package_dirs=name_list(package_dirs, "package_dirs", comma=False),
            transpose=bool(transpose),
            length_scale=length_scale,
        )

    def absolute(self) -> RobotSpec:
        """The spec with a source file and the package directories as absolute paths."""
        return replace(self, source=_absolute(self.source),
                       package_dirs=tuple(str(Path(d).resolve()) for d in self.package_dirs))

    def load(self, geometry: bool = False) -> Mechanism:
        """The mechanism, loaded now (with its meshes when ``geometry``: the viewer draws them).

        Raises:
            SourceNotFound, InputError, ModelError: as :func:`fault_tolerance.load`.
        """
        from fault_tolerance.robot.loaders import load

        mech = load(self.source, tip=self.tip, joints=self.joints, task=self.task,
                    package_dirs=self.package_dirs, transpose=self.transpose, geometry=geometry)
        return mech if self.length_scale is None else mech.with_length_scale(self.length_scale)

    def cached(self) -> Mechanism:
        """The mechanism without its meshes, loaded once per process (a worker's tasks share it).

        The cache key holds the :meth:`absolute` spec and, for a file, its modification time
        and size, so a file rewritten in place is loaded again.
        """
        spec = self.absolute()
        return cached(("mechanism", spec, _file_stamp(spec.source)), spec.load)


def _file_stamp(source: str) -> tuple[int, int] | None:
    """(mtime_ns, size) of a source file, None for a robot name."""
    try:
        st = os.stat(source)
    except OSError:
        return None
    return (st.st_mtime_ns, st.st_size)

"""Which mesh files of a URDF cannot be found (for the viewer's key, when none are drawn).

Pinocchio builds a URDF's visual model whole or not at all: one mesh it cannot find loses
every mesh, and its own error names none. This module resolves each ``<mesh filename=...>``
the way Pinocchio does (``package://PKG/REL`` under each package directory, as
``PKG/REL`` or ``REL``; ``file://`` absolute; a plain path relative to the URDF's folder),
so the viewer can name the files that are missing and the directories searched.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path


def mesh_files(urdf_path: str | Path) -> tuple[str, ...]:
    """The distinct mesh file names of a URDF's visual and collision elements, in order.

    An unreadable file gives no names (the loader reports such files itself).
    """
    try:
        root = ET.parse(str(urdf_path)).getroot()
    except (OSError, ET.ParseError):
        return ()
    names = (m.get("filename", "").strip() for m in root.iter("mesh"))
    return tuple(dict.fromkeys(n for n in names if n))


def _candidates(name: str, urdf_dir: Path, dirs: Sequence[str]) -> list[Path]:
    """Where Pinocchio would look for the mesh ``name``."""
    if name.startswith("package://"):
        rel = name[len("package://"):]
        tail = rel.split("/", 1)[1] if "/" in rel else rel
        return [Path(d) / r for d in dirs for r in (rel, tail)]
    if name.startswith("file://"):
        return [Path(name[len("file://"):])]
    path = Path(name)
    return [path] if path.is_absolute() else [urdf_dir / path] + [Path(d) / path for d in dirs]


def missing_meshes(urdf_path: str | Path, dirs: Sequence[str]) -> tuple[str, ...]:
    """The mesh file names of a URDF found in none of the places Pinocchio searches.

    Args:
        urdf_path: the URDF file.
        dirs: the package directories (``--package-dir``, or the loader's defaults).
    """
    here = Path(urdf_path).resolve().parent
    return tuple(n for n in mesh_files(urdf_path)
                 if not any(c.is_file() for c in _candidates(n, here, dirs)))


__all__ = ["mesh_files", "missing_meshes"]

"""Built-in robots: the paper's tables, shipped inside the package (``robot/data/``)."""

from __future__ import annotations

import os
from pathlib import Path

#: The package directory of the built-in robot tables (installed with the package).
PACKAGE_ROBOTS = Path(__file__).resolve().parents[1] / "data"


#: The environment variable naming another directory of built-in robot tables.
ROBOTS_VARIABLE = "FAULT_TOLERANCE_ROBOTS"


def robots_dir() -> Path:
    """The directory of the built-in robot files (``$FAULT_TOLERANCE_ROBOTS`` overrides).

    Raises:
        InputError: the variable names a path that is not an existing directory (every
            built-in robot would be silently unknown).
    """
    env = os.environ.get(ROBOTS_VARIABLE)
    if not env:
        return PACKAGE_ROBOTS
    d = Path(env).expanduser()
    if not d.is_dir():
        from fault_tolerance.errors import InputError

        what = "is not a directory" if d.exists() else "does not exist"
        raise InputError(f"${ROBOTS_VARIABLE} names the directory {env!r}, which {what}; "
                         f"point it at a directory of robot tables, or unset it for the "
                         f"built-in ones ({PACKAGE_ROBOTS})")
    return d


def builtin_robots() -> dict[str, Path]:
    """Built-in robot names (file stems) mapped to their CSV files."""
    d = robots_dir()
    return {p.stem: p for p in sorted(d.glob("*.csv"))}


def builtin_description(path: Path) -> str:
    """The first comment line of a built-in robot file (its source in the paper)."""
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.startswith("#") and ":" not in line.split("#", 1)[1][:12]:
            return line.lstrip("#").strip()
        if line.startswith("# source:"):
            return line.split(":", 1)[1].strip()
    return ""

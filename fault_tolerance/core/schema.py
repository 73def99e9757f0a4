"""The JSON output contract: the document header and the one form of a failure level.

Every command's ``--json`` object is a *document*: ``schema``
(``"fault-tolerance/<command>/1"``) and ``version`` (the package version) first, then the
command's keys (docs/schema.md). Every entry of a document's ``failures`` list, in every
command, is a *level*: ``f``, ``worst``, ``worst_joints``, ``bound`` and ``gap`` first, then
the command's own keys. Both are built here and nowhere else. This module sits in ``core``,
the lowest layer that holds results, so that every result type (the core's reports and
levels included) can build its document; :mod:`fault_tolerance.io.documents` turns
documents into text.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from fault_tolerance._version import __version__

#: Layout version of every command's document: it changes only when a key is removed or
#: changes meaning; new keys may be added within a version.
SCHEMA_VERSION = 1
#: The header keys of every document, in order.
HEADER_KEYS = ("schema", "version")
#: The keys every level starts with, in order.
LEVEL_KEYS = ("f", "worst", "worst_joints", "bound", "gap")


def schema_name(command: str) -> str:
    """The ``schema`` value of a command's document: ``fault-tolerance/<command>/1``."""
    return f"fault-tolerance/{command}/{SCHEMA_VERSION}"


def json_clean(x: Any) -> Any:
    """``x`` as plain JSON values: the one cleaning of every document (docs/schema.md).

    Non-finite floats (NaN, +-inf) become None; numpy arrays become lists, numpy scalars
    Python ``int``, ``float`` and ``bool``; tuples and sets become lists; dicts and lists are
    cleaned item by item (a new container; ``x`` is not changed). Anything else is kept.
    ``json.dumps(json_clean(x), allow_nan=False)`` then succeeds for any result document.
    """
    if isinstance(x, dict):
        return {k: json_clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, set, frozenset)):
        return [json_clean(v) for v in x]
    if isinstance(x, float):  # np.float64 too (a float subclass)
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.ndarray):
        return json_clean(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return json_clean(float(x))
    return x


def document(command: str, body: Mapping[str, Any]) -> dict[str, Any]:
    """The document of ``command``: ``schema`` and ``version``, then the keys of ``body``.

    The body is cleaned by :func:`json_clean` (non-finite numbers as None, numpy values as
    Python ones), so every result's ``to_document()`` is plain JSON.

    Raises:
        ValueError: ``body`` already has a header key (a result must not write its own).
    """
    clash = [k for k in HEADER_KEYS if k in body]
    if clash:
        raise ValueError(f"the document body of {command!r} has header keys {clash}")
    return {"schema": schema_name(command), "version": __version__, **json_clean(dict(body))}


def level_gap(bound: float | None, worst: float | None) -> float | None:
    """``bound - worst``: how far the worst case is from the bound (9); None if either is."""
    if bound is None or worst is None:
        return None
    return float(bound) - float(worst)


def level_dict(
    f: int,
    worst: float | None,
    worst_joints: Sequence[str] | None,
    bound: float | None,
    **extras: Any,
) -> dict[str, Any]:
    """One failure level as JSON-ready values: :data:`LEVEL_KEYS`, then ``extras`` in order.

    Args:
        f: number of failed joints.
        worst: the worst-case rho of the level (None where it is not known: ``theory``
            without a proven optimum).
        worst_joints: the joints of the worst-case subset (None where no subset is meant).
        bound: the bound (9) sqrt(C(r, f) / C(n, f)) on ``worst``, or None where no bound
            holds (the free-swinging index, which bound (9) does not bound).
        **extras: the command's own keys of the level.

    Returns:
        ``{"f", "worst", "worst_joints", "bound", "gap", **extras}`` with
        ``gap = bound - worst`` (None when either is None).

    Raises:
        ValueError: an extra key is one of :data:`LEVEL_KEYS`.
    """
    clash = [k for k in LEVEL_KEYS if k in extras]
    if clash:
        raise ValueError(f"level extras may not redefine {clash}")
    return {
        "f": int(f),
        "worst": None if worst is None else float(worst),
        "worst_joints": None if worst_joints is None else [str(j) for j in worst_joints],
        "bound": None if bound is None else float(bound),
        "gap": level_gap(bound, worst),
        **extras,
    }


__all__ = [
    "HEADER_KEYS",
    "LEVEL_KEYS",
    "SCHEMA_VERSION",
    "document",
    "json_clean",
    "level_dict",
    "level_gap",
    "schema_name",
]

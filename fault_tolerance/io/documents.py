"""JSON documents as text: the one encoder, and the streamed writer for large documents.

A document is the dict a result's ``to_document()`` returns, headed by ``schema`` and
``version`` (:func:`fault_tolerance.core.schema.document`, the one header). :func:`to_json`
turns any document into one line of JSON (numpy values converted, NaN and infinities as
null); :func:`write_json` writes it to a stream, and for ``analyze`` documents of many
subsets streams each level's ``indices`` array instead of building it: all subsets of up to
five of 40 joints are 800,000 entries, seconds through Python dicts and ``json.dumps``. The
streamed text parses to the same object.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import IO, Any

import numpy as np

from fault_tolerance.core.schema import json_clean

#: Subsets per written chunk of a streamed ``indices`` array (bounded memory).
CHUNK = 1 << 16


def to_json(obj: Any) -> str:
    """JSON text of ``obj``: numpy values converted, NaN and infinities as null.

    The one cleaning of :func:`~fault_tolerance.core.schema.json_clean`, as in every
    ``to_document()``.
    """
    return json.dumps(json_clean(obj))


def mechanism_fields(mechanism: Any) -> dict[str, Any]:
    """``robot``, ``source``, ``task``, ``tip`` of a Mechanism ({} for None): a body's head."""
    if mechanism is None:
        return {}
    return {"robot": mechanism.name, "source": mechanism.source, "task": mechanism.task,
            "tip": mechanism.tip_frame}


def write_json(doc: dict, stream: IO[str], levels: Sequence[Any] | None = None) -> None:
    """Write ``doc`` as one line of JSON to ``stream``.

    Args:
        doc: a document.
        stream: a text stream (stdout).
        levels: None, or the subset levels (``SubsetLevel``) of ``doc["failures"]``, in
            order, whose entries were built without ``indices`` (``to_document(...,
            indices=False)``): each level's ``indices`` array is then streamed from its
            ``subsets`` and ``rho`` by whole-array string operations, and ``failures`` is
            written last (the text parses to the same object).
    """
    if levels is None:
        stream.write(to_json(doc) + "\n")
        return
    head = {k: v for k, v in doc.items() if k != "failures"}
    text = to_json(head)
    stream.write(text[:-1] + (", " if head else "") + '"failures": [')
    for i, (entry, level) in enumerate(zip(doc["failures"], levels)):
        if i:
            stream.write(", ")
        body = to_json({k: v for k, v in entry.items() if k != "indices"})
        stream.write(body[:-1] + ', "indices": ')
        _indices_text(level, stream)
        stream.write("}")
    stream.write("]}\n")


def _indices_text(level: Any, stream: IO[str]) -> None:
    """Write the ``indices`` array of a subset level: ``{"joints": [...], "rho": r}`` each."""
    names = np.array([json.dumps(name) for name in level.joint_names])
    stream.write("[")
    total = level.rho.shape[0]
    for start in range(0, total, CHUNK):
        idx = level.subsets[start : start + CHUNK]
        text = np.full(idx.shape[0], '{"joints": [')
        for a in range(idx.shape[1]):
            if a:
                text = np.strings.add(text, ", ")
            text = np.strings.add(text, names[idx[:, a]])
        text = np.strings.add(text, '], "rho": ')
        text = np.strings.add(text, level.rho[start : start + CHUNK].astype(str))
        text = np.strings.add(text, "}")
        if start:
            stream.write(", ")
        stream.write(", ".join(text.tolist()))
    stream.write("]")


__all__ = ["CHUNK", "mechanism_fields", "to_json", "write_json"]

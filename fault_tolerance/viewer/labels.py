"""Text labels (joint and strut numbers) as meshcat sprites that always face the camera.

meshcat 0.3.2's JavaScript draws ``"_text"`` textures (text on a canvas), but its Python
side has no text object; :class:`TextSprite` sends a three.js ``Sprite`` whose material
shows such a texture, drawn on top of the geometry (no depth test) so it stays readable.
"""

from __future__ import annotations

import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


class TextSprite:
    """A ``set_object`` command drawing a camera-facing text label at a meshcat path.

    Send it with ``vis[path].window.send(TextSprite(path_string, ...))``.

    Args:
        path: the meshcat path (``"/meshcat/..."``).
        text: the label.
        size: height of the (square) sprite in metres; the text is about 0.4 of it.
        font_size: font size on the 256 x 256 canvas, pixels.
    """

    def __init__(self, path: str, text: str, size: float, font_size: int = 110) -> None:
        """Create the command (see the class docstring)."""
        self.path = str(path)
        self.text = str(text)
        self.size = float(size)
        self.font_size = int(font_size)
        self.uuid = str(uuid.uuid1())

    def lower(self) -> dict:
        """The command: three.js JSON of a Sprite with a ``_text`` texture."""
        texture = str(uuid.uuid1())
        material = str(uuid.uuid1())
        matrix = np.diag([self.size, self.size, self.size, 1.0])
        obj = {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [],
            "textures": [
                {"uuid": texture, "type": "_text", "text": self.text,
                 "font_size": self.font_size, "font_face": "sans-serif"}
            ],
            "images": [],
            "materials": [
                {"uuid": material, "type": "SpriteMaterial", "map": texture,
                 "transparent": True, "depthTest": False, "depthWrite": False}
            ],
            "object": {"uuid": self.uuid, "type": "Sprite", "material": material,
                       "renderOrder": 10, "matrix": list(matrix.flatten())},
        }
        return {"type": "set_object", "path": self.path, "object": obj}


#: Labels closer than this fraction of the arm's reach are at one point (their origins
#: coincide, as the Panda's joints 1 and 2).
COINCIDENT = 1e-3
#: Labels closer than this fraction of a label's size would overlap on screen (the text is
#: about 0.4 of the sprite high and up to 0.6 wide): they are drawn as one too, and the key
#: says so (not that they coincide).
OVERLAP = 0.7


def merge_coincident(labels: Sequence[tuple[str, np.ndarray]], tol: float) -> list[str]:
    """The text of each label once labels at (about) one point are one: ``"2,3"`` and ``""``.

    Joint origins coincide in many arms (the Panda's and the iiwa's wrist and shoulder
    axes meet), where numbers drawn one on top of the other cannot be read. Labels within
    ``tol`` (metres) of a group's first label join that group, in order: the first carries
    the joined text, the others an empty one (not drawn), so label k stays joint k's.
    """
    texts = [str(text) for text, _ in labels]
    first: list[int] = []
    for k, (_, position) in enumerate(labels):
        p = np.asarray(position, dtype=float)
        for g in first:
            if np.linalg.norm(p - np.asarray(labels[g][1], dtype=float)) <= tol:
                texts[g] += "," + texts[k]
                texts[k] = ""
                break
        else:
            first.append(k)
    return texts


@dataclass(frozen=True)
class MergedLabels:
    """The labels' texts once merged, and which merged ones are at one point.

    Attributes:
        texts: each label's text (``""``: drawn in an earlier label), as
            :func:`merge_coincident` with the overlap tolerance.
        coincident: the merged texts whose members are at one point (within the coincidence
            tolerance); the other merged texts are of labels that would overlap on screen.
    """

    texts: tuple[str, ...]
    coincident: tuple[str, ...]

    def key(self, what: str = "joint", at: str = "") -> str:
        """The key line of the numbers: which labels were merged, and why.

        ``what``: ``"joint"`` or ``"strut"``; ``at``: where the numbers sit (``", at r_i"``).
        """
        head = f"numbers: {what} (Jacobian column) numbers{at}"
        merged = [t for t in self.texts if "," in t]
        same = [t for t in merged if t in self.coincident]
        near = [t for t in merged if t not in self.coincident]
        place = "origins" if what == "joint" else "numbers"
        if same:
            head += f"; {_quoted(same)}: {what}s whose {place} coincide (one label)"
        if near:
            head += (f"; {_quoted(near)}: {what}s closer together than a label, so their "
                     "labels would overlap (one label, at the first)")
        return head


def _quoted(texts: Sequence[str]) -> str:
    return " and ".join(f"'{t}'" for t in texts)


def merge_labels(labels: Sequence[tuple[str, np.ndarray]], coincide: float, overlap: float
                 ) -> MergedLabels:
    """Merge labels within ``overlap`` (metres); note which are within ``coincide``."""
    texts = merge_coincident(labels, max(overlap, coincide))
    exact = set(merge_coincident(labels, coincide))
    return MergedLabels(tuple(texts), tuple(t for t in texts if "," in t and t in exact))


def add_labels(vis: Any, path: str, labels: Sequence[tuple[str, np.ndarray]], size: float,
               merge: float = 0.0) -> list[str]:
    """Draw (text, world position (3,)) labels under the meshcat ``path``; the drawn texts.

    ``merge``: labels within this distance (metres) are drawn as one (:func:`merge_coincident`).
    A label whose text is ``""`` is not drawn. Returns the text of each label (``""`` for
    one drawn in an earlier label).
    """
    import meshcat.transformations as tf

    texts = merge_coincident(labels, merge) if merge > 0 else [t for t, _ in labels]
    for k, (text, (_, position)) in enumerate(zip(texts, labels)):
        if not text:
            continue  # drawn in the label of an earlier joint at the same point
        node = vis[f"{path}/label{k}"]
        node.window.send(TextSprite(node.path.lower(), text, size,
                                    font_size=110 if len(text) <= 2 else 80))
        node.set_transform(tf.translation_matrix(np.asarray(position, float)))
    return texts

"""The viewer's colour key: one colour per role, and the printed legend.

Colours are RGBA floats in [0, 1]. Failed joints (given with ``--failed`` or found by
``--worst F``) are red; critical joints (rho = 0 for one failure) are orange; the other
joints are blue; links are grey; the base is dark grey and the tool green.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Role:
    """A colour role of the viewer.

    Attributes:
        key: short identifier (``"failed"``, ``"critical"``, ...).
        name: colour name shown in the legend.
        rgba: RGBA colour, floats in [0, 1], shape (4,).
        meaning: what the colour marks.
    """

    key: str
    name: str
    rgba: tuple[float, float, float, float]
    meaning: str

    @property
    def hex(self) -> str:
        """The colour as ``#rrggbb`` (for the HTML legend)."""
        r, g, b = (round(255 * c) for c in self.rgba[:3])
        return f"#{r:02x}{g:02x}{b:02x}"

    @property
    def array(self) -> np.ndarray:
        """The colour as a float array of shape (4,) (Pinocchio's ``meshColor``)."""
        return np.array(self.rgba, dtype=float)


FAILED = Role("failed", "red", (0.86, 0.08, 0.08, 1.0), "failed (locked) joint or strut")
CRITICAL = Role(
    "critical", "orange", (1.0, 0.55, 0.0, 1.0), "critical: rho = 0 when it fails alone"
)
JOINT = Role("joint", "blue", (0.16, 0.38, 0.78, 1.0), "working joint or strut")
LINK = Role("link", "grey", (0.62, 0.64, 0.68, 1.0), "link")
BASE = Role("base", "dark grey", (0.25, 0.25, 0.28, 1.0), "base (attachment) markers")
TOOL = Role("tool", "green", (0.10, 0.65, 0.25, 1.0), "tool (tip frame) / platform points")

LABEL = Role("label", "black", (0.0, 0.0, 0.0, 1.0),
             "numbers: joint (Jacobian column) numbers; '1,2': joints whose origins coincide "
             "(one label)")

#: Every role, in legend order.
ROLES: tuple[Role, ...] = (FAILED, CRITICAL, JOINT, LINK, BASE, TOOL, LABEL)

#: Background gradient of the viewer (top, bottom), RGB floats.
BACKGROUND_TOP = (0.99, 0.99, 0.99)
BACKGROUND_BOTTOM = (0.86, 0.87, 0.89)


def role(key: str) -> Role:
    """The role with the given key.

    Raises:
        KeyError: no such role.
    """
    for r in ROLES:
        if r.key == key:
            return r
    raise KeyError(key)

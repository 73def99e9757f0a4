"""The stations of many traced curves, concatenated once for the passes that read them all.

The events (critical and singular points), the limit runs and the kernel's worst cases of
:func:`fault_tolerance.manifolds.component.build_components` each work on every station of
every curve at once; :class:`Stations` holds them in one array each, with each curve's rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.manifolds.continuation import Curve


@dataclass(frozen=True, eq=False)
class Stations:
    """Every station of curves 0..C-1, concatenated in curve order.

    Attributes:
        points: (K, n) the configurations (rad, m), on each curve's continuous sheet.
        tangents: (K, n) the unit tangents.
        arc: (K,) the arc length of each along its curve.
        offsets: (C + 1,) curve c's rows are offsets[c]:offsets[c + 1].
    """

    points: np.ndarray
    tangents: np.ndarray
    arc: np.ndarray
    offsets: np.ndarray

    @classmethod
    def of(cls, curves: list[Curve]) -> Stations:
        """The stations of ``curves`` (at least one)."""
        return cls(points=np.concatenate([cv.points for cv in curves]),
                   tangents=np.concatenate([cv.tangents for cv in curves]),
                   arc=np.concatenate([cv.arc for cv in curves]),
                   offsets=np.cumsum([0, *(cv.points.shape[0] for cv in curves)]))

    @property
    def owner(self) -> np.ndarray:
        """(K,) the curve of each station."""
        return np.repeat(np.arange(self.offsets.size - 1), np.diff(self.offsets))

    def of_curve(self, c: int) -> slice:
        """The rows of curve c."""
        return slice(int(self.offsets[c]), int(self.offsets[c + 1]))


__all__ = ["Stations"]

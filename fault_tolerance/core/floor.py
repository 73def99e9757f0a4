"""The dexterity floor: keep w(J) and sigma_min(J) above a minimum while maximizing rho.

rho is relative (w of the reduced Jacobian over w(J)), so a nearly singular arm loses
little *relative* dexterity because it has almost none: maximizing rho alone drives real
arms (Panda, xArm7, Baxter) next to singularities. A :class:`DexterityFloor` adds the
smooth constraints

    log w(J) >= log W            (d log w / dq_k = tr(J^+ dJ_k), exact)
    sigma_min(J) / S >= 1        (d sigma_min / dq_k = u^T dJ_k v)

to every local solve and discards screened configurations below them; the map counts, per
voxel, only the samples above W (``best_floor``). By default W is a fraction of a statistic
of a sample of the command's, which is scale free (a change of the task's length unit
scales both): ``DexterityFloor(None)`` asks for it and :meth:`DexterityFloor.resolve`
chooses it (:func:`default_floor` does both). The map takes :data:`DEFAULT_FLOOR_FRACTION`
times the median w(J) of its pilot sample; the search takes :data:`SEARCH_FLOOR_FRACTION`
times the largest w(J) of its screening sample (the robot's own best dexterity: the median
rule left the Panda and the xArm7 on the floor at condition numbers 100-120, see
docs/search.md). W = 0 and S = 0 give the paper's unconstrained problem.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.errors import InputError

__all__ = ["DEFAULT_FLOOR_FRACTION", "SEARCH_FLOOR_FRACTION", "DexterityFloor", "default_floor",
           "median_floor", "sample_floor"]

#: Default floor on w(J): this fraction of the median w(J) over the command's sample.
DEFAULT_FLOOR_FRACTION = 0.1
#: The search's default floor: this fraction of the largest w(J) of its screening sample.
SEARCH_FLOOR_FRACTION = 0.12
#: The prefix of :attr:`DexterityFloor.source` for a floor chosen by the default rule.
_DEFAULT = "default: "


@dataclass(frozen=True)
class DexterityFloor:
    """Minimum w(J) and sigma_min(J) (task units; 0 = no constraint).

    Attributes:
        min_manipulability: W, the minimum w(J) = sqrt(det(J J^T)); None asks for the
            default rule (:attr:`pending` until :meth:`resolve` chooses W).
        min_sigma: S, the minimum smallest singular value of J.
        source: how W was chosen: ``"given"``, ``"default"`` (pending) or ``"default:
            <fraction> x the median w(J), <median>, of <sample>"``.
    """

    min_manipulability: float | None = 0.0
    min_sigma: float = 0.0
    source: str = "given"

    def __post_init__(self) -> None:
        """Check the values."""
        if self.min_manipulability is None and self.source == "given":
            object.__setattr__(self, "source", "default")
        for name, v in (("min_manipulability", self.min_manipulability),
                        ("min_sigma", self.min_sigma)):
            if v is None and name == "min_manipulability":
                continue
            if isinstance(v, (bool, np.bool_)) or not isinstance(
                    v, (int, float, np.integer, np.floating)) or not (np.isfinite(v) and v >= 0):
                raise InputError(f"{name} must be a number >= 0, got {v!r}", parameter=name)
            object.__setattr__(self, name, float(v))

    @property
    def pending(self) -> bool:
        """True while W is to be chosen by the default rule (:meth:`resolve`)."""
        return self.min_manipulability is None

    @property
    def _w(self) -> float:
        """W of a resolved floor.

        Raises:
            InputError: the floor is still :attr:`pending` (:meth:`resolve` chooses W).
        """
        if self.min_manipulability is None:
            raise InputError("the default dexterity floor is not chosen yet: resolve() it "
                             "with the command's sample first", parameter="min_manipulability")
        return self.min_manipulability

    @property
    def rule(self) -> str:
        """How W was chosen, without the ``"default: "`` prefix (the map's ``floor_rule``)."""
        return self.source.removeprefix(_DEFAULT)

    def resolve(self, manipulability: np.ndarray, sample: str | None = None,
                fraction: float = DEFAULT_FLOOR_FRACTION,
                statistic: str = "median") -> DexterityFloor:
        """The floor with W chosen: itself when given, else ``fraction`` x a statistic of w(J).

        Args:
            manipulability: (B,) w(J) of the command's sample (NaN ignored).
            sample: what the sample is, for :attr:`source` (default ``"<count> screened
                configurations"``).
            fraction: the fraction of the statistic.
            statistic: ``"median"`` or ``"largest"`` (the sample's maximum).
        """
        if not self.pending:
            return self
        W, value, count = sample_floor(manipulability, fraction, statistic)
        what = f"{count} screened configurations" if sample is None else sample
        return DexterityFloor(
            min_manipulability=W, min_sigma=self.min_sigma,
            source=f"{_DEFAULT}{fraction:g} x the {statistic} w(J), {value:.4g}, of {what}",
        )

    @property
    def defaulted(self) -> bool:
        """True when W was chosen by a default rule (:meth:`resolve`), not given."""
        return self.source.startswith(_DEFAULT)

    @property
    def active(self) -> bool:
        """True when at least one bound is positive."""
        return self._w > 0 or self.min_sigma > 0

    def satisfied(self, manipulability: np.ndarray | float, sigma_min: np.ndarray | float,
                  slack: float = 0.0) -> np.ndarray:
        """Mask of the configurations with w >= W (1 - slack) and sigma_min >= S (1 - slack)."""
        w = np.asarray(manipulability, dtype=float)
        s = np.asarray(sigma_min, dtype=float)
        ok = np.isfinite(w) & np.isfinite(s)
        if self._w > 0:
            ok &= w >= self._w * (1.0 - slack)
        if self.min_sigma > 0:
            ok &= s >= self.min_sigma * (1.0 - slack)
        return ok

    def constraint_values(self, log_w: float, sigma: float) -> list[float]:
        """The floor constraints (each >= 0 when satisfied), in the order of the gradients."""
        out = []
        if self._w > 0:
            out.append(log_w - float(np.log(self._w)))
        if self.min_sigma > 0:
            out.append(sigma / self.min_sigma - 1.0)
        return out

    def constraint_gradients(self, log_w_grad: np.ndarray, sigma_grad: np.ndarray) -> list:
        """Gradients (n,) of :meth:`constraint_values`."""
        out = []
        if self._w > 0:
            out.append(np.asarray(log_w_grad, dtype=float))
        if self.min_sigma > 0:
            out.append(np.asarray(sigma_grad, dtype=float) / self.min_sigma)
        return out

    def constraints(self, ev: Any) -> tuple[np.ndarray, np.ndarray]:
        """The floor constraints at an evaluation (k,) and their Jacobian (k, n).

        ``ev`` has ``log_w``, ``log_w_grad``, ``sigma_min`` and ``sigma_grad`` (an
        :class:`~fault_tolerance.configsearch.evaluator.Evaluation`).
        """
        rows = self.constraint_gradients(ev.log_w_grad, ev.sigma_grad)
        return (np.array(self.constraint_values(ev.log_w, ev.sigma_min)),
                np.array(rows, dtype=float).reshape(len(rows), -1))

    def describe(self) -> str:
        """One line: the floor and where it comes from."""
        if not self.active:
            return "dexterity floor: none (the paper's unconstrained problem)"
        parts = []
        if self._w > 0:
            parts.append(f"w(J) >= {self._w:.4g}")
        if self.min_sigma > 0:
            parts.append(f"sigma_min(J) >= {self.min_sigma:.4g}")
        return f"dexterity floor: {' and '.join(parts)} ({self.source})"

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return {
            "min_manipulability": self._w,
            "min_sigma": self.min_sigma,
            "source": self.source,
        }


def sample_floor(manipulability: np.ndarray, fraction: float = DEFAULT_FLOOR_FRACTION,
                 statistic: str = "median") -> tuple[float, float, int]:
    """(W, value, count): ``fraction`` x the median (or largest) finite value of a w(J) sample.

    The statistic of an empty sample is 0 (no floor).

    Raises:
        InputError: an unknown statistic.
    """
    if statistic not in ("median", "largest"):
        raise InputError(f"unknown floor statistic {statistic!r}; valid: median, largest")
    w = np.asarray(manipulability, dtype=float)
    w = w[np.isfinite(w)]
    value = 0.0 if not w.size else float(np.median(w) if statistic == "median" else w.max())
    return fraction * value, value, int(w.size)


def median_floor(manipulability: np.ndarray, fraction: float = DEFAULT_FLOOR_FRACTION
                 ) -> tuple[float, float, int]:
    """(W, median, count): ``fraction`` x the median of the finite values of a w(J) sample.

    The median of an empty sample is 0 (no floor).
    """
    return sample_floor(manipulability, fraction, "median")


def default_floor(manipulability: np.ndarray, min_sigma: float = 0.0,
                  fraction: float = DEFAULT_FLOOR_FRACTION) -> DexterityFloor:
    """The default floor: ``fraction`` times the median w(J) of a screening sample.

    Args:
        manipulability: (B,) w(J) of the screened configurations (NaN ignored).
        min_sigma: S to keep (0 = none).
        fraction: the fraction of the median.
    """
    return DexterityFloor(None, float(min_sigma)).resolve(manipulability, fraction=fraction)

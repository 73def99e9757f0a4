"""The result of ``rank``: every candidate's measures, the ranking and the Pareto front."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.core.schema import document, level_dict, schema_name
from fault_tolerance.core.validate import short_int
from fault_tolerance.errors import InputError
from fault_tolerance.io.tables import check_table_output, write_table

SCHEMA = schema_name("rank")
#: Table formats :meth:`RankResult.write` understands, by suffix.
TABLE_SUFFIXES = (".csv", ".parquet")


@dataclass(frozen=True, eq=False)
class RankResult:
    """Global measures of the candidate robots of one optimal Jacobian.

    Candidate c is the arm whose joint k + 1 turns about column ``orders[c, k]`` of
    ``jacobian`` (columns multiplied by ``signs[c]`` first), realized as a standard DH table
    by :func:`fault_tolerance.dh_from_jacobian` (see :meth:`table`).

    Attributes:
        source: the source name.
        jacobian: (6, n) the cleaned line Jacobian.
        orders: (C, n) 0-based column orders.
        signs: (C, n) column signs (+-1).
        measure_names: names of the columns of ``measures`` (see
            :mod:`fault_tolerance.ranking.measures`).
        measures: (C, M) global measures.
        design_rho: (C, K) worst-case rho per f at the design point q = 0 of each
            realized arm (Pinocchio).
        design_error: (C,) max |rho_arm - rho_designed| over every subset of f <= K at
            q = 0.
        score_name: the measure the ranking sorts by (descending).
        pareto_axes: the two measures of the Pareto front (both maximized).
        ranking: (C,) candidate indices, best first.
        pareto: (C,) True for the candidates on the Pareto front.
        duplicates: (C,) generated candidates merged into each one as equivalent.
        generated: number of candidates generated before the equivalence dedupe.
        samples: joint-space samples per candidate.
        seed: the sampling seed.
        max_failures: K.
        bounds: (K,) bound (9) per f.
        tip_length: offset of the tip along the last axis of every realized arm.
        requested: the candidates to measure (``len(self)`` unless the time limit
            stopped the ranking: then the result holds the first ``len(self)`` of them).
        timed_out: the time limit stopped the ranking before every candidate was measured.
        twins: (C,) each candidate's reversed arm among the candidates, or -1
            (:func:`~fault_tolerance.ranking.candidates.reversed_twins`).
        ranks: (C,) each candidate's 1-based rank (a reversed pair shares one when
            ``grouped``).
        grouped: the score has the same distribution on a candidate and its reversed arm
            (w and rho measures), so reversed pairs are ranked as one group
            (:mod:`fault_tolerance.ranking.groups`).
        cannot_fail: the joints that cannot fail (``exclude_failures``), by the names of
            the DH tables: ``joint<c>`` turns about column c of the Jacobian.
        sample_block: samples per task; with ``samples`` and ``seed`` it fixes the samples
            (None: not recorded).
    """

    source: str
    jacobian: np.ndarray
    orders: np.ndarray
    signs: np.ndarray
    measure_names: tuple[str, ...]
    measures: np.ndarray
    design_rho: np.ndarray
    design_error: np.ndarray
    score_name: str
    pareto_axes: tuple[str, str]
    ranking: np.ndarray
    pareto: np.ndarray
    duplicates: np.ndarray
    generated: int
    samples: int
    seed: int
    max_failures: int
    bounds: np.ndarray
    tip_length: float = 0.0
    requested: int | None = None
    timed_out: bool = False
    twins: np.ndarray | None = None
    ranks: np.ndarray | None = None
    grouped: bool = False
    cannot_fail: tuple[str, ...] = ()
    sample_block: int | None = None

    def __len__(self) -> int:
        """Number of candidates."""
        return int(self.orders.shape[0])

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.orders.shape[1])

    def column(self, name: str) -> np.ndarray:
        """The (C,) values of one measure."""
        if name not in self.measure_names:
            raise InputError(f"unknown measure {name!r}; measures: {', '.join(self.measure_names)}")
        return self.measures[:, self.measure_names.index(name)]

    @property
    def score(self) -> np.ndarray:
        """(C,) the ranking score (the ``score_name`` measure)."""
        return self.column(self.score_name)

    def check_index(self, index: int, parameter: str = "index") -> int:
        """``index`` as an int in 0..C-1 (a candidate index), or InputError.

        ``parameter``: the name the message gives it (the command's ``view_index``).
        """
        if int(index) != index or not 0 <= index < len(self):
            raise InputError(f"{parameter} must be a candidate index in 0..{len(self) - 1}, "
                             f"got {short_int(index)}", parameter=parameter)
        return int(index)

    def order_text(self, index: int) -> str:
        """The 1-based column order of a candidate, '-' marking flipped columns: '1,-3,2'."""
        c = self.check_index(index)
        return ",".join(
            ("-" if self.signs[c, j] < 0 else "") + str(j + 1) for j in self.orders[c]
        )

    def table(self, index: int) -> Any:
        """The standard DH table (:class:`fault_tolerance.DHTable`) of candidate ``index``."""
        from fault_tolerance.design.realize import dh_from_jacobian
        from fault_tolerance.ranking.candidates import candidate_jacobian

        c = self.check_index(index)
        J = candidate_jacobian(self.jacobian, self.signs[c])
        return dh_from_jacobian(J, order=self.orders[c], tip_length=self.tip_length)

    def mechanism(self, index: int) -> Any:
        """The :class:`fault_tolerance.Mechanism` of candidate ``index``."""
        c = self.check_index(index)
        return self.table(c).mechanism(f"{self.source}-candidate{c}")

    def rows(self, top: int | None = None) -> list[dict]:
        """Table rows, best first: rank, index, order, on_pareto, measures, design check."""
        idx = self.ranking if top is None else self.ranking[: max(0, int(top))]
        out = []
        for r, c in enumerate(idx):
            twin = -1 if self.twins is None else int(self.twins[c])
            row: dict = {
                "rank": r + 1 if self.ranks is None else int(self.ranks[c]),
                "index": int(c),
                "order": self.order_text(int(c)),
                "pareto": bool(self.pareto[c]),
                "duplicates": int(self.duplicates[c]),
                "twin": twin,
            }
            row.update({k: float(v) for k, v in zip(self.measure_names, self.measures[c])})
            for f in range(self.max_failures):
                row[f"design_rho{f + 1}"] = float(self.design_rho[c, f])
            row["design_error"] = float(self.design_error[c])
            out.append(row)
        return out

    def table_metadata(self) -> dict[str, str]:
        """The metadata written with the candidate table: the settings behind its numbers.

        schema, source, samples, seed, score, and (stop 37's audit: two files of different
        settings could not be told apart, nor a partial one from a whole) max_failures,
        tip_length, excluded_joints (comma-separated), sample_block, grouped, candidates,
        requested and timed_out.
        """
        return {"schema": SCHEMA, "source": self.source, "samples": str(self.samples),
                "seed": str(self.seed), "score": self.score_name,
                "max_failures": str(self.max_failures), "tip_length": repr(self.tip_length),
                "excluded_joints": ",".join(self.cannot_fail),
                "sample_block": str(self.sample_block), "grouped": str(self.grouped).lower(),
                "candidates": str(len(self)),
                "requested": str(len(self) if self.requested is None else self.requested),
                "timed_out": str(self.timed_out).lower()}

    def tables(self) -> dict[str, dict[str, list]]:
        """``{"candidates": columns}``: every candidate, best first (the keys of :meth:`rows`)."""
        rows = self.rows()
        names = list(rows[0]) if rows else ["rank", "index", "order"]
        return {"candidates": {k: [row[k] for row in rows] for k in names}}

    def write(self, path: str | Path) -> Path:
        """Write the table of all candidates (best first) as CSV or Parquet, atomically."""
        p = check_table_output(path, TABLE_SUFFIXES)
        return write_table(p, self.tables()["candidates"], self.table_metadata())

    def design_report(self) -> Any:
        """:func:`fault_tolerance.analyze` of the best candidate's arm at q = 0 (or None).

        Its joints are named as in the DH tables (by column), and :attr:`cannot_fail` is
        left out of every failure, as in the ranking.
        """
        from fault_tolerance.core.analysis import analyze

        if not len(self):
            return None
        mech = self.mechanism(int(self.ranking[0]))
        return analyze(mech.jacobian(mech.q0), self.max_failures, mech.joint_names,
                       exclude=self.cannot_fail)

    def failure_levels(self, report: Any = None) -> list[dict]:
        """The ``failures`` levels: design point and sampled worst-case rho per f.

        Each has f, worst (the design-point worst rho, every candidate's), worst_joints (of
        the best candidate at q = 0), bound (9), and the best and median candidate means of
        the worst-case rho over the samples.
        """
        report = self.design_report() if report is None else report
        if report is None:
            return []
        out = []
        for lvl in report.levels:
            means = self.column(f"rho{lvl.f}_mean")
            out.append(level_dict(
                lvl.f, float(np.min(self.design_rho[:, lvl.f - 1])), lvl.worst_joints,
                float(self.bounds[lvl.f - 1]), best_mean=float(np.nanmax(means)),
                median_mean=float(np.nanmedian(means)),
            ))
        return out

    def to_document(self, top: int | None = 10, written: Sequence[str] = ()) -> dict:
        """The ``rank --json`` document: :meth:`to_dict` headed by ``schema`` and ``version``.

        ``written``: the files the command wrote (the ``written`` key).
        """
        return document("rank", {**self.to_dict(top), "written": list(written)})

    def to_dict(self, top: int | None = 10) -> dict:
        """JSON-ready summary: settings, the top candidates, the Pareto front."""
        front = [int(c) for c in self.ranking if self.pareto[c]]
        report = self.design_report()
        return {
            "source": self.source,
            "n": self.n,
            "candidates": len(self),
            "requested": len(self) if self.requested is None else self.requested,
            "timed_out": self.timed_out,
            "generated": self.generated,
            "samples": self.samples,
            "seed": self.seed,
            "sample_block": self.sample_block,
            "max_failures": self.max_failures,
            "bounds": self.bounds.tolist(),
            "score": self.score_name,
            "grouped": self.grouped,
            "excluded_joints": list(self.cannot_fail),
            "pareto_axes": list(self.pareto_axes),
            "design_check": float(np.max(self.design_error)) if len(self) else None,
            "joints": list(report.joint_names) if report is not None else [],
            "critical_joints": list(report.critical_joints) if report is not None else [],
            "failures": self.failure_levels(report),
            "top": self.rows(top),
            "pareto": [r for r in self.rows() if r["pareto"]] if front else [],
        }


__all__ = ["SCHEMA", "TABLE_SUFFIXES", "RankResult"]

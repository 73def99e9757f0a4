"""The ``path`` command's outputs: the JSON document and the two tables.

The document (``fault-tolerance/path/1``, docs/schema.md) holds the path, the settings,
one entry per method (plan, pseudoinverse, gradient) with its tolerated fraction, its
worst-case rho along the path as a failure level (f = 1, with bound (9)), the worst
events and the configurations, the tradeoff front and the recovery. ``--out FILE`` writes
the trajectory table to FILE (one row per method and station) and the event table to
FILE's stem + ``.events`` + suffix (one row per method, station and joint).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from fault_tolerance.core.analysis import bound
from fault_tolerance.core.numerics import first_worst
from fault_tolerance.core.schema import document, level_dict, schema_name
from fault_tolerance.io.tables import check_table_output, write_table


def _motion_dict(res: Any, mo: Any) -> dict:
    """One method's entry."""
    names = res.joint_names
    k = int(np.nanargmin(mo.worst)) if np.isfinite(mo.worst).any() else 0
    ev = mo.events
    rho = mo.rho1[k]
    finite = np.isfinite(rho)
    worst = ([names[int(np.flatnonzero(finite)[first_worst(rho[finite])])]] if finite.any()
             else None)
    level = level_dict(1, mo.min_rho, worst, bound(res.n, 1, 1), station=k)
    return {
        "method": mo.method, "tolerated": ev.fraction(),
        "tolerated_weighted": res.weighted_fraction(mo),
        "tolerated_events": int(ev.tolerated.sum()), "events": int(ev.tolerated.size),
        "tolerated_per_joint": {n: float(ev.tolerated[:, j].mean()) for j, n in
                                enumerate(names)},
        "reached": mo.reached, "stopped": mo.stopped or None,
        "largest_step": mo.largest_step, "failures": [level],
        "max_tip_jump": _max(ev.tip_jump), "max_speed_jump": _max(ev.speed_jump),
        "worst_events": mo.worst_events(names),
        "q": mo.q, "worst": mo.worst, "sigma_min": mo.sigma_min,
    }


def _max(a: np.ndarray) -> float | None:
    return float(np.nanmax(a)) if np.isfinite(a).any() else None


def _recovery_dict(res: Any, rec: Any) -> dict:
    names = res.joint_names
    return {"joint": names[rec.joint], "station": rec.station, "value": rec.value,
            "finished": rec.finished, "reached": rec.reached, "reason": rec.reason or None,
            "limit_joint": names[rec.limit_joint] if rec.limit_joint >= 0 else None,
            "s": rec.s, "qdot_planned": rec.qdot_planned, "qdot_recovery": rec.qdot_recovery,
            "tip_jump": rec.tip_jump, "q": rec.q}


def to_document(res: Any) -> dict:
    """The ``path --json`` document of a :class:`~fault_tolerance.paths.result.PathPlan`."""
    p = res.path
    n, m = res.n, res.n - 1
    return document("path", {
        "robot": res.mechanism, "joints": list(res.joint_names), "task": p.task,
        "n": n, "m": m, "r": n - m, "max_failures": 1, "length_scale": res.length_scale,
        "failures": _motion_dict(res, res.plan)["failures"],
        "path": {"kind": p.kind, "description": p.description, "stations": p.stations,
                 "s": p.s, "targets": p.values},
        "objective": res.objective, "max_step": res.max_step, "margin": res.margin,
        "limits": {"kind": res.limits, "lower": res.lower, "upper": res.upper},
        "failure_probability": res.probabilities, "nodes": res.nodes,
        "predicted_tolerated_events": res.predicted,
        "methods": [_motion_dict(res, mo) for mo in res.motions],
        "front": [{"floor": f.floor, "tolerated": f.tolerated, "min_rho": f.min_rho}
                  for f in res.front],
        "recovery": None if res.recovery is None else _recovery_dict(res, res.recovery),
        "timings": res.timings,
    })


def events_path(path: str | os.PathLike) -> Path:
    """Where ``--out FILE`` writes the event table: FILE's stem + ``.events`` + suffix."""
    p = Path(path)
    return p.with_name(p.stem + ".events" + p.suffix)


def check_outputs(path: str | os.PathLike) -> None:
    """Check both tables of ``--out`` before any work."""
    check_table_output(path)
    check_table_output(events_path(path))


def trajectory_columns(res: Any) -> dict:
    """One row per method and station: s, the target, q_j, qdot_j, worst rho, sigma_min."""
    K1 = res.path.stations
    cols: dict = {"method": [m.method for m in res.motions for _ in range(K1)],
                  "station": np.tile(np.arange(K1), len(res.motions)),
                  "s": np.tile(res.path.s, len(res.motions))}
    for c in range(res.path.values.shape[1]):
        cols[f"x{c + 1}"] = np.tile(res.path.values[:, c], len(res.motions))
    for j, name in enumerate(res.joint_names):
        cols[f"q_{name}"] = np.concatenate([m.q[:, j] for m in res.motions])
    for j, name in enumerate(res.joint_names):
        cols[f"qdot_{name}"] = np.concatenate([m.qdot[:, j] for m in res.motions])
    cols["worst_rho"] = np.concatenate([m.worst for m in res.motions])
    cols["sigma_min"] = np.concatenate([m.sigma_min for m in res.motions])
    return cols


def event_columns(res: Any) -> dict:
    """One row per method, station and joint: the event table of every method."""
    K1, n = res.path.stations, res.n
    mos = res.motions
    k, j = np.repeat(np.arange(K1), n), np.tile(np.arange(n), K1)
    names = np.array(res.joint_names, dtype=object)

    def col(attr: str) -> np.ndarray:
        return np.concatenate([getattr(m.events, attr)[k, j] for m in mos])

    limit = col("limit_joint")
    return {"method": [m.method for m in mos for _ in range(K1 * n)],
            "station": np.tile(k, len(mos)), "joint": list(np.tile(names[j], len(mos))),
            "tolerated": col("tolerated"), "reached": col("reached"),
            "reason": [str(r) for r in col("reason")],
            "limit_joint": [str(names[x]) if x >= 0 else "" for x in limit],
            "s_stop": col("s"), "tip_jump": col("tip_jump"),
            "tip_jump_angular": col("tip_jump_angular"), "speed_jump": col("speed_jump")}


def write_tables(res: Any, path: str | os.PathLike) -> tuple[Path, Path]:
    """Write the trajectory table to ``path`` and the event table beside it."""
    meta = {"robot": res.mechanism, "task": res.path.task, "objective": res.objective,
            "path": res.path.description, "schema": schema_name("path")}
    a = write_table(path, trajectory_columns(res), meta)
    b = write_table(events_path(path), event_columns(res), meta)
    return a, b


__all__ = ["check_outputs", "event_columns", "events_path", "to_document",
           "trajectory_columns", "write_tables"]

"""Compute the reference optimum of the Panda within its joint limits (long multi-start search).

Runs ``fault_tolerance.search`` on the Panda (7 arm joints, spatial task, one failure) with
many starts and writes robots/reference/panda_search.json: the best worst-case rho, the
configuration, the command, the date and the run statistics. The benchmark
(benchmarks/bench_search.py) checks that default-settings searches reach this value.

Usage:
    .venv/bin/python benchmarks/panda_reference.py [--starts 2000] [--seed 12345] [--out PATH]
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

import numpy as np

import fault_tolerance as ft

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=12345)
    parser.add_argument("--out", default=str(ROOT / "robots" / "reference" / "panda_search.json"))
    args = parser.parse_args(argv)
    mech = ft.load("panda")
    result = ft.search(mech, max_failures=1, starts=args.starts, seed=args.seed, progress=True)
    values = result.start_values[:, 0]
    best = result.level(1).worst
    command = (
        f".venv/bin/python benchmarks/panda_reference.py --starts {args.starts} --seed {args.seed}"
    )
    record = {
        "robot": "panda",
        "task": "spatial",
        "failures": 1,
        "within_limits": True,
        "worst_rho1": best,
        "worst_joints": list(result.level(1).worst_joints),
        "bound": result.level(1).bound,
        "joints": list(result.joint_names),
        "q": result.q.tolist(),
        "at_limits": list(result.at_limits),
        "starts": result.starts,
        "seed": args.seed,
        "evaluations": result.evaluations,
        "seconds": round(result.seconds, 2),
        "starts_within_1e-3": int(np.sum(values >= best - 1e-3)),
        "command": command,
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "version": ft.__version__,
    }
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    print(json.dumps({k: record[k] for k in ("worst_rho1", "starts", "starts_within_1e-3",
                                              "seconds", "q")}, indent=None))
    return 0


if __name__ == "__main__":
    sys.exit(main())

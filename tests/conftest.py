"""Shared fixtures: the paper's robots, a numpy column-deletion oracle, a CLI runner."""

from __future__ import annotations

import itertools
import os

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")


def rho_by_deletion(J: np.ndarray, failed) -> float:
    """Oracle: eq. (2), rho = w(J with columns removed) / w(J), by determinants."""
    keep = [k for k in range(J.shape[1]) if k not in set(failed)]
    Jr = J[:, keep]
    w = np.sqrt(np.linalg.det(J @ J.T))
    if Jr.shape[1] < J.shape[0]:
        return 0.0
    return float(np.sqrt(max(np.linalg.det(Jr @ Jr.T), 0.0)) / w)


def all_rho_by_deletion(J: np.ndarray, f: int) -> np.ndarray:
    """Oracle rho for every f-subset, lexicographic order."""
    return np.array([rho_by_deletion(J, c) for c in itertools.combinations(range(J.shape[1]), f)])


@pytest.fixture
def run_cli(capsys):
    """Run the CLI in-process; returns (exit code, stdout, stderr)."""
    from fault_tolerance.cli import main

    def _run(*argv: str):
        code = main(list(argv))
        out, err = capsys.readouterr()
        return code, out, err

    return _run

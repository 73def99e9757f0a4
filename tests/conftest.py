"""Shared fixtures: the paper's robots, a numpy column-deletion oracle, a CLI runner."""

from __future__ import annotations

import itertools
import os

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")
os.environ.setdefault("MPLBACKEND", "Agg")


def rz(t: float) -> np.ndarray:
    """Oracle: homogeneous rotation about z."""
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def rx(t: float) -> np.ndarray:
    """Oracle: homogeneous rotation about x."""
    c, s = np.cos(t), np.sin(t)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def tr(x: float, y: float, z: float) -> np.ndarray:
    """Oracle: homogeneous translation."""
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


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


# Robots loaded once per test session (loading the Panda with its meshes takes ~0.5 s).
# Mechanisms are frozen; tests must not change them.


@pytest.fixture(scope="session")
def panda():
    """example-robot-data's Panda, 7 arm joints, tip panda_hand_tcp, with its meshes."""
    import fault_tolerance as ft

    return ft.load("panda")


@pytest.fixture(scope="session")
def table2():
    """The paper's Table II 7R arm (DH)."""
    import fault_tolerance as ft

    return ft.load("table2-7r")


@pytest.fixture(scope="session")
def table4():
    """The paper's Table IV 8R arm (DH)."""
    import fault_tolerance as ft

    return ft.load("table4-8r")

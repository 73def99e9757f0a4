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


# One local Dask cluster per pytest process for the tests that need a running cluster (each
# LocalCluster start spawns two nannies and two workers: seconds of CPU). Tests using it are
# marked xdist_group("dask") so that under --dist loadgroup one worker runs them all and the
# cluster starts once. The engine's own start/close path keeps its own test (test_engine.py),
# and the killed-worker test its own cluster (it kills a worker and counts worker caches).


@pytest.fixture(scope="session")
def dask_cluster():
    """A ``fault_tolerance.engine.local_cluster(2)`` shared by the session's Dask tests."""
    pytest.importorskip("distributed")
    from fault_tolerance import engine

    cluster = engine.local_cluster(2)
    yield cluster
    cluster.close()


class _SessionClusterAddress(str):
    """The shared cluster's address standing in for a new LocalCluster; close() keeps it."""

    def close(self) -> None:
        pass


@pytest.fixture
def reuse_dask_cluster(dask_cluster, monkeypatch):
    """``workers=2`` (map_chunks and what calls it) runs on the shared cluster, not a new one."""
    from fault_tolerance import engine

    def local_cluster(workers: int):
        if workers != len(dask_cluster.scheduler_info["workers"]):
            raise AssertionError(f"the shared cluster has 2 workers, not {workers}")
        return _SessionClusterAddress(dask_cluster.scheduler_address)

    monkeypatch.setattr(engine, "local_cluster", local_cluster)
    return dask_cluster


@pytest.fixture(scope="session")
def load_robot():
    """``ft.load(name, geometry=False)`` once per session and name.

    Without the meshes a URDF robot loads in milliseconds (Baxter's meshes take ~2 s);
    kinematics and inertias are the same. Mechanisms are frozen; tests must not change them.
    """
    import fault_tolerance as ft

    cache: dict = {}

    def _load(name: str):
        if name not in cache:
            cache[name] = ft.load(name, geometry=False)
        return cache[name]

    return _load

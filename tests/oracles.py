"""Independent numpy oracles shared by the test modules: DH frames and rho by column deletion."""

from __future__ import annotations

import itertools

import numpy as np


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

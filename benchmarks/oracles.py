"""The column-deletion baseline shared by the benchmarks (eq. 2 of the paper, no shortcuts)."""

from __future__ import annotations

import itertools

import numpy as np


def naive_rho(J: np.ndarray, f: int) -> np.ndarray:
    """Eq. (2) for every f-subset (lexicographic): delete columns, det(Jr Jr^T) / det(J J^T)."""
    m, n = J.shape
    det_full = np.linalg.det(J @ J.T)
    out = []
    for failed in itertools.combinations(range(n), f):
        Jr = np.delete(J, failed, axis=1)
        if Jr.shape[1] < m:
            out.append(0.0)
            continue
        out.append(np.sqrt(max(np.linalg.det(Jr @ Jr.T), 0.0) / det_full))
    return np.array(out)

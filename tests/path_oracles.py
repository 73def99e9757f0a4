"""Closed-form oracles of the planar 3R with unit links (the built-in ``planar3r``).

With joint i locked at v the other two joints form a 2R arm:

- joint 1 locked: links 2 and 3 (1, 1) about the elbow e = (cos v, sin v): its workspace is
  the disc of radius 2 about e (the annulus [|l2 - l3|, l2 + l3] = [0, 2]);
- joint 2 locked: links 1 and 2 are one rigid link of length L = |1 + e^(iv)| from the base
  to joint 3, then link 3: the annulus [|L - 1|, L + 1] about the base;
- joint 3 locked: link 1, then links 2 and 3 as one link of length L = |1 + e^(iv)|: the
  annulus [|1 - L|, 1 + L] about the base.

Inside the open annulus the 2R arm's inverse kinematics has two branches (the sign of its
elbow angle) that never meet, so the locked arm follows a path continuously exactly when the
path stays strictly inside the annulus; with joint limits, the branch's joint values along
the path must also stay inside them (checked on a dense sampling of the path).
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2 * np.pi


def wrapped(a):
    """Angles wrapped to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + np.pi) % TWO_PI - np.pi


def locked_2r(i: int, v: float) -> tuple[np.ndarray, float, float, float]:
    """(annulus centre, inner radius, outer radius, L) of the 2R left by locking joint i at v."""
    L = abs(1 + np.exp(1j * v))
    if i == 0:
        return np.array([np.cos(v), np.sin(v)]), 0.0, 2.0, 1.0
    return np.zeros(2), abs(L - 1.0), L + 1.0, L


def segment_distances(c: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """(min, max) distance from c to the points of the segment [a, b]."""
    d = b - a
    t = np.clip(-(a - c) @ d / max(d @ d, 1e-300), 0.0, 1.0)
    return float(np.linalg.norm(a + t * d - c)), float(max(np.linalg.norm(a - c),
                                                           np.linalg.norm(b - c)))


def _ik_2r(x: np.ndarray, a1: float, a2: float, sign: float) -> tuple[np.ndarray, np.ndarray]:
    """(theta1, theta2) of a 2R arm (links a1, a2, base at 0) reaching points x (S, 2)."""
    r2 = np.einsum("si,si->s", x, x)
    c = np.clip((r2 - a1 * a1 - a2 * a2) / (2 * a1 * a2), -1.0, 1.0)
    t2 = sign * np.arccos(c)
    t1 = np.arctan2(x[:, 1], x[:, 0]) - np.arctan2(a2 * np.sin(t2), a1 + a2 * np.cos(t2))
    return t1, t2


def locked_joints(q: np.ndarray, i: int, x: np.ndarray) -> np.ndarray:
    """(S, 3) the locked arm's configurations reaching x (S, 2) on the branch of q (joint i)."""
    v = q[i]
    out = np.empty((x.shape[0], 3))
    out[:, i] = v
    if i == 0:
        e = np.array([np.cos(v), np.sin(v)])
        sign = np.sign(wrapped(q[2])) or 1.0
        t1, t2 = _ik_2r(x - e, 1.0, 1.0, sign)
        out[:, 1], out[:, 2] = t1 - v, t2
    elif i == 1:
        beta = np.angle(1 + np.exp(1j * v))
        L = abs(1 + np.exp(1j * v))
        sign = np.sign(wrapped(q[2] + v - beta)) or 1.0
        t1, t2 = _ik_2r(x, L, 1.0, sign)
        out[:, 0], out[:, 2] = t1 - beta, t2 - v + beta
    else:
        gamma = np.angle(1 + np.exp(1j * v))
        L = abs(1 + np.exp(1j * v))
        sign = np.sign(wrapped(q[1] + gamma)) or 1.0
        t1, t2 = _ik_2r(x, 1.0, L, sign)
        out[:, 0], out[:, 1] = t1, t2 - gamma
    return out


def event_oracle(Q: np.ndarray, X: np.ndarray, limit: float | None = None,
                 samples: int = 200) -> np.ndarray:
    """(K + 1, 3) True where event (i, k) of the motion Q (K + 1, 3) along X is tolerated.

    X (K + 1, 2) are the stations (the path is straight between them); ``limit``: every
    joint must stay in [-limit, limit] (wrapped), checked at ``samples`` points per segment.
    """
    K1 = X.shape[0]
    out = np.zeros((K1, 3), dtype=bool)
    u = np.linspace(0.0, 1.0, samples)
    for k in range(K1):
        for i in range(3):
            c, rin, rout, _ = locked_2r(i, Q[k, i])
            ok = rin < np.linalg.norm(X[k] - c) < rout
            for a, b in zip(X[k:-1], X[k + 1:]):
                lo, hi = segment_distances(c, a, b)
                if not (rin < lo and hi < rout):
                    ok = False
                    break
            if ok and limit is not None:
                pts = (X[k:-1, None, :] + u[None, :, None] * (X[k + 1:] - X[k:-1])[:, None, :])
                pts = np.vstack([X[k][None], pts.reshape(-1, 2)])
                ok = bool(np.all(np.abs(wrapped(locked_joints(Q[k], i, pts))) <= limit))
            out[k, i] = ok
    return out

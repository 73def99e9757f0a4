"""The task residual of one configuration, compiled: forward pass, e = f(q) - x, de/dq.

The arithmetic of :func:`fault_tolerance.robot.task.task_residuals` for one configuration
at a time (the manifold engine's predictor-corrector and inverse kinematics step curve by
curve, seed by seed): the chain's forward pass from :func:`fault_tolerance.robot.chain.
plan_arrays` (constant rotations carried along, plane rotations for joints about a
coordinate axis), the tip point's Jacobian in world axes in joint units, and the residual
of the task: position rows p - p*, orientation rows phi = log3(R R*^T) with the rows of J
multiplied by the inverse left Jacobian of SO(3), the planar angle wrapped. Tasks are
numbered as :data:`TASKS`. Also a small LU solve with partial pivoting (the corrector's
n x n systems) and the sign of a determinant.

Imports numba (see :mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from fault_tolerance.batch.numba_sigma import _JIT

#: Task spaces by number (the order of the compiled residual's ``task`` argument).
TASKS = ("spatial", "position", "orientation", "planar", "planar-position")


@njit(**_JIT)
def mat3(A, B, out):
    """Out = A B for 3 x 3 matrices (out must not be A or B): no BLAS call, no allocation."""
    for i in range(3):
        for j in range(3):
            out[i, j] = (A[i, 0] * B[0, j] + A[i, 1] * B[1, j]) + A[i, 2] * B[2, j]


@njit(inline="always", **_JIT)
def copy2(src, dst):
    """Dst[:, :] = src, element by element (no temporary).

    Code compiled without numba's runtime (:mod:`fault_tolerance.batch.numba_trace`) cannot
    allocate the temporary a slice assignment may need.
    """
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            dst[i, j] = src[i, j]


@njit(inline="always", **_JIT)
def pose(plan, tip, q, w):
    """Tip rotation R, position p, joint axes ax and origins org at q, into the work ``w``.

    ``tip`` is the constant rotation of the tip frame (:attr:`ChainPlan.tip_rotation`);
    ``w`` is :func:`work`'s tuple.
    """
    offsets, folds, has_fold, principal, signs, axes, revolute, columns, _ = plan
    R, T, K, p, ax, org = w[0], w[1], w[2], w[3], w[4], w[5]
    k = columns.shape[0]
    for i in range(3):
        p[i] = 0.0
        for j in range(3):
            R[i, j] = 1.0 if i == j else 0.0
    for st in range(k + 1):
        for j in range(3):
            v = offsets[st, j]
            if v != 0.0:
                for i in range(3):
                    p[i] += R[i, j] * v
        if st == k:
            mat3(R, tip, T)
            copy2(T, R)
            break
        if has_fold[st]:
            mat3(R, folds[st], T)
            copy2(T, R)
        kk = principal[st]
        for i in range(3):
            if kk >= 0:
                ax[st, i] = R[i, kk] * signs[st]
            else:
                ax[st, i] = (R[i, 0] * axes[st, 0] + R[i, 1] * axes[st, 1]) + R[i, 2] * axes[st, 2]
            org[st, i] = p[i]
        x = q[columns[st]]
        if not revolute[st]:
            for i in range(3):
                p[i] += ax[st, i] * x
            continue
        c, s = math.cos(x), math.sin(x)
        if kk >= 0:
            u, v = (kk + 1) % 3, (kk + 2) % 3
            if signs[st] < 0:
                s = -s
            for i in range(3):
                ru = R[i, u] * c + R[i, v] * s
                R[i, v] = R[i, v] * c - R[i, u] * s
                R[i, u] = ru
        else:
            a = axes[st]
            K[0, 0], K[0, 1], K[0, 2] = 0.0, -a[2], a[1]
            K[1, 0], K[1, 1], K[1, 2] = a[2], 0.0, -a[0]
            K[2, 0], K[2, 1], K[2, 2] = -a[1], a[0], 0.0
            mat3(R, K, T)  # R K
            for i in range(3):
                r0 = (T[i, 0] * K[0, 0] + T[i, 1] * K[1, 0]) + T[i, 2] * K[2, 0]
                r1 = (T[i, 0] * K[0, 1] + T[i, 1] * K[1, 1]) + T[i, 2] * K[2, 1]
                r2 = (T[i, 0] * K[0, 2] + T[i, 1] * K[1, 2]) + T[i, 2] * K[2, 2]
                R[i, 0] = R[i, 0] + T[i, 0] * s + r0 * (1.0 - c)
                R[i, 1] = R[i, 1] + T[i, 1] * s + r1 * (1.0 - c)
                R[i, 2] = R[i, 2] + T[i, 2] * s + r2 * (1.0 - c)


@njit(**_JIT)
def work(task, n):
    """The work arrays of one row's residual, corrector and solves (allocated once).

    0-8 the residual's (R, T, K, p, ax, org, phi, Jl, 3 x n); 9-10 an n x n LU (M, y);
    11-13 the corrector's system (A, rhs, dq); 14-16 residuals (e, e2) and J2; 17-21 the
    IK's (x, candidate q, A, and its LU M, y); 22-23 two n-vectors.
    """
    k = max(task[0][7].shape[0], 1)
    m = task[3].shape[0]
    return (np.empty((3, 3)), np.empty((3, 3)), np.empty((3, 3)), np.empty(3),
            np.empty((k, 3)), np.empty((k, 3)), np.empty(3), np.empty((3, 3)),
            np.empty((3, n)), np.empty((n, n)), np.empty(n), np.empty((n, n)), np.empty(n),
            np.empty(n), np.empty(m), np.empty(m), np.empty((m, n)), np.empty(m),
            np.empty(n), np.empty((m, m)), np.empty((m, m)), np.empty(m), np.empty(n),
            np.empty(n))


@njit(**_JIT)
def _log3(R, phi):
    """Phi = log3(R), |phi| in [0, pi], robust near pi (:func:`fault_tolerance.robot.task.log3`)."""
    c = min(max(0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0), -1.0), 1.0)
    w0, w1, w2 = R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]
    s = 0.5 * math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    theta = math.atan2(s, c)
    f = 0.5 + theta * theta / 12.0 if theta < 1e-6 else 0.5 * theta / s
    phi[0], phi[1], phi[2] = f * w0, f * w1, f * w2
    if c < -0.9:  # sin(theta) is small: the axis from the symmetric part
        k, best = 0, -np.inf
        for i in range(3):
            d = R[i, i] - c
            if d > best:
                k, best = i, d
        a0 = 0.5 * (R[0, k] + R[k, 0]) - (c if k == 0 else 0.0)
        a1 = 0.5 * (R[1, k] + R[k, 1]) - (c if k == 1 else 0.0)
        a2 = 0.5 * (R[2, k] + R[k, 2]) - (c if k == 2 else 0.0)
        norm = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
        sign = -1.0 if a0 * w0 + a1 * w1 + a2 * w2 < 0 else 1.0
        phi[0] = theta * sign * (a0 / norm)
        phi[1] = theta * sign * (a1 / norm)
        phi[2] = theta * sign * (a2 / norm)


@njit(**_JIT)
def _inverse_left_jacobian(phi, out):
    """Jl^-1(phi) (3, 3); the identity beyond 2.5 rad (:func:`.task.inverse_left_jacobian`)."""
    theta = math.sqrt(phi[0] ** 2 + phi[1] ** 2 + phi[2] ** 2)
    if theta < 1e-4:
        coef = 1.0 / 12.0 + theta * theta / 720.0
    else:
        coef = 1.0 / theta**2 - (1.0 + math.cos(theta)) / (2.0 * theta * math.sin(theta))
    x, y, z = phi[0], phi[1], phi[2]
    # S = skew(phi); S S = phi phi^T - |phi|^2 I
    S = ((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0))
    for i in range(3):
        for j in range(3):
            ss = (S[i][0] * S[0][j] + S[i][1] * S[1][j]) + S[i][2] * S[2][j]
            out[i, j] = ((1.0 if i == j else 0.0) - 0.5 * S[i][j]) + coef * ss
    if theta > 2.5:
        for i in range(3):
            for j in range(3):
                out[i, j] = 1.0 if i == j else 0.0


@njit(inline="always", **_JIT)
def residual(plan, tip, task, rows, q, tp, tR, tang, e, J, w):
    """E = f(q) - x (m,) and de/dq (m, n) of one configuration and its target (tp, tR, tang)."""
    k = plan[7].shape[0]
    pose(plan, tip, q, w)
    R, T, p, ax, org, phi, Jl, B3 = w[0], w[1], w[3], w[4], w[5], w[6], w[7], w[8]
    m = rows.shape[0]
    for r in range(m):
        for j in range(J.shape[1]):
            J[r, j] = 0.0
    for st in range(k):
        col = plan[7][st]
        rev = plan[6][st]
        l0, l1, l2 = p[0] - org[st, 0], p[1] - org[st, 1], p[2] - org[st, 2]
        for r in range(m):
            src = rows[r]
            if src >= 3:
                J[r, col] = ax[st, src - 3] if rev else 0.0
            elif not rev:
                J[r, col] = ax[st, src]
            elif src == 0:
                J[r, col] = ax[st, 1] * l2 - ax[st, 2] * l1
            elif src == 1:
                J[r, col] = ax[st, 2] * l0 - ax[st, 0] * l2
            else:
                J[r, col] = ax[st, 0] * l1 - ax[st, 1] * l0
    if task == 1 or task == 4:  # position, planar-position
        for r in range(m):
            e[r] = p[r] - tp[r]
        return
    if task == 3:  # planar: x, y and the wrapped angle about z
        e[0], e[1] = p[0] - tp[0], p[1] - tp[1]
        angle = math.atan2(R[1, 0], R[0, 0]) - tang
        e[2] = (angle + np.pi) % (2.0 * np.pi) - np.pi
        return
    mat3(R, tR.T, T)
    _log3(T, phi)
    _inverse_left_jacobian(phi, Jl)
    rot = 3 if task == 0 else 0
    n = J.shape[1]
    for i in range(3):
        for j in range(n):
            B3[i, j] = (Jl[i, 0] * J[rot, j] + Jl[i, 1] * J[rot + 1, j]) + Jl[i, 2] * J[rot + 2, j]
    for i in range(3):
        for j in range(n):
            J[rot + i, j] = B3[i, j]
    if task == 0:
        for i in range(3):
            e[i] = p[i] - tp[i]
    for i in range(3):
        e[rot + i] = phi[i]


@njit(**_JIT)
def lu_solve(A, b, x, M, y):
    """X = A^-1 b by Gaussian elimination with partial pivoting (in the work M (n, n), y (n,)).

    Returns the sign of det(A) (0 where a pivot is exactly 0: x is then meaningless).
    """
    n = A.shape[0]
    copy2(A, M)
    for i in range(n):
        y[i] = b[i]
    sign = 1.0
    for k in range(n):
        piv, best = k, abs(M[k, k])
        for i in range(k + 1, n):
            if abs(M[i, k]) > best:
                piv, best = i, abs(M[i, k])
        if best == 0.0:
            return 0.0
        if piv != k:
            for j in range(n):
                M[k, j], M[piv, j] = M[piv, j], M[k, j]
            y[k], y[piv] = y[piv], y[k]
            sign = -sign
        if M[k, k] < 0:
            sign = -sign
        for i in range(k + 1, n):
            f = M[i, k] / M[k, k]
            for j in range(k + 1, n):
                M[i, j] -= f * M[k, j]
            y[i] -= f * y[k]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for j in range(i + 1, n):
            s -= M[i, j] * x[j]
        x[i] = s / M[i, i]
    return sign

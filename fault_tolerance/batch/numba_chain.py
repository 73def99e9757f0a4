"""The fused kernel's front: a serial chain's Jacobians built block by block, compiled.

The forward pass of :meth:`fault_tolerance.robot.chain.Chain.forward` (its
:class:`~fault_tolerance.robot.chain.ChainPlan`: constant rotations carried along, plane
rotations of two columns for joints about a coordinate axis) and the task rows of
``local_world_aligned`` Jacobians, on :data:`~fault_tolerance.batch.numba_kernel.LANES`
configurations at a time, written straight into the kernel's work array: no Jacobian
stack is ever stored. The chain arrives as plain arrays (:func:`fault_tolerance.robot.
chain.plan_arrays` packs them from the ``pin.Model``'s own placements).

Imports numba (see :mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from fault_tolerance.batch.numba_kernel import _JIT


@njit(**_JIT)
def _offset(p, R, off, nb):
    """P += R v for a constant v (its zero components skipped, as the numpy pass)."""
    for j in range(3):
        v = off[j]
        if v != 0.0:
            for i in range(3):
                for b in range(nb):
                    p[i, b] += R[i, j, b] * v


@njit(**_JIT)
def _fold(R, D, T, nb):
    """R <- R D (a constant rotation folded into the running product); T is work space."""
    for i in range(3):
        for k in range(3):
            for b in range(nb):
                s = 0.0
                for j in range(3):
                    s += R[i, j, b] * D[j, k]
                T[i, k, b] = s
    R[:, :, :nb] = T[:, :, :nb]


@njit(**_JIT)
def _turn(R, axis, c, s, T, nb):
    """T <- R Rot(axis, q) = R + R K s + R K^2 (1 - c) for an axis off the coordinate axes."""
    K = np.zeros((3, 3))
    K[0, 1], K[0, 2], K[1, 2] = -axis[2], axis[1], -axis[0]
    K[1, 0], K[2, 0], K[2, 1] = axis[2], -axis[1], axis[0]
    for i in range(3):
        for b in range(nb):
            rk0 = (R[i, 0, b] * K[0, 0] + R[i, 1, b] * K[1, 0]) + R[i, 2, b] * K[2, 0]
            rk1 = (R[i, 0, b] * K[0, 1] + R[i, 1, b] * K[1, 1]) + R[i, 2, b] * K[2, 1]
            rk2 = (R[i, 0, b] * K[0, 2] + R[i, 1, b] * K[1, 2]) + R[i, 2, b] * K[2, 2]
            for k in range(3):
                rkk = rk0 if k == 0 else (rk1 if k == 1 else rk2)
                sq = (rk0 * K[0, k] + rk1 * K[1, k]) + rk2 * K[2, k]
                T[i, k, b] = (R[i, k, b] + rkk * s[b]) + sq * (1.0 - c[b])


@njit(**_JIT)
def chain_block(plan, cs, sn, qT, lo, nb, rows, scale, W, R, p, ax, org, T):
    """The Jacobians of configurations lo .. lo + nb - 1 into W (m, n, L); tip p (3, L).

    ``plan`` is the tuple of :func:`fault_tolerance.robot.chain.plan_arrays`; ``cs``, ``sn``
    (n, B) are cos q and sin q (:func:`fault_tolerance.robot.chain.cos_sin`), ``qT`` (n, B)
    the joint values, ``scale`` (n,) the column factors.
    """
    offsets, folds, has_fold, principal, signs, axes, revolute, columns, _ = plan
    k = columns.shape[0]
    for i in range(3):
        for j in range(3):
            for b in range(nb):
                R[i, j, b] = 1.0 if i == j else 0.0
        p[i, :nb] = 0.0
    for st in range(k):
        _offset(p, R, offsets[st], nb)
        if has_fold[st]:
            _fold(R, folds[st], T, nb)
        col = columns[st]
        kk = principal[st]
        for i in range(3):
            for b in range(nb):
                if kk >= 0:
                    ax[st, i, b] = R[i, kk, b] * signs[st]
                else:
                    ax[st, i, b] = (R[i, 0, b] * axes[st, 0] + R[i, 1, b] * axes[st, 1]) \
                        + R[i, 2, b] * axes[st, 2]
                org[st, i, b] = p[i, b]
        if not revolute[st]:
            for i in range(3):
                for b in range(nb):
                    p[i, b] = p[i, b] + ax[st, i, b] * qT[col, lo + b]
        elif kk >= 0:
            u, v = (kk + 1) % 3, (kk + 2) % 3
            for i in range(3):
                for b in range(nb):
                    c = cs[col, lo + b]
                    s = sn[col, lo + b] if signs[st] > 0 else -sn[col, lo + b]
                    ru = R[i, u, b] * c
                    ru += R[i, v, b] * s
                    rv = R[i, v, b] * c
                    rv -= R[i, u, b] * s
                    R[i, v, b] = rv
                    R[i, u, b] = ru
        else:
            _turn(R, axes[st], cs[col, lo:lo + nb], sn[col, lo:lo + nb], T, nb)
            R[:, :, :nb] = T[:, :, :nb]
    _offset(p, R, offsets[k], nb)
    _rows(revolute, columns, rows, scale, nb, p, ax, org, W)

@njit(**_JIT)
def _rows(revolute, columns, rows, scale, nb, p, ax, org, W):
    """The task rows of the Jacobians (local_world_aligned) into W (m, n, L).

    From the joints' world axes ``ax``, origins ``org`` and the tip ``p``; columns of
    joints off the chain are 0.
    """
    k = columns.shape[0]
    m = rows.shape[0]
    W[:, :, :nb] = 0.0
    for st in range(k):
        col = columns[st]
        f = scale[col]
        for r in range(m):
            src = rows[r]
            for b in range(nb):
                a0, a1, a2 = ax[st, 0, b], ax[st, 1, b], ax[st, 2, b]
                if not revolute[st]:
                    v = ax[st, src, b] if src < 3 else 0.0
                elif src >= 3:
                    v = ax[st, src - 3, b]
                else:
                    l0 = p[0, b] - org[st, 0, b]
                    l1 = p[1, b] - org[st, 1, b]
                    l2 = p[2, b] - org[st, 2, b]
                    if src == 0:
                        v = a1 * l2 - a2 * l1
                    elif src == 1:
                        v = a2 * l0 - a0 * l2
                    else:
                        v = a0 * l1 - a1 * l0
                W[r, col, b] = v * f

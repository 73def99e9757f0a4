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
from fault_tolerance.batch.numba_trig import cos_sin_lanes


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
    _copy(T, R, nb)


@njit(**_JIT)
def _copy(T, R, nb):
    """R[:, :, :nb] = T[:, :, :nb] as lane loops (a slice assignment copies element-wise)."""
    for i in range(3):
        for k in range(3):
            for b in range(nb):
                R[i, k, b] = T[i, k, b]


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
def _block_values(qs, lo, nb, qb):
    """qb[j, b] = qs[lo + b, j]: the block's joint values with the lanes innermost.

    From a C view of the block's rows (``qs[lo + b, j]`` would check each index for
    numba's negative-index wraparound).
    """
    rows = qs[lo:lo + nb]
    for j in range(qs.shape[1]):
        for b in range(nb):
            qb[j, b] = rows[b, j]


@njit(**_JIT)
def _axis(R, kk, sign, axis, out, nb):
    """The joint's world axis into out (3, L): sign R[:, kk] (kk >= 0), else R axis."""
    if kk >= 0:
        for i in range(3):
            for b in range(nb):
                out[i, b] = R[i, kk, b] * sign
        return
    a0, a1, a2 = axis[0], axis[1], axis[2]
    for i in range(3):
        for b in range(nb):
            out[i, b] = (R[i, 0, b] * a0 + R[i, 1, b] * a1) + R[i, 2, b] * a2


@njit(**_JIT)
def _plane(R, u, v, cs, nb):
    """R[:, u], R[:, v] <- the plane rotation of the two columns by (c, s) = ``cs``."""
    for i in range(3):
        for b in range(nb):
            c = cs[0, b]
            s = cs[1, b]
            ru = R[i, u, b] * c
            ru += R[i, v, b] * s
            rv = R[i, v, b] * c
            rv -= R[i, u, b] * s
            R[i, v, b] = rv
            R[i, u, b] = ru


@njit(**_JIT)
def chain_block(plan, qs, lo, nb, rows, scale, W, R, p, ax, org, T, cs, qb):
    """The Jacobians of configurations lo .. lo + nb - 1 into W (m, n, L); tip p (3, L).

    ``plan`` is the tuple of :func:`fault_tolerance.robot.chain.plan_arrays`; ``qs`` (B, n)
    the joint values (cos q and sin q on the lanes: :mod:`.numba_trig`), ``scale`` (n,) the
    column factors, ``cs`` (2, L) and ``qb`` (n, L) work space.
    """
    offsets, folds, has_fold, principal, signs, axes, revolute, columns, _ = plan
    k = columns.shape[0]
    _block_values(qs, lo, nb, qb)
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
        _axis(R, kk, signs[st], axes[st], ax[st], nb)
        o = org[st]
        for i in range(3):
            for b in range(nb):
                o[i, b] = p[i, b]
        if not revolute[st]:
            qc = qb[col]
            for i in range(3):
                for b in range(nb):
                    p[i, b] = p[i, b] + ax[st, i, b] * qc[b]
        elif kk >= 0:
            cos_sin_lanes(qb[col], nb, signs[st], cs)
            _plane(R, (kk + 1) % 3, (kk + 2) % 3, cs, nb)
        else:
            cos_sin_lanes(qb[col], nb, 1.0, cs)
            _turn(R, axes[st], cs[0], cs[1], T, nb)
            _copy(T, R, nb)
    _offset(p, R, offsets[k], nb)
    _rows(revolute, columns, rows, scale, nb, p, ax, org, W)


@njit(**_JIT)
def _rows(revolute, columns, rows, scale, nb, p, ax, org, W):
    """The task rows of the Jacobians (local_world_aligned) into W (m, n, L).

    From the joints' world axes ``ax``, origins ``org`` and the tip ``p``; columns of
    joints off the chain are 0. Every case (prismatic, angular row, linear row) is a
    branch-free loop over the lanes of its own.
    """
    k = columns.shape[0]
    m = rows.shape[0]
    W[:, :, :nb] = 0.0
    for st in range(k):
        col = columns[st]
        f = scale[col]
        for r in range(m):
            src = rows[r]
            if not revolute[st] or src >= 3:
                if revolute[st] or src < 3:
                    a = src - 3 if revolute[st] else src
                    for b in range(nb):
                        W[r, col, b] = ax[st, a, b] * f
                continue
            u, v = (src + 1) % 3, (src + 2) % 3
            for b in range(nb):  # (a x (p - o))_src = a_u l_v - a_v l_u
                lu = p[u, b] - org[st, u, b]
                lv = p[v, b] - org[st, v, b]
                W[r, col, b] = (ax[st, u, b] * lv - ax[st, v, b] * lu) * f

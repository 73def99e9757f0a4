"""The one compiled entry point: Jacobians (a stack, or a chain's) -> the kernel's outputs.

Every compiled entry point is a compilation of its own (about 20 s on the two-core
machine, once per installation, cached on disk), so the stack kernel and the chain
kernel are one function: :func:`fused`. Imports numba (see
:mod:`fault_tolerance.batch.numba_kernel`).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from fault_tolerance.batch.numba_chain import chain_block
from fault_tolerance.batch.numba_deletion import deletion_work
from fault_tolerance.batch.numba_kernel import _JIT, LANES, _work, kernel_block, stack_block
from fault_tolerance.batch.numba_sigma import sigma_drain, sigma_queue


@njit(**_JIT)
def _group(J, plan, qs, rows, scale, K, sv, sub2, sub3, g, per, worst, which, rho1,
           sigma, w, flag, tips, post):
    """Blocks g * per .. (g + 1) * per - 1 (one thread's share), from J or from the chain."""
    n = J.shape[2] if J.shape[0] else plan[8]
    m = rows.shape[0]
    k = plan[7].shape[0]
    B = worst.shape[0]
    blocks = (B + LANES - 1) // LANES
    work = _work(m, n, K)
    dwork = deletion_work(m if post.shape[0] else 1, n if post.shape[0] else 1)
    W = np.empty((m, n, LANES))
    R = np.empty((3, 3, LANES))
    T = np.empty((3, 3, LANES))
    p = np.empty((3, LANES))
    ax = np.empty((max(k, 1), 3, LANES))
    org = np.empty((max(k, 1), 3, LANES))
    cs = np.empty((2, LANES))
    qb = np.empty((n, LANES))
    queue = sigma_queue()
    for blk in range(g * per, min(blocks, (g + 1) * per)):
        lo = blk * LANES
        nb = min(LANES, B - lo)
        if J.shape[0]:
            stack_block(J, lo, nb, W)
        else:
            chain_block(plan, qs, lo, nb, rows, scale, W, R, p, ax, org, T, cs, qb)
            if tips.shape[0]:
                tb = tips[lo:lo + nb]
                for i in range(3):
                    for b in range(nb):
                        tb[b, i] = p[i, b]
        kernel_block(W, nb, lo, K, sv, sub2, sub3, work, worst, which, rho1, sigma, w, flag,
                     post, dwork, queue)
    if sv:
        sigma_drain(queue, m, flag, sigma, work[8:20])


@njit(parallel=True, **_JIT)
def fused(J, plan, qs, rows, scale, K, sv, sub2, sub3, groups, worst, which, rho1,
          sigma, w, flag, tips, post):
    """The kernel on B members (the rows of the outputs), threaded over ``groups``.

    The Jacobians are J (B, m, n) when it has members, else the chain's (``plan`` of
    :func:`fault_tolerance.robot.chain.plan_arrays`; ``qs`` (B, n) the configurations;
    ``rows`` the task rows, ``scale`` the column factors). ``tips`` (B, 3)
    receives the tip positions when it has rows, ``post`` (B, n) sigma_min(J_-i) of every
    deleted column when it has rows.
    """
    B = worst.shape[0]
    per = ((B + LANES - 1) // LANES + groups - 1) // groups
    for g in prange(groups):
        _group(J, plan, qs, rows, scale, K, sv, sub2, sub3, g, per, worst, which, rho1,
               sigma, w, flag, tips, post)

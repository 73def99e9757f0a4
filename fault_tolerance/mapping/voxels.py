"""The workspace map: tip positions binned into cubic voxels (squares for a planar task).

A voxel is the cube ``[i, i + 1) * size`` on each axis, named by one int64 key that packs
its integer coordinates. Per voxel: the number of samples, of regular samples, the best
(largest) and the sum of the worst-case rho_1, and the best rho_1 among the samples whose
w(J) is at least the dexterity floor. All combine exactly across chunks: counts and
maxima in any order, the sums in chunk order.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fault_tolerance.errors import InputError

#: Offset and span of one packed voxel coordinate (21 bits each: +-2^20 voxels per axis).
_OFFSET = 1 << 20
_SPAN = 1 << 21


def voxel_keys(points: np.ndarray, size: float) -> np.ndarray:
    """Packed int64 keys of the voxels holding (B, d) points (d = 2 or 3), metres.

    Raises:
        InputError: a point outside the +-2^20 voxels per axis that a key holds (the voxel
            is too small for the workspace, or the tip is not finite): clipping them into
            the boundary voxels merged samples without a word.
    """
    pts = np.asarray(points, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        cells = np.floor(pts / size)
    if cells.size and not np.all((cells >= -_OFFSET) & (cells < _OFFSET)):
        reach = float(np.nanmax(np.abs(np.where(np.isfinite(pts), pts, np.nan)), initial=0.0))
        if not np.all(np.isfinite(pts)):
            raise InputError("the tip positions are not finite (link lengths too large for "
                             "double precision?); no workspace map can bin them")
        raise InputError(
            f"voxel = {size:g} m is too small for this workspace: tip coordinates reach "
            f"{reach:.4g} m, {reach / size:.3g} cells from the origin, and a map holds "
            f"{_OFFSET:,} cells each way per axis; use voxel >= {2 * reach / _OFFSET:.2g} "
            "(twice what these samples need)", parameter="voxel")
    idx = cells.astype(np.int64) + _OFFSET
    key = np.zeros(idx.shape[0], dtype=np.int64)
    for k in range(idx.shape[1]):
        key = key * _SPAN + idx[:, k]
    return key


def voxel_centers(keys: np.ndarray, size: float, dims: int) -> np.ndarray:
    """(V, dims) centres (metres) of the voxels named by ``keys``."""
    rest = np.asarray(keys, dtype=np.int64).copy()
    out = np.empty((rest.size, dims))
    for k in range(dims - 1, -1, -1):
        out[:, k] = (rest % _SPAN - _OFFSET + 0.5) * size
        rest //= _SPAN
    return out


@dataclass(frozen=True, eq=False)
class VoxelStats:
    """Per-voxel partial statistics, voxels sorted by key.

    Attributes:
        keys: (V,) packed voxel keys, ascending.
        count: (V,) samples in the voxel.
        regular: (V,) regular (non-singular) samples.
        best: (V,) largest worst-case rho_1 (NaN if no regular sample).
        rho_sum: (V,) sum of the worst-case rho_1 of the regular samples.
        best_floor: (V,) largest worst-case rho_1 among the regular samples with w(J) at
            least the floor (NaN if none).
    """

    keys: np.ndarray
    count: np.ndarray
    regular: np.ndarray
    best: np.ndarray
    rho_sum: np.ndarray
    best_floor: np.ndarray

    def merge(self, other: VoxelStats) -> VoxelStats:
        """Union of two voxel tables (``self`` first: the sums are added in that order)."""
        keys = np.concatenate([self.keys, other.keys])
        uniq, inv = np.unique(keys, return_inverse=True)
        V = uniq.size

        def summed(name: str) -> np.ndarray:
            vals = np.concatenate([getattr(self, name), getattr(other, name)])
            out = np.zeros(V, dtype=vals.dtype)
            np.add.at(out, inv, vals)  # at most two terms per voxel, self's first
            return out

        def maxed(name: str) -> np.ndarray:
            out = np.full(V, np.nan)
            np.fmax.at(out, inv, np.concatenate([getattr(self, name), getattr(other, name)]))
            return out

        return VoxelStats(
            keys=uniq,
            count=summed("count"),
            regular=summed("regular"),
            best=maxed("best"),
            rho_sum=summed("rho_sum"),
            best_floor=maxed("best_floor"),
        )


def _group_max(values: np.ndarray, order: np.ndarray, starts: np.ndarray) -> np.ndarray:
    vals = np.where(np.isnan(values), -np.inf, values)[order]
    out = np.maximum.reduceat(vals, starts) if vals.size else vals
    return np.where(np.isinf(out), np.nan, out)


def voxel_stats(
    points: np.ndarray, rho1: np.ndarray, w: np.ndarray, floor: float, size: float
) -> VoxelStats:
    """Bin one chunk: tip points (B, d), worst-case rho_1 (B,) (NaN where singular), w (B,)."""
    keys = voxel_keys(points, size)
    uniq, inv = np.unique(keys, return_inverse=True)
    V = uniq.size
    ok = ~np.isnan(rho1)
    rho = np.where(ok, rho1, 0.0)
    order = np.argsort(inv, kind="stable")
    starts = np.searchsorted(inv[order], np.arange(V))
    floored = np.where(ok & (w >= floor), rho1, np.nan)
    return VoxelStats(
        keys=uniq,
        count=np.bincount(inv, minlength=V).astype(np.int64),
        regular=np.bincount(inv, weights=ok, minlength=V).astype(np.int64),
        best=_group_max(rho1, order, starts),
        rho_sum=np.bincount(inv, weights=rho, minlength=V),
        best_floor=_group_max(floored, order, starts),
    )


def empty_voxels() -> VoxelStats:
    """A table with no voxel."""
    z = np.zeros(0)
    return VoxelStats(np.zeros(0, np.int64), z.astype(np.int64), z.astype(np.int64), z, z, z)

"""Task targets and the task residual: what "the tip reaches x" means for each task space.

A target is a point of the mechanism's task space (:data:`TASK_ROWS` of
:mod:`fault_tolerance.robot.mechanism`): a tip pose (``spatial``), a tip position
(``position``), a tip orientation (``orientation``), a planar pose (``planar``: x, y and
the rotation about z) or a planar position (``planar-position``). The residual
e(q) = f(q) - x is written in the rows of the task Jacobian (tip point, world axes), so
that Newton's method on e uses the Jacobian the analysis uses:

- position rows: p(q) - p* (metres);
- orientation rows: phi = log3(R(q) R*^T), the rotation from the target to the tip in
  world axes (radians), whose derivative is Jl^-1(phi) omega (the inverse left Jacobian
  of SO(3)); the planar angle row: the wrapped angle difference.

Everything is batched over configurations (B, n) and targets (B, ...).
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np

from fault_tolerance.errors import InputError
from fault_tolerance.robot.mechanism import Mechanism

#: Target forms accepted per task: number of values -> what they mean.
TARGET_FORMS: dict[str, dict[int, str]] = {
    "spatial": {
        6: "x,y,z,roll,pitch,yaw (m, rad; R = Rz(yaw) Ry(pitch) Rx(roll))",
        7: "x,y,z,qx,qy,qz,qw (m; unit quaternion, scalar last)",
        16: "a 4x4 homogeneous matrix, row by row",
    },
    "position": {3: "x,y,z (m)"},
    "orientation": {
        3: "roll,pitch,yaw (rad)",
        4: "qx,qy,qz,qw (unit quaternion, scalar last)",
        9: "a 3x3 rotation matrix, row by row",
    },
    "planar": {3: "x,y,theta (m, rad)"},
    "planar-position": {2: "x,y (m)"},
}


@dataclass(frozen=True, eq=False)
class TaskTargets:
    """B targets of one task space.

    Attributes:
        task: the task space (a key of :data:`TARGET_FORMS`).
        positions: (B, 3) target tip positions (zeros where the task has none), metres.
        rotations: (B, 3, 3) target tip rotations (identity where the task has none).
        angles: (B,) planar target angles (radians; zeros unless ``task == "planar"``).
        values: (B, k) the numbers as given.
    """

    task: str
    positions: np.ndarray
    rotations: np.ndarray
    angles: np.ndarray
    values: np.ndarray

    def __len__(self) -> int:
        """Number of targets."""
        return int(self.positions.shape[0])

    def take(self, index: Any) -> TaskTargets:
        """The targets at ``index`` (an index array or slice), as a new :class:`TaskTargets`."""
        return TaskTargets(self.task, self.positions[index], self.rotations[index],
                           self.angles[index], self.values[index])

    def describe(self, b: int = 0) -> str:
        """Target ``b`` as the comma-separated numbers it was given as."""
        return ",".join(f"{v:g}" for v in self.values[b])


def _rpy(values: np.ndarray) -> np.ndarray:
    """(B, 3) roll, pitch, yaw -> (B, 3, 3) rotations Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = np.cos(values[:, 0]), np.sin(values[:, 0])
    cp, sp = np.cos(values[:, 1]), np.sin(values[:, 1])
    cy, sy = np.cos(values[:, 2]), np.sin(values[:, 2])
    R = np.empty((values.shape[0], 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    R[:, 1, 0], R[:, 1, 1], R[:, 1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    R[:, 2, 0], R[:, 2, 1], R[:, 2, 2] = -sp, cp * sr, cp * cr
    return R


#: How far from a rotation a typed target's rotation part may be (a unit quaternion's norm,
#: or R R^T - I): values typed to 4 digits (0.7071) are within it; the target is then made an
#: exact rotation (the quaternion normalized, the matrix its nearest rotation).
ROTATION_TOL = 1e-3


def _quaternion(values: np.ndarray) -> np.ndarray:
    """(B, 4) x, y, z, w unit quaternions (normalized) -> (B, 3, 3) rotations."""
    norm = np.linalg.norm(values, axis=1)
    if np.any(np.abs(norm - 1.0) > ROTATION_TOL):
        raise InputError(f"a quaternion target must have unit norm (qx,qy,qz,qw) to "
                         f"{ROTATION_TOL:g}, got norms {np.round(norm, 6).tolist()[:3]}",
                         parameter="target")
    x, y, z, w = (values / norm[:, None]).T
    R = np.empty((values.shape[0], 3, 3))
    R[:, 0] = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], 1)
    R[:, 1] = np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], 1)
    R[:, 2] = np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], 1)
    return R


def _rotation_matrix(values: np.ndarray, rows: str) -> np.ndarray:
    """(B, 9) rotation matrices row by row, checked, each made its nearest rotation.

    Orthonormal with det +1 to :data:`ROTATION_TOL`; the nearest rotation is the polar factor.
    """
    R = values.reshape(-1, 3, 3)
    err = np.abs(np.einsum("bij,bkj->bik", R, R) - np.eye(3)).max(axis=(1, 2))
    if np.any(err > ROTATION_TOL) or np.any(np.linalg.det(R) < 0):
        raise InputError(f"the rotation part of a {rows} target must be a rotation matrix "
                         f"(orthonormal to {ROTATION_TOL:g}, determinant +1); the largest "
                         f"|R R^T - I| is {float(err.max()):.3g}", parameter="target")
    U, _, Vt = np.linalg.svd(R)
    return U @ Vt


#: What the task-level functions need, and what a constant Jacobian can do instead.
SERIAL_ARM = ("a serial arm (a URDF, a DH table or a robot name); the rho of a strut table "
              "or a Jacobian is the same at every pose: analyze gives it")


def task_targets(mech: Mechanism, values: Any) -> TaskTargets:
    """Parse targets of ``mech``'s task: (k,) one target, or (B, k) many.

    The forms of :data:`TARGET_FORMS` (e.g. a pose as 6 numbers x,y,z,roll,pitch,yaw, as 7
    numbers x,y,z,qx,qy,qz,qw, or as a 4x4 matrix of 16 numbers).

    Raises:
        InputError: a mechanism without kinematics, a task without a target form, the
            wrong number of values (naming the accepted forms) or non-finite values.
    """
    if not mech.has_kinematics:
        raise InputError(f"{mech.name} ({mech.source}) has a constant Jacobian: it has no "
                         "task coordinates to reach; targets, paths and self-motions need "
                         f"{SERIAL_ARM}", parameter="target")
    forms = TARGET_FORMS.get(mech.task)
    if forms is None:  # pragma: no cover - every task of TASK_ROWS has a form
        raise InputError(f"no target form for the task {mech.task!r}", parameter="target")
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as e:
        raise InputError(f"a target must be numbers, got {values!r}", parameter="target") from e
    if arr.shape[-2:] == (4, 4) and arr.ndim in (2, 3) and 16 in forms:
        arr = arr.reshape(-1, 16)  # one 4x4 matrix or a stack of them
    arr = np.atleast_2d(arr)
    if arr.ndim != 2 or arr.shape[1] not in forms:
        accepted = "; ".join(f"{k} numbers: {v}" for k, v in forms.items())
        got = arr.shape[-1] if arr.ndim else 0
        raise InputError(f"a {mech.task} target takes {accepted}; got {got} numbers",
                         parameter="target")
    if not np.all(np.isfinite(arr)):
        raise InputError("target values must be finite", parameter="target")
    B, k = arr.shape
    positions, rotations, angles = np.zeros((B, 3)), np.tile(np.eye(3), (B, 1, 1)), np.zeros(B)
    if mech.task == "spatial":
        positions = arr[:, :3].copy() if k != 16 else arr.reshape(B, 4, 4)[:, :3, 3].copy()
        if k == 6:
            rotations = _rpy(arr[:, 3:6])
        elif k == 7:
            rotations = _quaternion(arr[:, 3:7])
        else:
            H = arr.reshape(B, 4, 4)
            if np.any(np.abs(H[:, 3] - [0, 0, 0, 1]) > 1e-12):
                raise InputError("the last row of a 4x4 target must be 0,0,0,1",
                                 parameter="target")
            rotations = _rotation_matrix(H[:, :3, :3].reshape(B, 9), "4x4")
    elif mech.task == "position":
        positions = arr.copy()
    elif mech.task == "orientation":
        rotations = {3: _rpy, 4: _quaternion}[k](arr) if k != 9 else _rotation_matrix(arr, "3x3")
    elif mech.task == "planar":
        positions[:, :2], angles = arr[:, :2], arr[:, 2].copy()
    else:  # planar-position
        positions[:, :2] = arr
    return TaskTargets(mech.task, positions, rotations, angles, arr.copy())


def log3(R: np.ndarray) -> np.ndarray:
    """Rotation vectors phi (B, 3) of rotations R (B, 3, 3), |phi| in [0, pi]; robust near pi."""
    tr = np.einsum("bii->b", R)
    c = np.clip(0.5 * (tr - 1.0), -1.0, 1.0)
    w = np.stack([R[:, 2, 1] - R[:, 1, 2], R[:, 0, 2] - R[:, 2, 0], R[:, 1, 0] - R[:, 0, 1]], 1)
    s = 0.5 * np.linalg.norm(w, axis=1)
    theta = np.arctan2(s, c)
    small = theta < 1e-6
    factor = np.where(small, 0.5 + theta**2 / 12.0, 0.5 * theta / np.where(small, 1.0, s))
    phi = factor[:, None] * w
    near_pi = c < -0.9
    if near_pi.any():  # sin(theta) is small: read the axis from the symmetric part
        Rn = R[near_pi]
        S = 0.5 * (Rn + np.swapaxes(Rn, 1, 2)) - c[near_pi, None, None] * np.eye(3)
        k = np.argmax(np.einsum("bii->bi", S), axis=1)
        axis = S[np.arange(k.size), :, k]
        axis /= np.linalg.norm(axis, axis=1, keepdims=True)
        sign = np.sign(np.einsum("bi,bi->b", axis, w[near_pi]))
        sign[sign == 0] = 1.0
        phi[near_pi] = (theta[near_pi] * sign)[:, None] * axis
    return phi


def _skew(v: np.ndarray) -> np.ndarray:
    """(B, 3) -> (B, 3, 3) cross-product matrices."""
    S = np.zeros((v.shape[0], 3, 3))
    S[:, 0, 1], S[:, 0, 2], S[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
    S[:, 1, 0], S[:, 2, 0], S[:, 2, 1] = v[:, 2], -v[:, 1], v[:, 0]
    return S


def inverse_left_jacobian(phi: np.ndarray) -> np.ndarray:
    """Jl^-1(phi) (B, 3, 3): d phi/dt = Jl^-1(phi) omega, phi = log3(R R*^T), omega in world axes.

    Beyond 2.5 rad (where the series is ill-conditioned and Newton is far from converged
    anyway) the identity is used.
    """
    theta = np.linalg.norm(phi, axis=1)
    S = _skew(phi)
    safe = np.where(theta < 1e-4, 1.0, theta)
    coef = np.where(theta < 1e-4, 1.0 / 12.0 + theta**2 / 720.0,
                    1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * np.sin(safe)))
    out = np.eye(3) - 0.5 * S + coef[:, None, None] * (S @ S)
    far = theta > 2.5
    out[far] = np.eye(3)
    return out


#: Task spaces in the order of the compiled residual's task number
#: (:data:`fault_tolerance.batch.numba_task.TASKS`).
TASK_NUMBERS = {name: i for i, name in enumerate(
    ("spatial", "position", "orientation", "planar", "planar-position"))}


def compiled_task(mech: Mechanism) -> tuple | None:
    """The compiled residual's constants of ``mech`` (plan, tip rotation, task, rows), or None.

    None when the manifold engine runs in numpy (:func:`fault_tolerance.batch.compiled.
    engine_compiled`) or the mechanism has no vectorized chain.
    """
    from fault_tolerance.batch import compiled

    if not mech.has_kinematics or mech.chain is None or not compiled.engine_compiled():
        return None
    task = _TASKS.get(mech)
    if task is None:
        chain = mech.chain
        plan = (*(compiled._arg(a, a.dtype) for a in chain.arrays[:8]), int(chain.arrays[8]))
        task = (plan, compiled._arg(chain.plan.tip_rotation), TASK_NUMBERS[mech.task],
                np.array(mech.task_rows, dtype=np.int64))
        _TASKS[mech] = task
    return task


#: :func:`compiled_task`'s tuples, one per mechanism (a mechanism is immutable; the engine
#: asks ~6 times per target).
_TASKS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def target_rows(targets: TaskTargets, B: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(positions (B, 3), rotations (B, 3, 3), angles (B,)) of B rows (one target broadcast).

    C-contiguous, writable float arrays (the compiled engine's argument types).
    """
    return (_rows(targets.positions, (B, 3)), _rows(targets.rotations, (B, 3, 3)),
            _rows(targets.angles, (B,)))


def _rows(a: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``a`` broadcast to ``shape`` as a C-contiguous, writable float array.

    ``a`` itself when it is one already (the engine asks ~10 times per target).
    """
    if (a.shape == shape and a.dtype == np.float64 and a.flags.c_contiguous
            and a.flags.writeable):
        return a
    return np.ascontiguousarray(np.broadcast_to(a, shape), dtype=float)


def task_residuals(
    mech: Mechanism, qs: np.ndarray, targets: TaskTargets, method: str | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The residual e = f(q) - x (B, m) and its derivative de/dq (B, m, n) of B pairs.

    Row b pairs configuration ``qs[b]`` with target ``targets`` row b (one target is
    broadcast to every configuration). Units: metres for positions, radians for angles.
    Compiled (:mod:`fault_tolerance.batch.numba_task`) when the manifold engine is and
    ``method`` is None; ``method`` ("chain", "pinocchio") forces the numpy reference.
    """
    plan = compiled_task(mech) if method is None else None
    if plan is not None:
        return _compiled_residuals(plan, mech, qs, targets)
    R, p, J = mech.tip_kinematics(qs, method=method)
    B = R.shape[0]
    tgt_p = np.broadcast_to(targets.positions, (B, 3))
    task = mech.task
    if task == "position":
        return p - tgt_p, J
    if task == "planar-position":
        return p[:, :2] - tgt_p[:, :2], J
    if task == "planar":
        angle = np.arctan2(R[:, 1, 0], R[:, 0, 0]) - np.broadcast_to(targets.angles, (B,))
        e = np.column_stack([p[:, :2] - tgt_p[:, :2], (angle + np.pi) % (2 * np.pi) - np.pi])
        return e, J
    tgt_R = np.broadcast_to(targets.rotations, (B, 3, 3))
    phi = log3(R @ np.swapaxes(tgt_R, 1, 2))
    Jr = J.copy()
    rot = slice(3, 6) if task == "spatial" else slice(0, 3)
    Jr[:, rot] = inverse_left_jacobian(phi) @ J[:, rot]
    if task == "spatial":
        return np.concatenate([p - tgt_p, phi], axis=1), Jr
    return phi, Jr


def _compiled_residuals(task: tuple, mech: Mechanism, qs: np.ndarray,
                        targets: TaskTargets) -> tuple[np.ndarray, np.ndarray]:
    """:func:`task_residuals` by the compiled residual."""
    return compiled_residuals(task, mech.check_qs(qs), targets)


def compiled_residuals(task: tuple, qs: np.ndarray,
                       targets: TaskTargets) -> tuple[np.ndarray, np.ndarray]:
    """The residual (B, m) and its Jacobian (B, m, n) of rows qs (B, n), compiled.

    By the compiled residual of ``task`` (:func:`compiled_task`; m its task rows), the
    targets by row (one is broadcast).
    """
    from fault_tolerance.batch import compiled

    arr = compiled._arg(qs)
    B, n = arr.shape
    m = task[3].shape[0]
    e, J = np.empty((B, m)), np.empty((B, m, n))
    if B:
        compiled.trace_kernels()[0].residual_batch(task, *target_rows(targets, B), arr, e, J)
    return e, J


def exp3(phi: np.ndarray) -> np.ndarray:
    """Rotations (B, 3, 3) of rotation vectors phi (B, 3) (Rodrigues' formula).

    The inverse of :func:`log3`.
    """
    theta = np.linalg.norm(phi, axis=1)
    small = theta < 1e-8
    safe = np.where(small, 1.0, theta)
    a = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    S = _skew(phi)
    return np.eye(3) + a[:, None, None] * S + b[:, None, None] * (S @ S)


def target_numbers(task: str, p: np.ndarray, R: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Targets (B, k) in the first form of ``task`` from positions, rotations and angles.

    From positions (B, 3), rotations (B, 3, 3) and planar angles (B,): the numbers
    :func:`task_targets` reads back to the same targets. spatial: x, y, z, roll, pitch,
    yaw; position: x, y, z; orientation: roll, pitch, yaw; planar: x, y, theta;
    planar-position: x, y.
    """
    def rpy() -> np.ndarray:
        pitch = np.arctan2(-R[:, 2, 0], np.hypot(R[:, 0, 0], R[:, 1, 0]))
        return np.column_stack([np.arctan2(R[:, 2, 1], R[:, 2, 2]), pitch,
                                np.arctan2(R[:, 1, 0], R[:, 0, 0])])

    return {
        "spatial": lambda: np.column_stack([p, rpy()]),
        "position": lambda: p.copy(),
        "orientation": rpy,
        "planar": lambda: np.column_stack([p[:, :2], angle]),
        "planar-position": lambda: p[:, :2].copy(),
    }[task]()


def task_coordinates(mech: Mechanism, qs: Any) -> np.ndarray:
    """The task coordinates (B, k) of configurations in the first target form of the task.

    spatial: x, y, z, roll, pitch, yaw; position: x, y, z; orientation: roll, pitch, yaw;
    planar: x, y, theta; planar-position: x, y. The inverse of :func:`task_targets`.
    """
    R, p, _ = mech.tip_kinematics(qs)
    return target_numbers(mech.task, p, R, np.arctan2(R[:, 1, 0], R[:, 0, 0]))

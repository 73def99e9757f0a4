"""Analytic derivatives of the relative manipulability index with respect to the joints.

rho_S^2 is the principal minor det(P_N[S, S]) of the null-space projector P_N = I - J^+ J
(eqs. 3-5 of Roberts et al. 2008). With dJ_k = dJ/dq_k from Pinocchio's kinematic Hessian
(central differences of Pinocchio's Jacobian for models with mimic joints, which the Hessian
does not support),

    dP_N/dq_k = -(B_k + B_k^T),   B_k = J^+ dJ_k P_N,

and Jacobi's formula gives d det(A_S) = tr(adj(A_S) dA_S) for each f-subset S, with the
adjugate of the (f, f) block A_S by cofactors (:func:`fault_tolerance.core.minors.adjugate`,
well defined also where rho_S = 0, unlike det(A) A^-1). rho^2 is smooth wherever
J has full rank, so the search works with rho^2; :func:`rho_gradient` divides by 2 rho
where rho > 0. :func:`pose_error_jacobian` differentiates the tip-pose error log6 for the
pose-holding search.

Pitfall (pin 4.1): ``getFrameKinematicHessian`` returns a C-contiguous (6, nv, nv) array
holding Eigen's column-major data; ``H = Hr.reshape(-1).reshape(Hr.shape, order="F")``
gives H[:, j, k] = dJ[:, j]/dq_k.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fault_tolerance.core.analysis import null_space
from fault_tolerance.core.minors import adjugate, principal_minors
from fault_tolerance.core.numerics import rho_from_minors, smooth_squares
from fault_tolerance.core.subsets import subsets
from fault_tolerance.core.validate import (
    bounded_slices,
    check_max_failures,
    check_mechanism,
    check_problem_size,
    check_subsets,
)
from fault_tolerance.errors import InputError, SingularConfigurationError
from fault_tolerance.robot.mechanism import Mechanism, reference_frame


def _require_kinematics(mech: Mechanism) -> None:
    if not mech.has_kinematics:
        raise InputError(
            f"{mech.name} ({mech.source}) has a constant Jacobian; it has no joint derivatives"
        )


def jacobian_derivative(
    mech: Mechanism, q: Any = None, reference: str = "local_world_aligned"
) -> tuple[np.ndarray, np.ndarray]:
    """The task Jacobian and its derivative with respect to the analyzed joints.

    Args:
        mech: a mechanism with a Pinocchio model.
        q: analyzed joint values (n,), radians or metres; None means ``mech.q0``.
        reference: ``"local_world_aligned"`` (default, as :meth:`Mechanism.jacobian`),
            ``"world"`` or ``"local"``.

    Returns:
        ``(J, dJ)``: J of shape (m, n) equal to ``mech.jacobian(q, reference)``, and dJ of
        shape (m, n, n) with ``dJ[:, j, k] = dJ[:, j] / dq_k``.
    """
    import pinocchio as pin

    _require_kinematics(mech)
    rf = reference_frame(reference)
    model, data = mech.model, mech.data
    full = mech.configuration(q)
    pin.computeJointJacobians(model, data, full)
    J6 = pin.getFrameJacobian(model, data, mech.frame_id, rf)
    rows = np.asarray(mech.task_rows)
    cols = mech.v_indices
    J = np.array(J6[np.ix_(rows, cols)])
    if _hessian_supported(model):
        pin.computeJointKinematicHessians(model, data, full)
        Hr = pin.getFrameKinematicHessian(model, data, mech.frame_id, rf)
        # Eigen column-major data in a C-contiguous array: reinterpret (module docstring).
        H = np.asarray(Hr).reshape(-1).reshape(Hr.shape, order="F")
        dJ = np.array(H[np.ix_(rows, cols, cols)])
    else:
        dJ = _jacobian_derivative_fd(mech, full, rf)[np.ix_(rows, cols, cols)]
    scale = mech.column_scale
    if scale is not None:  # prismatic columns in units of the length scale (q stays in m)
        J *= scale
        dJ *= scale[None, :, None]
    return J, dJ


#: Joint types ``computeJointKinematicHessians`` rejects (pin 3: "does not support Joint
#: Mimic"): their models get the central-difference derivative of
#: :func:`_jacobian_derivative_fd`.
_NO_HESSIAN = ("JointModelMimic",)
#: Step (rad or m) of :func:`_jacobian_derivative_fd`: about eps^(1/3), which balances the
#: O(h^2) truncation and the O(eps / h) rounding (~1e-10 relative error).
_FD_STEP = 6e-6


def _hessian_supported(model: Any) -> bool:
    return not any(j.shortname().startswith(_NO_HESSIAN) for j in model.joints)


def _jacobian_derivative_fd(mech: Mechanism, full: np.ndarray, rf: Any) -> np.ndarray:
    """(6, nv, nv) frame-Jacobian derivative by central differences along each velocity.

    For models whose joints Pinocchio's kinematic Hessian does not support (mimic joints:
    a mimic's column follows its primary joint). Each step moves the configuration with
    ``pin.integrate`` (any joint type), so ``H[:, :, k] = (J(q + h e_k) - J(q - h e_k)) / 2h``.
    """
    import pinocchio as pin

    model, data = mech.model, mech.data
    H = np.empty((6, model.nv, model.nv))
    for k in range(model.nv):
        dv = np.zeros(model.nv)
        dv[k] = _FD_STEP
        side = []
        for sign in (1.0, -1.0):
            qk = pin.integrate(model, full, sign * dv)
            pin.computeJointJacobians(model, data, qk)
            side.append(np.array(pin.getFrameJacobian(model, data, mech.frame_id, rf)))
        H[:, :, k] = (side[0] - side[1]) / (2.0 * _FD_STEP)
    pin.computeJointJacobians(model, data, full)  # leave data at q, as the analytic path
    return H


def projector_derivative(J: np.ndarray, dJ: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The null-space projector P_N of J and its derivative.

    Args:
        J: full-rank (m, n) Jacobian.
        dJ: (m, n, p) derivative, ``dJ[:, :, k] = dJ/dx_k``.

    Returns:
        ``(P, dP)``: P of shape (n, n) and dP of shape (p, n, n), ``dP[k] = dP/dx_k``
        (derivative first, so that ``dP[k]`` is a contiguous matrix).

    Raises:
        SingularConfigurationError: J loses rank.
    """
    N = null_space(J)
    P = N @ N.T
    try:
        Jpinv = np.linalg.solve(J @ J.T, J).T  # J^+ = J^T (J J^T)^-1, (n, m)
    except np.linalg.LinAlgError as e:
        s = np.linalg.svd(J, compute_uv=False)
        raise SingularConfigurationError(int(np.sum(s > 0)) - 1, J.shape[0], np.sort(s)[:3]) from e
    B = Jpinv @ np.moveaxis(dJ, -1, 0) @ P  # (p, n, n): J^+ dJ_k P_N
    dP = -(B + np.swapaxes(B, -1, -2))
    return P, dP


def minor_gradient(
    P: np.ndarray, dP: np.ndarray, f: int, idx: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Principal minors of P for all f-subsets and their derivatives (Jacobi's formula).

    Args:
        P: (n, n) symmetric matrix (the null-space projector).
        dP: (p, n, n) derivative of P (``dP[k] = dP/dx_k``).
        f: subset size (>= 1).
        idx: optional (C, f) subsets; default all (see :func:`fault_tolerance.subsets`).

    Returns:
        ``(minors, grad)`` of shapes (C,) and (C, p).
    """
    n = P.shape[0]
    if idx is None:
        idx = subsets(n, f)
    minors = principal_minors(P, f, idx)
    if f == 1:
        i = idx[:, 0]
        return minors, dP[:, i, i].T.copy()
    # the (p, C, f, f) derivatives in slices of subsets (bounded memory, same bits)
    grad = np.empty((idx.shape[0], dP.shape[0]))
    for sl in bounded_slices(idx.shape[0], 8 * f * f * (2 * dP.shape[0] + 2)):
        rows, cols = idx[sl, :, None], idx[sl, None, :]
        adj = adjugate(P[rows, cols])  # (S, f, f)
        dA = dP[:, rows, cols]  # (p, S, f, f)
        grad[sl] = (dA * adj[None]).sum(axis=(-1, -2)).T
    return minors, grad


def rho_squared_gradient(
    J: np.ndarray, dJ: np.ndarray, f: int, idx: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """rho^2 for all f-subsets and its gradient, from a Jacobian and its derivative.

    Args:
        J: full-rank (m, n) Jacobian.
        dJ: (m, n, p) derivative of J with respect to p variables.
        f: number of failed joints.
        idx: optional (C, f) subsets (default: all, lexicographic).

    Returns:
        ``(rho2, grad)``: shapes (C,) and (C, p). For f > r, rho^2 = 0 and the gradient is 0.
        rho^2 is :func:`~fault_tolerance.core.numerics.smooth_squares` of the minors (the
        optimizers' rule: continuous, the noise below MINOR_EPS kept), not the reporting
        rule of :func:`~fault_tolerance.core.numerics.clip_squares`.
    """
    m, n = J.shape
    if idx is None:
        check_problem_size(n, m, f, parameter="f")
        idx = subsets(n, f)
    if f > n - m:
        return np.zeros(idx.shape[0]), np.zeros((idx.shape[0], dJ.shape[-1]))
    P, dP = projector_derivative(J, dJ)
    minors, grad = minor_gradient(P, dP, f, idx)
    return smooth_squares(minors), grad


def log_manipulability_gradient(J: np.ndarray, dJ: np.ndarray) -> tuple[float, np.ndarray]:
    """The log manipulability log w(J) = log det(J J^T) / 2 and its gradient.

    d log det(J J^T) / dx_k = 2 tr(J^+ dJ_k) (Jacobi's formula with d(J J^T) = dJ J^T + J
    dJ^T), so d log w / dx_k = tr(J^+ dJ_k) with J^+ = J^T (J J^T)^-1.

    Args:
        J: full-rank (m, n) Jacobian.
        dJ: (m, n, p) derivative, ``dJ[:, :, k] = dJ/dx_k``.

    Returns:
        ``(log_w, grad)``: a float and shape (p,). ``log_w`` is -inf (gradient 0) where
        J J^T is singular.
    """
    A = J @ J.T
    sign, logdet = np.linalg.slogdet(A)
    if sign <= 0 or not np.isfinite(logdet):
        return -np.inf, np.zeros(dJ.shape[-1])
    Jpinv = np.linalg.solve(A, J).T  # (n, m)
    grad = np.einsum("ji,ijk->k", Jpinv, dJ)
    return 0.5 * float(logdet), grad


def sigma_min_gradient(J: np.ndarray, dJ: np.ndarray) -> tuple[float, np.ndarray]:
    """The smallest singular value sigma_m of J (m <= n) and its gradient u^T dJ_k v.

    The derivative of a simple singular value sigma = u^T J v is u^T dJ v; where sigma_m
    is repeated it is a one-sided (sub)gradient.

    Args:
        J: (m, n) Jacobian, m <= n.
        dJ: (m, n, p) derivative.

    Returns:
        ``(sigma_min, grad)``: a float and shape (p,).
    """
    U, s, Vt = np.linalg.svd(J)
    m = J.shape[0]
    u, v = U[:, m - 1], Vt[m - 1]
    return float(s[m - 1]), np.einsum("i,ijk,j->k", u, dJ, v)


def rho_squared_jacobian(
    mech: Mechanism, q: Any, f: int, idx: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """rho^2 of all f-subsets of a mechanism at q, and d(rho^2)/dq.

    Args:
        mech: a mechanism with a Pinocchio model.
        q: joint values (n,), radians or metres.
        f: number of failed joints.
        idx: optional (C, f) subsets.

    Returns:
        ``(rho2, grad)`` of shapes (C,) and (C, n).

    Raises:
        InputError: f not in 1..n, or ``idx`` not (C, f) distinct column indices.
    """
    f = check_max_failures(f, mech.n, parameter="f")
    if idx is not None:
        idx = check_subsets(idx, mech.n, f)
    J, dJ = jacobian_derivative(mech, q)
    return rho_squared_gradient(J, dJ, f, idx)


def rho_gradient(
    mech: Mechanism, q: Any, f: int, idx: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The rho of all f-subsets of a mechanism at q, and d rho / dq (analytic).

    Args:
        mech: a mechanism with a Pinocchio model.
        q: joint values (n,), radians or metres.
        f: number of failed joints.
        idx: optional (C, f) subsets.

    Returns:
        ``(rho, grad)`` of shapes (C,) and (C, n); rho by the reporting rule
        (:func:`~fault_tolerance.core.numerics.rho_from_minors`: 0 or at least ZERO_TOL),
        and rows where rho = 0 (rho is not differentiable there) are NaN.

    Raises:
        InputError: ``mech`` not a Mechanism, f not in 1..n, or ``idx`` not (C, f) distinct
            column indices.
    """
    check_mechanism(mech, "rho_gradient")
    rho2, g2 = rho_squared_jacobian(mech, q, f, idx)
    rho = rho_from_minors(rho2)
    with np.errstate(divide="ignore", invalid="ignore"):
        grad = g2 / (2.0 * rho[:, None])
    grad[rho <= 0.0] = np.nan
    return rho, grad


def pose_error(mech: Mechanism, q: Any, target: Any) -> np.ndarray:
    """The tip-pose error log6(target^-1 T(q)), shape (6,) [linear (m); angular (rad)]."""
    import pinocchio as pin

    return np.array(pin.log6(target.actInv(mech.tip_pose(q))).vector)


def pose_error_jacobian(mech: Mechanism, q: Any, target: Any) -> tuple[np.ndarray, np.ndarray]:
    """Tip-pose error e = log6(target^-1 T(q)) and its derivative de/dq.

    Args:
        mech: a mechanism with a Pinocchio model.
        q: joint values (n,).
        target: the desired tip placement (``pin.SE3``, base frame).

    Returns:
        ``(e, de)``: shapes (6,) and (6, n); ``de = Jlog6(T_err) J_local(q)``.
    """
    import pinocchio as pin

    _require_kinematics(mech)
    model, data = mech.model, mech.data
    full = mech.configuration(q)
    pin.computeJointJacobians(model, data, full)
    pin.updateFramePlacements(model, data)
    J6 = pin.getFrameJacobian(model, data, mech.frame_id, pin.ReferenceFrame.LOCAL)
    err_se3 = target.actInv(data.oMf[mech.frame_id])
    e = np.array(pin.log6(err_se3).vector)
    de = pin.Jlog6(err_se3) @ J6[:, mech.v_indices]
    return e, np.array(de)

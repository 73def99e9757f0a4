"""The one mechanism type that every loader returns.

A :class:`Mechanism` is a serial arm (a Pinocchio model with a tip frame and the analyzed
joints) or a constant-Jacobian mechanism (a Gough-Stewart platform given by its struts, or
a Jacobian matrix read from a file). Either way it has joint names in Jacobian column
order, a nominal configuration, joint limits and :meth:`Mechanism.jacobian`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from fault_tolerance.core.invariant import present
from fault_tolerance.errors import ConfigurationError, InputError
from fault_tolerance.sampling.box import periodic_joints

#: Rows of Pinocchio's 6-row Jacobian ([linear; angular]) kept by each task space.
TASK_ROWS: dict[str, tuple[int, ...]] = {
    "spatial": (0, 1, 2, 3, 4, 5),
    "position": (0, 1, 2),
    "orientation": (3, 4, 5),
    "planar": (0, 1, 5),
    "planar-position": (0, 1),
}

#: Sources whose links carry inertias (the URDF ``<inertial>`` elements), so that
#: :meth:`Mechanism.mass_matrix` is defined (a DH model's placeholder inertias are not;
#: a DH table with ``mass`` columns is accepted too).
INERTIAL_SOURCES = ("urdf", "example-robot-data")

#: Batches at least this large use the vectorized chain; smaller ones loop over Pinocchio
#: (where the two costs per configuration meet: benchmarks/README.md).
CHAIN_MIN_BATCH = 100

#: Jacobian reference frames accepted by :meth:`Mechanism.jacobian`.
REFERENCE_FRAMES = ("local_world_aligned", "world", "local")


_REFERENCE_FRAMES: dict[str, Any] = {}


def reference_frame(reference: str) -> Any:
    """The ``pin.ReferenceFrame`` named by one of :data:`REFERENCE_FRAMES`.

    Raises:
        InputError: an unknown name (the valid ones are listed).
    """
    rf = _REFERENCE_FRAMES.get(reference) if isinstance(reference, str) else None
    if rf is not None:
        return rf
    import pinocchio as pin

    if reference not in REFERENCE_FRAMES:
        raise InputError(
            f"unknown reference frame {reference!r}; valid: {', '.join(REFERENCE_FRAMES)}"
        )
    _REFERENCE_FRAMES.update({
        "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED,
        "world": pin.ReferenceFrame.WORLD,
        "local": pin.ReferenceFrame.LOCAL,
    })
    return _REFERENCE_FRAMES[reference]


def frame_index(model: Any, name: str) -> int:
    """Id of the frame called ``name``: the body frame when several frames share the name.

    ``model.getFrameId(name)`` raises when several frames match (a joint and a body frame
    of the same name, as in example-robot-data's z1) and returns ``nframes`` for a missing
    name (using that id crashes Pinocchio), so this looks the frame up itself.

    Raises:
        FrameNotFound: no frame has that name.
    """
    import pinocchio as pin

    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    if not ids:
        from fault_tolerance.errors import FrameNotFound

        raise FrameNotFound(name, [f.name for f in model.frames])
    order = (pin.FrameType.BODY, pin.FrameType.OP_FRAME, pin.FrameType.FIXED_JOINT)
    for kind in order:
        for i in ids:
            if model.frames[i].type == kind:
                return i
    return ids[0]


def check_length_scale(length_scale: Any, parameter: str = "length_scale") -> float:
    """L, metres per radian of the prismatic Jacobian columns, as a float.

    The one check of L (the :class:`Mechanism` constructor, :meth:`Mechanism.
    with_length_scale`, :class:`~fault_tolerance.robot.spec.RobotSpec` and ``ft.load``): a
    finite number > 0, or what ``float()`` reads as one (the text ``"2"``).

    Raises:
        InputError: a bool (numpy's too), not a number, not finite or not > 0.
    """
    try:
        L = None if isinstance(length_scale, (bool, np.bool_)) else float(length_scale)
    except (TypeError, ValueError, OverflowError) as e:
        raise InputError(f"{parameter} must be a finite number of metres > 0, got "
                         f"{length_scale!r}", parameter=parameter) from e
    if L is None or not 0.0 < L < math.inf:
        raise InputError(f"{parameter} must be a finite number of metres > 0, got "
                         f"{length_scale!r}", parameter=parameter)
    return L


#: The array fields of a :class:`Mechanism`, stored read-only (stop 37's audit: writing into
#: ``mech.q0`` changed every later analysis of that mechanism).
_ARRAY_FIELDS = ("q0", "lower", "upper", "base_q", "matrix", "struts", "q_reference")


@dataclass(frozen=True, eq=False)
class Mechanism:
    """A robot whose locked-joint failures can be analyzed.

    Attributes:
        name: a display name (robot name or file stem).
        source: ``"urdf"``, ``"example-robot-data"``, ``"dh"``, ``"struts"`` or ``"jacobian"``.
        joint_names: the analyzed joints (or struts, or columns), in Jacobian column order.
        joint_types: per joint: ``"revolute"``, ``"continuous"``, ``"prismatic"``,
            ``"strut"`` or ``"column"``.
        q0: nominal configuration, shape (n,), radians or metres.
        lower: lower joint limits, shape (n,), ``-inf`` where unlimited.
        upper: upper joint limits, shape (n,), ``+inf`` where unlimited.
        task: task space, a key of :data:`TASK_ROWS` (``"spatial"`` for matrix sources).
        model: the Pinocchio model (serial arms only).
        visual_model: the Pinocchio visual geometry model, when the source has one.
        collision_model: the Pinocchio collision geometry model, when the source has one.
        tip_frame: name of the tip frame in ``model``.
        joint_ids: Pinocchio joint ids of the analyzed joints, shape (n,).
        base_q: full model configuration (nq,) used for the joints that are not analyzed.
        matrix: the constant (m, n) Jacobian of matrix and strut sources.
        struts: (n, 6) rows [n_i, r_i] of a strut table, or (n, 8) [n_i, r_i, tb_i, tp_i] with
            the attachment positions along each line (strut sources only).
        dh: the DH table (a dict with ``convention`` and the parameter arrays) of DH sources.
        package_dirs: mesh search directories of URDF sources.
        urdf_path: the URDF file of URDF and example-robot-data sources.
        length_scale: L, metres per radian: the Jacobian columns of prismatic joints are
            multiplied by L (the joint is measured in units of L metres), so that rho of a
            mixed revolute/prismatic chain can be stated for a chosen unit (default 1: metres).
        inertia_problems: the links whose inertial values are unreadable or not physical
            (:func:`fault_tolerance.robot.loaders.checks.inertial_problems`);
            :meth:`mass_matrix` refuses the model while there are any.
        q_reference: the robot's reference configuration (n,) as its source gives it (a
            URDF's neutral or SRDF posture, a DH table's zeros), from which :attr:`q0` is
            made by the nominal rule (:mod:`fault_tolerance.robot.nominal`); None where q0
            is taken as given.
        nominal_note: how :attr:`q0` differs from :attr:`q_reference` (empty when it is
            the reference).
        cannot_fail: joints that cannot fail (a brake, a joint assumed reliable): every
            worst case of this mechanism (:func:`fault_tolerance.worst_case`,
            :func:`fault_tolerance.analyze_mechanism`, the search) is over the failed sets
            without them (:meth:`with_cannot_fail`).
    """

    name: str
    source: str
    joint_names: tuple[str, ...]
    joint_types: tuple[str, ...]
    q0: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    task: str = "spatial"
    model: Any = None
    visual_model: Any = None
    collision_model: Any = None
    tip_frame: str | None = None
    joint_ids: tuple[int, ...] = ()
    base_q: np.ndarray | None = None
    matrix: np.ndarray | None = None
    struts: np.ndarray | None = None
    dh: dict | None = None
    package_dirs: tuple[str, ...] = ()
    urdf_path: str | None = None
    length_scale: float = 1.0
    inertia_problems: tuple[str, ...] = ()
    q_reference: np.ndarray | None = None
    nominal_note: str = ""
    cannot_fail: tuple[str, ...] = ()
    _data: Any = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        """Create the Pinocchio data and check the task name; freeze the arrays."""
        for name in _ARRAY_FIELDS:  # a frozen mechanism: its arrays are read-only copies
            value = getattr(self, name)
            if value is not None:
                arr = np.array(value, dtype=float)
                arr.setflags(write=False)
                object.__setattr__(self, name, arr)
        if self.model is None and self.matrix is None:
            raise InputError("a mechanism needs a Pinocchio model or a Jacobian matrix")
        if self.model is not None:
            if self.task not in TASK_ROWS:
                raise InputError(
                    f"unknown task {self.task!r}; valid tasks: {', '.join(TASK_ROWS)}"
                )
            if self.task in ("planar", "planar-position"):
                from fault_tolerance.robot.planar import check_planar_axes

                check_planar_axes(self)
        object.__setattr__(self, "length_scale", check_length_scale(self.length_scale))
        if self.cannot_fail:
            from fault_tolerance.core.validate import check_exclude

            cols = check_exclude(tuple(self.cannot_fail), self.joint_names,
                                 parameter="exclude_failures")
            object.__setattr__(self, "cannot_fail", tuple(self.joint_names[i] for i in cols))

    # ------------------------------------------------------------------ sizes
    @property
    def n(self) -> int:
        """Number of analyzed joints (Jacobian columns)."""
        return len(self.joint_names)

    @property
    def m(self) -> int:
        """Task dimension (Jacobian rows)."""
        if self.matrix is not None:
            return int(self.matrix.shape[0])
        return len(TASK_ROWS[self.task])

    @property
    def r(self) -> int:
        """Degree of redundancy n - m (may be <= 0 for a non-redundant robot)."""
        return self.n - self.m

    @property
    def has_kinematics(self) -> bool:
        """True when the Jacobian depends on q (a Pinocchio model), False for constant ones."""
        return self.model is not None

    @property
    def data(self) -> Any:
        """The Pinocchio data of :attr:`model`, built on first use (a cache; not thread safe).

        Built lazily, so that a copy made by the nominal rule or a task change before any
        kinematics does not build a data it never uses (O(n^3) memory for n joints).
        """
        if self._data is None and self.model is not None:
            object.__setattr__(self, "_data", self.model.createData())
        return self._data

    def replacing(self, **changes: Any) -> Mechanism:
        """A copy with ``changes`` that takes over this mechanism's Pinocchio data.

        For a copy that replaces this one (the loaders' nominal rule): the data is a
        workspace, so the two must not be used side by side afterwards.
        """
        out = dataclasses.replace(self, **changes)
        object.__setattr__(out, "_data", self._data)
        return out

    @cached_property
    def frame_id(self) -> int:
        """Pinocchio frame id of the tip frame (see :func:`frame_index`)."""
        if self.tip_frame is None:
            raise InputError(f"{self.name} ({self.source}) has no kinematic model")
        return frame_index(self.model, self.tip_frame)

    @cached_property
    def v_indices(self) -> np.ndarray:
        """Velocity indices (``idx_v``) of the analyzed joints in the model, shape (n,)."""
        return np.array([self.model.joints[j].idx_v for j in self.joint_ids], dtype=int)

    @cached_property
    def _q_layout(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(columns, idx_q) of the 1-nq joints and (columns, idx_q) of the continuous ones."""
        nqs = [self.model.joints[j].nq for j in self.joint_ids]
        idx = [self.model.joints[j].idx_q for j in self.joint_ids]
        cols = np.arange(len(nqs))
        single = np.array([k for k in cols if nqs[k] == 1], dtype=int)
        cont = np.array([k for k in cols if nqs[k] == 2], dtype=int)
        idx_arr = np.array(idx, dtype=int)
        return single, idx_arr[single], cont, idx_arr[cont]

    @cached_property
    def _jacobian_index(self) -> tuple[np.ndarray, ...]:
        """np.ix_ of the task rows and the analyzed velocity columns."""
        return np.ix_(np.array(self.task_rows), self.v_indices)

    @property
    def task_rows(self) -> tuple[int, ...]:
        """Rows of Pinocchio's 6-row frame Jacobian that make up the task Jacobian."""
        return TASK_ROWS[self.task]

    @property
    def periodic(self) -> np.ndarray:
        """Boolean mask (n,): revolute joints without finite limits (treated as periodic)."""
        return periodic_joints(self.joint_types, self.lower, self.upper)

    @property
    def mixed_units(self) -> bool:
        """True when the chain has both revolute and prismatic joints (rho depends on units)."""
        kinds = set(self.joint_types)
        return "prismatic" in kinds and bool(kinds & {"revolute", "continuous"})

    @cached_property
    def column_scale(self) -> np.ndarray | None:
        """(n,) factor of each Jacobian column (L for prismatic joints), None when all are 1."""
        if self.length_scale == 1.0 or "prismatic" not in self.joint_types:
            return None
        return np.array(
            [self.length_scale if t == "prismatic" else 1.0 for t in self.joint_types]
        )

    def unit_warning(self) -> str | None:
        """A warning for mixed revolute/prismatic chains (rho depends on the length unit)."""
        if not self.mixed_units:
            return None
        names = [n for n, t in zip(self.joint_names, self.joint_types) if t == "prismatic"]
        return (
            f"{self.name} mixes revolute and prismatic joints ({', '.join(names)}): rho depends "
            f"on the unit of the prismatic columns, here {self.length_scale:g} m per radian "
            "(a different length scale changes rho)"
        )

    @property
    def cannot_fail_columns(self) -> tuple[int, ...]:
        """Sorted column indices of :attr:`cannot_fail` (the kernel's ``exclude``)."""
        return tuple(sorted(self.joint_names.index(j) for j in self.cannot_fail))

    def with_cannot_fail(self, joints: Any) -> Mechanism:
        """Return a copy whose joints ``joints`` (names) cannot fail (an empty list: all can).

        Raises:
            InputError: an unknown joint, a joint named twice, or every joint.
        """
        names = (joints,) if isinstance(joints, str) else tuple(joints or ())
        if names == self.cannot_fail:
            return self
        return dataclasses.replace(self, cannot_fail=names)

    def with_nominal(self, q: Any, note: str = "") -> Mechanism:
        """Return a copy whose nominal configuration :attr:`q0` is ``q`` (n,), as given.

        ``note``: how it was chosen (:attr:`nominal_note`; empty: given by the caller).

        Raises:
            ConfigurationError: wrong length, complex or non-finite values.
        """
        return dataclasses.replace(self, q0=self.check_q(q), nominal_note=str(note))

    def with_length_scale(self, length_scale: float) -> Mechanism:
        """Return a copy whose prismatic Jacobian columns are expressed in units of L metres.

        Args:
            length_scale: L > 0, metres per radian (1 = metres).

        Raises:
            InputError: not a finite number > 0.
        """
        return dataclasses.replace(self, length_scale=check_length_scale(length_scale))

    def with_task(self, task: str) -> Mechanism:
        """Return a copy analyzed in another task space (see :data:`TASK_ROWS`).

        The nominal configuration is made again from :attr:`q_reference` (regularity
        depends on the task rows; :mod:`fault_tolerance.robot.nominal`).
        """
        if self.model is None:
            if task != "spatial":
                raise InputError(
                    f"task={task!r} needs a kinematic model; a {self.source} source has a "
                    "fixed Jacobian, analyzed as given", parameter="task"
                )
            return self
        if task == self.task:
            return self
        copy = dataclasses.replace(self, task=task)
        if self.q_reference is None:
            return copy
        from fault_tolerance.robot.nominal import with_regular_nominal

        return with_regular_nominal(copy)

    # ---------------------------------------------------------- configurations
    def check_q(self, q: Any | None) -> np.ndarray:
        """Validate a configuration and return it as a float array of shape (n,).

        Args:
            q: joint values (n,), radians or metres; ``None`` means :attr:`q0`.

        Raises:
            ConfigurationError: wrong length, complex or non-finite values.
        """
        if q is None:
            return np.array(self.q0, dtype=float)
        arr = self._real(q, f"configuration must be {self.n} real numbers").reshape(-1)
        if arr.size != self.n:
            raise ConfigurationError(
                f"configuration has {arr.size} values but {self.name} has {self.n} joints: "
                f"{', '.join(self.joint_names)}",
                self.joint_names,
            )
        # one sum decides the common case (isfinite + all costs more than the Jacobian)
        if not math.isfinite(float(np.einsum("i->", arr))) and not np.all(np.isfinite(arr)):
            bad = [self.joint_names[i] for i in np.flatnonzero(~np.isfinite(arr))]
            raise ConfigurationError(
                f"configuration values must be finite; not finite for: {', '.join(bad)}",
                self.joint_names,
            )
        return arr

    def _real(self, q: Any, expected: str) -> np.ndarray:
        """``q`` as a float array (any shape), refusing complex and non-numeric values."""
        try:
            raw = np.asarray(q)
            arr = None if raw.dtype.kind == "c" else raw.astype(float, copy=False)
        except (TypeError, ValueError) as e:
            raise ConfigurationError(f"{expected}, got {q!r}", self.joint_names) from e
        if arr is None:
            raise ConfigurationError(
                f"{expected}; got complex values (joint values are real, rad or m)",
                self.joint_names)
        return arr

    def canonical(self, q: Any) -> np.ndarray:
        """The same configuration(s) (..., n), each revolute angle its least equivalent.

        The equivalent (mod 2 pi) of least magnitude inside the joint limits: 4.893 rad
        becomes -1.390 for a joint limited to +-2 pi
        (:func:`~fault_tolerance.sampling.box.canonical_angles`).

        Raises:
            ConfigurationError: ``q``'s last axis is not n long, or complex values.
        """
        from fault_tolerance.sampling.box import canonical_angles

        arr = self._real(q, f"configurations must be real numbers of shape (..., {self.n})")
        if arr.ndim == 0 or arr.shape[-1] != self.n:
            raise ConfigurationError(
                f"configurations must have shape (..., {self.n}) for the joints "
                f"{', '.join(self.joint_names)}, got shape {arr.shape}", self.joint_names)
        return canonical_angles(arr, self.joint_types, self.lower, self.upper)

    def outside_limits(self, q: Any | None = None, tol: float = 1e-9) -> tuple[str, ...]:
        """Names of the joints whose value in ``q`` is outside the joint limits by > ``tol``.

        Raises:
            ConfigurationError: a bad configuration. InputError: ``tol`` is not a finite
                number >= 0.
        """
        from fault_tolerance.core.validate import check_tolerance

        tol = check_tolerance(tol, "tol")
        arr = self.check_q(q)
        bad = (arr < self.lower - tol) | (arr > self.upper + tol)
        return tuple(self.joint_names[i] for i in np.flatnonzero(bad))

    def configuration(self, q: Any | None = None) -> np.ndarray:
        """The full Pinocchio configuration (nq,) for analyzed joint values ``q`` (n,).

        Joints that are not analyzed keep their value from :attr:`base_q`; continuous joints
        (nq = 2) get (cos q, sin q).
        """
        if self.model is None:
            raise InputError(f"{self.name} ({self.source}) has no kinematic model")
        arr = self.check_q(q)
        full = np.array(self.base_q, dtype=float, copy=True)
        single, single_q, cont, cont_q = self._q_layout
        full[single_q] = arr[single]
        if cont.size:
            full[cont_q] = np.cos(arr[cont])
            full[cont_q + 1] = np.sin(arr[cont])
        return full

    # ----------------------------------------------------------------- kinematics
    def jacobian(self, q: Any | None = None, reference: str = "local_world_aligned") -> np.ndarray:
        """The task Jacobian at ``q``, shape (m, n).

        For a serial arm this is Pinocchio's ``computeFrameJacobian`` at the tip frame,
        rows [linear; angular] restricted to the task, columns of the analyzed joints.
        ``reference`` is ``"local_world_aligned"`` (default: tip point, world axes),
        ``"world"`` or ``"local"``. For constant-Jacobian sources ``q`` is ignored.
        """
        if self.model is None:
            return np.array(self.matrix, dtype=float, copy=True)
        import pinocchio as pin

        rf = reference_frame(reference)
        full = self.configuration(q)
        J6 = pin.computeFrameJacobian(self.model, self.data, full, self.frame_id, rf)
        # Pinocchio returns a 1-D array when the model has one degree of freedom (nv = 1)
        J6 = np.asarray(J6).reshape(6, self.model.nv)
        row_slice, col_slice, _ = self._lean
        J = J6[row_slice][:, col_slice].copy()
        return J if self.column_scale is None else J * self.column_scale

    def rho(self, q: Any | None = None, failed: Any = None, f: int = 1) -> Any:
        """The relative manipulability index at ``q``, without building the Jacobian first.

        Args:
            q: (n,) configuration (None: :attr:`q0`).
            failed: the failed joints (names or column indices): their rho as a float.
                None: rho of every f-subset.
            f: the number of failed joints when ``failed`` is None.

        Returns:
            A float for ``failed``, else (C(n, f),) rho in the lexicographic order of
            :func:`fault_tolerance.subsets` (n, f) (0 where f > r).

        Raises:
            SingularConfigurationError: J loses rank at q. NotRedundantError: n <= m.
            JointNotFound, InputError: an unknown joint or a bad f.
        """
        from fault_tolerance.core.analysis import (
            null_space,
            relative_manipulability,
            rho_from_null_space,
        )
        from fault_tolerance.core.validate import check_max_failures

        J = self.jacobian(q)
        if failed is not None:
            return relative_manipulability(J, self._columns(failed))
        return rho_from_null_space(null_space(J), check_max_failures(f, self.n, "f"))

    def worst_rho(self, qs: Any, f: int = 1) -> Any:
        """The worst-case rho over the f-subsets at each configuration, NaN where singular.

        The failed sets without the joints that cannot fail (:attr:`cannot_fail`); the
        values of ``ft.worst_case(mech, qs, f).worst[:, f - 1]`` bit for bit, in chunks of
        bounded memory.

        Args:
            qs: (B, n) configurations, or (n,) for one.
            f: the number of failed joints.

        Returns:
            (B,) worst-case rho, or a float for one configuration.
        """
        from fault_tolerance.batch.kernel import CHUNK_SIZE, check_levels, worst_batch_last

        one = np.ndim(qs) == 1
        arr = self.check_qs(qs)
        K = check_levels(self.n, self.m, f, self.cannot_fail_columns)
        method = self.jacobian_method(arr.shape[0]) if self.has_kinematics else None
        out = np.concatenate([worst_batch_last(
            self.jacobians(arr[i:i + CHUNK_SIZE], method=method, batch_last=True), K,
            self.cannot_fail_columns) for i in range(0, max(arr.shape[0], 1), CHUNK_SIZE)])
        return float(out[0]) if one else out

    def _columns(self, joints: Any) -> list[Any]:
        """Column indices of joint names or indices (one or a list).

        Items that are not names are passed on as given (the caller checks the indices).
        """
        from fault_tolerance.errors import JointNotFound

        items = [joints] if isinstance(joints, (str, int, np.integer)) else list(joints)
        cols: list[Any] = []
        for j in items:
            if isinstance(j, str):
                if j not in self.joint_names:
                    raise JointNotFound(j, self.joint_names)
                cols.append(self.joint_names.index(j))
            else:
                cols.append(j)
        return cols

    def check_qs(self, qs: Any) -> np.ndarray:
        """Validate a batch of configurations once and return it as a (B, n) float array.

        Raises:
            ConfigurationError: wrong shape, complex or non-finite values (naming the
                joints).
        """
        arr = np.atleast_2d(self._real(qs, f"configurations must be real numbers of shape "
                                           f"(B, {self.n})"))
        if arr.ndim != 2 or arr.shape[1] != self.n:
            raise ConfigurationError(
                f"configurations must have shape (B, {self.n}) for the joints "
                f"{', '.join(self.joint_names)}, got {arr.shape}",
                self.joint_names,
            )
        if not np.isfinite(np.einsum("bj->", arr)):
            finite = np.isfinite(arr)
            if not finite.all():
                bad = [self.joint_names[i] for i in np.flatnonzero(~finite.all(axis=0))]
                raise ConfigurationError(
                    f"configuration values must be finite; not finite for: {', '.join(bad)}",
                    self.joint_names,
                )
        return arr

    @cached_property
    def chain(self) -> Any:
        """The vectorized :class:`fault_tolerance.robot.chain.Chain` (None: Pinocchio loop)."""
        from fault_tolerance.robot.chain import build_chain

        base_q = present(self.base_q, "every loader of a Pinocchio model sets base_q")
        return build_chain(self.model, self.frame_id, self.joint_ids, base_q, self.data)

    @cached_property
    def _lean(self) -> tuple[Any, ...]:
        """Precomputed pieces of the per-configuration Pinocchio loop."""
        rows = np.array(self.task_rows)
        cols = self.v_indices
        row_slice = slice(int(rows[0]), int(rows[-1]) + 1) if np.all(np.diff(rows) == 1) else rows
        contiguous = cols.size and np.all(np.diff(cols) == 1)
        col_slice = slice(int(cols[0]), int(cols[-1]) + 1) if contiguous else cols
        return row_slice, col_slice, self._q_layout

    def _jacobians_pinocchio(
        self, arr: np.ndarray, reference: str, tips: np.ndarray | None = None
    ) -> np.ndarray:
        """The per-configuration Pinocchio loop with precomputed slices (B, m, n).

        With ``tips`` (a (B, 3) array), also fills in the tip positions (the frame
        placement that ``computeFrameJacobian`` updates).
        """
        import pinocchio as pin

        rf = reference_frame(reference)
        row_slice, col_slice, (single, single_q, cont, cont_q) = self._lean
        out = np.empty((arr.shape[0], self.m, self.n))
        full = np.array(self.base_q, dtype=float, copy=True)
        model, data, fid = self.model, self.data, self.frame_id
        cs, sn = np.cos(arr[:, cont]), np.sin(arr[:, cont])  # (B, 0) without continuous joints
        for b in range(arr.shape[0]):
            full[single_q] = arr[b, single]
            if cont.size:
                full[cont_q] = cs[b]
                full[cont_q + 1] = sn[b]
            J6 = pin.computeFrameJacobian(model, data, full, fid, rf)
            if J6.ndim == 1:  # Pinocchio's 1-D array of a one-joint model (nv = 1)
                J6 = J6.reshape(6, 1)
            block = J6[row_slice]
            out[b] = block[:, col_slice]
            if tips is not None:
                tips[b] = data.oMf[fid].translation
        return out

    def jacobian_method(self, batch: int) -> str:
        """``"chain"`` or ``"pinocchio"``: how :meth:`jacobians` evaluates ``batch`` rows."""
        if self.model is None or self.chain is None or batch < CHAIN_MIN_BATCH:
            return "pinocchio"
        return "chain"

    def jacobians(
        self, qs: Any, reference: str = "local_world_aligned", method: str | None = None,
        batch_last: bool = False,
    ) -> np.ndarray:
        """Task Jacobians of a batch of configurations, (B, n) -> (B, m, n).

        Same values as :meth:`jacobian` row by row (to rounding), validated once per call.
        Serial arms use the chain vectorized over configurations (:attr:`chain`, built
        from the Pinocchio model) for large batches and a Pinocchio loop for small ones
        (:meth:`jacobian_method`); ``method`` forces one (``"chain"`` falls back to the
        loop for a chain with mimic joints), so that a batch split into chunks gives
        bit-identical rows. Constant-Jacobian sources repeat their matrix.
        ``batch_last=True`` returns the same Jacobians as an (m, n, B) array, the layout
        of :func:`fault_tolerance.batch.kernel.worst_case_batch_last`.
        """
        return self._jacobian_batch(qs, reference, method, batch_last, tips=False)

    def jacobians_and_tips(
        self, qs: Any, reference: str = "local_world_aligned", method: str | None = None,
        batch_last: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(:meth:`jacobians`, :meth:`tip_positions`) of a batch from one forward pass."""
        if self.model is None:
            raise InputError(f"{self.name} ({self.source}) has no kinematic model")
        return self._jacobian_batch(qs, reference, method, batch_last, tips=True)

    def _jacobian_batch(
        self, qs: Any, reference: str, method: str | None, batch_last: bool, tips: bool
    ) -> Any:
        """:meth:`jacobians` (and, with ``tips``, the (B, 3) tip positions)."""
        arr = self.check_qs(qs)
        B = arr.shape[0]
        if self.model is None:
            matrix = present(self.matrix, "__post_init__: a model or a matrix")
            shape = (self.m, self.n, B) if batch_last else (B, self.m, self.n)
            src = matrix[:, :, None] if batch_last else matrix
            return np.broadcast_to(src, shape).copy()
        reference_frame(reference)
        if method not in (None, "chain", "pinocchio"):
            raise InputError(f"unknown Jacobian method {method!r}; valid: chain, pinocchio")
        method = method or self.jacobian_method(B)
        P: np.ndarray | None
        if B == 0:
            out = np.zeros((self.m, self.n, 0) if batch_last else (0, self.m, self.n))
            P = np.zeros((0, 3))
        elif method == "pinocchio" or self.chain is None:
            P = np.empty((B, 3)) if tips else None
            out = self._jacobians_pinocchio(arr, reference, P)
            if batch_last:
                out = np.moveaxis(out, 0, -1)
        else:
            got = self.chain.jacobians(arr, np.array(self.task_rows), reference, tips=tips,
                                       batch_last=batch_last)
            out, P = got if tips else (got, None)
        if self.column_scale is not None:  # prismatic columns in units of the length scale
            out *= self.column_scale[:, None] if batch_last else self.column_scale
        return (out, P) if tips else out

    def tip_kinematics(
        self, qs: Any, method: str | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Tip rotations, positions and task Jacobians of a batch, from one forward pass.

        Args:
            qs: (B, n) analyzed joint values (radians or metres).
            method: ``"chain"``, ``"pinocchio"`` or None (:meth:`jacobian_method`).

        Returns:
            (R (B, 3, 3), p (B, 3) metres, J (B, m, n)): the tip frame in the world frame
            and d(task)/dq at the tip point in world axes (``local_world_aligned``) in
            joint units (radians, metres), without :attr:`length_scale` applied: the
            derivative of the task coordinates themselves.
        """
        if self.model is None:
            raise InputError(f"{self.name} ({self.source}) has no kinematic model")
        arr = self.check_qs(qs)
        B = arr.shape[0]
        method = method or self.jacobian_method(B)
        rows = np.array(self.task_rows)
        if method == "chain" and self.chain is not None and B:
            R, p, J = self.chain.pose_jacobians(arr, rows)
            return np.moveaxis(R, -1, 0), np.ascontiguousarray(p.T), np.moveaxis(J, -1, 0)
        import pinocchio as pin

        rf = reference_frame("local_world_aligned")
        row_slice, col_slice, (single, single_q, cont, cont_q) = self._lean
        Rs, ps, Js = np.empty((B, 3, 3)), np.empty((B, 3)), np.empty((B, self.m, self.n))
        full = np.array(self.base_q, dtype=float, copy=True)
        model, data, fid = self.model, self.data, self.frame_id
        for b in range(B):
            full[single_q] = arr[b, single]
            if cont.size:
                full[cont_q] = np.cos(arr[b, cont])
                full[cont_q + 1] = np.sin(arr[b, cont])
            J6 = np.asarray(pin.computeFrameJacobian(model, data, full, fid, rf))
            Js[b] = J6.reshape(6, model.nv)[row_slice][:, col_slice]
            placement = data.oMf[fid]
            Rs[b], ps[b] = placement.rotation, placement.translation
        return Rs, ps, Js

    def mass_matrix(self, q: Any | None = None) -> np.ndarray:
        """Joint-space inertia matrix of the analyzed joints at ``q``, shape (n, n).

        Pinocchio's ``crba`` of the full model at :meth:`configuration` (q), restricted to
        the analyzed joints' velocity indices. The joints that are not analyzed (fingers,
        another arm, a torso) are held fixed, i.e. locked: their accelerations are zero and
        the dynamics of the analyzed joints is exactly this block of the full matrix (the
        same as ``crba`` of ``pin.buildReducedModel`` locking those joints). Units: kg m^2
        for revolute joints, kg for prismatic ones (mixed entries kg m); with a length
        scale L (prismatic joints in units of L metres, Jacobian J S) it is S M S, so that
        the free-swinging Jacobian is J_free S.

        Raises:
            ModelError: the source has no link inertias (DH tables without the optional
                ``mass``/``com_*``/``inertia_*`` columns, strut tables and Jacobian
                files), or the matrix is not positive definite (links without
                inertia).
        """
        from fault_tolerance.errors import ModelError

        dh_inertias = self.dh is not None and self.dh.get("inertias") is not None
        if self.model is None or (self.source not in INERTIAL_SOURCES and not dh_inertias):
            kind = {"dh": "a DH table", "struts": "a strut table",
                    "jacobian": "a Jacobian matrix"}.get(self.source, f"a {self.source} source")
            fix = "add mass, com_* and inertia_* columns to the table, " if (
                self.source == "dh") else ""
            raise ModelError(
                f"{self.name} is {kind} and has no link masses or inertias, so its "
                "joint-space inertia matrix (needed for free-swinging failures) is unknown; "
                f"{fix}use a URDF robot, or pass the inertia matrix yourself (mass_matrix)"
            )
        if self.inertia_problems:
            raise ModelError(
                f"{self.name}: the model's inertial values cannot be used for free-swinging "
                f"failures: {'; '.join(self.inertia_problems[:4])}"
                + (f" (and {len(self.inertia_problems) - 4} more)"
                   if len(self.inertia_problems) > 4 else ""))
        import pinocchio as pin

        full = self.configuration(q)
        try:
            M = np.array(pin.crba(self.model, self.data, full), dtype=float)
        except Exception as e:  # pinocchio raises plain RuntimeError/ValueError
            raise ModelError(f"{self.name}: crba failed: {e}") from e
        M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
        block = M[np.ix_(self.v_indices, self.v_indices)]
        if self.column_scale is not None:  # prismatic joints in units of L metres: S M S
            block = block * np.outer(self.column_scale, self.column_scale)
        scale = float(np.max(np.abs(block))) if block.size else 1.0
        if not (np.all(np.isfinite(block)) and 0 < scale < np.inf):
            raise ModelError(f"{self.name}: the joint-space inertia matrix of the analyzed "
                             "joints is not finite (link masses or inertias too large?)")
        try:  # scaled: huge but finite inertias (1e300) overflowed the eigen solver
            eig = np.linalg.eigvalsh(block / scale) * scale
        except np.linalg.LinAlgError as e:
            raise ModelError(f"{self.name}: the eigenvalues of the joint-space inertia "
                             f"matrix cannot be computed ({e})") from e
        if not np.all(np.isfinite(eig)) or eig[0] <= 1e-12 * max(abs(eig[-1]), 1e-300):
            raise ModelError(
                f"{self.name}: the joint-space inertia matrix of the analyzed joints is not "
                f"positive definite (smallest eigenvalue {eig[0]:.3g}); some moving links "
                "have no mass or inertia in the model"
            )
        return block

    def mass_matrices(self, qs: Any) -> np.ndarray:
        """Inertia matrices of a batch of configurations, (B, n) -> (B, n, n).

        Same values as :meth:`mass_matrix` row by row (one ``crba`` per configuration).
        """
        arr = np.atleast_2d(self._real(qs, f"configurations must be real numbers of shape "
                                           f"(B, {self.n})"))
        if arr.ndim != 2 or arr.shape[1] != self.n:
            raise ConfigurationError(
                f"configurations must have shape (B, {self.n}), got {arr.shape}",
                self.joint_names,
            )
        if not len(arr):
            self.mass_matrix(None)  # the same error for sources without inertias
            return np.zeros((0, self.n, self.n))
        return np.stack([self.mass_matrix(q) for q in arr])

    def tip_positions(self, qs: Any) -> np.ndarray:
        """Tip frame positions in the world frame, (B, n) -> (B, 3), metres."""
        if self.model is None:
            raise InputError(f"{self.name} ({self.source}) has no kinematic model")
        arr = self.check_qs(qs)
        if self.chain is None or arr.shape[0] < CHAIN_MIN_BATCH:
            return np.array([self.tip_pose(q).translation for q in arr]).reshape(-1, 3)
        _, p = self.chain.forward(arr, jacobian=False, rotation=False)
        return np.ascontiguousarray(p.T)

    def tip_pose(self, q: Any | None = None) -> Any:
        """The tip frame placement ``pin.SE3`` in the base (world) frame at ``q``."""
        import pinocchio as pin

        full = self.configuration(q)
        pin.framesForwardKinematics(self.model, self.data, full)
        return pin.SE3(self.data.oMf[self.frame_id])

    def describe(self) -> str:
        """One line naming the mechanism, its joints and task."""
        return (
            f"{self.name} ({self.source}): {self.n} joints, task {self.task} (m = {self.m}), "
            f"r = {self.r}"
        )

    def describe_chain(self) -> str:
        """One line naming the tip frame (for kinematic models) and the analyzed joints."""
        what = "struts" if self.source == "struts" else "joints"
        text = f"analyzed {what} ({self.n}): {', '.join(self.joint_names)}"
        if self.tip_frame:
            text = f"tip frame {self.tip_frame}; {text}"
        return text

"""Robots as data: a serial chain of joints, its limits, collision capsules and dynamics.

A :class:`Robot` is one value from which the planner's kinematics (:mod:`planners.kinematics`),
distances, dynamics and, for an arm given as a table, the MuJoCo model (:mod:`sim.mjcf`) are
derived. The chain (:mod:`planners.kernels.chain`): frames ``X_0 = base``, and after joint i
``X_i = X_{i-1} Rz(q_i + offset_i) F_i`` (revolute) or ``X_{i-1} Tz(q_i + offset_i) F_i``
(prismatic); the tool is ``X_n @ tool``. It is built

* from a standard DH table (the paper's Eq. 1, ``A_i = Rz(theta_i) Tz(d_i) Tx(a_i)
  Rx(alpha_i)``, rows ``[a, alpha, d, offset]``): ``F_i = Tz(d_i) Tx(a_i) Rx(alpha_i)``
  (:func:`dh_fixed`);
* from a modified (Craig) DH table (``Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i) Tz(d_i)``)
  (:func:`mdh_chain`);
* from joints given as URDF does (an origin and an axis per joint, :func:`joints_chain`);
* from a URDF or an MJCF compiled by MuJoCo (:mod:`sim.robot_import`, which registers its
  reader with :func:`planners.robot_files.register_reader` when imported: this package never
  imports MuJoCo).

Robots by name and from files: :mod:`planners.robot_files` (``get_robot``, ``load_robot``).
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass, field, fields, is_dataclass, replace
from functools import cached_property
from typing import Mapping

import numpy as np

from planners.capsules import LinkCapsule
from planners.dynamics import inverse_dynamics
from planners.errors import RobotFileError
from planners.kernels.chain import Chain
from planners.limits import Limits


def frozen(a, shape=None) -> np.ndarray:
    """A read-only float copy of ``a`` (optionally reshaped)."""
    arr = np.array(a, dtype=float)
    if shape is not None:
        arr = arr.reshape(shape)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial arm.

    Attributes:
        name: identifier, also the generated MJCF's model name.
        qlim: (n, 2) joint limits ``[lower, upper]`` [rad, or m for a prismatic joint].
        max_velocity: (n,) default max joint speed [rad/s] (a scenario may override).
        max_acceleration: (n,) default max joint acceleration [rad/s^2] (overridable).
        link_radii: (n,) radius [m] of link i's DH capsules (a fitted arm: its largest
            capsule's, for drawing).
        dh: (n, 4) standard DH rows ``[a [m], alpha [rad], d [m], offset [rad]]``, or None
            (a chain given otherwise).
        fixed: (n, 4, 4) the chain's F_i (from ``dh`` when None).
        joint_offset: (n,) added to q_i (from ``dh``'s offsets when None).
        prismatic: (n,) bool, joint i slides (all revolute when None).
        base: (4, 4) world_T_X0.
        tool: (4, 4) X_n_T_tool (the ``attachment_site``).
        configurations: named joint vectors (n,); ``home`` is required.
        link_mass: (n,) [kg] or None (then mass comes from capsule volume x ``density``).
        link_com: (n, 3) centre of mass [m] in frame X_i, with ``link_mass``.
        link_inertia: (n, 3) principal moments [kg m^2] about the COM along X_i's axes, or
            (n, 3, 3) the full tensor about the COM in X_i's axes.
        density: [kg/m^3] of collision capsules when ``link_mass`` is None.
        armature: (n,) reflected rotor inertia [kg m^2] (Jm G^2 for geared motors).
        damping: (n,) joint damping [N m s/rad] or None.
        force_limit: (n,) actuator torque limit [N m].
        max_torque: (n,) the torque limit [N m] a time-optimal law keeps (a scenario's
            ``[limits] max_torque``), or None.
        gravcomp: the fraction of gravity the model compensates on each link (1: the
            generated models' counterbalance; an imported model's own ``gravcomp``), (n,).
        capsules: the collision capsules, or None (from the DH table,
            :func:`planners.geometry.arm_capsules`).
        excluded_pairs: 1-based link pairs that never collide with each other, or None (the
            DH rule, :func:`planners.geometry.excluded_link_pairs`).
        joint_labels, link_labels: the model's joint and link body names, or None
            (``joint1 ...``, ``link1 ...``).
        model_file: the URDF or MJCF the arm was read from (simulated as written), or None.
        model_xml: the MJCF text a URDF was converted to (simulated instead of the file).
        notes: what the reader did that the file did not say (limits assumed, meshes skipped).
        description: where the numbers come from.
    """

    name: str
    qlim: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    link_radii: np.ndarray
    dh: np.ndarray | None = None
    fixed: np.ndarray | None = None
    joint_offset: np.ndarray | None = None
    prismatic: np.ndarray | None = None
    base: np.ndarray = field(default_factory=lambda: frozen(np.eye(4)))
    tool: np.ndarray = field(default_factory=lambda: frozen(np.eye(4)))
    configurations: Mapping[str, np.ndarray] = field(default_factory=dict)
    link_mass: np.ndarray | None = None
    link_com: np.ndarray | None = None
    link_inertia: np.ndarray | None = None
    density: float = 1000.0
    armature: np.ndarray | None = None
    damping: np.ndarray | None = None
    force_limit: np.ndarray | None = None
    max_torque: np.ndarray | None = None
    gravcomp: np.ndarray | None = None
    capsules: tuple[LinkCapsule, ...] | None = None
    excluded_pairs: tuple[tuple[int, int], ...] | None = None
    joint_labels: tuple[str, ...] | None = None
    link_labels: tuple[str, ...] | None = None
    model_file: str | None = None
    model_xml: str | None = None
    notes: tuple[str, ...] = ()
    description: str = ""

    def __post_init__(self) -> None:
        n = len(self.qlim)
        if self.fixed is None:
            if self.dh is None:
                raise RobotFileError(f"{self.name}: a robot needs a DH table or a chain")
            object.__setattr__(self, "fixed", frozen(dh_fixed(self.dh)))
        if self.joint_offset is None:
            offset = np.zeros(n) if self.dh is None else self.dh[:, 3]
            object.__setattr__(self, "joint_offset", frozen(offset))
        if self.prismatic is None:
            prismatic = np.zeros(n, dtype=bool)
            prismatic.setflags(write=False)
            object.__setattr__(self, "prismatic", prismatic)
        if self.gravcomp is None:
            object.__setattr__(self, "gravcomp", frozen(np.ones(n)))

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.qlim.shape[0]

    @property
    def a(self) -> np.ndarray:
        return self._dh_column(0)

    @property
    def alpha(self) -> np.ndarray:
        return self._dh_column(1)

    @property
    def d(self) -> np.ndarray:
        return self._dh_column(2)

    @property
    def offset(self) -> np.ndarray:
        return self.joint_offset

    def _dh_column(self, k: int) -> np.ndarray:
        if self.dh is None:
            raise AttributeError(f"{self.name} is not given by a DH table")
        return self.dh[:, k]

    @property
    def home(self) -> np.ndarray:
        return self.configurations["home"]

    @property
    def limits(self) -> Limits:
        """The joint velocity and acceleration limits (:class:`planners.limits.Limits`), and
        the torque limit with this arm's inverse dynamics where ``max_torque`` is set."""
        if self.max_torque is None:
            return Limits(self.max_velocity, self.max_acceleration)
        return Limits(self.max_velocity, self.max_acceleration, self.max_torque,
                      lambda q, qd, qdd: inverse_dynamics(self, q, qd, qdd))  # fmt: skip

    @property
    def lower(self) -> np.ndarray:
        """(n,) lower joint limits, a contiguous copy (as the kernels take them)."""
        return np.array(self.qlim[:, 0])

    @property
    def upper(self) -> np.ndarray:
        """(n,) upper joint limits, a contiguous copy."""
        return np.array(self.qlim[:, 1])

    @cached_property
    def digest(self) -> str:
        """sha256 of every field's content (arrays by dtype, shape and bytes): equal robots,
        built apart (a scenario's limits make a new one per file), share it; any change in a
        field gives another. A key for what is derived from the arm alone (its MJCF)."""
        h = hashlib.sha256()
        _feed(h, self)
        return h.hexdigest()

    @cached_property
    def chain(self) -> Chain:
        """The serial chain the kernels evaluate (module docstring). Writable copies: every
        kernel call sees the same array types, so each kernel compiles once."""
        return Chain(np.array(self.base, dtype=float), np.array(self.fixed, dtype=float),
                     np.array(self.joint_offset, dtype=float),
                     np.array(self.prismatic, dtype=np.bool_), np.array(self.tool, dtype=float))  # fmt: skip

    def body_transforms(self) -> np.ndarray:
        """(n, 4, 4): link i's body frame (frame X_{i-1} moved by q_i, as a MuJoCo hinge turns
        or a slide moves its body) to link i+1's body frame, at q = 0: ``Rz(offset_i) F_i``
        (``Tz(offset_i) F_i`` for a slide); the last is link n's body frame to X_n."""
        c = self.chain
        out = np.empty_like(c.fixed)
        for i in range(self.n):
            move = np.eye(4)
            if c.prismatic[i]:
                move[2, 3] = c.offset[i]
            else:
                ct, st = math.cos(c.offset[i]), math.sin(c.offset[i])
                move[:2, :2] = [[ct, -st], [st, ct]]
            out[i] = move @ c.fixed[i]
        return out

    @property
    def joint_names(self) -> tuple[str, ...]:
        if self.joint_labels is not None:
            return self.joint_labels
        return tuple(f"joint{i + 1}" for i in range(self.n))

    @property
    def link_names(self) -> tuple[str, ...]:
        """The body moved by each joint (1-based link i at index i - 1)."""
        if self.link_labels is not None:
            return self.link_labels
        return tuple(f"link{i + 1}" for i in range(self.n))

    def with_limits(self, max_velocity=None, max_acceleration=None, max_torque=None) -> Robot:
        """A copy with other velocity / acceleration / torque limits (per joint)."""
        return replace(
            self,
            max_velocity=self.max_velocity if max_velocity is None else frozen(max_velocity),
            max_acceleration=(
                self.max_acceleration if max_acceleration is None else frozen(max_acceleration)
            ),
            max_torque=self.max_torque if max_torque is None else frozen(max_torque),
        )

    def with_joint_margin(self, margin: float) -> Robot:
        """A copy whose joint range is narrowed by ``margin`` [rad] at both ends (what a planner
        that keeps away from the limits plans in)."""
        qlim = self.qlim + np.array([margin, -margin])
        if np.any(qlim[:, 1] <= qlim[:, 0]):
            raise RobotFileError(f"{self.name}: a joint margin of {margin} rad leaves no range")
        home = np.clip(self.home, qlim[:, 0], qlim[:, 1])
        configurations = {**self.configurations, "home": frozen(home)}
        return replace(self, qlim=frozen(qlim), configurations=configurations)


# ---------------------------------------------------------------------------------------------
# Chains from tables


def dh_fixed(dh: np.ndarray) -> np.ndarray:
    """Standard DH rows (n, 4) -> F_i = Tz(d_i) Tx(a_i) Rx(alpha_i) (n, 4, 4)."""
    dh = np.asarray(dh, dtype=float)
    fixed = np.zeros((len(dh), 4, 4))
    for i, (a, alpha, d, _) in enumerate(dh):
        ca, sa = math.cos(alpha), math.sin(alpha)
        fixed[i] = [[1.0, 0.0, 0.0, a], [0.0, ca, -sa, 0.0], [0.0, sa, ca, d],
                    [0.0, 0.0, 0.0, 1.0]]  # fmt: skip
    return fixed


def _rx_tx(alpha: float, a: float) -> np.ndarray:
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array([[1.0, 0.0, 0.0, a], [0.0, ca, -sa, 0.0], [0.0, sa, ca, 0.0],
                     [0.0, 0.0, 0.0, 1.0]])  # fmt: skip


def mdh_chain(mdh: np.ndarray, flange: np.ndarray | None = None):
    """Modified (Craig) DH rows (n, 4) ``[a_{i-1}, alpha_{i-1}, d_i, offset_i]`` -> (base
    (4, 4), fixed (n, 4, 4), offset (n,)): ``T_i = Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta_i)
    Tz(d_i)``, so ``X_0 = Rx(alpha_0) Tx(a_0)`` and ``F_i = Tz(d_i) Rx(alpha_i) Tx(a_i)``
    (the next row's alpha and a; after the last joint ``Tz(d_n)`` then ``flange``)."""
    mdh = np.asarray(mdh, dtype=float)
    n = len(mdh)
    base = _rx_tx(mdh[0, 1], mdh[0, 0])
    fixed = np.empty((n, 4, 4))
    for i in range(n):
        tz = np.eye(4)
        tz[2, 3] = mdh[i, 2]
        after = _rx_tx(mdh[i + 1, 1], mdh[i + 1, 0]) if i + 1 < n else np.eye(4)
        fixed[i] = tz @ after
    if flange is not None:
        fixed[-1] = fixed[-1] @ flange
    return base, fixed, mdh[:, 3].copy()


def _axis_frame(axis: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose z column is the unit ``axis`` (the rest chosen stably)."""
    z = np.asarray(axis, dtype=float)
    z = z / np.linalg.norm(z)
    if np.allclose(z, [0.0, 0.0, 1.0]):
        return np.eye(3)
    if np.allclose(z, [0.0, 0.0, -1.0]):
        return np.diag([1.0, -1.0, -1.0])
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def joints_chain(origins: np.ndarray, axes: np.ndarray, tool: np.ndarray | None = None):
    """Joints as a URDF gives them: ``origins`` (n, 4, 4) parent-link_T_joint at q = 0 (the
    first in the base's frame) and ``axes`` (n, 3) in the joint frame -> (base, fixed (n, 4,
    4), axis frames (n, 3, 3)). With R_i rotating z onto axis i, link i's frame is
    ``L_i = L_{i-1} O_i Rot(a_i, q_i)`` and ``X_{i-1} = L_{i-1} O_i R_i``, so ``X_0 = O_1 R_1``,
    ``F_i = R_i^T O_{i+1} R_{i+1}`` and, after the last, ``F_n = R_n^T`` (X_n = L_n); the
    tool (L_n_T_tool) is then unchanged."""
    origins = np.asarray(origins, dtype=float)
    n = len(origins)
    R = np.zeros((n, 4, 4))
    for i in range(n):
        R[i, :3, :3] = _axis_frame(axes[i])
        R[i, 3, 3] = 1.0
    Rt = np.transpose(R, (0, 2, 1))
    base = origins[0] @ R[0]
    fixed = np.empty((n, 4, 4))
    for i in range(n):
        fixed[i] = Rt[i] @ origins[i + 1] @ R[i + 1] if i + 1 < n else Rt[i]
    return base, fixed, R[:, :3, :3]


def _feed(h, x) -> None:
    """Feed a value's content into hash h: dataclasses by their fields (not cached values),
    arrays by dtype, shape and bytes, containers element by element, scalars by repr."""
    if is_dataclass(x) and not isinstance(x, type):
        h.update(type(x).__name__.encode())
        for f in fields(x):
            h.update(f.name.encode())
            _feed(h, getattr(x, f.name))
    elif isinstance(x, np.ndarray):
        a = np.ascontiguousarray(x)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(a.tobytes())
    elif isinstance(x, (list, tuple)):
        h.update(f"{type(x).__name__}{len(x)}".encode())
        for v in x:
            _feed(h, v)
    elif isinstance(x, Mapping):
        h.update(f"map{len(x)}".encode())
        for k in sorted(x, key=repr):
            _feed(h, k)
            _feed(h, x[k])
    else:
        h.update(f"{type(x).__name__}:{x!r};".encode())

"""Robots as data: standard Denavit-Hartenberg tables, limits, capsule radii, dynamics.

A :class:`Robot` is one value from which both our numpy kinematics
(:mod:`planners.kinematics`) and the MuJoCo model (:mod:`sim.mjcf`) are derived.

DH convention (the paper's Eq. 1, standard DH):
``A_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`` with ``theta_i = q_i + offset_i``.
Each row of ``Robot.dh`` is ``[a (m), alpha (rad), d (m), offset (rad)]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from planners.errors import RobotFileError
from planners.kernels.chain import Chain
from planners.limits import Limits
from planners.tables import TableChecker
from planners.toml_io import read_toml
from planners.transforms import pose


def _frozen(a, shape=None) -> np.ndarray:
    arr = np.array(a, dtype=float)
    if shape is not None:
        arr = arr.reshape(shape)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Robot:
    """A serial arm of revolute joints.

    Attributes:
        name: identifier, also the MJCF model name.
        dh: (n, 4) rows ``[a [m], alpha [rad], d [m], offset [rad]]``.
        qlim: (n, 2) joint limits ``[lower, upper]`` [rad].
        max_velocity: (n,) default max joint speed [rad/s] (a scenario may override).
        max_acceleration: (n,) default max joint acceleration [rad/s^2] (overridable).
        link_radii: (n,) radius [m] of link i's collision capsules (unused for a link
            with a = d = 0, which carries no capsule).
        base: (4, 4) world_T_base.
        tool: (4, 4) flange_T_tool (the ``attachment_site``).
        configurations: named joint vectors (n,) [rad]; ``home`` is required.
        link_mass: (n,) [kg] or None (then mass comes from capsule volume x ``density``).
        link_com: (n, 3) centre of mass [m] in DH frame i, with ``link_mass``.
        link_inertia: (n, 3) principal moments [kg m^2] about the COM, axes of frame i.
        density: [kg/m^3] of collision capsules when ``link_mass`` is None.
        armature: (n,) reflected rotor inertia [kg m^2] (Jm G^2 for geared motors).
        force_limit: (n,) actuator torque limit [N m].
        description: where the numbers come from.
    """

    name: str
    dh: np.ndarray
    qlim: np.ndarray
    max_velocity: np.ndarray
    max_acceleration: np.ndarray
    link_radii: np.ndarray
    base: np.ndarray = field(default_factory=lambda: _frozen(np.eye(4)))
    tool: np.ndarray = field(default_factory=lambda: _frozen(np.eye(4)))
    configurations: Mapping[str, np.ndarray] = field(default_factory=dict)
    link_mass: np.ndarray | None = None
    link_com: np.ndarray | None = None
    link_inertia: np.ndarray | None = None
    density: float = 1000.0
    armature: np.ndarray | None = None
    force_limit: np.ndarray | None = None
    description: str = ""

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.dh.shape[0]

    @property
    def a(self) -> np.ndarray:
        return self.dh[:, 0]

    @property
    def alpha(self) -> np.ndarray:
        return self.dh[:, 1]

    @property
    def d(self) -> np.ndarray:
        return self.dh[:, 2]

    @property
    def offset(self) -> np.ndarray:
        return self.dh[:, 3]

    @property
    def home(self) -> np.ndarray:
        return self.configurations["home"]

    @property
    def limits(self) -> Limits:
        """The joint velocity and acceleration limits (:class:`planners.limits.Limits`)."""
        return Limits(self.max_velocity, self.max_acceleration)

    @property
    def lower(self) -> np.ndarray:
        """(n,) lower joint limits [rad], a contiguous copy (as the kernels take them)."""
        return np.array(self.qlim[:, 0])

    @property
    def upper(self) -> np.ndarray:
        """(n,) upper joint limits [rad], a contiguous copy."""
        return np.array(self.qlim[:, 1])

    @cached_property
    def chain(self) -> Chain:
        """The serial chain the kernels evaluate (:mod:`planners.kernels.chain`): joint i turns
        about z of frame X_{i-1} by q_i + offset_i, then ``F_i = Tz(d_i) Tx(a_i) Rx(alpha_i)``
        (so ``X_i`` is DH frame i). Writable copies: every kernel call sees the same array
        types, so each kernel compiles once."""
        fixed = np.zeros((self.n, 4, 4))
        for i, (a, alpha, d, _) in enumerate(self.dh):
            ca, sa = math.cos(alpha), math.sin(alpha)
            fixed[i] = [[1.0, 0.0, 0.0, a], [0.0, ca, -sa, 0.0], [0.0, sa, ca, d],
                        [0.0, 0.0, 0.0, 1.0]]  # fmt: skip
        return Chain(np.array(self.base, dtype=float), fixed, np.array(self.offset, dtype=float),
                     np.zeros(self.n, dtype=np.bool_), np.array(self.tool, dtype=float))  # fmt: skip

    def body_transforms(self) -> np.ndarray:
        """(n, 4, 4): link i's body frame (frame X_{i-1} turned by q_i, as a MuJoCo hinge turns
        its body) to link i+1's body frame, at q = 0: ``Rz(offset_i) F_i``; the last is link n's
        body frame to X_n (the flange)."""
        c = self.chain
        out = np.empty_like(c.fixed)
        for i in range(self.n):
            ct, st = math.cos(c.offset[i]), math.sin(c.offset[i])
            rz = np.array([[ct, -st, 0, 0], [st, ct, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
            out[i] = rz @ c.fixed[i]
        return out

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(f"joint{i + 1}" for i in range(self.n))

    def with_limits(self, max_velocity=None, max_acceleration=None) -> Robot:
        """A copy with other velocity / acceleration limits (per joint)."""
        from dataclasses import replace

        return replace(
            self,
            max_velocity=self.max_velocity if max_velocity is None else _frozen(max_velocity),
            max_acceleration=(
                self.max_acceleration if max_acceleration is None else _frozen(max_acceleration)
            ),
        )

    def with_joint_margin(self, margin: float) -> Robot:
        """A copy whose joint range is narrowed by ``margin`` [rad] at both ends (what a planner
        that keeps away from the limits plans in)."""
        from dataclasses import replace

        qlim = self.qlim + np.array([margin, -margin])
        if np.any(qlim[:, 1] <= qlim[:, 0]):
            raise RobotFileError(f"{self.name}: a joint margin of {margin} rad leaves no range")
        home = np.clip(self.home, qlim[:, 0], qlim[:, 1])
        configurations = {**self.configurations, "home": _frozen(home)}
        return replace(self, qlim=_frozen(qlim), configurations=configurations)


# ---------------------------------------------------------------------------------------------
# Built-in arms

_PI = math.pi


def _puma560() -> Robot:
    deg = _PI / 180.0
    # Gear ratios and rotor inertias of the Robotics Toolbox model; armature = Jm G^2.
    gear = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])
    jm = np.array([200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6])
    return Robot(
        name="puma560",
        description=(
            "Unimation Puma 560, standard DH with the pedestal in d1, after the Robotics "
            "Toolbox for Python (models/DH/Puma560.py, v1.5.0; Corke & Armstrong-Helouvry 1994). "
            "Masses, COMs and inertias are the toolbox's; m1 = 0 as published (Izz about "
            "joint 1 = 0.35 kg m^2 is kept); armature = Jm G^2."
        ),
        dh=_frozen(
            [
                [0.0, _PI / 2, 0.67183, 0.0],
                [0.4318, 0.0, 0.0, 0.0],
                [0.0203, -_PI / 2, 0.15005, 0.0],
                [0.0, _PI / 2, 0.4318, 0.0],
                [0.0, -_PI / 2, 0.0, 0.0],
                [0.0, 0.0, 0.0, 0.0],
            ]
        ),
        qlim=_frozen(
            [
                [-160 * deg, 160 * deg],
                [-45 * deg, 225 * deg],
                [-225 * deg, 45 * deg],
                [-110 * deg, 170 * deg],
                [-100 * deg, 100 * deg],
                [-266 * deg, 266 * deg],
            ]
        ),
        max_velocity=_frozen([1.5, 1.5, 1.5, 3.0, 3.0, 3.0]),
        max_acceleration=_frozen([3.0, 3.0, 3.0, 6.0, 6.0, 6.0]),
        link_radii=_frozen([0.09, 0.07, 0.055, 0.045, 0.04, 0.03]),
        configurations={
            "home": _frozen([0.0, _PI / 4, -_PI, 0.0, _PI / 4, 0.0]),
            "qz": _frozen(np.zeros(6)),
            "qr": _frozen([0.0, _PI / 2, -_PI / 2, 0.0, 0.0, 0.0]),
        },
        link_mass=_frozen([0.0, 17.4, 4.8, 0.82, 0.34, 0.09]),
        link_com=_frozen(
            [
                [0.0, 0.0, 0.0],
                [-0.3638, 0.006, 0.2275],
                [-0.0203, -0.0141, 0.070],
                [0.0, 0.019, 0.0],
                [0.0, 0.0, 0.0],
                [0.0, 0.0, 0.032],
            ]
        ),
        link_inertia=_frozen(
            [
                [0.0, 0.35, 0.0],
                [0.13, 0.524, 0.539],
                [0.066, 0.086, 0.0125],
                [1.8e-3, 1.3e-3, 1.8e-3],
                [0.3e-3, 0.4e-3, 0.3e-3],
                [0.15e-3, 0.15e-3, 0.04e-3],
            ]
        ),
        armature=_frozen(jm * gear**2),
        force_limit=_frozen([97.6, 186.4, 89.4, 24.2, 20.1, 21.3]),
    )


VX300_BETA = -math.atan2(0.300, 0.05955)
VX300_A2 = math.hypot(0.05955, 0.300)


def _vx300() -> Robot:
    return Robot(
        name="vx300",
        description=(
            "Interbotix ViperX 300 5-DOF, standard DH equivalent to its URDF up to "
            "ee_gripper_link. Masses from capsule volumes at 700 kg/m^3 (a hollow aluminium "
            "and servo arm; about 2.8 kg in all); armature and torque limits after Dynamixel "
            "XM540/XM430 servos (approximate)."
        ),
        dh=_frozen(
            [
                [0.0, -_PI / 2, 0.12675, 0.0],
                [VX300_A2, _PI, 0.0, VX300_BETA],
                [0.300, 0.0, 0.0, VX300_BETA],
                [0.0, _PI / 2, 0.0, _PI / 2],
                [0.0, 0.0, 0.17694, 0.0],
            ]
        ),
        qlim=_frozen(
            [
                [-_PI, _PI],
                [-1.8500, 1.7628],
                [-1.6057, 1.7628],
                [-2.2689, 1.8675],
                [-_PI, _PI],
            ]
        ),
        max_velocity=_frozen([2.0, 2.0, 2.0, 3.0, 3.0]),
        max_acceleration=_frozen([5.0, 5.0, 5.0, 8.0, 8.0]),
        link_radii=_frozen([0.045, 0.035, 0.03, 0.03, 0.025]),
        configurations={
            "home": _frozen(np.zeros(5)),  # Interbotix's home pose: upper arm up, forearm level
            "sleep": _frozen([0.0, -1.80, 1.55, 0.80, 0.0]),
        },
        density=700.0,
        armature=_frozen([0.05, 0.1, 0.05, 0.02, 0.01]),
        force_limit=_frozen([10.0, 20.0, 10.0, 5.0, 3.0]),
    )


_BUILTIN = {"puma560": _puma560, "vx300": _vx300}


def robot_names() -> tuple[str, ...]:
    """Names accepted by :func:`get_robot`."""
    return tuple(sorted(_BUILTIN))


def get_robot(name: str) -> Robot:
    """A built-in robot by name (``puma560`` = Robot 1, 6-DOF; ``vx300`` = Robot 2, 5-DOF)."""
    try:
        return _BUILTIN[name]()
    except KeyError:
        raise RobotFileError(
            f"unknown robot {name!r}. Available: {list(robot_names())}, or a path to a robot TOML file"
        ) from None


def load_robot(spec: str | Path) -> Robot:
    """A built-in name, or a path to a robot TOML file (see :func:`robot_from_dict`)."""
    if isinstance(spec, str) and spec in _BUILTIN:
        return get_robot(spec)
    path = Path(spec)
    if path.suffix != ".toml" and not path.exists():
        return get_robot(str(spec))
    return robot_from_dict(read_toml(path, RobotFileError, "robot"), source=str(path))


# ---------------------------------------------------------------------------------------------
# Validation of user robot files

_REQUIRED = ("name", "dh", "qlim", "max_velocity", "max_acceleration", "link_radii")
_OPTIONAL = (
    "base",
    "tool",
    "configurations",
    "link_mass",
    "link_com",
    "link_inertia",
    "density",
    "armature",
    "force_limit",
    "description",
)


def _transform(value: Any, where: str, ck: TableChecker) -> np.ndarray:
    """A ``{position = [x, y, z], rpy = [r, p, y]}`` table -> (4, 4)."""
    ck.keys(value, where, {"position", "rpy"})
    position = ck.numbers(value.get("position", [0, 0, 0]), f"{where}.position", (3,))
    rpy = ck.numbers(value.get("rpy", [0, 0, 0]), f"{where}.rpy", (3,))
    return pose(position, rpy)


def robot_from_dict(data: Mapping[str, Any], source: str = "<robot>") -> Robot:
    """Build and validate a :class:`Robot` from a TOML table; errors name ``source`` and the key.

    Keys: ``name``; ``dh`` (n rows ``[a, alpha, d, offset]``); ``qlim`` (n rows ``[lo, hi]``);
    ``max_velocity``, ``max_acceleration``, ``link_radii`` (n values each); optional ``base`` and
    ``tool`` (``{position, rpy}``), ``configurations`` (name -> n values; ``home`` defaults to the
    middle of the limits), ``link_mass`` / ``link_com`` / ``link_inertia``, ``density``,
    ``armature``, ``force_limit``, ``description``.
    """

    ck = TableChecker(source, RobotFileError)
    ck.keys(data, "", set(_REQUIRED) | set(_OPTIONAL), set(_REQUIRED))
    name = data["name"]
    if not isinstance(name, str) or not name.replace("_", "").isalnum():
        raise ck.fail("name", f"expected letters, digits and '_', got {name!r}")
    if not isinstance(data["dh"], list) or not data["dh"]:
        raise ck.fail("dh", "expected a list of rows [a, alpha, d, offset], one per joint")
    n = len(data["dh"])
    dh = ck.numbers(data["dh"], "dh", (n, 4))
    qlim = ck.numbers(data["qlim"], "qlim", (n, 2))
    bad = np.flatnonzero(qlim[:, 0] >= qlim[:, 1])
    if bad.size:
        i = int(bad[0])
        raise ck.fail(f"qlim[{i}]", f"lower must be < upper, got {qlim[i].tolist()}")
    fields: dict[str, Any] = {}
    for key in ("max_velocity", "max_acceleration", "link_radii"):
        arr = ck.numbers(data[key], key, (n,))
        if np.any(arr <= 0):
            raise ck.fail(key, f"every value must be > 0, got {arr.tolist()}")
        fields[key] = _frozen(arr)
    for key in ("armature", "force_limit", "link_mass"):
        if key in data:
            arr = ck.numbers(data[key], key, (n,))
            if np.any(arr < 0):
                raise ck.fail(key, f"every value must be >= 0, got {arr.tolist()}")
            fields[key] = _frozen(arr)
    for key in ("link_com", "link_inertia"):
        if key in data:
            if "link_mass" not in data:
                raise ck.fail(key, "needs link_mass")
            fields[key] = _frozen(ck.numbers(data[key], key, (n, 3)))
    if "link_mass" in data:
        fields.setdefault("link_com", _frozen(np.zeros((n, 3))))
        fields.setdefault("link_inertia", _frozen(np.full((n, 3), 1e-4)))
    if "density" in data:
        density = ck.numbers(data["density"], "density", ())
        if density <= 0:
            raise ck.fail("density", f"must be > 0, got {float(density)}")
        fields["density"] = float(density)
    configurations: dict[str, np.ndarray] = {}
    confs = data.get("configurations", {})
    if not isinstance(confs, dict):
        raise ck.fail("configurations", "expected a table of name = [q1, ..., qn]")
    for cname, q in confs.items():
        arr = ck.numbers(q, f"configurations.{cname}", (n,))
        outside = np.flatnonzero((arr < qlim[:, 0]) | (arr > qlim[:, 1]))
        if outside.size:
            j = int(outside[0])
            raise ck.fail(
                f"configurations.{cname}[{j}]", f"{arr[j]} is outside qlim[{j}] = {qlim[j].tolist()}"
            )
        configurations[cname] = _frozen(arr)
    configurations.setdefault("home", _frozen(qlim.mean(axis=1)))
    if "base" in data:
        fields["base"] = _frozen(_transform(data["base"], "base", ck))
    if "tool" in data:
        fields["tool"] = _frozen(_transform(data["tool"], "tool", ck))
    if "description" in data:
        fields["description"] = str(data["description"])
    return Robot(
        name=name, dh=_frozen(dh), qlim=_frozen(qlim), configurations=configurations, **fields
    )

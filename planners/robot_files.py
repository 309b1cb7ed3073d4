"""Robots by name and from files: the one place a robot source plugs in.

* :func:`get_robot`: the paper's two arms (:mod:`planners.arms`) and the arms shipped in
  ``assets/robots/<name>/<name>.toml``;
* :func:`load_robot`: a name, or a robot file: a TOML table (:func:`robot_from_dict`), a URDF
  or an MJCF. URDF and MJCF are read by MuJoCo's compiler, on the simulator's side
  (:mod:`sim.robot_import`), which registers its reader here with :func:`register_reader`:
  this package never imports MuJoCo.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from planners.errors import RobotFileError
from planners.robots import Robot, frozen, joints_chain, mdh_chain
from planners.tables import TableChecker, quote
from planners.toml_io import read_toml
from planners.transforms import pose

ROBOT_DIR = Path(__file__).resolve().parent.parent / "assets" / "robots"
ROBOT_SUFFIXES = (".toml", ".urdf", ".xml")
_READERS: dict[str, Callable[[Path], Robot]] = {}


def register_reader(suffixes: tuple[str, ...], reader: Callable[[Path], Robot]) -> None:
    """Read robot files ending in ``suffixes`` (e.g. ``(".urdf", ".xml")``) with ``reader``."""
    for suffix in suffixes:
        _READERS[suffix.lower()] = reader


def _builtin() -> dict[str, Callable[[], Robot]]:
    from planners import arms

    return arms.BUILTIN


def _shipped() -> dict[str, Path]:
    return {p.stem: p for p in ROBOT_DIR.glob("*/*.toml") if p.stem == p.parent.name}


def robot_names() -> tuple[str, ...]:
    """Names accepted by :func:`get_robot`: the paper's two arms, and the arms shipped in
    ``assets/robots/<name>/<name>.toml``."""
    return tuple(sorted(set(_builtin()) | set(_shipped())))


def get_robot(name: str) -> Robot:
    """A robot by name (``puma560`` = Robot 1, 6-DOF; ``vx300`` = Robot 2, 5-DOF; the shipped
    arms, :func:`robot_names`)."""
    builtin = _builtin()
    if name in builtin:
        return builtin[name]()
    shipped = _shipped()
    if name in shipped:
        return read_robot_toml(shipped[name])
    raise RobotFileError(
        f"unknown robot {quote(name)}. Available: {list(robot_names())}, or a path to a robot file "
        "(.toml, .urdf or MJCF .xml)"
    )


def is_robot_file(spec: str | Path) -> bool:
    """``spec`` names a file (by its suffix) rather than a robot by name."""
    return Path(spec).suffix.lower() in ROBOT_SUFFIXES


_LOADED: dict[tuple, Robot] = {}  # robot files read, by (path, mtime, size, package paths)


def load_robot(spec: str | Path) -> Robot:
    """A name (:func:`get_robot`), or a path to a robot file: ``.toml``
    (:func:`robot_from_dict`), ``.urdf`` or MJCF ``.xml`` (read by MuJoCo's compiler,
    :mod:`sim.robot_import`)."""
    if not is_robot_file(spec):
        return get_robot(str(spec))
    path = Path(spec)
    suffix = path.suffix.lower()
    if not path.is_file():
        raise RobotFileError(f"{path}: no such robot file")
    # A file read once per process while it is unchanged (a sweep loads the same arm for
    # every run: 16 ms a URDF); a Robot is immutable, so one is shared.
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size,
           os.environ.get("ARMSIM_PACKAGE_PATH"), os.environ.get("ROS_PACKAGE_PATH"))  # fmt: skip
    if key in _LOADED:
        return _LOADED[key]
    if suffix == ".toml":
        robot = read_robot_toml(path)
    elif suffix in _READERS:
        robot = _READERS[suffix](path)
    else:
        robot = None
    if robot is not None:
        if len(_LOADED) >= 64:
            _LOADED.pop(next(iter(_LOADED)))
        _LOADED[key] = robot
        return robot
    raise RobotFileError(
        f"{path}: reading a {suffix} robot takes MuJoCo's compiler, which planners/ does not "
        "import: import sim.robot_import first (armsim's commands do)"
    )


def read_robot_toml(path: Path) -> Robot:
    """A robot TOML file (:func:`robot_from_dict`)."""
    return robot_from_dict(read_toml(Path(path), RobotFileError, "robot"), source=str(path))


# ---------------------------------------------------------------------------------------------
# Validation of user robot files

_CHAINS = ("dh", "mdh", "joints")
_REQUIRED = ("name", "qlim", "max_velocity", "max_acceleration", "link_radii")
_OPTIONAL = (
    *_CHAINS,
    "base",
    "tool",
    "configurations",
    "link_mass",
    "link_com",
    "link_inertia",
    "density",
    "armature",
    "damping",
    "force_limit",
    "description",
)
_JOINT_KEYS = {"position", "rpy", "axis", "type"}
# Physical ranges of a robot file's numbers, (low, high, low excluded): what a real arm can have
# and MuJoCo accepts (a zero force limit would be MuJoCo's "no limit"; a mass below 1 g or a
# density below air's, a body MuJoCo refuses).
RANGES: dict[str, Any] = {
    "qlim": 1e3,  # [rad or m], each side
    "max_velocity": (1e-2, 1e3, False),  # [rad/s]
    "max_acceleration": (1e-2, 1e5, False),  # [rad/s^2]
    "link_radii": (1e-4, 10.0, False),  # [m]
    "armature": (0.0, 1e3, False),  # [kg m^2]
    "damping": (0.0, 1e5, False),  # [N m s/rad]
    "force_limit": (0.0, 1e6, True),  # [N m], > 0
    "link_mass": (1e-3, 1e4, False),  # [kg]
    "link_com": (-10.0, 10.0, False),  # [m]
    "link_inertia": (1e-9, 1e4, False),  # [kg m^2]
    "density": (1.0, 1e5, False),  # [kg/m^3]
}


def _transform(value: Any, where: str, ck: TableChecker) -> np.ndarray:
    """A ``{position = [x, y, z], rpy = [r, p, y]}`` table -> (4, 4)."""
    ck.keys(value, where, {"position", "rpy"})
    position = ck.numbers(value.get("position", [0, 0, 0]), f"{where}.position", (3,))
    rpy = ck.numbers(value.get("rpy", [0, 0, 0]), f"{where}.rpy", (3,))
    return pose(position, rpy)


def _chain(data: Mapping[str, Any], ck: TableChecker) -> tuple[int, dict[str, Any]]:
    """The joint count and the chain fields of :class:`Robot` from ``dh``, ``mdh`` or
    ``joints`` (exactly one of them)."""
    given = [k for k in _CHAINS if k in data]
    if len(given) != 1:
        raise ck.fail("", f"give the chain as exactly one of {list(_CHAINS)}, got {given}")
    key = given[0]
    rows = data[key]
    if not isinstance(rows, list) or not rows:
        what = (
            "tables {position, rpy, axis, type}"
            if key == "joints"
            else "rows [a, alpha, d, offset]"
        )
        raise ck.fail(key, f"expected a list of {what}, one per joint")
    n = len(rows)
    if key == "dh":
        return n, {"dh": frozen(ck.numbers(rows, "dh", (n, 4)))}
    if key == "mdh":
        base, fixed, offset = mdh_chain(ck.numbers(rows, "mdh", (n, 4)))
        return n, {"base": base, "fixed": frozen(fixed), "joint_offset": frozen(offset)}
    origins, axes, prismatic = np.empty((n, 4, 4)), np.empty((n, 3)), np.zeros(n, dtype=bool)
    for i, joint in enumerate(rows):
        where = f"joints[{i}]"
        ck.keys(joint, where, _JOINT_KEYS, {"axis"})
        origins[i] = _transform({k: joint[k] for k in ("position", "rpy") if k in joint}, where, ck)
        axes[i] = ck.numbers(joint["axis"], f"{where}.axis", (3,))
        if np.linalg.norm(axes[i]) < 1e-9:
            raise ck.fail(f"{where}.axis", f"must not be zero, got {axes[i].tolist()}")
        kind = joint.get("type", "revolute")
        if kind not in ("revolute", "prismatic"):
            raise ck.fail(f"{where}.type", f"expected 'revolute' or 'prismatic', got {quote(kind)}")
        prismatic[i] = kind == "prismatic"
    base, fixed, _ = joints_chain(origins, axes)
    prismatic.setflags(write=False)
    return n, {"base": base, "fixed": frozen(fixed), "prismatic": prismatic}


def robot_from_dict(data: Mapping[str, Any], source: str = "<robot>") -> Robot:
    """Build and validate a :class:`Robot` from a TOML table; errors name ``source`` and the key.

    Keys: ``name``; the chain as one of ``dh`` (n rows ``[a, alpha, d, offset]``, standard DH),
    ``mdh`` (n rows ``[a_{i-1}, alpha_{i-1}, d_i, offset_i]``, modified DH) or ``joints`` (n
    tables ``{position, rpy, axis, type}``: the joint's origin in the previous link's frame as
    URDF gives it, the axis in the joint frame, ``revolute`` or ``prismatic``); ``qlim`` (n rows
    ``[lo, hi]``); ``max_velocity``, ``max_acceleration``, ``link_radii`` (n values each);
    optional ``base`` and ``tool`` (``{position, rpy}``; the tool in frame n of the chain),
    ``configurations`` (name -> n values; ``home`` defaults to the middle of the limits),
    ``link_mass`` / ``link_com`` / ``link_inertia``, ``density``, ``armature``, ``damping``,
    ``force_limit``, ``description``.
    """

    ck = TableChecker(source, RobotFileError)
    ck.keys(data, "", set(_REQUIRED) | set(_OPTIONAL), set(_REQUIRED))
    name = data["name"]
    if not isinstance(name, str) or not name.replace("_", "").isalnum():
        raise ck.fail("name", f"expected letters, digits and '_', got {quote(name)}")
    n, fields = _chain(data, ck)
    qlim = ck.within(
        ck.numbers(data["qlim"], "qlim", (n, 2)), "qlim", -RANGES["qlim"], RANGES["qlim"]
    )
    bad = np.flatnonzero(qlim[:, 0] >= qlim[:, 1])
    if bad.size:
        i = int(bad[0])
        raise ck.fail(f"qlim[{i}]", f"lower must be < upper, got {qlim[i].tolist()}")
    for key in ("max_velocity", "max_acceleration", "link_radii", "armature", "damping",
                "force_limit", "link_mass"):  # fmt: skip
        if key in data:
            lo, hi, lo_open = RANGES[key]
            fields[key] = frozen(ck.within(ck.numbers(data[key], key, (n,)), key, lo, hi, lo_open))
    for key in ("link_com", "link_inertia"):
        if key in data:
            if "link_mass" not in data:
                raise ck.fail(key, "needs link_mass")
            lo, hi, lo_open = RANGES[key]
            fields[key] = frozen(
                ck.within(ck.numbers(data[key], key, (n, 3)), key, lo, hi, lo_open)
            )
    if "link_inertia" in data:
        I = fields["link_inertia"]
        for i in range(n):  # a real body's principal moments: each at most the sum of the others
            for k in range(3):
                if I[i, k] > I[i, (k + 1) % 3] + I[i, (k + 2) % 3]:
                    raise ck.fail(
                        f"link_inertia[{i}]",
                        f"{I[i].tolist()} is no real body's: moment {k + 1} exceeds the other two's sum",
                    )
    if "link_mass" in data:
        fields.setdefault("link_com", frozen(np.zeros((n, 3))))
        fields.setdefault("link_inertia", frozen(np.full((n, 3), 1e-4)))
    if "density" in data:
        lo, hi, lo_open = RANGES["density"]
        fields["density"] = float(
            ck.within(ck.numbers(data["density"], "density", ()), "density", lo, hi)
        )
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
                f"configurations.{cname}[{j}]",
                f"{arr[j]} is outside qlim[{j}] = {qlim[j].tolist()}",
            )
        configurations[cname] = frozen(arr)
    configurations.setdefault("home", frozen(qlim.mean(axis=1)))
    chain_base = fields.pop("base", np.eye(4))
    user_base = _transform(data["base"], "base", ck) if "base" in data else np.eye(4)
    fields["base"] = frozen(user_base @ chain_base)
    if "tool" in data:
        fields["tool"] = frozen(_transform(data["tool"], "tool", ck))
    if "description" in data:
        fields["description"] = str(data["description"])
    return Robot(name=name, qlim=frozen(qlim), configurations=configurations, **fields)

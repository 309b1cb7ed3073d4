"""A run's output folder (README: output layout, a contract): ``DIR/scene.xml``,
``DIR/metrics.json``, ``DIR/{shortest,avoiding}/trajectory.npz``, the plots and the MP4s.

The folder is written under a temporary name beside DIR (:func:`staging`) and renamed into
place at the end (:func:`move_into_place`), so it appears whole or not at all; an existing DIR
is replaced only with ``force``. A process killed outright cannot remove its temporary
folder: :func:`remove_leftovers` does, from the process that started it.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from planners.errors import OutputError, OutputExistsError
from planners.kinematics import tool_positions
from planners.plan import PlannedPath
from planners.robots import Robot
from planners.tables import shorten
from sim.simulate import SimResult

# The longest name armsim makes beside an output folder DIR: ".DIR.armsim-<pid>-XXXXXXXX" (a
# staging or an old folder), and the longest path inside it.
_BESIDE = len(".armsim-4194304-XXXXXXXX.")
_INSIDE = len("/avoiding/trajectory.npz")


def refuse_existing(out: Path, force: bool) -> None:
    """An existing ``out`` is a user error unless ``force``; so is a folder that could not be
    written (:func:`check_writable`): both found before any work."""
    if out.exists() and not force:
        raise OutputExistsError(f"{out} exists; pass --force to replace it (nothing was written)")
    check_writable(out)


def check_writable(out: Path) -> None:
    """Raise OutputError unless ``out`` can be made: its name (and the temporary names beside
    it) within the filesystem's NAME_MAX, its path within PATH_MAX, its nearest existing
    ancestor a folder this process can create folders in (tried, not inferred from the mode
    bits: root ignores them, a read-only filesystem does not)."""
    out = Path(out)
    shown = shorten(out)
    ancestor = out.absolute().parent
    while not ancestor.exists():
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise OutputError(f"output folder {shown}: {shorten(ancestor)} is not a folder")
    name_max = _pathconf(ancestor, "PC_NAME_MAX", 255)
    for part in out.parts:
        if len(part.encode()) > name_max:
            raise OutputError(
                f"output folder {shown}: the name {shorten(part, 40)} is {len(part.encode())} "
                f"bytes; this filesystem takes {name_max} (shorten the scenario's name or --out)"
            )
    if len(out.name.encode()) + _BESIDE > name_max:
        raise OutputError(
            f"output folder {shown}: a name of {len(out.name.encode())} bytes leaves no room "
            f"for the temporary folder beside it: at most {name_max - _BESIDE} "
            "(shorten the scenario's name or --out)"
        )
    path_max = _pathconf(ancestor, "PC_PATH_MAX", 4096)
    if len(str(out.absolute()).encode()) + _BESIDE + _INSIDE >= path_max:
        raise OutputError(f"output folder {shown}: the path is longer than this system takes")
    # The probe's name is chosen first and it is removed in a ``finally``: a Ctrl-C that came
    # between tempfile.mkdtemp's making it and the removal left it behind (a signal test found
    # one); the exception now unwinds through the removal.
    probe = ancestor / f".armsim-probe-{os.getpid()}-{os.urandom(4).hex()}"
    try:
        os.mkdir(probe, 0o700)
    except OSError as exc:
        raise OutputError(
            f"output folder {shown}: cannot write into {shorten(ancestor)}: "
            f"{exc.strerror or exc}"
        ) from None
    finally:
        with contextlib.suppress(OSError):
            os.rmdir(probe)


def _pathconf(path: Path, name: str, default: int) -> int:
    try:
        return int(os.pathconf(path, name))
    except (OSError, ValueError):
        return default


def staging(out: Path) -> Path:
    """A new private folder beside ``out`` to write its content into
    (``.<name>.armsim-<pid>-XXXX``: :func:`remove_leftovers` knows whose it is)."""
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        return Path(tempfile.mkdtemp(prefix=_prefix(out, os.getpid()), dir=out.parent))
    except OSError as exc:
        raise OutputError(f"output folder {shorten(out)}: {exc.strerror or exc}") from None


def _prefix(out: Path, pid: int) -> str:
    return f".{out.name}.armsim-{pid}-"


def write_trajectory(path: Path, robot: Robot, planned: PlannedPath, sim: SimResult) -> None:
    """``trajectory.npz``: the planned path every 1 ms and its simulation (README). Stored
    uncompressed: the arrays are float samples, which deflate shrinks by 10 % at 25 times the
    cost (a 220 s path: 129 MB in 0.3 s, against 115 MB in 7.2 s)."""
    traj = planned.trajectory
    np.savez(
        path,
        t=traj.t,
        q=traj.q,
        qd=traj.qd,
        qdd=traj.qdd,
        sim_t=sim.t,
        sim_q=sim.qpos,
        sim_qd=sim.qvel,
        sim_qdd=sim.qdd,
        sim_qacc_mujoco=sim.qacc,
        sim_q_ref=sim.q_ref,
        sim_qd_ref=sim.qd_ref,
        sim_qdd_ref=sim.qdd_ref,
        sim_tau_ref=sim.reference_torque,
        sim_ctrl=sim.ctrl,
        sim_actuator_force=sim.actuator_force,
        sim_ee=sim.ee,
        ee=tool_positions(robot, traj.q),
        node_times=traj.node_times,
        node_q=traj.nodes,
        waypoint_index=planned.waypoint_index,
    )


def move_into_place(tmp: Path, out: Path, force: bool) -> None:
    """Rename the finished ``tmp`` to ``out`` (replacing it only with ``force``).

    Atomic for readers and safe under concurrent ``--force`` runs into one ``out``: an
    existing ``out`` is first renamed to a fresh name of this process's, then ``tmp`` renamed
    into its place; where another run put its folder there in between (the rename finds
    ``out`` not empty), this one tries again. The last to finish wins; each ``out`` seen is
    one run's whole folder."""
    tmp.chmod(0o755)  # mkdtemp makes it private; the result is an ordinary folder
    for _ in range(1000):
        if out.exists():
            if not force:
                raise OutputExistsError(f"{out} appeared while running; nothing was replaced")
            old = Path(tempfile.mkdtemp(prefix=_prefix(out, os.getpid()), dir=out.parent))
            try:
                out.rename(old)  # onto the empty folder: allowed, atomic
            except FileNotFoundError:  # another run moved it first
                pass
            shutil.rmtree(old, ignore_errors=True)
        try:
            tmp.rename(out)
            return
        except OSError as exc:  # another run's folder is there now (ENOTEMPTY / EEXIST)
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                raise
    raise OutputExistsError(f"{out}: other runs kept replacing it; this run's result was dropped")


def _staging_folders(folder: Path, name: str = "*"):
    """(path, pid) of every temporary folder :func:`staging` (or :func:`move_into_place`)
    made in ``folder``, for output folders called ``name`` (a glob)."""
    for tmp in Path(folder).glob(f".{name}.armsim-*-*"):
        pid = tmp.name.rsplit(".armsim-", 1)[1].split("-", 1)[0]
        if tmp.is_dir() and pid.isdigit():
            yield tmp, int(pid)


def remove_leftovers(out: Path) -> None:
    """Remove the temporary folders made beside ``out`` for processes that no longer run (a
    killed writer's); a live process's are its own."""
    out = Path(out)
    for tmp, pid in _staging_folders(out.parent, glob.escape(out.name)):
        if not _alive(pid):
            shutil.rmtree(tmp, ignore_errors=True)


def remove_dead_staging(folder: Path) -> None:
    """Remove every temporary folder in ``folder`` (of any output folder there) whose process
    no longer runs: what a sweep's driver does for its killed workers, and at its next start
    for a killed driver's."""
    for tmp, pid in _staging_folders(folder):
        if not _alive(pid):
            shutil.rmtree(tmp, ignore_errors=True)


def remove_own_staging(out: Path) -> None:
    """Remove this process's temporary folders beside ``out`` (its staging and old folders):
    what a worker stopped by SIGTERM does before it leaves."""
    out = Path(out)
    for tmp, pid in _staging_folders(out.parent, glob.escape(out.name)):
        if pid == os.getpid():
            shutil.rmtree(tmp, ignore_errors=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True

"""A run's output folder (README: output layout, a contract): ``DIR/scene.xml``,
``DIR/metrics.json``, ``DIR/{shortest,avoiding}/trajectory.npz``, the plots and the MP4s.

The folder is written under a temporary name beside DIR (:func:`staging`) and renamed into
place at the end (:func:`move_into_place`), so it appears whole or not at all; an existing DIR
is replaced only with ``force``. A process killed outright cannot remove its temporary
folder: :func:`remove_leftovers` does, from the process that started it.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import numpy as np

from planners.errors import OutputExistsError
from planners.kinematics import tool_positions
from planners.plan import PlannedPath
from planners.robots import Robot
from sim.simulate import SimResult


def refuse_existing(out: Path, force: bool) -> None:
    """An existing ``out`` is a user error unless ``force``."""
    if out.exists() and not force:
        raise OutputExistsError(f"{out} exists; pass --force to replace it (nothing was written)")


def staging(out: Path) -> Path:
    """A new private folder beside ``out`` to write its content into (``.<name>.XXXX``)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))


def write_trajectory(path: Path, robot: Robot, planned: PlannedPath, sim: SimResult) -> None:
    """``trajectory.npz``: the planned path every 1 ms and its simulation (README)."""
    traj = planned.trajectory
    np.savez_compressed(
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
    """Rename the finished ``tmp`` to ``out`` (replacing it only with ``force``)."""
    tmp.chmod(0o755)  # mkdtemp makes it private; the result is an ordinary folder
    if out.exists():
        if not force:
            raise OutputExistsError(f"{out} appeared while running; nothing was replaced")
        old = out.with_name(f".{out.name}.old")
        shutil.rmtree(old, ignore_errors=True)
        out.rename(old)
        tmp.rename(out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        tmp.rename(out)


def remove_leftovers(out: Path) -> None:
    """Remove the temporary folders :func:`staging` made for ``out`` (a killed writer's)."""
    out = Path(out)
    for tmp in out.parent.glob(f".{out.name}.*"):
        if tmp.is_dir():
            shutil.rmtree(tmp, ignore_errors=True)

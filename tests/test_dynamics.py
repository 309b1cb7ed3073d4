"""Inverse dynamics (RNEA) against MuJoCo's mj_inverse and the Robotics Toolbox's rne, and
torque limits in the time-optimal law, judged in simulation."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

import sim.robot_import  # noqa: F401
from planners import ScenarioError, get_robot, load_robot
from planners.dynamics import inverse_dynamics, link_inertias
from planners.robot_files import ROBOT_DIR
from planners.scenario import scenario_from_dict
from planners.toml_io import read_toml
from sim.evaluate import evaluate
from sim.mjcf import robot_xml
from sim.scene import compile_scene, scene_xml
from sim.verdict import judge

SHELF = Path(__file__).resolve().parent.parent / "assets" / "scenarios" / "puma_shelf.toml"


def _samples(robot, count=100, seed=0):
    rng = np.random.default_rng(seed)
    q = robot.qlim[:, 0] + rng.random((count, robot.n)) * np.ptp(robot.qlim, axis=1)
    return q, rng.normal(size=(count, robot.n)) * 2.0, rng.normal(size=(count, robot.n)) * 5.0


def _mj_inverse(model, q, qd, qdd):
    data = mujoco.MjData(model)
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    out = np.empty_like(q)
    for k in range(len(q)):
        data.qpos[:], data.qvel[:], data.qacc[:] = q[k], qd[k], qdd[k]
        mujoco.mj_inverse(model, data)
        out[k] = data.qfrc_inverse
    return out


@pytest.mark.parametrize("name", ["puma560", "ur5e", "panda"])
@pytest.mark.parametrize("gravcomp", [1.0, 0.0])
def test_rnea_equals_mj_inverse_on_the_generated_model(name, gravcomp):
    """Gravity compensated (the generated models) and not: equal to 1e-9 N m."""
    robot = get_robot(name)
    model = mujoco.MjModel.from_xml_string(robot_xml(robot))
    model.body_gravcomp[1:] = gravcomp
    robot = replace(robot, gravcomp=np.full(robot.n, gravcomp))
    q, qd, qdd = _samples(robot)
    ref = _mj_inverse(model, q, qd, qdd)
    np.testing.assert_allclose(inverse_dynamics(robot, q, qd, qdd), ref, atol=1e-9, rtol=0)
    assert np.abs(ref).max() > 5.0  # the torques are not trivially small


@pytest.mark.parametrize("path", ["ur5e/ur5e.urdf", "panda/panda.xml", "puma560.xml"])
def test_rnea_equals_mj_inverse_on_an_imported_model(path):
    """The mass properties read back from a compiled URDF / MJCF (welded bodies combined)."""
    robot = load_robot(ROBOT_DIR / path)
    model = compile_scene(scene_xml(robot), robot)
    q, qd, qdd = _samples(robot, seed=1)
    np.testing.assert_allclose(
        inverse_dynamics(robot, q, qd, qdd), _mj_inverse(model, q, qd, qdd), atol=1e-9, rtol=0
    )


def test_rnea_equals_the_robotics_toolbox_rne():
    """The toolbox's own Puma 560 (friction off), given the inertias made physical (its link 3
    moments, 0.066 + 0.0125 < 0.086 kg m^2, are not a real body's; MuJoCo refuses them)."""
    rtb = pytest.importorskip("roboticstoolbox")
    puma = rtb.models.DH.Puma560().nofriction(coulomb=True, viscous=True)
    robot = get_robot("puma560")
    for link, inertia in zip(puma.links, link_inertias(robot)[2], strict=True):
        link.I = inertia
    robot = replace(robot, gravcomp=np.zeros(robot.n))
    q, qd, qdd = _samples(robot, count=20, seed=2)
    ref = np.array([puma.rne(q[k], qd[k], qdd[k]) for k in range(len(q))])
    np.testing.assert_allclose(inverse_dynamics(robot, q, qd, qdd), ref, atol=1e-9, rtol=0)


def _shelf(max_torque=None, timing="time_optimal"):
    """The Puma shelf demo with 10x its velocity and 20x its acceleration limits: torque binds."""
    robot = get_robot("puma560")
    data = read_toml(SHELF, ScenarioError, "scenario")
    data["timing"] = {"method": timing}
    data["limits"] = {"max_velocity": (robot.max_velocity * 10).tolist(),
                      "max_acceleration": (robot.max_acceleration * 20).tolist()}  # fmt: skip
    if max_torque is not None:
        data["limits"]["max_torque"] = max_torque
    return scenario_from_dict(data, source=str(SHELF), base_dir=SHELF.parent)


@pytest.fixture(scope="module")
def shelf_runs():
    return {torque: evaluate(_shelf(torque)) for torque in (None, "actuator")}


def test_raised_velocity_limits_saturate_the_actuators_and_the_verdict_says_so(shelf_runs):
    ev = shelf_runs[None]
    limit = ev.sims["avoiding"].force_limit
    for name in ("shortest", "avoiding"):
        traj = ev.result.path(name).trajectory
        t = np.arange(0.0, traj.duration, 1e-3)
        tau = inverse_dynamics(ev.result.scenario.robot, *traj.at(t))
        assert np.any(np.abs(tau) > limit)  # the plan itself asks for more than the motors have
        verdict = judge(name, ev.sims[name], traj, ev.result.scenario.robot)
        assert "actuator-saturation" in {f.kind for f in verdict.faults}


def test_a_torque_limited_plan_stays_within_the_force_limits_in_simulation(shelf_runs):
    ev, fast = shelf_runs["actuator"], shelf_runs[None]
    robot = ev.result.scenario.robot
    for name in ("shortest", "avoiding"):
        traj = ev.result.path(name).trajectory
        t = np.arange(0.0, traj.duration, 5e-4)
        tau = inverse_dynamics(robot, *traj.at(t))
        assert np.all(np.abs(tau) <= robot.max_torque * (1 + 1e-6))
        assert np.abs(tau).max(axis=0)[0] > 0.95 * robot.max_torque[0]  # torque binds on joint 1
        sim = ev.sims[name]
        until = sim.duration  # the shortest path hits obstacles by design: judged until then
        first = sim.contacts.summary()["first_time"]
        if name == "shortest" and first is not None:
            until = min(until, first)
        moving = sim.t <= until
        assert np.all(np.abs(sim.actuator_force[moving]) < sim.force_limit)
        assert judge(name, sim, traj, robot).clean
        assert traj.duration > fast.result.path(name).trajectory.duration  # slower than unlimited


@pytest.mark.parametrize(
    "change,match",
    [
        ({"max_torque": "actuator", "timing": "quintic"}, "time_optimal"),
        ({"max_torque": [1.0, 1.0, 1.0], "timing": "time_optimal"}, "max_torque"),
        (
            {"max_torque": [1, 1, 1, 1, -1, 1], "timing": "time_optimal"},
            r"max_torque\[4\]: -1 is outside",
        ),
    ],
)
def test_bad_torque_limits_are_scenario_errors(change, match):
    with pytest.raises(ScenarioError, match=match):
        _shelf(change["max_torque"], change["timing"])


def test_torque_limits_need_link_masses():
    data = {"name": "x", "robot": "vx300", "timing": {"method": "time_optimal"}, "limits": {"max_torque": "actuator"},
            "waypoints": [{"position": [0.3, 0.0, 0.3]}, {"position": [0.3, 0.1, 0.3]}]}  # fmt: skip
    with pytest.raises(ScenarioError, match="no link masses"):
        scenario_from_dict(data, source="x.toml")

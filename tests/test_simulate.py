"""Simulation-based regression tests on the demo scenarios."""

import mujoco
import numpy as np
import pytest

from planners import SimulationError, get_robot
from planners.errors import SimulationError as SimErr
from planners.trajectory import joint_trajectory
from sim.scene import scene_model
from sim.simulate import CONTACT_KINDS, ROBOT_OBSTACLE, Simulator
from sim.verdict import tracking_bound

DEMOS = ["puma_shelf", "vx300_table"]


@pytest.mark.parametrize("name", DEMOS)
def test_obstacle_path_never_touches_an_obstacle(demo_sims, name):
    scenario, result, model, sims = demo_sims[name]
    summary = sims["avoiding"].contacts.summary(ROBOT_OBSTACLE)
    assert summary["count"] == 0 and summary["steps"] == 0


@pytest.mark.parametrize("name", DEMOS)
def test_shortest_path_hits_and_says_where(demo_sims, name):
    scenario, result, model, sims = demo_sims[name]
    summary = sims["shortest"].contacts.summary(
        ROBOT_OBSTACLE, [o.name for o in scenario.obstacles]
    )
    assert summary["count"] > 0 and summary["steps"] > 0
    assert 0.0 < summary["first_time"] < result.shortest.total_time
    assert summary["first_link"].startswith("link")
    assert summary["first_obstacle"].startswith("obstacle_")
    assert summary["max_penetration"] > 0
    # The planner predicted it: the first contact falls in a segment it flagged.
    k = int(np.searchsorted(result.shortest.trajectory.waypoint_times, summary["first_time"]) - 1)
    assert result.shortest.segment_clearance[k] < 0


@pytest.mark.parametrize("name", DEMOS)
def test_obstacles_are_solid(demo_sims, name):
    # Where the plan drives the arm into an obstacle the arm is stopped or pushed aside, so the
    # tracking error grows far beyond the servo's own lag.
    scenario, result, model, sims = demo_sims[name]
    sim = sims["shortest"]
    err = np.abs(sim.q_ref - sim.qpos).max()
    assert err > 10 * tracking_bound(scenario.robot).max()


@pytest.mark.parametrize("name", DEMOS)
def test_tracking_within_stated_bound(demo_sims, name):
    scenario, result, model, sims = demo_sims[name]
    sim = sims["avoiding"]
    moving = sim.t <= sim.duration
    err = np.abs(sim.q_ref - sim.qpos)[moving].max(axis=0)
    assert np.all(err <= tracking_bound(scenario.robot)), (err, tracking_bound(scenario.robot))


@pytest.mark.parametrize("name", DEMOS)
def test_tracked_peak_velocity_within_5_percent(demo_sims, name):
    scenario, result, model, sims = demo_sims[name]
    sim = sims["avoiding"]
    planned = np.abs(result.avoiding.trajectory.qd).max(axis=0)
    tracked = np.abs(sim.qvel).max(axis=0)
    moving = planned > 0.05  # joints that really move
    assert np.all(np.abs(tracked[moving] - planned[moving]) <= 0.05 * planned[moving])


@pytest.mark.parametrize("name", DEMOS)
def test_recorded_quantities_are_consistent(demo_sims, name):
    scenario, result, model, sims = demo_sims[name]
    sim = sims["avoiding"]
    dt = sim.timestep
    # Positions integrate the velocities (semi-implicit Euler: q' = q + dt v').
    np.testing.assert_allclose(np.diff(sim.qpos, axis=0), dt * sim.qvel[1:], atol=1e-12)
    # The realised acceleration follows the plan's (a 10 Hz servo lags it, so loosely).
    planned = result.avoiding.trajectory
    amax = scenario.robot.max_acceleration
    moving = sim.t <= sim.duration
    ref = planned.at(sim.t[moving])[2]
    assert np.abs(sim.qdd[moving] - ref).max(axis=0).max() < 1.0 * amax.max()
    np.testing.assert_allclose(np.diff(sim.t), dt)
    assert sim.qpos.shape == sim.q_ref.shape == (len(sim.t), scenario.robot.n)
    assert set(CONTACT_KINDS) >= {"robot-obstacle", "robot-floor", "robot-self"}


def test_no_feedforward_lags_more():
    robot = get_robot("vx300")
    model, _ = scene_model(robot)
    W = np.array([robot.home, robot.home + [0.5, -0.3, 0.4, 0.3, 0.2]])
    traj = joint_trajectory(W, robot.max_velocity, robot.max_acceleration)
    sim = Simulator(model, robot)
    with_ff = sim.run(traj)
    without = sim.run(traj, feedforward=False)
    e1 = np.abs(with_ff.q_ref - with_ff.qpos).max()
    e2 = np.abs(without.q_ref - without.qpos).max()
    assert e2 > 3 * e1


def test_divergence_is_an_error():
    robot = get_robot("puma560")
    model, _ = scene_model(robot)
    model.opt.timestep = 0.5  # far beyond the servos' stability limit
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    W = np.array([robot.home, robot.home + 0.8])
    traj = joint_trajectory(W, robot.max_velocity, robot.max_acceleration)
    with pytest.raises(SimErr, match="diverged"):
        Simulator(model, robot).run(traj)
    assert SimulationError is SimErr


def test_floor_and_self_contacts_are_classified():
    robot = get_robot("vx300")
    model, _ = scene_model(robot)
    sim = Simulator(model, robot)
    # Fold the arm down onto the floor: shoulder forward, elbow down.
    W = np.array([robot.home, [0.0, 1.7, 1.6, 0.0, 0.0]])
    traj = joint_trajectory(W, robot.max_velocity, robot.max_acceleration)
    res = sim.run(traj)
    kinds = {CONTACT_KINDS[k] for k in np.unique(res.contacts.kind)}
    assert "robot-floor" in kinds or "robot-self" in kinds
    assert "robot-obstacle" not in kinds
    assert np.isfinite(res.qpos).all()

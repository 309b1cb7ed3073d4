"""Simulation-based regression tests on the demo scenarios."""

import mujoco
import numpy as np
import pytest
from test_dynamics import _mj_inverse  # mj_inverse sample by sample

from planners import get_robot
from planners.collision import CollisionModel
from planners.errors import SimulationError
from planners.limits import Limits
from planners.segments import QuinticSegment
from planners.trajectory import assemble, joint_trajectory
from sim.scene import scene_model
from sim.simulate import CONTACT_KINDS, ROBOT_FLOOR, ROBOT_OBSTACLE, ROBOT_SELF, Simulator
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
    k = int(np.searchsorted(result.shortest.trajectory.node_times, summary["first_time"]) - 1)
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


def test_no_feedforward_lags_more():
    robot = get_robot("vx300")
    model, _ = scene_model(robot)
    W = np.array([robot.home, robot.home + [0.5, -0.3, 0.4, 0.3, 0.2]])
    traj = joint_trajectory(W, Limits(robot.max_velocity, robot.max_acceleration))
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
    traj = joint_trajectory(W, Limits(robot.max_velocity, robot.max_acceleration))
    with pytest.raises(SimulationError, match="diverged"):
        Simulator(model, robot).run(traj)


def _drive_to(robot, kind: str, seed: int = 0):
    """A configuration that touches only ``kind`` (floor or self) by the planner's exact
    distances, reached by a joint line from home that touches nothing else on the way."""
    world = CollisionModel.make(robot, ())
    rng = np.random.default_rng(seed)
    for _ in range(200):
        q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (512, robot.n))
        w = world.world(q)
        want, other = (w.floor, w.self) if kind == "floor" else (w.self, w.floor)
        for k in np.flatnonzero((want < -0.02) & (other > 0.02)):
            line = robot.home + np.linspace(0, 1, 400)[:, None] * (q[k] - robot.home)
            wl = world.world(line)
            if np.all((wl.self if kind == "floor" else wl.floor) > 0.005):
                return joint_trajectory(
                    np.stack([robot.home, q[k]]), Limits(robot.max_velocity, robot.max_acceleration)
                )
    raise AssertionError(f"no configuration touching only the {kind} found")


@pytest.mark.parametrize("robot_name", ["puma560", "vx300"])
@pytest.mark.parametrize("kind", ["floor", "self"])
def test_deliberate_floor_and_self_contacts_are_classified(robot_name, kind):
    robot = get_robot(robot_name)
    if robot_name == "puma560" and kind == "self":
        pytest.skip("the Puma's joint ranges keep its capsules apart (min self distance > 0)")
    model, _ = scene_model(robot)
    traj = _drive_to(robot, kind)
    res = Simulator(model, robot).run(traj)
    counts = {CONTACT_KINDS[k]: int((res.contacts.kind == k).sum()) for k in range(4)}
    expected = "robot-floor" if kind == "floor" else "robot-self"
    assert counts[expected] > 0
    assert sum(counts.values()) == counts[expected], counts
    s = res.contacts.summary(ROBOT_FLOOR if kind == "floor" else ROBOT_SELF)
    assert 0 < s["first_time"] <= traj.duration and s["max_penetration"] > 0


def test_hold_is_exact():
    """A trajectory that stays at home: the servos (gravity compensated) hold it exactly."""
    robot = get_robot("puma560")
    model, _ = scene_model(robot)
    seg = QuinticSegment.make(robot.home, robot.home, 1.0)
    traj = assemble([seg], np.stack([robot.home, robot.home]))
    res = Simulator(model, robot).run(traj)
    assert np.abs(res.qpos - robot.home).max() < 1e-9
    assert np.abs(res.qvel).max() < 1e-8 and len(res.contacts.kind) == 0


def test_single_joint_move_matches_the_servo_model():
    """Joint 1 of the Puma alone (vertical axis: its inertia does not change as it turns):
    the tracking error is the analytic PD response M e'' + kv e' + kp e = M qdd_ref, both as
    MuJoCo's implicit step integrates it and as the continuous ODE (within the O(w dt) of the
    discretisation)."""
    from scipy.integrate import solve_ivp

    robot = get_robot("puma560")
    model, _ = scene_model(robot)
    W = np.array([robot.home, robot.home + np.array([0.5, 0, 0, 0, 0, 0])])
    traj = joint_trajectory(W, Limits(robot.max_velocity, robot.max_acceleration))
    simulator = Simulator(model, robot)
    res = simulator.run(traj)
    data = mujoco.MjData(model)
    data.qpos[:] = robot.home
    mujoco.mj_forward(model, data)
    M = np.zeros((6, 6))
    mujoco.mj_fullM(model, data, M)
    m11, kp, kv, dt = M[0, 0], simulator.kp[0], simulator.kv[0], model.opt.timestep
    # The implicit step: (m + dt kv) dv = dt (kp (u - q) - kv v), q' = q + dt v'.
    q, v, qs = robot.home[0], 0.0, np.empty(len(res.t))
    for k in range(len(res.t)):
        qs[k] = q
        v += dt * (kp * (res.ctrl[k, 0] - q) - kv * v) / (m11 + dt * kv)
        q += dt * v
    e_sim = res.q_ref[:, 0] - res.qpos[:, 0]
    peak = np.abs(e_sim).max()
    assert peak > 1e-4  # a real lag to compare
    assert np.abs(qs - res.qpos[:, 0]).max() <= 0.01 * peak

    def rhs(t, y):
        return [y[1], traj.at(np.array([t]))[2][0, 0] - (kv * y[1] + kp * y[0]) / m11]

    ode = solve_ivp(rhs, (0, res.t[-1]), [0, 0], t_eval=res.t, max_step=dt, rtol=1e-9)
    assert np.abs(ode.y[0] - e_sim).max() <= 0.1 * peak
    assert np.abs(res.q_ref[:, 1:] - res.qpos[:, 1:]).max() < 0.2 * peak  # the others held


ARM_FILES = ["puma560", "vx300", "panda", "ur5e", "assets/robots/puma560.urdf",
             "assets/robots/vx300.xml", "assets/robots/panda/panda.xml",
             "assets/robots/ur5e/ur5e.urdf"]  # fmt: skip


@pytest.mark.parametrize("spec", ARM_FILES)
def test_reference_torque_equals_mj_inverse(spec):
    """The reference torque by the vectorised recursion on the compiled model's own mass
    properties (welded bodies merged, gravcomp, armature, damping) equals MuJoCo's
    mj_inverse sample by sample, for DH, TOML, URDF and MJCF arms, at random states."""
    import sim.robot_import  # noqa: F401  (reads URDF and MJCF arms)
    from planners.robot_files import load_robot

    robot = load_robot(spec)
    model, _ = scene_model(robot)
    sim = Simulator(model, robot)
    assert sim.bodies is not None
    rng = np.random.default_rng(3)
    q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (400, robot.n))
    qd, qdd = rng.normal(0, 2, q.shape), rng.normal(0, 10, q.shape)
    fast = sim._reference_torque(q, qd, qdd)
    np.testing.assert_allclose(fast, _mj_inverse(model, q, qd, qdd), atol=1e-9, rtol=0)


def test_reference_torque_falls_back_to_mj_inverse_where_the_recursion_does_not_reach():
    """A joint spring is beyond the recursion: that model is computed by mj_inverse, and
    still agrees with it."""
    robot = get_robot("vx300")
    model, _ = scene_model(robot)
    model.jnt_stiffness[1] = 5.0
    sim = Simulator(model, robot)
    assert sim.bodies is None
    q = np.tile(robot.home, (3, 1)) + 0.1
    zero = np.zeros_like(q)
    tau = sim._reference_torque(q, zero, zero)
    np.testing.assert_allclose(tau, _mj_inverse(model, q, zero, zero), atol=1e-12)
    assert abs(tau[0, 1]) > 0.1  # the spring's torque is in it


def test_a_path_with_nothing_blocked_is_simulated_once():
    """Where nothing is blocked the avoiding path is the shortest path: sim.evaluate simulates
    it once for both names, and that is what simulating it again gives, bit for bit."""
    from dataclasses import replace

    from planners.scenario import demo_scenarios, load_scenario
    from sim.evaluate import evaluate

    sc = replace(load_scenario(demo_scenarios()[1]), obstacles=())
    ev = evaluate(sc)
    assert ev.result.avoiding.trajectory is ev.result.shortest.trajectory
    assert ev.sims["avoiding"] is ev.sims["shortest"]
    again = Simulator(ev.model, sc.robot).run(ev.result.avoiding.trajectory)
    assert np.array_equal(again.qpos, ev.sims["shortest"].qpos)
    assert np.array_equal(again.qvel, ev.sims["shortest"].qvel)

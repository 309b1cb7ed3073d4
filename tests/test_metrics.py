"""Every field of metrics.json against an independent computation: numpy on the arrays that
were written, MuJoCo replaying the written controls in the written scene.xml (with this test's
own contact classification), and synthetic contact logs whose summaries are known."""

import json

import mujoco
import numpy as np
import pytest

from planners import fkine, get_robot
from planners.plan import PATH_NAMES
from planners.scenario import load_scenario
from sim.app.cli import main
from sim.simulate import ROBOT_FLOOR, ROBOT_OBSTACLE, ROBOT_SELF, ContactLog, SimResult
from sim.verdict import judge, tracking_bound

SCENE = """
name = "metrics_probe"
robot = "vx300"
interpolation = "joint"
via = "continuous"

[[waypoints]]
position = [0.35, -0.2, 0.2]

[[waypoints]]
position = [0.30, 0.05, 0.30]

[[waypoints]]
position = [0.35, 0.2, 0.2]

[[obstacles]]
shape = "sphere"
position = [0.33, 0.13, 0.25]
size = [0.04]

[planner]
clearance = 0.01
particles = 20
iterations = 60
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("metrics")
    (root / "probe.toml").write_text(SCENE)
    out = root / "out"
    rc = main(["run", str(root / "probe.toml"), "--out", str(out), "--no-render", "--quiet"])
    assert rc == 0
    metrics = json.loads((out / "metrics.json").read_text())
    arrays = {p: dict(np.load(out / p / "trajectory.npz")) for p in PATH_NAMES}
    return load_scenario(root / "probe.toml"), out, metrics, arrays


def _waypoint_index(path_metrics):
    """Node index of each scenario waypoint: via points sit between them."""
    counts = [len(v) for v in path_metrics["via_points"]]
    return np.concatenate([[0], np.cumsum(np.array(counts) + 1)])


def _path_length(points):
    return float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))


@pytest.mark.parametrize("name", PATH_NAMES)
def test_trajectory_fields_recomputed_from_the_arrays(run_dir, name):
    scenario, _, metrics, arrays = run_dir
    robot = scenario.robot
    m, z = metrics["paths"][name], arrays[name]
    t, q, qd, qdd = z["t"], z["q"], z["qd"], z["qdd"]
    np.testing.assert_array_equal(z["waypoint_index"], _waypoint_index(m))
    wp_times = z["node_times"][_waypoint_index(m)]
    np.testing.assert_allclose(m["segment_durations_s"], np.diff(wp_times), atol=1e-11)
    assert m["total_time_s"] == pytest.approx(t[-1], abs=1e-12)
    # Planned quantities: the npz holds the trajectory every 1 ms.
    np.testing.assert_allclose(m["peak_velocity_rad_s"]["planned"], np.abs(qd).max(0), atol=1e-11)
    np.testing.assert_allclose(
        m["peak_acceleration_rad_s2"]["planned"], np.abs(qdd).max(0), atol=1e-11
    )
    np.testing.assert_allclose(m["peak_velocity_rad_s"]["limit"], robot.max_velocity)
    np.testing.assert_allclose(m["peak_acceleration_rad_s2"]["limit"], robot.max_acceleration)
    # The planned path length comes from denser samples than 1 ms: equal to well under 0.1 %.
    assert m["ee_path_length_m"]["planned"] == pytest.approx(_path_length(z["ee"]), rel=1e-3)
    np.testing.assert_allclose(z["ee"], fkine(robot, q)[:, :3, 3], atol=1e-12)
    # The paper's angular displacement, between waypoints and between every node.
    # The nodes written are the trajectory's (within a sample's motion of the 1 ms samples),
    # and reach the scenario's waypoints by forward kinematics.
    q_nodes = z["node_q"]
    near = np.stack([np.interp(z["node_times"], t, q[:, j]) for j in range(robot.n)], 1)
    np.testing.assert_allclose(q_nodes, near, atol=1e-3 * np.abs(qd).max())
    q_wp = q_nodes[_waypoint_index(m)]
    reached = fkine(robot, q_wp)[:, :3, 3]
    np.testing.assert_allclose(reached, [w.position for w in scenario.waypoints], atol=1e-6)
    np.testing.assert_allclose(m["angular_displacement_rad"], np.diff(q_wp, axis=0), atol=1e-11)
    np.testing.assert_allclose(
        m["node_angular_displacement_rad"], np.diff(q_nodes, axis=0), atol=1e-11
    )
    assert np.abs(np.asarray(m["angular_displacement_rad"])).max() > 0.05


@pytest.mark.parametrize("name", PATH_NAMES)
def test_tracked_fields_recomputed_from_the_arrays(run_dir, name):
    scenario, _, metrics, arrays = run_dir
    m, z = metrics["paths"][name], arrays[name]
    moving = z["sim_t"] <= z["t"][-1] + 1e-12
    err = z["sim_q_ref"] - z["sim_q"]
    np.testing.assert_allclose(
        m["tracking_error_rad"]["rms"], np.sqrt(np.mean(err[moving] ** 2, 0)), atol=1e-12
    )
    np.testing.assert_allclose(
        m["tracking_error_rad"]["max"], np.abs(err[moving]).max(0), atol=1e-12
    )
    # The bound: 2 (a_max / w^2 + max |tau_ref| / kp), with tau_ref recomputed here by MuJoCo's
    # inverse dynamics of the recorded reference in the written scene.
    model = mujoco.MjModel.from_xml_path(str(run_dir[1] / "scene.xml"))
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT
    data = mujoco.MjData(model)
    tau = np.empty_like(z["sim_q_ref"])
    for k in range(len(tau)):
        data.qpos[:], data.qvel[:] = z["sim_q_ref"][k], z["sim_qd_ref"][k]
        data.qacc[:] = z["sim_qdd_ref"][k]
        mujoco.mj_inverse(model, data)
        tau[k] = data.qfrc_inverse
    kp = model.actuator_gainprm[:, 0]
    w = 2 * np.pi * metrics["simulation"]["servo_natural_frequency_hz"]
    bound = 2 * (scenario.robot.max_acceleration / w**2 + np.abs(tau[moving]).max(0) / kp)
    np.testing.assert_allclose(m["tracking_error_rad"]["bound"], bound, rtol=1e-9)
    np.testing.assert_allclose(
        z["sim_qd_ref"][moving],
        np.stack([np.interp(z["sim_t"][moving], z["t"], z["qd"][:, j]) for j in range(len(kp))], 1),
        atol=1e-3,
    )
    assert min(m["tracking_error_rad"]["rms"]) > 0  # a real servo lags
    np.testing.assert_allclose(
        m["peak_velocity_rad_s"]["tracked"], np.abs(z["sim_qd"]).max(0), atol=1e-12
    )
    # The tracked acceleration is the realised one: the finite difference of the velocities.
    dt = metrics["simulation"]["timestep_s"]
    realised = np.diff(z["sim_qd"], axis=0) / dt
    np.testing.assert_allclose(z["sim_qdd"][:-1], realised, atol=1e-6)
    np.testing.assert_allclose(
        m["peak_acceleration_rad_s2"]["tracked"], np.abs(z["sim_qdd"]).max(0), atol=1e-12
    )
    np.testing.assert_allclose(
        m["peak_acceleration_rad_s2"]["mujoco_qacc"],
        np.abs(z["sim_qacc_mujoco"]).max(0),
        atol=1e-12,
    )
    # Planned and tracked agree within the stated tracking bound (the avoiding path is free).
    if name == "avoiding":
        assert np.all(
            np.asarray(m["tracking_error_rad"]["max"])
            <= np.asarray(m["tracking_error_rad"]["bound"])
        )
        planned, tracked = (np.asarray(m["peak_velocity_rad_s"][k]) for k in ("planned", "tracked"))
        assert np.all(np.abs(tracked - planned) <= 0.05 * planned + 0.02)
    assert m["ee_path_length_m"]["tracked"] == pytest.approx(
        _path_length(z["sim_ee"][moving]), rel=1e-12
    )


def _classify(model, g1, g2):
    """This test's own contact classification, from geom and body names."""

    def what(g):
        name = model.geom(g).name
        if name.startswith("obstacle_"):
            return "obstacle", int(name.split("_")[1])
        if name == "floor":
            return "floor", None
        return "robot", int(model.body(model.geom_bodyid[g]).name.removeprefix("link"))

    a, b = what(g1), what(g2)
    kinds = {a[0], b[0]}
    if kinds == {"robot"}:
        return "robot_self", min(a[1], b[1])
    if kinds == {"robot", "obstacle"}:
        return "robot_obstacle", a[1] if a[0] == "robot" else b[1]
    if kinds == {"robot", "floor"}:
        return "robot_floor", a[1] if a[0] == "robot" else b[1]
    return "other", None


def _replay_contacts(out, z):
    """Replay the written controls z["sim_ctrl"] in the written scene.xml: the contacts by
    this test's classification, {kind: [(step, link, penetration)]}."""
    model = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    data = mujoco.MjData(model)
    data.qpos[:] = z["sim_q"][0]
    data.ctrl[:] = z["sim_ctrl"][0]
    mujoco.mj_forward(model, data)
    seen = {"robot_obstacle": [], "robot_floor": [], "robot_self": []}
    for k in range(len(z["sim_t"])):
        data.ctrl[:] = z["sim_ctrl"][k]
        mujoco.mj_step(model, data)
        for i in range(data.ncon):
            kind, link = _classify(model, *data.contact.geom[i])
            if kind in seen:
                seen[kind].append((k, link, -data.contact.dist[i]))
    np.testing.assert_allclose(data.qpos, z["sim_q"][-1], atol=1e-3)
    return seen


def _expected_faults(name, seen, z, m, model, qlim):
    """The faults of a path from the arrays and the replayed contacts alone (README: verdict)."""
    faults = {k.replace("_", "-") for k, rows in seen.items() if rows}
    until = z["t"][-1]
    if name == "shortest":
        faults.discard("robot-obstacle")  # expected there: the paper's contrast
        if seen["robot_obstacle"]:
            until = min(until, seen["robot_obstacle"][0][0] * 0.001)
    judged = z["sim_t"] <= until + 1e-12
    err = np.abs(z["sim_q_ref"] - z["sim_q"])[judged].max(axis=0)
    if np.any(err > np.asarray(m["tracking_error_rad"]["bound"])):
        faults.add("tracking")
    lo, hi = model.jnt_range[:, 0], model.jnt_range[:, 1]
    if np.any((z["sim_q"][judged] < lo) | (z["sim_q"][judged] > hi)):
        faults.add("joint-limit")
    if np.any((z["q"] < qlim[:, 0] - 1e-9) | (z["q"] > qlim[:, 1] + 1e-9)):
        faults.add("planned-range")
    limit = np.where(model.actuator_forcelimited, model.actuator_forcerange[:, 1], np.inf)
    if np.any(np.abs(z["sim_actuator_force"][judged]) >= limit * (1 - 1e-9)):
        faults.add("actuator-saturation")
    return faults


def _check_contacts_and_verdict(out, metrics, name, z, qlim):
    seen = _replay_contacts(out, z)
    m = metrics["paths"][name]
    for kind, rows in seen.items():
        c = m["contacts"][kind]
        assert c["count"] == len(rows), kind
        assert c["steps"] == len({r[0] for r in rows}), kind
        if rows:
            assert c["first_time"] == pytest.approx(rows[0][0] * 0.001, abs=1e-9)
            assert c["first_link"] == f"link{rows[0][1]}"
            assert c["max_penetration"] == pytest.approx(max(r[2] for r in rows), abs=1e-12)
        else:
            assert c["first_time"] is None and c["max_penetration"] == 0.0
    model = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    expected = _expected_faults(name, seen, z, m, model, qlim)
    assert {f["kind"] for f in m["verdict"]["faults"]} == expected
    assert m["verdict"]["clean"] == (not expected)
    return seen, expected


@pytest.mark.parametrize("name", PATH_NAMES)
def test_contacts_and_verdict_replayed_in_mujoco(run_dir, name):
    """Replay the written controls in the written scene.xml: the same contacts, by kind, and
    the same faults as the arrays and those contacts give."""
    scenario, out, metrics, arrays = run_dir
    seen, expected = _check_contacts_and_verdict(out, metrics, name, arrays[name],
                                                 scenario.robot.qlim)  # fmt: skip
    if name == "shortest":
        assert seen["robot_obstacle"], "the probe's shortest path runs through the ball"
    else:
        assert metrics["clean"] == (not expected)


def test_self_contacts_and_their_fault_reach_metrics_json(tmp_path, monkeypatch):
    """A run whose paths fold the arm into itself (the plan replaced by a joint line into a
    self-touching configuration, as no planned path does): metrics.json counts the self
    contacts MuJoCo makes when its controls are replayed, names the fault, and the run exits 3
    with its results written."""
    from dataclasses import replace

    import sim.evaluate
    from planners.collision import CollisionModel
    from planners.plan import plan, summarise, validity_of
    from planners.trajectory import joint_trajectory

    robot = get_robot("vx300")
    world = CollisionModel.make(robot, ())
    rng = np.random.default_rng(0)
    q = rng.uniform(robot.qlim[:, 0], robot.qlim[:, 1], (4096, robot.n))
    w = world.world(q)
    line = np.linspace(0.0, 1.0, 200)[:, None]
    folded = next(
        qk for qk in q[(w.self < -0.02) & (w.floor > 0.05)]
        if world.world(robot.home + line * (qk - robot.home)).floor.min() > 0.01
    )  # fmt: skip
    traj = joint_trajectory(np.stack([robot.home, folded]), robot.limits)
    real_plan = plan

    def folding_plan(scenario):
        result = real_plan(scenario)
        validity, none = validity_of(scenario), [np.empty((0, robot.n))]
        nodes = traj.nodes
        return replace(
            result,
            shortest=summarise("shortest", validity, traj, nodes, none),
            avoiding=summarise("avoiding", validity, traj, nodes, none),
        )

    monkeypatch.setattr(sim.evaluate, "plan", folding_plan)
    ends = fkine(robot, np.stack([robot.home, folded]))[:, :3, 3]
    scene = tmp_path / "fold.toml"
    scene.write_text(
        'name = "fold"\nrobot = "vx300"\ninterpolation = "joint"\n'
        + "".join(f"[[waypoints]]\nposition = {p.round(4).tolist()}\n" for p in ends)
    )
    out = tmp_path / "out"
    assert main(["run", str(scene), "--out", str(out), "--no-render", "--no-plots", "--quiet",
                 "--jobs", "1"]) == 3  # fmt: skip
    metrics = json.loads((out / "metrics.json").read_text())
    for name in PATH_NAMES:
        z = dict(np.load(out / name / "trajectory.npz"))
        seen, expected = _check_contacts_and_verdict(out, metrics, name, z, robot.qlim)
        assert seen["robot_self"] and metrics["paths"][name]["contacts"]["robot_self"]["count"]
        assert "robot-self" in expected
    assert metrics["clean"] is False


def test_ik_errors_recomputed_by_forward_kinematics(run_dir):
    """Each waypoint's IK entry, and the pure-PSO study's, against forward kinematics of the
    configuration it reports; the refined ones are the waypoint nodes of both paths."""
    scenario, _, metrics, arrays = run_dir
    robot = scenario.robot
    assert [e["waypoint"] for e in metrics["ik"]] == metrics["scenario"]["order"]
    for rank, entry in enumerate(metrics["ik"]):
        wp = scenario.waypoints[entry["waypoint"]]
        for record in (entry, entry["pure_pso"]):
            T = fkine(robot, np.array(record["q_rad"]))
            assert record["position_error_m"] == pytest.approx(
                np.linalg.norm(T[:3, 3] - wp.position), abs=1e-12
            )
        assert entry["success"] == (entry["position_error_m"] <= 1e-6)
        assert entry["pure_pso"]["position_error_m"] > entry["position_error_m"]
        for name in PATH_NAMES:
            z = arrays[name]
            q_node = z["node_q"][z["waypoint_index"][rank]]
            np.testing.assert_allclose(q_node, entry["q_rad"], atol=1e-12)


def _mujoco_distances(model, q):
    """Per sample q (N, n): the smallest distance [m] from a robot collision geom to an obstacle,
    to the floor and between two robot geoms, over the pairs MuJoCo itself would collide
    (contype / conaffinity, parent-child and <exclude> filtering), by mj_geomDistance."""
    data = mujoco.MjData(model)
    robot = [g for g in range(model.ngeom) if model.geom(g).name.endswith("_collision")]
    obstacles = [g for g in range(model.ngeom) if model.geom(g).name.startswith("obstacle_")]
    floor = model.geom("floor").id
    excluded = {(int(e) >> 16, int(e) & 0xFFFF) for e in model.exclude_signature}

    def collides(g1, g2):
        b1, b2 = int(model.geom_bodyid[g1]), int(model.geom_bodyid[g2])
        if b1 == b2 or (min(b1, b2), max(b1, b2)) in excluded:
            return False
        if b1 and b2 and (model.body_parentid[b1] == b2 or model.body_parentid[b2] == b1):
            return False
        return bool(model.geom_contype[g1] & model.geom_conaffinity[g2]
                    or model.geom_contype[g2] & model.geom_conaffinity[g1])  # fmt: skip

    pairs = {
        "obstacle": [(g, o) for g in robot for o in obstacles if collides(g, o)],
        "floor": [(g, floor) for g in robot if collides(g, floor)],
        "self": [(a, b) for i, a in enumerate(robot) for b in robot[i + 1 :] if collides(a, b)],
    }
    out = {kind: np.full(len(q), np.inf) for kind in pairs}
    for k, qk in enumerate(q):
        data.qpos[:] = qk
        mujoco.mj_kinematics(model, data)
        for kind, kind_pairs in pairs.items():
            for a, b in kind_pairs:
                out[kind][k] = min(out[kind][k], mujoco.mj_geomDistance(model, data, a, b, 1.0, None))
    return out, {kind: len(p) for kind, p in pairs.items()}


def test_planned_distances_recomputed_with_mj_geomdistance(run_dir):
    """The planned minima (obstacle, floor, self, per segment) against MuJoCo's distances at
    every written 1 ms sample. The planner measures on those samples and more (subdivided
    where the tool moves faster than 5 mm per sample), so its minimum is at most MuJoCo's,
    and below it by no more than what moving between two samples allows."""
    scenario, out, metrics, arrays = run_dir
    model = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    model.opt.ccd_tolerance = 1e-12
    for name in PATH_NAMES:
        z, m = arrays[name], metrics["paths"][name]
        d, counts = _mujoco_distances(model, z["q"])
        assert counts["obstacle"] and counts["floor"] and counts["self"], counts
        for kind, key in (("obstacle", "min_planned_clearance_m"),
                          ("floor", "min_planned_floor_distance_m"),
                          ("self", "min_planned_self_distance_m")):  # fmt: skip
            assert m[key] <= d[kind].min() + 1e-9, (name, kind)
            assert m[key] == pytest.approx(d[kind].min(), abs=1e-4), (name, kind)
        bounds = z["node_times"][z["waypoint_index"]]
        seg = np.clip(np.searchsorted(bounds, z["t"], side="right") - 1, 0, len(bounds) - 2)
        for k, planned in enumerate(m["segment_min_clearance_m"]):
            mine = d["obstacle"][seg == k].min()
            assert planned <= mine + 1e-9 and planned == pytest.approx(mine, abs=1e-4), (name, k)
    # (Measured on the probe: equal to 1e-12; the 1e-4 allows a minimum between two samples.)
    assert metrics["paths"]["avoiding"]["min_planned_clearance_m"] >= scenario.planner.clearance
    assert metrics["paths"]["shortest"]["min_planned_clearance_m"] < 0


def test_overheads_recomputed_from_the_arrays(run_dir):
    _, _, metrics, arrays = run_dir
    length = {p: _path_length(arrays[p]["ee"]) for p in PATH_NAMES}
    duration = {p: arrays[p]["t"][-1] for p in PATH_NAMES}
    o = metrics["overheads"]
    assert o["path_length_ratio"] == pytest.approx(length["avoiding"] / length["shortest"], rel=1e-3)
    assert o["time_ratio"] == pytest.approx(duration["avoiding"] / duration["shortest"], rel=1e-12)
    assert o["path_length_ratio"] > 1.0  # the detour is longer


def _synthetic_sim(robot, contacts: ContactLog, n_steps=200, q_offset=0.0):
    t = np.arange(n_steps) * 0.001
    q = np.tile(robot.home, (n_steps, 1)) + q_offset
    zeros = np.zeros_like(q)
    return SimResult(
        t,
        q,
        zeros,
        zeros,
        zeros,
        np.tile(robot.home, (n_steps, 1)),
        zeros,
        zeros,
        q,
        zeros,
        np.zeros((n_steps, 3)),
        contacts,
        t[-1],
        0.001,
        np.ones(robot.n),
        np.full(robot.n, np.inf),
        zeros,
    )


def test_contact_summaries_are_per_kind():
    """A log with different floor, self and obstacle contacts: each summary is its own."""
    robot = get_robot("vx300")
    kind = np.array([ROBOT_FLOOR] * 3 + [ROBOT_SELF] * 5 + [ROBOT_OBSTACLE] * 2)
    step = np.array([10, 10, 12, 20, 21, 22, 23, 23, 30, 31])
    link = np.array([3, 2, 3, 1, 1, 1, 1, 2, 5, 5])
    other = np.where(kind == ROBOT_SELF, 5, 0)
    obstacle = np.where(kind == ROBOT_OBSTACLE, 1, -1)
    depth = np.linspace(0.001, 0.010, 10)
    log = ContactLog(step, step * 0.001, kind, link, other, obstacle, depth)
    sim = _synthetic_sim(robot, log)
    from sim.metrics import path_metrics

    class Planned:  # the planned side of path_metrics, minimal
        name = "avoiding"
        segment_durations = np.array([0.199])
        total_time = 0.199
        ee_path_length = 0.0
        min_clearance = min_floor_distance = min_self_distance = 1.0
        segment_clearance = np.array([1.0])
        via_points = (np.empty((0, 5)),)
        q_waypoints = np.stack([robot.home, robot.home])

        class trajectory:  # noqa: N801
            t = sim.t
            q = sim.qpos
            qd = qdd = sim.qvel
            nodes = np.stack([robot.home, robot.home])
            notes = ()
            segments = ()

            @staticmethod
            def peaks():
                return np.abs(sim.qvel).max(axis=0), np.abs(sim.qvel).max(axis=0)

    m = path_metrics(Planned, sim, robot, ["obstacle_0", "obstacle_1"])["contacts"]
    assert (m["robot_floor"]["count"], m["robot_floor"]["steps"]) == (3, 2)
    assert m["robot_floor"]["first_link"] == "link3" and m["robot_floor"]["first_time"] == 0.010
    assert m["robot_floor"]["max_penetration"] == pytest.approx(depth[2])
    assert (m["robot_self"]["count"], m["robot_self"]["steps"]) == (5, 4)
    assert m["robot_self"]["first_obstacle"] == "link5"
    assert m["robot_self"]["max_penetration"] == pytest.approx(depth[7])
    assert (m["robot_obstacle"]["count"], m["robot_obstacle"]["steps"]) == (2, 2)
    assert m["robot_obstacle"]["first_obstacle"] == "obstacle_1"
    faults = judge("avoiding", sim, Planned.trajectory, robot, ["obstacle_0", "obstacle_1"]).faults
    assert [f.kind for f in faults] == ["robot-obstacle", "robot-floor", "robot-self"]
    shortest = judge("shortest", sim, Planned.trajectory, robot).faults
    assert [f.kind for f in shortest] == ["robot-floor", "robot-self"]


def test_verdict_tracking_and_joint_limit_faults():
    robot = get_robot("vx300")
    empty = np.empty(0, dtype=int)
    log = ContactLog(empty, np.empty(0), empty, empty, empty, empty, np.empty(0))
    bound = tracking_bound(robot)
    lagging = _synthetic_sim(robot, log, q_offset=np.where(np.arange(5) == 2, 1.5 * bound, 0.0))

    class Planned:
        t = lagging.t
        q = lagging.q_ref

    faults = judge("avoiding", lagging, Planned, robot).faults
    assert [f.kind for f in faults] == ["tracking"] and "joint3" in faults[0].message
    within = _synthetic_sim(robot, log, q_offset=0.5 * bound)
    assert judge("avoiding", within, Planned, robot).clean
    past = _synthetic_sim(robot, log)
    past.qpos[50:60, 1] = robot.qlim[1, 1] + 0.01
    past.q_ref[50:60, 1] = robot.qlim[1, 1] + 0.01  # no tracking fault, only the range
    kinds = [f.kind for f in judge("avoiding", past, Planned, robot).faults]
    assert kinds == ["joint-limit"]

    class OutOfRange:
        t = lagging.t
        q = lagging.q_ref.copy()

    OutOfRange.q[5, 0] = robot.qlim[0, 0] - 1e-6
    assert [f.kind for f in judge("avoiding", within, OutOfRange, robot).faults] == [
        "planned-range"
    ]

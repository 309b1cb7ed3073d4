"""One world for planning and physics, on scenes generated here (not designed): the avoiding
path is clean in the project's own simulation (no contact of any kind, no joint limit reached,
tracking within its bound) and no dense sample leaves the joint range."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from planners import get_robot
from planners.errors import PlanningError
from planners.generate import SuiteOptions, generate_suite
from planners.quintic import rest_to_rest_duration
from planners.scenario import scenario_from_dict
from planners.segments import REST, via_velocities
from planners.trajectory import VIA_STOP, joint_trajectory
from planners.validity import JOINT_RANGE_TOL
from sim.evaluate import evaluate

# Low waypoints (down to 6 cm above the floor) and two obstacles across the straight path, so
# detours go down and around.
LOW = {"z_range": (0.06, 0.3), "obstacles": 2}


@pytest.mark.parametrize("robot", ["puma560", "vx300"])
def test_generated_scenes_are_clean_in_simulation(robot):
    tables = generate_suite(SuiteOptions(robot=robot, **LOW), 4, seed=11)
    planned = 0
    for table in tables:
        scenario = scenario_from_dict(table, source=table["name"])
        try:
            ev = evaluate(scenario)
        except PlanningError as exc:
            assert exc.segment is not None, str(exc)  # waypoints are feasible by construction
            continue
        planned += 1
        metrics = ev.metrics()
        avoiding = metrics["paths"]["avoiding"]
        assert avoiding["verdict"] == {"clean": True, "faults": []}, (
            table["name"],
            avoiding["verdict"],
        )
        for kind in ("robot_obstacle", "robot_floor", "robot_self"):
            assert avoiding["contacts"][kind]["count"] == 0, (table["name"], kind)
        traj = ev.result.avoiding.trajectory
        lo, hi = scenario.robot.qlim[:, 0], scenario.robot.qlim[:, 1]
        assert np.all(traj.q >= lo - JOINT_RANGE_TOL) and np.all(traj.q <= hi + JOINT_RANGE_TOL)
        dense = ev.result.avoiding.dense
        assert dense.free and dense.min_slack >= 0
        sim = ev.sims["avoiding"]
        assert np.all(sim.qpos >= lo) and np.all(sim.qpos <= hi)  # the limits never acted
    assert planned >= 3


def test_continuous_vias_never_leave_the_joint_range():
    """Monotone waypoint sequences near the upper limits: the mean-slope via rule overshoots
    (most of these cases, without the range), and with it no sample leaves the range."""
    robot = get_robot("puma560")
    lim = robot.qlim
    rng = np.random.default_rng(0)
    overshot = halvings = 0
    for _ in range(40):
        W = rng.uniform(lim[:, 0], lim[:, 1], (4, 6))
        W[1] = lim[:, 1] - rng.uniform(0.0, 0.2, 6)
        W[2] = lim[:, 1] - rng.uniform(0.0, 0.05, 6)
        free = joint_trajectory(W, robot.limits, via="continuous")
        overshot += bool(np.any(free.q > lim[:, 1] + 1e-9))
        tr = joint_trajectory(
            W, robot.limits, via="continuous", joint_limits=lim
        )
        assert np.all(tr.q <= lim[:, 1] + 1e-9) and np.all(tr.q >= lim[:, 0] - 1e-9)
        for seg in tr.segments:  # and exactly, not only at the samples
            lo, hi = seg.position_range()
            assert np.all(hi <= lim[:, 1] + 1e-12) and np.all(lo >= lim[:, 0] - 1e-12)
        assert robot.limits.within(*tr.peaks(), rel=1e-9)
        halvings = max(halvings, _via_halvings(tr, W, robot.limits))
    assert overshot >= 10
    assert 2 <= halvings <= 7  # halved where it overshoots, then a stop below VIA_STOP of the limit


def _via_halvings(tr, W, limits) -> int:
    """The most times any via velocity of ``tr`` (through nodes W) was halved from the
    mean-slope rule's; a velocity is either that rule's, or that halved h times and still above
    VIA_STOP of its joint's limit, or a stop."""
    rest = np.array([max(rest_to_rest_duration(W[k + 1] - W[k], limits), REST)
                     for k in range(len(W) - 1)])  # fmt: skip
    rule = via_velocities(W, rest, limits)
    most = 0
    for k, seg in enumerate(tr.segments[1:], start=1):
        v = seg.evaluate(np.zeros(1))[1][0]
        moving = v != 0.0
        h = np.round(np.log2(rule[k][moving] / v[moving]))
        assert np.allclose(v[moving] * 2.0**h, rule[k][moving], rtol=1e-12)
        halved = h > 0
        assert np.all(np.abs(v[moving][halved]) > VIA_STOP * limits.velocity[moving][halved])
        most = max(most, int(h.max(initial=0)))
    return most


# Found by a search over random pairs of low waypoints (seed 5, the first of three): the
# straight joint line between the two low waypoints sweeps the forearm through the floor.
FLOOR_DIP = """
name = "floor_dip"
robot = "vx300"
interpolation = "joint"

[[waypoints]]
position = [-0.29956371420502115, 0.09795492471958733, 0.0673003061388523]

[[waypoints]]
position = [0.20970927260281136, -0.3080290600399871, 0.06881353815099282]

[planner]
particles = 40
iterations = 150
"""


def test_shortest_path_into_the_floor_is_reported_and_avoided(tmp_path):
    from sim.app.cli import main

    path = tmp_path / "floor_dip.toml"
    path.write_text(FLOOR_DIP)
    rc = main(["run", str(path), "--out", str(tmp_path / "out"), "--no-render", "--quiet"])
    import json

    metrics = json.loads((tmp_path / "out" / "metrics.json").read_text())
    shortest, avoiding = metrics["paths"]["shortest"], metrics["paths"]["avoiding"]
    assert shortest["min_planned_floor_distance_m"] < 0
    assert shortest["contacts"]["robot_floor"]["count"] > 0
    assert "robot-floor" in [f["kind"] for f in shortest["verdict"]["faults"]]
    assert avoiding["min_planned_floor_distance_m"] >= 0.01
    assert avoiding["verdict"]["clean"] and rc == 0
    assert metrics["clean"] is True  # the run's verdict is the avoiding path's


def test_sigterm_removes_the_temporary_folder(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(FLOOR_DIP)
    env = dict(os.environ, MUJOCO_GL="egl")
    proc = subprocess.Popen(
        [sys.executable, "-m", "sim", "run", str(path), "--out", str(tmp_path / "out")],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        env=env,
    )
    deadline = time.monotonic() + 120
    while not list(tmp_path.glob(".out.*")):  # the run is writing its results (plots, renders)
        assert proc.poll() is None and time.monotonic() < deadline, "run ended before writing"
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    assert err.strip().splitlines()[-1] == (
        "armsim: terminated (SIGTERM); nothing half-written was left"
    )
    assert "Traceback" not in err
    assert not list(tmp_path.glob(".out.*")) and not (tmp_path / "out").exists()

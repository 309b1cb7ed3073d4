"""Generated suites, sweeps on a 2-worker LocalCluster (resumable, a killed worker costs no
row), the report, and the RRTConnect baseline."""

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from planners.generate import SuiteOptions, generate_suite, to_toml, write_suite
from planners.plan import validity_of
from planners.scenario import load_scenario, scenario_from_dict
from planners.shortest import solve_waypoints, visiting_order
from sim.app.report import write_report
from sim.app.sweep import COLUMNS, ResultsDB, parse_seeds, parse_settings, plan_sweep, run_sweep

SMALL = SuiteOptions(robot="vx300", waypoints=3, particles=20, iterations=60)


def test_seeds_and_settings_parse():
    assert parse_seeds("0:4") == [0, 1, 2, 3] and parse_seeds("5") == [5]
    assert parse_seeds("1,3,7") == [1, 3, 7]
    combos = parse_settings(["planner.particles=20,40", "via=stop,continuous"])
    assert len(combos) == 4 and (("planner.particles", 20), ("via", "continuous")) in combos
    from planners.errors import ScenarioError

    with pytest.raises(ScenarioError, match="--seeds"):
        parse_seeds("4:2")


def test_generator_is_deterministic_and_every_waypoint_feasible():
    a = [to_toml(t) for t in generate_suite(SMALL, 6, seed=3)]
    b = [to_toml(t) for t in generate_suite(SMALL, 6, seed=3)]
    assert a == b and len(set(a)) == 6
    assert a != [to_toml(t) for t in generate_suite(SMALL, 6, seed=4)]
    shapes = set()
    for table in generate_suite(SuiteOptions(robot="puma560", obstacles=2), 8, seed=0):
        assert len(table["obstacles"]) == 2  # every scene gets what was asked
        sc = scenario_from_dict(table, source=table["name"])
        shapes |= {o.shape for o in sc.obstacles}
        planning = sc.robot.with_joint_margin(sc.planner.joint_margin)
        from dataclasses import replace

        sc = replace(sc, robot=planning)
        validity = validity_of(sc)
        ik = solve_waypoints(sc, visiting_order(sc), validity)  # raises if infeasible
        assert np.all(validity.valid(np.stack([r.q for r in ik])))
    assert len(shapes) >= 3


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    root = tmp_path_factory.mktemp("suite")
    write_suite(generate_suite(SMALL, 4, seed=0), root)
    return root


def test_sweep_on_a_local_cluster_and_resume(suite, tmp_path):
    specs = plan_sweep([str(suite)], [0, 1], [()], tmp_path, plots=False)
    assert len(specs) == 8 and len({s.run_id for s in specs}) == 8
    counts = run_sweep(specs, tmp_path, workers=2, progress=False)
    assert counts["skipped"] == 0 and sum(counts[k] for k in counts if k != "skipped") == 8
    db = ResultsDB(tmp_path / "results.sqlite")
    rows = db.rows()
    db.close()
    assert sorted(r["run_id"] for r in rows) == sorted(s.run_id for s in specs)
    for r in rows:
        assert set(r) == set(COLUMNS)
        if r["status"] in ("ok", "not clean"):
            metrics = json.loads((tmp_path / "runs" / r["run_id"] / "metrics.json").read_text())
            assert metrics["scenario"]["seed"] == r["seed"]
            assert (
                r["avoiding_length_m"]
                == metrics["paths"]["avoiding"]["ee_path_length_m"]["planned"]
            )
            assert r["length_overhead"] == pytest.approx(
                r["avoiding_length_m"] / r["shortest_length_m"]
            )
            assert (r["status"] == "ok") == metrics["clean"]
            run = tmp_path / "runs" / r["run_id"]
            assert not list(run.glob("*.png")) and not (run / "avoiding").exists()  # no arrays
            assert "plots" not in metrics["timing_s"]
    assert sum(r["status"] == "ok" for r in rows) >= 6
    again = run_sweep(specs, tmp_path, workers=2, progress=False)  # resumed: nothing to do
    assert again["skipped"] == 8 and sum(v for k, v in again.items() if k != "skipped") == 0


def _descendants(pid: int) -> list[int]:
    children = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                ppid = int((p / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            if ppid == pid:
                children.append(int(p.name))
    return children + [d for c in children for d in _descendants(c)]


def test_a_killed_worker_loses_and_duplicates_no_row(suite, tmp_path):
    out = tmp_path / "sweep"
    env = dict(os.environ, MUJOCO_GL="egl")
    cmd = [
        sys.executable,
        "-m",
        "sim",
        "sweep",
        str(suite),
        "--seeds",
        "0:2",
        "--out",
        str(out),
        "--workers",
        "2",
        "--quiet",
    ]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    db_path = out / "results.sqlite"
    deadline = time.monotonic() + 240
    victim = None
    while victim is None:  # a run a worker has started and not finished: kill that worker
        assert proc.poll() is None and time.monotonic() < deadline
        done = set()
        if db_path.exists():
            try:
                with sqlite3.connect(db_path) as conn:
                    done = {r[0] for r in conn.execute("SELECT run_id FROM runs")}
            except sqlite3.OperationalError:  # the file is there, its table not yet, or locked
                continue
        for started in sorted((out / "attempts").glob("*")) if (out / "attempts").exists() else []:
            lines = started.read_text().splitlines()
            if started.name not in done and len(lines) == 1:
                pid = int(lines[0].split()[0])
                if pid in _descendants(proc.pid):  # a worker process of this sweep
                    victim = (started.name, pid)
                    break
        time.sleep(0.05)
    run_id, pid = victim
    os.kill(pid, signal.SIGKILL)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    with sqlite3.connect(db_path) as conn:
        rows = {r[0]: (r[1], r[2]) for r in conn.execute("SELECT run_id, status, attempts FROM runs")}
    specs = plan_sweep([str(suite)], [0, 1], [()], out)
    assert sorted(rows) == sorted(s.run_id for s in specs)  # every run once
    status, attempts = rows[run_id]
    assert attempts == 2 and status in ("ok", "not clean")  # the killed run ran again, whole
    assert all(a == 1 for r, (_, a) in rows.items() if r != run_id)  # the others once
    assert not list((out / "runs").glob(".*"))  # no half-written folder left


def test_report_on_a_small_database(tmp_path):
    db = ResultsDB(tmp_path / "results.sqlite")
    rows = []
    for i, (status, t, lo) in enumerate(
        [
            ("ok", 1.0, 1.2),
            ("ok", 2.0, 1.4),
            ("not clean", 3.0, 1.6),
            ("planning error", None, None),
        ]
    ):
        row = {c: None for c in COLUMNS}
        row.update(
            run_id=f"r{i}",
            robot="vx300",
            settings="{}",
            status=status,
            planning_s=t,
            length_overhead=lo,
            time_overhead=lo,
            contacts_obstacle=0,
            contacts_floor=i,
            contacts_self=0,
        )
        rows.append(row)
        db.add(row)
    db.add(rows[0])  # a second insert of a recorded run changes nothing
    db.close()
    text, summary = write_report(tmp_path)
    (s,) = summary
    assert s["runs"] == 4 and s["success_pct"] == 75.0 and s["clean_pct"] == 50.0
    assert s["planning_median_s"] == 2.0 and s["length_overhead_median"] == pytest.approx(1.4)
    assert s["contacts_per_run"] == pytest.approx((0 + 1 + 2) / 3)
    assert "| vx300 |" in text and "75.0" in text
    for name in (
        "report.md",
        "planning_time_cdf.png",
        "overheads.png",
        "success.png",
        "results.csv",
    ):
        assert (tmp_path / name).is_file()
    assert len((tmp_path / "results.csv").read_text().strip().splitlines()) == 5


def test_rrtconnect_baseline(tmp_path):
    pytest.importorskip("ompl")
    from planners.scenario import demo_scenarios
    from sim.app.sweep import load_with
    from sim.evaluate import evaluate

    path = next(p for p in demo_scenarios() if p.stem == "vx300_table")
    sc = load_with(str(path), 0, (("planner.method", "rrtconnect"),))
    assert sc.planner.method == "rrtconnect"
    ev = evaluate(sc)
    m = ev.metrics()
    assert m["clean"] and m["paths"]["avoiding"]["min_planned_clearance_m"] >= sc.planner.clearance
    assert any(len(v) for v in ev.result.avoiding.via_points)
    assert load_scenario(path).planner.method == "pso"


def test_a_bad_setting_fails_fast_in_one_line(suite, tmp_path):
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "sim",
            "sweep",
            str(suite),
            "--set",
            "planner.particles=1",
            "--out",
            str(tmp_path / "o"),
            "--quiet",
        ],
        capture_output=True,
        text=True,
        env=dict(os.environ, MUJOCO_GL="egl"),
    )
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert "planner.particles" in res.stderr and res.stderr.strip().count("\n") == 0
    assert not (tmp_path / "o" / "results.sqlite").exists()


def _worker_facts():
    import os
    import resource

    import numpy as np

    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    for _ in range(50):
        a = np.ones((3, 20_000))  # 480 kB: above glibc's mmap threshold fixed at 128 kB
        float((a * 2.0).sum())
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before
    return os.environ.get("MALLOC_TRIM_THRESHOLD_"), os.environ.get("OPENBLAS_NUM_THREADS"), faults


def test_local_workers_keep_glibcs_adaptive_malloc():
    """Sweep workers are spawned without dask's MALLOC_TRIM_THRESHOLD_ (which also pins the
    mmap threshold, so each large temporary array is mmapped and faulted in page by page),
    and keep the one-thread BLAS setting: 50 rounds of 480 kB temporaries fault in about a
    round's pages, not 50 rounds' (~12,000 pages). The scheduler steals no work."""
    from distributed import Client

    from sim.app.sweep import local_cluster

    cluster = local_cluster(1)
    try:
        with Client(cluster) as client:
            trim, blas, faults = client.submit(_worker_facts, pure=False).result()
        stealing = "stealing" in cluster.scheduler.extensions  # queued runs: nothing to steal
    finally:
        cluster.close()
    assert trim is None and blas == "1"
    assert faults < 2_000, faults
    assert not stealing


def test_a_worker_started_with_dasks_malloc_setting_undoes_it():
    """A `dask worker` of the user's own starts its processes with MALLOC_TRIM_THRESHOLD_:
    a run's first step (adaptive_malloc) raises glibc's thresholds again, and the same
    temporaries no longer fault in page by page (~12,000 faults before it)."""
    code = (
        "import sys; sys.path[:0] = [%r, %r]\n"
        "from test_sweep import _worker_facts\n"
        "from sim.app.sweep import adaptive_malloc\n"
        "before = _worker_facts()[2]\n"
        "acted = adaptive_malloc()\n"
        "print(before, acted, _worker_facts()[2], adaptive_malloc())\n"
    ) % (str(Path(__file__).parent), str(Path(__file__).parent.parent))
    env = {**os.environ, "MALLOC_TRIM_THRESHOLD_": "65536"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()  # fmt: skip
    before, acted, after, again = int(out[0]), out[1], int(out[2]), out[3]
    assert before > 5_000 and acted == "True" and after < 2_000 and again == "False"

"""A sweep folder is one study whose numbers can be trusted: runs identified by their content,
the folder's definition kept and enforced, failures retried, --set read as TOML and blamed on
itself, exit codes that tell, signals that leave a consistent database, and every run
reproducible from its own folder."""

from __future__ import annotations

import json
import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from signalling import LINES, signal_after

from planners.errors import SweepError
from planners.generate import SuiteOptions, generate_suite, write_suite
from sim.app.sweep import (
    COLUMNS,
    ResultsDB,
    load_with,
    parse_settings,
    plan_sweep,
    run_sweep,
)

SMALL = SuiteOptions(robot="vx300", waypoints=3, particles=20, iterations=60)
ENV = dict(os.environ, MUJOCO_GL="egl")


def _suite(root: Path, count: int = 2, seed: int = 0, **options) -> Path:
    from dataclasses import replace

    write_suite(generate_suite(replace(SMALL, **options), count, seed=seed), root)
    return root


def _sweep(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sim", "sweep", *args], capture_output=True,
                          text=True, env=ENV, cwd=cwd, timeout=600)  # fmt: skip


def test_a_run_is_identified_by_its_content(tmp_path):
    # Two suites of the same robot, seed and names, but other obstacles: four runs, not two.
    s1 = _suite(tmp_path / "s1", obstacles=1)
    s2 = _suite(tmp_path / "s2", obstacles=2)
    assert sorted(p.name for p in s1.iterdir()) == sorted(p.name for p in s2.iterdir())
    specs = plan_sweep([str(s1), str(s2)], [0], [()], tmp_path / "out")
    assert len({s.run_id for s in specs}) == 4
    # The same content in two folders (and under two file names) is one run.
    copy = tmp_path / "copy"
    copy.mkdir()
    first = sorted(s1.glob("*.toml"))[0]
    shutil.copy(first, copy / "renamed.toml")
    both = plan_sweep([str(first), str(copy / "renamed.toml")], [0, 1], [()], tmp_path / "out")
    assert len(both) == 2 and {s.seed for s in both} == {0, 1}
    # Comments and key order do not change a run; a changed number does, and so does a seed.
    text = first.read_text()
    (copy / "reordered.toml").write_text("# a comment\n" + text.replace("\n\n", "\n\n# x\n", 1))
    same = plan_sweep([str(copy / "reordered.toml")], [0], [()], tmp_path / "out")
    assert same[0].run_id == both[0].run_id
    (copy / "edited.toml").write_text(text.replace("iterations = 60", "iterations = 61"))
    edited = plan_sweep([str(copy / "edited.toml")], [0], [()], tmp_path / "out")
    assert edited[0].run_id != both[0].run_id
    assert edited[0].run_id.startswith(f"{first.stem}__s0__") and len(edited[0].digest) == 64
    # Paths travel absolute (a worker started elsewhere finds them).
    assert all(Path(s.path).is_absolute() and Path(s.out).is_absolute() for s in specs)


def test_set_values_are_toml_and_errors_blame_set(tmp_path):
    combos = parse_settings(["limits.max_velocity=[1.0,1.0,1.0,1.0,1.0],[2.0,2.0,2.0,2.0,2.0]",
                             "via=stop,continuous", "planner.particles=20"])  # fmt: skip
    assert len(combos) == 4
    assert (("limits.max_velocity", [2.0] * 5), ("via", "continuous"),
            ("planner.particles", 20)) in combos  # fmt: skip
    scenario = sorted(_suite(tmp_path / "s").glob("*.toml"))[0]
    sc = load_with(str(scenario), 3, combos[0])
    assert sc.robot.max_velocity.tolist() == [1.0] * 5 and sc.planner.seed == 3
    for bad, words in [
        ("planner=3", "--set planner=3: planner must stay a table"),
        ("planner.bogus=3", "--set planner.bogus=3: planner: unknown keys ['bogus']"),
        ("limits.max_velocity=[1.0,1.0]", "expected 5 values, got 2"),
        ("planner.particles=1", "--set planner.particles=1: planner.particles: expected an integer"),
    ]:
        with pytest.raises(SweepError) as err:
            load_with(str(scenario), 0, parse_settings([bad])[0])
        assert str(err.value).startswith("--set ") and words in str(err.value)
        assert str(scenario) not in str(err.value)  # not blamed on the file
    with pytest.raises(SweepError, match="--set planner.seed: the seeds are --seeds"):
        parse_settings(["planner.seed=1,2"])
    with pytest.raises(SweepError, match="given twice"):
        parse_settings(["via=stop", "via=continuous"])


def _rows(out: Path) -> dict[str, dict]:
    db = ResultsDB(out / "results.sqlite")
    try:
        return {r["run_id"]: r for r in db.rows()}
    finally:
        db.close()


def test_one_study_per_folder_resumed_widened_or_refused(tmp_path):
    suite = _suite(tmp_path / "s")
    out = tmp_path / "study"
    specs = plan_sweep([str(suite)], [0], [()], out, plots=False)
    counts = run_sweep(specs, out, workers=2, progress=False)
    assert counts["skipped"] == 0 and len(_rows(out)) == 2
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["seeds"] == [0] and len(manifest["inputs"]) == 2
    assert all(len(sha) == 64 for _, sha in manifest["inputs"])
    # The same definition resumes; one within it too.
    assert run_sweep(specs, out, workers=2, progress=False)["skipped"] == 2
    assert run_sweep(specs[:1], out, workers=2, progress=False)["skipped"] == 1
    # Another one is refused, naming the difference, and changes nothing.
    wider = plan_sweep([str(suite)], [0, 1], [()], out, plots=False)
    with pytest.raises(SweepError, match=r"holds another study: seeds new here: 1\. .*--extend"):
        run_sweep(wider, out, workers=2, progress=False)
    other = plan_sweep([str(suite)], [0], parse_settings(["planner.particles=30"]), out, plots=False)
    with pytest.raises(SweepError, match="settings new here"):
        run_sweep(other, out, workers=2, progress=False)
    assert len(_rows(out)) == 2 and json.loads((out / "sweep.json").read_text()) == manifest
    # An edited input is a new run, refused unless the study is extended.
    edited = sorted(suite.glob("*.toml"))[0]
    edited.write_text(edited.read_text().replace("iterations = 60", "iterations = 59"))
    changed = plan_sweep([str(suite)], [0], [()], out, plots=False)
    with pytest.raises(SweepError, match=f"s/{edited.name} changed since it was swept"):
        run_sweep(changed, out, workers=2, progress=False)
    counts = run_sweep(changed, out, workers=2, progress=False, extend=True)
    assert counts["skipped"] == 1 and len(_rows(out)) == 3
    # Figures asked of recorded runs are made, not skipped.
    with_plots = plan_sweep([str(suite)], [0], [()], out, plots=True)
    counts = run_sweep(with_plots, out, workers=2, progress=False)
    assert counts["skipped"] == 0
    assert all((out / "runs" / s.run_id / "velocity.png").is_file() for s in with_plots)
    assert json.loads((out / "sweep.json").read_text())["plots"] is True
    # Runs keep no trajectory arrays unless asked (5-15 MB a run); asked of recorded runs,
    # they are made, and they are the run's own bits (armsim run of its scenario.toml).
    run = out / "runs" / with_plots[0].run_id
    assert not list(run.rglob("*.npz")) and (run / "metrics.json").is_file()
    with_arrays = plan_sweep([str(suite)], [0], [()], out, plots=True, arrays=True)
    assert run_sweep(with_arrays, out, workers=2, progress=False)["skipped"] == 0
    assert all((out / "runs" / s.run_id / p / "trajectory.npz").is_file()
               for s in with_arrays for p in ("shortest", "avoiding"))  # fmt: skip
    assert json.loads((out / "sweep.json").read_text())["arrays"] is True
    assert run_sweep(with_arrays, out, workers=2, progress=False)["skipped"] == 2


def test_crashes_are_retried_and_user_errors_on_request(tmp_path):
    suite = _suite(tmp_path / "s")
    out = tmp_path / "study"
    specs = plan_sweep([str(suite)], [0], [()], out, plots=False)
    run_sweep(specs, out, workers=2, progress=False)
    db = ResultsDB(out / "results.sqlite")
    for spec, status in zip(specs, ("crash", "user error"), strict=True):
        row = {c: None for c in COLUMNS}
        row.update(run_id=spec.run_id, status=status, message="recorded by the test")
        db.add(row)
    db.close()
    counts = run_sweep(specs, out, workers=2, progress=False)  # the crash again, not the other
    assert counts["skipped"] == 1
    rows = _rows(out)
    assert rows[specs[0].run_id]["status"] in ("ok", "not clean")
    assert rows[specs[1].run_id]["status"] == "user error"
    counts = run_sweep(specs, out, workers=2, progress=False, retry=("user-error",))
    assert counts["skipped"] == 1 and _rows(out)[specs[1].run_id]["status"] in ("ok", "not clean")


def test_a_corrupt_database_is_named_and_left_alone(tmp_path):
    suite = _suite(tmp_path / "s", count=1)
    out = tmp_path / "study"
    out.mkdir()
    (out / "results.sqlite").write_bytes(b"not a database at all" * 100)
    before = (out / "results.sqlite").read_bytes()
    res = _sweep(str(suite), "--out", str(out), "--quiet", cwd=tmp_path)
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert f"{out / 'results.sqlite'}: not a results database" in res.stderr
    assert (out / "results.sqlite").read_bytes() == before and not (out / "sweep.json").exists()


def test_an_unreachable_scheduler_is_a_user_error_that_leaves_nothing(tmp_path):
    suite = _suite(tmp_path / "s", count=1)
    t0 = time.monotonic()
    res = _sweep(str(suite), "--out", "study", "--scheduler", "tcp://127.0.0.1:9", cwd=tmp_path)
    assert time.monotonic() - t0 < 12  # a 7 s connection timeout, and the start-up
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert "--scheduler tcp://127.0.0.1:9: no Dask scheduler answered within 7 s" in res.stderr
    assert not (tmp_path / "study").exists()


def test_exit_codes_and_relative_paths(tmp_path):
    suite = _suite(tmp_path / "s", count=2)
    bad = sorted(suite.glob("*.toml"))[1]  # a waypoint out of reach: a planning error row
    text = bad.read_text()
    start = text.index("position = [", text.index("[[waypoints]]"))
    bad.write_text(text[:start] + "position = [2.0, 0.0, 0.3]" + text[text.index("\n", start):])
    res = _sweep("s", "--out", "study", "--no-plots", cwd=tmp_path)  # relative paths
    assert res.returncode == 3, res.stderr
    assert "all of them now: 1 ok, 1 planning error" in res.stdout, res.stdout
    rows = _rows(tmp_path / "study")
    assert {r["status"] for r in rows.values()} == {"ok", "planning error"}
    assert all(Path(r["source"]).is_absolute() for r in rows.values())
    bad.unlink()
    import socket

    with socket.socket() as held:  # another program on Dask's dashboard port: no warning
        try:
            held.bind(("127.0.0.1", 8787))
            held.listen()
        except OSError:
            pass  # already taken by someone else: the same situation
        good = _sweep(str(suite), "--out", "good", "--no-plots", "--quiet", cwd=tmp_path)
    assert good.returncode == 0 and good.stderr == "", good.stderr


@pytest.mark.parametrize("signum, delay, group", [(signal.SIGINT, 4.0, True),
                                                  (signal.SIGTERM, 6.0, True),
                                                  (signal.SIGTERM, 5.0, False)])  # fmt: skip
def test_a_signal_leaves_one_line_and_a_consistent_database(tmp_path, signum, delay, group):
    suite = _suite(tmp_path / "s", count=4)
    proc = subprocess.Popen([sys.executable, "-m", "sim", "sweep", str(suite), "--seeds", "0:3",
                             "--out", "study", "--no-plots", "--quiet"], cwd=tmp_path, env=ENV,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)  # fmt: skip
    err = signal_after(proc, delay, signum, group, timeout=120)
    code, line = LINES[signum]
    if proc.returncode != 0:  # (0: it finished first)
        assert proc.returncode == code and err == f"{line}\n", err
    study = tmp_path / "study"
    with sqlite3.connect(study / "results.sqlite") as conn:
        rows = list(conn.execute("SELECT run_id, status FROM runs"))
    for run_id, status in rows:  # every row's run is whole
        if status in ("ok", "not clean"):
            assert (study / "runs" / run_id / "metrics.json").is_file()
    assert not list((study / "runs").glob(".*")) if (study / "runs").exists() else True
    # The same command resumes the study to its end.
    res = _sweep(str(suite), "--seeds", "0:3", "--out", "study", "--no-plots", "--quiet", cwd=tmp_path)
    assert res.returncode in (0, 3) and res.stderr == "", res.stderr
    assert len(_rows(study)) == 12


def test_a_run_is_reproduced_from_its_own_folder(tmp_path):
    from sim.app.cli import main

    scenario = sorted(_suite(tmp_path / "s", count=1, obstacles=2).glob("*.toml"))[0]
    first, again = tmp_path / "first", tmp_path / "again"
    assert main(["run", str(scenario), "--out", str(first), "--no-render", "--no-plots",
                 "--seed", "7", "--quiet"]) == 0  # fmt: skip
    metrics = json.loads((first / "metrics.json").read_text())
    assert metrics["definition"]["planner"]["seed"] == 7
    assert metrics["definition"]["waypoints"] and "particles" in metrics["definition"]["planner"]
    assert {"armsim", "mujoco", "numpy", "numba", "toppra", "python", "platform"} <= set(
        metrics["versions"]
    )
    assert main(["run", str(first / "scenario.toml"), "--out", str(again), "--no-render",
                 "--no-plots", "--quiet"]) == 0  # fmt: skip
    for path in ("shortest", "avoiding"):
        a = np.load(first / path / "trajectory.npz")
        b = np.load(again / path / "trajectory.npz")
        for key in a.files:
            assert np.array_equal(a[key], b[key]), (path, key)  # the same bits
    assert (first / "scenario.toml").read_text() == (again / "scenario.toml").read_text()


def test_version():
    res = subprocess.run([sys.executable, "-m", "sim", "--version"], capture_output=True,
                         text=True, env=ENV)  # fmt: skip
    assert res.returncode == 0 and res.stdout.startswith("armsim 0.")


def _row(run_id: str, **values) -> dict:
    row = {c: None for c in COLUMNS}
    row.update({"run_id": run_id, "robot": "vx300", "settings": "{}", "shortest_fallbacks": 0,
                "shortest_contacts_floor": 0, **values})  # fmt: skip
    return row


def test_report_intervals_pairs_failures_and_baselines(tmp_path):
    from sim.app.report import bootstrap_median, reason_class, write_report

    rng = np.random.default_rng(0)
    db = ResultsDB(tmp_path / "results.sqlite")
    times = rng.lognormal(-1.5, 0.4, 30)
    for k, t in enumerate(times):
        src = f"/s/scene{k}.toml"
        db.add(_row(f"a{k}", source=src, seed=0, status="ok", settings='{"planner.method": "pso"}',
                    planning_s=float(t), avoiding_length_m=1.0, length_overhead=1.2,
                    time_overhead=1.1, shortest_fallbacks=int(k < 10)))  # fmt: skip
        # the other method: twice the time on every shared scene, and the same length
        status = "planning error" if k >= 25 else "ok"
        db.add(_row(f"b{k}", source=src, seed=0, status=status,
                    settings='{"planner.method": "rrtconnect"}',
                    planning_s=2 * float(t) if status == "ok" else None,
                    avoiding_length_m=1.0 if status == "ok" else None,
                    length_overhead=0.9 if k < 10 else 1.3, time_overhead=1.0,
                    shortest_fallbacks=int(k < 10),
                    message=f"/s/scene{k}.toml: waypoint {k % 3 + 1} at [0.{k}, 0.1, 0.2] "
                    "is in collision"))  # fmt: skip
    db.close()
    text, summary = write_report(tmp_path)
    pso, rrt = summary
    med, lo, hi = bootstrap_median(times, np.random.default_rng(1))
    assert pso["planning_median_s"] == pytest.approx(np.median(times))
    assert pso["planning_ci_s"][0] < pso["planning_median_s"] < pso["planning_ci_s"][1]
    assert lo < med < hi and hi - lo < 0.5 * med  # 30 samples: a tight interval
    assert rrt["success_pct"] == pytest.approx(100 * 25 / 30)
    assert 60 < rrt["success_ci"][0] < 83.4 < rrt["success_ci"][1] < 95
    # baseline runs: only where the shortest path kept its lines (k >= 10)
    assert pso["baseline_runs"] == 20 and rrt["baseline_runs"] == 15
    assert rrt["baseline_length_overhead"][0] == pytest.approx(1.3)
    assert rrt["length_overhead_median"] == pytest.approx(1.3)  # 15 of 25 at 1.3
    pair = '| {"planner.method": "pso"} | {"planner.method": "rrtconnect"} | planning time |'
    assert f"| vx300 {pair} 25 | 2.000 (2.000–2.000) | 0 / 0 / 25 |" in text
    assert "| path length | 25 | 1.000 (1.000–1.000) | 0 / 25 / 0 |" in text
    assert "| planning error | waypoint N at [...] is in collision | 5 | b25 |" in text
    assert reason_class("/x/y.toml: waypoint 3 at [1, 2] is out of reach: 2.5 m") == (
        "waypoint N at [...] is out of reach: N m"
    )
    page = (tmp_path / "report.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and page.count("<table>") == 3
    assert page.count("data:image/png;base64,") == 3 and "src=\"http" not in page


def test_an_all_failed_sweep_reports_quietly(tmp_path, recwarn):
    from sim.app.report import write_report

    db = ResultsDB(tmp_path / "results.sqlite")
    for k in range(3):
        db.add(_row(f"r{k}", robot=None, status="user error", message=f"/a/b{k}.toml: bad"))
    db.close()
    text, summary = write_report(tmp_path)
    assert not [w for w in recwarn.list if "matplotlib" in str(w.filename)]
    assert "nan" not in text.lower() and "| ? |" not in text
    assert "| (not loaded) | {} | 3 | 0.0 (0–56) |" in text
    assert "| user error | bad | 3 | r0 |" in text


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if found := shutil.which(name):
            return found
    if os.environ.get("ARMSIM_REQUIRE_CHROMIUM"):  # CI installs it: there a missing one fails
        pytest.fail("chromium is not installed (.ci/run installs Debian's chromium)")
    pytest.skip("no chromium here (.ci/run installs it)")


def test_report_html_renders_in_a_real_browser(tmp_path):
    """report.html opened by headless Chromium: the screenshot shows the tables (their header
    grey and borders) and the embedded figures (matplotlib's blue and orange, drawn only by
    decoded images), and the page needs nothing from outside itself."""
    from PIL import Image

    from sim.app.report import write_report

    browser = _chromium()
    rng = np.random.default_rng(3)
    db = ResultsDB(tmp_path / "results.sqlite")
    for k in range(20):
        for method in ("pso", "rrtconnect"):
            db.add(_row(f"{method}{k}", source=f"/s/{k}.toml", seed=0, status="ok",
                        settings=json.dumps({"planner.method": method}),
                        planning_s=float(rng.lognormal(-1.5, 0.5)), avoiding_length_m=1.0,
                        length_overhead=float(rng.uniform(1, 1.3)), time_overhead=1.1))  # fmt: skip
    db.close()
    write_report(tmp_path)
    shot = tmp_path / "shot.png"
    res = subprocess.run([browser, "--headless", "--no-sandbox", "--disable-gpu",
                          "--hide-scrollbars", f"--screenshot={shot}", "--window-size=1280,2600",
                          (tmp_path / "report.html").as_uri()],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert shot.is_file(), res.stderr[-2000:]
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)

    def pixels(rgb, tol=12) -> int:
        return int(np.sum(np.all(np.abs(img - np.array(rgb)) <= tol, axis=-1)))

    assert pixels((238, 238, 238), 2) > 2000  # table headers
    assert pixels((31, 119, 180)) > 500 and pixels((255, 127, 14)) > 500  # the figures
    assert pixels((255, 255, 255), 0) < 0.97 * img.shape[0] * img.shape[1]  # not a blank page


def test_a_given_scheduler_checks_its_workers_first(tmp_path):
    """--scheduler: a first task on a worker checks it can read every input and write the
    folder (a worker elsewhere that cannot is one line before any row); then the sweep runs
    there as it does locally."""
    from distributed import LocalCluster

    from sim.app.sweep import _probe

    suite = _suite(tmp_path / "s", count=1)
    assert _probe([str(tmp_path / "nowhere.toml")], str(tmp_path)) == (
        f"cannot read {tmp_path / 'nowhere.toml'}"
    )
    assert "cannot write into" in _probe([], str(tmp_path / "no" / "such"))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None, scheduler_kwargs={"dashboard_address": ":0"}) as cluster:  # fmt: skip
        out = tmp_path / "study"
        specs = plan_sweep([str(suite)], [0], [()], out, plots=False)
        counts = run_sweep(specs, out, scheduler=cluster.scheduler_address, progress=False)
    assert counts["skipped"] == 0 and len(_rows(out)) == 1

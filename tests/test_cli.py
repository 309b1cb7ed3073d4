"""The CLI end to end on a tiny scenario, and its error handling."""

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from sim.app.cli import main

TINY = """
name = "tiny"
robot = "vx300"
interpolation = "joint"

[[waypoints]]
position = [0.35, -0.2, 0.2]

[[waypoints]]
position = [0.35, 0.2, 0.2]

[[obstacles]]
shape = "sphere"
position = [0.35, 0.0, 0.2]
size = [0.04]

[planner]
clearance = 0.01
particles = 20
iterations = 60
"""


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    scenario = root / "tiny.toml"
    scenario.write_text(TINY)
    out = root / "out"
    rc = main(
        [
            "run",
            str(scenario),
            "--out",
            str(out),
            "--width",
            "64",
            "--height",
            "48",
            "--fps",
            "10",
            "--quiet",
        ]
    )
    return rc, scenario, out


def test_output_layout(tiny_run):
    rc, _, out = tiny_run
    assert rc == 0
    for name in [
        "scene.xml",
        "metrics.json",
        "velocity.png",
        "acceleration.png",
        "angular_displacement.png",
        "ik_convergence.png",
        "paths_3d.png",
        "shortest.mp4",
        "avoiding.mp4",
        "comparison.mp4",
        "shortest/trajectory.npz",
        "avoiding/trajectory.npz",
    ]:
        assert (out / name).is_file(), name
    model = mujoco.MjModel.from_xml_path(str(out / "scene.xml"))
    assert model.nu == 5 and model.geom("obstacle_0").id >= 0
    data = np.load(out / "avoiding" / "trajectory.npz")
    for key in [
        "t",
        "q",
        "qd",
        "qdd",
        "sim_t",
        "sim_q",
        "sim_qd",
        "sim_qdd",
        "ee",
        "node_times",
        "node_q",
        "waypoint_index",
    ]:
        assert key in data.files, key
    assert data["q"].shape[1] == 5 and data["ee"].shape == (len(data["t"]), 3)
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["schema_version"] == 4
    assert metrics["clean"] is True and metrics["paths"]["avoiding"]["verdict"]["clean"] is True
    assert metrics["paths"]["avoiding"]["contacts"]["robot_obstacle"]["count"] == 0
    assert metrics["paths"]["shortest"]["min_planned_clearance_m"] < 0
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".out")]  # no leftovers


def test_existing_output_not_clobbered(tiny_run, capsys):
    _, scenario, out = tiny_run
    before = (out / "metrics.json").read_text()
    rc = main(["run", str(scenario), "--out", str(out), "--no-render", "--quiet"])
    assert rc == 2
    assert "exists; pass --force" in capsys.readouterr().err
    assert (out / "metrics.json").read_text() == before


def test_force_replaces_whole(tiny_run):
    _, scenario, out = tiny_run
    rc = main(["run", str(scenario), "--out", str(out), "--no-render", "--quiet", "--force"])
    assert rc == 0
    assert not (out / "shortest.mp4").exists()  # the old folder was replaced, not merged
    assert (out / "metrics.json").exists()


def _cli(*args, env=None):
    import os

    full = dict(os.environ, **(env or {}))
    return subprocess.run(
        [sys.executable, "-m", "sim", *args], capture_output=True, text=True, env=full
    )


@pytest.mark.parametrize("backend", ["osmesa", "glfw"])
def test_missing_render_backend_fails_fast_in_one_line(tmp_path, backend):
    # The waypoint is out of reach: had planning run first, that would be the error reported.
    scenario = tmp_path / "tiny.toml"
    scenario.write_text(TINY.replace("position = [0.35, 0.2, 0.2]", "position = [2.0, 0.0, 0.2]"))
    res = _cli(
        "run", str(scenario), "--out", str(tmp_path / "o"), "--quiet", env={"MUJOCO_GL": backend}
    )
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    assert f"MUJOCO_GL='{backend}'" in res.stderr
    assert not (tmp_path / "o").exists()  # reported before any planning


def test_bad_scenario_one_line_no_traceback(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(TINY.replace("size = [0.04]", "size = [0.04, 1, 2]"))
    res = _cli("run", str(bad), "--out", str(tmp_path / "o"))
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    assert res.stderr.strip().count("\n") == 0
    assert "obstacles[0].size: a sphere takes 1 value [r], got 3" in res.stderr
    assert not (tmp_path / "o").exists()
    debug = _cli("--debug", "run", str(bad), "--out", str(tmp_path / "o"))
    assert "Traceback" in debug.stderr


@pytest.mark.parametrize(
    "position, message",
    [
        ("[2.0, 0.0, 0.2]", "waypoint 2 at [2.0, 0.0, 0.2] is out of reach for vx300"),
        ("[900.0, 0.0, 0.0]", "waypoint 2 at [900.0, 0.0, 0.0] is out of reach for vx300"),
        ("[1e300, 0.0, 0.0]", "waypoints[1].position[0]: 1e+300 is outside the range [-1000, 1000]"),
        ("[0.0, 0.0, 0.95]", "waypoint 2 at [0.0, 0.0, 0.95] is out of reach"),
    ],
)
def test_unreachable_waypoint_message(tmp_path, position, message):
    bad = tmp_path / "far.toml"
    bad.write_text(TINY.replace("position = [0.35, 0.2, 0.2]", f"position = {position}"))
    res = _cli("run", str(bad), "--out", str(tmp_path / "o"), "--no-render")
    assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
    assert message in res.stderr and "nan" not in res.stderr.lower()
    assert res.stderr.strip().count("\n") == 0


def test_model_and_ik_commands(tmp_path):
    out = tmp_path / "arm.xml"
    assert main(["model", "puma560", "--out", str(out), "--quiet"]) == 0
    assert mujoco.MjModel.from_xml_path(str(out)).nu == 6
    res = _cli("ik", "puma560", "--xyz", "0.5", "0.2", "0.6", "--rpy", "0", "3.14159", "0")
    assert res.returncode == 0 and "success    True" in res.stdout
    res = _cli("ik", "ur5", "--xyz", "0.5", "0.2", "0.6")
    assert res.returncode == 2 and "unknown robot 'ur5'" in res.stderr


def test_missing_scenario_file(tmp_path):
    res = _cli("run", str(tmp_path / "nope.toml"))
    assert (
        res.returncode == 2
        and "no such scenario file" in res.stderr
        and "Traceback" not in res.stderr
    )


def _two_scenarios(tmp_path, second=None):
    a = tmp_path / "tiny.toml"
    a.write_text(TINY)
    b = tmp_path / "tiny_b.toml"
    b.write_text(
        (second or TINY)
        .replace('name = "tiny"', 'name = "tiny_b"')
        .replace("[0.35, -0.2, 0.2]", "[0.3, -0.22, 0.25]")
    )
    return a, b


SMALL = ["--width", "64", "--height", "48", "--fps", "10"]


def test_scenarios_side_by_side_give_the_same_results(tmp_path):
    a, b = _two_scenarios(tmp_path)
    one = _cli("run", str(a), str(b), "--out", str(tmp_path / "one"), "--jobs", "1", *SMALL)
    two = _cli("run", str(a), str(b), "--out", str(tmp_path / "two"), "--jobs", "2", *SMALL)
    assert one.returncode == two.returncode == 0, (one.stderr, two.stderr)
    # The tables come in the scenarios' order, whichever finished first.
    strip = lambda out: [ln for ln in out.splitlines() if "wrote" not in ln]  # noqa: E731
    assert strip(one.stdout) == strip(two.stdout)
    for name in ("tiny", "tiny_b"):
        m1, m2 = (json.loads((tmp_path / d / name / "metrics.json").read_text())
                  for d in ("one", "two"))  # fmt: skip
        m1.pop("timing_s"), m2.pop("timing_s")
        assert m1 == m2
        for path in ("shortest", "avoiding"):
            r1, r2 = (np.load(tmp_path / d / name / path / "trajectory.npz")
                      for d in ("one", "two"))  # fmt: skip
            for key in r1.files:  # bit for bit: a worker runs one kernel thread, not two
                np.testing.assert_array_equal(r1[key], r2[key], err_msg=f"{name} {path} {key}")
        assert (tmp_path / "two" / name / "comparison.mp4").stat().st_size > 0
    assert not [p for p in (tmp_path / "two").iterdir() if p.name.startswith(".")]


def test_a_failing_scenario_stops_the_workers_in_one_line(tmp_path):
    a, b = _two_scenarios(
        tmp_path, TINY.replace("position = [0.35, 0.2, 0.2]", "position = [2.0, 0.0, 0.2]")
    )
    res = _cli("run", str(a), str(b), "--out", str(tmp_path / "o"), "--jobs", "2", *SMALL)
    assert res.returncode == 2, res.stderr
    assert res.stderr.strip().count("\n") == 0 and "Traceback" not in res.stderr
    assert "waypoint 2 at [2.0, 0.0, 0.2] is out of reach for vx300" in res.stderr
    assert not (tmp_path / "o" / "tiny_b").exists()
    assert not [p for p in (tmp_path / "o").iterdir() if p.name.startswith(".")]
    bad = _cli("run", str(a), "--jobs", "0")
    assert bad.returncode == 2 and "--jobs must be >= 1, got 0" in bad.stderr


def _two_side_by_side_writing(tmp_path):
    """Two scenarios started with --jobs 2, returned once one writes its temporary folder:
    (the process, the output folder)."""
    import os
    import time

    a, b = _two_scenarios(tmp_path)
    out = tmp_path / "o"
    proc = subprocess.Popen(
        [sys.executable, "-m", "sim", "run", str(a), str(b), "--out", str(out), "--jobs", "2"],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        env=dict(os.environ, MUJOCO_GL="egl"),
    )
    deadline = time.monotonic() + 120
    while not (out.exists() and [p for p in out.iterdir() if p.name.startswith(".")]):
        assert proc.poll() is None and time.monotonic() < deadline, "run ended before writing"
        time.sleep(0.02)
    return proc, out


def test_sigterm_stops_the_workers_and_leaves_nothing_half_written(tmp_path):
    import signal
    import time

    proc, out = _two_side_by_side_writing(tmp_path)
    proc.send_signal(signal.SIGTERM)  # to the parent only, as `timeout` or a scheduler does
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert err.strip().splitlines() == [
        "armsim: terminated (SIGTERM); nothing half-written was left"
    ]
    time.sleep(1.0)  # no worker lives on to write after the parent has gone
    assert not [p for p in out.iterdir() if p.name.startswith(".")]
    for name in ("tiny", "tiny_b"):  # a folder is there whole or not at all
        assert not (out / name).exists() or (out / name / "comparison.mp4").is_file()


def test_no_plots_writes_everything_else(tiny_run, tmp_path):
    _, scenario, _ = tiny_run
    out = tmp_path / "np"
    assert (
        main(["run", str(scenario), "--out", str(out), "--no-render", "--no-plots", "--quiet"]) == 0
    )
    assert not list(out.glob("*.png")) and not list(out.glob("*.mp4"))
    metrics = json.loads((out / "metrics.json").read_text())
    assert (out / "avoiding" / "trajectory.npz").is_file() and metrics["clean"] is True
    assert "plots" not in metrics["timing_s"] and "render" not in metrics["timing_s"]


def _children(pid: int) -> list[int]:
    from pathlib import Path

    out = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                stat = (p / "stat").read_text()
                cmd = (p / "cmdline").read_bytes()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid and b"spawn" in cmd:
                out.append(int(p.name))
    return out


def test_a_worker_that_dies_ends_the_run_instead_of_hanging(tmp_path):
    """A worker killed outright (the OOM killer, a crash in a native library) cannot clean up
    or answer: the run says so in one line, exits 1, and removes the worker's folder."""
    import os
    import signal

    proc, out = _two_side_by_side_writing(tmp_path)
    workers = _children(proc.pid)
    assert len(workers) == 2, workers
    for pid in workers:
        os.kill(pid, signal.SIGKILL)
    _, err = proc.communicate(timeout=60)  # a hang fails here
    assert proc.returncode == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "a worker process died while writing" in lines[0], err
    assert not [p for p in out.iterdir() if p.name.startswith(".")]


def test_a_bad_file_among_several_stops_the_early_workers(tmp_path, capsys):
    """The workers start before the files are read (sim.app.pool): a bad second file still ends
    the run in one line naming it, writes nothing, and leaves no worker behind."""
    import multiprocessing

    a, b = _two_scenarios(tmp_path, second=TINY.replace("size = [0.04]", "size = [0.04, 1, 2]"))
    rc = main(["run", str(a), str(b), "--out", str(tmp_path / "o"), "--no-render", "--quiet"])
    err = capsys.readouterr().err
    assert rc == 2 and err.strip().count("\n") == 0, err
    assert "tiny_b.toml" in err and "a sphere takes 1 value" in err
    assert not (tmp_path / "o").exists()
    assert multiprocessing.active_children() == []


def test_the_pool_starts_without_importing_the_project():
    """sim.app.cli and sim.app.pool import only the standard library, so the workers start before the
    parent pays for numba, SciPy and MuJoCo; the pool's demo folder is planners.scenario's."""
    code = (
        "import sys, sim.app.cli, sim.app.pool; "
        "print(sim.app.pool.scenario_count([]), sorted(m for m in ('planners', 'numpy', 'mujoco') "
        "if m in sys.modules))"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    from planners.scenario import DEMO_DIR, demo_scenarios
    from sim.app.pool import DEMO_DIR as POOL_DEMO_DIR

    assert res.stdout.split(" ", 1) == [str(len(demo_scenarios())), "[]\n"], res.stderr
    assert POOL_DEMO_DIR == DEMO_DIR


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["ik", "vx300", "--xyz", "2", "0", "0.3"],
            "is out of reach for vx300: 2.022 m from its base, and no "
            "configuration reaches beyond 0.9095 m",
        ),  # fmt: skip
        (
            ["ik", "vx300", "--xyz", "0.3", "0", "0.3", "--rpy", "0", "180", "0"],
            "rpy is in radians (degrees?",
        ),
        (
            ["model", "vx300", "--scene", "assets/scenarios/puma_shelf.toml", "--out", "OUT"],
            "its robot is puma560",
        ),
    ],
)
def test_cli_habits_are_user_errors_in_one_line(tmp_path, args, message):
    """ik: exit 2 with run's reach diagnosis, or for degrees given as rpy; model --scene
    refuses another robot's scenario (nothing written)."""
    args = [str(tmp_path / "m.xml") if a == "OUT" else a for a in args]
    res = _cli(*args)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and res.stderr.strip().count("\n") == 0
    assert not (tmp_path / "m.xml").exists()


def test_rpy_in_degrees_is_refused_in_a_scenario(tmp_path):
    bad = tmp_path / "deg.toml"
    bad.write_text(
        TINY.replace(
            "position = [0.35, 0.2, 0.2]", "position = [0.35, 0.2, 0.2]\nrpy = [0, 180, 0]"
        )
    )
    res = _cli("run", str(bad), "--out", str(tmp_path / "o"), "--no-render")
    assert res.returncode == 2 and "waypoints[1].rpy" in res.stderr and "radians" in res.stderr


def test_every_option_has_help_and_shows_its_default():
    import argparse

    from sim.app.cli import _Help, build_parser

    parser = build_parser()
    subparsers = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, sub in [("armsim", parser), *subparsers.choices.items()]:
        for action in sub._actions:
            if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
                continue
            assert action.help, f"{name} {action.option_strings or action.dest} has no help"
        formatter = sub._get_formatter()
        assert isinstance(formatter, _Help), name
        for action in sub._actions:
            if action.default not in (None, False, [], argparse.SUPPRESS) and action.option_strings:
                shown = formatter._get_help_string(action) % {"default": action.default}
                assert "default" in shown, (
                    f"{name} {action.option_strings} does not show its default"
                )


def test_view_says_in_one_line_why_it_cannot_and_replays_where_it_can(tiny_run, monkeypatch):
    """No display: exit 2 in one line pointing at the MP4. With a (fake) viewer: every
    simulated sample is shown once per loop, in order."""
    import os

    import mujoco.viewer

    from sim.app import view as view_module

    _, _, out = tiny_run
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    res = subprocess.run(
        [sys.executable, "-m", "sim", "view", str(out)], capture_output=True, text=True, env=env
    )
    assert res.returncode == 2 and "needs a display" in res.stderr and res.stderr.count("\n") == 1
    shown = []

    class Handle:
        def __init__(self, model, data):
            self.data = data

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def is_running(self):
            return True

        def sync(self):
            shown.append(self.data.qpos.copy())

    monkeypatch.setenv("DISPLAY", ":99")
    monkeypatch.setattr(mujoco.viewer, "launch_passive", lambda m, d: Handle(m, d))
    monkeypatch.setattr(view_module.time, "sleep", lambda s: None)
    assert view_module.view(out, "avoiding", loops=1) == 0
    with np.load(out / "avoiding" / "trajectory.npz") as z:
        np.testing.assert_array_equal(np.array(shown), z["sim_q"])


def test_view_of_a_run_kept_without_arrays_says_how_to_make_them(tiny_run, tmp_path):
    """A sweep run without --arrays has scene.xml and scenario.toml but no trajectory.npz:
    one line, exit 2, naming the command that makes the run again with them."""
    import shutil

    _, _, out = tiny_run
    run = tmp_path / "run"
    run.mkdir()
    for name in ("scene.xml", "scenario.toml", "metrics.json"):
        shutil.copy(out / name, run / name)
    res = subprocess.run([sys.executable, "-m", "sim", "view", str(run)], capture_output=True,
                         text=True)  # fmt: skip
    assert res.returncode == 2 and res.stderr.count("\n") == 1
    assert "--arrays" in res.stderr and f"armsim run {run / 'scenario.toml'}" in res.stderr


@pytest.mark.parametrize("where", ["staging", "move_into_place"])
def test_a_signal_inside_the_output_steps_leaves_no_temporary_folder(tmp_path, monkeypatch, where):
    """A Ctrl-C (sim.app.stop.Stopped) that lands inside staging(), after its folder is made
    and before it returns, or inside move_into_place(), leaves nothing beside the output
    folder (tests/test_signals.py found one left by a Ctrl-C at 2.96 s)."""
    import signal

    from planners.scenario import load_scenario
    from sim.app import output, stop
    from sim.app.job import JobOptions, run_scenario

    real = getattr(output, where)

    def interrupted(*args):
        real(*args)  # the folder is made (or moved), then the signal lands
        raise stop.Stopped(signal.SIGINT)

    monkeypatch.setattr(output, where, interrupted)
    (tmp_path / "tiny.toml").write_text(TINY)
    scenario = load_scenario(tmp_path / "tiny.toml")
    with pytest.raises(stop.Stopped):
        run_scenario(scenario, tmp_path / "out", JobOptions(render=False, plots=False, quiet=True))
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == (["out", "tiny.toml"] if where == "move_into_place" else ["tiny.toml"]), left

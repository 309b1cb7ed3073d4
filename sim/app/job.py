"""One scenario's job: plan both paths, simulate them, measure, plot and render, written into
its output folder (:mod:`sim.app.output`) whole or not at all."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from planners.plan import PATH_NAMES, pure_pso_study
from planners.scenario import Scenario, scenario_table
from planners.toml_io import to_toml
from sim.app import output, stop
from sim.app.render import FrameRenderer, RenderOptions, frame_steps, write_run_videos
from sim.evaluate import evaluate
from sim.metrics import to_json
from sim.scene import scene_assets


@dataclass(frozen=True)
class JobOptions:
    """What a job writes besides its metrics: ``arrays`` (each path's ``trajectory.npz``, ~5-15
    MB a run), ``plots`` (PNG figures), ``render`` (MP4s, with ``render_options``); ``force``
    replaces an existing folder; ``quiet`` shows no progress bar."""

    render: bool = True
    plots: bool = True
    arrays: bool = True
    force: bool = False
    quiet: bool = False
    render_options: RenderOptions = RenderOptions()


def run_scenario(scenario: Scenario, out: Path, options: JobOptions = JobOptions()) -> dict:
    """Plan, simulate, measure, plot and render one scenario into ``out``; returns the metrics."""
    out = Path(out)
    output.refuse_existing(out, options.force)
    output.remove_leftovers(out)  # a killed earlier run's temporary folder, if any
    ev = evaluate(scenario)
    result, sims = ev.result, ev.sims
    timing = dict(ev.timing)
    study = pure_pso_study(result)
    try:
        tmp = output.staging(out)
        (tmp / "scene.xml").write_text(ev.xml)
        # the whole scenario as run: `armsim run DIR/scenario.toml` reproduces this run
        (tmp / "scenario.toml").write_text(to_toml(scenario_table(scenario)))
        for name, text in scene_assets(scenario.robot).items():  # a converted URDF
            (tmp / name).write_text(text)
        for name in PATH_NAMES if options.arrays else ():
            (tmp / name).mkdir()
            output.write_trajectory(
                tmp / name / "trajectory.npz", scenario.robot, result.path(name), sims[name]
            )
        if options.plots:
            t0 = time.perf_counter()
            _plots(tmp, scenario, result, sims, study)
            timing["plots"] = time.perf_counter() - t0
        if options.render:
            t0 = time.perf_counter()
            _render(ev.model, sims, tmp, options, scenario.name)
            timing["render"] = time.perf_counter() - t0
        metrics = ev.metrics(study, timing)
        (tmp / "metrics.json").write_text(to_json(metrics))
        stop.check()  # a Ctrl-C a library swallowed: the folder is not put in place
        output.move_into_place(tmp, out, options.force)
    except BaseException:
        # This process's temporary folders beside out, not only tmp: a signal (sim.app.stop)
        # can land inside staging(), once its folder is made and before it is returned, or in
        # move_into_place() (found by tests/test_signals.py: a Ctrl-C left one).
        output.remove_own_staging(out)
        raise
    return metrics


def timed_run(scenario: Scenario, out: Path, options: JobOptions) -> tuple[dict, float]:
    """:func:`run_scenario` -> (metrics, wall time [s])."""
    t0 = time.perf_counter()
    metrics = run_scenario(scenario, out, options)
    return metrics, time.perf_counter() - t0


def _plots(folder: Path, scenario: Scenario, result, sims, study) -> None:
    from sim.app import plots  # matplotlib: not for the parent of side-by-side workers

    plans = {name: result.path(name) for name in PATH_NAMES}
    arm, name = scenario.robot, scenario.name
    plots.velocity_plot(folder / "velocity.png", sims, plans, name, arm.max_velocity)
    plots.acceleration_plot(folder / "acceleration.png", sims, plans, name, arm.max_acceleration)
    plots.angular_displacement_plot(
        folder / "angular_displacement.png", plans,
        [len(v) for v in result.avoiding.via_points], name,
    )  # fmt: skip
    plots.ik_convergence_plot(folder / "ik_convergence.png", result.order, study, result.ik, name)
    plots.paths_3d_plot(folder / "paths_3d.png", plans, scenario, name)


def _render(model, sims, folder: Path, options: JobOptions, name: str) -> None:
    ro = options.render_options
    renderer = FrameRenderer(model, ro)
    progress = None
    bar = None
    try:  # from here on the renderer is closed whatever comes (a signal too)
        if not options.quiet:
            from tqdm import tqdm

            total = sum(len(frame_steps(s, ro.fps)) for s in sims.values())
            # disable=None: silent when stderr is not a terminal
            bar = tqdm(total=total, desc=f"render {name}", unit="frame", leave=False, disable=None)
            progress = bar.update
        titles = {"shortest": "shortest path", "avoiding": "obstacle-avoiding path"}
        write_run_videos(renderer, {p: sims[p] for p in PATH_NAMES}, titles, folder, progress)
    finally:
        renderer.close()
        if bar is not None:
            bar.close()

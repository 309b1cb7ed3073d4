"""The main job: plan both paths, simulate them, measure, plot and render, for each scenario.

Output layout (a contract; see the README): ``DIR/scene.xml``, ``DIR/metrics.json``,
``DIR/{shortest,obstacle}/trajectory.npz``, the plots and the MP4s. The folder is written under
a temporary name beside DIR and renamed into place at the end, so it appears whole or not at
all; an existing DIR is replaced only with ``force``.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from planners.errors import ArmsimError, OutputExistsError
from planners.kinematics import tool_positions
from planners.plan import PATH_NAMES, PlanResult, plan, pure_pso_study
from planners.scenario import Scenario, demo_scenarios, load_scenario
from sim.metrics import scenario_metrics, table
from sim.pool import Workers
from sim.render import (
    FrameRenderer,
    RenderOptions,
    check_backend,
    frame_steps,
    write_run_videos,
)
from sim.scene import scene_xml
from sim.simulate import Simulator

PATHS = PATH_NAMES
EXIT_NOT_CLEAN = 3  # results written, but the avoiding path was not clean in simulation


@dataclass(frozen=True)
class JobOptions:
    render: bool = True
    plots: bool = True
    force: bool = False
    quiet: bool = False
    render_options: RenderOptions = RenderOptions()


@dataclass(frozen=True, eq=False)
class Evaluation:
    """One scenario planned and simulated (nothing written): the plan, the scene XML and its
    compiled model, both paths' simulations, and wall times [s] (``planning``,
    ``simulation``)."""

    result: PlanResult
    xml: str
    model: mujoco.MjModel
    sims: dict
    timing: dict

    def metrics(self, study=None, extra_timing: dict | None = None) -> dict:
        return scenario_metrics(
            self.result, self.sims, study, {**self.timing, **(extra_timing or {})}
        )


def evaluate(scenario: Scenario) -> Evaluation:
    """Plan both paths and simulate them in the scene they were planned for."""
    timing = {}
    t0 = time.perf_counter()
    result = plan(scenario)
    timing["planning"] = time.perf_counter() - t0
    xml = scene_xml(scenario.robot, scenario.obstacles)
    model = mujoco.MjModel.from_xml_string(xml)  # the model simulated is the file written
    t0 = time.perf_counter()
    simulator = Simulator(model, scenario.robot)
    sims = {name: simulator.run(result.path(name).trajectory) for name in PATHS}
    timing["simulation"] = time.perf_counter() - t0
    return Evaluation(result, xml, model, sims, timing)


def run_scenario(scenario: Scenario, out: Path, options: JobOptions = JobOptions()) -> dict:
    """Plan, simulate, measure, plot and render one scenario into ``out``; returns the metrics."""
    out = Path(out)
    if out.exists() and not options.force:
        raise OutputExistsError(f"{out} exists; pass --force to replace it (nothing was written)")
    ev = evaluate(scenario)
    result, xml, model, sims = ev.result, ev.xml, ev.model, ev.sims
    timing = dict(ev.timing)
    study = pure_pso_study(result)

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        (tmp / "scene.xml").write_text(xml)
        for name in PATHS:
            planned, sim = result.path(name), sims[name]
            (tmp / name).mkdir()
            traj = planned.trajectory
            np.savez_compressed(
                tmp / name / "trajectory.npz",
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
                ee=tool_positions(scenario.robot, traj.q),
                node_times=traj.node_times,
                node_q=traj.nodes,
                waypoint_index=planned.waypoint_index,
            )
        plans = {name: result.path(name) for name in PATHS}
        if options.plots:
            from sim import plots  # matplotlib: not for the parent of side-by-side workers

            t0 = time.perf_counter()
            arm = scenario.robot
            plots.velocity_plot(tmp / "velocity.png", sims, plans, scenario.name, arm.max_velocity)
            plots.acceleration_plot(
                tmp / "acceleration.png", sims, plans, scenario.name, arm.max_acceleration
            )
            plots.angular_displacement_plot(
                tmp / "angular_displacement.png",
                plans,
                [len(v) for v in result.avoiding.via_points],
                scenario.name,
            )
            plots.ik_convergence_plot(
                tmp / "ik_convergence.png", result.order, study, result.ik, scenario.name
            )
            plots.paths_3d_plot(tmp / "paths_3d.png", plans, scenario, scenario.name)
            timing["plots"] = time.perf_counter() - t0
        if options.render:
            t0 = time.perf_counter()
            _render(model, sims, tmp, options, scenario.name)
            timing["render"] = time.perf_counter() - t0
        metrics = ev.metrics(study, timing)
        (tmp / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
        tmp.chmod(0o755)  # mkdtemp makes it private; the result is an ordinary folder
        _move_into_place(tmp, out, options.force)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return metrics


def _render(model, sims, folder: Path, options: JobOptions, name: str) -> None:
    ro = options.render_options
    renderer = FrameRenderer(model, ro)
    progress = None
    bar = None
    if not options.quiet:
        from tqdm import tqdm

        total = sum(len(frame_steps(s, ro.fps)) for s in sims.values())
        bar = tqdm(
            total=total,
            desc=f"render {name}",
            unit="frame",
            leave=False,
            disable=None,
        )  # None: silent when stderr is not a terminal
        progress = bar.update
    try:
        titles = {"shortest": "shortest path", "avoiding": "obstacle-avoiding path"}
        write_run_videos(renderer, {p: sims[p] for p in PATHS}, titles, folder, progress)
    finally:
        renderer.close()
        if bar is not None:
            bar.close()


def _move_into_place(tmp: Path, out: Path, force: bool) -> None:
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


def run_cli(args, workers: Workers | None = None) -> int:
    """``armsim run``: see :func:`sim.cli.build_parser`. Returns 0 when every avoiding path is
    clean in its simulation, 3 when one is not (its results are still written: they are the
    evidence). ``workers`` (:class:`sim.pool.Workers`, started by the caller, who stops them)
    run the scenarios side by side; None: one after the other in this process."""
    paths = [Path(p) for p in args.scenarios] or demo_scenarios()
    scenarios = [load_scenario(p) for p in paths]  # every file is checked before any work
    if args.seed is not None:
        scenarios = [s.with_seed(args.seed) for s in scenarios]
    names = [s.name for s in scenarios]
    if len(set(names)) != len(names):
        raise ArmsimError(f"two scenarios share a name ({names}); each needs its own output folder")
    if args.out is None:
        outs = [Path("renders") / s.name for s in scenarios]
    elif len(scenarios) == 1:
        outs = [Path(args.out)]
    else:
        outs = [Path(args.out) / s.name for s in scenarios]
    for out in outs:
        if out.exists() and not args.force:
            raise OutputExistsError(
                f"{out} exists; pass --force to replace it (nothing was written)"
            )
    jobs = getattr(args, "jobs", None)
    if jobs is not None and jobs < 1:
        raise ArmsimError(f"--jobs must be >= 1, got {jobs}")
    options = JobOptions(
        render=not args.no_render,
        plots=not getattr(args, "no_plots", False),
        force=args.force,
        quiet=args.quiet,
        render_options=RenderOptions(args.width, args.height, args.fps, args.camera),
    )
    quiet = replace(options, quiet=True)  # workers' progress bars would overwrite each other
    tasks = [(scenario, out, quiet) for scenario, out in zip(scenarios, outs, strict=True)]
    if workers:
        workers.submit(tasks)  # they start on them while the backend is checked
    status = 0
    if not args.no_render:
        check_backend()  # a missing GL backend is reported before any planning
    results = (
        workers.results()
        if workers
        else (_timed_run(sc, out, options) for sc, out in zip(scenarios, outs, strict=True))
    )
    for scenario, out, (metrics, seconds) in zip(scenarios, outs, results, strict=True):
        if not args.quiet:
            print(table(metrics))
            print(f"  wrote {out}/ in {seconds:.1f} s\n")
        if not metrics["clean"]:
            status = EXIT_NOT_CLEAN
            for fault in metrics["paths"]["avoiding"]["verdict"]["faults"]:
                print(
                    f"armsim: fault: {scenario.name}: avoiding path: {fault['message']}",
                    file=sys.stderr,
                )
    return status


def _timed_run(scenario: Scenario, out: Path, options: JobOptions) -> tuple[dict, float]:
    t0 = time.perf_counter()
    metrics = run_scenario(scenario, out, options)
    return metrics, time.perf_counter() - t0

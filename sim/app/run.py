"""``armsim run``: every scenario's job (:mod:`sim.app.job`), side by side in worker processes
(:mod:`sim.app.pool`) or one after the other here, their tables printed in order and the exit
code from their verdicts."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

from planners.errors import ArmsimError
from planners.scenario import demo_scenarios, load_scenario
from sim.app import output
from sim.app.job import JobOptions, timed_run
from sim.app.pool import Workers
from sim.app.render import RenderOptions, check_backend
from sim.metrics import table

EXIT_NOT_CLEAN = 3  # results written, but the avoiding path was not clean in simulation


def run_cli(args, workers: Workers | None = None) -> int:
    """``armsim run``: see :func:`sim.app.cli.build_parser`. Returns 0 when every avoiding path
    is clean in its simulation, 3 when one is not (its results are still written: they are the
    evidence). ``workers`` (:class:`sim.app.pool.Workers`, started by the caller, who stops
    them) run the scenarios side by side; None: one after the other in this process."""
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
        output.refuse_existing(out, args.force)
    jobs = getattr(args, "jobs", None)
    if jobs is not None and jobs < 1:
        raise ArmsimError(f"--jobs must be >= 1, got {jobs}")
    options = JobOptions(
        render=not args.no_render,
        plots=not getattr(args, "no_plots", False),
        force=args.force,
        quiet=args.quiet,
        render_options=RenderOptions(args.width, args.height, args.fps, args.camera, args.antialias),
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
        else (timed_run(sc, out, options) for sc, out in zip(scenarios, outs, strict=True))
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

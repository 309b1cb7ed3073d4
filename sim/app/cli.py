"""The ``armsim`` command line: ``run``, ``ik``, ``model``.

Exit codes: 0 all clean; 2 a user error (every :class:`planners.errors.ArmsimError`: a bad
file, an unreachable or colliding waypoint, no path), in one line on stderr; 3 results written
but a fault was found in simulation (``armsim run``); 1 an internal error (a bug), also in one
line; 130 interrupted (Ctrl-C), 143 terminated (SIGTERM). ``--debug`` shows tracebacks.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

# One BLAS thread (before numpy is imported, and inherited by the worker processes): armsim's
# matrices are 4x4 and n x n, which a second thread cannot speed up, and OpenBLAS's idle
# threads spin, taking a core from the kernels beside them (two copies are loaded, numpy's
# and SciPy's). A user's own setting wins.
for _blas in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_blas, "1")


class _Help(argparse.HelpFormatter):
    """Each option's help ends with its default, where it has one worth saying."""

    def _get_help_string(self, action):
        text = action.help or ""
        default = action.default
        if (
            "default" in text
            or default is None
            or default is False
            or default == []
            or default == argparse.SUPPRESS
        ):
            return text
        return f"{text} (default: %(default)s)"


def _load_robot(spec: str):
    """A robot by name or file; a URDF or an MJCF is read on the simulator's side."""
    from planners.robot_files import load_robot

    if Path(spec).suffix.lower() in (".urdf", ".xml"):
        import sim.robot_import  # noqa: F401  (registers the readers)
    return load_robot(spec)


def _cmd_model(args: argparse.Namespace) -> int:
    from sim.scene import scene_assets, scene_xml

    robot = _load_robot(args.robot)
    obstacles, focus = (), None
    if args.scene:
        from planners.errors import ScenarioError
        from planners.scenario import load_scenario

        scenario = load_scenario(args.scene)
        if scenario.robot.name != robot.name or scenario.robot.n != robot.n:
            raise ScenarioError(
                f"--scene {args.scene}: its robot is {scenario.robot.name}, not {robot.name}; "
                "its obstacles are placed for that arm"
            )
        obstacles = scenario.obstacles
        focus = [wp.position for wp in scenario.waypoints]
    out = Path(args.out)
    if args.scene or args.with_scene or robot.model_file is not None:
        # An arm read from a file is its own model: the scene includes it as it is.
        xml = scene_xml(robot, obstacles, focus)
        for name, text in scene_assets(robot).items():
            _write_atomic(out.parent / name, text)
    else:
        from sim.mjcf import robot_xml

        xml = robot_xml(robot)
    _write_atomic(out, xml)
    if not args.quiet:
        print(f"wrote {out} ({robot.name}, {robot.n} joints)")
    return 0


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def _cmd_ik(args: argparse.Namespace) -> int:
    import numpy as np

    from planners.errors import IKError
    from planners.ik import solve_ik, weights_for
    from planners.scenario import check_rpy
    from planners.shortest import reach_problem
    from planners.transforms import pose

    robot = _load_robot(args.robot)
    problem = reach_problem(robot, np.asarray(args.xyz, float))
    if problem is not None:
        raise IKError(f"--xyz {list(args.xyz)} is out of reach for {robot.name}: {problem}")
    if args.rpy is not None:
        check_rpy(np.asarray(args.rpy, float), "--rpy", IKError)
    target = pose(args.xyz, args.rpy)
    weights = weights_for(robot, args.rpy is not None)
    result = solve_ik(robot, target, weights=weights, seed=args.seed)
    np.set_printoptions(precision=6, suppress=True)
    print(f"robot      {robot.name}")
    print(f"q [rad]    {np.array2string(result.q, separator=', ')}")
    print(f"success    {result.success}")
    print(f"pos error  {result.position_error:.3e} m")
    print(f"rot error  {result.orientation_error:.3e} rad")
    print(
        f"iterations {result.iterations} PSO ({result.pso_reason}), "
        f"{result.refine_iterations} LM; stopped: {result.reason}"
    )
    if not result.success:  # a target within reach that the solver did not meet: exit 2
        print(
            f"armsim: error: no IK solution within tolerance for {robot.name} (best: "
            f"{result.position_error:.3g} m, {result.orientation_error:.3g} rad); the pose may "
            "be outside the joint ranges or the arm's dexterous space",
            file=sys.stderr,
        )
        return 2
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    from sim.app.pool import Workers, kernel_groups, scenario_count

    # The workers first: they import the project while this process does (sim.app.pool).
    workers = Workers.start(
        scenario_count(args.scenarios), getattr(args, "jobs", None),
        kernel_groups(args.scenarios, render=not args.no_render),
    )
    try:
        _import_mujoco()
        from sim.app.run import run_cli

        return run_cli(args, workers)
    finally:
        # Done, or the first scenario that failed (or a bad file, Ctrl-C, SIGTERM): SIGTERM to
        # every worker. A busy one removes its temporary folder, so nothing half-written is
        # left (the folders of scenarios already finished stay, as they would one after the
        # other); an idle one leaves at once instead of tearing down MuJoCo, EGL and numba.
        if workers:
            workers.stop()


def _cmd_generate(args: argparse.Namespace) -> int:
    from planners.errors import ScenarioError
    from planners.generate import SuiteOptions, generate_suite, write_suite

    modes = tuple(tuple(m.strip().split("/")) for m in args.modes.split(","))
    if any(len(m) != 2 for m in modes):
        raise ScenarioError(f"--modes: expected INTERPOLATION/VIA[,...], got {args.modes!r}")
    interpolations = tuple(dict.fromkeys(m[0] for m in modes))
    vias = tuple(dict.fromkeys(m[1] for m in modes))
    every_pair = set(modes) == {(i, v) for i in interpolations for v in vias}
    _load_robot(args.robot)  # a clear error for an unknown robot or a bad file
    from planners.robot_files import is_robot_file

    # A robot file is written into the scenarios by absolute path: they load from anywhere.
    robot = str(Path(args.robot).resolve()) if is_robot_file(args.robot) else args.robot
    options = SuiteOptions(
        robot=robot,
        waypoints=args.waypoints,
        obstacles=args.obstacles,
        shapes=tuple(args.shapes.split(",")),
        interpolations=interpolations,
        vias=vias,
        # Only the pairs given (drawn as pairs); where they are every combination, drawn as
        # two independent choices, which gives the same seed's scenes as before.
        modes=None if every_pair else modes,
        orientation=args.orientation,
        z_range=(args.z_min, args.z_max),
        family=args.family,
    )
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ScenarioError(f"--out {out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not args.force:
        raise ScenarioError(
            f"--out {out}: the folder is not empty; a suite is written into an empty folder "
            "(pass --force to replace its .toml files)"
        )
    if args.force and out.is_dir():
        for old in out.glob("*.toml"):
            old.unlink()
    paths = write_suite(generate_suite(options, args.count, seed=args.seed), out)
    if not args.quiet:
        print(f"wrote {len(paths)} scenarios to {args.out}/")
    return 0


def _cmd_sweep(args: argparse.Namespace) -> int:
    from sim.app.sweep import run_cli

    return run_cli(args)


def _cmd_view(args: argparse.Namespace) -> int:
    from sim.app.view import view

    return view(Path(args.folder), args.path)


def _cmd_report(args: argparse.Namespace) -> int:
    from sim.app.report import run_cli

    return run_cli(args)


def build_parser() -> argparse.ArgumentParser:
    from planners.choices import ANTIALIAS, FAMILIES, INTERPOLATIONS, SHAPES, VIAS

    parser = argparse.ArgumentParser(
        prog="armsim",
        description="Plan (PSO), simulate (MuJoCo) and film robot-arm trajectories around obstacles.",
        formatter_class=_Help,
    )
    from importlib import metadata

    parser.add_argument(
        "--version", action="version", version=f"armsim {metadata.version('armsim')}"
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    parser.add_argument(
        "--package-path",
        action="append",
        default=[],
        metavar="DIR",
        help="a folder holding ROS packages, for a URDF's package:// meshes (searched before "
        "$ARMSIM_PACKAGE_PATH, $ROS_PACKAGE_PATH and the URDF's own folders; repeatable)",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser(
        "run", formatter_class=_Help, help="plan, simulate, measure and render scenarios"
    )
    run.add_argument(
        "scenarios", nargs="*", help="scenario TOML files (default: the built-in demos)"
    )
    run.add_argument("--out", help="output folder (default: renders/<scenario>/)")
    run.add_argument("--no-render", action="store_true", help="skip the MP4 renders")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    run.add_argument("--seed", type=int, help="override every scenario's planner seed")
    run.add_argument("--force", action="store_true", help="replace an existing output folder")
    run.add_argument("--width", type=int, default=640, help="video width [px]")
    run.add_argument("--height", type=int, default=480, help="video height [px]")
    run.add_argument("--fps", type=int, default=30, help="video frames per second")
    run.add_argument("--camera", default="overview", help="camera name (overview, side)")
    run.add_argument(
        "--antialias", choices=ANTIALIAS, default="fxaa",
        help="smooth the videos' edges: fxaa (on the CPU, cheap), msaa (the GL's 4x "
        "multisampling: free on a GPU, ~2.5x a frame's cost on a software renderer), none",
    )  # fmt: skip
    run.add_argument("--quiet", action="store_true", help="no progress bars or tables")
    run.add_argument(
        "--jobs",
        type=int,
        help="scenarios run side by side in this many processes (default: one per scenario, "
        "at most one per core; 1: one after the other in this process)",
    )
    run.set_defaults(func=_cmd_run)

    ik = sub.add_parser(
        "ik", formatter_class=_Help, help="solve inverse kinematics by PSO for one target"
    )
    ik.add_argument("robot", help="a robot name or a robot file: .toml, .urdf or MJCF .xml")
    ik.add_argument(
        "--xyz",
        type=float,
        nargs=3,
        required=True,
        metavar=("X", "Y", "Z"),
        help="target position [m], world",
    )
    ik.add_argument(
        "--rpy",
        type=float,
        nargs=3,
        metavar=("R", "P", "Y"),
        help="orientation [rad]; absent: position only",
    )
    ik.add_argument(
        "--seed", type=int, default=0, help="the swarm's seed (the same seed, the same answer)"
    )
    ik.set_defaults(func=_cmd_ik)

    gen = sub.add_parser(
        "generate",
        help="write a suite of random scenario files",
        formatter_class=_Help,
    )
    gen.add_argument(
        "--robot",
        default="vx300",
        help="a robot name or file (.toml, .urdf, MJCF .xml; written by absolute path)",
    )
    gen.add_argument("--count", type=int, default=100, help="scenarios to write")
    gen.add_argument("--seed", type=int, default=0, help="the same seed gives the same files")
    gen.add_argument("--out", required=True, help="output folder (empty, or --force)")
    gen.add_argument(
        "--family",
        choices=FAMILIES,
        default="path",
        help="kind of scene (README: generated suites)",
    )
    gen.add_argument("--waypoints", type=int, default=5, help="waypoints per scene")
    gen.add_argument(
        "--obstacles", type=int, default=1, help="obstacles per scene (path, wall, pose, low)"
    )
    gen.add_argument("--shapes", default=",".join(SHAPES), help="obstacle shapes to draw from")
    gen.add_argument(
        "--modes",
        default=",".join(f"{i}/{v}" for i in INTERPOLATIONS for v in VIAS),
        help="interpolation/via pairs to draw from",
    )
    gen.add_argument(
        "--orientation", choices=("free", "pose"), default="free", help="waypoint orientation"
    )
    gen.add_argument("--z-min", type=float, default=0.06, help="waypoint height band, low end [m]")
    gen.add_argument("--z-max", type=float, default=0.6, help="waypoint height band, high end [m]")
    gen.add_argument(
        "--force", action="store_true", help="replace the .toml files of a non-empty --out"
    )
    gen.add_argument("--quiet", action="store_true", help="print nothing on success")
    gen.set_defaults(func=_cmd_generate)

    sw = sub.add_parser(
        "sweep", formatter_class=_Help, help="run scenarios x seeds x settings on a Dask cluster"
    )
    sw.add_argument("inputs", nargs="+", help="scenario files or folders of them")
    sw.add_argument("--seeds", default="0", help="START:STOP (half-open), N, or a comma list")
    sw.add_argument(
        "--set",
        action="append",
        metavar="KEY=V1,V2",
        help="a scenario key and its values (repeatable: the cross product is run)",
    )
    sw.add_argument("--out", required=True, help="sweep folder (results.sqlite, runs/)")
    sw.add_argument("--workers", type=int, help="local worker processes (default: the cores)")
    sw.add_argument("--scheduler", help="an existing Dask scheduler, e.g. tcp://host:8786")
    sw.add_argument("--render", action="store_true", help="render the MP4s of every run")
    sw.add_argument(
        "--extend",
        action="store_true",
        help="widen the folder's study by this command's inputs, seeds and settings",
    )
    sw.add_argument(
        "--retry",
        action="append",
        choices=("user-error", "planning-error", "not-clean"),
        help="re-run recorded runs of this status too (crashes are always retried; repeatable)",
    )
    sw.add_argument(
        "--no-plots", action="store_true", help="skip every run's figures (~40 %% of a run)"
    )
    sw.add_argument(
        "--arrays",
        action="store_true",
        help="keep every run's trajectory.npz (5-15 MB a run: 10^4 runs are ~150 GB; without "
        "it a run keeps its metrics and scenario.toml, from which `armsim run` makes them again, "
        "bit for bit)",
    )
    sw.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    sw.set_defaults(func=_cmd_sweep)

    rep = sub.add_parser("report", formatter_class=_Help, help="summarise a sweep folder")
    rep.add_argument("folder", help="a sweep folder (armsim sweep --out)")
    rep.add_argument("--quiet", action="store_true", help="write report.md only, print nothing")
    rep.set_defaults(func=_cmd_report)

    viewer = sub.add_parser(
        "view",
        formatter_class=_Help,
        help="replay a run folder's motion in MuJoCo's viewer (needs a display)",
    )
    viewer.add_argument("folder", help="a run folder (armsim run --out)")
    viewer.add_argument(
        "--path", choices=("avoiding", "shortest"), default="avoiding", help="which path to play"
    )
    viewer.set_defaults(func=_cmd_view)

    model = sub.add_parser(
        "model", formatter_class=_Help, help="write the MJCF of a robot (or of a scene)"
    )
    model.add_argument("robot", help="a robot name or a robot file: .toml, .urdf or MJCF .xml")
    model.add_argument("--scene", help="scenario TOML whose obstacles to add")
    model.add_argument("--with-scene", action="store_true", help="add floor, lights, cameras")
    model.add_argument("--out", required=True, help="output .xml file")
    model.add_argument("--quiet", action="store_true", help="print nothing on success")
    model.set_defaults(func=_cmd_model)
    return parser


def _import_mujoco() -> None:
    """MuJoCo picks its GL backend when imported: a backend that cannot load (MUJOCO_GL=osmesa
    without OSMesa, say) breaks the import itself, so say that in one line."""
    import os

    try:
        import mujoco  # noqa: F401
        from dm_control import mjcf  # noqa: F401  (dm_control loads its own GL bindings)
    except Exception as exc:
        from planners.errors import RenderError

        raise RenderError(
            f"cannot import mujoco / dm_control with MUJOCO_GL={os.environ.get('MUJOCO_GL')!r} "
            f"({type(exc).__name__}: {exc}); use MUJOCO_GL=egl (armsim's default when unset)"
        ) from None


def _user_error() -> type:
    """planners.errors.ArmsimError, imported only once an exception is being matched: this
    module imports nothing of the project at the top, so ``armsim run`` starts its workers
    before paying for the project's imports (sim.app.pool)."""
    from planners.errors import ArmsimError

    return ArmsimError


MESSAGE_CHARS = 400  # the longest error line printed (a message quotes values short already)


def _one_line(exc: BaseException) -> str:
    """An exception's message as one line of at most MESSAGE_CHARS characters (MuJoCo's
    compiler errors span lines; a library's message may repeat a whole value)."""
    text = " ".join(str(exc).split())
    return text if len(text) <= MESSAGE_CHARS else text[: MESSAGE_CHARS - 3] + "..."


def main(argv: list[str] | None = None) -> int:
    import signal
    import warnings

    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.debug:  # every warning one line of ours (--debug: as the library writes it)
        from sim.app import notes

        notes.install()
    else:
        warnings.filterwarnings("ignore", module="glfw")
    if args.package_path:  # the environment carries it to the worker processes too
        dirs = [str(Path(d).resolve()) for d in args.package_path]
        os.environ["ARMSIM_PACKAGE_PATH"] = os.pathsep.join(
            dirs + [d for d in os.environ.get("ARMSIM_PACKAGE_PATH", "").split(os.pathsep) if d]
        )
    from sim.app import stop

    restore = stop.install()
    try:
        if args.command in ("model", "sweep"):  # run: after it has started its workers
            _import_mujoco()
        status = int(args.func(args))
        stop.check()  # a signal a library swallowed still ends the command as one
        return status
    except BaseException as exc:
        signum = stop.received()
        if signum is not None:  # whatever the signal came back as (see sim.app.stop)
            if args.debug and not isinstance(exc, stop.Stopped):
                raise
            print(stop.MESSAGES[signum], file=sys.stderr)
            return stop.EXIT_CODES[signum]
        if isinstance(exc, KeyboardInterrupt):  # raised by a library itself
            print(stop.MESSAGES[signal.SIGINT], file=sys.stderr)
            return stop.EXIT_CODES[signal.SIGINT]
        if isinstance(exc, _user_error()):
            if args.debug:
                raise
            print(f"armsim: error: {_one_line(exc)}", file=sys.stderr)
            return 2
        if not isinstance(exc, Exception) or args.debug:  # SystemExit and the like; --debug
            raise
        # an unexpected bug: still one line unless --debug
        print(
            f"armsim: internal error: {type(exc).__name__}: {_one_line(exc)} (rerun with --debug)",
            file=sys.stderr,
        )
        return 1
    finally:
        if argv is None:  # the command itself: a signal from here on finds the work done
            for s in stop.EXIT_CODES:
                signal.signal(s, signal.SIG_IGN)
        else:  # called in-process (tests): leave the caller's handlers as they were
            restore()

if __name__ == "__main__":
    raise SystemExit(main())

"""The main job as a new user meets it: a fresh clone of this repository's HEAD in a fresh
virtual environment, the README's install command, then ``armsim run`` on the built-in demos the
first time (numba compiles the kernels: the clone's cache is empty) and ``--later`` more times
(the kernels load from the cache). Prints each step's wall time, its CPU time (user + system,
every process it started included: the workers, ffmpeg) and exit code, and the first run over
the later ones' median.

The clone holds what is committed (a dirty working tree is named, not copied); pip fetches the
dependencies as the README's command does (its wheel cache, if any, is used). Nothing of the
environment that could point the run elsewhere is passed on (PYTHONPATH, VIRTUAL_ENV,
NUMBA_CACHE_DIR). Timings are this machine's at this hour: compare them within one run of this
script, never as pass/fail.

usage: python bench/first_run.py [--later 2] [--keep]
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DROPPED = ("PYTHONPATH", "VIRTUAL_ENV", "NUMBA_CACHE_DIR", "PYTHONHOME")


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _step(label: str, command: list[str], cwd: Path, env: dict) -> tuple[float, float, int]:
    """Run ``command``; print and return (wall [s], CPU [s], exit code)."""
    cpu0, t0 = _children_cpu(), time.perf_counter()
    proc = subprocess.run(command, cwd=cwd, env=env, stdout=subprocess.DEVNULL,
                          stderr=subprocess.PIPE, text=True)  # fmt: skip
    wall, cpu = time.perf_counter() - t0, _children_cpu() - cpu0
    print(f"| {label} | {wall:6.1f} | {cpu:6.1f} | {proc.returncode} |", flush=True)
    if proc.returncode:
        tail = proc.stderr.strip().splitlines()[-1:] or ["(nothing on stderr)"]
        print(f"  {label} failed: {tail[0]}", file=sys.stderr)
    return wall, cpu, proc.returncode


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--later", type=int, default=2, help="runs after the first (default 2)")
    ap.add_argument("--keep", action="store_true", help="keep the clone and its venv")
    args = ap.parse_args()
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True,
                          text=True, check=True).stdout.strip()  # fmt: skip
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO,
                           capture_output=True, text=True, check=True).stdout.strip()  # fmt: skip
    note = " (the working tree's changes are not in it)" if dirty else ""
    print(f"# the main job on a fresh clone of {head}{note}")
    print(f"# {os.uname().machine}, {len(os.sched_getaffinity(0))} cores, Python {sys.version.split()[0]}\n")
    tmp = Path(tempfile.mkdtemp(prefix="armsim-first-run-"))
    env = {k: v for k, v in os.environ.items() if k not in DROPPED}
    try:
        clone, venv = tmp / "armsim", tmp / "venv"
        subprocess.run(["git", "clone", "-q", str(REPO), str(clone)], check=True)
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
        env["VIRTUAL_ENV"] = str(venv)
        print("| step | wall [s] | CPU [s] | exit |\n|---|---|---|---|")
        python = str(venv / "bin" / "python3")
        if _step("pip install -e .", [python, "-m", "pip", "install", "-q", "-e", "."], clone, env)[2]:
            raise SystemExit(1)
        armsim = str(venv / "bin" / "armsim")
        runs = []
        for k in range(1 + args.later):
            shutil.rmtree(clone / "renders", ignore_errors=True)
            runs.append(_step("armsim run, first" if k == 0 else f"armsim run, later {k}", [armsim, "run"],
                              clone, env))  # fmt: skip
        if args.later:
            wall = statistics.median(w for w, _, _ in runs[1:])
            cpu = statistics.median(c for _, c, _ in runs[1:])
            print(f"\nfirst run {runs[0][0]:.1f} s against the later runs' median {wall:.1f} s "
                  f"({runs[0][0] / wall:.2f}x); the first run's extra CPU (compiling): "
                  f"{runs[0][1] - cpu:.1f} s")  # fmt: skip
    finally:
        if args.keep:
            print(f"\nkept: {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()

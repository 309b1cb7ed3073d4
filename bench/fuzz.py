"""Fuzzing ``armsim run`` with mutated scenario and robot files (``tests/fuzzing.py``: random
edits of valid files, seeded): every outcome must be exit 0, 2 or 3, never 1 (an internal
error); stderr holds no traceback, an error is one line, nothing half-written or temporary is
left. Each case runs ``armsim``'s own ``main`` (``--no-render --no-plots``) in one of two
long-lived worker processes, with file descriptor 2 captured, so a library writing to stderr
directly is seen too. Cases that break a rule are kept under the printed folder.

usage: python bench/fuzz.py [--count 2000] [--seed 0] [--workers 2]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import shutil
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(REPO), str(REPO / "tests")]
os.environ.setdefault("MUJOCO_GL", "egl")


def _case(args: tuple[int, int, str]) -> dict:
    import numpy as np
    from fuzzing import mutated_case

    from sim.app.cli import main

    seed, k, root = args
    folder = Path(root) / f"case{k:05d}"
    path = mutated_case(np.random.default_rng([seed, k]), folder)
    out = folder / "out"
    capture = folder / "stderr.txt"
    sys.stderr.flush()
    saved = os.dup(2)
    with open(capture, "w") as f:
        os.dup2(f.fileno(), 2)
        t0 = time.perf_counter()
        try:
            code = main(["run", str(path), "--out", str(out), "--no-render", "--no-plots", "--quiet"])
        except SystemExit as exc:  # argparse
            code = exc.code
        except BaseException as exc:  # main let something through: a bug of its own
            print(f"escaped main: {type(exc).__name__}: {exc}", file=sys.stderr)
            code = -1
        seconds = time.perf_counter() - t0
        sys.stderr.flush()
        os.dup2(saved, 2)
    os.close(saved)
    err = capture.read_text()
    lines = err.strip().splitlines()
    problems = []
    if code not in (0, 2, 3):
        problems.append(f"exit {code}")
    if "Traceback" in err:
        problems.append("traceback")
    if code == 2 and len(lines) != 1:
        problems.append(f"{len(lines)} stderr lines")
    if code in (0, 3) and any(not line.startswith(("armsim: note:", "armsim: fault:")) for line in lines):
        problems.append("stderr noise")
    if code == 2 and out.exists():
        problems.append("written despite an error")
    if code in (0, 3) and not (out / "metrics.json").is_file():
        problems.append("no metrics.json")
    if [p.name for p in folder.iterdir() if p.name.startswith(".")]:
        problems.append("temporary folder left")
    message = lines[0] if lines else ""
    if not problems:
        shutil.rmtree(folder, ignore_errors=True)
    return {"k": k, "code": code, "problems": problems, "seconds": seconds,
            "message": message, "folder": str(folder)}  # fmt: skip


def _kind(message: str) -> str:
    """An error line's class: the words after the last key, numbers and quotes dropped."""
    text = message.removeprefix("armsim: error: ")
    tail = text.split(": ")[-1] if ": " in text else text
    words = [w for w in tail.split() if w.isalpha()][:5]
    return " ".join(words) or tail[:40]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="armsim-fuzz-"))
    t0 = time.perf_counter()
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(a.workers, maxtasksperchild=200) as pool:
        results = list(pool.imap_unordered(_case, [(a.seed, k, str(root)) for k in range(a.count)]))
    wall = time.perf_counter() - t0
    codes = Counter(r["code"] for r in results)
    bad = [r for r in results if r["problems"]]
    print(f"# {a.count} mutated files (seed {a.seed}), {a.workers} workers, {wall:.0f} s")
    print(f"exit codes: {dict(sorted(codes.items(), key=lambda kv: str(kv[0])))}")
    print(f"internal errors (exit 1): {codes.get(1, 0)}; tracebacks: "
          f"{sum('traceback' in r['problems'] for r in results)}; cases breaking a rule: {len(bad)}")  # fmt: skip
    slow = max(results, key=lambda r: r["seconds"])
    print(f"slowest case: {slow['seconds']:.1f} s (exit {slow['code']})")
    print("\nmost common user errors:")
    for kind, n in Counter(_kind(r["message"]) for r in results if r["code"] == 2).most_common(12):
        print(f"  {n:5d}  {kind}")
    for r in bad[:20]:
        print(f"\nBROKEN case {r['k']} ({', '.join(r['problems'])}): {r['message'][:300]}\n  kept in {r['folder']}")
    if not bad:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()

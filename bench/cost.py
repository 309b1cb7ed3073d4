"""How cost grows with the scenario: one fresh ``armsim run FILE --no-render`` process per
scenario (plots on, as a user runs it), its wall time, peak memory (the child's max RSS) and
where the time went (metrics.json's timing_s), over

* 5 / 20 / 80 / 200 waypoints (the ViperX 300, joint interpolation, no obstacles);
* 1 / 10 / 100 / 1,000 obstacles (five waypoints; spheres, boxes and cylinders placed at random
  0.95-2.5 m from the base, beyond the arm's 0.91 m reach: every one is checked, none blocks,
  so the rows differ by the obstacles' count alone);
* arms of 1 and 2 joints (robot files written here).

The scenes are drawn from ``--seed``; nothing in them is tuned to the code. Prints one table;
timings are this machine's, for comparison with each other, never pass/fail.

usage: python bench/cost.py [--seed 7]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent


def _scenario(name: str, robot: str, waypoints, obstacles=(), interpolation: str = "joint") -> str:
    text = f'name = "{name}"\nrobot = "{robot}"\ninterpolation = "{interpolation}"\n'
    for p in waypoints:
        text += f"\n[[waypoints]]\nposition = [{p[0]:.12f}, {p[1]:.12f}, {p[2]:.12f}]\n"
    for shape, pos, size in obstacles:
        text += (f'\n[[obstacles]]\nshape = "{shape}"\nposition = [{pos[0]:.4f}, {pos[1]:.4f}, '
                 f"{pos[2]:.4f}]\nsize = [{', '.join(f'{s:.4f}' for s in size)}]\n")  # fmt: skip
    return text + "\n[planner]\nparticles = 20\niterations = 60\n"


def _waypoints(rng, k: int) -> np.ndarray:
    """k positions in the ViperX 300's reach in front of it (0.3-0.5 m out, 0.15-0.4 m up)."""
    a, r = rng.uniform(-1.2, 1.2, k), rng.uniform(0.3, 0.5, k)
    return np.stack([r * np.cos(a), r * np.sin(a), rng.uniform(0.15, 0.4, k)], axis=1)


def _obstacles(rng, k: int) -> list:
    """k obstacles 0.95-2.5 m from the base (beyond the ViperX 300's reach)."""
    out = []
    while len(out) < k:
        a, r, z = rng.uniform(0, 2 * np.pi), rng.uniform(0.95, 2.5), rng.uniform(0.05, 0.8)
        pos = np.array([r * np.cos(a), r * np.sin(a), z])
        shape = ("sphere", "box", "cylinder")[len(out) % 3]
        size = {"sphere": [0.02], "box": [0.02, 0.02, 0.02], "cylinder": [0.015, 0.03]}[shape]
        out.append((shape, pos, size))
    return out


def _robot(n: int) -> str:
    dh = [[0.25, 0.0, 0.2, 0.0], [0.2, 0.0, 0.0, 0.0]][:n]
    return (f'name = "planar{n}"\ndh = {dh}\nqlim = {[[-3.0, 3.0]] * n}\n'
            f"max_velocity = {[2.0] * n}\nmax_acceleration = {[4.0] * n}\n"
            f"link_radii = {[0.03] * n}\n")  # fmt: skip


def run(path: Path, out: Path) -> dict:
    """One fresh ``armsim run`` of ``path`` -> exit code, wall [s], max RSS [MB], timing_s."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, "-m", "sim", "run", str(path), "--out", str(out),
                             "--no-render", "--quiet"], stderr=subprocess.PIPE, cwd=REPO)  # fmt: skip
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    err = proc.stderr.read().decode().strip()
    metrics = out / "metrics.json"
    timing = json.loads(metrics.read_text())["timing_s"] if metrics.exists() else {}
    return {"rc": os.waitstatus_to_exitcode(status), "wall": wall, "rss": usage.ru_maxrss / 1024,
            "timing": timing, "stderr_lines": len(err.splitlines()) if err else 0, "err": err}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seed", type=int, default=7)
    a = ap.parse_args()
    rng = np.random.default_rng(a.seed)
    work = Path(tempfile.mkdtemp(prefix="cost_"))
    cases = []
    for k in (5, 20, 80, 200):
        cases.append((f"{k} waypoints", _scenario(f"wp{k}", "vx300", _waypoints(rng, k))))
    five = _waypoints(rng, 5)
    for k in (1, 10, 100, 1000):
        cases.append((f"{k} obstacles", _scenario(f"ob{k}", "vx300", five, _obstacles(rng, k))))
    for n in (1, 2):
        (work / f"planar{n}.toml").write_text(_robot(n))
        reach = 0.25 if n == 1 else 0.4  # a 1-joint arm reaches one circle
        a_ = rng.uniform(-2.5, 2.5, 4)
        pts = np.stack([reach * np.cos(a_), reach * np.sin(a_), np.full(4, 0.2)], axis=1)
        cases.append((f"{n}-joint arm", _scenario(f"arm{n}", f"planar{n}.toml", pts)))
    # one run first, so every row sees compiled kernels (a first run compiles for all of them)
    (work / "warm.toml").write_text(cases[0][1].replace('"wp5"', '"warm"'))
    run(work / "warm.toml", work / "warm")
    print(f"{'scenario':14s} {'exit':>4s} {'wall [s]':>8s} {'max RSS [MB]':>12s} {'planning':>8s} "
          f"{'simulation':>10s} {'plots':>6s} {'stderr lines':>12s}")  # fmt: skip
    for label, text in cases:
        path = work / f"{label.replace(' ', '_')}.toml"
        path.write_text(text)
        r = run(path, work / path.stem)
        t = r["timing"]
        print(f"{label:14s} {r['rc']:4d} {r['wall']:8.2f} {r['rss']:12.0f} "
              f"{t.get('planning', float('nan')):8.2f} {t.get('simulation', float('nan')):10.2f} "
              f"{t.get('plots', float('nan')):6.2f} {r['stderr_lines']:12d}"
              + (f"  {r['err'][:100]}" if r["rc"] not in (0, 3) else ""))  # fmt: skip


if __name__ == "__main__":
    main()

"""Every arm file through the whole pipeline as users run it: ``armsim generate --robot FILE``
for each family, one ``armsim run`` per arm (its worker processes), then the shared
independent replay (``../shared/tools/replay_check.py``, MuJoCo alone on the scene.xml
written) of every run written. Prints per arm: scenes, exit codes, runs clean by the replay.

usage: python bench/arms.py [--per-family 9] [--seed 100] [FILE ...]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
FAMILIES = ("path", "clutter", "wall", "shelf", "pose", "low")
DEFAULT = ["assets/robots/ur5e/ur5e.urdf", "assets/robots/ur5e/ur5e.xml",
           "assets/robots/panda/panda.urdf", "assets/robots/panda/panda.xml"]  # fmt: skip
REPLAY = REPO.parent / "shared" / "tools" / "replay_check.py"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("files", nargs="*", default=DEFAULT)
    ap.add_argument("--per-family", type=int, default=9)
    ap.add_argument("--seed", type=int, default=100)
    a = ap.parse_args()
    armsim = [sys.executable, "-m", "sim"]
    print(
        f"{'arm file':34s} {'scenes':>6s} {'exit code:count':22s} {'replayed':>8s} {'clean':>6s} {'wall [s]':>8s}"
    )
    for file in a.files:
        work = Path(tempfile.mkdtemp(prefix="arms_"))
        scenes = []
        for k, family in enumerate(FAMILIES):
            out = work / family
            subprocess.run([*armsim, "generate", "--robot", str(REPO / file), "--family", family,
                            "--count", str(a.per_family), "--seed", str(a.seed + k), "--out", str(out),
                            "--quiet"], check=True)  # fmt: skip
            scenes += sorted(out.glob("*.toml"))
        t0 = time.perf_counter()
        runs = work / "runs"

        def one(scene: Path, runs: Path = runs) -> tuple[int, str]:
            # One fresh armsim process per scene, as a user runs it; two at a time (2 cores).
            r = subprocess.run([*armsim, "run", str(scene), "--out", str(runs / scene.stem), "--no-render",
                                "--no-plots", "--quiet"], capture_output=True, text=True)  # fmt: skip
            return r.returncode, r.stderr.strip()

        with ThreadPoolExecutor(2) as pool:
            results = list(pool.map(one, scenes))
        wall = time.perf_counter() - t0
        codes = Counter(rc for rc, _ in results)
        written = (
            sorted(p for p in runs.iterdir() if (p / "metrics.json").exists())
            if runs.exists()
            else []
        )
        clean = 0
        bad = []
        for run in written:
            rep = subprocess.run(
                [sys.executable, str(REPLAY), str(run)], capture_output=True, text=True
            )
            lines = [json.loads(x) for x in rep.stdout.splitlines() if x.startswith("{")]
            av = lines[-1]["avoiding"] if lines else {"error": rep.stderr[-200:]}
            ok = (not av.get("error") and av["replay_contact_steps"] == 0 and av["replay_self_steps"] == 0
                  and av["replay_floor_steps"] == 0 and av["limit_violation"] == 0.0)  # fmt: skip
            clean += ok
            if not ok:
                bad.append((run.name, av))
        summary = " ".join(f"{rc}:{k}" for rc, k in sorted(codes.items()))
        print(
            f"{file:34s} {len(scenes):6d} {summary:22s} {len(written):8d} {clean:6d} {wall:8.1f}",
            flush=True,
        )
        for name, av in bad:
            print(f"    not clean: {name}: {av}")
        reasons = Counter(err.split(":", 2)[-1].strip()[:70] for rc, err in results if rc)
        for reason, count in reasons.most_common(4):
            print(f"    {count} x {reason}")


if __name__ == "__main__":
    main()

"""``armsim view RUN_DIR``: a run folder's scene and one path's simulated motion in MuJoCo's
interactive viewer (``mujoco.viewer``), played in real time and looped; where no display
exists, one line says why (and how to look at the run without one)."""

from __future__ import annotations

import os
import time
from pathlib import Path

from planners.errors import ViewError

PATHS = ("avoiding", "shortest")


def view(run_dir: Path, path: str = "avoiding", loops: int | None = None) -> int:
    """Open ``run_dir/scene.xml`` and replay ``run_dir/<path>/trajectory.npz``'s simulated
    joint positions (``sim_t``, ``sim_q``) until the window is closed (or ``loops`` times)."""
    run_dir = Path(run_dir)
    scene = run_dir / "scene.xml"
    npz = run_dir / path / "trajectory.npz"
    if scene.is_file() and not npz.is_file() and (run_dir / "scenario.toml").is_file():
        raise ViewError(
            f"{run_dir}: no {npz.relative_to(run_dir)} (a sweep keeps arrays only with --arrays); "
            f"`armsim run {run_dir / 'scenario.toml'} --out DIR` makes this run again with them"
        )
    for f in (scene, npz):
        if not f.is_file():
            raise ViewError(f"{run_dir}: no {f.relative_to(run_dir)}; is it an armsim run folder?")
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ViewError(
            "armsim view needs a display (DISPLAY is not set): watch "
            f"{run_dir / (path + '.mp4')} or open {scene} in MuJoCo's `simulate` instead"
        )
    import mujoco
    import numpy as np

    try:
        import mujoco.viewer
    except Exception as exc:  # noqa: BLE001  (a GL or GLFW problem, said in one line)
        raise ViewError(f"mujoco.viewer cannot start here: {exc}") from None
    model = mujoco.MjModel.from_xml_path(str(scene))
    data = mujoco.MjData(model)
    with np.load(npz) as z:
        t, q = z["sim_t"], z["sim_q"]
    try:
        handle = mujoco.viewer.launch_passive(model, data)
    except Exception as exc:  # noqa: BLE001
        raise ViewError(f"mujoco.viewer cannot open a window: {exc}") from None
    with handle:
        played = 0
        while handle.is_running() and (loops is None or played < loops):
            start = time.perf_counter()
            for k in range(len(t)):
                if not handle.is_running():
                    break
                data.qpos[:] = q[k]
                mujoco.mj_forward(model, data)
                handle.sync()
                lag = t[k] - (time.perf_counter() - start)
                if lag > 0:
                    time.sleep(lag)
            played += 1
    return 0

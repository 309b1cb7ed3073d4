"""Simulation and rendering overheads: our Simulator loop (recording, contacts, checks) against
a bare ``mj_step`` loop with the same controls on the same scene; our frame renderer (trace,
contact highlighting) against a bare ``mujoco.Renderer`` loop over the same states.

Run: ``python bench/sim.py`` (EGL; on a machine without GPU, Mesa's llvmpipe)
"""

import os
import sys
import time
from pathlib import Path

# Run as a script, this file's folder comes first on sys.path and "sim" would be this file:
# put the project root first and the bench folder (for _util) last.
HERE = Path(__file__).resolve().parent
sys.path[:] = [str(HERE.parent)] + [p for p in sys.path if Path(p or ".").resolve() != HERE]
sys.path.append(str(HERE))
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
from _util import header  # noqa: E402

from planners.plan import plan  # noqa: E402
from planners.scenario import demo_scenarios, load_scenario  # noqa: E402
from sim.app.render import FrameRenderer, RenderOptions, frame_steps  # noqa: E402
from sim.scene import scene_xml  # noqa: E402
from sim.simulate import Simulator  # noqa: E402

header("simulation steps/s and render frames/s, ours vs bare MuJoCo")
for path in demo_scenarios():
    sc = load_scenario(path)
    result = plan(sc)
    model = mujoco.MjModel.from_xml_string(scene_xml(sc.robot, sc.obstacles))
    sim = Simulator(model, sc.robot)
    for name in ("shortest", "avoiding"):
        traj = getattr(result, name).trajectory
        t0 = time.perf_counter()
        res = sim.run(traj)
        ours = time.perf_counter() - t0
        data = mujoco.MjData(model)
        data.qpos[:] = res.q_ref[0]
        t0 = time.perf_counter()
        for k in range(len(res.t)):
            data.ctrl[:] = res.ctrl[k]
            mujoco.mj_step(model, data)
        bare = time.perf_counter() - t0
        n = len(res.t)
        print(
            f"{sc.name:12} {name:9} steps {n:5d}: ours {n / ours:9.0f} steps/s, bare mj_step {n / bare:9.0f} "
            f"steps/s -> overhead x{ours / bare:.2f} ({ours / res.t[-1]:.3f} s per simulated s)"
        )
    # Rendering, on the obstacle path: ours under each anti-aliasing, then a bare Renderer
    # (MuJoCo's default: 4x multisampling). Wall and CPU time (the rasterizer's threads too).
    def timed(fn):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        return time.perf_counter() - w0, time.process_time() - c0

    ours = {}
    for key, antialias, layered in (("fxaa", "fxaa", True), ("whole", "fxaa", False),
                                    ("msaa", "msaa", True)):  # fmt: skip
        opts = RenderOptions(antialias=antialias)
        fr = FrameRenderer(model, opts, layered=layered)
        n = sum(1 for _ in fr.iter_frames(res, "avoiding"))  # a first pass loads the filter
        ours[key] = timed(lambda fr=fr, res=res: sum(1 for _ in fr.iter_frames(res, "avoiding")))
        fr.close()
    renderer = mujoco.Renderer(model, opts.height, opts.width)
    data = mujoco.MjData(model)

    def bare_loop(model=model, data=data, renderer=renderer, res=res, opts=opts):
        for k in frame_steps(res, opts.fps):
            data.qpos[:] = res.qpos[k]
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=opts.camera)
            renderer.render()

    bare = timed(bare_loop)
    renderer.close()
    (fw, fc), (ww, wc), (mw, mc) = ours["fxaa"], ours["whole"], ours["msaa"]
    print(
        f"{sc.name:12} render    {n} frames {opts.width}x{opts.height}: ours fxaa {n / fw:5.1f} fps "
        f"({fc / n * 1e3:.1f} CPU-ms; each frame drawn whole {n / ww:5.1f} fps, {wc / n * 1e3:.1f} "
        f"CPU-ms: backdrop x{fc / wc:.2f}), ours msaa {n / mw:5.1f} fps ({mc / n * 1e3:.1f} CPU-ms), "
        f"bare Renderer (msaa) {n / bare[0]:5.1f} fps ({bare[1] / n * 1e3:.1f} CPU-ms) -> fxaa/bare "
        f"CPU x{fc / bare[1]:.2f}, msaa/bare x{mc / bare[1]:.2f}"
    )

"""armsim simulation: everything that touches MuJoCo.

The run's core: the robot's MJCF (:mod:`sim.mjcf`), the scene with its obstacles
(:mod:`sim.scene`), the simulation under position control with its contact log
(:mod:`sim.simulate`), the verdict on a simulated path (:mod:`sim.verdict`), the metrics
(:mod:`sim.metrics`) and one scenario planned and simulated (:mod:`sim.evaluate`). The
application (command line, runs, sweeps, output folders, plots, renders) is :mod:`sim.app`.
"""

import os

# Off-screen rendering by default; set before mujoco / dm_control pick a GL backend.
os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] in ("egl", "osmesa"):
    # PyOpenGL must use the same platform, or the first GL import fails.
    os.environ["PYOPENGL_PLATFORM"] = os.environ["MUJOCO_GL"]

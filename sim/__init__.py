"""armsim simulation: everything that touches MuJoCo (models, scenes, simulation, renders, CLI)."""

import os

# Off-screen rendering by default; set before mujoco / dm_control pick a GL backend.
os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] in ("egl", "osmesa"):
    # PyOpenGL must use the same platform, or the first GL import fails.
    os.environ["PYOPENGL_PLATFORM"] = os.environ["MUJOCO_GL"]

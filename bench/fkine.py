"""Forward kinematics: 10,000 Puma 560 configurations through our vectorised ``fkine``, beside
MuJoCo's ``mj_kinematics`` (one call per configuration) and the Robotics Toolbox's ``fkine``.

Run: ``python bench/fkine.py``
"""

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from _util import best_of, header  # noqa: E402

from planners import fkine, get_robot  # noqa: E402
from sim.scene import scene_model  # noqa: E402

header("fkine: 10,000 configurations of the 6-DOF Puma 560")
robot = get_robot("puma560")
q = np.random.default_rng(0).uniform(robot.qlim[:, 0], robot.qlim[:, 1], size=(10_000, 6))
ours = best_of(lambda: fkine(robot, q), repeat=10)
print(
    f"armsim fkine (vectorised)          {1e3 * ours:8.2f} ms   ({1e9 * ours / len(q):6.0f} ns/config)"
)

model, _ = scene_model(robot)
data = mujoco.MjData(model)


def mj_loop():
    for row in q:
        data.qpos[:] = row
        mujoco.mj_kinematics(model, data)


mj = best_of(mj_loop, repeat=3)
print(f"MuJoCo mj_kinematics, Python loop  {1e3 * mj:8.2f} ms   ratio {mj / ours:6.1f}x ours")
try:
    import roboticstoolbox as rtb

    puma = rtb.models.DH.Puma560()
    sub = q[:1000]
    rt = best_of(lambda: puma.fkine(sub), repeat=3) * len(q) / len(sub)
    print(
        f"roboticstoolbox DHRobot.fkine      {1e3 * rt:8.2f} ms   ratio {rt / ours:6.1f}x ours (1,000 timed, scaled)"
    )
    T_rtb = np.array(puma.fkine(sub).A)
    print(f"max |ours - toolbox| over 1,000    {np.abs(fkine(robot, sub) - T_rtb).max():.2e}")
except ImportError:
    print("roboticstoolbox not installed (pip install -e '.[bench]'): skipped")

"""armsim planners: pure numpy/scipy robot maths.

Robots as serial chains, forward kinematics, PSO, PSO inverse kinematics, quintic and
Cartesian trajectories, whole-arm collision distances and the shortest / obstacle-avoiding path
planner. Nothing here imports MuJoCo.

The names below are loaded on first use (PEP 562): importing a small module of the package
(``planners.choices``, ``planners.errors``) does not load numba and the kernels.
"""

from __future__ import annotations

import importlib

_LAZY = {
    "ArmsimError": "planners.errors",
    "IKError": "planners.errors",
    "PlanningError": "planners.errors",
    "RobotFileError": "planners.errors",
    "ScenarioError": "planners.errors",
    "TrajectoryError": "planners.errors",
    "Robot": "planners.robots",
    "get_robot": "planners.robot_files",
    "load_robot": "planners.robot_files",
    "robot_names": "planners.robot_files",
    "fkine": "planners.kinematics",
    "jacobian": "planners.kinematics",
    "Limits": "planners.limits",
    "load_scenario": "planners.scenario",
    "demo_scenarios": "planners.scenario",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'planners' has no attribute {name!r}")

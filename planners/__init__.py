"""armsim planners: pure numpy/scipy robot maths.

Robots as DH tables, forward kinematics, PSO, PSO inverse kinematics,
quintic and Cartesian trajectories, whole-arm collision distances and the
shortest / obstacle-avoiding path planner. Nothing here imports MuJoCo.
"""

from planners.errors import (
    ArmsimError,
    IKError,
    PlanningError,
    RobotFileError,
    ScenarioError,
    TrajectoryError,
)
from planners.kinematics import fkine, jacobian
from planners.robots import Robot, get_robot, load_robot, robot_names

__all__ = [
    "ArmsimError",
    "IKError",
    "PlanningError",
    "RobotFileError",
    "ScenarioError",
    "TrajectoryError",
    "Robot",
    "fkine",
    "get_robot",
    "jacobian",
    "load_robot",
    "robot_names",
]

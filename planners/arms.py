"""The paper's two arms, as DH tables: Robot 1 (``puma560``, 6-DOF) and Robot 2 (``vx300``,
5-DOF). The arms shipped as files (UR5e, Franka Panda, ...) live in ``assets/robots/``."""

from __future__ import annotations

import math

import numpy as np

from planners.robots import Robot, frozen

_PI = math.pi


def _puma560() -> Robot:
    deg = _PI / 180.0
    # Gear ratios and rotor inertias of the Robotics Toolbox model; armature = Jm G^2.
    gear = np.array([-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686])
    jm = np.array([200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6])
    return Robot(
        name="puma560",
        description=(
            "Unimation Puma 560, standard DH with the pedestal in d1, after the Robotics "
            "Toolbox for Python (models/DH/Puma560.py, v1.5.0; Corke & Armstrong-Helouvry 1994). "
            "Masses, COMs and inertias are the toolbox's; m1 = 0 as published (Izz about "
            "joint 1 = 0.35 kg m^2 is kept); armature = Jm G^2."
        ),
        dh=frozen(
            [
                [0.0, _PI / 2, 0.67183, 0.0],
                [0.4318, 0.0, 0.0, 0.0],
                [0.0203, -_PI / 2, 0.15005, 0.0],
                [0.0, _PI / 2, 0.4318, 0.0],
                [0.0, -_PI / 2, 0.0, 0.0],
                [0.0, 0.0, 0.0, 0.0],
            ]
        ),
        qlim=frozen(
            [
                [-160 * deg, 160 * deg],
                [-45 * deg, 225 * deg],
                [-225 * deg, 45 * deg],
                [-110 * deg, 170 * deg],
                [-100 * deg, 100 * deg],
                [-266 * deg, 266 * deg],
            ]
        ),
        max_velocity=frozen([1.5, 1.5, 1.5, 3.0, 3.0, 3.0]),
        max_acceleration=frozen([3.0, 3.0, 3.0, 6.0, 6.0, 6.0]),
        link_radii=frozen([0.09, 0.07, 0.055, 0.045, 0.04, 0.03]),
        configurations={
            "home": frozen([0.0, _PI / 4, -_PI, 0.0, _PI / 4, 0.0]),
            "qz": frozen(np.zeros(6)),
            "qr": frozen([0.0, _PI / 2, -_PI / 2, 0.0, 0.0, 0.0]),
        },
        link_mass=frozen([0.0, 17.4, 4.8, 0.82, 0.34, 0.09]),
        link_com=frozen(
            [
                [0.0, 0.0, 0.0],
                [-0.3638, 0.006, 0.2275],
                [-0.0203, -0.0141, 0.070],
                [0.0, 0.019, 0.0],
                [0.0, 0.0, 0.0],
                [0.0, 0.0, 0.032],
            ]
        ),
        link_inertia=frozen(
            [
                [0.0, 0.35, 0.0],
                [0.13, 0.524, 0.539],
                [0.066, 0.086, 0.0125],
                [1.8e-3, 1.3e-3, 1.8e-3],
                [0.3e-3, 0.4e-3, 0.3e-3],
                [0.15e-3, 0.15e-3, 0.04e-3],
            ]
        ),
        armature=frozen(jm * gear**2),
        force_limit=frozen([97.6, 186.4, 89.4, 24.2, 20.1, 21.3]),
    )


VX300_BETA = -math.atan2(0.300, 0.05955)
VX300_A2 = math.hypot(0.05955, 0.300)


def _vx300() -> Robot:
    return Robot(
        name="vx300",
        description=(
            "Interbotix ViperX 300 5-DOF, standard DH equivalent to its URDF up to "
            "ee_gripper_link. Masses from capsule volumes at 700 kg/m^3 (a hollow aluminium "
            "and servo arm; about 2.8 kg in all); armature and torque limits after Dynamixel "
            "XM540/XM430 servos (approximate)."
        ),
        dh=frozen(
            [
                [0.0, -_PI / 2, 0.12675, 0.0],
                [VX300_A2, _PI, 0.0, VX300_BETA],
                [0.300, 0.0, 0.0, VX300_BETA],
                [0.0, _PI / 2, 0.0, _PI / 2],
                [0.0, 0.0, 0.17694, 0.0],
            ]
        ),
        qlim=frozen(
            [
                [-_PI, _PI],
                [-1.8500, 1.7628],
                [-1.6057, 1.7628],
                [-2.2689, 1.8675],
                [-_PI, _PI],
            ]
        ),
        max_velocity=frozen([2.0, 2.0, 2.0, 3.0, 3.0]),
        max_acceleration=frozen([5.0, 5.0, 5.0, 8.0, 8.0]),
        link_radii=frozen([0.045, 0.035, 0.03, 0.03, 0.025]),
        configurations={
            "home": frozen(np.zeros(5)),  # Interbotix's home pose: upper arm up, forearm level
            "sleep": frozen([0.0, -1.80, 1.55, 0.80, 0.0]),
        },
        density=700.0,
        armature=frozen([0.05, 0.1, 0.05, 0.02, 0.01]),
        force_limit=frozen([10.0, 20.0, 10.0, 5.0, 3.0]),
    )


BUILTIN = {"puma560": _puma560, "vx300": _vx300}

"""Joint groups, limits and reference poses of the mobile YuMi in ``assets/mobile_yumi.xml``.

Joint names follow the published description. ABB numbers the arm joints 1, 2, 7, 3, 4, 5, 6
along the chain; every list here is in *kinematic* order (shoulder to flange).
"""

from __future__ import annotations

import numpy as np

SIDES: tuple[str, str] = ("r", "l")

_KINEMATIC_ORDER = ("1", "2", "7", "3", "4", "5", "6")

#: Arm joints per side, kinematic order.
ARM_JOINTS: dict[str, tuple[str, ...]] = {
    s: tuple(f"yumi_joint_{k}_{s}" for k in _KINEMATIC_ORDER) for s in SIDES
}
#: Planar base joints (world-frame x, y slides and yaw hinge), and their velocity actuators.
BASE_JOINTS: tuple[str, str, str] = ("base_x", "base_y", "base_yaw")
GRIPPER_JOINTS: dict[str, tuple[str, str]] = {
    s: (f"gripper_{s}_joint", f"gripper_{s}_joint_m") for s in SIDES
}
GRIPPER_ACTUATORS: dict[str, str] = {s: f"gripper_{s}" for s in SIDES}
TCP_SITES: dict[str, str] = {s: f"gripper_{s}_tcp" for s in SIDES}

#: Joint velocity limits (rad/s), kinematic order, both arms.
ARM_VELOCITY_LIMITS = np.array([np.pi] * 4 + [np.deg2rad(400.0)] * 3)
#: Base limits: |vx|, |vy| (m/s), |yaw rate| (rad/s), and accelerations (m/s^2, rad/s^2).
BASE_VELOCITY_LIMITS = np.array([1.0, 1.0, 4.0])
BASE_ACCELERATION_LIMITS = np.array([1.0, 1.0, 25.0])
#: Finger opening per finger (m) and its speed limit (m/s).
GRIPPER_OPEN_M = 0.025
GRIPPER_SPEED_MPS = 0.025

#: A collision-free home pose: grippers 0.36 m ahead of yumi_body, 0.40 m apart and 0.36 m up
#: (0.89 m above the floor, clear of table and counter tops), pointing down, elbows out.
#: Kinematic order. The left arm mirrors the right (joints 1, 7, 4 and 6 change sign).
_HOME_R = np.array([1.0553, -1.4847, -0.1340, 1.0483, -1.3645, 2.0415, -2.2326])
MIRROR_SIGNS = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
HOME_POSE: dict[str, np.ndarray] = {"r": _HOME_R, "l": MIRROR_SIGNS * _HOME_R}

"""The observed skeleton's layout: the upper-body joints a perceived skeleton reports, in order.

The first paper's upper-body joints (OpenNI names). Every ``(K, 3)`` or ``(K, 2)`` skeleton in a
:class:`~hoi_assist_env.perception.frame.Frame`, a dataset or an observation has its rows in this
order; the avatar's model names a site after each (``world.avatar``). No dependencies: predictors
read it without importing the simulator.
"""

from __future__ import annotations

#: The joints, in row order (the avatar's site names).
SKELETON_JOINTS: tuple[str, ...] = (
    "human_head",
    "human_neck",
    "human_torso",
    "human_shoulder_l",
    "human_elbow_l",
    "human_hand_l",
    "human_shoulder_r",
    "human_elbow_r",
    "human_hand_r",
    "human_hip_l",
    "human_hip_r",
)
N_JOINTS = len(SKELETON_JOINTS)

#: Row indices of the joints the predictors and the robot single out.
HEAD, NECK, TORSO = 0, 1, 2
HAND_L, HAND_R = 5, 8

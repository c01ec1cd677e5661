"""Whole-body differential IK of the mobile YuMi with mink.

- :mod:`~hoi_assist_env.robot.ik.model`: the robot-only MuJoCo model the IK solves on (the
  furniture, the perceived human and the objects added as geoms to keep clear of);
- :mod:`~hoi_assist_env.robot.ik.limits`: the collision limits (mink's, passing only active rows;
  one that restores a violated clearance);
- :mod:`~hoi_assist_env.robot.ik.solver`: :class:`WholeBodyIK`, the tasks, one QP per control step,
  the dry runs;
- :mod:`~hoi_assist_env.robot.ik.scene`: the obstacles posed before every solve (objects, the
  perceived human, the held object's stand-in);
- :mod:`~hoi_assist_env.robot.ik.clearance`: distance queries on the model (the perceived human,
  furniture along straight base legs);
- :mod:`~hoi_assist_env.robot.ik.dry_run`: can the arms reach a target from here?
"""

from hoi_assist_env.robot.ik.dry_run import DRY_RUN_MIN_ITERATIONS, DRY_RUN_STALL_WINDOW
from hoi_assist_env.robot.ik.limits import (
    HELD_CLEARANCE_M,
    HUMAN_PUSH_SPEED_MPS,
    ActiveRowsCollisionLimit,
    SeparatingLimit,
)
from hoi_assist_env.robot.ik.model import HUMAN_MARGIN_M
from hoi_assist_env.robot.ik.solver import IKResult, WholeBodyIK

__all__ = [
    "DRY_RUN_MIN_ITERATIONS",
    "DRY_RUN_STALL_WINDOW",
    "HELD_CLEARANCE_M",
    "HUMAN_MARGIN_M",
    "HUMAN_PUSH_SPEED_MPS",
    "ActiveRowsCollisionLimit",
    "IKResult",
    "SeparatingLimit",
    "WholeBodyIK",
]

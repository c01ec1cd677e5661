"""What one arm's grasp behaviours share (:class:`GraspAttempt`, passed in, not looked up) and
their base class (:class:`GraspStep`): the subtree itself is :mod:`hoi_assist_env.robot.behaviours.grasp`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from py_trees.common import Status

from hoi_assist_env.robot.behaviours.base import StageLeaf
from hoi_assist_env.robot.grasp import GraspPlan


@dataclass
class GraspAttempt:
    """What one arm's grasp behaviours share."""

    which: str  # "first" or "other"
    side: str = "r"
    other: str = "l"
    plan: GraspPlan | None = None
    anchor: np.ndarray | None = None
    #: lateral correction added to the hover and grasp targets (m)
    bias: np.ndarray = field(default_factory=lambda: np.zeros(3))
    retries: int = 0
    insert_track: list[float] = field(default_factory=list)
    #: (cause, detail) of a miss at the object, or None
    miss: tuple[str, str] | None = None
    retract_to: np.ndarray | None = None
    #: BackOut looked again and will retry (RetryAfterMiss restarts the attempt)
    retry_pending: bool = False

    def restart(self) -> None:
        self.plan, self.anchor, self.miss, self.retract_to = None, None, None, None
        self.bias, self.retries, self.insert_track, self.retry_pending = np.zeros(3), 0, [], False


class GraspStep(StageLeaf):
    """A grasp behaviour: the arm's shared :class:`GraspAttempt` and a late finish."""

    def __init__(self, name: str, ctx, attempt: GraspAttempt) -> None:
        super().__init__(name, ctx)
        self.attempt = attempt

    def keep_other_tucked(self) -> None:
        self.ctx.tuck([self.attempt.other])

    def hold_base(self) -> None:
        """After the pre-grasp: the other arm tucked, the base standing still while descending,
        closing and lifting, the target's own geoms left out of the arm's object limit."""
        ctx = self.ctx
        self.keep_other_tucked()
        if ctx.hold is None:
            ctx.hold = ctx.base_pose
            ctx.reset_motion()
            ctx.tuck([self.attempt.other])
        ctx.motion.ignore_objects = ctx.target_objects

    def correct_lateral(self, target: np.ndarray) -> float:
        """Integrate the TCP's lateral (across the approach axis) error to ``target`` into the
        attempt's ``bias`` (gain 0.1 per step, at most 15 mm); returns that error (m)."""
        a = self.attempt
        axis = a.plan.rotation[:, 2]
        e = target - self.ctx.tcp(a.side)[0]
        e_lat = e - (e @ axis) * axis
        a.bias = np.clip(a.bias + 0.1 * e_lat, -0.015, 0.015)
        return float(np.linalg.norm(e_lat))

    def miss(self, cause: str, detail: str) -> Status:
        """A miss with the fingers at the object: back the open hand up (BackOut), then retry or fail."""
        a = self.attempt
        a.miss = (cause, detail)
        a.insert_track = []
        a.retract_to = self.ctx.tcp(a.side)[0] + np.array([0.0, 0.0, 0.10])
        return self.finish(Status.FAILURE)

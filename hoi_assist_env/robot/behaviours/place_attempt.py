"""The state the placing behaviours share (:class:`PlaceAttempt`) and their common base (:class:`PlaceStep`).

See :mod:`hoi_assist_env.robot.behaviours.place` for the subtree they form.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from py_trees.common import Status

from hoi_assist_env.robot.behaviours.base import StageLeaf
from hoi_assist_env.robot.context import FetchContext
from hoi_assist_env.robot.delivery_spots import RankedSpots

#: Posture weight factors of the placing arm (see ``WholeBodyIK.solve``), tried in this order:
#: from the carrying pose the default weight can hold the wrist at its pitch limit (every spot a
#: "joint_limit"); a tenth of it frees the wrist but lets the forearm come down over a long
#: held object (a biscuit box pivoted out of the pinch), so it is only the fallback.
PLACE_POSTURE_SCALES = (1.0, 0.1)
#: Control steps the head and base settle before the look at the table.
SETTLE_STEPS = 10


@dataclass
class PlaceAttempt:
    """What the behaviours of one ``PlaceObject`` share.

    Positions are world metres: the chosen ``spot`` (3,) on the table and the TCP waypoints above
    it for the object's origin to stand there.
    """

    #: fail at once (arm still tucked) when no free spot passes the IK dry runs, so that the tree
    #: can try another delivery pose; otherwise the best-ranked spot is tried
    vetted_only: bool
    side: str = "r"
    shifted: bool = False
    shift_goal: np.ndarray | None = None
    looks_again: int = 0
    #: control steps LookAtTable waits before it looks
    settle_steps: int = SETTLE_STEPS
    #: LookAgain restarts FindSpot at the next step
    look_again: bool = False
    spots: RankedSpots | None = None
    posture_scale: float = PLACE_POSTURE_SCALES[0]
    #: base pose (x, y, yaw) the whole-body placing is anchored to
    anchor: np.ndarray | None = None
    clutter_top: float | None = None
    spot: np.ndarray | None = None
    over: np.ndarray | None = None
    above: np.ndarray | None = None
    down: np.ndarray | None = None
    release_at: np.ndarray | None = None
    #: LowerAgainAfterPause restarts the descent from above in this step
    lower_again: bool = False
    #: control steps spent driving back to the anchor after backing away from the human
    drive_back_steps: int = 0
    #: whether the tree was not ticked for more than 1.5 control steps before this step
    paused: bool = False
    tick_s: float | None = field(default=None, repr=False)

    @property
    def other(self) -> str:
        return "l" if self.side == "r" else "r"

    def restart(self) -> None:
        """A fresh attempt (``vetted_only`` kept)."""
        fresh = PlaceAttempt(self.vetted_only)
        self.__dict__.update(fresh.__dict__)

    def observe(self, now_s: float, control_dt: float) -> None:
        """Note the simulation time of this step (once per step: several behaviours tick in it)."""
        if now_s != self.tick_s:
            self.paused = self.tick_s is not None and now_s - self.tick_s > 1.5 * control_dt
            self.tick_s = now_s


class PlaceStep(StageLeaf):
    """A placing behaviour: the shared :class:`PlaceAttempt`, a late finish, the other arm tucked."""

    def __init__(self, name: str, ctx: FetchContext, attempt: PlaceAttempt) -> None:
        super().__init__(name, ctx)
        self.attempt = attempt

    def update(self) -> Status:
        a = self.attempt
        a.observe(float(self.ctx.world.data.time), self.ctx.world.control_dt)
        if self._finished is None and a.paused and (status := self.after_pause()) is not None:
            return status
        return super().update()

    def after_pause(self) -> Status | None:
        """Called when the tree resumes after a pause, before this step's work: a status to
        report instead of working, or None to go on (the default: nothing changes)."""
        return None

    def tuck_other(self) -> None:
        self.ctx.tuck([self.attempt.other])

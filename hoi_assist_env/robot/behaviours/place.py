"""Placing the held object on the table, as a subtree of small behaviours (the tree's ``PlaceObject``).

```
PlaceObject             Sequence
  StartPlacing          a fresh attempt (no motion)
  LookAgain             FindSpot again at the next step after a shift or a hand near the spots
    FindSpot            Sequence
      LookAtTable       the held arm tucked, settle 10 steps, then one look (a head-camera render)
      ShiftAlongTable   once per attempt: slide the base in front of the best spot, then look again
      ChooseSpot        IK dry runs of the carry over the table, the descent and the set-down
  OverTable             straight line out over the table at the waypoint (clears the clutter)
  LowerAgainAfterPause  a pause for the human during the descent starts it again from above
    Lower               Sequence: AboveSpot -> DownOnSpot
  Release               open the hand where the object stands
  LiftAway              the open hand straight up; delivered
```

Every control step passes through the behaviours in order: one that ends its stage in a step
that must not also start the next reports its end at the following step, doing no work then
(``PlaceStep.finish``), and the next starts in that step. The behaviours of one ``PlaceObject``
share one :class:`~hoi_assist_env.robot.behaviours.place_attempt.PlaceAttempt` (passed in, not
looked up). While the robot yields to the human the controller stops ticking the tree; a stage of
the arm's motion then starts afresh (``PlaceAttempt.paused``): the arm backed off up to 20 cm, and
resuming at the descent's 5 cm/s it ran out of its time and the placement failed.
"""

from __future__ import annotations

import numpy as np
import py_trees
from py_trees.common import Status

from hoi_assist_env.robot.behaviours.base import RestartWhenAsked
from hoi_assist_env.robot.behaviours.find_spot import ChooseSpot, LookAtTable, ShiftAlongTable
from hoi_assist_env.robot.behaviours.grasp import BASE_COST
from hoi_assist_env.robot.behaviours.place_attempt import PLACE_POSTURE_SCALES, PlaceAttempt, PlaceStep
from hoi_assist_env.robot.context import FetchContext
from hoi_assist_env.robot.path_follower import approach
from hoi_assist_env.world.objects import OBJECTS
from hoi_assist_env.world.yumi import BASE_VELOCITY_LIMITS, GRIPPER_OPEN_M

#: Distance (m) from the over-the-table waypoint at which an arm stalled there (straight line,
#: then direct, then the lower posture weight) goes on toward the spot.
OVER_STALL_OK_M = 0.04
#: Finger gap (m, per finger) beyond the grasped width before the hand leaves a placed object.
RELEASE_GAP_M = 0.0015


class StartPlacing(PlaceStep):
    """A fresh attempt; the hand is not letting go."""

    def update(self) -> Status:
        self.attempt.restart()
        self.ctx.letting_go = False
        return Status.SUCCESS


class ArmOverTable(PlaceStep):
    """A stage of the arm's motion over the table: whole-body (the base anchored), driving back
    first when it backed away from the human, starting afresh after a pause."""

    def initialise(self) -> None:
        super().initialise()
        self.errs: list[float] = []  # TCP distance to the stage's goal, per step

    def run(self) -> Status:
        self.tuck_other()
        if (status := self.drive_back()) is not None:
            return status
        ctx = self.ctx
        ctx.motion.posture_scale = self.attempt.posture_scale
        return self.stage(ctx.base_rot() @ ctx.carry_rot)

    def stage(self, rot: np.ndarray) -> Status:  # pragma: no cover - overridden
        raise NotImplementedError

    def drive_back(self) -> Status | None:
        """Whole-body placing: the base may shift (anchored) to extend the arm's reach. RUNNING
        while driving back to the anchor after the base backed away from a human reaching in
        (the hand holding where it is; the stage's time starts once the base is back)."""
        ctx, a = self.ctx, self.attempt
        if a.anchor is None:
            a.anchor = ctx.hold if ctx.hold is not None else ctx.base_pose
        ctx.hold = None
        ctx.motion.base_velocity = None
        ctx.motion.base_cost = BASE_COST
        ctx.motion.base_anchor = a.anchor
        if not ctx.guard.backed_away:
            return None
        if np.linalg.norm(ctx.base_pose[:2] - a.anchor[:2]) < 0.02 or a.drive_back_steps > 150:
            ctx.guard.returned()
            a.drive_back_steps = 0
            return None
        a.drive_back_steps += 1
        self.k = 0
        ctx.motion.base_velocity = approach(
            a.anchor, ctx.base_pose, ctx.base_cmd, BASE_VELOCITY_LIMITS * 0.3, ctx.world.control_dt
        )
        if a.side not in ctx.cart:
            # The yield's end cleared the straight-line setpoints: hold the hand where it is
            # (with no target the arm went home, flinging a mug).
            ctx.cart[a.side] = ctx.tcp(a.side)
        ctx.motion.arm_targets[a.side] = ctx.cart[a.side]
        self.errs = []
        return Status.RUNNING


class StraightOverTable(ArmOverTable):
    """Straight line to a waypoint: ``"over"`` the table (clear of its clutter) or ``"above"``
    the spot, with the fallbacks when the line stalls (the IK handed the end pose, as the dry run
    that vetted the spot did; then the lower posture weight)."""

    def __init__(self, name: str, ctx: FetchContext, attempt: PlaceAttempt, waypoint: str) -> None:
        super().__init__(name, ctx, attempt)
        if waypoint not in ("over", "above"):
            raise ValueError(f"waypoint must be 'over' or 'above', not {waypoint!r}")
        self.waypoint = waypoint

    def initialise(self) -> None:
        super().initialise()
        self.direct = False
        self.ticked = False
        if self.waypoint == "over":
            self.k = -1  # it starts in the control step the spot was chosen

    def after_pause(self) -> None:
        if self.ticked:  # afresh: the arm backed off meanwhile
            self.k, self.errs, self.direct = 0, [], False

    def run(self) -> Status:
        self.ticked = True
        return super().run()

    def stage(self, rot: np.ndarray) -> Status:
        ctx, a = self.ctx, self.attempt
        side, over = a.side, self.waypoint == "over"
        if (lost := self.lost_object("placing")) is not None:
            return lost
        goal = a.over if over else a.above
        # An object held off its centre (a mug by its handle) turns in the pinch when the
        # hand accelerates: move it slowly.
        slow = 0.4 if np.linalg.norm(ctx.grasp_offset[:2]) > 0.02 else 1.0
        err = ctx.move(side, goal, rot, speed=slow * (0.25 if over else 0.15), world_fixed=not self.direct)
        self.errs.append(err)
        stalled = len(self.errs) > 30 and self.errs[-31] - err < 0.005
        # The over point is only a waypoint in the air: stalled near it with every fallback
        # tried, the arm goes on toward the spot (it had stopped 21 mm from the 20 mm goal).
        exhausted = self.direct and a.posture_scale == PLACE_POSTURE_SCALES[-1]
        near_enough = over and stalled and exhausted and err < OVER_STALL_OK_M
        if stalled and not self.direct:
            self.direct, self.errs = True, []
            ctx.event("direct", f"{side} arm: {self.waypoint} pose: the straight line stalled, going direct")
        elif stalled and a.posture_scale != PLACE_POSTURE_SCALES[-1]:
            a.posture_scale, self.errs = PLACE_POSTURE_SCALES[-1], []
            ctx.motion.posture_scale = a.posture_scale
            ctx.event("direct", f"{side} arm: {self.waypoint} pose: still stalled, posture weight lowered")
        if err < (0.02 if over else 0.01) or near_enough:
            return self.finish(Status.SUCCESS)
        if self.k > 180:
            ctx.event(
                "failed",
                f"{side} arm: placing at ({a.spot[0]:.2f}, {a.spot[1]:.2f}), {self.waypoint} pose "
                f"not reached ({err * 1e3:.0f} mm off)",
            )
            return self.fail("unreachable")
        return Status.RUNNING


class DownOnSpot(ArmOverTable):
    """Lower the object onto the spot: until its bottom is 3 mm above the table (the grasp height
    is known), or it stands on the table (the TCP sinks less than 1 mm in 0.2 s: an object that
    sagged in the pinch touches down above the nominal height). After a pause the descent starts
    again from above (:class:`LowerAgainAfterPause`): the hand comes back from above."""

    def initialise(self) -> None:
        super().initialise()
        self.heights: list[float] = []  # TCP height per step, the last 6

    def after_pause(self) -> Status:
        self.attempt.lower_again = True
        return Status.FAILURE

    def stage(self, rot: np.ndarray) -> Status:
        ctx, a = self.ctx, self.attempt
        side = a.side
        err = ctx.move(side, a.down, rot, speed=0.05)
        z = float(ctx.tcp(side)[0][2])
        self.heights = [*self.heights[-5:], z]
        # (Only near the nominal height: after a yield the hand comes back from above.)
        resting = self.k > 15 and len(self.heights) == 6 and self.heights[0] - z < 0.001 and err < 0.02
        if self.k > 120 and err > 0.03:
            # Never let go away from the spot (a stuck arm let a can go 15 cm off, outside the
            # zone): keep it and fail, so that another delivery pose can be tried.
            ctx.event(
                "failed",
                f"{side} arm: placing at ({a.spot[0]:.2f}, {a.spot[1]:.2f}), down pose not reached "
                f"({err * 1e3:.0f} mm off)",
            )
            return self.fail("unreachable")
        if err < 0.003 or resting or self.k > 120:
            ctx.cart[side] = (ctx.tcp(side)[0], rot)
            a.release_at = ctx.tcp(side)[0]
            ctx.letting_go = True
            return self.finish(Status.SUCCESS)
        return Status.RUNNING


class LowerAgainAfterPause(py_trees.decorators.Decorator):
    """Start the descent again from above, in the same control step, when it was paused."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, attempt: PlaceAttempt) -> None:
        super().__init__(name=name, child=child)
        self.attempt = attempt

    def update(self) -> Status:
        if self.decorated.status == Status.FAILURE and self.attempt.lower_again:
            self.attempt.lower_again = False
            self.decorated.stop(Status.INVALID)
            self.decorated.tick_once()
        return self.decorated.status


class HandAtSpot(PlaceStep):
    """A stage with the object on the spot: the base held where it stands."""

    def run(self) -> Status:
        ctx = self.ctx
        self.tuck_other()
        if ctx.hold is None:
            ctx.hold = ctx.base_pose
            ctx.reset_motion()
            self.tuck_other()
        ctx.motion.posture_scale = self.attempt.posture_scale
        return self.stage(ctx.base_rot() @ ctx.carry_rot)

    def stage(self, rot: np.ndarray) -> Status:  # pragma: no cover - overridden
        raise NotImplementedError


class Release(HandAtSpot):
    """Open the hand where the object stands; on once the fingers have left it (from a closed
    holding setpoint a 45 mm grip took ~0.9 s to open, and a fixed 25 steps lifted or dragged
    cans and boxes still in the pinch; see ``FetchContext.squeeze``)."""

    def stage(self, rot: np.ndarray) -> Status:
        ctx, a = self.ctx, self.attempt
        ctx.move(a.side, a.release_at, rot, speed=0.05)
        ctx.motion.gripper[a.side] = GRIPPER_OPEN_M
        ctx.motion.ignore_objects = ctx.target_objects
        width = OBJECTS[ctx.target].grasp_width_m or 0.0
        opened = ctx.opening(a.side) > 0.5 * width + RELEASE_GAP_M
        if (self.k > 25 and opened) or self.k > 60:
            ctx.held = None
            ctx.letting_go = False
            return self.finish(Status.SUCCESS)
        return Status.RUNNING


class LiftAway(HandAtSpot):
    """The open hand straight up out of the grasp (open fingers around a mug's handle dragged it
    along when they backed away diagonally); delivered."""

    def stage(self, rot: np.ndarray) -> Status:
        ctx, a = self.ctx, self.attempt
        ctx.motion.ignore_objects = ctx.target_objects
        up = a.release_at + np.array([0.0, 0.0, 0.12])
        err = ctx.move(a.side, up, rot, speed=0.15)
        if err < 0.02 or self.k > 45:
            ctx.event("delivered", f"at ({a.spot[0]:.2f}, {a.spot[1]:.2f})", a.spot[:2])
            return Status.SUCCESS
        return Status.RUNNING


def place_object(name: str, ctx: FetchContext, vetted_only: bool = False) -> py_trees.behaviour.Behaviour:
    """The subtree placing the held object (the module's drawing); ``vetted_only``: see
    :attr:`PlaceAttempt.vetted_only`."""
    a = PlaceAttempt(vetted_only)
    find = py_trees.composites.Sequence(
        "FindSpot",
        memory=True,
        children=[
            LookAtTable("LookAtTable", ctx, a),
            ShiftAlongTable("ShiftAlongTable", ctx, a),
            ChooseSpot("ChooseSpot", ctx, a),
        ],
    )
    lower = py_trees.composites.Sequence(
        "Lower",
        memory=True,
        children=[StraightOverTable("AboveSpot", ctx, a, "above"), DownOnSpot("DownOnSpot", ctx, a)],
    )
    return py_trees.composites.Sequence(
        name,
        memory=True,
        children=[
            StartPlacing("StartPlacing", ctx, a),
            RestartWhenAsked("LookAgain", find, a, "look_again"),
            StraightOverTable("OverTable", ctx, a, "over"),
            LowerAgainAfterPause("LowerAgainAfterPause", lower, a),
            Release("Release", ctx, a),
            LiftAway("LiftAway", ctx, a),
        ],
    )

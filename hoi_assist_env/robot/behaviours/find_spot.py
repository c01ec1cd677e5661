"""Finding where to set the held object down: the look at the table, the base's shift along its
edge, and the spot the IK dry runs reach (the ``FindSpot`` part of
:mod:`hoi_assist_env.robot.behaviours.place`)."""

from __future__ import annotations

import numpy as np
from py_trees.common import Status

from hoi_assist_env.robot.behaviours.grasp import BASE_COST
from hoi_assist_env.robot.behaviours.place_attempt import (
    PLACE_POSTURE_SCALES,
    SETTLE_STEPS,
    PlaceAttempt,
    PlaceStep,
)
from hoi_assist_env.robot.context import FetchContext
from hoi_assist_env.robot.delivery_spots import RankedSpots
from hoi_assist_env.robot.path_follower import approach
from hoi_assist_env.world.geometry import rot_z
from hoi_assist_env.world.yumi import BASE_VELOCITY_LIMITS

#: Sideways base shifts at the table before placing (m): below the first the arm reaches
#: sideways, the second caps one shift; the base origin stays this far from the human's torso.
SHIFT_MIN_M = 0.06
SHIFT_MAX_M = 0.30
SHIFT_HUMAN_M = 1.1
#: When no spot passes the dry runs and a human hand is within :data:`HAND_NEAR_SPOTS_M`
#: (horizontally) of the best-ranked free spots, the robot looks again after
#: :data:`LOOK_AGAIN_S`, up to :data:`LOOK_AGAIN_TRIES` times, before it gives up on this
#: delivery pose: a waiting human looks around, and the hand on the robot's side swings
#: 10-15 cm toward the zone's side rows and back every 2-3 s.
HAND_NEAR_SPOTS_M = 0.35
LOOK_AGAIN_S = 1.0
LOOK_AGAIN_TRIES = 6


def hand_near(spots: RankedSpots, hands: np.ndarray, first: int = 10) -> bool:
    """Whether a hand of ``hands`` ((2, 3) world m) is within :data:`HAND_NEAR_SPOTS_M`
    (horizontally) of one of the ``first`` best-ranked ``spots``."""
    if not len(spots):
        return False
    gaps = np.linalg.norm(spots.xy[:first, None, :] - hands[None, :, :2], axis=-1)
    return bool(gaps.min() < HAND_NEAR_SPOTS_M)


class LookAtTable(PlaceStep):
    """The held arm tucked, the base and head settled, one look at the table: the free spots."""

    def run(self) -> Status:
        ctx, a = self.ctx, self.attempt
        a.side = ctx.held
        self.tuck_other()
        ctx.tuck([a.side])
        if self.k < a.settle_steps:
            return Status.RUNNING
        a.settle_steps = SETTLE_STEPS
        a.spots = ctx.free_spots(a.side, ctx.base_rot() @ ctx.grasp_offset)
        return Status.SUCCESS


class ShiftAlongTable(PlaceStep):
    """Once per attempt: slide the base along the table edge in front of the best spot (arms
    tucked, slowly: the human is near), then look again (the subtree's ``LookAgain``).

    The arm reaches far ahead poorly but the base can slide: the target spot minimises forward
    distance + 0.25 x sideways distance from the arm's working point; the base moves by its
    sideways offset (at most :data:`SHIFT_MAX_M`) when that exceeds :data:`SHIFT_MIN_M`, keeping
    :data:`SHIFT_HUMAN_M` between its origin and the torso.
    """

    def run(self) -> Status:
        ctx, a = self.ctx, self.attempt
        if self.k == 1:  # decided in the step of the look; the drive starts at the next
            if a.shifted:
                return Status.SUCCESS
            a.shifted = True
            a.shift_goal = self.goal(a.spots)
            if a.shift_goal is None:
                return Status.SUCCESS
            ctx.event(
                "shift",
                f"base {np.linalg.norm(a.shift_goal[:2] - ctx.base_pose[:2]) * 100:.0f} cm along the table",
            )
            return Status.RUNNING
        self.tuck_other()
        ctx.tuck([a.side])
        ctx.hold = None
        pose = ctx.base_pose
        ctx.motion.base_velocity = approach(
            a.shift_goal, pose, ctx.base_cmd, BASE_VELOCITY_LIMITS * 0.3, ctx.world.control_dt
        )
        there = np.linalg.norm(a.shift_goal[:2] - pose[:2]) < 0.01 and np.linalg.norm(ctx.base_vel) < 0.02
        if there or self.k - 1 > 150:
            ctx.hold = ctx.base_pose
            a.look_again = True
            return Status.FAILURE
        return Status.RUNNING

    def goal(self, spots: RankedSpots) -> np.ndarray | None:
        """The base pose (x, y, yaw) moved sideways in front of the best of ``spots``, or None
        (no need, or no room beside the human)."""
        ctx = self.ctx
        if not len(spots):
            return None
        best = int(np.argmin(spots.forward + 0.25 * np.abs(spots.lateral)))
        lateral = float(np.clip(spots.lateral[best], -SHIFT_MAX_M, SHIFT_MAX_M))
        if abs(lateral) < SHIFT_MIN_M:
            return None
        pose = ctx.base_pose
        goal = pose.copy()
        goal[:2] += lateral * np.array([-np.sin(pose[2]), np.cos(pose[2])])
        if np.linalg.norm(goal[:2] - ctx.human_position()[:2]) < SHIFT_HUMAN_M:
            return None
        return goal


def over_point(
    attempt: PlaceAttempt, ctx: FetchContext, start: np.ndarray, spot: np.ndarray, offset: np.ndarray
) -> np.ndarray:
    """The TCP waypoint (3,) out over the table on the way from ``start`` to ``spot``.

    60% of the way across, high enough for the held object's bottom to pass 4 cm over the
    tallest object seen on the table (and at least 5 cm above the spot), never higher than
    the carrying height: the arm reaches less far the higher the TCP (a fixed carrying
    height left far spots out of reach). The clutter's top is seen once per attempt.
    """
    if attempt.clutter_top is None:
        attempt.clutter_top = ctx.perception.table_clutter_top(exclude=ctx.target)
    z = max(float(spot[2] + offset[2]) + 0.05, attempt.clutter_top + 0.04 + float(offset[2]))
    return np.array([*(start[:2] + 0.6 * (spot[:2] - start[:2])), min(z, float(start[2]))])


class ChooseSpot(PlaceStep):
    """The best free spot whose carry over the table, descent and set-down the IK dry runs reach
    (each tried turned about the vertical when the wrist would hit a joint limit), then the
    waypoints to it. Found none: another look if a hand is next to the spots, else FAILURE."""

    def run(self) -> Status:
        ctx, a = self.ctx, self.attempt
        side = a.side
        start = ctx.tcp(side)[0]
        # The object's turn about the vertical on the table is free: when the wrist would run
        # into a joint limit, an object held at its centre is set down turned. One held off its
        # centre (a mug by its handle, the rack by an end post) is not turned: it swings in the
        # pinch when the hand turns. Nor is one held from the side (a round object taken from a
        # shelf): turned, the hand would have to reach around it.
        off_centre = np.linalg.norm(ctx.grasp_offset[:2]) > 0.02
        side_grasp = ctx.plan is not None and ctx.plan.kind == "side"
        turns = (0.0,) if off_centre or side_grasp else (0.0, np.pi, np.pi / 2, -np.pi / 2)
        chosen: dict[tuple[float, float], float] = {}

        def reachable(p: np.ndarray) -> bool:
            turn = self.reachable_turn(start, p, turns)
            if turn is not None:
                chosen[(round(p[0], 4), round(p[1], 4))] = turn
            return turn is not None

        for scale in PLACE_POSTURE_SCALES:  # the dry runs read a.posture_scale
            a.posture_scale = scale
            spot = ctx.spots.best(a.spots, reachable, tries=10)
            if chosen or spot is None:
                break
        if spot is None:
            ctx.event("failed", f"{side} arm: no free spot seen in the reach zone")
            return self.fail("unreachable")
        if a.vetted_only and not chosen:
            if a.looks_again < LOOK_AGAIN_TRIES and hand_near(a.spots, ctx.human_hands()):
                a.looks_again += 1
                ctx.event("look_again", f"{side} arm: a hand is next to the free spots; looking again")
                a.settle_steps = round(LOOK_AGAIN_S / ctx.world.control_dt)
                a.look_again = True
                return Status.FAILURE
            ctx.event("failed", f"{side} arm: no free spot in the reach zone is within reach from here")
            return self.fail("unreachable")
        turn = chosen.get((round(spot[0], 4), round(spot[1], 4)), 0.0)
        if turn != 0.0:
            spin = rot_z(turn)
            ctx.carry_rot = spin @ ctx.carry_rot
            ctx.grasp_offset = spin @ ctx.grasp_offset
            ctx.event("turned", f"placing turned by {np.degrees(turn):.0f} deg (wrist joint limit)")
        # First out over the table at the carrying height (a held object clears a laptop's
        # lid), then down toward the spot.
        offset = ctx.base_rot() @ ctx.grasp_offset  # the TCP above the spot for the object's origin
        a.spot = spot
        a.above = spot + offset + np.array([0.0, 0.0, 0.05])
        a.down = spot + offset + np.array([0.0, 0.0, 0.003])
        a.over = over_point(a, ctx, ctx.tcp(side)[0], spot, offset)
        return Status.SUCCESS

    def reachable_turn(self, start: np.ndarray, p: np.ndarray, turns: tuple[float, ...]) -> float | None:
        """The first of ``turns`` (rad about the vertical) at which the IK reaches the over point,
        the point 5 cm above ``p`` and the set-down 3 mm above it; None when none does (or one
        fails for another cause than a joint limit: out of reach whatever the turn)."""
        ctx, a = self.ctx, self.attempt
        anchor = ctx.hold if ctx.hold is not None else ctx.base_pose
        kw = {
            "ignore_objects": ctx.target_objects,
            "base_cost": BASE_COST,
            "base_anchor": anchor,
            "posture_scale": a.posture_scale,
        }
        for turn in turns:
            spin = rot_z(turn)
            offset = ctx.base_rot() @ spin @ ctx.grasp_offset
            goal_rot = ctx.base_rot() @ spin @ ctx.carry_rot
            cause = "reached"
            for goal, tol in (
                (over_point(a, ctx, start, p, offset), 0.02),
                (p + offset + [0.0, 0.0, 0.05], 0.01),
                (p + offset + [0.0, 0.0, 0.003], 0.006),
            ):
                ctx.ik.sync(ctx.arm_setpoints())
                ok, cause = ctx.ik.reachable({a.side: (goal, goal_rot)}, tolerance_m=tol, **kw)
                if not ok:
                    break
            if cause == "reached":
                return turn
            if cause != "joint_limit":
                return None
        return None

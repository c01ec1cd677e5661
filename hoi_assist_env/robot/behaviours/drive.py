"""The fetch tree's behaviours that drive: to the target's parking pose (and the other arm's
condition for it), to the human, and the retreat after a delivery (the looking ones are
:mod:`hoi_assist_env.robot.behaviours.look`).

Each ``update`` does one control step of its motion (written into the shared
:class:`~hoi_assist_env.robot.context.FetchContext`) and decides its status; a failure sets
``ctx.cause`` first.
"""

from __future__ import annotations

import numpy as np
from py_trees.common import Status

from hoi_assist_env.robot.behaviours.base import Leaf
from hoi_assist_env.robot.context import FetchContext
from hoi_assist_env.robot.grasp import delivery_pose, park_pose, surface_of
from hoi_assist_env.robot.navigation import plan
from hoi_assist_env.robot.path_follower import PathFollower

#: Where the base parks when idle and after delivery: the default start, clear of the human.
PARK_SPOT = np.array([1.8, -1.4, 2.3])
#: A parking pose stopped this far (m) short by other objects makes the other arm go first
#: when its pose is stopped less (:meth:`DriveToTarget._park`).
NEIGHBOUR_SHORT_M = 0.03
#: The other-arm recovery drives to that arm's parking pose unless it lies this near the first
#: arm's (m; :class:`OtherArmParksHere`).
REPARK_SKIP_M = 0.05
#: Posture weight factor while the arms return from the table after a delivery.
RETREAT_POSTURE_SCALE = 0.1


class RouteDrive:
    """A drive to ``goal`` (x, y, yaw; world m, rad) along a route planned on the occupancy grid
    from where the base stands now: one control step of it per :meth:`step` (the base command
    written into the context's motion). Every drive of the robot is one of these.

    Args:
        ctx: the fetch context (base pose, grid, straight-leg checks, speed near the human).
        goal: the goal pose.
        tolerance_m, tolerance_rad: arrival tolerances of the follower.
        side_step: on the last leg, step sideways first when furniture beside it is too near
            (:meth:`~hoi_assist_env.robot.legs.StraightLegs.side_step`).
    """

    def __init__(
        self,
        ctx: FetchContext,
        goal: np.ndarray,
        tolerance_m: float = 0.01,
        tolerance_rad: float = 0.01,
        side_step: bool = False,
    ) -> None:
        self.ctx = ctx
        route = plan(ctx.grid, ctx.base_pose, goal, leg_clear=ctx.legs.clear)
        self.follower = (
            None
            if route is None
            else PathFollower(
                route[0], goal[2], tolerance_m=tolerance_m, tolerance_rad=tolerance_rad, grid=ctx.grid
            )
        )
        self.leg_checked = not side_step

    @property
    def planned(self) -> bool:
        """Whether the planner found a route."""
        return self.follower is not None

    @property
    def goal(self) -> np.ndarray:
        return self.follower.goal

    def step(self) -> bool:
        """Command one control step; whether the base has arrived (within the tolerances, at rest)."""
        ctx = self.ctx
        pose, vel = ctx.base_pose, ctx.base_vel
        if not self.leg_checked and self.follower.on_last_leg(pose, vel):
            self.leg_checked = True
            self.follower = ctx.legs.side_step(self.follower, pose, ctx.event) or self.follower
        ctx.motion.base_velocity = self.follower.command(
            pose, ctx.base_cmd, ctx.world.control_dt, ctx.speed_scale()
        )
        return self.follower.arrived(pose, vel)


class SetPhase(Leaf):
    def __init__(self, name: str, ctx: FetchContext, phase: str) -> None:
        super().__init__(name, ctx)
        self.phase = phase

    def run(self) -> Status:
        self.ctx.phase = self.phase
        return Status.SUCCESS


def other_arm(side: str) -> str:
    return "l" if side == "r" else "r"


def arm_park_pose(ctx: FetchContext, surface: str, side: str) -> np.ndarray:
    """The parking pose (x, y, yaw; world m, rad) for grasping the target on ``surface`` with
    arm ``side``, clear of the other objects seen near it (``grasp.park_pose``)."""
    target = ctx.pose.position[:2]
    seen = ctx.perception.object_points(ctx.target_objects, target)
    return park_pose(ctx.world, surface, target, side, obstacles=seen if len(seen) else None)


class OtherArmParksHere(Leaf):
    """Condition of the other-arm recovery: SUCCESS when both arms park alike for the target
    (within :data:`REPARK_SKIP_M`; on the table, where the base stands between the legs and the
    arm reaches sideways), so the other arm grasps from where the base stands; FAILURE (no
    cause) when it must drive to its own pose first (:class:`DriveToTarget` ``arm="other"``).

    Why: the first arm's pose for an object at an end of the low shelf keeps the chassis off
    the shelf's side panel, 0.4 m sideways of where the other arm would work; the other arm
    reaching from there failed ("pre-grasp not reached", 0.5 m off), and the policy retried the
    fetch to the episode's end.
    """

    def run(self) -> Status:
        ctx = self.ctx
        surface = surface_of(ctx.world, ctx.pose.position, lowest_z=ctx.pose.lowest_z)
        if surface is None:
            return Status.SUCCESS  # nothing to park for: the grasp plan reports it
        other = arm_park_pose(ctx, surface, other_arm(ctx.first_arm))
        first = arm_park_pose(ctx, surface, ctx.first_arm)
        return Status.SUCCESS if np.linalg.norm(other[:2] - first[:2]) < REPARK_SKIP_M else Status.FAILURE


class DriveToTarget(Leaf):
    """Plan to the parking pose for an arm and drive there (arms tucked).

    ``arm="first"``: the fetch's first arm (or the other one, when a neighbour blocks the first
    arm's pose, :meth:`_park`); an object already in front of an arm needs no drive.
    ``arm="other"`` (the other-arm recovery, after :class:`OtherArmParksHere` failed): the pose
    of the arm the first did not fetch with (:func:`arm_park_pose`).
    """

    def __init__(self, name: str, ctx: FetchContext, arm: str = "first") -> None:
        super().__init__(name, ctx)
        if arm not in ("first", "other"):
            raise ValueError(f"arm must be 'first' or 'other', got {arm!r}")
        self.arm = arm

    def initialise(self) -> None:
        super().initialise()
        self.drive: RouteDrive | None = None
        self.stalled = 0

    def run(self) -> Status:
        ctx = self.ctx
        ctx.tuck()
        if self.drive is None:
            surface = surface_of(ctx.world, ctx.pose.position, lowest_z=ctx.pose.lowest_z)
            if surface is None:
                ctx.event("failed", "the object stands on no known surface (tipped over or fallen)")
                return self.fail("fallen")
            if self.arm == "other":
                goal = arm_park_pose(ctx, surface, other_arm(ctx.first_arm))
                ctx.event(
                    "parked",
                    f"other arm: {np.linalg.norm(goal[:2] - ctx.base_pose[:2]) * 100:.0f} cm to its parking pose",
                )
            elif ctx.within_reach(ctx.pose.position):
                ctx.hold = ctx.base_pose
                return Status.SUCCESS  # already standing at it
            else:
                goal = self._park(surface)
            self.drive = RouteDrive(ctx, goal, tolerance_m=0.01, side_step=True)
            if not self.drive.planned:
                ctx.event("failed", "no path to the parking pose")
                return self.fail("unreachable")
            ctx.hold = None
        if self.drive.step():
            ctx.hold = self.drive.goal
            return Status.SUCCESS
        # Blocked short of the parking pose (the base pressing on furniture or on an object the
        # tucked arm touches): stalled for 1.5 s within 6 cm of it, grasp from where it stands
        # (reaching is whole-body); stalled farther away, give up.
        pose = ctx.base_pose
        if np.linalg.norm(ctx.base_vel) < 0.01 and self.k > 30:
            self.stalled += 1
        else:
            self.stalled = 0
        if self.stalled > 45:
            short = float(np.linalg.norm(self.drive.goal[:2] - pose[:2]))
            if short < 0.06:
                ctx.event("parked", f"blocked {short * 100:.0f} cm short of the parking pose")
                ctx.hold = pose
                return Status.SUCCESS
            ctx.event("failed", f"base blocked {short * 100:.0f} cm short of the parking pose")
            return self.fail("unreachable")
        return Status.RUNNING

    def _park(self, surface: str) -> np.ndarray:
        """The parking pose, clear of other objects seen near the target (``grasp.park_pose``).

        When they stop the first arm's pose more than :data:`NEIGHBOUR_SHORT_M` short of where
        it would park without them and the other arm's pose less so, the other arm goes first
        for this fetch (a mug beside the target in the way of one tucked elbow only) -- unless
        the first arm's part of the reach zone has more room (``zone_room``): the holding arm
        delivers from its own side of the table, and a crowded side was a dead end.
        """
        ctx = self.ctx
        target = ctx.pose.position[:2]
        seen = ctx.perception.object_points(ctx.target_objects, target)
        if not len(seen):
            return park_pose(ctx.world, surface, target, ctx.first_arm)
        other = "l" if ctx.first_arm == "r" else "r"
        short = {}
        poses = {}
        for side in (ctx.first_arm, other):
            free = park_pose(ctx.world, surface, target, side)
            poses[side] = park_pose(ctx.world, surface, target, side, obstacles=seen)
            short[side] = float(np.linalg.norm(free[:2] - poses[side][:2]))
        room = ctx.spots.zone_room
        roomier = room(ctx.first_arm, ctx.target) > room(other, ctx.target)
        if short[ctx.first_arm] > NEIGHBOUR_SHORT_M and short[other] < short[ctx.first_arm] and not roomier:
            ctx.event(
                "parked",
                f"{other} arm first: another object keeps the {ctx.first_arm} arm's parking pose "
                f"{short[ctx.first_arm] * 100:.0f} cm short ({short[other] * 100:.0f} cm for the {other} arm)",
            )
            ctx.first_arm = other
        return poses[ctx.first_arm]


class DriveToHuman(Leaf):
    """Plan and drive to a delivery pose at the table, carrying the object high.

    ``where``: ``"side"`` (the table's side, :func:`~hoi_assist_env.robot.grasp.delivery_pose`)
    or ``"end"`` (the table's far end, facing the human: the fallback when no free spot was in
    reach from the side).
    """

    def __init__(self, name: str, ctx: FetchContext, where: str = "side") -> None:
        super().__init__(name, ctx)
        self.where = where

    def initialise(self) -> None:
        super().initialise()
        self.drive: RouteDrive | None = None
        if self.where == "end" and not self.ctx.lost:  # no recovery for an object already lost
            self.ctx.recoveries["other_pose"] += 1
            self.ctx.event("recovery", "other_pose")

    def run(self) -> Status:
        ctx = self.ctx
        ctx.tuck()
        if (lost := self.lost_object("carrying")) is not None:
            return lost
        if self.drive is None:
            if self.where == "side":
                goal = delivery_pose(ctx.world, ctx.held)
            else:
                goal = park_pose(ctx.world, "table", ctx.world.reach_zone.centre[:2], ctx.held)
            self.drive = RouteDrive(ctx, goal, tolerance_m=0.01, side_step=True)
            if not self.drive.planned:
                return self.fail("unreachable")
            ctx.hold = None
        arrived = self.drive.step()
        if ctx.human is None and self.k % 10 == 0:
            ctx.human = ctx.perception.locate_human()  # looking while driving
        if arrived:
            ctx.hold = self.drive.goal
            return Status.SUCCESS
        return Status.RUNNING


class Retreat(Leaf):
    """Arms home, then drive to the parking spot out of the human's way."""

    def initialise(self) -> None:
        super().initialise()
        self.drive: RouteDrive | None = None
        self.tucked = False

    def run(self) -> Status:
        ctx = self.ctx
        if not self.tucked:
            # Arms back along straight lines while the base stands, hands not yet turning
            # (handed the end pose, the IK swung the open hand down through the object just
            # placed; a hand turning by pi next to a mug caught it).
            err = ctx.tuck(world_fixed=True, speed=0.5, keep_rotation=True)
            ctx.motion.posture_scale = RETREAT_POSTURE_SCALE
            self.tucked = err < 0.03 or self.k > 60
            return Status.RUNNING
        ctx.cart.clear()
        ctx.tuck()
        if self.drive is None:
            ctx.hold = None
            self.drive = RouteDrive(ctx, PARK_SPOT, tolerance_m=0.05, tolerance_rad=0.05)
            if not self.drive.planned:
                return Status.SUCCESS
        if self.drive.step() or np.linalg.norm(ctx.base_pose[:2] - PARK_SPOT[:2]) < 0.05:
            return Status.SUCCESS
        # Delivery counts as done once the robot is clear of the table (1.2 m from the human).
        if ctx.human_distance() > 1.6 and self.k > 40:
            return Status.SUCCESS
        return Status.RUNNING

"""The fetch tree's behaviours that look: the target with the head camera (once, or turning on
the spot: the spin search) and the human.

Each ``update`` does one control step of its motion (written into the shared
:class:`~hoi_assist_env.robot.context.FetchContext`) and decides its status; a failure sets
``ctx.cause`` first.
"""

from __future__ import annotations

import numpy as np
from py_trees.common import Status

from hoi_assist_env.robot.behaviours.base import Leaf
from hoi_assist_env.robot.context import FetchContext
from hoi_assist_env.robot.navigation import ROBOT_RADIUS_M
from hoi_assist_env.robot.path_follower import PathFollower, wrap


class Localise(Leaf):
    """Look with the head camera (one image); SUCCESS with ``ctx.pose`` when the target is seen."""

    def __init__(self, name: str, ctx: FetchContext, fine: bool = False) -> None:
        super().__init__(name, ctx)
        self.fine = fine

    def run(self) -> Status:
        ctx = self.ctx
        ctx.tuck()
        if self.fine and self.k < 10:  # let the base and camera settle first
            return Status.RUNNING
        pose = ctx.perception.locate(ctx.target, fine=self.fine)
        if pose is None:
            return self.fail("not_found")
        ctx.pose = pose
        return Status.SUCCESS


class SpinSearch(Leaf):
    """Recovery: turn on the spot (after moving clear of furniture), looking every 5 steps."""

    RATE = 1.2  # rad/s

    def initialise(self) -> None:
        super().initialise()
        self.turned = 0.0
        self.last_yaw = None
        self.clear_goal = None
        self.counted = False

    def run(self) -> Status:
        ctx = self.ctx
        if not self.counted:
            ctx.recoveries["spin_search"] += 1
            ctx.event("recovery", "spin_search")
            self.counted = True
        ctx.hold = None
        ctx.tuck()
        pose = ctx.base_pose
        grid = ctx.grid
        radius = ROBOT_RADIUS_M + 0.02
        if self.clear_goal is None and not grid.free(pose[:2], radius):
            spot = grid.nearest_free(pose[:2], radius)
            self.clear_goal = spot if spot is not None else pose[:2]
        if self.clear_goal is not None and np.linalg.norm(self.clear_goal - pose[:2]) > 0.03:
            follower = PathFollower([self.clear_goal], pose[2])
            ctx.motion.base_velocity = follower.command(pose, ctx.base_cmd, ctx.world.control_dt, 0.5)
            return Status.RUNNING
        if self.last_yaw is not None:
            self.turned += abs(wrap(pose[2] - self.last_yaw))
        self.last_yaw = pose[2]
        ctx.motion.base_velocity = np.clip(
            np.array([0.0, 0.0, self.RATE]),
            ctx.base_cmd - [0.05, 0.05, 0.8],
            ctx.base_cmd + [0.05, 0.05, 0.8],
        )
        ctx.motion.base_velocity[:2] = 0.0
        if self.k % 5 == 0:
            found = ctx.perception.locate(ctx.target)
            if found is not None:
                ctx.pose = found
                return Status.SUCCESS
        if self.turned > 2 * np.pi + 0.3:
            return self.fail("not_found")
        return Status.RUNNING


class LocateHuman(Leaf):
    """Find the human with the head camera.

    ``glance=True`` (before driving): one look; the leaf succeeds whether or not the human is
    in view, and :class:`DriveToHuman` keeps looking while it drives toward the table (turning
    on the spot first to look cost ~4 s of every delivery). Otherwise (at the table): succeed at
    once if the human has been seen, else turn toward the table and spin until they are.
    """

    def __init__(self, name: str, ctx: FetchContext, glance: bool = False) -> None:
        super().__init__(name, ctx)
        self.glance = glance

    def initialise(self) -> None:
        super().initialise()
        self.turned = 0.0
        self.last = None

    def run(self) -> Status:
        ctx = self.ctx
        ctx.tuck()
        if (lost := self.lost_object("carrying")) is not None:
            return lost
        if ctx.perception.mode == "oracle" or self.glance:
            ctx.human = ctx.perception.locate_human()
            return Status.SUCCESS
        if ctx.human is not None:
            return Status.SUCCESS
        ctx.hold = None
        pose = ctx.base_pose
        table = ctx.world.reach_zone.centre
        want = float(np.arctan2(table[1] - pose[1], table[0] - pose[0]))
        err = wrap(want - pose[2])
        if abs(err) > 0.15 and self.turned < 2 * np.pi:
            if not ctx.grid.free(pose[:2], ROBOT_RADIUS_M):
                spot = ctx.grid.nearest_free(pose[:2], ROBOT_RADIUS_M + 0.02)
                follower = PathFollower([spot], pose[2])
                ctx.motion.base_velocity = follower.command(pose, ctx.base_cmd, ctx.world.control_dt, 0.5)
                return Status.RUNNING
            rate = float(np.clip(2.0 * err, -1.5, 1.5))
            ctx.motion.base_velocity = np.clip(
                np.array([0.0, 0.0, rate]), ctx.base_cmd - 0.8, ctx.base_cmd + 0.8
            )
            ctx.motion.base_velocity[:2] = 0.0
            if self.last is not None:
                self.turned += abs(wrap(pose[2] - self.last))
            self.last = pose[2]
            return Status.RUNNING
        if self.k % 5 == 0:
            found = ctx.perception.locate_human()
            if found is not None:
                ctx.human = found
                return Status.SUCCESS
        ctx.motion.base_velocity = np.array([0.0, 0.0, 1.0])
        self.turned += 1.0 * ctx.world.control_dt
        if self.turned > 4 * np.pi:
            return self.fail("not_found")
        return Status.RUNNING

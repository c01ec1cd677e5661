"""The fetch-and-deliver behaviour tree (py_trees), after the second paper's Fig. 4.

```
FetchAndDeliver            Sequence
  GetObject                Sequence
    ApproachTarget         Sequence
      FindTarget           Selector: Localise | SpinSearch (recovery "spin_search")
      DriveToTarget        plan on the occupancy grid, drive to the parking pose
      LocaliseFine         Selector: Localise (fine) | SpinSearch
    GraspObject            Selector: Grasp(first arm) | Grasp(other arm) (recovery "other_arm")
  DeliverObject            Sequence
    LocateHuman            turn toward the table / spin until the human is seen
    DriveToHuman           plan and drive to the delivery pose at the table
    PlaceObject            free spot in the reach zone, place upright, release, lift away
    Retreat                arms home, drive to the parking spot out of the human's way
```

The root is wrapped in :class:`Regrasp`: when the object slips or drops and can still be seen
where the robot can reach it, the whole fetch restarts once (recovery ``"regrasp"``).

Every tick is one control step. Leaves do not touch the actuators: they write a
:class:`Motion` (TCP targets, base velocity, gripper openings) into the shared
:class:`FetchContext`, which the controller turns into the ``ctrl`` vector through the
whole-body IK. A leaf that fails sets ``ctx.cause`` (``not_found``, ``unreachable``,
``slipped``, ``dropped``) before returning FAILURE.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mink
import numpy as np
import py_trees
from py_trees.common import Status

from hoi_assist_env.robot.grasp import (
    GraspPlan,
    grasp_plan,
    object_height,
    park_pose,
    surface_of,
)
from hoi_assist_env.robot.navigation import ROBOT_RADIUS_M, PathFollower, approach, plan, wrap
from hoi_assist_env.world.objects import OBJECTS
from hoi_assist_env.world.yumi import BASE_VELOCITY_LIMITS, GRIPPER_OPEN_M, SIDES

#: Where the base parks when idle and after delivery: the default start, clear of the human.
PARK_SPOT = np.array([1.8, -1.4, 2.3])
#: TCP in the base frame when driving (m): just ahead of the chassis front, above furniture tops.
TUCK_TCP = {"r": np.array([0.40, -0.22, 1.05]), "l": np.array([0.40, 0.22, 1.05])}
#: Posture weight of the base (relative to the arms) while reaching: it moves where that helps.
BASE_COST = 10.0
#: Height (m) of a carried object's bottom above the table top: clears a laptop's open lid.
CARRY_CLEARANCE_M = 0.30


@dataclass
class Motion:
    """What the tree asks of the robot for one control step.

    Attributes:
        arm_targets: per side, the TCP target (position (3,), rotation (3, 3)) in the world;
            arms without one return to their home pose.
        base_velocity: (3,) world-frame base command, or None to let the IK move the base
            (whole-body reaching) with posture weight ``base_cost``.
        gripper: per side, finger opening target (m).
        ignore_objects: objects the grippers may touch this step.
    """

    arm_targets: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    base_velocity: np.ndarray | None = field(default_factory=lambda: np.zeros(3))
    base_cost: float = 100.0
    base_anchor: np.ndarray | None = None
    gripper: dict[str, float] = field(default_factory=dict)
    ignore_objects: tuple[str, ...] = ()


def _rot_about_z(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


#: TCP pointing down, fingers closing along the base's y axis (rotation in the base frame).
_DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


class FetchContext:
    """State shared by the tree's leaves (one fetch at a time). See :mod:`hoi_assist_env.robot.controller`."""

    def __init__(self, controller) -> None:
        self.c = controller
        self.world = controller.world
        self.motion = Motion()
        self.target: str | None = None
        self.pose = None  # ObjectPose estimate
        self.cause: str | None = None
        self.held: str | None = None  # side holding the target
        self.plan: GraspPlan | None = None
        self.carry_rot: np.ndarray | None = None  # TCP rotation in the base frame while carrying
        self.grasp_offset = np.zeros(3)  # grasp point minus object origin, base frame
        self.cart: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.first_arm = controller.first_arm
        self.tried: list[str] = []
        self.phase = "approach"
        self.hold: np.ndarray | None = None  # base pose held while manipulating

    # ----------------------------------------------------------------- state
    @property
    def base_pose(self) -> np.ndarray:
        return self.world.data.qpos[self.world.index.base_qpos].copy()

    @property
    def base_cmd(self) -> np.ndarray:
        """The base velocity commanded last step (acceleration limits apply to commands)."""
        return self.c.last_base_cmd.copy()

    @property
    def base_vel(self) -> np.ndarray:
        return self.world.data.qvel[self.world.index.base_dof].copy()

    def tcp(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        d, site = self.world.data, self.world.index.tcp_site[side]
        return d.site_xpos[site].copy(), d.site_xmat[site].reshape(3, 3).copy()

    def opening(self, side: str) -> float:
        return float(np.mean(self.world.data.qpos[self.world.index.gripper_qpos[side]]))

    def base_rot(self) -> np.ndarray:
        return _rot_about_z(float(self.base_pose[2]))

    def base_to_world(self, p: np.ndarray) -> np.ndarray:
        b = self.base_pose
        return np.array([b[0], b[1], 0.0]) + self.base_rot() @ p

    def human_distance(self) -> float:
        """Horizontal distance (m) from the base origin to the human's torso."""
        torso = self.c.human_position()
        return float(np.linalg.norm(self.base_pose[:2] - torso[:2]))

    def speed_scale(self) -> float:
        """Base speed factor: 1 beyond 2.3 m from the human's torso, down to 0.3 within 1.2 m."""
        return float(np.clip((self.human_distance() - 1.2) / 1.57 + 0.3, 0.3, 1.0))

    def event(self, kind: str, detail: str) -> None:
        self.c._event(kind, self.target, detail)

    # ---------------------------------------------------------------- motion
    def reset_motion(self) -> None:
        held = self.held
        self.motion = Motion(gripper={s: (0.0 if s == held else GRIPPER_OPEN_M) for s in SIDES})
        if held is not None:
            self.motion.ignore_objects = (self.target,)
        if self.hold is not None:
            self.motion.base_velocity = approach(
                self.hold, self.base_pose, self.base_cmd, BASE_VELOCITY_LIMITS * 0.3, self.world.control_dt
            )

    def tuck(self, sides=SIDES) -> None:
        """TCP targets for driving: ahead of the chassis front, high; a held object higher."""
        for s in sides:
            local = TUCK_TCP[s].copy()
            rot = self.base_rot() @ _DOWN
            if s == self.held:
                h = object_height(self.world, self.target) if self.target else 0.1
                # Out at the chassis front, clear of the arm's own links; an object held off its
                # centre (a mug by its handle, body toward the robot) so much farther out.
                local[0] = 0.48 + max(0.0, float(self.grasp_offset[0]))
                local[2] = max(local[2], 0.74 + h + CARRY_CLEARANCE_M)
                rot = self.base_rot() @ self.carry_rot
            self.move(s, self.base_to_world(local), rot, speed=0.6, world_fixed=False)

    def move(
        self, side: str, goal: np.ndarray, rot: np.ndarray, speed: float = 0.3, world_fixed: bool = True
    ) -> float:
        """Command the TCP of ``side`` toward (goal, rot) at ``speed`` m/s (and ~1.5 rad/s).

        Returns the measured TCP's distance to the goal (m). ``world_fixed=False`` for targets
        that move with the base (the interpolation restarts from the measured TCP).
        """
        dt = self.world.control_dt
        pos, cur = self.tcp(side)
        if side not in self.cart or not world_fixed:
            start_p, start_r = self.cart[side] if side in self.cart and world_fixed else (pos, cur)
        else:
            start_p, start_r = self.cart[side]
        delta = goal - start_p
        dist = np.linalg.norm(delta)
        step = speed * dt
        new_p = goal if dist <= step else start_p + delta * (step / dist)
        rel = (mink.SO3.from_matrix(start_r).inverse() @ mink.SO3.from_matrix(rot)).log()
        angle = np.linalg.norm(rel)
        max_angle = 1.5 * dt * max(speed / 0.3, 0.5)
        if angle > max_angle:
            new_r = (mink.SO3.from_matrix(start_r) @ mink.SO3.exp(rel * (max_angle / angle))).as_matrix()
        else:
            new_r = rot
        self.cart[side] = (new_p, new_r)
        if not world_fixed:
            self.cart.pop(side)
            new_p, new_r = goal, rot
        self.motion.arm_targets[side] = (new_p, new_r)
        return float(np.linalg.norm(goal - pos))

    def rotation_error(self, side: str, rot: np.ndarray) -> float:
        _, cur = self.tcp(side)
        return float(np.linalg.norm((mink.SO3.from_matrix(cur).inverse() @ mink.SO3.from_matrix(rot)).log()))


class Leaf(py_trees.behaviour.Behaviour):
    """A leaf with the shared context and a step counter since it started."""

    def __init__(self, name: str, ctx: FetchContext) -> None:
        super().__init__(name)
        self.ctx = ctx
        self.k = 0

    def initialise(self) -> None:
        self.k = 0

    def update(self) -> Status:
        self.k += 1
        return self.run()

    def run(self) -> Status:  # pragma: no cover - overridden
        raise NotImplementedError

    def fail(self, cause: str) -> Status:
        self.ctx.cause = cause
        return Status.FAILURE


class SetPhase(Leaf):
    def __init__(self, name: str, ctx: FetchContext, phase: str) -> None:
        super().__init__(name, ctx)
        self.phase = phase

    def run(self) -> Status:
        self.ctx.phase = self.phase
        return Status.SUCCESS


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
        pose = ctx.c.perception.locate(ctx.target, fine=self.fine)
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
            ctx.c.recoveries["spin_search"] += 1
            ctx.event("recovery", "spin_search")
            self.counted = True
        ctx.hold = None
        ctx.tuck()
        pose = ctx.base_pose
        grid = ctx.c.grid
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
            found = ctx.c.perception.locate(ctx.target)
            if found is not None:
                ctx.pose = found
                return Status.SUCCESS
        if self.turned > 2 * np.pi + 0.3:
            return self.fail("not_found")
        return Status.RUNNING


class DriveToTarget(Leaf):
    """Plan to the parking pose for the first arm and drive there (arms tucked)."""

    def initialise(self) -> None:
        super().initialise()
        self.follower = None
        self.stalled = 0

    def run(self) -> Status:
        ctx = self.ctx
        ctx.tuck()
        if self.follower is None:
            surface = surface_of(ctx.world, ctx.pose.position)
            if surface is None:
                ctx.event("failed", "the object rests on no known surface")
                return self.fail("unreachable")
            ctx.surface = surface
            if ctx.c.within_reach(ctx.pose.position):
                ctx.hold = ctx.base_pose
                return Status.SUCCESS  # already standing at it
            goal = park_pose(ctx.world, surface, ctx.pose.position[:2], ctx.first_arm)
            route = plan(ctx.c.grid, ctx.base_pose, goal)
            if route is None:
                ctx.event("failed", "no path to the parking pose")
                return self.fail("unreachable")
            self.follower = PathFollower(route[0], goal[2], grid=ctx.c.grid)
            ctx.hold = None
        pose, vel = ctx.base_pose, ctx.base_vel
        ctx.motion.base_velocity = self.follower.command(
            pose, ctx.base_cmd, ctx.world.control_dt, ctx.speed_scale()
        )
        if self.follower.arrived(pose, vel):
            ctx.hold = self.follower.goal
            return Status.SUCCESS
        # Blocked short of the parking pose (the base pressing on furniture or on an object the
        # tucked arm touches): stalled for 1.5 s within 6 cm of it, grasp from where it stands
        # (reaching is whole-body); stalled farther away, give up.
        if np.linalg.norm(vel) < 0.01 and self.k > 30:
            self.stalled += 1
        else:
            self.stalled = 0
        if self.stalled > 45:
            short = float(np.linalg.norm(self.follower.goal[:2] - pose[:2]))
            if short < 0.06:
                ctx.event("parked", f"blocked {short * 100:.0f} cm short of the parking pose")
                ctx.hold = pose
                return Status.SUCCESS
            ctx.event("failed", f"base blocked {short * 100:.0f} cm short of the parking pose")
            return self.fail("unreachable")
        return Status.RUNNING


class Grasp(Leaf):
    """Pre-grasp, approach, close, lift with one arm; fails with the cause of the failure."""

    def __init__(self, name: str, ctx: FetchContext, which: str) -> None:
        super().__init__(name, ctx)
        self.which = which

    def initialise(self) -> None:
        super().initialise()
        self.stage = "start"
        self.stage_k = 0
        self.side = None
        self.bias = np.zeros(3)  # lateral correction added to the hover and grasp targets (m)

    def _next(self, stage: str) -> None:
        self.stage, self.stage_k = stage, 0

    def run(self) -> Status:
        ctx = self.ctx
        c = ctx.c
        self.stage_k += 1
        if self.stage == "start":
            self.side = ctx.first_arm if self.which == "first" else ("l" if ctx.first_arm == "r" else "r")
            if self.which == "other":
                c.recoveries["other_arm"] += 1
                ctx.event("recovery", "other_arm")
                ctx.cart.clear()
            ctx.tried.append(self.side)
            if self.which == "other" and self.stage_k == 1:
                # Let the first arm go home and look again: the object may have moved.
                self._next("rehome")
                return Status.RUNNING
            self._next("plan")
        if self.stage == "rehome":
            ctx.tuck()
            if self.stage_k < 25:
                return Status.RUNNING
            pose = c.perception.locate(ctx.target, fine=True)
            if pose is None:
                return self.fail("not_found")
            ctx.pose = pose
            self._next("plan")
        side = self.side
        other = "l" if side == "r" else "r"
        ctx.tuck([other])
        if self.stage == "plan":
            surface = surface_of(ctx.world, ctx.pose.position)
            plans = grasp_plan(
                ctx.world,
                ctx.target,
                ctx.pose.position,
                ctx.pose.yaw,
                side,
                surface,
                ctx.base_pose,
                reference=ctx.tcp(side)[1],
            )
            if not plans:
                ctx.event("failed", f"no grasp of {ctx.target} fits on {surface}")
                return self.fail("unreachable")
            causes = []
            self.plan = None
            self.anchor = ctx.base_pose if ctx.hold is None else ctx.hold
            for candidate in plans:  # the first candidate both poses of which the arm reaches
                c.ik.sync(c.arm_setpoints())
                ok_pre, cause = c.ik.reachable(
                    {side: (candidate.pre, candidate.rotation)}, base_cost=BASE_COST, base_anchor=self.anchor
                )
                if ok_pre:
                    c.ik.sync(c.arm_setpoints())
                    ok, cause = c.ik.reachable(
                        {side: (candidate.grasp, candidate.rotation)},
                        ignore_objects=(ctx.target,),
                        base_cost=BASE_COST,
                        base_anchor=self.anchor,
                    )
                    if ok:
                        self.plan = candidate
                        break
                causes.append(cause)
            if self.plan is None:
                ctx.event("failed", f"{side} arm: {', '.join(sorted(set(causes)))}")
                return self.fail("unreachable")
            ctx.plan = self.plan
            self.start_z = float(ctx.pose.position[2])
            self._next("pre")
        p = self.plan
        if self.stage == "pre":
            if ctx.hold is not None:
                self.anchor = ctx.hold
            ctx.hold = None  # whole-body reaching: the IK may move the base
            ctx.motion.base_velocity = None
            ctx.motion.base_cost = BASE_COST
            ctx.motion.base_anchor = self.anchor
        elif ctx.hold is None:
            ctx.hold = ctx.base_pose  # the base stands still while descending, closing and lifting
            ctx.reset_motion()
            ctx.tuck([other])
        if self.stage == "pre":
            err = ctx.move(side, p.pre, p.rotation, speed=0.5)
            # Settle on the pre-grasp: the straight descent keeps what lateral error is left, and
            # the fingers clear a 45 mm object by only 2.5 mm each side.
            rot_err = ctx.rotation_error(side, p.rotation)
            if (err < 0.003 and rot_err < 0.03) or (self.stage_k > 60 and err < 0.006 and rot_err < 0.05):
                self._next("approach")
            elif self.stage_k > 200:
                ctx.event("failed", f"{side} arm: pre-grasp not reached ({err * 1e3:.0f} mm off)")
                return self.fail("unreachable")
            return Status.RUNNING
        ctx.motion.ignore_objects = (ctx.target,)
        if self.stage == "approach":
            # Hover with the fingertips ~1.5 cm short of the object and settle sideways to
            # 1.5 mm (the open fingers clear a 45 mm object by 2.5 mm), then go in slowly.
            hover = p.grasp - 0.045 * p.rotation[:, 2]
            e = hover - ctx.tcp(side)[0]
            e_lat = e - (e @ p.rotation[:, 2]) * p.rotation[:, 2]
            lateral = float(np.linalg.norm(e_lat))
            # Integral correction of the lateral tracking error (the posture task and the limits
            # leave a few mm at a far reach; the fingers clear a 45 mm object by 2.5 mm).
            if self.stage_k > 15:
                self.bias = np.clip(self.bias + 0.1 * e_lat, -0.015, 0.015)
            err = ctx.move(side, hover + self.bias, p.rotation, speed=0.12)
            err = float(np.linalg.norm(hover - ctx.tcp(side)[0]))
            if err < 0.01 and (
                lateral < 0.0015 or (self.stage_k > 45 and lateral < 0.003) or self.stage_k > 90
            ):
                self._next("insert")
            elif self.stage_k > 150:
                ctx.event("failed", f"{side} arm: hover pose not reached ({err * 1e3:.0f} mm off)")
                return self.fail("unreachable")
            return Status.RUNNING
        if self.stage == "insert":
            ctx.move(side, p.grasp + self.bias, p.rotation, speed=0.05)
            err = float(np.linalg.norm(p.grasp - ctx.tcp(side)[0]))
            if err < 0.004:
                self._next("close")
            elif self.stage_k > 150:
                ctx.event("failed", f"{side} arm: grasp pose not reached ({err * 1e3:.0f} mm off)")
                return self.fail("unreachable")
            return Status.RUNNING
        if self.stage == "close":
            ctx.move(side, p.grasp, p.rotation, speed=0.05)
            ctx.motion.gripper[side] = 0.0
            width = OBJECTS[ctx.target].grasp_width_m
            if self.stage_k > 15 and (self.stage_k > 50 or ctx.opening(side) < 0.5 * width + 0.0005):
                if ctx.opening(side) < 0.5 * width - 0.004:
                    ctx.motion.gripper[side] = GRIPPER_OPEN_M
                    ctx.event("failed", f"{side} arm: fingers closed on nothing (missed the grasp)")
                    return self.fail("slipped")
                if self.stage_k > 60:
                    self._next("lift")
            return Status.RUNNING
        if self.stage == "lift":
            ctx.motion.gripper[side] = 0.0
            err = ctx.move(side, p.lift, p.rotation, speed=0.15)
            width = OBJECTS[ctx.target].grasp_width_m
            if ctx.opening(side) < 0.5 * width - 0.004:
                ctx.motion.gripper[side] = GRIPPER_OPEN_M
                ctx.event("dropped", "slipped while lifting")
                return self.fail("slipped")
            if err < 0.01:
                ctx.held = side
                _, rot = ctx.tcp(side)
                ctx.carry_rot = ctx.base_rot().T @ rot
                # Where the grasp point sits relative to the object's origin, in the base frame.
                ctx.grasp_offset = ctx.base_rot().T @ (p.grasp - ctx.pose.position)
                if ctx.grasp_offset[0] > 0.02:
                    # Held off its centre with the body toward the robot (a mug by a handle that
                    # pointed away): carry it turned by pi about the TCP's vertical axis, body out
                    # ahead of the hand, where it clears the arm's own links.
                    flip = _rot_about_z(np.pi)
                    ctx.carry_rot = flip @ ctx.carry_rot
                    ctx.grasp_offset = flip @ ctx.grasp_offset
                ctx.event("grasped", f"{side} arm, {p.kind} grasp")
                return Status.SUCCESS
            if self.stage_k > 120:
                ctx.event("failed", f"{side} arm: lift pose not reached ({err * 1e3:.0f} mm off)")
                return self.fail("unreachable")
            return Status.RUNNING
        return Status.RUNNING


class LocateHuman(Leaf):
    """Turn toward the table and find the human (spinning if they are not in view)."""

    def initialise(self) -> None:
        super().initialise()
        self.turned = 0.0
        self.last = None

    def run(self) -> Status:
        ctx = self.ctx
        ctx.tuck()
        if not ctx.c.holding_ok():
            ctx.event("dropped", "object lost while carrying")
            return self.fail("dropped")
        if ctx.c.perception.mode == "oracle":
            ctx.human = ctx.c.perception.locate_human()
            return Status.SUCCESS
        ctx.hold = None
        pose = ctx.base_pose
        table = ctx.world.reach_zone.centre
        want = float(np.arctan2(table[1] - pose[1], table[0] - pose[0]))
        err = wrap(want - pose[2])
        if abs(err) > 0.15 and self.turned < 2 * np.pi:
            if not ctx.c.grid.free(pose[:2], ROBOT_RADIUS_M):
                spot = ctx.c.grid.nearest_free(pose[:2], ROBOT_RADIUS_M + 0.02)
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
            found = ctx.c.perception.locate_human()
            if found is not None:
                ctx.human = found
                return Status.SUCCESS
        ctx.motion.base_velocity = np.array([0.0, 0.0, 1.0])
        self.turned += 1.0 * ctx.world.control_dt
        if self.turned > 4 * np.pi:
            return self.fail("not_found")
        return Status.RUNNING


class DriveToHuman(Leaf):
    """Plan and drive to the delivery pose at the table's far side, carrying the object high."""

    def initialise(self) -> None:
        super().initialise()
        self.follower = None

    def run(self) -> Status:
        ctx = self.ctx
        ctx.tuck()
        if not ctx.c.holding_ok():
            ctx.event("dropped", "object lost while carrying")
            return self.fail("dropped")
        if self.follower is None:
            goal = park_pose(ctx.world, "table", ctx.world.reach_zone.centre[:2], ctx.held)
            route = plan(ctx.c.grid, ctx.base_pose, goal)
            if route is None:
                return self.fail("unreachable")
            self.follower = PathFollower(route[0], goal[2], tolerance_m=0.01, grid=ctx.c.grid)
            ctx.hold = None
        pose, vel = ctx.base_pose, ctx.base_vel
        ctx.motion.base_velocity = self.follower.command(
            pose, ctx.base_cmd, ctx.world.control_dt, ctx.speed_scale()
        )
        if self.follower.arrived(pose, vel):
            ctx.hold = self.follower.goal
            return Status.SUCCESS
        return Status.RUNNING


class PlaceObject(Leaf):
    """Find a free spot in the reach zone, lower the object upright onto it, open, lift away."""

    def initialise(self) -> None:
        super().initialise()
        self.stage = "look"
        self.anchor = None
        self.stage_k = 0
        self.clutter_top: float | None = None

    def _next(self, stage: str) -> None:
        self.stage, self.stage_k = stage, 0

    def _over_point(self, start: np.ndarray, spot: np.ndarray, offset: np.ndarray) -> np.ndarray:
        """The TCP waypoint (3,) out over the table on the way from ``start`` to ``spot``.

        60% of the way across, high enough for the held object's bottom to pass 4 cm over the
        tallest object seen on the table (and at least 5 cm above the spot), never higher than
        the carrying height: the arm reaches less far the higher the TCP (a fixed carrying
        height left far spots out of reach).
        """
        if self.clutter_top is None:
            self.clutter_top = self.ctx.c.perception.table_clutter_top(exclude=self.ctx.target)
        z = max(float(spot[2] + offset[2]) + 0.05, self.clutter_top + 0.04 + float(offset[2]))
        return np.array([*(start[:2] + 0.6 * (spot[:2] - start[:2])), min(z, float(start[2]))])

    def run(self) -> Status:
        ctx = self.ctx
        c = ctx.c
        if self.stage == "look":
            self.side = ctx.held
        side = self.side
        self.stage_k += 1
        other = "l" if side == "r" else "r"
        ctx.tuck([other])
        rot = ctx.base_rot() @ ctx.carry_rot
        if self.stage == "look":
            ctx.tuck([side])
            if self.stage_k < 10:
                return Status.RUNNING

            start = ctx.tcp(side)[0]

            def reachable(p: np.ndarray) -> bool:
                anchor = ctx.hold if ctx.hold is not None else ctx.base_pose
                kw = {"ignore_objects": (ctx.target,), "base_cost": BASE_COST, "base_anchor": anchor}
                offset = ctx.base_rot() @ ctx.grasp_offset
                for goal, tol in (
                    (self._over_point(start, p, offset), 0.02),
                    (p + offset + [0.0, 0.0, 0.05], 0.01),
                    (p + offset + [0.0, 0.0, 0.003], 0.006),
                ):
                    c.ik.sync(c.arm_setpoints())
                    if not c.ik.reachable({side: (goal, rot)}, tolerance_m=tol, **kw)[0]:
                        return False
                return True

            spot = c.free_spot(side, reachable, tries=10, tcp_offset=ctx.base_rot() @ ctx.grasp_offset)
            if spot is None:
                ctx.event("failed", f"{side} arm: no free spot seen in the reach zone")
                return self.fail("unreachable")
            self.spot = spot
            # First out over the table at the carrying height (a held object clears a laptop's
            # lid), then down toward the spot.
            start = ctx.tcp(side)[0]
            offset = ctx.base_rot() @ ctx.grasp_offset  # the TCP above the spot for the object's origin
            self.above = spot + offset + np.array([0.0, 0.0, 0.05])
            self.down = spot + offset + np.array([0.0, 0.0, 0.003])
            self.over = self._over_point(start, spot, offset)
            self._next("over")
        if self.stage in ("over", "above", "down"):
            # Whole-body placing: the base may shift (anchored) to extend the arm's reach.
            if self.anchor is None:
                self.anchor = ctx.hold if ctx.hold is not None else ctx.base_pose
            ctx.hold = None
            ctx.motion.base_velocity = None
            ctx.motion.base_cost = BASE_COST
            ctx.motion.base_anchor = self.anchor
        elif ctx.hold is None:
            ctx.hold = ctx.base_pose
            ctx.reset_motion()
            ctx.tuck([other])
        if self.stage in ("over", "above"):
            if not c.holding_ok():
                ctx.event("dropped", "object lost while placing")
                return self.fail("dropped")
            goal = self.over if self.stage == "over" else self.above
            # An object held off its centre (a mug by its handle) turns in the pinch when the
            # hand accelerates: move it slowly.
            slow = 0.4 if np.linalg.norm(ctx.grasp_offset[:2]) > 0.02 else 1.0
            err = ctx.move(side, goal, rot, speed=slow * (0.25 if self.stage == "over" else 0.15))
            if err < (0.02 if self.stage == "over" else 0.01):
                self._next("above" if self.stage == "over" else "down")
            elif self.stage_k > 180:
                ctx.event(
                    "failed",
                    f"{side} arm: placing at ({self.spot[0]:.2f}, {self.spot[1]:.2f}), {self.stage} pose "
                    f"not reached ({err * 1e3:.0f} mm off)",
                )
                return self.fail("unreachable")
            return Status.RUNNING
        if self.stage == "down":
            # Lower until the object's bottom is 3 mm above the table (the grasp height is known).
            err = ctx.move(side, self.down, rot, speed=0.05)
            if err < 0.003 or self.stage_k > 120:
                ctx.cart[side] = (ctx.tcp(side)[0], rot)
                self.release_at = ctx.tcp(side)[0]
                self._next("release")
            return Status.RUNNING
        if self.stage == "release":
            ctx.move(side, self.release_at, rot, speed=0.05)
            ctx.motion.gripper[side] = GRIPPER_OPEN_M
            ctx.motion.ignore_objects = (ctx.target,)
            if self.stage_k > 25:
                ctx.held = None
                self._next("away")
            return Status.RUNNING
        if self.stage == "away":
            ctx.motion.ignore_objects = (ctx.target,)
            err = ctx.move(side, self.over, rot, speed=0.2)
            if err < 0.02 or self.stage_k > 60:
                ctx.event("delivered", f"at ({self.spot[0]:.2f}, {self.spot[1]:.2f})")
                return Status.SUCCESS
            return Status.RUNNING
        return Status.RUNNING


class Retreat(Leaf):
    """Arms home, then drive to the parking spot out of the human's way."""

    def initialise(self) -> None:
        super().initialise()
        self.follower = None

    def run(self) -> Status:
        ctx = self.ctx
        ctx.cart.clear()
        if self.k < 20:
            ctx.tuck()
            return Status.RUNNING
        ctx.tuck()
        if self.follower is None:
            ctx.hold = None
            route = plan(ctx.c.grid, ctx.base_pose, PARK_SPOT)
            if route is None:
                return Status.SUCCESS
            self.follower = PathFollower(
                route[0], PARK_SPOT[2], tolerance_m=0.05, tolerance_rad=0.05, grid=ctx.c.grid
            )
        pose, vel = ctx.base_pose, ctx.base_vel
        ctx.motion.base_velocity = self.follower.command(
            pose, ctx.base_cmd, ctx.world.control_dt, ctx.speed_scale()
        )
        if self.follower.arrived(pose, vel) or np.linalg.norm(pose[:2] - PARK_SPOT[:2]) < 0.05:
            return Status.SUCCESS
        # Delivery counts as done once the robot is clear of the table (1.2 m from the human).
        if ctx.human_distance() > 1.6 and self.k > 40:
            return Status.SUCCESS
        return Status.RUNNING


class Regrasp(py_trees.decorators.Decorator):
    """Restart the fetch once when the object slipped or dropped (recovery ``"regrasp"``)."""

    def __init__(
        self, name: str, child: py_trees.behaviour.Behaviour, ctx: FetchContext, attempts: int = 1
    ) -> None:
        super().__init__(name=name, child=child)
        self.ctx = ctx
        self.attempts = attempts
        self.used = 0

    def initialise(self) -> None:
        self.used = 0

    def update(self) -> Status:
        status = self.decorated.status
        if (
            status == Status.FAILURE
            and self.ctx.cause in ("slipped", "dropped")
            and self.used < self.attempts
        ):
            self.used += 1
            self.ctx.c.recoveries["regrasp"] += 1
            self.ctx.event("recovery", "regrasp")
            self.ctx.held = None
            self.ctx.cart.clear()
            self.ctx.tried.clear()
            self.decorated.stop(Status.INVALID)
            return Status.RUNNING
        return status


def build_tree(ctx: FetchContext, deliver_only: bool = False) -> py_trees.behaviour.Behaviour:
    """The tree above, for the context's current target.

    ``deliver_only``: the object is already in hand (its last delivery failed): only
    ``DeliverObject``.
    """
    find = py_trees.composites.Selector(
        "FindTarget", memory=True, children=[Localise("Localise", ctx), SpinSearch("SpinSearch", ctx)]
    )
    find_fine = py_trees.composites.Selector(
        "LocaliseFine",
        memory=True,
        children=[Localise("LocaliseFine", ctx, fine=True), SpinSearch("SpinSearchAgain", ctx)],
    )
    approach = py_trees.composites.Sequence(
        "ApproachTarget",
        memory=True,
        children=[
            SetPhase("Approaching", ctx, "approach"),
            find,
            DriveToTarget("DriveToTarget", ctx),
            find_fine,
        ],
    )
    grasp = py_trees.composites.Sequence(
        "GraspObjectPhase",
        memory=True,
        children=[
            SetPhase("Grasping", ctx, "grasp"),
            py_trees.composites.Selector(
                "GraspObject",
                memory=True,
                children=[Grasp("GraspFirstArm", ctx, "first"), Grasp("GraspOtherArm", ctx, "other")],
            ),
        ],
    )
    get = py_trees.composites.Sequence("GetObject", memory=True, children=[approach, grasp])
    deliver = py_trees.composites.Sequence(
        "DeliverObject",
        memory=True,
        children=[
            SetPhase("Delivering", ctx, "deliver"),
            LocateHuman("LocateHuman", ctx),
            DriveToHuman("DriveToHuman", ctx),
            PlaceObject("PlaceObject", ctx),
            Retreat("Retreat", ctx),
        ],
    )
    if deliver_only:
        return Regrasp(
            "Regrasp", py_trees.composites.Sequence("Redeliver", memory=True, children=[deliver]), ctx, 0
        )
    fetch = py_trees.composites.Sequence("FetchAndDeliver", memory=True, children=[get, deliver])
    return Regrasp("Regrasp", fetch, ctx)

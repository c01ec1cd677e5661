"""The fetch-and-deliver behaviour tree (py_trees), after the second paper's Fig. 4.

```
FetchAndDeliver            Sequence
  GetObject                Sequence
    ApproachTarget         Sequence
      FindTarget           Selector: Localise | SpinSearch (recovery "spin_search")
      DriveToTarget        plan on the occupancy grid, drive to the parking pose
      LocaliseFine         Selector: Localise (fine) | SpinSearch
    GraspObject            Selector: grasp with the first arm | the other arm (recovery "other_arm"),
                           each a subtree (robot/behaviours/grasp.py)
  DeliverObject            Sequence
    LocateHuman            one look for the human (and more while driving)
    DeliverAtTable         Selector: FromTheSide | FromTheEnd (recovery "other_pose")
      FromTheSide          Sequence
        DriveToHuman       plan and drive to the delivery pose at the table's side
        LocateHumanAtTable not seen yet: turn toward the table / spin until the human is seen
        PlaceObject        free spot in the reach zone (the base slides along the table edge to
                           face it) that the IK dry runs reach; place upright, release, lift up
      FromTheEnd           the same from the table's far end, facing the human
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

from collections.abc import Callable
from dataclasses import dataclass, field

import mink
import numpy as np
import py_trees
from py_trees.common import Status

from hoi_assist_env.robot.behaviours.base import Leaf
from hoi_assist_env.robot.behaviours.grasp import BASE_COST, grasp_with
from hoi_assist_env.robot.delivery_spots import DeliverySpots, RankedSpots
from hoi_assist_env.robot.grasp import (
    GraspPlan,
    delivery_pose,
    object_height,
    park_pose,
    surface_of,
)
from hoi_assist_env.robot.human_guard import HumanGuard
from hoi_assist_env.robot.human_watch import HumanWatch
from hoi_assist_env.robot.ik import WholeBodyIK
from hoi_assist_env.robot.navigation import ROBOT_RADIUS_M, OccupancyGrid, PathFollower, approach, plan, wrap
from hoi_assist_env.robot.perception import Perception
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.geometry import rot_z
from hoi_assist_env.world.objects import OBJECTS
from hoi_assist_env.world.yumi import BASE_VELOCITY_LIMITS, GRIPPER_OPEN_M, SIDES

#: Where the base parks when idle and after delivery: the default start, clear of the human.
PARK_SPOT = np.array([1.8, -1.4, 2.3])
#: A parking pose stopped this far (m) short by other objects makes the other arm go first
#: when its pose is stopped less (:meth:`DriveToTarget._park`).
NEIGHBOUR_SHORT_M = 0.03
#: TCP in the base frame when driving (m): just ahead of the chassis front, above furniture tops.
TUCK_TCP = {"r": np.array([0.40, -0.22, 1.05]), "l": np.array([0.40, 0.22, 1.05])}
#: Height (m) of a carried object's bottom above the table top: clears a laptop's open lid.
CARRY_CLEARANCE_M = 0.30
#: Sideways base shifts at the table before placing (m): below the first the arm reaches
#: sideways, the second caps one shift; the base origin stays this far from the human's torso.
SHIFT_MIN_M = 0.06
SHIFT_MAX_M = 0.30
SHIFT_HUMAN_M = 1.1
#: Posture weight factors of the placing arm (see ``WholeBodyIK.solve``), tried in this order:
#: from the carrying pose the default weight can hold the wrist at its pitch limit (every spot a
#: "joint_limit"); a tenth of it frees the wrist but lets the forearm come down over a long
#: held object (a biscuit box pivoted out of the pinch), so it is only the fallback.
PLACE_POSTURE_SCALES = (1.0, 0.1)
#: When no spot passes the dry runs and a human hand is within :data:`HAND_NEAR_SPOTS_M`
#: (horizontally) of the best-ranked free spots, the robot looks again after
#: :data:`LOOK_AGAIN_S`, up to :data:`LOOK_AGAIN_TRIES` times, before it gives up on this
#: delivery pose: a waiting human looks around, and the hand on the robot's side swings
#: 10-15 cm toward the zone's side rows and back every 2-3 s.
HAND_NEAR_SPOTS_M = 0.35
LOOK_AGAIN_S = 1.0
LOOK_AGAIN_TRIES = 6
#: Distance (m) from the over-the-table waypoint at which an arm stalled there (straight line,
#: then direct, then the lower posture weight) goes on toward the spot.
OVER_STALL_OK_M = 0.04
#: Finger setpoint (m) inside the opening while holding (see ``FetchContext.squeeze``).
GRIP_SQUEEZE_M = 0.006
#: Finger gap (m, per finger) beyond the grasped width before the hand leaves a placed object.
RELEASE_GAP_M = 0.0015
#: Posture weight factor while the arms return from the table after a delivery.
RETREAT_POSTURE_SCALE = 0.1
#: Straight lines inside the furniture margin (backing out, the last leg) are checked with the
#: robot as it stands for furniture closer than this (m) that neither end pose is that close to
#: (:meth:`FetchContext.leg_clear`): tall furniture is grown in the grid by the tucked arms'
#: reach, but a line beside it can still pass within it (the tripod's pole by the table's end).
LEG_CLEARANCE_M = 0.02
#: Sideways offsets (m) tried for the side step, and the spacing (m) of the checked poses and
#: of the waypoints on the slanted leg (the follower steers straight only through waypoints).
SIDE_STEPS_M = tuple(np.round(np.arange(0.05, 0.501, 0.05), 2))
LEG_SAMPLE_M = 0.02
LEG_WAYPOINT_M = 0.10


@dataclass
class Motion:
    """What the tree asks of the robot for one control step.

    Attributes:
        arm_targets: per side, the TCP target (position (3,), rotation (3, 3)) in the world;
            arms without one return to their home pose.
        base_velocity: (3,) world-frame base command, or None to let the IK move the base
            (whole-body reaching) with posture weight ``base_cost``, pulled back toward
            ``base_anchor`` (x, y, yaw) when given.
        posture_scale: factor on the posture weight of the arms with a target (see
            :meth:`~hoi_assist_env.robot.ik.WholeBodyIK.solve`).
        gripper: per side, finger opening target (m).
        ignore_objects: objects the grippers may touch this step.
    """

    arm_targets: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    base_velocity: np.ndarray | None = field(default_factory=lambda: np.zeros(3))
    base_cost: float = 100.0
    base_anchor: np.ndarray | None = None
    posture_scale: float = 1.0
    gripper: dict[str, float] = field(default_factory=dict)
    ignore_objects: tuple[str, ...] = ()


#: TCP pointing down, fingers closing along the base's y axis (rotation in the base frame).
_DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


@dataclass
class RobotParts:
    """What the tree's leaves act through besides the world, handed in by the controller.

    Attributes:
        perception: the robot's own perception (head camera, localisation).
        ik: the whole-body IK (dry runs, furniture clearance of straight legs).
        grid: the navigation grid of this episode.
        spots: the reach zone's delivery spots and the memory of set-down objects.
        guard: the safety yield (whether the base backed away from the human).
        watch: the perceived human.
        recoveries: recovery name -> times used this episode (the leaves count theirs).
        log: ``log(kind, object, detail, position)`` appends to the controller's event log.
        base_cmd: the base velocity (3,) commanded last step.
        arm_setpoints: the arms' joint setpoints now, per side (7,) rad.
    """

    perception: Perception
    ik: WholeBodyIK
    grid: OccupancyGrid
    spots: DeliverySpots
    guard: HumanGuard
    watch: HumanWatch
    recoveries: dict[str, int]
    log: Callable[[str, str | None, str, np.ndarray | None], None]
    base_cmd: Callable[[], np.ndarray]
    arm_setpoints: Callable[[], dict[str, np.ndarray]]


class FetchContext:
    """State shared by the tree's leaves (one fetch at a time). See :mod:`hoi_assist_env.robot.controller`.

    Args:
        world: the world.
        parts: what the leaves act through (:class:`RobotParts`).
        first_arm: the arm tried first.
    """

    def __init__(self, world: World, parts: RobotParts, first_arm: str) -> None:
        self.world = world
        self.parts = parts
        self.perception, self.ik, self.grid = parts.perception, parts.ik, parts.grid
        self.spots, self.guard, self.recoveries = parts.spots, parts.guard, parts.recoveries
        self.motion = Motion()
        self.target: str | None = None
        self.pose = None  # ObjectPose estimate
        self.cause: str | None = None
        self.held: str | None = None  # side holding the target
        self.plan: GraspPlan | None = None
        self.carry_rot: np.ndarray | None = None  # TCP rotation in the base frame while carrying
        self.grasp_offset = np.zeros(3)  # grasp point minus object origin, base frame
        self.cart: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.first_arm = first_arm
        self.tried: list[str] = []
        self.phase = "approach"
        self.hold: np.ndarray | None = None  # base pose held while manipulating
        self.human: np.ndarray | None = None  # the human's torso (3,) once the head camera saw it
        #: Whether the placing arm is opening its hand around an object standing on the table
        #: (set by :class:`PlaceObject`; a yield then finishes opening and goes straight up).
        self.letting_go = False
        #: Whether the fingers lost the target this attempt (set by :meth:`Leaf.lost_object`,
        #: cleared by :class:`Regrasp`'s restart): one loss is one ``dropped`` event.
        self.lost = False

    # ----------------------------------------------------------------- state
    @property
    def base_pose(self) -> np.ndarray:
        return self.world.data.qpos[self.world.index.base_qpos].copy()

    @property
    def base_cmd(self) -> np.ndarray:
        """The base velocity commanded last step (acceleration limits apply to commands)."""
        return self.parts.base_cmd().copy()

    @property
    def base_vel(self) -> np.ndarray:
        return self.world.data.qvel[self.world.index.base_dof].copy()

    def tcp(self, side: str) -> tuple[np.ndarray, np.ndarray]:
        d, site = self.world.data, self.world.index.tcp_site[side]
        return d.site_xpos[site].copy(), d.site_xmat[site].reshape(3, 3).copy()

    def opening(self, side: str) -> float:
        return float(np.mean(self.world.data.qpos[self.world.index.gripper_qpos[side]]))

    @property
    def target_objects(self) -> tuple[str, ...]:
        """What the hand may touch: the target and the objects resting in it (the test tube in
        its rack; the IK keeping the hand clear of a tube that travels with it jerked the rack
        out of the pinch as the base drove off)."""
        if self.target is None:
            return ()
        inside = (
            n
            for n, info in OBJECTS.items()
            if info.holder == self.target and n in self.world.index.object_body
        )
        return (self.target, *inside)

    def squeeze(self, side: str) -> float:
        """The finger setpoint (m) that holds an object: :data:`GRIP_SQUEEZE_M` inside the
        fingers' opening. The servo's force saturates at 2.5 mm of error (16 kN/m, 40 N), so
        the grip is the same 40 N as a closed setpoint, but opening starts at once: from a
        closed setpoint a 45 mm grip took 0.9 s to let go (the SmartGripper is force
        controlled and has no such delay)."""
        return max(self.opening(side) - GRIP_SQUEEZE_M, 0.0)

    def base_rot(self) -> np.ndarray:
        return rot_z(float(self.base_pose[2]))

    def base_to_world(self, p: np.ndarray) -> np.ndarray:
        b = self.base_pose
        return np.array([b[0], b[1], 0.0]) + self.base_rot() @ p

    def human_distance(self) -> float:
        """Horizontal distance (m) from the base origin to the human's torso."""
        torso = self.human_position()
        return float(np.linalg.norm(self.base_pose[:2] - torso[:2]))

    def human_position(self) -> np.ndarray:
        """The human's torso (3,), world metres, as the robot perceives it."""
        return self.parts.watch.human.torso()

    def human_hands(self) -> np.ndarray:
        """The human's right and left hands (2, 3), world metres, as the robot perceives them."""
        return self.parts.watch.human.hands()

    def arm_setpoints(self) -> dict[str, np.ndarray]:
        """The arms' joint setpoints now, per side (7,) rad."""
        return self.parts.arm_setpoints()

    def within_reach(self, position: np.ndarray) -> bool:
        """Whether an object at ``position`` is already in front of an arm (no need to drive)."""
        pose = self.base_pose
        fwd = np.array([np.cos(pose[2]), np.sin(pose[2])])
        body = pose[:2] + 0.285 * fwd
        rel = np.asarray(position[:2]) - body
        ahead = rel @ fwd
        lateral = rel @ np.array([-fwd[1], fwd[0]])
        return bool(0.3 <= ahead <= 0.5 and abs(lateral) <= 0.4 and np.linalg.norm(self.base_vel) < 0.05)

    def holding_ok(self) -> bool:
        """Proprioceptive grip check: the held object still keeps the fingers apart."""
        if self.held is None or self.target is None:
            return False
        return self.opening(self.held) > 0.5 * OBJECTS[self.target].grasp_width_m - 0.004

    def free_spots(self, side: str, tcp_offset: np.ndarray | None = None) -> RankedSpots:
        """The free delivery spots for the target held by ``side``, best first, from one look at
        the table (a head-camera render) and the perceived human
        (:meth:`~hoi_assist_env.robot.delivery_spots.DeliverySpots.ranked`)."""
        occupied, bare = self.perception.table_occupancy(exclude=self.target)
        return self.spots.ranked(
            self.target,
            side,
            self.base_pose,
            occupied,
            bare,
            self.human_position(),
            self.human_hands(),
            tcp_offset,
        )

    def speed_scale(self) -> float:
        """Base speed factor: 1 beyond 2.0 m from the human's torso, down to 0.3 within 1.0 m.

        (Base origin to torso; the chassis reaches 0.48 m ahead of its origin.)
        """
        return float(np.clip((self.human_distance() - 1.0) / 1.43 + 0.3, 0.3, 1.0))

    def event(self, kind: str, detail: str, position: np.ndarray | None = None) -> None:
        self.parts.log(kind, self.target, detail, position)

    # ------------------------------------------------------------- straight legs
    def leg_clearances(self, start_xy: np.ndarray, goal_xy: np.ndarray, yaw: float) -> np.ndarray:
        """Robot-furniture distances (m, capped at 0.08) at poses every :data:`LEG_SAMPLE_M`
        along the straight line from ``start_xy`` to ``goal_xy`` (world, m) at heading ``yaw``,
        the arms as they stand now (``WholeBodyIK.furniture_clearance``), first to last."""
        start, goal = np.asarray(start_xy, dtype=float)[:2], np.asarray(goal_xy, dtype=float)[:2]
        n = max(2, int(np.ceil(np.linalg.norm(goal - start) / LEG_SAMPLE_M)) + 1)
        xy = np.linspace(start, goal, n)
        ik = self.ik
        ik.sync(self.arm_setpoints())
        return ik.furniture_clearance(np.column_stack([xy, np.full(n, float(yaw))]))

    def leg_clearance(self, start_xy: np.ndarray, goal_xy: np.ndarray, yaw: float) -> float:
        """Smallest of :meth:`leg_clearances` (m)."""
        return float(self.leg_clearances(start_xy, goal_xy, yaw).min())

    def leg_clear(self, start_xy: np.ndarray, goal_xy: np.ndarray, yaw: float) -> bool:
        """Whether the straight line keeps :data:`LEG_CLEARANCE_M` from furniture, or, where an
        end pose is itself nearer (parked at a table), no less than 5 mm under that end's."""
        return self._leg(start_xy, goal_xy, yaw)[0]

    def _leg(self, start_xy: np.ndarray, goal_xy: np.ndarray, yaw: float) -> tuple[bool, float]:
        """(:meth:`leg_clear`, :meth:`leg_clearance`) from one sweep."""
        clear = self.leg_clearances(start_xy, goal_xy, yaw)
        lowest = float(clear.min())
        return lowest >= min(LEG_CLEARANCE_M, min(clear[0], clear[-1]) - 0.005), lowest

    def side_step(self, follower: PathFollower) -> PathFollower | None:
        """A follower around furniture beside the straight last leg, or None when it is clear.

        Called once the base stands on the leg at the goal's heading. When the leg from here
        to the goal is not :meth:`leg_clear`, the base (holonomic) first steps sideways by the
        smallest of :data:`SIDE_STEPS_M`, either way, from which the step and the slanted line
        to the goal are both clear, then follows that line (event ``"side_step"``). None of them
        clear: the leg is kept (event ``"side_step"`` saying so).
        """
        pose, goal = self.base_pose, follower.goal
        yaw = float(goal[2])
        ok, direct = self._leg(pose[:2], goal[:2], yaw)
        if ok:
            return None
        lateral = np.array([-np.sin(yaw), np.cos(yaw)])
        for step in SIDE_STEPS_M:
            best = None
            for sign in (1.0, -1.0):
                side = pose[:2] + sign * step * lateral
                (ok_step, to_side), (ok_line, to_goal) = (
                    self._leg(pose[:2], side, yaw),
                    self._leg(side, goal[:2], yaw),
                )
                if ok_step and ok_line and (best is None or min(to_side, to_goal) > best[1]):
                    best = (side, min(to_side, to_goal))
            if best is not None:
                side = best[0]
                length = float(np.linalg.norm(goal[:2] - side))
                n = max(1, int(np.ceil(length / LEG_WAYPOINT_M)))
                line = [side + (goal[:2] - side) * (k / n) for k in range(1, n)]
                where = "left" if np.dot(side - pose[:2], lateral) > 0 else "right"
                self.event(
                    "side_step",
                    f"the straight leg passes furniture {direct * 1000:.0f} mm away: stepping "
                    f"{step * 100:.0f} cm to the {where} first",
                )
                return PathFollower(
                    [pose[:2], side, *line, goal[:2]],
                    yaw,
                    tolerance_m=follower.tolerance_m,
                    tolerance_rad=follower.tolerance_rad,
                    grid=follower.grid,
                )
        self.event(
            "side_step",
            f"the straight leg passes furniture {direct * 1000:.0f} mm away; no side step clears it",
        )
        return None

    # ---------------------------------------------------------------- motion
    def reset_motion(self) -> None:
        held = self.held
        self.motion = Motion(gripper={s: (self.squeeze(s) if s == held else GRIPPER_OPEN_M) for s in SIDES})
        if held is not None:
            self.motion.ignore_objects = self.target_objects
        if self.hold is not None:
            self.motion.base_velocity = approach(
                self.hold, self.base_pose, self.base_cmd, BASE_VELOCITY_LIMITS * 0.3, self.world.control_dt
            )

    def tuck(
        self, sides=SIDES, world_fixed: bool = False, speed: float = 0.6, keep_rotation: bool = False
    ) -> float:
        """TCP targets for driving: ahead of the chassis front, high; a held object higher.

        ``world_fixed=True`` (only while the base stands still) moves the TCPs there along a
        straight line at ``speed`` instead of handing the IK the end pose; ``keep_rotation``
        keeps each TCP's current rotation (the hand turns once clear of the table). Returns the
        largest TCP distance to its tuck position (m).
        """
        worst = 0.0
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
            if keep_rotation:
                rot = self.cart[s][1] if s in self.cart else self.tcp(s)[1]
            worst = max(
                worst, self.move(s, self.base_to_world(local), rot, speed=speed, world_fixed=world_fixed)
            )
        return worst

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


class DriveToTarget(Leaf):
    """Plan to the parking pose for the first arm and drive there (arms tucked)."""

    def initialise(self) -> None:
        super().initialise()
        self.follower = None
        self.stalled = 0
        self.leg_checked = False

    def run(self) -> Status:
        ctx = self.ctx
        ctx.tuck()
        if self.follower is None:
            surface = surface_of(ctx.world, ctx.pose.position, lowest_z=ctx.pose.lowest_z)
            if surface is None:
                ctx.event("failed", "the object stands on no known surface (tipped over or fallen)")
                return self.fail("fallen")
            ctx.surface = surface
            if ctx.within_reach(ctx.pose.position):
                ctx.hold = ctx.base_pose
                return Status.SUCCESS  # already standing at it
            goal = self._park(surface)
            route = plan(ctx.grid, ctx.base_pose, goal, leg_clear=ctx.leg_clear)
            if route is None:
                ctx.event("failed", "no path to the parking pose")
                return self.fail("unreachable")
            self.follower = PathFollower(route[0], goal[2], grid=ctx.grid)
            ctx.hold = None
        pose, vel = ctx.base_pose, ctx.base_vel
        if not self.leg_checked and self.follower.on_last_leg(pose, vel):
            self.leg_checked = True
            self.follower = ctx.side_step(self.follower) or self.follower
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
        self.follower = None
        self.leg_checked = False
        if self.where == "end" and not self.ctx.lost:  # no recovery for an object already lost
            self.ctx.recoveries["other_pose"] += 1
            self.ctx.event("recovery", "other_pose")

    def run(self) -> Status:
        ctx = self.ctx
        ctx.tuck()
        if (lost := self.lost_object("carrying")) is not None:
            return lost
        if self.follower is None:
            if self.where == "side":
                goal = delivery_pose(ctx.world, ctx.held)
            else:
                goal = park_pose(ctx.world, "table", ctx.world.reach_zone.centre[:2], ctx.held)
            route = plan(ctx.grid, ctx.base_pose, goal, leg_clear=ctx.leg_clear)
            if route is None:
                return self.fail("unreachable")
            self.follower = PathFollower(route[0], goal[2], tolerance_m=0.01, grid=ctx.grid)
            ctx.hold = None
        pose, vel = ctx.base_pose, ctx.base_vel
        if not self.leg_checked and self.follower.on_last_leg(pose, vel):
            self.leg_checked = True
            self.follower = ctx.side_step(self.follower) or self.follower
        ctx.motion.base_velocity = self.follower.command(
            pose, ctx.base_cmd, ctx.world.control_dt, ctx.speed_scale()
        )
        if ctx.human is None and self.k % 10 == 0:
            ctx.human = ctx.perception.locate_human()  # looking while driving
        if self.follower.arrived(pose, vel):
            ctx.hold = self.follower.goal
            return Status.SUCCESS
        return Status.RUNNING


class PlaceObject(Leaf):
    """Find a free spot in the reach zone, lower the object upright onto it, open, lift away.

    ``vetted_only``: fail at once (arm still tucked) when no free spot passes the IK dry runs,
    so that the tree can try another delivery pose; otherwise the best-ranked spot is tried.
    """

    def __init__(self, name: str, ctx: FetchContext, vetted_only: bool = False) -> None:
        super().__init__(name, ctx)
        self.vetted_only = vetted_only

    def initialise(self) -> None:
        super().initialise()
        self.stage = "look"
        self.ctx.letting_go = False
        self.shifted = False
        self.looks_again = 0
        self.last_tick_s: float | None = None
        self.drive_back_k = 0
        self.posture_scale = PLACE_POSTURE_SCALES[0]
        self.anchor = None
        self.stage_k = 0
        self.clutter_top: float | None = None

    def _next(self, stage: str) -> None:
        self.stage, self.stage_k = stage, 0
        self.ctx.letting_go = stage == "release"
        self.errs: list[float] = []  # TCP distance to the stage's goal, per step
        self.heights: list[float] = []  # TCP height per step, the last 6 (the descent)
        self.direct = False

    def _hand_near(self, spots: RankedSpots, first: int = 10) -> bool:
        """Whether a human hand is within :data:`HAND_NEAR_SPOTS_M` (horizontally) of one of the
        ``first`` best-ranked ``spots`` (``free_spots``)."""
        if not len(spots):
            return False
        hands = self.ctx.human_hands()[:, :2]
        gaps = np.linalg.norm(spots.xy[:first, None, :] - hands[None, :, :], axis=-1)
        return bool(gaps.min() < HAND_NEAR_SPOTS_M)

    def _shift_goal(self, spots: RankedSpots) -> np.ndarray | None:
        """A base pose moved sideways in front of the best of ``spots`` (``free_spots`` of the
        current view), or None (no need / no room).

        The arm reaches far ahead poorly but the base can slide along the table edge: the target
        spot minimises forward distance + 0.25 x sideways distance from the arm's working point;
        the base moves by its sideways offset (at most :data:`SHIFT_MAX_M`) when that exceeds
        :data:`SHIFT_MIN_M`, keeping :data:`SHIFT_HUMAN_M` between its origin and the torso.
        """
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

    def _over_point(self, start: np.ndarray, spot: np.ndarray, offset: np.ndarray) -> np.ndarray:
        """The TCP waypoint (3,) out over the table on the way from ``start`` to ``spot``.

        60% of the way across, high enough for the held object's bottom to pass 4 cm over the
        tallest object seen on the table (and at least 5 cm above the spot), never higher than
        the carrying height: the arm reaches less far the higher the TCP (a fixed carrying
        height left far spots out of reach).
        """
        if self.clutter_top is None:
            self.clutter_top = self.ctx.perception.table_clutter_top(exclude=self.ctx.target)
        z = max(float(spot[2] + offset[2]) + 0.05, self.clutter_top + 0.04 + float(offset[2]))
        return np.array([*(start[:2] + 0.6 * (spot[:2] - start[:2])), min(z, float(start[2]))])

    def run(self) -> Status:
        ctx = self.ctx
        if self.stage == "look":
            self.side = ctx.held
        self._restart_after_pause()
        side = self.side
        self.stage_k += 1
        other = "l" if side == "r" else "r"
        ctx.tuck([other])
        if self.stage == "shift":
            return self._shift(side)
        if self.stage == "look" and (status := self._look(side)) is not None:
            return status  # else a spot was chosen: out over the table from this step on
        if (status := self._hold_or_drive_back(side, other)) is not None:
            return status
        ctx.motion.posture_scale = self.posture_scale
        rot = ctx.base_rot() @ ctx.carry_rot
        if self.stage in ("over", "above"):
            return self._over_above(side, rot)
        stage = {"down": self._down, "release": self._release, "away": self._away}.get(self.stage)
        return stage(side, rot) if stage is not None else Status.RUNNING

    def _restart_after_pause(self) -> None:
        """A stage of the arm's motion starts afresh when the tree was paused for the human."""
        now = float(self.ctx.world.data.time)
        if (
            self.last_tick_s is not None
            and now - self.last_tick_s > 1.5 * self.ctx.world.control_dt
            and self.stage in ("over", "above", "down")
        ):
            # The tree was paused while the robot yielded to the human (the arm backed off up to
            # 20 cm): the stage starts afresh, a descent from above again -- resumed at the
            # descent's 5 cm/s the arm ran out of its 4 s and the placement failed.
            self._next("above" if self.stage == "down" else self.stage)
        self.last_tick_s = now

    def _shift(self, side: str) -> Status:
        """Slide the base along the table edge to the shift goal, then look again."""
        ctx = self.ctx
        # Sideways along the table edge, arms tucked, slowly (the human is near).
        ctx.tuck([side])
        ctx.hold = None
        pose = ctx.base_pose
        ctx.motion.base_velocity = approach(
            self.shift_goal, pose, ctx.base_cmd, BASE_VELOCITY_LIMITS * 0.3, ctx.world.control_dt
        )
        there = np.linalg.norm(self.shift_goal[:2] - pose[:2]) < 0.01 and np.linalg.norm(ctx.base_vel) < 0.02
        if there or self.stage_k > 150:
            ctx.hold = ctx.base_pose
            self._next("look")
        return Status.RUNNING

    def _look(self, side: str) -> Status | None:
        """Look at the table, maybe shift, and choose a spot by IK dry runs; None once a spot is
        chosen (the stage is then "over")."""
        ctx = self.ctx
        ctx.tuck([side])
        if self.stage_k < 10:
            return Status.RUNNING
        # One look at the table (a head-camera render) serves the shift and the spot search.
        spots = ctx.free_spots(side, ctx.base_rot() @ ctx.grasp_offset)
        if not self.shifted:
            self.shifted = True
            goal = self._shift_goal(spots)
            if goal is not None:
                self.shift_goal = goal
                ctx.event(
                    "shift",
                    f"base {np.linalg.norm(goal[:2] - ctx.base_pose[:2]) * 100:.0f} cm along the table",
                )
                self._next("shift")
                return Status.RUNNING

        start = ctx.tcp(side)[0]
        # The object's turn about the vertical on the table is free: when the wrist would
        # run into a joint limit, an object held at its centre is set down turned. One held
        # off its centre (a mug by its handle, the rack by an end post) is not turned: it
        # swings in the pinch when the hand turns.
        # Nor is one held from the side (a round object taken from a shelf): turned, the
        # hand would have to reach around it.
        off_centre = np.linalg.norm(ctx.grasp_offset[:2]) > 0.02
        side_grasp = ctx.plan is not None and ctx.plan.kind == "side"
        turns = (0.0,) if off_centre or side_grasp else (0.0, np.pi, np.pi / 2, -np.pi / 2)
        chosen: dict[tuple[float, float], float] = {}

        def reachable(p: np.ndarray) -> bool:
            anchor = ctx.hold if ctx.hold is not None else ctx.base_pose
            kw = {
                "ignore_objects": ctx.target_objects,
                "base_cost": BASE_COST,
                "base_anchor": anchor,
                "posture_scale": self.posture_scale,
            }
            for turn in turns:
                spin = rot_z(turn)
                offset = ctx.base_rot() @ spin @ ctx.grasp_offset
                goal_rot = ctx.base_rot() @ spin @ ctx.carry_rot
                cause = "reached"
                for goal, tol in (
                    (self._over_point(start, p, offset), 0.02),
                    (p + offset + [0.0, 0.0, 0.05], 0.01),
                    (p + offset + [0.0, 0.0, 0.003], 0.006),
                ):
                    ctx.ik.sync(ctx.arm_setpoints())
                    ok, cause = ctx.ik.reachable({side: (goal, goal_rot)}, tolerance_m=tol, **kw)
                    if not ok:
                        break
                if cause == "reached":
                    chosen[(round(p[0], 4), round(p[1], 4))] = turn
                    return True
                if cause != "joint_limit":
                    return False  # out of reach whatever the turn
            return False

        for scale in PLACE_POSTURE_SCALES:  # the dry runs read self.posture_scale
            self.posture_scale = scale
            spot = ctx.spots.best(spots, reachable, tries=10)
            if chosen or spot is None:
                break
        if spot is None:
            ctx.event("failed", f"{side} arm: no free spot seen in the reach zone")
            return self.fail("unreachable")
        if self.vetted_only and not chosen:
            if self.looks_again < LOOK_AGAIN_TRIES and self._hand_near(spots):
                self.looks_again += 1
                ctx.event("look_again", f"{side} arm: a hand is next to the free spots; looking again")
                self._next("look")
                self.stage_k = 10 - round(LOOK_AGAIN_S / ctx.world.control_dt)
                return Status.RUNNING
            ctx.event("failed", f"{side} arm: no free spot in the reach zone is within reach from here")
            return self.fail("unreachable")
        self.spot = spot
        turn = chosen.get((round(spot[0], 4), round(spot[1], 4)), 0.0)
        if turn != 0.0:
            spin = rot_z(turn)
            ctx.carry_rot = spin @ ctx.carry_rot
            ctx.grasp_offset = spin @ ctx.grasp_offset
            ctx.event("turned", f"placing turned by {np.degrees(turn):.0f} deg (wrist joint limit)")
        # First out over the table at the carrying height (a held object clears a laptop's
        # lid), then down toward the spot.
        start = ctx.tcp(side)[0]
        offset = ctx.base_rot() @ ctx.grasp_offset  # the TCP above the spot for the object's origin
        self.above = spot + offset + np.array([0.0, 0.0, 0.05])
        self.down = spot + offset + np.array([0.0, 0.0, 0.003])
        self.over = self._over_point(start, spot, offset)
        self._next("over")
        return None

    def _hold_or_drive_back(self, side: str, other: str) -> Status | None:
        """The base's part: whole-body (anchored) while the arm moves over the table, driving back
        first if it backed away from the human; held while letting go. RUNNING while driving back."""
        ctx = self.ctx
        if self.stage in ("over", "above", "down"):
            # Whole-body placing: the base may shift (anchored) to extend the arm's reach.
            if self.anchor is None:
                self.anchor = ctx.hold if ctx.hold is not None else ctx.base_pose
            ctx.hold = None
            ctx.motion.base_velocity = None
            ctx.motion.base_cost = BASE_COST
            ctx.motion.base_anchor = self.anchor
            if ctx.guard.backed_away:
                # The base backed away from a human reaching in while it yielded: drive back to
                # the anchor, the hand holding where it is, then go on.
                if np.linalg.norm(ctx.base_pose[:2] - self.anchor[:2]) < 0.02 or self.drive_back_k > 150:
                    ctx.guard.returned()
                    self.drive_back_k = 0
                else:
                    self.drive_back_k += 1
                    self.stage_k = 0  # the stage's time starts once the base is back
                    ctx.motion.base_velocity = approach(
                        self.anchor,
                        ctx.base_pose,
                        ctx.base_cmd,
                        BASE_VELOCITY_LIMITS * 0.3,
                        ctx.world.control_dt,
                    )
                    if side not in ctx.cart:
                        # The yield's end cleared the straight-line setpoints: hold the hand
                        # where it is (with no target the arm went home, flinging a mug).
                        ctx.cart[side] = ctx.tcp(side)
                    ctx.motion.arm_targets[side] = ctx.cart[side]
                    self.errs = []
                    return Status.RUNNING
        elif ctx.hold is None:
            ctx.hold = ctx.base_pose
            ctx.reset_motion()
            ctx.tuck([other])
        return None

    def _over_above(self, side: str, rot: np.ndarray) -> Status:
        """Out over the table, then above the spot: straight lines, with their fallbacks."""
        ctx = self.ctx
        if (lost := self.lost_object("placing")) is not None:
            return lost
        goal = self.over if self.stage == "over" else self.above
        # An object held off its centre (a mug by its handle) turns in the pinch when the
        # hand accelerates: move it slowly.
        slow = 0.4 if np.linalg.norm(ctx.grasp_offset[:2]) > 0.02 else 1.0
        # Stuck on the straight line (the IK settles with the TCP short of it, a collision
        # limit in the way): hand the IK the end pose, as the dry run that vetted the spot did.
        err = ctx.move(
            side,
            goal,
            rot,
            speed=slow * (0.25 if self.stage == "over" else 0.15),
            world_fixed=not self.direct,
        )
        self.errs.append(err)
        stalled = len(self.errs) > 30 and self.errs[-31] - err < 0.005
        # The over point is only a waypoint in the air: stalled near it with every fallback
        # tried, the arm goes on toward the spot (it had stopped 21 mm from the 20 mm goal).
        exhausted = self.direct and self.posture_scale == PLACE_POSTURE_SCALES[-1]
        near_enough = self.stage == "over" and stalled and exhausted and err < OVER_STALL_OK_M
        if stalled and not self.direct:
            self.direct, self.errs = True, []
            ctx.event("direct", f"{side} arm: {self.stage} pose: the straight line stalled, going direct")
        elif stalled and self.posture_scale != PLACE_POSTURE_SCALES[-1]:
            self.posture_scale, self.errs = PLACE_POSTURE_SCALES[-1], []
            ctx.motion.posture_scale = self.posture_scale
            ctx.event("direct", f"{side} arm: {self.stage} pose: still stalled, posture weight lowered")
        if err < (0.02 if self.stage == "over" else 0.01) or near_enough:
            self._next("above" if self.stage == "over" else "down")
        elif self.stage_k > 180:
            ctx.event(
                "failed",
                f"{side} arm: placing at ({self.spot[0]:.2f}, {self.spot[1]:.2f}), {self.stage} pose "
                f"not reached ({err * 1e3:.0f} mm off)",
            )
            return self.fail("unreachable")
        return Status.RUNNING

    def _down(self, side: str, rot: np.ndarray) -> Status:
        """Lower the object onto the spot."""
        ctx = self.ctx
        # Lower until the object's bottom is 3 mm above the table (the grasp height is known).
        # Done when the object stands on the table: the TCP stops sinking (less than 1 mm in
        # 0.2 s) -- an object that sagged in the pinch touches down above the nominal height.
        err = ctx.move(side, self.down, rot, speed=0.05)
        z = float(ctx.tcp(side)[0][2])
        self.heights = [*self.heights[-5:], z]
        # (Only near the nominal height: after a yield the hand comes back from above.)
        resting = self.stage_k > 15 and len(self.heights) == 6 and self.heights[0] - z < 0.001 and err < 0.02
        if self.stage_k > 120 and err > 0.03:
            # Never let go away from the spot (a stuck arm let a can go 15 cm off, outside the
            # zone): keep it and fail, so that another delivery pose can be tried.
            ctx.event(
                "failed",
                f"{side} arm: placing at ({self.spot[0]:.2f}, {self.spot[1]:.2f}), down pose not reached "
                f"({err * 1e3:.0f} mm off)",
            )
            return self.fail("unreachable")
        if err < 0.003 or resting or self.stage_k > 120:
            ctx.cart[side] = (ctx.tcp(side)[0], rot)
            self.release_at = ctx.tcp(side)[0]
            self._next("release")
        return Status.RUNNING

    def _release(self, side: str, rot: np.ndarray) -> Status:
        """Open the hand where the object stands."""
        ctx = self.ctx
        ctx.move(side, self.release_at, rot, speed=0.05)
        ctx.motion.gripper[side] = GRIPPER_OPEN_M
        ctx.motion.ignore_objects = ctx.target_objects
        # Away only once the fingers have left the object (from a closed holding setpoint a
        # 45 mm grip took ~0.9 s to open, and a fixed 25 steps lifted or dragged cans and boxes
        # still in the pinch; see FetchContext.squeeze).
        width = OBJECTS[ctx.target].grasp_width_m or 0.0
        opened = ctx.opening(side) > 0.5 * width + RELEASE_GAP_M
        if (self.stage_k > 25 and opened) or self.stage_k > 60:
            ctx.held = None
            self._next("away")
        return Status.RUNNING

    def _away(self, side: str, rot: np.ndarray) -> Status:
        """Lift the open hand straight up; delivered."""
        ctx = self.ctx
        # Straight up out of the grasp first (open fingers around a mug's handle dragged
        # it along when they backed away diagonally), then the arm may tuck.
        ctx.motion.ignore_objects = ctx.target_objects
        up = self.release_at + np.array([0.0, 0.0, 0.12])
        err = ctx.move(side, up, rot, speed=0.15)
        if err < 0.02 or self.stage_k > 45:
            ctx.event("delivered", f"at ({self.spot[0]:.2f}, {self.spot[1]:.2f})", self.spot[:2])
            return Status.SUCCESS
        return Status.RUNNING


class Retreat(Leaf):
    """Arms home, then drive to the parking spot out of the human's way."""

    def initialise(self) -> None:
        super().initialise()
        self.follower = None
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
        if self.follower is None:
            ctx.hold = None
            route = plan(ctx.grid, ctx.base_pose, PARK_SPOT, leg_clear=ctx.leg_clear)
            if route is None:
                return Status.SUCCESS
            self.follower = PathFollower(
                route[0], PARK_SPOT[2], tolerance_m=0.05, tolerance_rad=0.05, grid=ctx.grid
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
            self.ctx.recoveries["regrasp"] += 1
            self.ctx.event("recovery", "regrasp")
            self.ctx.held = None
            self.ctx.lost = False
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
                children=[
                    grasp_with("GraspFirstArm", ctx, "first"),
                    grasp_with("GraspOtherArm", ctx, "other"),
                ],
            ),
        ],
    )
    get = py_trees.composites.Sequence("GetObject", memory=True, children=[approach, grasp])
    deliver = py_trees.composites.Sequence(
        "DeliverObject",
        memory=True,
        children=[
            SetPhase("Delivering", ctx, "deliver"),
            LocateHuman("LocateHuman", ctx, glance=True),
            py_trees.composites.Selector(
                "DeliverAtTable",
                memory=True,
                children=[
                    py_trees.composites.Sequence(
                        "FromTheSide",
                        memory=True,
                        children=[
                            DriveToHuman("DriveToHuman", ctx),
                            LocateHuman("LocateHumanAtTable", ctx),
                            PlaceObject("PlaceObject", ctx, vetted_only=True),
                        ],
                    ),
                    py_trees.composites.Sequence(
                        "FromTheEnd",
                        memory=True,
                        children=[
                            DriveToHuman("DriveToTableEnd", ctx, where="end"),
                            LocateHuman("LocateHumanAtTableEnd", ctx),
                            PlaceObject("PlaceObjectFromTheEnd", ctx),
                        ],
                    ),
                ],
            ),
            Retreat("Retreat", ctx),
        ],
    )
    if deliver_only:
        return Regrasp(
            "Regrasp", py_trees.composites.Sequence("Redeliver", memory=True, children=[deliver]), ctx, 0
        )
    fetch = py_trees.composites.Sequence("FetchAndDeliver", memory=True, children=[get, deliver])
    return Regrasp("Regrasp", fetch, ctx)

"""The state the fetch tree's behaviours share, and the motion they ask of the robot.

:class:`FetchContext` is one fetch's shared state (the target, its estimated pose, the arm
holding it, the grasp, the base pose held while manipulating) with the queries and motion
helpers every behaviour uses (perceived human, TCP moves along straight lines, tucking,
the straight base legs through ``legs``). The behaviours write a :class:`Motion` into it each
control step; the controller turns that into actuator commands through the whole-body IK.
:class:`RobotParts` is what the behaviours act through besides the world, handed in by the
controller (no reference back to it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import mink
import numpy as np

from hoi_assist_env.robot.delivery_spots import DeliverySpots, RankedSpots
from hoi_assist_env.robot.grasp import GraspPlan, object_height
from hoi_assist_env.robot.human_guard import HumanGuard
from hoi_assist_env.robot.human_watch import HumanWatch
from hoi_assist_env.robot.ik import WholeBodyIK
from hoi_assist_env.robot.legs import StraightLegs
from hoi_assist_env.robot.navigation import OccupancyGrid
from hoi_assist_env.robot.path_follower import approach
from hoi_assist_env.robot.perception import Perception
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.geometry import rot_z
from hoi_assist_env.world.objects import OBJECTS
from hoi_assist_env.world.yumi import BASE_VELOCITY_LIMITS, GRIPPER_OPEN_M, SIDES

#: TCP in the base frame when driving (m): just ahead of the chassis front, above furniture tops.
TUCK_TCP = {"r": np.array([0.40, -0.22, 1.05]), "l": np.array([0.40, 0.22, 1.05])}
#: Height (m) of a carried object's bottom above the table top: clears a laptop's open lid.
CARRY_CLEARANCE_M = 0.30
#: Finger setpoint (m) inside the opening while holding (see ``FetchContext.squeeze``).
GRIP_SQUEEZE_M = 0.006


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
        ik: the whole-body IK (dry runs).
        legs: furniture clearance of straight base legs, and the side step around furniture.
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
    legs: StraightLegs
    grid: OccupancyGrid
    spots: DeliverySpots
    guard: HumanGuard
    watch: HumanWatch
    recoveries: dict[str, int]
    log: Callable[[str, str | None, str, np.ndarray | None], None]
    base_cmd: Callable[[], np.ndarray]
    arm_setpoints: Callable[[], dict[str, np.ndarray]]


class FetchContext:
    """State shared by the tree's behaviours (one fetch at a time). See :mod:`hoi_assist_env.robot.controller`.

    Args:
        world: the world.
        parts: what the leaves act through (:class:`RobotParts`).
        first_arm: the arm tried first.
    """

    def __init__(self, world: World, parts: RobotParts, first_arm: str) -> None:
        self.world = world
        self.parts = parts
        self.perception, self.ik, self.grid, self.legs = parts.perception, parts.ik, parts.grid, parts.legs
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
        #: (set by :mod:`~hoi_assist_env.robot.behaviours.place`; a yield then finishes opening
        #: and goes straight up).
        self.letting_go = False
        #: Whether the fingers lost the target this attempt (set by ``Leaf.lost_object``,
        #: cleared by ``Regrasp``'s restart): one loss is one ``dropped`` event.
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
        """A point (3,) in the base frame (origin on the floor under the base) to world metres."""
        b = self.base_pose
        return np.array([b[0], b[1], 0.0]) + self.base_rot() @ p

    def world_to_base(self, p: np.ndarray) -> np.ndarray:
        """A world point (3,) to the base frame: the inverse of :meth:`base_to_world`."""
        b = self.base_pose
        return self.base_rot().T @ (np.asarray(p) - np.array([b[0], b[1], 0.0]))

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

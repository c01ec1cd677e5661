"""Whole-body differential IK for the mobile YuMi with mink, on a robot-only model
(:mod:`~hoi_assist_env.robot.ik.model`: the robot, the furniture, the perceived human's capsules
and the objects' geoms).

One solve per control step (1/30 s; the controller skips it while the arms rest at home with
nobody near, when its answer would be zero): a frame task on the active gripper's TCP site, a posture
task toward the home pose (base dofs weighted so the base moves only where that helps), mink's
configuration limits (joint ranges), velocity limits (the published arm limits, base
``BASE_VELOCITY_LIMITS`` scaled down near the human) and three collision-avoidance limits:
robot-human (``clearance_m``, default 0.15 m), robot-furniture/objects (1 cm) and arm-self
(1 cm), each passing the QP only the rows of pairs within its detection distance. The solution
is the velocity in the robot's tangent space, in the world frame for the base
(x, y, yaw rates) and rad/s per arm joint (kinematic order).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mink
import numpy as np

from hoi_assist_env.robot.ik.clearance import IKClearance
from hoi_assist_env.robot.ik.dry_run import dry_run
from hoi_assist_env.robot.ik.limits import (
    HUMAN_PUSH_SPEED_MPS,
    ActiveRowsCollisionLimit,
    build_collision_limits,
)
from hoi_assist_env.robot.ik.model import HUMAN_MARGIN_M, build_ik_model
from hoi_assist_env.robot.ik.scene import IKScene
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.yumi import (
    ARM_JOINTS,
    ARM_VELOCITY_LIMITS,
    BASE_JOINTS,
    BASE_VELOCITY_LIMITS,
    SIDES,
    TCP_SITES,
)

#: Factor on the base velocity limits when the IK moves the base (whole-body reaching).
REACH_BASE_SPEED = 0.2


@dataclass(frozen=True)
class IKResult:
    """One IK step.

    Attributes:
        base_velocity: (3,) world-frame base rates (vx, vy m/s; yaw rate rad/s).
        arm_velocity: per side, (7,) joint rates (rad/s), kinematic order.
        position_error_m: distance between the active TCP and its target before the step.
        rotation_error_rad: angle between the active TCP frame and its target before the step.
        solve_time_s: wall time of the solve.
        feasible: False when the QP had no solution (then all velocities are zero).
    """

    base_velocity: np.ndarray
    arm_velocity: dict[str, np.ndarray]
    position_error_m: float
    rotation_error_rad: float
    solve_time_s: float
    feasible: bool


class WholeBodyIK:
    """mink IK on a robot-only model mirroring ``world``'s robot, furniture, human and objects.

    Args:
        world: the world whose robot is solved for (its furniture is copied once; the human's and
            objects' poses are read from ``world.data`` at every :meth:`solve`).
        clearance_m: minimum distance between any robot geom and any human geom (m).
        dt: the control period (s) the velocities are computed for.
    """

    def __init__(self, world: World, clearance_m: float = 0.15, dt: float | None = None) -> None:
        if clearance_m < 0:
            raise ValueError(f"clearance_m must be >= 0, got {clearance_m}")
        self.world = world
        self.clearance_m = float(clearance_m)
        self.dt = world.control_dt if dt is None else float(dt)
        km = build_ik_model(world)
        #: the IK model and its ids (:class:`~hoi_assist_env.robot.ik.model.IKModel`)
        self.ik_model = km
        self.model = m = km.model
        self.configuration = mink.Configuration(m)
        self._human_ik_geoms = km.human_geoms
        #: what the IK keeps clear of (objects, the perceived human, the held object)
        self.scene = IKScene(km, world)
        # qpos addresses: world <-> IK model.
        self._ik_qpos, self._ik_dof, self._world_qpos = km.ik_qpos, km.ik_dof, km.world_qpos
        self._base_dof = self._ik_dof[:3]
        self._arm_dof = {s: self._ik_dof[3 + 7 * k : 10 + 7 * k] for k, s in enumerate(SIDES)}
        self._lo, self._hi, self._home = km.lo, km.hi, km.home
        self._arm_geoms = km.arm_geoms
        self._object_ik_geoms = km.object_geoms
        self.tasks = {
            s: mink.FrameTask(TCP_SITES[s], "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3)
            for s in SIDES
        }
        self._posture_cost = np.full(m.nv, 0.02)
        self.posture = mink.PostureTask(m, cost=self._posture_cost)
        self.config_limit = mink.ConfigurationLimit(m, min_distance_from_limits=0.02)
        # One velocity limit over the arms' dofs (right, left) and the base's, its bounds
        # rewritten per solve (building mink's VelocityLimit every step cost ~0.3 ms of a ~2 ms
        # solve).
        self._arm_velocity_limits = np.concatenate(
            [np.asarray(ARM_VELOCITY_LIMITS, dtype=float)] * len(SIDES)
        )
        names = [n for s in SIDES for n in ARM_JOINTS[s]] + list(BASE_JOINTS)
        self.velocity_limit = mink.VelocityLimit(m, {n: 1.0 for n in names})

        limits = build_collision_limits(km, self.clearance_m)
        self.held_limits, self.human_limit = limits.held, limits.human
        self.furniture_limit, self.self_limit = limits.furniture, limits.arms
        self._finger_pairs = limits.finger_pairs
        #: Whether the finger pairs get the extra distance (the controller sets it while the
        #: human's arms are active near the robot; a still human is kept at the plain clearance).
        self.finger_margin = False
        # Pairs of :meth:`furniture_clearance`: the furniture limit's, without furniture lying
        # wholly below the chassis' ground clearance (the tripod's foot).
        pairs = np.asarray(self.furniture_limit.geom_id_pairs, dtype=np.int64).reshape(-1, 2)
        sweep = pairs[~np.isin(pairs, km.low_furniture).any(axis=1)]
        human = self._human_ik_geoms.tolist()
        human_pairs = np.array([(r, h) for r in km.robot_geoms for h in human], dtype=np.int64)
        #: distance queries (perceived human, furniture along a straight leg)
        self.clearance = IKClearance(
            km, self.scene, world, human_pairs, sweep, self.furniture_limit.collision_detection_distance
        )
        self._object_limits: dict[tuple[str, tuple[str, ...]], ActiveRowsCollisionLimit] = {}
        self.solve_times: list[float] = []

    # ------------------------------------------------------------------ state
    def sync(self, arm_setpoints: dict[str, np.ndarray] | None = None) -> None:
        """Copy the robot's joint state and the human's and objects' poses from the world.

        ``arm_setpoints`` (per side, (7,) rad) replaces the measured arm angles (the servo
        setpoints are what the IK integrates; the servos track them).
        """
        wd = self.world.data
        q = self.configuration.q.copy()
        q[self._ik_qpos] = wd.qpos[self._world_qpos]
        if arm_setpoints is not None:
            for k, s in enumerate(SIDES):
                if s in arm_setpoints:
                    q[self._ik_qpos[3 + 7 * k : 10 + 7 * k]] = arm_setpoints[s]
        q[self._ik_qpos[3:]] = np.clip(q[self._ik_qpos[3:]], self._lo[3:], self._hi[3:])
        extra = self.human_limit.pair_extra
        extra[:] = 0.0
        for s in SIDES if self.finger_margin else ():
            opening = float(np.max(wd.qpos[self.world.index.gripper_qpos[s]]))
            extra[self._finger_pairs[s]] = max(opening, 0.0)
        self.scene.pose(self.configuration.data)
        self.configuration.update(q)

    def set_human(self, ends: np.ndarray) -> None:
        """The perceived body from the next :meth:`sync` on (:meth:`IKScene.set_human`)."""
        self.scene.set_human(ends)

    def human_clearance(self, limit: float = 1.0) -> tuple[float, int, np.ndarray, np.ndarray]:
        """Smallest distance (m, capped at ``limit``) between the robot as measured now and the
        perceived human: (distance, capsule index or -1, unit normal (3,) from the human toward
        the robot, per-capsule bounding-sphere gaps (C,) m); see :meth:`IKClearance.human`."""
        return self.clearance.human(limit)

    def hold(self, side: str | None, obj: str | None) -> None:
        """Tell the IK that ``side`` holds ``obj`` (None, None: nothing held) from the next
        :meth:`sync` on (:meth:`IKScene.hold`): the held object then keeps
        :data:`HELD_CLEARANCE_M` from the arms, the other arm and the base."""
        self.scene.hold(side, obj)

    @property
    def held(self) -> tuple[str, str] | None:
        """(side, object) the robot holds, or None."""
        return self.scene.held

    def set_clearance(self, clearance_m: float) -> None:
        """Change the robot-human clearance (m) the IK keeps from the next solve on.

        The controller widens it while the human moves near the robot; pairs inside the new
        clearance are pushed apart (:class:`SeparatingLimit`).
        """
        if clearance_m < 0:
            raise ValueError(f"clearance_m must be >= 0, got {clearance_m}")
        self.human_limit.minimum_distance_from_collisions = float(clearance_m) + HUMAN_MARGIN_M

    def tcp_pose(self, side: str) -> mink.SE3:
        """The TCP of ``side`` in the IK model's current configuration (world frame)."""
        return self.configuration.get_transform_frame_to_world(TCP_SITES[side], "site")

    def min_human_distance(self) -> float:
        """Smallest distance (m, capped at 1 m) between any robot geom and any human geom in the
        IK model's configuration now."""
        return self.clearance.human_now(self.configuration.data)

    def furniture_clearance(self, base_poses: np.ndarray) -> np.ndarray:
        """Per base pose, the smallest distance (m) between the robot and the furniture.

        ``base_poses``: (N, 3) world x, y (m), yaw (rad). The arms stand as at the last
        :meth:`sync`; the pairs are the furniture limit's (arms without finger pads, chassis
        and torso against the furniture; a held object is not part of the robot here), less
        furniture wholly below the chassis' ground clearance, which the base drives over.
        Distances are capped at the limit's detection distance (0.08 m) and negative where
        geoms overlap. Returns (N,); the IK configuration is restored.
        """
        return self.clearance.furniture(self.configuration, base_poses)

    def _object_limit(self, ignore: tuple[str, ...], side: str) -> ActiveRowsCollisionLimit | None:
        """The ``side`` arm -- and the object it holds, through its stand-ins -- against every
        object but ``ignore`` and the held one (1 cm kept, rows from 6 cm)."""
        held = self.held[1] if self.held is not None and self.held[0] == side else None
        key = (side, tuple(sorted(ignore)), held)
        if key not in self._object_limits:
            skip = set(ignore) | {held}
            others = [g for n, gs in self._object_ik_geoms.items() if n not in skip for g in gs]
            if not others:
                return None
            near = list(self._arm_geoms[side])
            if held is not None:
                near += list(self.ik_model.held_proxy[side].values())
            self._object_limits[key] = ActiveRowsCollisionLimit(
                self.model,
                [(near, others)],
                minimum_distance_from_collisions=0.01,
                collision_detection_distance=0.06,
            )
        return self._object_limits[key]

    # ------------------------------------------------------------------ solve
    def solve(
        self,
        targets: dict[str, tuple[np.ndarray, np.ndarray]],
        base_cost: float = 1.0,
        base_speed_scale: float = 1.0,
        ignore_objects: tuple[str, ...] = (),
        orientation_cost: float = 0.5,
        arm_speed_scale: float = 1.0,
        furniture: bool = True,
        base_anchor: np.ndarray | None = None,
        posture_scale: float = 1.0,
    ) -> IKResult:
        """One differential IK step toward ``targets`` from the last :meth:`sync`.

        Args:
            targets: per side, (position (3,), rotation (3, 3)) of the TCP in the world. Arms
                without a target follow the posture task to their home pose.
            base_cost: posture weight of the base dofs relative to the arms' (large: the base
                stays; ``inf`` freezes it).
            base_speed_scale: factor (0..1] on the base velocity limits (slow near the human).
            ignore_objects: objects the active gripper may touch (the target, the held object).
            orientation_cost: weight of the TCP orientation error (position weight 1).
            arm_speed_scale: factor (0..1] on the arm velocity limits.
            furniture: whether furniture avoidance is active.
            base_anchor: (3,) base pose (x, y, yaw) the posture task pulls the base back to
                (default: where it is, i.e. only its velocity is penalised). The yaw costs ten
                times more than the translation: turning the chassis near furniture sweeps far.
            posture_scale: factor on the posture weight of the arms that have a target. The home
                pose bends the wrist close to its pitch limit, so a firm pull toward it holds a
                far-reaching arm against that limit (placing from the carrying pose stalled
                there); 0.1 lets the frame task unbend it.
        """
        start = time.perf_counter()
        tasks, pos_err, rot_err = self._frame_tasks(targets, orientation_cost)
        frozen_base = not np.isfinite(base_cost)
        tasks.append(self._posture_task(targets, base_cost, base_anchor, posture_scale))
        limits = self._limits(
            list(targets), frozen_base, base_speed_scale, arm_speed_scale, furniture, ignore_objects
        )
        v, feasible = self._solve_qp(tasks, limits)
        if frozen_base:
            v[self._base_dof] = 0.0
        elapsed = time.perf_counter() - start
        self.solve_times.append(elapsed)
        return IKResult(
            base_velocity=v[self._base_dof].copy(),
            arm_velocity={s: v[self._arm_dof[s]].copy() for s in SIDES},
            position_error_m=pos_err,
            rotation_error_rad=rot_err,
            solve_time_s=elapsed,
            feasible=feasible,
        )

    def _solve_qp(self, tasks: list, limits: list) -> tuple[np.ndarray, bool]:
        """(nv,) velocity of mink's QP over ``tasks`` and ``limits``, and whether one was found.

        Cornered -- the separation demanded of pairs inside the clearance cannot be met -- it
        retries only forbidding them to close in further (mink's damper); failing that, zeros.
        """
        cfg = self.configuration
        try:
            return mink.solve_ik(cfg, tasks, self.dt, "daqp", damping=1e-3, limits=limits), True
        except mink.NoSolutionFound:
            self.human_limit.push_speed = 0.0
            try:
                return mink.solve_ik(cfg, tasks, self.dt, "daqp", damping=1e-3, limits=limits), True
            except mink.NoSolutionFound:
                return np.zeros(self.model.nv), False
            finally:
                self.human_limit.push_speed = HUMAN_PUSH_SPEED_MPS

    def _frame_tasks(
        self, targets: dict[str, tuple[np.ndarray, np.ndarray]], orientation_cost: float
    ) -> tuple[list, float, float]:
        """The TCP frame tasks of ``targets``, and the largest position (m) and rotation (rad)
        errors of the TCPs before the step."""
        tasks: list = []
        pos_err, rot_err = 0.0, 0.0
        for side, (pos, rot) in targets.items():
            task = self.tasks[side]
            task.set_orientation_cost(orientation_cost)
            target = mink.SE3.from_rotation_and_translation(
                mink.SO3.from_matrix(np.asarray(rot)), np.asarray(pos)
            )
            task.set_target(target)
            tasks.append(task)
            current = self.tcp_pose(side)
            pos_err = max(pos_err, float(np.linalg.norm(current.translation() - pos)))
            rel = current.rotation().inverse() @ target.rotation()
            rot_err = max(rot_err, float(np.linalg.norm(rel.log())))
        return tasks, pos_err, rot_err

    def _posture_task(
        self,
        targets: dict[str, tuple[np.ndarray, np.ndarray]],
        base_cost: float,
        base_anchor: np.ndarray | None,
        posture_scale: float,
    ) -> mink.PostureTask:
        """The posture task toward home: idle arms firmly, the base by ``base_cost`` (frozen when
        infinite) pulled to ``base_anchor``, the arms with a target scaled by ``posture_scale``."""
        cost = self._posture_cost.copy()
        frozen_base = not np.isfinite(base_cost)
        cost[self._base_dof] = 0.0 if frozen_base else 0.02 * base_cost * np.array([1.0, 1.0, 10.0])
        for s in SIDES:
            if s not in targets:
                cost[self._arm_dof[s]] = 1.0  # idle arm: back home firmly
            elif posture_scale != 1.0:
                cost[self._arm_dof[s]] *= posture_scale
        self.posture.cost[:] = cost
        target_q = self.configuration.q.copy()
        target_q[self._ik_qpos[3:]] = self._home[self._ik_qpos[3:]]
        if base_anchor is not None:
            anchor = np.asarray(base_anchor, dtype=float).copy()
            yaw = target_q[self._ik_qpos[2]]
            anchor[2] = yaw + (anchor[2] - yaw + np.pi) % (2.0 * np.pi) - np.pi  # same branch as q
            target_q[self._ik_qpos[:3]] = anchor
        self.posture.set_target(target_q)
        return self.posture

    def _limits(
        self,
        active: list[str],
        frozen_base: bool,
        base_speed_scale: float,
        arm_speed_scale: float,
        furniture: bool,
        ignore_objects: tuple[str, ...],
    ) -> list:
        """The step's limits: joint ranges, velocities (scaled), human, self, furniture, the
        ``active`` arms' objects (less ``ignore_objects``) and the held object."""
        arm_limits = self._arm_velocity_limits
        if arm_speed_scale != 1.0:
            arm_limits = arm_limits * arm_speed_scale
        base_limits = [
            1e-6 if frozen_base else float(v) * base_speed_scale * REACH_BASE_SPEED
            for v in BASE_VELOCITY_LIMITS
        ]
        self.velocity_limit.limit = np.concatenate([arm_limits, base_limits])
        limits = [self.config_limit, self.velocity_limit, self.human_limit, self.self_limit]
        if furniture:
            limits.append(self.furniture_limit)
        for side in active:
            obj_limit = self._object_limit(ignore_objects, side)
            if obj_limit is not None:
                limits.append(obj_limit)
        if self.held is not None:
            limits.append(self.held_limits[self.held[0]])
        return limits

    #: Dry run from the last :meth:`sync`: can the arms reach ``targets``? ``(ok, cause)``
    #: (:func:`~hoi_assist_env.robot.ik.dry_run.dry_run`, with this IK as its first argument).
    reachable = dry_run

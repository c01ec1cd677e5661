"""Whole-body differential IK for the mobile YuMi with mink, on a robot-only model.

Solving on the full world (106 dofs: objects' free joints and the avatar) costs ~5 ms per
step even with everything but the robot frozen; the robot alone has 17 dofs (planar base, two
7-DoF arms; the fingers are driven directly, not by IK). :class:`WholeBodyIK` therefore builds a
small IK model from ``assets/mobile_yumi.xml`` and adds what the robot must keep away from:

- the room's furniture (table, counter, shelf, tripod, chair, walls) as static geoms copied
  from the world at their world poses;
- the human as the robot perceives them: one capsule per :data:`~hoi_assist_env.robot.human_model.BODY_CAPSULES`
  entry, a mocap body posed from the perceived skeleton before every solve (:meth:`WholeBodyIK.set_human`;
  the human moves, and the clearance must hold against where they are seen now);
- the objects' collision geoms, also as mocap bodies, so the gripper does not sweep through the
  neighbours of its target (the target and a held object are left out of those pairs).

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
import mujoco
import numpy as np

from hoi_assist_env.robot.human_model import BODY_CAPSULES, MOVING_CAPSULES
from hoi_assist_env.robot.ik_limits import HUMAN_PUSH_SPEED_MPS, ActiveRowsCollisionLimit, SeparatingLimit
from hoi_assist_env.robot.navigation import footprint
from hoi_assist_env.world.assets import ROBOT_XML, asset_path
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.collision import CONAFFINITY, FURNITURE, HUMAN, OBJECT, ROBOT
from hoi_assist_env.world.yumi import (
    ARM_JOINTS,
    ARM_VELOCITY_LIMITS,
    BASE_JOINTS,
    BASE_VELOCITY_LIMITS,
    GRIPPER_JOINTS,
    HOME_POSE,
    SIDES,
    TCP_SITES,
)

#: Margin (m) added to the human clearance inside the IK: the damper's linearisation error and
#: the fingers, fixed closed in the IK model, open up to 25 mm.
HUMAN_MARGIN_M = 0.005
#: Longest half-length (m) of a perceived body capsule (the torso-to-hip bones are ~0.25 m long).
HUMAN_CAPSULE_MAX_HALF_M = 0.3
#: Factor on the base velocity limits when the IK moves the base (whole-body reaching).
REACH_BASE_SPEED = 0.2
#: Robot bodies a held object keeps :data:`HELD_CLEARANCE_M` from (:meth:`WholeBodyIK.hold`): the
#: holding arm's links 2-5, the other arm and gripper, the chassis and torso -- not the holding
#: wrist (links 6, 7) and gripper, which hold it. Left out, the elbow, the upper arm and the
#: other arm swung into a held mug and a biscuit box and pushed them out of the pinch (to the
#: floor, where nothing picks them up again: the human waited until the time limit).
HELD_CLEAR_OF = ("yumi_link_2", "yumi_link_3", "yumi_link_4", "yumi_link_5")
HELD_CLEARANCE_M = 0.01
#: Bodies of the arm the IK keeps away from obstacles, by prefix (links 2..7 and the gripper).
_ARM_BODIES = (
    "yumi_link_2",
    "yumi_link_3",
    "yumi_link_4",
    "yumi_link_5",
    "yumi_link_6",
    "yumi_link_7",
    "gripper",
)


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


#: A dry run (:meth:`WholeBodyIK.reachable`) gives up once it has run this many iterations and
#: the last :data:`DRY_RUN_STALL_WINDOW` bettered neither its best position error by
#: :data:`DRY_RUN_STALL_M` nor its best rotation error by :data:`DRY_RUN_STALL_RAD`. Failing
#: runs settle within ~25 iterations and then sit still or circle (a collision or joint limit in
#: the way); running them to 150 iterations made a refused placement cost seconds of compute.
DRY_RUN_MIN_ITERATIONS = 30
DRY_RUN_STALL_WINDOW = 15
DRY_RUN_STALL_M = 0.001
DRY_RUN_STALL_RAD = 0.01


def _stalled(errors: list[tuple[float, float]]) -> bool:
    """Whether the last :data:`DRY_RUN_STALL_WINDOW` of ``errors`` ((position m, rotation rad)
    per iteration) bettered neither best-so-far error by the stall thresholds."""
    if len(errors) <= DRY_RUN_STALL_WINDOW:
        return False
    best = np.min(errors[:-DRY_RUN_STALL_WINDOW], axis=0)
    recent = np.min(errors[-DRY_RUN_STALL_WINDOW:], axis=0)
    return bool(best[0] - recent[0] < DRY_RUN_STALL_M and best[1] - recent[1] < DRY_RUN_STALL_RAD)


def _robot_spec() -> mujoco.MjSpec:
    """The robot MJCF without actuators, tendons, equalities and finger joints."""
    spec = mujoco.MjSpec.from_file(str(asset_path(ROBOT_XML)))
    for act in list(spec.actuators):
        spec.delete(act)
    for eq in list(spec.equalities):
        spec.delete(eq)
    for ten in list(spec.tendons):
        spec.delete(ten)
    for side in SIDES:
        for name in GRIPPER_JOINTS[side]:
            spec.delete(spec.joint(name))
    return spec


#: Shapes the fetchable objects' geoms have (the held object's stand-ins, :meth:`WholeBodyIK.hold`),
#: and where an unused stand-in waits (gripper frame, m: 100 m off, beyond every detection distance).
_HELD_SHAPES = (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE)
_PARKED = np.array([0.0, 0.0, -100.0])


def _held_clear_geoms(model: mujoco.MjModel, robot_geoms: list[int], side: str) -> list[int]:
    """Robot geoms an object held by ``side`` keeps clear of: that arm's :data:`HELD_CLEAR_OF`
    links and the other arm's links and gripper, by body name (``yumi_link_3_r``, ``gripper_l_base``)."""
    other = "l" if side == "r" else "r"

    def clear(body: str) -> bool:
        own = body.startswith(HELD_CLEAR_OF) and body.endswith(f"_{side}")
        return (
            own
            or (body.startswith("yumi_link_") and body.endswith(f"_{other}"))
            or body.startswith(f"gripper_{other}_")
        )

    return [g for g in robot_geoms if clear(model.body(model.geom_bodyid[g]).name)]


def _mat_to_quat(mat: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.asarray(mat, dtype=float).reshape(9))
    return quat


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
        wm, wd = world.model, world.data
        spec = _robot_spec()
        spec.compiler.degree = False
        # Furniture: geoms at their world poses, on one mocap body that stays at the origin (a
        # mocap body is its own weld, so mink pairs it with the base, a child of the world).
        furniture_body = spec.worldbody.add_body()
        furniture_body.name = "ik_furniture"
        furniture_body.mocap = True
        low_furniture = []  # wholly below the chassis' ground clearance: the base drives over it
        for g in range(wm.ngeom):
            if wm.geom_contype[g] != FURNITURE or int(wm.geom_type[g]) == int(mujoco.mjtGeom.mjGEOM_PLANE):
                continue
            geom = furniture_body.add_geom()
            geom.name = f"ik_furniture_{g}"
            geom.type = mujoco.mjtGeom(wm.geom_type[g])
            geom.size = wm.geom_size[g].copy()
            geom.pos = wd.geom_xpos[g].copy()
            geom.quat = _mat_to_quat(wd.geom_xmat[g])
            geom.contype, geom.conaffinity = FURNITURE, CONAFFINITY[FURNITURE]
            if footprint(wm, wd, g) is None:  # the navigation grid's rule
                low_furniture.append(geom.name)
        # The perceived human: one capsule per body part, a mocap body each (set_human).
        for k, (_, _, radius, _, _) in enumerate(BODY_CAPSULES):
            body = spec.worldbody.add_body()
            body.name = f"ik_human_{k}"
            body.mocap = True
            geom = body.add_geom()
            geom.name = f"ik_human_geom_{k}"
            geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
            geom.size = [radius, HUMAN_CAPSULE_MAX_HALF_M, 0.0]  # the bounds for any bone
            geom.contype, geom.conaffinity = HUMAN, ROBOT  # only the robot
        # Object geoms: one mocap body each, posed from the world before every solve.
        self._object_geoms = np.flatnonzero((world.index.geom_object >= 0) & (wm.geom_contype == OBJECT))
        self._mirrored = self._object_geoms
        for g in self._mirrored:
            body = spec.worldbody.add_body()
            body.name = f"ik_mirror_{g}"
            body.mocap = True
            geom = body.add_geom()
            geom.name = f"ik_mirror_geom_{g}"
            geom.type = mujoco.mjtGeom(wm.geom_type[g])
            geom.size = wm.geom_size[g].copy()
            geom.contype = int(wm.geom_contype[g])
            geom.conaffinity = ROBOT  # only the robot
        # On each gripper, one geom per shape the objects are made of, standing for the held
        # object's largest geom (placed and sized by :meth:`sync`; the others parked 100 m off):
        # it moves with the hand in the IK model, so the limit keeping it off the arms sees the
        # hand's motion.
        for side in SIDES:
            for kind in _HELD_SHAPES:
                geom = spec.body(f"gripper_{side}_base").add_geom()
                geom.name = f"ik_held_{side}_{int(kind)}"
                geom.type = kind
                geom.size = [0.01, 0.01, 0.01]
                geom.pos = _PARKED
                geom.contype, geom.conaffinity = OBJECT, ROBOT
                geom.rgba = [0.0, 0.0, 0.0, 0.0]
        self.model = spec.compile()
        m = self.model
        self.configuration = mink.Configuration(m)
        self._furniture_mocap = m.body("ik_furniture").mocapid[0]
        self._mocap = np.array([m.body(f"ik_mirror_{g}").mocapid[0] for g in self._mirrored], dtype=np.int64)
        self._mirror_ik_geom = {int(g): m.geom(f"ik_mirror_geom_{g}").id for g in self._mirrored}
        self._human_mocap = np.array([m.body(f"ik_human_{k}").mocapid[0] for k in range(len(BODY_CAPSULES))])
        self._human_ik_geoms = np.array([m.geom(f"ik_human_geom_{k}").id for k in range(len(BODY_CAPSULES))])
        #: the perceived body's capsules: ends (C, 2, 3) world metres (set_human)
        self._human_ends = np.tile(_PARKED, (len(BODY_CAPSULES), 2, 1))
        self._measured = mujoco.MjData(m)  # the robot as measured, for human_clearance
        # qpos addresses: world <-> IK model.
        names = list(BASE_JOINTS) + [n for s in SIDES for n in ARM_JOINTS[s]]
        self._ik_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in names], dtype=np.int64)
        self._ik_dof = np.array([m.jnt_dofadr[m.joint(n).id] for n in names], dtype=np.int64)
        self._world_qpos = np.array([wm.jnt_qposadr[wm.joint(n).id] for n in names], dtype=np.int64)
        self._base_dof = self._ik_dof[:3]
        self._arm_dof = {s: self._ik_dof[3 + 7 * k : 10 + 7 * k] for k, s in enumerate(SIDES)}
        self._lo = m.jnt_range[[m.joint(n).id for n in names], 0]
        self._hi = m.jnt_range[[m.joint(n).id for n in names], 1]

        self.tasks = {
            s: mink.FrameTask(TCP_SITES[s], "site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3)
            for s in SIDES
        }
        self._posture_cost = np.full(m.nv, 0.02)
        self.posture = mink.PostureTask(m, cost=self._posture_cost)
        home = np.zeros(m.nq)
        for s in SIDES:
            home[self._ik_qpos[3 + 7 * SIDES.index(s) : 10 + 7 * SIDES.index(s)]] = HOME_POSE[s]
        self._home = home
        self.config_limit = mink.ConfigurationLimit(m, min_distance_from_limits=0.02)
        # One velocity limit over the arms' dofs (right, left) and the base's, its bounds
        # rewritten per solve (building mink's VelocityLimit every step cost ~0.3 ms of a ~2 ms
        # solve).
        self._arm_velocity_limits = np.concatenate(
            [np.asarray(ARM_VELOCITY_LIMITS, dtype=float)] * len(SIDES)
        )
        names = [n for s in SIDES for n in ARM_JOINTS[s]] + list(BASE_JOINTS)
        self.velocity_limit = mink.VelocityLimit(m, {n: 1.0 for n in names})

        def geoms_of(prefixes: tuple[str, ...], side: str | None = None) -> list[int]:
            out = []
            for g in range(m.ngeom):
                body = m.body(m.geom_bodyid[g]).name
                if m.geom_contype[g] != ROBOT:
                    continue
                if any(body.startswith(p) for p in prefixes) and (side is None or body.endswith(f"_{side}")):
                    out.append(g)
                elif side is not None and body.startswith(f"gripper_{side}"):
                    out.append(g)
            return sorted(set(out))

        robot_all = [g for g in range(m.ngeom) if m.geom_contype[g] == ROBOT]
        base_geoms = [g for g in robot_all if m.body(m.geom_bodyid[g]).name in ("mobile_base", "yumi_body")]
        furniture = [g for g in range(m.ngeom) if m.geom_contype[g] == FURNITURE]
        human = self._human_ik_geoms.tolist()
        self._arm_geoms = {s: geoms_of(_ARM_BODIES, s) for s in SIDES}
        self._held_proxy = {
            s: {int(k): m.geom(f"ik_held_{s}_{int(k)}").id for k in _HELD_SHAPES} for s in SIDES
        }
        for proxies in self._held_proxy.values():  # posed per sync: never "in the body's frame"
            m.geom_sameframe[list(proxies.values())] = 0
        self._held_gripper = {s: wm.body(f"gripper_{s}_base").id for s in SIDES}
        # Per object, the world geom its stand-in copies: its largest (by bounding radius).
        index = world.index
        self._held_geom = {}
        for k, name in enumerate(index.object_names):
            geoms = self._object_geoms[index.geom_object[self._object_geoms] == k]
            if geoms.size:
                self._held_geom[name] = int(geoms[np.argmax(wm.geom_rbound[geoms])])
        # mink's broadphase keeps each pair's bounding-sphere sum from when the limit is built: the
        # stand-ins get the largest held geom's bounding radius now and keep it (a stand-in sized
        # 1 cm when the limit was built had its pairs culled while it stood for a 12 cm box).
        largest = max(float(wm.geom_rbound[g]) for g in self._held_geom.values()) if self._held_geom else 0.0
        for proxies in self._held_proxy.values():
            m.geom_rbound[list(proxies.values())] = largest
        self.held_limits = {
            s: ActiveRowsCollisionLimit(
                m,
                [
                    (
                        list(self._held_proxy[s].values()),
                        _held_clear_geoms(m, robot_all, s) + base_geoms,
                    )
                ],
                minimum_distance_from_collisions=HELD_CLEARANCE_M,
                collision_detection_distance=0.06,
            )
            for s in SIDES
        }
        #: (side, object) the robot holds, or None (:meth:`hold`).
        self.held: tuple[str, str] | None = None
        # Pads may touch the target object and come close to the surface it rests on.
        self._arm_no_pads = {
            s: [g for g in self._arm_geoms[s] if "finger" not in m.body(m.geom_bodyid[g]).name] for s in SIDES
        }
        # The velocity damper acts on a linearised distance: a margin and a gentler gain
        # keep the true distance above the clearance (tested).
        self.human_limit = SeparatingLimit(
            m,
            [(robot_all, human)],
            gain=0.5,
            minimum_distance_from_collisions=self.clearance_m + HUMAN_MARGIN_M,
            collision_detection_distance=self.clearance_m + 0.15,
        )
        self._human_pairs = np.array([(r, h) for r in robot_all for h in human], dtype=np.int64)
        self._human_index = {int(g): k for k, g in enumerate(self._human_ik_geoms)}
        self._human_pair_capsule = np.array([self._human_index[int(h)] for _, h in self._human_pairs])

        # The IK model's fingers are fixed closed; the real ones stand open by the gripper's
        # opening (up to 25 mm each, more around a held object): pairs of a finger and the
        # human's arms or head (what moves toward the robot) keep that much more distance.
        def body(g: int) -> str:
            return m.body(m.geom_bodyid[g]).name

        moving = {int(self._human_ik_geoms[k]) for k in MOVING_CAPSULES}
        self._finger_pairs = {
            s: np.array(
                [
                    f"gripper_{s}_finger" in body(g1) and g2 in moving
                    for g1, g2 in self.human_limit.geom_id_pairs
                ],
                dtype=bool,
            )
            for s in SIDES
        }
        self.human_limit.pair_extra = np.zeros(len(self.human_limit.geom_id_pairs))
        #: Whether the finger pairs get the extra distance (the controller sets it while the
        #: human's arms are active near the robot; a still human is kept at the plain clearance).
        self.finger_margin = False
        self.furniture_limit = ActiveRowsCollisionLimit(
            m,
            [(self._arm_no_pads["r"] + self._arm_no_pads["l"] + base_geoms, furniture)],
            minimum_distance_from_collisions=0.01,
            collision_detection_distance=0.08,
        )
        self.self_limit = ActiveRowsCollisionLimit(
            m,
            [
                (self._arm_geoms["r"], self._arm_geoms["l"]),
                (self._arm_geoms["r"] + self._arm_geoms["l"], base_geoms),
            ],
            minimum_distance_from_collisions=0.01,
            collision_detection_distance=0.06,
        )
        # Pairs of :meth:`furniture_clearance`: the furniture limit's, without furniture lying
        # wholly below the chassis' ground clearance (the tripod's foot), and their broadphase
        # reach (bounding spheres plus the detection distance).
        pairs = np.asarray(self.furniture_limit.geom_id_pairs, dtype=np.int64).reshape(-1, 2)
        low = [m.geom(name).id for name in low_furniture]
        self._sweep_pairs = pairs[~np.isin(pairs, low).any(axis=1)]
        self._sweep_reach = (
            m.geom_rbound[self._sweep_pairs].sum(axis=1) + self.furniture_limit.collision_detection_distance
        )
        self._object_limits: dict[tuple[str, tuple[str, ...]], ActiveRowsCollisionLimit] = {}
        self._object_ik_geoms = {
            name: [
                self._mirror_ik_geom[int(g)]
                for g in self._object_geoms
                if world.index.geom_object[g] == world.index.object_names.index(name)
            ]
            for name in world.index.object_names
        }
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
        if self.held is not None:
            self._fit_held_proxy()
        d = self.configuration.data
        d.mocap_pos[self._mocap] = wd.geom_xpos[self._mirrored]
        for i, g in zip(self._mocap, self._mirrored):
            mujoco.mju_mat2Quat(d.mocap_quat[i], wd.geom_xmat[g])
        self._pose_human(d)
        self.configuration.update(q)

    def set_human(self, ends: np.ndarray) -> None:
        """The perceived body from the next :meth:`sync` on: capsule ends (C, 2, 3) world metres,
        in :data:`BODY_CAPSULES` order (non-finite: that capsule is parked far away)."""
        ends = np.asarray(ends, dtype=float)
        if ends.shape != self._human_ends.shape:
            raise ValueError(f"human capsule ends must be {self._human_ends.shape}, got {ends.shape}")
        self._human_ends = np.where(np.isfinite(ends).all(axis=(1, 2))[:, None, None], ends, _PARKED)
        m = self.model
        half = 0.5 * np.linalg.norm(self._human_ends[:, 1] - self._human_ends[:, 0], axis=1)
        # The bounding spheres and boxes stay those compiled for HUMAN_CAPSULE_MAX_HALF_M (the
        # broadphase caches them): conservative, never too small.
        m.geom_size[self._human_ik_geoms, 1] = np.clip(half, 1e-4, HUMAN_CAPSULE_MAX_HALF_M)

    def _pose_human(self, d: mujoco.MjData) -> None:
        """Pose the human capsules' mocap bodies in ``d``: at each capsule's middle, z along it."""
        a, b = self._human_ends[:, 0], self._human_ends[:, 1]
        d.mocap_pos[self._human_mocap] = 0.5 * (a + b)
        axis = b - a
        norm = np.linalg.norm(axis, axis=1)
        for i, (v, n) in zip(self._human_mocap, zip(axis, norm)):
            quat = d.mocap_quat[i]
            if n < 1e-9:
                quat[:] = (1.0, 0.0, 0.0, 0.0)
            else:
                mujoco.mju_quatZ2Vec(quat, v / n)

    def human_clearance(self, limit: float = 1.0) -> tuple[float, int, np.ndarray, np.ndarray]:
        """Smallest distance between the robot as measured now (the world's joint state:
        proprioception) and the perceived human's capsules (m, capped at ``limit``).

        Returns (distance, capsule index or -1, unit normal (3,) from the human toward the robot,
        per capsule the smallest bounding-sphere gap to the robot (C,) m). Pairs whose bounding
        spheres are ``limit`` apart are skipped (vectorised broadphase).
        """
        m, d, wd = self.model, self._measured, self.world.data
        d.qpos[self._ik_qpos] = wd.qpos[self._world_qpos]
        self._pose_human(d)
        mujoco.mj_kinematics(m, d)
        pairs = self._human_pairs
        # The capsules' own bounding radii (the model keeps larger ones for mink's cache).
        capsule_bound = m.geom_size[self._human_ik_geoms, 0] + m.geom_size[self._human_ik_geoms, 1]
        gap = (
            np.linalg.norm(d.geom_xpos[pairs[:, 0]] - d.geom_xpos[pairs[:, 1]], axis=1)
            - m.geom_rbound[pairs[:, 0]]
            - capsule_bound[self._human_pair_capsule]
        )
        per_capsule = np.full(len(self._human_ik_geoms), np.inf)
        np.minimum.at(per_capsule, self._human_pair_capsule, gap)
        best, best_k, normal = float(limit), -1, np.zeros(3)
        fromto = np.zeros(6)
        for g1, g2 in pairs[gap < limit]:
            dist = mujoco.mj_geomDistance(m, d, int(g1), int(g2), limit, fromto)
            if dist < best:
                best, best_k = float(dist), self._human_index[int(g2)]
                n = fromto[:3] - fromto[3:]
                norm = np.linalg.norm(n)
                normal = n / norm if norm > 1e-9 else np.zeros(3)
        return best, best_k, normal, per_capsule

    def hold(self, side: str | None, obj: str | None) -> None:
        """Tell the IK that ``side`` holds ``obj`` (None, None: nothing held) from the next
        :meth:`sync` on: the held object then keeps :data:`HELD_CLEARANCE_M` from the arms
        (:data:`HELD_CLEAR_OF`), the other arm and the base."""
        if side is None or obj is None:
            self.held = None
            return
        if side not in SIDES or obj not in self._held_geom:
            raise ValueError(
                f"hold needs a side in {SIDES} and an object in {list(self._held_geom)}, "
                f"got {side!r}, {obj!r}"
            )
        self.held = (side, obj)

    def _fit_held_proxy(self) -> None:
        """Give the holding gripper's stand-in the shape, size and pose (in the gripper's frame)
        of the held object's largest geom as it is in the world now; park the others."""
        side, obj = self.held
        wm, wd, m = self.world.model, self.world.data, self.model
        g = self._held_geom[obj]
        body = self._held_gripper[side]
        rot = wd.xmat[body].reshape(3, 3)
        for kind, proxy in self._held_proxy[side].items():
            if kind != int(wm.geom_type[g]):
                m.geom_pos[proxy] = _PARKED
                continue
            m.geom_pos[proxy] = rot.T @ (wd.geom_xpos[g] - wd.xpos[body])
            mujoco.mju_mat2Quat(m.geom_quat[proxy], (rot.T @ wd.geom_xmat[g].reshape(3, 3)).reshape(9))
            m.geom_size[proxy] = wm.geom_size[g]  # its bounding radius stays the largest (see __init__)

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
        """Smallest distance (m) between any robot geom and any human geom right now."""
        m, d = self.model, self.configuration.data
        best = np.inf
        fromto = np.zeros(6)
        for g1, g2 in self.human_limit.geom_id_pairs:
            best = min(best, mujoco.mj_geomDistance(m, d, g1, g2, 1.0, fromto))
        return float(best)

    def furniture_clearance(self, base_poses: np.ndarray) -> np.ndarray:
        """Per base pose, the smallest distance (m) between the robot and the furniture.

        ``base_poses``: (N, 3) world x, y (m), yaw (rad). The arms stand as at the last
        :meth:`sync`; the pairs are the furniture limit's (arms without finger pads, chassis
        and torso against the furniture; a held object is not part of the robot here), less
        furniture wholly below the chassis' ground clearance, which the base drives over.
        Distances are capped at the limit's detection distance (0.08 m) and negative where
        geoms overlap. Returns (N,); the IK configuration is restored.
        """
        poses = np.asarray(base_poses, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 3 or not np.all(np.isfinite(poses)):
            raise ValueError(
                f"base_poses must be a finite (N, 3) array of x, y, yaw, got shape {poses.shape}"
            )
        limit = self.furniture_limit
        cap = limit.collision_detection_distance
        pairs, reach = self._sweep_pairs, self._sweep_reach
        cfg, m = self.configuration, self.model
        d = cfg.data
        q0 = cfg.q.copy()
        fromto = np.zeros(6)
        out = np.full(len(poses), cap)
        try:
            for k, pose in enumerate(poses):
                d.qpos[:] = q0
                d.qpos[self._ik_qpos[:3]] = pose
                mujoco.mj_kinematics(m, d)
                gap = np.linalg.norm(d.geom_xpos[pairs[:, 0]] - d.geom_xpos[pairs[:, 1]], axis=1)
                for g1, g2 in pairs[gap <= reach]:
                    out[k] = min(out[k], mujoco.mj_geomDistance(m, d, int(g1), int(g2), cap, fromto))
        finally:
            cfg.update(q0)
        return out

    def _object_limit(self, ignore: tuple[str, ...], side: str) -> ActiveRowsCollisionLimit | None:
        key = (side, tuple(sorted(ignore)))
        if key not in self._object_limits:
            others = [g for n, gs in self._object_ik_geoms.items() if n not in ignore for g in gs]
            if not others:
                return None
            self._object_limits[key] = ActiveRowsCollisionLimit(
                self.model,
                [(self._arm_geoms[side], others)],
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
        cfg = self.configuration
        tasks: list = []
        pos_err, rot_err = 0.0, 0.0
        active = list(targets)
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
        cost = self._posture_cost.copy()
        frozen_base = not np.isfinite(base_cost)
        cost[self._base_dof] = 0.0 if frozen_base else 0.02 * base_cost * np.array([1.0, 1.0, 10.0])
        for s in SIDES:
            if s not in targets:
                cost[self._arm_dof[s]] = 1.0  # idle arm: back home firmly
            elif posture_scale != 1.0:
                cost[self._arm_dof[s]] *= posture_scale
        self.posture.cost[:] = cost
        target_q = cfg.q.copy()
        target_q[self._ik_qpos[3:]] = self._home[self._ik_qpos[3:]]
        if base_anchor is not None:
            anchor = np.asarray(base_anchor, dtype=float).copy()
            yaw = target_q[self._ik_qpos[2]]
            anchor[2] = yaw + (anchor[2] - yaw + np.pi) % (2.0 * np.pi) - np.pi  # same branch as q
            target_q[self._ik_qpos[:3]] = anchor
        self.posture.set_target(target_q)
        tasks.append(self.posture)
        arm_limits = self._arm_velocity_limits
        if arm_speed_scale != 1.0:
            arm_limits = arm_limits * arm_speed_scale
        base_limits = [
            1e-6 if frozen_base else float(v) * base_speed_scale * REACH_BASE_SPEED
            for v in BASE_VELOCITY_LIMITS
        ]
        self.velocity_limit.limit = np.concatenate([arm_limits, base_limits])
        limits = [
            self.config_limit,
            self.velocity_limit,
            self.human_limit,
            self.self_limit,
        ]
        if furniture:
            limits.append(self.furniture_limit)
        for side in active:
            obj_limit = self._object_limit(ignore_objects, side)
            if obj_limit is not None:
                limits.append(obj_limit)
        if self.held is not None:
            limits.append(self.held_limits[self.held[0]])
        feasible = True
        try:
            v = mink.solve_ik(cfg, tasks, self.dt, "daqp", damping=1e-3, limits=limits)
        except mink.NoSolutionFound:
            # Cornered: the separation demanded of pairs inside the clearance cannot be met.
            # Retry only forbidding them to close in further (mink's damper).
            self.human_limit.push_speed = 0.0
            try:
                v = mink.solve_ik(cfg, tasks, self.dt, "daqp", damping=1e-3, limits=limits)
            except mink.NoSolutionFound:
                v = np.zeros(self.model.nv)
                feasible = False
            finally:
                self.human_limit.push_speed = HUMAN_PUSH_SPEED_MPS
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

    def reachable(
        self,
        targets: dict[str, tuple[np.ndarray, np.ndarray]],
        iterations: int = 150,
        tolerance_m: float = 0.005,
        tolerance_rad: float = 0.05,
        ignore_objects: tuple[str, ...] = (),
        base_cost: float = np.inf,
        base_anchor: np.ndarray | None = None,
        posture_scale: float = 1.0,
    ) -> tuple[bool, str]:
        """Dry run from the last :meth:`sync`: can the arms reach ``targets``?

        ``base_cost``, ``base_anchor``, ``posture_scale`` as in :meth:`solve` (default: the base
        stays where it is).

        Integrates the IK for up to ``iterations`` steps on the IK model only (the world is not
        touched) and restores the configuration. Returns (ok, cause): cause is ``"reached"``,
        ``"joint_limit"`` (stuck with a joint within 0.03 rad of its range) or ``"out_of_reach"``.

        The dry run keeps the plain robot-human clearance (``clearance_m``), not a widened one
        (:meth:`set_clearance`): the widening answers a human moving *now* (the arm waits or
        backs off while it lasts), whereas the dry run asks whether the pose is reachable next
        to the human where it is; vetted against the widened clearance, every spot near a human
        who was looking around was refused.
        """
        cfg = self.configuration
        q0 = cfg.q.copy()
        saved = list(self.solve_times)
        widened = self.human_limit.minimum_distance_from_collisions
        self.human_limit.minimum_distance_from_collisions = self.clearance_m + HUMAN_MARGIN_M
        ok, cause = False, "out_of_reach"
        errors: list[tuple[float, float]] = []
        try:
            for k in range(iterations):
                r = self.solve(
                    targets,
                    base_cost=base_cost,
                    ignore_objects=ignore_objects,
                    base_anchor=base_anchor,
                    posture_scale=posture_scale,
                )
                if r.position_error_m < tolerance_m and r.rotation_error_rad < tolerance_rad:
                    ok, cause = True, "reached"
                    break
                if not r.feasible:
                    break
                errors.append((r.position_error_m, r.rotation_error_rad))
                if k >= DRY_RUN_MIN_ITERATIONS and _stalled(errors):
                    break
                cfg.integrate_inplace(
                    np.concatenate([r.base_velocity, r.arm_velocity["r"], r.arm_velocity["l"]])[
                        np.argsort(self._ik_dof)
                    ],
                    self.dt,
                )
            if not ok:
                q = cfg.q[self._ik_qpos[3:]]
                if np.any(np.minimum(q - self._lo[3:], self._hi[3:] - q) < 0.03):
                    cause = "joint_limit"
        finally:
            cfg.update(q0)
            self.solve_times[:] = saved
            self.human_limit.minimum_distance_from_collisions = widened
        return ok, cause

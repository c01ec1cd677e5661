"""Build the full world -- room, mobile YuMi, human avatar and objects -- as one MjModel.

``build_world(subject, layout, seed)`` composes the MJCF assets with MjSpec:
``room.xml`` is the root, ``mobile_yumi.xml`` and ``objects.xml`` are merged in unchanged (so
joint names stay the published ones), the objects of the layout are placed and the others
removed, and the avatar is generated from the subject's anthropometry. The result is a :class:`World` holding
model, data, the :class:`WorldIndex` of name -> id lookups and the initial state, so that
``reset()`` returns to the same state bit for bit.

Physics: timestep 1/480 s, 16 substeps per 30 Hz control step (an integer split close to
2 ms), implicit-fast integration, elliptic friction cones with impratio 10 for grasping.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from hoi_assist_env.timing import CONTROL_HZ
from hoi_assist_env.world.anthropometry import BodyProfile, body_profile
from hoi_assist_env.world.assets import OBJECTS_XML, ROBOT_XML, ROOM_XML, merge_mjcf
from hoi_assist_env.world.avatar import add_avatar, rest_qpos
from hoi_assist_env.world.index import WorldIndex
from hoi_assist_env.world.layout import SURFACES, ObjectLayout, Placement, default_layout
from hoi_assist_env.world.objects import FETCHED_FOR, OBJECTS
from hoi_assist_env.world.yumi import GRIPPER_OPEN_M, HOME_POSE, SIDES

PHYSICS_TIMESTEP = 1.0 / 480.0

#: Hip-joint centre of the seated human (world frame, m): above the chair, facing +x.
HUMAN_PELVIS_XY = (-0.72, 0.0)
SEAT_TOP_Z = 0.46

#: Default robot start (x, y, yaw) and the region a seed samples it from.
ROBOT_START = (1.8, -1.4, 2.3)
ROBOT_START_REGION = ((1.3, 2.3), (-1.9, -0.9))
#: How far (m) an object's origin may be from a slot of its holder and still rest in it (:meth:`World.rests_in`).
SLOT_TOLERANCE_M = 0.02


@dataclass(frozen=True)
class ReachZone:
    """The part of the table a seated human reaches without standing.

    Attributes:
        centre: (3,) centre of the zone on the table top, world frame, metres.
        half_extents: (2,) half sizes along world x and y, metres.
    """

    centre: np.ndarray
    half_extents: np.ndarray

    def contains(self, position: np.ndarray, height_m: float = 0.35) -> bool:
        """Whether ``position`` (3,) lies over the zone, at most ``height_m`` above the top."""
        p = np.asarray(position, dtype=float)
        inside = np.all(np.abs(p[:2] - self.centre[:2]) <= self.half_extents)
        return bool(inside and self.centre[2] - 0.01 <= p[2] <= self.centre[2] + height_m)


def human_pelvis_position(body: BodyProfile) -> np.ndarray:
    """World position (3,) of the seated avatar's hip-joint centre for ``body``, metres."""
    return np.array([*HUMAN_PELVIS_XY, SEAT_TOP_Z + 0.05 * body.height_m])


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([np.cos(0.5 * yaw), 0.0, 0.0, np.sin(0.5 * yaw)])


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, a, b)
    return out


class World:
    """A compiled world and its initial state.

    Attributes:
        model, data: the MuJoCo model and data.
        index: name -> id lookups (:class:`WorldIndex`).
        subject: the avatar's :class:`BodyProfile`.
        layout: the object layout actually used (after seeded jitter).
        seed: the seed the world was built from.
        reach_zone: the human's :class:`ReachZone`.
        n_substeps: physics steps per control step (``control_dt / timestep``).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        index: WorldIndex,
        subject: BodyProfile,
        layout: ObjectLayout,
        seed: int,
        reach_zone: ReachZone,
    ) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.index = index
        self.subject = subject
        self.layout = layout
        self.seed = seed
        self.reach_zone = reach_zone
        self.n_substeps = int(round(1.0 / (CONTROL_HZ * model.opt.timestep)))
        self._sleep_policy = model.tree_sleep_policy.copy()
        self._contype = model.geom_contype.copy()
        self._conaffinity = model.geom_conaffinity.copy()
        self._slot_sites: dict[str, np.ndarray] = {}
        self.reset()

    @property
    def control_dt(self) -> float:
        """Seconds per control step (1/30 s)."""
        return self.n_substeps * self.model.opt.timestep

    def reset(self) -> None:
        """Return to the initial state: the model's ``initial`` keyframe."""
        self.model.tree_sleep_policy[:] = self._sleep_policy
        self.model.body_gravcomp[self.index.object_body_ids] = 0.0
        self.model.geom_contype[:] = self._contype
        self.model.geom_conaffinity[:] = self._conaffinity
        mujoco.mj_resetDataKeyframe(self.model, self.data, 0)
        mujoco.mj_forward(self.model, self.data)

    def step(self, ctrl: np.ndarray | None = None, n_control_steps: int = 1) -> None:
        """Apply ``ctrl`` (nu,) and advance ``n_control_steps`` control steps of physics."""
        if ctrl is not None:
            ctrl = np.asarray(ctrl, dtype=float)
            if ctrl.shape != (self.model.nu,):
                raise ValueError(f"ctrl must have shape ({self.model.nu},), got {ctrl.shape}")
            if not np.all(np.isfinite(ctrl)):
                raise ValueError("ctrl contains NaN or infinite values")
            self.data.ctrl[:] = ctrl
        mujoco.mj_step(self.model, self.data, nstep=self.n_substeps * n_control_steps)

    def physics_warnings(self) -> dict[str, int]:
        """Counts of MuJoCo warnings raised so far (empty when the simulation is healthy)."""
        names = [mujoco.mjtWarning(i).name for i in range(int(mujoco.mjtWarning.mjNWARNING))]
        return {
            n: int(self.data.warning[i].number) for i, n in enumerate(names) if self.data.warning[i].number
        }

    def object_position(self, name: str) -> np.ndarray:
        """World position (3,) of object ``name``'s origin (the centre of its bottom face)."""
        if name not in self.index.object_body:
            raise KeyError(f"object {name!r} is not in this world; present: {list(self.index.object_names)}")
        return self.data.xpos[self.index.object_body[name]].copy()

    def within_reach(self, name: str) -> bool:
        """Whether object ``name`` lies in the human's reach zone now (read from the simulation).

        An object resting in a holder the robot brings it in (:data:`~hoi_assist_env.world.objects.FETCHED_FOR`:
        the test tube in its rack) is judged by its holder, which is what a fetch brings: a tube in
        a rack standing in the zone is within reach even where the tube itself is past the zone's
        edge. Resting in: within :data:`SLOT_TOLERANCE_M` of one of the holder's slots.
        """
        holder = FETCHED_FOR.get(name)
        if holder is not None and holder in self.index.object_body and self.rests_in(name, holder):
            return self.reach_zone.contains(self.object_position(holder))
        return self.reach_zone.contains(self.object_position(name))

    def rests_in(self, name: str, holder: str) -> bool:
        """Whether object ``name``'s origin is within :data:`SLOT_TOLERANCE_M` of a slot of ``holder``
        (its ``{holder}_slot_{i}`` sites)."""
        slots = self._slot_sites.get(holder)
        if slots is None:
            m = self.model
            names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, i) for i in range(m.nsite)]
            slots = np.array(
                [i for i, n in enumerate(names) if n and n.startswith(f"{holder}_slot_")], dtype=int
            )
            self._slot_sites[holder] = slots
        if not len(slots):
            return False
        gaps = np.linalg.norm(self.data.site_xpos[slots] - self.object_position(name), axis=1)
        return bool(gaps.min() <= SLOT_TOLERANCE_M)

    def wake(self, body: int) -> None:
        """Wake the kinematic tree of ``body`` at the next step.

        MuJoCo wakes a sleeping tree that has a non-zero velocity, so this gives the tree a
        negligible one (1e-9) when it sleeps.
        """
        tree = self.model.body_treeid[body]
        if tree >= 0 and self.data.tree_asleep[tree] >= 0:
            self.data.qvel[self.model.tree_dofadr[tree]] = 1e-9

    def keep_awake(self, body: int, awake: bool = True) -> None:
        """Forbid (``awake``) or allow again the tree of ``body`` to sleep, and wake it.

        For bodies moved kinematically (objects carried by the human): a sleeping tree's
        geoms are not updated, so they would neither render nor collide where they are.
        """
        tree = self.model.body_treeid[body]
        if tree < 0:
            return
        self.model.tree_sleep_policy[tree] = (
            mujoco.mjtSleepPolicy.mjSLEEP_NEVER if awake else self._sleep_policy[tree]
        )
        self.wake(body)

    def set_object_collisions(self, name: str, enabled: bool) -> None:
        """Turn the contacts of object ``name`` off (while the human carries it) or back on."""
        geoms = self.index.object_geoms(name)
        self.model.geom_contype[geoms] = self._contype[geoms] if enabled else 0
        self.model.geom_conaffinity[geoms] = self._conaffinity[geoms] if enabled else 0

    def set_human_qpos(self, qpos: np.ndarray) -> None:
        """Write the avatar's (19,) joint angles (radians) and zero their velocities."""
        qpos = np.asarray(qpos, dtype=float)
        if qpos.shape != self.index.human_qpos.shape:
            raise ValueError(f"human qpos must have shape {self.index.human_qpos.shape}, got {qpos.shape}")
        self.data.qpos[self.index.human_qpos] = qpos
        self.data.qvel[self.index.human_dof] = 0.0

    def place_objects(self, layout: ObjectLayout) -> None:
        """Move the objects to ``layout``'s placements and run forward kinematics.

        Every object of this world must be placed (the world's object set is fixed when it is
        built); velocities are zeroed and the objects woken. Use after :meth:`reset` to start
        an episode from another arrangement without rebuilding the model.
        """
        missing = sorted(set(self.index.object_names) - set(layout.placements))
        extra = sorted(set(layout.placements) - set(self.index.object_names))
        if missing or extra:
            raise ValueError(
                f"layout must place exactly this world's objects {list(self.index.object_names)}; "
                f"missing {missing}, not in this world {extra}"
            )
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        surfaces = {}
        for s in SURFACES:
            site = self.index.site(f"surface_{s}")
            surfaces[s] = (d.site_xpos[site].copy(), m.site_size[site, :2].copy())

        def slot_pose(holder: str, i: int) -> tuple[np.ndarray, np.ndarray] | None:
            sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{holder}_slot_{i}")
            return None if sid < 0 else (m.site_pos[sid].copy(), m.site_quat[sid].copy())

        for name in self.index.object_names:
            pos, quat = _placement_pose(name, layout, surfaces, slot_pose)
            adr = self.index.object_qpos[name]
            d.qpos[adr : adr + 3] = pos + np.array([0.0, 0.0, 2e-4])
            d.qpos[adr + 3 : adr + 7] = quat
            body = self.index.object_body[name]
            dof = m.jnt_dofadr[m.body_jntadr[body]]
            d.qvel[dof : dof + 6] = 0.0
            self.wake(body)
        self.layout = layout
        mujoco.mj_forward(m, d)


def _placement_pose(
    name: str,
    layout: ObjectLayout,
    surfaces: dict[str, tuple[np.ndarray, np.ndarray]],
    slot_pose: Callable[[str, int], tuple[np.ndarray, np.ndarray] | None],
) -> tuple[np.ndarray, np.ndarray]:
    """World position (3,) and quaternion (4,) of object ``name``'s origin.

    ``surfaces`` maps a surface name to its centre (3,) and half extents (2,), world frame;
    ``slot_pose(holder, i)`` gives slot ``i``'s pose in its holder's frame (None if absent).
    """
    p: Placement = layout.placements[name]
    if p.surface in SURFACES:
        centre, half = surfaces[p.surface]
        offset = np.array([p.dx, p.dy])
        if np.any(np.abs(offset) > half + 1e-9):
            raise ValueError(
                f"placement of {name!r} at offset ({p.dx:.3f}, {p.dy:.3f}) m lies outside surface "
                f"{p.surface!r}, whose half extents are ({half[0]:.3f}, {half[1]:.3f}) m"
            )
        return centre + np.array([p.dx, p.dy, 0.0]), _yaw_quat(p.yaw)
    holder_pos, holder_quat = _placement_pose(p.surface, layout, surfaces, slot_pose)
    slot = slot_pose(p.surface, p.slot)
    if slot is None:
        raise ValueError(f"holder {p.surface!r} has no slot {p.slot} for {name!r}")
    slot_pos, slot_quat = slot
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, holder_quat)
    pos = holder_pos + rot.reshape(3, 3) @ np.asarray(slot_pos)
    quat = _quat_mul(_quat_mul(holder_quat, np.asarray(slot_quat)), _yaw_quat(p.yaw))
    return pos, quat


def _spec_slots(spec: mujoco.MjSpec) -> Callable[[str, int], tuple[np.ndarray, np.ndarray] | None]:
    def slot_pose(holder: str, i: int) -> tuple[np.ndarray, np.ndarray] | None:
        site = spec.site(f"{holder}_slot_{i}")
        return (
            None if site is None else (np.asarray(site.pos, dtype=float), np.asarray(site.quat, dtype=float))
        )

    return slot_pose


def build_spec(
    subject: int | BodyProfile = 1,
    layout: ObjectLayout | None = None,
    seed: int = 0,
    randomize: bool = True,
) -> tuple[mujoco.MjSpec, BodyProfile, ObjectLayout, tuple[float, float, float]]:
    """Compose the scene spec (without keyframe); see :func:`build_world`."""
    body = body_profile(subject)
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    layout = default_layout() if layout is None else layout
    if randomize:
        layout = layout.jittered(rng)
        (x0, x1), (y0, y1) = ROBOT_START_REGION
        start = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)), float(rng.uniform(-np.pi, np.pi)))
    else:
        start = ROBOT_START

    spec = mujoco.MjSpec.from_string(merge_mjcf(ROOM_XML, [ROBOT_XML, OBJECTS_XML]))
    spec.modelname = "hoi_assist_world"
    spec.option.timestep = PHYSICS_TIMESTEP
    surfaces = {
        s: (
            np.asarray(spec.site(f"surface_{s}").pos, dtype=float),
            np.asarray(spec.site(f"surface_{s}").size[:2], dtype=float),
        )
        for s in SURFACES
    }
    for name in OBJECTS:
        obj = spec.body(name)
        if name in layout.placements:
            pos, quat = _placement_pose(name, layout, surfaces, _spec_slots(spec))
            obj.pos = pos + np.array([0.0, 0.0, 2e-4])
            obj.quat = quat
        else:
            spec.delete(obj)

    add_avatar(spec, body, human_pelvis_position(body))
    return spec, body, layout, start


def build_world(
    subject: int | BodyProfile = 1,
    layout: ObjectLayout | None = None,
    seed: int = 0,
    randomize: bool = True,
) -> World:
    """Build the world for a subject, an object layout and a seed.

    Args:
        subject: default subject id (1..6) or a :class:`BodyProfile`.
        layout: object layout; ``None`` uses :func:`default_layout`.
        seed: non-negative integer; with ``randomize`` it jitters every surface placement by
            up to 2 cm and 0.25 rad and samples the robot's start pose in the free floor area.
        randomize: ``False`` uses the layout and the default robot start exactly.

    Returns:
        A :class:`World` at its initial state: robot at home with grippers open, human at
        rest, objects at their placements. The same arguments give the same world bit for bit.
    """
    spec, body, layout, start = build_spec(subject, layout, seed, randomize)
    model = spec.compile()
    object_names = tuple(
        n for n in layout.placements if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) >= 0
    )
    object_names = tuple(sorted(object_names, key=lambda n: model.body(n).id))
    index = WorldIndex.from_model(model, object_names)

    qpos = model.qpos0.copy()
    qpos[index.base_qpos] = start
    act = np.zeros(model.na)
    for side in SIDES:
        qpos[index.arm_qpos[side]] = HOME_POSE[side]
        qpos[index.gripper_qpos[side]] = GRIPPER_OPEN_M
        act[model.actuator_actadr[index.arm_actuators[side]]] = HOME_POSE[side]
        act[model.actuator_actadr[index.gripper_actuator[side]]] = GRIPPER_OPEN_M
    for adr, value in rest_qpos(model).items():
        qpos[adr] = value
    spec.add_key(name="initial", qpos=qpos, act=act, ctrl=np.zeros(model.nu))
    model = spec.compile()

    reach_site = spec.site("reach_zone")
    reach_zone = ReachZone(
        np.asarray(reach_site.pos, dtype=float).copy(), np.asarray(reach_site.size[:2], dtype=float).copy()
    )
    return World(model, WorldIndex.from_model(model, object_names), body, layout, int(seed), reach_zone)

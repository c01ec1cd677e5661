"""The whole-body IK's robot-only MuJoCo model, built from ``assets/mobile_yumi.xml`` and a world.

Solving on the full world (106 dofs: objects' free joints and the avatar) costs ~5 ms per step
even with everything but the robot frozen; the robot alone has 17 dofs (planar base, two 7-DoF
arms; the fingers are driven directly, not by IK). :func:`build_ik_model` adds what the robot
must keep away from:

- the room's furniture (table, counter, shelf, tripod, chair, walls) as static geoms copied
  from the world at their world poses, on one mocap body at the origin;
- the human as the robot perceives them: one capsule per
  :data:`~hoi_assist_env.robot.human_model.BODY_CAPSULES` entry, a mocap body each (posed from the
  perceived skeleton before every solve);
- the objects' collision geoms, also as mocap bodies (posed from the world before every solve);
- on each gripper, one stand-in geom per shape the objects are made of, for the held object.

:class:`IKModel` is the compiled model with the ids the solver reads (qpos and dof addresses of
the world's and the model's robot joints, geom groups by role).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hoi_assist_env.robot.human_model import BODY_CAPSULES
from hoi_assist_env.robot.navigation import footprint
from hoi_assist_env.world.assets import ROBOT_XML, asset_path
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.collision import CONAFFINITY, FURNITURE, HUMAN, OBJECT, ROBOT
from hoi_assist_env.world.yumi import ARM_JOINTS, BASE_JOINTS, GRIPPER_JOINTS, HOME_POSE, SIDES

#: Margin (m) added to the human clearance inside the IK: the damper's linearisation error and
#: the fingers, fixed closed in the IK model, open up to 25 mm.
HUMAN_MARGIN_M = 0.005
#: Longest half-length (m) of a perceived body capsule (the torso-to-hip bones are ~0.25 m long).
HUMAN_CAPSULE_MAX_HALF_M = 0.3
#: Robot bodies a held object keeps clear of (``WholeBodyIK.hold``): the holding arm's links 2-5,
#: the other arm and gripper, the chassis and torso -- not the holding wrist (links 6, 7) and
#: gripper, which hold it. Left out, the elbow, the upper arm and the other arm swung into a held
#: mug and a biscuit box and pushed them out of the pinch (to the floor, where nothing picks them
#: up again: the human waited until the time limit).
HELD_CLEAR_OF = ("yumi_link_2", "yumi_link_3", "yumi_link_4", "yumi_link_5")
#: Bodies of the arm the IK keeps away from obstacles, by prefix (links 2..7 and the gripper).
ARM_BODIES = (
    "yumi_link_2",
    "yumi_link_3",
    "yumi_link_4",
    "yumi_link_5",
    "yumi_link_6",
    "yumi_link_7",
    "gripper",
)
#: Shapes the fetchable objects' geoms have (the held object's stand-ins), and where an unused
#: stand-in or an unseen capsule waits (m: 100 m off, beyond every detection distance).
HELD_SHAPES = (mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CYLINDER, mujoco.mjtGeom.mjGEOM_CAPSULE)
PARKED = np.array([0.0, 0.0, -100.0])


@dataclass
class IKModel:
    """The compiled IK model and its ids (geom ids are the IK model's unless named ``world``).

    Attributes:
        model: the compiled robot-only model.
        mirrored: world geom ids of the objects' collision geoms mirrored as mocap bodies.
        mirror_mocap: (len(mirrored),) their mocap ids; ``mirror_geom``: world geom -> IK geom.
        object_geoms: per object name, its IK geoms.
        human_mocap, human_geoms: (C,) per perceived body capsule.
        ik_qpos, ik_dof, world_qpos: robot joints (base x, y, yaw, right arm, left arm) in the
            IK model and the world.
        lo, hi: their ranges; ``home``: (nq,) the home pose.
        robot_geoms, base_geoms, furniture_geoms, low_furniture: geoms by role (the low
            furniture lies wholly below the chassis' ground clearance: the base drives over it).
        arm_geoms, arm_no_pads: per side, the arm's geoms (links 2-7, gripper), without the pads.
        held_proxy: per side, geom type -> stand-in geom; ``held_gripper``: per side, the world
            body id of the gripper base; ``held_geom``: per object, the world geom its stand-in
            copies (its largest); ``held_clear``: per side, the geoms a held object keeps clear of.
    """

    model: mujoco.MjModel
    mirrored: np.ndarray
    mirror_mocap: np.ndarray
    mirror_geom: dict[int, int]
    object_geoms: dict[str, list[int]]
    human_mocap: np.ndarray
    human_geoms: np.ndarray
    ik_qpos: np.ndarray
    ik_dof: np.ndarray
    world_qpos: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    home: np.ndarray
    robot_geoms: list[int]
    base_geoms: list[int]
    furniture_geoms: list[int]
    low_furniture: list[int]
    arm_geoms: dict[str, list[int]]
    arm_no_pads: dict[str, list[int]]
    held_proxy: dict[str, dict[int, int]]
    held_gripper: dict[str, int]
    held_geom: dict[str, int]
    held_clear: dict[str, list[int]]

    def body_name(self, geom: int) -> str:
        return self.model.body(self.model.geom_bodyid[geom]).name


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


def _mat_to_quat(mat: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.asarray(mat, dtype=float).reshape(9))
    return quat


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


def _add_bodies(spec: mujoco.MjSpec, world: World, object_geoms: np.ndarray) -> list[str]:
    """Add the furniture, human, object and held-object stand-in bodies to ``spec``; returns the
    names of the furniture geoms wholly below the chassis' ground clearance."""
    wm, wd = world.model, world.data
    # Furniture: geoms at their world poses, on one mocap body that stays at the origin (a
    # mocap body is its own weld, so mink pairs it with the base, a child of the world).
    furniture_body = spec.worldbody.add_body()
    furniture_body.name = "ik_furniture"
    furniture_body.mocap = True
    low_furniture = []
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
    # The perceived human: one capsule per body part, a mocap body each.
    for k, (_, _, radius, _, _) in enumerate(BODY_CAPSULES):
        body = spec.worldbody.add_body()
        body.name = f"ik_human_{k}"
        body.mocap = True
        geom = body.add_geom()
        geom.name = f"ik_human_geom_{k}"
        geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        geom.size = [radius, HUMAN_CAPSULE_MAX_HALF_M, 0.0]  # the bounds for any bone
        geom.contype, geom.conaffinity = HUMAN, ROBOT  # only the robot
    # Object geoms: one mocap body each.
    for g in object_geoms:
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
    # object's largest geom (placed and sized per sync; the others parked 100 m off): it moves
    # with the hand in the IK model, so the limit keeping it off the arms sees the hand's motion.
    for side in SIDES:
        for kind in HELD_SHAPES:
            geom = spec.body(f"gripper_{side}_base").add_geom()
            geom.name = f"ik_held_{side}_{int(kind)}"
            geom.type = kind
            geom.size = [0.01, 0.01, 0.01]
            geom.pos = PARKED
            # pairs with the robot (the held limit) and with the other objects (the object limits)
            geom.contype, geom.conaffinity = OBJECT, ROBOT | OBJECT
            geom.rgba = [0.0, 0.0, 0.0, 0.0]
    return low_furniture


def _arm_geoms(m: mujoco.MjModel, side: str) -> list[int]:
    """The robot geoms of ``side``'s arm (:data:`ARM_BODIES`) and gripper."""
    out = []
    for g in range(m.ngeom):
        body = m.body(m.geom_bodyid[g]).name
        if m.geom_contype[g] != ROBOT:
            continue
        if any(body.startswith(p) for p in ARM_BODIES) and body.endswith(f"_{side}"):
            out.append(g)
        elif body.startswith(f"gripper_{side}"):
            out.append(g)
    return sorted(set(out))


def _held_stand_ins(
    m: mujoco.MjModel, world: World, object_geoms: np.ndarray
) -> tuple[dict[str, dict[int, int]], dict[str, int]]:
    """Per side, the IK model's stand-in geom of each held shape; per object, the world geom its
    stand-in copies (its largest, by bounding radius). Sets the stand-ins' model fields."""
    wm, index = world.model, world.index
    held_proxy = {s: {int(k): m.geom(f"ik_held_{s}_{int(k)}").id for k in HELD_SHAPES} for s in SIDES}
    for proxies in held_proxy.values():  # posed per sync: never "in the body's frame"
        m.geom_sameframe[list(proxies.values())] = 0
    held_geom = {}
    for k, name in enumerate(index.object_names):
        geoms = object_geoms[index.geom_object[object_geoms] == k]
        if geoms.size:
            held_geom[name] = int(geoms[np.argmax(wm.geom_rbound[geoms])])
    # mink's broadphase keeps each pair's bounding-sphere sum from when a limit is built: the
    # stand-ins get the largest held geom's bounding radius now and keep it (a stand-in sized
    # 1 cm when the limit was built had its pairs culled while it stood for a 12 cm box).
    largest = max(float(wm.geom_rbound[g]) for g in held_geom.values()) if held_geom else 0.0
    for proxies in held_proxy.values():
        m.geom_rbound[list(proxies.values())] = largest
    return held_proxy, held_geom


def build_ik_model(world: World) -> IKModel:
    """The IK model for ``world`` (its furniture copied where it stands now)."""
    wm, index = world.model, world.index
    spec = _robot_spec()
    spec.compiler.degree = False
    object_geoms = np.flatnonzero((index.geom_object >= 0) & (wm.geom_contype == OBJECT))
    low_names = _add_bodies(spec, world, object_geoms)
    m = spec.compile()
    names = list(BASE_JOINTS) + [n for s in SIDES for n in ARM_JOINTS[s]]
    ik_qpos = np.array([m.jnt_qposadr[m.joint(n).id] for n in names], dtype=np.int64)
    home = np.zeros(m.nq)
    for k, s in enumerate(SIDES):
        home[ik_qpos[3 + 7 * k : 10 + 7 * k]] = HOME_POSE[s]
    robot_geoms = [g for g in range(m.ngeom) if m.geom_contype[g] == ROBOT]
    arm_geoms = {s: _arm_geoms(m, s) for s in SIDES}
    held_proxy, held_geom = _held_stand_ins(m, world, object_geoms)
    base_geoms = [g for g in robot_geoms if m.body(m.geom_bodyid[g]).name in ("mobile_base", "yumi_body")]
    mirror_geom = {int(g): m.geom(f"ik_mirror_geom_{g}").id for g in object_geoms}
    return IKModel(
        model=m,
        mirrored=object_geoms,
        mirror_mocap=np.array([m.body(f"ik_mirror_{g}").mocapid[0] for g in object_geoms], dtype=np.int64),
        mirror_geom=mirror_geom,
        object_geoms={
            name: [
                mirror_geom[int(g)]
                for g in object_geoms
                if index.geom_object[g] == index.object_names.index(name)
            ]
            for name in index.object_names
        },
        human_mocap=np.array([m.body(f"ik_human_{k}").mocapid[0] for k in range(len(BODY_CAPSULES))]),
        human_geoms=np.array([m.geom(f"ik_human_geom_{k}").id for k in range(len(BODY_CAPSULES))]),
        ik_qpos=ik_qpos,
        ik_dof=np.array([m.jnt_dofadr[m.joint(n).id] for n in names], dtype=np.int64),
        world_qpos=np.array([wm.jnt_qposadr[wm.joint(n).id] for n in names], dtype=np.int64),
        lo=m.jnt_range[[m.joint(n).id for n in names], 0],
        hi=m.jnt_range[[m.joint(n).id for n in names], 1],
        home=home,
        robot_geoms=robot_geoms,
        base_geoms=base_geoms,
        furniture_geoms=[g for g in range(m.ngeom) if m.geom_contype[g] == FURNITURE],
        low_furniture=[m.geom(name).id for name in low_names],
        arm_geoms=arm_geoms,
        # Pads may touch the target object and come close to the surface it rests on.
        arm_no_pads={
            s: [g for g in arm_geoms[s] if "finger" not in m.body(m.geom_bodyid[g]).name] for s in SIDES
        },
        held_proxy=held_proxy,
        held_gripper={s: wm.body(f"gripper_{s}_base").id for s in SIDES},
        held_geom=held_geom,
        held_clear={s: _held_clear_geoms(m, robot_geoms, s) + base_geoms for s in SIDES},
    )

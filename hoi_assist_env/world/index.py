"""Name -> id lookups for a compiled world, so no other module hard-codes an index.

Every lookup raises ``KeyError`` naming the missing element and the kind searched. Group
lookups (the arm joints of one side, the skeleton sites, the geoms of an object) are
resolved once, as NumPy integer arrays, for vectorised use in hot paths.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hoi_assist_env.world.avatar import AVATAR_ROOT_BODY, HUMAN_JOINTS, SKELETON_SITES
from hoi_assist_env.world.yumi import (
    ARM_JOINTS,
    BASE_JOINTS,
    GRIPPER_ACTUATORS,
    GRIPPER_JOINTS,
    SIDES,
    TCP_SITES,
)

_OBJ = mujoco.mjtObj


def _lookup(model: mujoco.MjModel, kind: mujoco.mjtObj, name: str, label: str) -> int:
    idx = mujoco.mj_name2id(model, kind, name)
    if idx < 0:
        raise KeyError(f"no {label} named {name!r} in the world model")
    return int(idx)


@dataclass(frozen=True)
class WorldIndex:
    """Resolved ids of the elements the rest of the package addresses by name.

    Attributes:
        arm_qpos / arm_dof / arm_actuators: per side ("r", "l"), (7,) addresses in the
            kinematic order of :data:`hoi_assist_env.robot.yumi.ARM_JOINTS`.
        base_qpos / base_dof / base_actuators: (3,) for x, y, yaw.
        gripper_actuator: per side, the actuator of the mean finger opening.
        gripper_qpos: per side, (2,) finger joint addresses.
        tcp_site: per side, the tool-centre-point site id.
        human_qpos / human_dof: (19,) addresses in :data:`HUMAN_JOINTS` order.
        skeleton_sites: (11,) site ids in :data:`SKELETON_SITES` order.
        object_names: objects present, in body order.
        object_body / object_qpos: per object, body id and free-joint qpos address (7 values).
        geom_object: (ngeom,) index into ``object_names`` for object geoms, -1 otherwise.
    """

    model: mujoco.MjModel
    arm_qpos: dict[str, np.ndarray]
    arm_dof: dict[str, np.ndarray]
    arm_actuators: dict[str, np.ndarray]
    base_qpos: np.ndarray
    base_dof: np.ndarray
    base_actuators: np.ndarray
    gripper_actuator: dict[str, int]
    gripper_qpos: dict[str, np.ndarray]
    tcp_site: dict[str, int]
    human_qpos: np.ndarray
    human_dof: np.ndarray
    skeleton_sites: np.ndarray
    object_names: tuple[str, ...]
    object_body: dict[str, int]
    object_qpos: dict[str, int]
    geom_object: np.ndarray

    @classmethod
    def from_model(cls, model: mujoco.MjModel, object_names: tuple[str, ...]) -> WorldIndex:
        def joints(names) -> np.ndarray:
            return np.array([_lookup(model, _OBJ.mjOBJ_JOINT, n, "joint") for n in names], dtype=np.int64)

        def actuators(names) -> np.ndarray:
            return np.array(
                [_lookup(model, _OBJ.mjOBJ_ACTUATOR, n, "actuator") for n in names], dtype=np.int64
            )

        arm_j = {s: joints(ARM_JOINTS[s]) for s in SIDES}
        base_j = joints(BASE_JOINTS)
        human_j = joints(HUMAN_JOINTS)
        object_body = {n: _lookup(model, _OBJ.mjOBJ_BODY, n, "object body") for n in object_names}
        object_qpos = {
            n: int(model.jnt_qposadr[_lookup(model, _OBJ.mjOBJ_JOINT, f"{n}_joint", "joint")])
            for n in object_names
        }
        geom_object = np.full(model.ngeom, -1, dtype=np.int64)
        body_to_object = {b: i for i, b in enumerate(object_body.values())}
        for g in range(model.ngeom):
            geom_object[g] = body_to_object.get(int(model.geom_bodyid[g]), -1)
        return cls(
            model=model,
            arm_qpos={s: model.jnt_qposadr[j].astype(np.int64) for s, j in arm_j.items()},
            arm_dof={s: model.jnt_dofadr[j].astype(np.int64) for s, j in arm_j.items()},
            arm_actuators={s: actuators(ARM_JOINTS[s]) for s in SIDES},
            base_qpos=model.jnt_qposadr[base_j].astype(np.int64),
            base_dof=model.jnt_dofadr[base_j].astype(np.int64),
            base_actuators=actuators(BASE_JOINTS),
            gripper_actuator={
                s: _lookup(model, _OBJ.mjOBJ_ACTUATOR, GRIPPER_ACTUATORS[s], "actuator") for s in SIDES
            },
            gripper_qpos={s: model.jnt_qposadr[joints(GRIPPER_JOINTS[s])].astype(np.int64) for s in SIDES},
            tcp_site={s: _lookup(model, _OBJ.mjOBJ_SITE, TCP_SITES[s], "site") for s in SIDES},
            human_qpos=model.jnt_qposadr[human_j].astype(np.int64),
            human_dof=model.jnt_dofadr[human_j].astype(np.int64),
            skeleton_sites=np.array(
                [_lookup(model, _OBJ.mjOBJ_SITE, n, "site") for n in SKELETON_SITES], dtype=np.int64
            ),
            object_names=tuple(object_names),
            object_body=object_body,
            object_qpos=object_qpos,
            geom_object=geom_object,
        )

    @property
    def object_body_ids(self) -> np.ndarray:
        """(n_objects,) body ids of the objects, in ``object_names`` order."""
        return np.array([self.object_body[n] for n in self.object_names], dtype=np.int64)

    def body(self, name: str) -> int:
        return _lookup(self.model, _OBJ.mjOBJ_BODY, name, "body")

    def joint(self, name: str) -> int:
        return _lookup(self.model, _OBJ.mjOBJ_JOINT, name, "joint")

    def site(self, name: str) -> int:
        return _lookup(self.model, _OBJ.mjOBJ_SITE, name, "site")

    def geom(self, name: str) -> int:
        return _lookup(self.model, _OBJ.mjOBJ_GEOM, name, "geom")

    def camera(self, name: str) -> int:
        return _lookup(self.model, _OBJ.mjOBJ_CAMERA, name, "camera")

    def actuator(self, name: str) -> int:
        return _lookup(self.model, _OBJ.mjOBJ_ACTUATOR, name, "actuator")

    def qpos_adr(self, joint: str) -> int:
        return int(self.model.jnt_qposadr[self.joint(joint)])

    def human_geoms(self) -> np.ndarray:
        """(n,) ids, ascending, of the avatar's geoms: those of the bodies under its root body
        (whatever their collision settings)."""
        root = self.body(AVATAR_ROOT_BODY)
        return np.flatnonzero(self.model.body_rootid[self.model.geom_bodyid] == root)

    def object_geoms(self, name: str) -> np.ndarray:
        """Geom ids of object ``name`` (KeyError listing the objects present)."""
        if name not in self.object_body:
            raise KeyError(f"object {name!r} is not in this world; present: {list(self.object_names)}")
        return np.flatnonzero(self.geom_object == self.object_names.index(name))

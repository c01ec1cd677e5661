"""Action and observation spaces of ``HOIAssist-v0`` and ``-v1``, and the encoders between them
and the session.

Actions (:func:`action_space`, by scenario):

- ``v1``: ``Discrete(1 + len(FETCHABLE_OBJECTS))``. ``0`` is "no request" (:data:`NO_FETCH`), ``k``
  fetches ``FETCHABLE_OBJECTS[k - 1]`` (:func:`encode_fetch`; the test tube comes in its rack).
  What an assistant chooses is which object to bring: every action is a valid request.
- ``v0``: ``MultiDiscrete([len(ACTIONS) + 1, len(OBJECTS) + 1])``. ``(0, *)`` is "no request"
  (:data:`NO_REQUEST`); ``(a + 1, o + 1)`` requests the label ``(ACTIONS[a], OBJECTS[o])`` and
  ``(a + 1, 0)`` the label ``(ACTIONS[a], None)`` (:func:`encode_request`). The controller fetches
  the label's object; a pair that is not a vocabulary label, or a label without an object, is
  refused (reported in ``info``), not an error.

Policies that serve both build their actions with :func:`request_action` and :func:`no_request`.

Observation (a ``Dict``; O = 9 objects in :data:`hoi_assist_env.vocabulary.OBJECTS` order,
K = 11 joints in :data:`hoi_assist_env.skeleton.SKELETON_JOINTS` order), all float32:

- ``skeleton_3d`` (K, 3): joints in the torso frame, metres, clipped to +-3.
- ``skeleton_2d`` (K, 2): joints in the observer image, normalised by width and height
  (0..1 inside the image), clipped to [-1, 2].
- ``object_boxes`` (O, 4): x_min, y_min, x_max, y_max normalised like ``skeleton_2d``; zeros
  where not visible.
- ``object_positions`` (O, 3): object centres in the torso frame, metres, clipped to +-10;
  zeros where not visible.
- ``object_visible`` (O,): MultiBinary detection flags.
- ``human_box`` (4,): the human's box (a person detector's: the projected extent of the
  avatar), x_min, y_min, x_max, y_max normalised like ``skeleton_2d``; zeros when not in view.
- ``human_visible`` (1,): MultiBinary, whether the human's box was detected.
- ``held`` (2,): MultiDiscrete, object index + 1 in the right and left hand, 0 when empty.
- ``robot_qpos`` (19,): base x, y (m, world), yaw (rad, wrapped to +-pi), right arm (7, rad),
  left arm (7, rad), right and left gripper opening (m); bounded by the room, the joint ranges
  and the stroke.
- ``robot_qvel`` (19,): the matching velocities, clipped to +-50.
- ``controller_status``: Discrete(6), index into :data:`CONTROLLER_STATUSES`.
- ``controller_target``: Discrete(O + 1), object index + 1 being fetched, 0 for none.
- ``time_s`` (1,): seconds since the episode start, in [0, max_episode_seconds].
"""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from hoi_assist_env.envs.session import CONTROLLER_STATUSES
from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.skeleton import SKELETON_JOINTS
from hoi_assist_env.vocabulary import ACTIONS, FETCHABLE_OBJECTS, LABELS, OBJECTS, wait_label
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.objects import BRINGS

N_JOINTS = len(SKELETON_JOINTS)
N_OBJECTS = len(OBJECTS)
ROOM_X = (-2.6, 4.6)
ROOM_Y = (-3.1, 3.1)


#: What an action names, per scenario: a vocabulary label (``v0``) or an object to fetch (``v1``).
ACTION_KINDS: dict[str, str] = {"v0": "label", "v1": "fetch"}
#: The ``v1`` action that requests nothing.
NO_FETCH = np.int64(0)


def _kind(scenario: str) -> str:
    if scenario not in ACTION_KINDS:
        raise ValueError(f"unknown scenario {scenario!r}; valid: {list(ACTION_KINDS)}")
    return ACTION_KINDS[scenario]


def action_space(scenario: str = "v0") -> spaces.Space:
    """The action space of scenario ``scenario``'s env (see the module docstring)."""
    if _kind(scenario) == "fetch":
        return spaces.Discrete(1 + len(FETCHABLE_OBJECTS))
    return spaces.MultiDiscrete([len(ACTIONS) + 1, len(OBJECTS) + 1])


def encode_fetch(obj: str) -> np.int64:
    """The ``v1`` action that fetches ``obj`` (one of :data:`FETCHABLE_OBJECTS`)."""
    if obj not in FETCHABLE_OBJECTS:
        raise ValueError(f"{obj!r} is not a fetchable object; valid: {list(FETCHABLE_OBJECTS)}")
    return np.int64(FETCHABLE_OBJECTS.index(obj) + 1)


def decode_fetch(action) -> str | None:
    """The object a ``v1`` action fetches, or None for :data:`NO_FETCH`; bad input raises ValueError.

    Accepts an integer (Python or NumPy, or an integral float) or an array of one.
    """
    arr = np.asarray(action)
    if arr.size != 1 or arr.ndim > 1:
        raise ValueError(
            f"a v1 action is one integer in 0..{len(FETCHABLE_OBJECTS)} (0 = no request, k = fetch "
            f"FETCHABLE_OBJECTS[k - 1]), got shape {arr.shape}"
        )
    value = arr.reshape(())[()]
    if arr.dtype.kind == "f" and not (np.isfinite(value) and value == np.round(value)):
        raise ValueError(f"a v1 action must be an integer, got {float(value)!r}")
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"a v1 action must be an integer, got dtype {arr.dtype}")
    k = int(value)
    if not 0 <= k <= len(FETCHABLE_OBJECTS):
        choices = ", ".join(f"{i + 1} = {o}" for i, o in enumerate(FETCHABLE_OBJECTS))
        raise ValueError(f"action {k} out of range 0..{len(FETCHABLE_OBJECTS)} (0 = no request, {choices})")
    return None if k == 0 else FETCHABLE_OBJECTS[k - 1]


def decode(scenario: str, action) -> tuple[int | None, str | None]:
    """``(label id to request or None, refusal reason or None)`` for an action of ``scenario``'s
    env. A ``v1`` fetch requests ``wait <object>``, the label the human asks with."""
    if _kind(scenario) == "fetch":
        obj = decode_fetch(action)
        return (None if obj is None else wait_label(obj)), None
    return decode_action(action)


def request_action(scenario: str, obj: str, label: int | None = None):
    """The action of ``scenario``'s env that requests ``obj``: ``v1`` fetches it; ``v0`` requests
    ``label`` (a label naming ``obj``) or, when None, ``wait <obj>``."""
    if _kind(scenario) == "fetch":
        return encode_fetch(obj)
    return encode_request(wait_label(obj) if label is None else label)


def no_request(scenario: str):
    """The action of ``scenario``'s env that requests nothing."""
    return NO_FETCH if _kind(scenario) == "fetch" else NO_REQUEST


def decode_action(action) -> tuple[int | None, str | None]:
    """``(label id or None, refusal reason or None)`` for an action; bad input raises ValueError."""
    arr = np.asarray(action)
    if arr.shape != (2,):
        raise ValueError(
            f"action must have shape (2,) (action index + 1, object index + 1; 0 = none), got shape {arr.shape}"
        )
    if arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"action contains NaN or infinite values: {arr.tolist()}")
        if not np.all(arr == np.round(arr)):
            raise ValueError(f"action entries must be integers, got {arr.tolist()}")
    elif arr.dtype.kind not in "iu":
        raise ValueError(f"action must be integer valued, got dtype {arr.dtype}")
    a, o = int(arr[0]), int(arr[1])
    if not (0 <= a <= len(ACTIONS) and 0 <= o <= len(OBJECTS)):
        raise ValueError(
            f"action {[a, o]} out of range: the first entry must be in 0..{len(ACTIONS)} (0 = no request), "
            f"the second in 0..{len(OBJECTS)} (0 = no object)"
        )
    if a == 0:
        return None, None
    pair = (ACTIONS[a - 1], OBJECTS[o - 1] if o else None)
    if pair not in LABELS:
        return None, f"{pair} is not a vocabulary label"
    return LABELS.index(pair), None


def encode_request(label: int) -> np.ndarray:
    """The action (2,) that requests label id ``label``."""
    action, obj = LABELS[label]
    return np.array([ACTIONS.index(action) + 1, 0 if obj is None else OBJECTS.index(obj) + 1], dtype=np.int64)


NO_REQUEST = np.zeros(2, dtype=np.int64)


class ObservationEncoder:
    """Builds the observation ``Dict`` for one world (fixed bounds from its model)."""

    def __init__(self, world: World, max_episode_seconds: float, image_size: tuple[int, int]) -> None:
        m, idx = world.model, world.index
        self.world = world
        self.image_size = np.array(image_size, dtype=np.float64)
        arm_lo = {s: m.jnt_range[m.dof_jntid[idx.arm_dof[s]], 0] for s in ("r", "l")}
        arm_hi = {s: m.jnt_range[m.dof_jntid[idx.arm_dof[s]], 1] for s in ("r", "l")}
        self.qpos_adr = np.concatenate(
            [
                idx.base_qpos,
                idx.arm_qpos["r"],
                idx.arm_qpos["l"],
                idx.gripper_qpos["r"][:1],
                idx.gripper_qpos["l"][:1],
            ]
        )
        self.qvel_adr = np.concatenate(
            [
                idx.base_dof,
                idx.arm_dof["r"],
                idx.arm_dof["l"],
                m.jnt_dofadr[_joint_of_qpos(m, idx.gripper_qpos["r"][0])][None],
                m.jnt_dofadr[_joint_of_qpos(m, idx.gripper_qpos["l"][0])][None],
            ]
        )
        self.qpos_low = np.concatenate([[ROOM_X[0], ROOM_Y[0], -np.pi], arm_lo["r"], arm_lo["l"], [0.0, 0.0]])
        self.qpos_high = np.concatenate(
            [[ROOM_X[1], ROOM_Y[1], np.pi], arm_hi["r"], arm_hi["l"], [0.026, 0.026]]
        )
        n = self.qpos_adr.size
        f32 = np.float32
        self.space = spaces.Dict(
            {
                "skeleton_3d": spaces.Box(-3.0, 3.0, (N_JOINTS, 3), f32),
                "skeleton_2d": spaces.Box(-1.0, 2.0, (N_JOINTS, 2), f32),
                "object_boxes": spaces.Box(-1.0, 2.0, (N_OBJECTS, 4), f32),
                "object_positions": spaces.Box(-10.0, 10.0, (N_OBJECTS, 3), f32),
                "object_visible": spaces.MultiBinary(N_OBJECTS),
                "human_box": spaces.Box(-1.0, 2.0, (4,), f32),
                "human_visible": spaces.MultiBinary(1),
                "held": spaces.MultiDiscrete([N_OBJECTS + 1, N_OBJECTS + 1]),
                "robot_qpos": spaces.Box(self.qpos_low.astype(f32), self.qpos_high.astype(f32), (n,), f32),
                "robot_qvel": spaces.Box(-50.0, 50.0, (n,), f32),
                "controller_status": spaces.Discrete(len(CONTROLLER_STATUSES)),
                "controller_target": spaces.Discrete(N_OBJECTS + 1),
                "time_s": spaces.Box(0.0, float(max_episode_seconds), (1,), f32),
            }
        )

    def __call__(self, frame: Frame, controller, time_s: float) -> dict:
        d = self.world.data
        f32 = np.float32
        size2 = self.image_size
        visible = np.asarray(frame.object_visible, dtype=bool)
        boxes = np.where(visible[:, None], frame.object_boxes / np.concatenate([size2, size2]), 0.0)
        positions = np.where(visible[:, None], frame.object_positions, 0.0)
        human_box = np.full(4, np.nan) if frame.human_box is None else np.asarray(frame.human_box, np.float64)
        human_seen = bool(np.all(np.isfinite(human_box)))
        human_box = human_box / np.concatenate([size2, size2]) if human_seen else np.zeros(4)
        qpos = d.qpos[self.qpos_adr].copy()
        qpos[2] = (qpos[2] + np.pi) % (2 * np.pi) - np.pi
        status = getattr(controller.status, "value", controller.status)
        target = BRINGS.get(controller.target, controller.target)
        space = self.space
        return {
            "skeleton_3d": np.clip(frame.skeleton_3d, -3.0, 3.0).astype(f32),
            "skeleton_2d": np.clip(frame.skeleton_2d / size2, -1.0, 2.0).astype(f32),
            "object_boxes": np.clip(np.nan_to_num(boxes), -1.0, 2.0).astype(f32),
            "object_positions": np.clip(np.nan_to_num(positions), -10.0, 10.0).astype(f32),
            "object_visible": visible.astype(np.int8),
            "human_box": np.clip(human_box, -1.0, 2.0).astype(f32),
            "human_visible": np.array([human_seen], dtype=np.int8),
            "held": np.clip(np.asarray(frame.held, dtype=np.int64) + 1, 0, N_OBJECTS),
            "robot_qpos": np.clip(qpos, self.qpos_low, self.qpos_high).astype(f32),
            "robot_qvel": np.clip(d.qvel[self.qvel_adr], -50.0, 50.0).astype(f32),
            "controller_status": np.int64(CONTROLLER_STATUSES.index(str(status))),
            "controller_target": np.int64(OBJECTS.index(target) + 1 if target in OBJECTS else 0),
            "time_s": np.array([min(max(time_s, 0.0), space["time_s"].high[0])], dtype=f32),
        }


def _joint_of_qpos(model, qpos_adr: int) -> int:
    return int(np.flatnonzero(model.jnt_qposadr == qpos_adr)[0])

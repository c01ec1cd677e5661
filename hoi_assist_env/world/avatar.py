"""The seated human avatar, built with MjSpec from a :class:`BodyProfile`.

Frames: the avatar faces +x of its pelvis frame, y to its left, z up. The pelvis body sits at
the hip-joint centre and is fixed in the world; legs are fixed (visible, colliding with the
robot). Upper body: a 3-DoF waist, a 2-DoF neck and per side a 3-DoF shoulder, an elbow, a
forearm rotation and a 2-DoF wrist (11 + 2 x 7 = 19 hinges, all named ``human_*``).

Joint sign conventions (both sides, so the same value means the same movement):
``*_flex`` positive bends forward (shoulder flexion, elbow flexion, waist and neck lean forward,
palm flexion); ``human_shoulder_abd_*`` positive lifts the arm away from the body;
``human_shoulder_rot_*`` and ``human_forearm_rot_*`` positive rotate internally (pronation);
``human_wrist_dev_*`` positive is ulnar deviation; ``human_waist_bend`` positive leans right.

The avatar is *kinematic*: the human driver writes its joint positions every step. Its
bodies are gravity compensated and its joints damped, so an undriven avatar holds its pose.
Its geoms collide with the robot only (the ``human`` group of
:mod:`hoi_assist_env.world.collision`): the robot cannot pass
through the human, while objects the human carries follow the hand kinematically.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hoi_assist_env.skeleton import SKELETON_JOINTS
from hoi_assist_env.world.anthropometry import BodyProfile
from hoi_assist_env.world.collision import CONAFFINITY, HUMAN

#: Skeleton sites, one per observed joint, in the observed skeleton's order.
SKELETON_SITES: tuple[str, ...] = SKELETON_JOINTS
#: the avatar's root body: every body of the avatar is in its subtree
AVATAR_ROOT_BODY = "human_pelvis"

SIDES = ("r", "l")

#: Hinge joints in tree order (waist, neck, right arm, left arm).
HUMAN_JOINTS: tuple[str, ...] = (
    "human_waist_flex",
    "human_waist_bend",
    "human_waist_twist",
    "human_neck_flex",
    "human_neck_twist",
    *(
        f"human_{j}_{s}"
        for s in SIDES
        for j in (
            "shoulder_flex",
            "shoulder_abd",
            "shoulder_rot",
            "elbow_flex",
            "forearm_rot",
            "wrist_flex",
            "wrist_dev",
        )
    ),
)

#: Joint ranges in radians (both sides alike).
JOINT_RANGES: dict[str, tuple[float, float]] = {
    "waist_flex": (-0.35, 0.90),
    "waist_bend": (-0.45, 0.45),
    "waist_twist": (-0.80, 0.80),
    "neck_flex": (-0.80, 1.00),
    "neck_twist": (-1.30, 1.30),
    "shoulder_flex": (-0.90, 3.00),
    "shoulder_abd": (-0.50, 2.80),
    "shoulder_rot": (-1.40, 1.40),
    "elbow_flex": (0.00, 2.50),
    "forearm_rot": (-1.50, 1.50),
    "wrist_flex": (-1.20, 1.20),
    "wrist_dev": (-0.45, 0.60),
}

#: The seated rest posture: forearms forward over the table edge, hands relaxed.
REST_POSE: dict[str, float] = {
    "human_waist_flex": 0.08,
    "human_neck_flex": 0.25,
    **{f"human_shoulder_flex_{s}": 0.40 for s in SIDES},
    **{f"human_shoulder_abd_{s}": 0.15 for s in SIDES},
    **{f"human_shoulder_rot_{s}": 0.15 for s in SIDES},
    **{f"human_elbow_flex_{s}": 1.45 for s in SIDES},
    **{f"human_forearm_rot_{s}": 0.9 for s in SIDES},
    **{f"human_wrist_flex_{s}": 0.15 for s in SIDES},
}

SKIN_RGBA = (0.87, 0.72, 0.60, 1.0)
TROUSERS_RGBA = (0.16, 0.20, 0.32, 1.0)
HAIR_RGBA = (0.20, 0.13, 0.08, 1.0)

_HINGE = mujoco.mjtJoint.mjJNT_HINGE
_CAPSULE = mujoco.mjtGeom.mjGEOM_CAPSULE
_SPHERE = mujoco.mjtGeom.mjGEOM_SPHERE
_BOX = mujoco.mjtGeom.mjGEOM_BOX
_ELLIPSOID = mujoco.mjtGeom.mjGEOM_ELLIPSOID


def _geom(body: mujoco.MjsBody, name: str, rgba, mass: float, **kwargs) -> mujoco.MjsGeom:
    geom = body.add_geom(name=name, rgba=rgba, mass=mass, group=0, **kwargs)
    geom.contype = HUMAN
    geom.conaffinity = CONAFFINITY[HUMAN]
    return geom


def _decor(body: mujoco.MjsBody, name: str, rgba, **kwargs) -> mujoco.MjsGeom:
    geom = body.add_geom(name=name, rgba=rgba, mass=0.0, group=0, **kwargs)
    geom.contype = 0
    geom.conaffinity = 0
    return geom


def _hinge(body: mujoco.MjsBody, name: str, axis, kind: str) -> None:
    lo, hi = JOINT_RANGES[kind]
    body.add_joint(
        name=name,
        type=_HINGE,
        axis=axis,
        range=[lo, hi],
        damping=4.0,
        armature=0.02,
    )


def _site(body: mujoco.MjsBody, name: str, pos) -> None:
    body.add_site(name=name, pos=pos, size=[0.012, 0, 0], rgba=[1.0, 0.9, 0.1, 1.0], group=4)


def add_avatar(spec: mujoco.MjSpec, body: BodyProfile, pelvis_pos: np.ndarray) -> None:
    """Add the seated avatar of ``body`` to ``spec``'s world body.

    Args:
        spec: the scene being built; gains bodies, joints, geoms and sites named ``human_*``.
        body: the subject's height, mass, handedness and clothing colour.
        pelvis_pos: (3,) world position of the hip-joint centre, metres. The avatar faces +x.
    """
    pelvis = _add_pelvis_and_legs(spec, body, np.asarray(pelvis_pos))
    torso = _add_torso(pelvis, body)
    _add_head(torso, body)
    for side, sgn in (("r", -1.0), ("l", 1.0)):
        _add_arm(torso, body, side, sgn)


def _add_pelvis_and_legs(spec: mujoco.MjSpec, body: BodyProfile, pelvis_pos: np.ndarray):
    """The pelvis body at ``pelvis_pos`` with the thighs, shanks, feet and hip sites; returns it."""
    H = body.height_m
    trousers = list(TROUSERS_RGBA)
    hip_half = 0.5 * body.length("hip_width")
    pelvis = spec.worldbody.add_body(name=AVATAR_ROOT_BODY, pos=list(pelvis_pos))
    pelvis.gravcomp = 1.0
    _geom(
        pelvis,
        "human_pelvis_geom",
        trousers,
        0.142 * body.mass_kg,
        type=_CAPSULE,
        size=[0.055 * H, 0, 0],
        fromto=[0.0, -0.55 * hip_half, 0.0, 0.0, 0.55 * hip_half, 0.0],
    )
    # Legs: thigh forward (sloping down if the seat is high), shank to a foot on the floor.
    thigh, shank, ankle_h = body.length("thigh"), body.length("shank"), body.length("ankle_height")
    knee_z_world = min(float(pelvis_pos[2]), ankle_h + shank)
    drop = float(pelvis_pos[2]) - knee_z_world
    knee_x = math.sqrt(max(thigh**2 - drop**2, 0.25 * thigh**2))
    for side, sgn in (("r", -1.0), ("l", 1.0)):
        y = sgn * 0.8 * hip_half
        knee = [knee_x, y, -drop]
        ankle = [knee_x, y, ankle_h - float(pelvis_pos[2])]
        _geom(
            pelvis,
            f"human_thigh_{side}",
            trousers,
            body.mass("thigh"),
            type=_CAPSULE,
            size=[0.034 * H, 0, 0],
            fromto=[0.0, y, 0.0, *knee],
        )
        _geom(
            pelvis,
            f"human_shank_{side}",
            trousers,
            body.mass("shank"),
            type=_CAPSULE,
            size=[0.024 * H, 0, 0],
            fromto=[*knee, *ankle],
        )
        foot_len = body.length("foot")
        _geom(
            pelvis,
            f"human_foot_{side}",
            [0.1, 0.1, 0.1, 1.0],
            body.mass("foot"),
            type=_BOX,
            size=[0.5 * foot_len, 0.02 * H, 0.5 * ankle_h],
            pos=[knee_x + 0.3 * foot_len, y, 0.5 * ankle_h - float(pelvis_pos[2])],
        )
        _site(pelvis, f"human_hip_{side}", [0.0, sgn * hip_half, 0.0])

    return pelvis


def _add_torso(pelvis, body: BodyProfile):
    """The torso body on ``pelvis`` (3-DoF waist at the hip centre); returns it."""
    H = body.height_m
    shirt = list(body.shirt_rgba)
    shoulder_half = 0.5 * body.length("shoulder_width")
    torso_len = body.length("torso")
    # Shoulders at torso_len above the waist.
    torso = pelvis.add_body(name="human_torso_body")
    torso.gravcomp = 1.0
    # Never let the avatar's tree sleep: it is driven by writing qpos, which does not wake it.
    torso.sleep = mujoco.mjtSleepPolicy.mjSLEEP_NEVER
    _hinge(torso, "human_waist_flex", [0, 1, 0], "waist_flex")
    _hinge(torso, "human_waist_bend", [1, 0, 0], "waist_bend")
    _hinge(torso, "human_waist_twist", [0, 0, 1], "waist_twist")
    chest_half = 0.5 * body.length("chest_width")
    _geom(
        torso,
        "human_abdomen",
        shirt,
        0.139 * body.mass_kg,
        type=_CAPSULE,
        size=[0.058 * H, 0, 0],
        fromto=[0.0, -0.6 * chest_half, 0.30 * torso_len, 0.0, 0.6 * chest_half, 0.30 * torso_len],
    )
    _geom(
        torso,
        "human_chest",
        shirt,
        0.216 * body.mass_kg,
        type=_CAPSULE,
        size=[0.060 * H, 0, 0],
        fromto=[0.0, -0.7 * chest_half, 0.70 * torso_len, 0.0, 0.7 * chest_half, 0.70 * torso_len],
    )
    _decor(
        torso,
        "human_shoulder_line",
        shirt,
        type=_CAPSULE,
        size=[0.028 * H, 0, 0],
        fromto=[0.0, -shoulder_half, 0.93 * torso_len, 0.0, shoulder_half, 0.93 * torso_len],
    )
    _site(torso, "human_torso", [0.0, 0.0, 0.5 * torso_len])
    _site(torso, "human_neck", [0.0, 0.0, torso_len])

    return torso


def _add_head(torso, body: BodyProfile) -> None:
    """Neck and head on ``torso``: a 2-DoF neck at the shoulder line."""
    H = body.height_m
    skin = list(SKIN_RGBA)
    torso_len = body.length("torso")
    head = torso.add_body(name="human_head_body", pos=[0.0, 0.0, torso_len])
    head.gravcomp = 1.0
    _hinge(head, "human_neck_flex", [0, 1, 0], "neck_flex")
    _hinge(head, "human_neck_twist", [0, 0, 1], "neck_twist")
    neck_len, head_len = body.length("neck"), body.length("head")
    _geom(
        head,
        "human_neck_geom",
        skin,
        0.2 * body.mass("head_neck"),
        type=_CAPSULE,
        size=[0.028 * H, 0, 0],
        fromto=[0.0, 0.0, 0.0, 0.0, 0.0, neck_len],
    )
    head_centre = [0.01 * H, 0.0, neck_len + 0.5 * head_len]
    _geom(
        head,
        "human_head_geom",
        skin,
        0.8 * body.mass("head_neck"),
        type=_ELLIPSOID,
        size=[0.052 * H, 0.045 * H, 0.5 * head_len],
        pos=head_centre,
    )
    _decor(
        head,
        "human_hair",
        list(HAIR_RGBA),
        type=_ELLIPSOID,
        size=[0.054 * H, 0.047 * H, 0.30 * head_len],
        pos=[0.0, 0.0, neck_len + 0.72 * head_len],
    )
    _decor(
        head,
        "human_nose",
        skin,
        type=_CAPSULE,
        size=[0.006 * H, 0, 0],
        fromto=[0.058 * H, 0.0, neck_len + 0.45 * head_len, 0.066 * H, 0.0, neck_len + 0.40 * head_len],
    )
    _site(head, "human_head", head_centre)


def _add_arm(torso, body: BodyProfile, side: str, sgn: float) -> None:
    """The ``side`` arm on ``torso`` (``sgn`` -1 right, +1 left): upper arm, forearm, hand and their sites."""
    H = body.height_m
    shirt = list(body.shirt_rgba)
    skin = list(SKIN_RGBA)
    shoulder_half = 0.5 * body.length("shoulder_width")
    torso_len = body.length("torso")
    upper, fore, hand_len = body.length("upper_arm"), body.length("forearm"), body.length("hand")
    arm = torso.add_body(name=f"human_upper_arm_{side}", pos=[0.0, sgn * shoulder_half, torso_len])
    arm.gravcomp = 1.0
    _hinge(arm, f"human_shoulder_flex_{side}", [0, -1, 0], "shoulder_flex")
    _hinge(arm, f"human_shoulder_abd_{side}", [-sgn, 0, 0], "shoulder_abd")
    _hinge(arm, f"human_shoulder_rot_{side}", [0, 0, -sgn], "shoulder_rot")
    _geom(
        arm,
        f"human_upper_arm_geom_{side}",
        shirt,
        body.mass("upper_arm"),
        type=_CAPSULE,
        size=[0.024 * H, 0, 0],
        fromto=[0.0, 0.0, -0.03 * H, 0.0, 0.0, -upper],
    )
    _site(arm, f"human_shoulder_{side}", [0.0, 0.0, 0.0])

    forearm = arm.add_body(name=f"human_forearm_{side}", pos=[0.0, 0.0, -upper])
    forearm.gravcomp = 1.0
    _hinge(forearm, f"human_elbow_flex_{side}", [0, -1, 0], "elbow_flex")
    _hinge(forearm, f"human_forearm_rot_{side}", [0, 0, -sgn], "forearm_rot")
    _geom(
        forearm,
        f"human_forearm_geom_{side}",
        skin,
        body.mass("forearm"),
        type=_CAPSULE,
        size=[0.019 * H, 0, 0],
        fromto=[0.0, 0.0, 0.0, 0.0, 0.0, -fore],
    )
    _site(forearm, f"human_elbow_{side}", [0.0, 0.0, 0.0])

    hand = forearm.add_body(name=f"human_hand_body_{side}", pos=[0.0, 0.0, -fore])
    hand.gravcomp = 1.0
    _hinge(hand, f"human_wrist_flex_{side}", [0, -1, 0], "wrist_flex")
    _hinge(hand, f"human_wrist_dev_{side}", [sgn, 0, 0], "wrist_dev")
    _geom(
        hand,
        f"human_hand_geom_{side}",
        skin,
        body.mass("hand"),
        type=_BOX,
        size=[0.025 * H, 0.008 * H, 0.5 * hand_len],
        pos=[0.0, 0.0, -0.5 * hand_len],
    )
    _site(hand, f"human_wrist_{side}", [0.0, 0.0, 0.0])
    _site(hand, f"human_hand_{side}", [0.0, 0.0, -0.5 * hand_len])
    _site(hand, f"human_fingertip_{side}", [0.0, 0.0, -hand_len])
    # Where a held object's grasp point sits: in front of the palm (medial side).
    _site(hand, f"human_grasp_{side}", [0.0, -sgn * 0.03 * H, -0.55 * hand_len])


def rest_qpos(model: mujoco.MjModel) -> dict[int, float]:
    """Map qpos address -> value for the rest posture (joints not listed rest at 0)."""
    return {int(model.jnt_qposadr[model.joint(name).id]): value for name, value in REST_POSE.items()}

"""Motion synthesis: each segment as keyframes solved onto the avatar with mink.

A segment's motion is a list of :class:`~hoi_assist_env.human.phases.Phase` s. Each phase ends at a keyframe -- a full joint
configuration solved by :class:`~hoi_assist_env.human.kinematics.AvatarIK` from a hand target
(reach, grasp, lift, bring to mouth, tilt to pour, hold to the ear, place, return) -- and the
driver moves between keyframes with a minimum-jerk time profile. Rhythmic parts (sipping,
talking, chewing, typing, writing, looking around while waiting) are small joint-space
oscillations around a solved keyframe, so they cost no extra IK.

Targets are computed from where the objects *are* in the simulation when the segment starts,
so hands reach the objects wherever they lie on the table. Every phase duration is scaled by
the subject's speed and drawn log-normally with the subject's timing noise; every hand target
is perturbed by the subject's motion noise.

Frames: world frame, metres, radians. The avatar faces +x.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from hoi_assist_env.human.hand_frames import (
    FACING_MOUTH,
    FINGERS_UP,
    GRASP_HEIGHT,
    PALM_DOWN,
    SIDE_GRASP,
    SIDE_SIGN,
    TOP_PINCH,
)
from hoi_assist_env.human.kinematics import AvatarIK, HandTarget
from hoi_assist_env.human.phases import (
    Attach,
    EatBiscuit,
    HandState,
    Phase,
    Release,
    Scene,
    TakeBiscuit,
)
from hoi_assist_env.human.subjects import SubjectProfile
from hoi_assist_env.timing import FPS
from hoi_assist_env.vocabulary import label_of
from hoi_assist_env.world.avatar import HUMAN_JOINTS, REST_POSE
from hoi_assist_env.world.geometry import rot_x, rot_y, rot_z
from hoi_assist_env.world.objects import object_info

#: A waiting human watches an object nearer than this (m, horizontally from the head) without
#: turning the waist (see ``SegmentPlanner._plan_wait``).
WATCH_STILL_M = 1.5
REST_Q = np.array([REST_POSE.get(name, 0.0) for name in HUMAN_JOINTS])
_J = {name: i for i, name in enumerate(HUMAN_JOINTS)}
#: Indices of each arm's seven joints in HUMAN_JOINTS.
ARM_INDICES = {s: [i for name, i in _J.items() if name.endswith(f"_{s}")] for s in ("r", "l")}


#: Default (min, max) seconds of the held part of the long actions -- talking, typing,
#: writing -- before the subject's speed factor (scenario ``v0`` and the datasets).
HOLD_S: dict[str, tuple[float, float]] = {"talk": (4.0, 12.0), "work": (3.0, 8.0), "solve": (3.0, 8.0)}


class SegmentPlanner:
    """Turns a segment label into phases for one subject.

    Args:
        ik: the subject's avatar IK.
        subject: speed, amplitude and noise figures, dominant hand.
        hold_s: (min, max) seconds of the held part of ``talk``, ``work`` and ``solve``, before
            the speed factor; actions left out keep :data:`HOLD_S` (a routine's long
            activities, :mod:`hoi_assist_env.human.routines`, set them).
    """

    def __init__(
        self, ik: AvatarIK, subject: SubjectProfile, hold_s: Mapping[str, tuple[float, float]] | None = None
    ) -> None:
        self.ik = ik
        self.subject = subject
        self.height = subject.body.height_m
        unknown = sorted(set(hold_s or {}) - set(HOLD_S))
        if unknown:
            raise ValueError(f"hold_s names actions {unknown} without a held part; valid: {list(HOLD_S)}")
        self.hold_s = {**HOLD_S, **(hold_s or {})}

    def _hold(self, action: str, rng: np.random.Generator) -> float:
        """Seconds of ``action``'s held part: uniform in its range, times the subject's speed."""
        lo, hi = self.hold_s[action]
        return float(rng.uniform(lo, hi)) * self.subject.speed

    # -- helpers ------------------------------------------------------------------------
    def duration(self, nominal: float, rng: np.random.Generator) -> float:
        """``nominal`` seconds scaled by the subject's speed, with log-normal timing noise."""
        noise = np.exp(rng.normal(0.0, self.subject.timing_noise))
        return float(max(nominal * self.subject.speed * noise, 2.0 / FPS))

    def _jitter(self, point: np.ndarray, rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
        return np.asarray(point, dtype=float) + rng.normal(0.0, self.subject.motion_noise_m * scale, size=3)

    def _solve(
        self, q: np.ndarray, targets: dict[str, HandTarget], orientation_cost: float | None = None
    ) -> np.ndarray:
        return self.ik.solve_robust(q, targets, REST_Q, orientation_cost=orientation_cost)

    def hold_point(self, side: str, scene: Scene) -> np.ndarray:
        """In front of the torso on the hand's side, above the table."""
        amp = self.subject.amplitude
        shoulder = scene.shoulders[side]
        return np.array([scene.torso[0] + 0.30 * amp, 0.55 * shoulder[1], scene.table_z + 0.16 * amp])

    def mouth(self, scene: Scene) -> np.ndarray:
        return scene.head + self.mouth_offset()

    def mouth_offset(self) -> np.ndarray:
        """Mouth relative to the head joint (world axes, upright head), metres."""
        return np.array([0.055 * self.height, 0.0, -0.035 * self.height])

    def ear_offset(self, side: str) -> np.ndarray:
        return np.array([0.0, SIDE_SIGN[side] * 0.05 * self.height, -0.01 * self.height])

    def ear(self, side: str, scene: Scene) -> np.ndarray:
        return scene.head + self.ear_offset(side)

    def _to_head(
        self, side: str, q: np.ndarray, offset: np.ndarray, rotation: np.ndarray, rng: np.random.Generator
    ) -> np.ndarray:
        """Bring the hand to ``offset`` from the head, where the head *ends up*.

        Solving moves the torso too, so the head target is re-read from the solution and
        solved once more (two passes settle within millimetres).
        """
        noise = rng.normal(0.0, 0.5 * self.subject.motion_noise_m, size=3)
        for _ in range(2):
            head, _ = self.ik.site_pose(q, "human_head")
            q = self._solve(q, {side: HandTarget(head + offset + noise, rotation)})
        return q

    def _approach_yaw(self, side: str, point: np.ndarray, scene: Scene) -> float:
        shoulder = scene.shoulders[side]
        return float(np.clip(np.arctan2(point[1] - shoulder[1], point[0] - shoulder[0]), -0.9, 0.9))

    def _rest(self, q_now: np.ndarray, rng: np.random.Generator, hands: HandState) -> np.ndarray:
        """The rest posture, keeping any arm that holds something where it is."""
        q = REST_Q + rng.normal(0.0, 0.02, size=REST_Q.shape)
        for side in ("r", "l"):
            if hands.held[side] not in (None, "biscuit"):
                q[ARM_INDICES[side]] = q_now[ARM_INDICES[side]]
        return self.ik.clip(q)

    def _oscillate(
        self, q: np.ndarray, joints: list[str], amplitude: float, period: float, total: float, rng
    ) -> list[Phase]:
        """Half-period phases alternating ``q`` +- ``amplitude`` on ``joints`` for ``total`` s."""
        phases, t, sign = [], 0.0, 1.0
        idx = [_J[j] for j in joints]
        while t < total:
            dq = np.zeros_like(q)
            dq[idx] = sign * amplitude * (0.7 + 0.6 * rng.random(len(idx)))
            half = self.duration(0.5 * period, rng)
            phases.append(Phase(half, self.ik.clip(q + dq)))
            t += half
            sign = -sign
        phases.append(Phase(self.duration(0.2, rng), q))
        return phases

    # -- segments -----------------------------------------------------------------------
    def plan(
        self, label: int, q_now: np.ndarray, scene: Scene, hands: HandState, rng: np.random.Generator
    ) -> list[Phase]:
        """Phases of segment ``label`` from configuration ``q_now`` (19,)."""
        action, obj = label_of(label)
        method = getattr(self, f"_plan_{action}")
        return method(obj, q_now, scene, hands, rng)

    def choose_side(self, obj: str, scene: Scene, hands: HandState) -> str:
        """The hand for ``obj``: the dominant one unless the object lies well on the other side."""
        preferred = self.subject.dominant_side
        y = scene.objects[obj].position[1]
        if preferred == "r" and y > 0.22 or preferred == "l" and y < -0.22:
            preferred = "l" if preferred == "r" else "r"
        side = hands.free_side(preferred)
        if side is None:
            raise RuntimeError(f"no free hand to take the {obj}")
        return side

    def _plan_idle(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        lo, hi = self.subject.pause_s
        total = float(rng.uniform(lo, hi))
        return [Phase(max(total, 2.0 / FPS), self._rest(q_now, rng, hands))]

    def _plan_wait(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        """Look toward where the object is (the counter or shelf) and back, hands at rest.

        The waist turns with the look only while the object is farther than
        :data:`WATCH_STILL_M` from the head: once it is near (in the robot's hand at the
        table), the human watches it come with the head alone, torso and hands still (turning
        the waist toward the robot swung the near hand 10-15 cm into the spots the robot was
        placing on).
        """
        rest = self._rest(q_now, rng, hands)
        target = scene.objects[obj].position
        yaw = float(np.arctan2(target[1] - scene.head[1], target[0] - scene.head[0]))
        look = rest.copy()
        look[_J["human_neck_twist"]] = np.clip(0.7 * yaw, -1.2, 1.2)
        if np.linalg.norm(np.asarray(target[:2]) - np.asarray(scene.head[:2])) > WATCH_STILL_M:
            look[_J["human_waist_twist"]] = np.clip(0.25 * yaw, -0.6, 0.6)
        look[_J["human_neck_flex"]] = 0.05
        return [
            Phase(self.duration(0.8, rng), look),
            Phase(self.duration(1.0, rng), look),
            Phase(self.duration(0.8, rng), rest),
        ]

    def _reach(self, side, point, yaw, q_now, rng, rotation=None) -> tuple[np.ndarray, np.ndarray]:
        """Pre-grasp 8 cm back along the approach and 3 cm up, then the grasp point itself."""
        rot = rot_z(yaw) @ SIDE_GRASP if rotation is None else rotation
        back = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        pre = self._solve(
            q_now, {side: HandTarget(self._jitter(point - 0.08 * back + [0, 0, 0.03], rng), rot)}
        )
        grasp = self._solve(pre, {side: HandTarget(point, rot)})
        return pre, grasp

    def _grasp_point(self, obj: str, scene: Scene) -> np.ndarray:
        return scene.objects[obj].at_height(GRASP_HEIGHT.get(obj, 0.5))

    def _plan_pick_up(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        if obj == "biscuit_box":
            side = self.choose_side(obj, scene, hands)
            box = scene.objects[obj]
            rot = TOP_PINCH[side]
            above = self._solve(q_now, {side: HandTarget(self._jitter(box.top + [0, 0, 0.08], rng), rot)})
            inside = self._solve(above, {side: HandTarget(box.top + [0, 0, 0.005], rot)})
            up = self._solve(inside, {side: HandTarget(self._jitter(box.top + [0, 0, 0.12], rng), rot)})
            return [
                Phase(self.duration(0.36, rng), above),
                Phase(self.duration(0.24, rng), inside, TakeBiscuit(side)),
                Phase(self.duration(0.28, rng), up),
            ]
        side = self.choose_side(obj, scene, hands)
        point = self._grasp_point(obj, scene)
        hands.origins[obj] = point.copy()
        yaw = self._approach_yaw(side, point, scene)
        pre, grasp = self._reach(side, point, yaw, q_now, rng)
        lift = self._solve(
            grasp, {side: HandTarget(self._jitter(self.hold_point(side, scene), rng), SIDE_GRASP)}
        )
        return [
            Phase(self.duration(0.36, rng), pre),
            Phase(self.duration(0.24, rng), grasp, Attach(side, obj)),
            Phase(self.duration(0.32, rng), lift),
        ]

    def _held_side(self, obj: str, hands: HandState) -> str:
        side = hands.side_holding(obj)
        if side is None:
            raise RuntimeError(f"precondition violated: the {obj} is not in hand")
        return side

    def _put_back(self, side, obj, q, scene, hands, rng) -> list[Phase]:
        """Carry ``obj`` back to where it was picked up, set it down, let go, hands to rest."""
        origin = hands.origins.get(obj, self._grasp_point(obj, scene))
        # Objects kept in a holder (the tube in its rack, the phone in its stand) go back exactly
        # where they came from; others land within a few millimetres of it.
        spread = 0.0 if object_info(obj).holder is not None else 0.005
        spot = scene.clip_to_reach(origin + np.concatenate([rng.normal(0.0, spread, size=2), [0.004]]))
        yaw = self._approach_yaw(side, spot, scene)
        # Set it down at the angle it was picked up: the hand's rotation at the grasp, held firmly.
        rot = hands.grasp_rotations.get(obj, rot_z(yaw) @ SIDE_GRASP)
        above = self._solve(q, {side: HandTarget(spot + [0, 0, 0.05], rot)}, orientation_cost=1.0)
        down = self._solve(above, {side: HandTarget(spot, rot)}, orientation_cost=1.0)
        after = HandState(held={**hands.held, side: None})
        back = self._solve(
            down,
            {side: HandTarget(spot - 0.08 * np.array([np.cos(yaw), np.sin(yaw), 0.0]) + [0, 0, 0.02], rot)},
        )
        return [
            Phase(self.duration(0.55, rng), above),
            Phase(self.duration(0.30, rng), down, Release(side, obj)),
            Phase(self.duration(0.25, rng), back),
            Phase(self.duration(0.50, rng), self._rest(back, rng, after)),
        ]

    def _plan_drink(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        side = self._held_side(obj, hands)
        height = scene.objects[obj].height
        lip = self.mouth_offset() + np.array([0.02, 0.0, -(1.0 - GRASP_HEIGHT.get(obj, 0.5)) * height])
        mouth = self._to_head(side, q_now, lip, SIDE_GRASP, rng)
        tilted = rot_y(-0.75 * self.subject.amplitude) @ SIDE_GRASP
        tilt = self._to_head(side, mouth, lip + [0.01, 0.0, 0.01], tilted, rng)
        sip_s = float(rng.uniform(1.0, 2.5)) * self.subject.speed
        sip = self._oscillate(tilt, ["human_neck_flex"], 0.04, 0.9, sip_s, rng)
        hold_at = HandTarget(self._jitter(self.hold_point(side, scene), rng), SIDE_GRASP)
        hold = self._solve(tilt, {side: hold_at})
        return [
            Phase(self.duration(0.70, rng), mouth),
            Phase(self.duration(0.40, rng), tilt),
            *sip,
            Phase(self.duration(0.35, rng), mouth),
            Phase(self.duration(0.55, rng), hold),
            *self._put_back(side, obj, hold, scene, hands, rng),
        ]

    def _plan_talk(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        side = self._held_side(obj, hands)
        ear = self._to_head(side, q_now, self.ear_offset(side), FINGERS_UP, rng)
        talk = self._oscillate(
            ear, ["human_waist_twist", "human_waist_flex"], 0.03, 3.0, self._hold("talk", rng), rng
        )
        hold_at = HandTarget(self._jitter(self.hold_point(side, scene), rng), SIDE_GRASP)
        hold = self._solve(ear, {side: hold_at})
        return [
            Phase(self.duration(0.80, rng), ear),
            *talk,
            Phase(self.duration(0.60, rng), hold),
            *self._put_back(side, obj, hold, scene, hands, rng),
        ]

    def _plan_eat(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        side = hands.side_holding("biscuit")
        if side is None:
            raise RuntimeError("precondition violated: no biscuit in hand to eat")
        # Fingers up in front of the mouth, palm toward the face, the biscuit at the fingertips.
        mouth = self._to_head(side, q_now, self.mouth_offset() + [0.04, 0.0, -0.02], FACING_MOUTH[side], rng)
        chew_s = float(rng.uniform(1.5, 3.0)) * self.subject.speed
        chew = self._oscillate(mouth, ["human_neck_flex"], 0.05, 0.6, chew_s, rng)
        after = HandState(held={**hands.held, side: None})
        return [
            Phase(self.duration(0.70, rng), mouth, EatBiscuit(side)),
            *chew,
            Phase(self.duration(0.60, rng), self._rest(mouth, rng, after)),
        ]

    def _pour(self, obj, receiver, q_now, scene, hands, rng) -> tuple[str, list[Phase]]:
        side = self._held_side(obj, hands)
        height = scene.objects[obj].height
        offset = SIDE_SIGN[side] * -0.06  # stand off on the hand's side of the receiver
        above_point = scene.objects[receiver].top + np.array(
            [0.0, -offset, 0.06 + GRASP_HEIGHT.get(obj, 0.5) * height]
        )
        above = self._solve(q_now, {side: HandTarget(self._jitter(above_point, rng, 0.5), SIDE_GRASP)})
        angle = np.sign(-offset) * 1.75 * min(self.subject.amplitude, 1.05)
        tilted = self._solve(above, {side: HandTarget(above_point + [0, 0, 0.02], rot_x(angle) @ SIDE_GRASP)})
        pour = self._oscillate(
            tilted,
            ["human_wrist_dev_" + side],
            0.05,
            1.2,
            float(rng.uniform(0.6, 1.4)) * self.subject.speed,
            rng,
        )
        return side, [
            Phase(self.duration(0.55, rng), above),
            Phase(self.duration(0.40, rng), tilted),
            *pour,
            Phase(self.duration(0.35, rng), above),
        ]

    def _plan_pour_into_mug(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        side, phases = self._pour(obj, "mug", q_now, scene, hands, rng)
        return phases + self._put_back(side, obj, phases[-1].q, scene, hands, rng)

    def _plan_pour_into_cup(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        return self._pour(obj, "cup", q_now, scene, hands, rng)[1]

    def _plan_pour_into_tube(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        return self._pour(obj, "test_tube", q_now, scene, hands, rng)[1]

    def _plan_approach(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        side = self.choose_side(obj, scene, hands)
        point = self._grasp_point(obj, scene)
        hands.origins[obj] = point.copy()
        yaw = self._approach_yaw(side, point, scene)
        pre, grasp = self._reach(side, point, yaw, q_now, rng)
        return [
            Phase(self.duration(0.55, rng), pre),
            Phase(self.duration(0.35, rng), grasp, Attach(side, obj)),
        ]

    def _plan_lift(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        side = self._held_side(obj, hands)
        lift_to = self.hold_point(side, scene) + [0, 0, 0.03 if obj == "test_tube" else 0.0]
        hold = self._solve(q_now, {side: HandTarget(self._jitter(lift_to, rng), SIDE_GRASP)})
        return [Phase(self.duration(0.60, rng), hold)]

    def _plan_check(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        side = self._held_side(obj, hands)
        look = self._to_head(side, q_now, np.array([0.28, SIDE_SIGN[side] * 0.04, -0.06]), SIDE_GRASP, rng)
        turn = self._oscillate(
            look,
            [f"human_forearm_rot_{side}", "human_neck_flex"],
            0.25,
            1.6,
            float(rng.uniform(1.5, 3.0)),
            rng,
        )
        hold = self._solve(
            look, {side: HandTarget(self._jitter(self.hold_point(side, scene), rng), SIDE_GRASP)}
        )
        return [Phase(self.duration(0.70, rng), look), *turn, Phase(self.duration(0.60, rng), hold)]

    def _plan_place(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        side = self._held_side(obj, hands)
        return self._put_back(side, obj, q_now, scene, hands, rng)[:2]

    def _plan_retreat(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        origin = hands.origins.get(obj, self._grasp_point(obj, scene))
        side = (
            "r"
            if abs(scene.shoulders["r"][1] - origin[1]) < abs(scene.shoulders["l"][1] - origin[1])
            else "l"
        )
        yaw = self._approach_yaw(side, origin, scene)
        back = self._solve(
            q_now,
            {side: HandTarget(origin - 0.10 * np.array([np.cos(yaw), np.sin(yaw), 0.0]) + [0, 0, 0.04])},
        )
        return [
            Phase(self.duration(0.30, rng), back),
            Phase(self.duration(0.55, rng), self._rest(back, rng, hands)),
        ]

    def _plan_work(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        laptop = scene.objects["laptop"]
        keys = laptop.position + laptop.rotation @ np.array([0.02, 0.0, 0.035])
        targets = {
            s: HandTarget(
                self._jitter(keys + laptop.rotation @ np.array([-0.02, SIDE_SIGN[s] * 0.07, 0.0]), rng),
                PALM_DOWN[s],
            )
            for s in ("r", "l")
        }
        typing_pose = self._solve(q_now, targets)
        typing = self._oscillate(
            typing_pose,
            ["human_wrist_flex_r", "human_wrist_flex_l", "human_elbow_flex_r"],
            0.06,
            0.35,
            self._hold("work", rng),
            rng,
        )
        return [
            Phase(self.duration(0.80, rng), typing_pose),
            *typing,
            Phase(self.duration(0.70, rng), self._rest(typing_pose, rng, hands)),
        ]

    def _plan_solve(self, obj, q_now, scene, hands, rng) -> list[Phase]:
        notebook = scene.objects["notebook"]
        side = self.subject.dominant_side
        page = notebook.position + np.array([0.0, 0.0, 0.045])
        write_pose = self._solve(q_now, {side: HandTarget(self._jitter(page, rng), PALM_DOWN[side])})
        writing = self._oscillate(
            write_pose,
            [f"human_wrist_dev_{side}", f"human_wrist_flex_{side}", "human_neck_flex"],
            0.08,
            0.5,
            self._hold("solve", rng),
            rng,
        )
        return [
            Phase(self.duration(0.80, rng), write_pose),
            *writing,
            Phase(self.duration(0.60, rng), self._rest(write_pose, rng, hands)),
        ]

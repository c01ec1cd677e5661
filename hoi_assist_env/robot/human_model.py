"""The human as the robot knows them: the perceived skeleton in the world frame, as capsules.

With camera perception the robot's only view of the human is the observer camera's skeleton
stream (:class:`~hoi_assist_env.perception.frame.Frame`: ``skeleton_3d + torso_camera`` in the
sensor frame, which the observer's calibrated pose takes to the world). :class:`PerceivedHuman`
keeps the last sighting of each joint (a non-finite joint is a missed detection: its last
position stands), smooths the joints against the sensor's noise and estimates their speeds, and
describes the body the robot keeps its clearance from as capsules along the bones
(:data:`BODY_CAPSULES`, radii that cover the avatar's limbs as a body model fitted to the
skeleton would). Seated people's legs are not in the upper-body skeleton: they are assumed under
the table in front of the hips, as far as a person of the perceived stature reaches
(:meth:`PerceivedHuman.stature_m` from the perceived torso, anthropometric fractions of
:mod:`hoi_assist_env.world.anthropometry`; :meth:`PerceivedHuman.footprints`, for the navigation
grid).

``observe_truth`` reads the avatar's own joints instead: the privileged path of
``perception="oracle"``, named as such.
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.skeleton import HAND_L, HAND_R, HEAD, N_JOINTS, NECK, TORSO
from hoi_assist_env.world.anthropometry import LENGTH_FRACTIONS

_SHOULDER_L, _ELBOW_L, _SHOULDER_R, _ELBOW_R, _HIP_L, _HIP_R = 3, 4, 6, 7, 9, 10

#: The body as capsules: (joint a, joint b, radius m, start, end). A capsule runs along the line
#: from a to b, from ``start`` metres past b (None: from a itself) to ``end`` metres past b
#: (negative: short of it); a == b is a sphere at the joint. The radii and extents cover the
#: avatar's geoms around its skeleton sites: head ellipsoid 8-10 cm, chest and abdomen 9-9.5 cm,
#: upper arms 3.8 cm, forearms 3 cm, hands boxes 8.5 x 4 x 1.3 cm (half) centred on the hand site
#: (the forearm's capsule runs on to the fingertips).
BODY_CAPSULES: tuple[tuple[int, int, float, float | None, float], ...] = (
    (HEAD, HEAD, 0.105, None, 0.0),
    (HEAD, NECK, 0.05, None, 0.0),
    (NECK, TORSO, 0.11, None, 0.0),
    (TORSO, _HIP_L, 0.10, None, 0.0),
    (TORSO, _HIP_R, 0.10, None, 0.0),
    (_SHOULDER_L, _SHOULDER_R, 0.05, None, 0.0),
    (_SHOULDER_L, _ELBOW_L, 0.045, None, 0.0),
    (_ELBOW_L, HAND_L, 0.045, None, 0.085),  # forearm and hand, to the fingertips
    (_SHOULDER_R, _ELBOW_R, 0.045, None, 0.0),
    (_ELBOW_R, HAND_R, 0.045, None, 0.085),
)
#: The capsules that move toward the robot (head, arms, hands): the IK keeps its open fingers
#: further from them (its model holds the fingers closed).
MOVING_CAPSULES: tuple[int, ...] = (0, 1, 6, 7, 8, 9)
#: How far a seated person's legs reach in front of the hips, as a fraction of stature: the thigh
#: held level (0.245 H) and the foot's part ahead of the ankle (0.8 of its 0.152 H).
LEGS_REACH_PER_STATURE = LENGTH_FRACTIONS["thigh"] + 0.8 * LENGTH_FRACTIONS["foot"]
#: Added to that reach (m): the stature estimate's noise (1 cm joints on a ~0.5 m torso) and shoes.
LEGS_REACH_MARGIN_M = 0.05
#: The stature assumed before the torso has been seen (m): the tallest adults.
STATURE_UNSEEN_M = 2.0
#: The statures the estimate is held within (m), those the anthropometry models.
STATURE_RANGE_M = (1.2, 2.2)
#: Half-width of the legs' footprint about the hips' midpoint (m).
LEGS_HALF_WIDTH_M = 0.22
#: Weight of a new sighting in the smoothed joints (exponential smoothing, per frame).
SMOOTHING = 0.35
#: Window of the speed estimate (frames): the displacement of the smoothed joints over it.
SPEED_WINDOW = 6


class PerceivedHuman:
    """The perceived human, world frame.

    Args:
        sensor_position: (3,) the observer camera's optical centre, world metres (calibration).
        sensor_axes: (3, 3) its sensor axes (x right, y up, z away) as columns, world frame.
        dt: seconds between frames.
    """

    def __init__(self, sensor_position: np.ndarray, sensor_axes: np.ndarray, dt: float) -> None:
        self.sensor_position = np.asarray(sensor_position, dtype=float).reshape(3)
        self.sensor_axes = np.asarray(sensor_axes, dtype=float).reshape(3, 3)
        self.dt = float(dt)
        self._a = np.array([c[0] for c in BODY_CAPSULES])
        self._b = np.array([c[1] for c in BODY_CAPSULES])
        #: (C,) capsule radii, metres
        self.radii = np.array([c[2] for c in BODY_CAPSULES])
        self._start = np.array([np.nan if c[3] is None else c[3] for c in BODY_CAPSULES])
        self._end = np.array([c[4] for c in BODY_CAPSULES])
        self.reset()

    def reset(self) -> None:
        """Forget the human (before each episode)."""
        #: (K, 3) smoothed joints, world metres; NaN until first seen
        self.joints = np.full((N_JOINTS, 3), np.nan)
        self._history = np.full((SPEED_WINDOW + 1, N_JOINTS, 3), np.nan)

    def observe(self, skeleton_3d: np.ndarray, torso_camera: np.ndarray) -> None:
        """Add one perceived frame: ``skeleton_3d`` (K, 3) torso frame, ``torso_camera`` (3,)
        sensor frame, metres. Non-finite joints (or a non-finite ``torso_camera``) are missed."""
        sensor = np.asarray(skeleton_3d, dtype=float) + np.asarray(torso_camera, dtype=float)
        self._add(self.sensor_position + sensor @ self.sensor_axes.T)

    def observe_truth(self, joints_world: np.ndarray) -> None:
        """Add the avatar's true joints (K, 3) world metres: **privileged** (``perception="oracle"``)."""
        self._add(np.asarray(joints_world, dtype=float))

    def _add(self, joints: np.ndarray) -> None:
        seen = np.all(np.isfinite(joints), axis=1)
        first = seen & ~np.all(np.isfinite(self.joints), axis=1)
        self.joints[first] = joints[first]
        update = seen & ~first
        self.joints[update] += SMOOTHING * (joints[update] - self.joints[update])
        self._history = np.roll(self._history, 1, axis=0)
        self._history[0] = self.joints

    def velocities(self) -> np.ndarray:
        """(K, 3) joint velocities, m/s, world frame: the smoothed joints' displacement over the
        last :data:`SPEED_WINDOW` frames (0 until there is such a window)."""
        moved = (self._history[0] - self._history[SPEED_WINDOW]) / (SPEED_WINDOW * self.dt)
        return np.where(np.isfinite(moved), moved, 0.0)

    def torso(self) -> np.ndarray:
        """(3,) the torso joint, world metres (NaN before the first sighting)."""
        return self.joints[TORSO].copy()

    def hands(self) -> np.ndarray:
        """(2, 3) the right and left hands, world metres."""
        return self.joints[[HAND_R, HAND_L]].copy()

    def capsules(self) -> tuple[np.ndarray, np.ndarray]:
        """The body: ``(ends, radii)``, ends (C, 2, 3) world metres, radii (C,) metres."""
        a, b = self.joints[self._a], self.joints[self._b]
        length = np.linalg.norm(b - a, axis=1, keepdims=True)
        along = np.divide(b - a, length, out=np.zeros_like(b), where=length > 1e-9)
        start = np.where(np.isnan(self._start)[:, None], a, b + self._start[:, None] * along)
        return np.stack([start, b + self._end[:, None] * along], axis=1), self.radii

    def capsule_velocities(self) -> np.ndarray:
        """(C, 3) each capsule's velocity, m/s, world frame: the mean of its two joints'."""
        v = self.velocities()
        return 0.5 * (v[self._a] + v[self._b])

    def stature_m(self) -> float:
        """The person's standing height (m) from the perceived torso: the distance from the hips'
        midpoint to the shoulders' over its anthropometric fraction (0.288 H), held within
        :data:`STATURE_RANGE_M`; :data:`STATURE_UNSEEN_M` before hips and shoulders are seen."""
        shoulders = 0.5 * (self.joints[_SHOULDER_L] + self.joints[_SHOULDER_R])
        hips = 0.5 * (self.joints[_HIP_L] + self.joints[_HIP_R])
        torso = float(np.linalg.norm(shoulders - hips))
        if not np.isfinite(torso):
            return STATURE_UNSEEN_M
        return float(np.clip(torso / LENGTH_FRACTIONS["torso"], *STATURE_RANGE_M))

    def legs_reach_m(self) -> float:
        """How far the seated legs reach in front of the hips (m), for the perceived stature."""
        return LEGS_REACH_PER_STATURE * self.stature_m() + LEGS_REACH_MARGIN_M

    def footprints(self) -> np.ndarray:
        """(F, 2, 2) the body's floor footprints (x-y boxes, lo and hi, world metres): each
        capsule's, and the seated legs' (:meth:`legs_reach_m` in front of the hips, facing away
        from the torso's back)."""
        ends, radii = self.capsules()
        lo = ends[:, :, :2].min(axis=1) - radii[:, None]
        hi = ends[:, :, :2].max(axis=1) + radii[:, None]
        hips = 0.5 * (self.joints[_HIP_L] + self.joints[_HIP_R])
        across = self.joints[_HIP_L, :2] - self.joints[_HIP_R, :2]
        facing = np.array([across[1], -across[0]])  # the right-hand normal of right -> left hips
        norm = np.linalg.norm(facing)
        boxes = [np.stack([lo, hi], axis=1)]
        reach = self.legs_reach_m()
        if norm > 1e-6:
            facing /= norm
            side = np.array([-facing[1], facing[0]])
            corners = np.array(
                [
                    hips[:2] + s * LEGS_HALF_WIDTH_M * side + f * reach * facing
                    for s in (-1, 1)
                    for f in (0, 1)
                ]
            )
            boxes.append(np.stack([corners.min(axis=0), corners.max(axis=0)])[None])
        return np.concatenate(boxes)

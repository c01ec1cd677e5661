"""Per-frame features from a :class:`Frame`, for the simple recogniser of the baselines.

Vector (length :data:`N_FEATURES`): the 11 skeleton joints in the torso frame (33), the hands'
velocities from the previous frame (6, m per frame), which object each hand holds (2 x 10
one-hot, the last slot "nothing"), each hand's distance to each object (2 x 9, m; 2.0 when the
object is not seen) and the objects' visibility flags (9).
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.skeleton import HAND_L, HAND_R
from hoi_assist_env.vocabulary import OBJECTS

N_OBJECTS = len(OBJECTS)
N_FEATURES = 33 + 6 + 2 * (N_OBJECTS + 1) + 2 * N_OBJECTS + N_OBJECTS
FAR_M = 2.0


class FeatureExtractor:
    """Stateful (it remembers the previous frame for velocities); call :meth:`reset` per episode."""

    def __init__(self) -> None:
        self._previous: np.ndarray | None = None

    def reset(self) -> None:
        self._previous = None

    def __call__(self, frame: Frame) -> np.ndarray:
        skeleton = np.asarray(frame.skeleton_3d, dtype=np.float64)
        hands = skeleton[[HAND_R, HAND_L]]
        velocity = np.zeros(6) if self._previous is None else (hands - self._previous).ravel()
        self._previous = hands
        held = np.zeros(2 * (N_OBJECTS + 1))
        for h, obj in enumerate(np.asarray(frame.held)[:2]):
            held[h * (N_OBJECTS + 1) + (int(obj) if obj >= 0 else N_OBJECTS)] = 1.0
        positions = np.asarray(frame.object_positions, dtype=np.float64)
        distances = np.linalg.norm(hands[:, None, :] - positions[None, :, :], axis=2)
        distances = np.where(np.isfinite(distances), np.minimum(distances, FAR_M), FAR_M)
        visible = np.asarray(frame.object_visible, dtype=np.float64)
        return np.concatenate([skeleton.ravel(), velocity, held, distances.ravel(), visible])


def episode_features(episode) -> np.ndarray:
    """(T, N_FEATURES) features of every frame of ``episode``."""
    extract = FeatureExtractor()
    return np.stack([extract(frame) for frame in episode.frames()])

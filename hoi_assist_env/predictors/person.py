"""Who is it? An enrolled person recognised by the bone lengths of the tracked skeleton.

A household robot serves the few people it lives with and can learn each one's routine; a
skeleton tracker measures their bones. :class:`PersonIdentifier` keeps, per person seen in
training (``Episode.subject_id``: the enrolment), the median length of each bone in
:data:`BONES` over the person's training frames (metres, from ``skeleton_3d``: joints in the
torso frame, so lengths do not depend on where the person stands). Online it averages the
lengths of the bones it sees (non-finite joints skipped: missed detections) and names the
enrolled person whose lengths lie nearest (Euclidean, metres), once ``min_frames`` frames have
measured every bone, and only if that person lies within :attr:`radius_m`: half the distance
between the two closest enrolled people (one enrolled person: 5 % of the norm of their
lengths). Anyone else -- a person left out of training, as in leave-one-subject-out -- is a
stranger (``None``), for whom a predictor uses what it learned from everyone.

It reads only the perceived skeleton, which a real robot has; it never reads truth.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

from hoi_assist_env.data.episode import Episode

#: Bones as joint-index pairs into the skeleton's (K, 3) rows (``Episode.skeleton_3d``'s joint
#: order): head-neck, neck-torso, both upper arms, both forearms, hip width, shoulder width and
#: torso to each hip.
BONES: tuple[tuple[int, int], ...] = (
    (0, 1),
    (1, 2),
    (3, 4),
    (4, 5),
    (6, 7),
    (7, 8),
    (9, 10),
    (3, 6),
    (2, 9),
    (2, 10),
)
_FROM = np.array([a for a, _ in BONES])
_TO = np.array([b for _, b in BONES])


def bone_lengths(skeleton: np.ndarray) -> np.ndarray:
    """(..., B) metres from (..., K, 3) joints (NaN where a joint is missing)."""
    skeleton = np.asarray(skeleton, dtype=np.float64)
    return np.linalg.norm(skeleton[..., _FROM, :] - skeleton[..., _TO, :], axis=-1)


class PersonIdentifier:
    """Recognises enrolled people by bone lengths (see the module docstring).

    Args:
        min_frames: frames with every bone measured before anyone is named.
    """

    def __init__(self, min_frames: int = 30) -> None:
        if int(min_frames) < 1:
            raise ValueError(f"min_frames must be >= 1, got {min_frames}")
        self.min_frames = int(min_frames)
        self.person_ids = np.zeros(0, dtype=np.int64)  # (P,)
        self.centroids_m = np.zeros((0, len(BONES)))  # (P, B) metres
        #: how near an enrolled person's lengths a measurement must be to be them, metres
        self.radius_m = 0.0
        self.reset()

    @staticmethod
    def _radius(centroids_m: np.ndarray) -> float:
        """Half the smallest distance between two enrolled people (one: 5 % of their norm), metres."""
        c = centroids_m
        if len(c) == 0:
            return 0.0
        if len(c) == 1:
            return 0.05 * float(np.linalg.norm(c[0]))
        gaps = np.linalg.norm(c[:, None] - c[None], axis=-1)
        return 0.5 * float(gaps[~np.eye(len(c), dtype=bool)].min())

    def fit(self, episodes: Sequence[Episode]) -> None:
        """Enrol each ``subject_id`` of ``episodes``: the median of each bone over their frames.
        A person whose every bone cannot be measured (joints never seen, or all at one point)
        is not enrolled: they stay a stranger."""
        ids, centroids = [], []
        for person in sorted({int(e.subject_id) for e in episodes}):
            lengths = np.concatenate(
                [bone_lengths(e.skeleton_3d) for e in episodes if e.subject_id == person]
            )
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN bones: checked below
                centroid = np.nanmedian(lengths, axis=0)
            if np.all(np.isfinite(centroid)) and np.all(centroid > 0):
                ids.append(person)
                centroids.append(centroid)
        self.restore(np.asarray(ids, dtype=np.int64), np.reshape(centroids, (len(ids), len(BONES))))

    def reset(self) -> None:
        """Forget the person in view (before each episode)."""
        self._sum = np.zeros(len(BONES))
        self._count = np.zeros(len(BONES))

    def observe(self, skeleton: np.ndarray) -> int | None:
        """Add one frame's (K, 3) joints; the person recognised so far (None: nobody yet, or a stranger)."""
        lengths = bone_lengths(skeleton)
        seen = np.isfinite(lengths)
        self._sum[seen] += lengths[seen]
        self._count[seen] += 1.0
        return self.person

    @property
    def person(self) -> int | None:
        """The enrolled person the frames so far measure, or None."""
        if len(self.person_ids) == 0 or self._count.min() < self.min_frames:
            return None
        distance = np.linalg.norm(self.centroids_m - self._sum / self._count, axis=1)
        nearest = int(np.argmin(distance))
        return int(self.person_ids[nearest]) if distance[nearest] <= self.radius_m else None

    def state(self) -> dict[str, np.ndarray]:
        return {"person_ids": self.person_ids, "person_bones_m": self.centroids_m}

    def restore(self, person_ids: np.ndarray, centroids_m: np.ndarray) -> None:
        """Set the enrolled people, (P,) ids and (P, B) lengths in metres (checked)."""
        ids = np.asarray(person_ids, dtype=np.int64).reshape(-1)
        c = np.asarray(centroids_m, dtype=np.float64)
        if c.shape != (ids.size, len(BONES)):
            raise ValueError(f"person bones must be ({ids.size}, {len(BONES)}) metres, got shape {c.shape}")
        if not np.all(np.isfinite(c)) or (c <= 0).any():
            raise ValueError("person bones must be finite positive lengths (a person never seen whole?)")
        if np.unique(ids).size != ids.size:
            raise ValueError(f"person ids must be distinct, got {ids.tolist()}")
        self.person_ids, self.centroids_m = ids, c
        self.radius_m = self._radius(c)

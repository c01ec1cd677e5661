"""Eq. 2's object part: GWR_o's object classes from appearance, and the object the hands deal with.

GWR_o learns the 17 colour/shape features of each object's crop in the observer image
(``perception.appearance``), scaled so that every feature has standard deviation ``spread``;
each unit is labelled with the object class of the samples it wins by majority vote, and a unit
that won none takes the class of its nearest voted unit (:func:`label_every_unit`), or an unseen
subject's object could come out as no object at all. The *involved* object of a frame is the
object in a hand, else the visible object nearest to a hand within :data:`NEAR_HAND_M`
(:func:`involved_objects`); its GWR_o class, one-hot, is the context GWR_a learns with.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.perception.appearance import N_APPEARANCE
from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.predictors.features import N_OBJECTS
from hoi_assist_env.predictors.gwr.network import GWR, GWRParams
from hoi_assist_env.skeleton import HAND_L, HAND_R

#: A visible object this near a hand (m) is the involved one when neither hand holds one.
NEAR_HAND_M = 0.35
#: Appearance features -> class entries kept before the cache is emptied.
_CACHE_SIZE = 4096


def label_every_unit(net: GWR, votes: np.ndarray) -> np.ndarray:
    """(size,) class of each unit of ``net``: its majority vote, else its nearest voted unit's.

    A unit that won no training sample would otherwise classify a novel appearance as nothing
    (-1) -- for an unseen subject's can, the whole episode loses its object context. Holes: -1.
    """
    n = net.size
    voted = votes.sum(axis=1) > 0
    out = np.where(voted, votes.argmax(axis=1), -1)
    alive = net.alive[:n]
    if voted.any():
        w = net.weights[:n].astype(np.float64)
        anchors = np.flatnonzero(voted & alive)
        for u in np.flatnonzero(~voted & alive):
            d2 = ((w[anchors] - w[u]) ** 2) @ net.feature_weights
            out[u] = out[anchors[int(np.argmin(d2))]]
    out[~alive] = -1
    return out


def involved_objects(
    held: np.ndarray, skeleton_3d: np.ndarray, object_positions: np.ndarray, object_visible: np.ndarray
) -> np.ndarray:
    """(T,) vocabulary index of the object the hands deal with in each frame (-1: none).

    The object in a hand (the first hand holding one), else the visible object nearest to a hand
    within ``NEAR_HAND_M``. Inputs: ``held`` (T, 2), ``skeleton_3d`` (T, 11, 3) and
    ``object_positions`` (T, 9, 3) in m, ``object_visible`` (T, 9).
    """
    held = np.asarray(held).reshape(-1, 2)
    t = len(held)
    hands = np.asarray(skeleton_3d).reshape(t, -1, 3)[:, [HAND_R, HAND_L]]
    positions = np.asarray(object_positions).reshape(t, -1, 3)
    distances = np.linalg.norm(hands[:, :, None, :] - positions[:, None, :, :], axis=3).min(axis=1)
    visible = np.asarray(object_visible).reshape(t, -1)
    distances = np.where(visible & np.isfinite(distances), distances, np.inf)
    best = np.argmin(distances, axis=1)
    near = np.where(distances[np.arange(t), best] <= NEAR_HAND_M, best, -1)
    first_held = np.where(held[:, 0] >= 0, held[:, 0], held[:, 1])
    return np.where(first_held >= 0, first_held, near).astype(np.int64)


def involved_object(frame: Frame) -> int:
    """Vocabulary index of the object the hands deal with in one frame (-1: none)."""
    return int(
        involved_objects(
            np.asarray(frame.held)[None],
            np.asarray(frame.skeleton_3d)[None],
            np.asarray(frame.object_positions)[None],
            np.asarray(frame.object_visible)[None],
        )[0]
    )


class ObjectClasses:
    """GWR_o and the object class of each of its units (see the module docstring).

    Args:
        params: GWR_o's learning parameters.
        max_neurons: its cap.
    """

    def __init__(self, params: GWRParams, max_neurons: int) -> None:
        self.net = GWR(N_APPEARANCE, params, max_neurons=max_neurons)
        self.appearance_mean = np.zeros(N_APPEARANCE)
        self.appearance_std = np.ones(N_APPEARANCE)
        #: (size,) object class of each GWR_o unit (-1: none)
        self.object_of_unit = np.zeros(0, dtype=np.int64)
        self._cache: dict[bytes, int] = {}  # appearance features -> class

    def fit(self, episodes: Sequence[Episode], epochs: int, spread: float) -> None:
        """Train GWR_o on every finite object appearance of ``episodes`` (labelled by the object
        it belongs to), features scaled to standard deviation ``spread``; then label its units."""
        samples, classes = [], []
        for e in episodes:
            for obj in range(N_OBJECTS):
                if np.all(np.isfinite(e.object_appearance[obj])):
                    samples.append(e.object_appearance[obj])
                    classes.append(obj)
        if samples:
            samples = np.asarray(samples, dtype=np.float64)
            self.appearance_mean = samples.mean(axis=0)
            std = samples.std(axis=0)
            self.appearance_std = np.where(std > 1e-6, std, 1.0) / spread
            z = (samples - self.appearance_mean) / self.appearance_std
            self.net.fit(z, epochs)
            votes = np.zeros((self.net.size, N_OBJECTS))
            np.add.at(votes, (self.net.best_batch(z), classes), 1.0)
            self.object_of_unit = label_every_unit(self.net, votes)
        self._cache.clear()

    def classify(self, appearance: np.ndarray) -> int:
        """GWR_o's class for one object's appearance features (N_APPEARANCE,) (-1: none or not
        finite)."""
        appearance = np.asarray(appearance, dtype=np.float64)
        key = appearance.tobytes()  # an episode's appearance features repeat on every frame
        cls = self._cache.get(key)
        if cls is None:
            cls = -1
            if np.all(np.isfinite(appearance)):
                unit, _ = self.net.best((appearance - self.appearance_mean) / self.appearance_std)
                cls = int(self.object_of_unit[unit]) if unit < self.object_of_unit.size else -1
            if len(self._cache) > _CACHE_SIZE:
                self._cache.clear()
            self._cache[key] = cls
        return cls

    def onehot(self, frame: Frame) -> np.ndarray:
        """(N_OBJECTS,) the one-hot of GWR_o's class for the frame's involved object (zeros: none)."""
        onehot = np.zeros(N_OBJECTS)
        obj = involved_object(frame)
        if obj >= 0 and frame.object_appearance is not None:
            cls = self.classify(frame.object_appearance[obj])
            if cls >= 0:
                onehot[cls] = 1.0
        return onehot

    def onehots(self, episode: Episode, frames: np.ndarray) -> np.ndarray:
        """(len(frames), N_OBJECTS) :meth:`onehot` for the given frames of a whole episode."""
        objects = involved_objects(
            episode.held[frames],
            episode.skeleton_3d[frames],
            episode.object_positions[frames],
            episode.object_visible[frames],
        )
        classes = np.array([self.classify(a) for a in episode.object_appearance] + [-1])
        cls = classes[objects]  # objects == -1 picks the trailing -1
        onehot = np.zeros((len(frames), N_OBJECTS))
        has = cls >= 0
        onehot[np.flatnonzero(has), cls[has]] = 1.0
        return onehot

    def state(self) -> dict[str, np.ndarray]:
        """The arrays a checkpoint keeps (GWR_o's under ``o_``)."""
        return {
            **self.net.state("o_"),
            "appearance_mean": self.appearance_mean,
            "appearance_std": self.appearance_std,
            "object_of_unit": self.object_of_unit,
        }

    def restore(self, arrays: dict[str, np.ndarray]) -> None:
        """Back to the state :meth:`state` saved."""
        self.net.restore(arrays, "o_")
        self.appearance_mean = np.asarray(arrays["appearance_mean"], dtype=np.float64)
        self.appearance_std = np.asarray(arrays["appearance_std"], dtype=np.float64)
        self.object_of_unit = np.asarray(arrays["object_of_unit"], dtype=np.int64)
        self._cache.clear()

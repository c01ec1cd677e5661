"""Eq. 2's object part: GWR_o's object classes from appearance, and the object the hands deal with.

GWR_o learns the 17 colour/shape features of each object's crop in the observer image
(``perception.appearance``), scaled so that every feature has standard deviation ``spread``;
each unit is labelled with the object class of the samples it wins by majority vote, and a unit
that won none takes the class of its nearest voted unit (:func:`label_every_unit`), or an unseen
subject's object could come out as no object at all.

The object context GWR_a learns with (Eq. 2's one-hot), by :data:`OBJECT_CONTEXTS`:

- ``"held"``: the *involved* object of a frame -- the object in a hand (the dataset's ``held``,
  which the simulator knows exactly), else the visible object nearest to a hand within
  :data:`NEAR_HAND_M` (:func:`involved_objects`) -- its GWR_o class, one-hot;
- ``"near_hands"`` (the first paper's, without ``held``): every visible object within
  :data:`NEAR_HAND_M` of a hand (:func:`objects_near_hands`), each classified by GWR_o, the
  classes merged into one vector ("when more than one object appears in one action sequence,
  [...] the resulting one-hot-encoded labels are merged into one fixed dimension vector"): the
  can and the mug together while pouring.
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
#: The object contexts :class:`ObjectClasses` builds (see the module docstring).
OBJECT_CONTEXTS = ("held", "near_hands")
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


def hand_distances(
    skeleton_3d: np.ndarray, object_positions: np.ndarray, object_visible: np.ndarray
) -> np.ndarray:
    """(T, 9) distance (m) from each object to the nearer hand, inf where the object is not
    visible or not located. Inputs: ``skeleton_3d`` (T, 11, 3) and ``object_positions`` (T, 9, 3)
    in m, ``object_visible`` (T, 9)."""
    positions = np.asarray(object_positions)
    t = len(positions)
    positions = positions.reshape(t, -1, 3)
    hands = np.asarray(skeleton_3d).reshape(t, -1, 3)[:, [HAND_R, HAND_L]]
    distances = np.linalg.norm(hands[:, :, None, :] - positions[:, None, :, :], axis=3).min(axis=1)
    visible = np.asarray(object_visible).reshape(t, -1)
    return np.where(visible & np.isfinite(distances), distances, np.inf)


def involved_objects(
    held: np.ndarray, skeleton_3d: np.ndarray, object_positions: np.ndarray, object_visible: np.ndarray
) -> np.ndarray:
    """(T,) vocabulary index of the object the hands deal with in each frame (-1: none).

    The object in a hand (the first hand holding one), else the visible object nearest to a hand
    within ``NEAR_HAND_M``. Inputs: ``held`` (T, 2), the rest as :func:`hand_distances`.
    """
    held = np.asarray(held).reshape(-1, 2)
    t = len(held)
    distances = hand_distances(skeleton_3d, object_positions, object_visible)
    best = np.argmin(distances, axis=1)
    near = np.where(distances[np.arange(t), best] <= NEAR_HAND_M, best, -1)
    first_held = np.where(held[:, 0] >= 0, held[:, 0], held[:, 1])
    return np.where(first_held >= 0, first_held, near).astype(np.int64)


def objects_near_hands(
    skeleton_3d: np.ndarray, object_positions: np.ndarray, object_visible: np.ndarray
) -> np.ndarray:
    """(T, 9) whether each object is visible within ``NEAR_HAND_M`` of a hand, per frame (inputs
    as :func:`hand_distances`); reads no ``held`` state."""
    return hand_distances(skeleton_3d, object_positions, object_visible) <= NEAR_HAND_M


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
        context: which objects make the context vector, one of :data:`OBJECT_CONTEXTS`.
    """

    def __init__(self, params: GWRParams, max_neurons: int, context: str = "held") -> None:
        if context not in OBJECT_CONTEXTS:
            raise ValueError(f"object_context must be one of {list(OBJECT_CONTEXTS)}, got {context!r}")
        self.context = context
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
        """(N_OBJECTS,) the frame's object context: the GWR_o class(es), one-hot or merged, of
        its involved object or of the objects near its hands (zeros: none)."""
        rows = self._context_rows(
            np.asarray(frame.held)[None],
            np.asarray(frame.skeleton_3d)[None],
            np.asarray(frame.object_positions)[None],
            np.asarray(frame.object_visible)[None],
        )
        classes = np.full(rows.shape[1], -1)  # only the chosen objects are classified: per frame
        if frame.object_appearance is not None:
            for obj in np.flatnonzero(rows[0]):
                classes[obj] = self.classify(frame.object_appearance[obj])
        return self._encode(rows, classes)[0]

    def onehots(self, episode: Episode, frames: np.ndarray) -> np.ndarray:
        """(len(frames), N_OBJECTS) :meth:`onehot` for the given frames of a whole episode."""
        rows = self._context_rows(
            episode.held[frames],
            episode.skeleton_3d[frames],
            episode.object_positions[frames],
            episode.object_visible[frames],
        )
        classes = np.array([self.classify(a) for a in episode.object_appearance])
        return self._encode(rows, classes)

    def _context_rows(self, held, skeleton_3d, object_positions, object_visible) -> np.ndarray:
        """(T, 9) bool: the objects whose classes make each frame's context."""
        if self.context == "near_hands":
            return objects_near_hands(skeleton_3d, object_positions, object_visible)
        objects = involved_objects(held, skeleton_3d, object_positions, object_visible)
        rows = np.zeros((len(objects), N_OBJECTS), dtype=bool)
        has = objects >= 0
        rows[np.flatnonzero(has), objects[has]] = True
        return rows

    @staticmethod
    def _encode(rows: np.ndarray, classes: np.ndarray) -> np.ndarray:
        """(T, N_OBJECTS) with 1 at the GWR_o class of every chosen object of ``rows`` (T, 9);
        ``classes`` (9,) each object's class (-1: none)."""
        out = np.zeros((len(rows), N_OBJECTS))
        t, obj = np.nonzero(rows & (classes >= 0)[None, :])
        out[t, classes[obj]] = 1.0
        return out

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

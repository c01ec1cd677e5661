"""The ``gwr`` predictor: the first paper's hierarchy of GWR networks with action chains.

Streams (Section III-A): GWR_p learns body poses ``p`` (the 11 joints in the torso frame,
33 values), GWR_m body motion ``m`` (frame differences of ``p``), GWR_o object appearance (the
17 colour/shape features of the object's crop in the observer image, see
``perception.appearance``), labelled with object classes by majority vote of the samples each
neuron wins -- a unit that won none takes the class of its nearest voted unit, or an unseen
subject's object could come out as no object at all. Eq. 1: the best-unit
weights of GWR_p and GWR_m are delay-embedded with lag ``lag`` = 3 over the components that fit
in ``window`` = 15 frames: t, t-3, ..., t-12, five per stream, so the embedding spans 13 frames
(the paper states segments of 15 video frames; ``window`` is also the majority vote's length). Eq. 2: the two embeddings and the one-hot of the GWR_o class of
the *involved* object -- the object in a hand, else the visible object nearest to a hand within
0.35 m, else none -- form the action-object segment that GWR_a learns with temporal and label
links (Algorithm 1, Eqs. 3, 5).

Online (Section III-C/D): the current label is Eq. 6 on GWR_a's best unit, with a majority
vote over the last ``window`` frames (the paper's vote per sequence, made causal). Read-outs of
the *next segment* (``readout``):

- ``"strongest"`` -- the paper's rule: follow the strongest outgoing temporal link
  (self-links skipped) until a unit whose Eq. 6 label differs from the current one;
- ``"beam"`` (ours) -- the same over the three strongest links per unit with a beam of eight
  paths, precomputed per unit: the label with the most probability mass;
- ``"next_links"`` (ours, the default) -- Eq. 5's label links learned for the label of the
  *next* segment instead of the current one (one pass over the training segments after
  training, activity-weighted, normalised like Eq. 6's by inverse label frequency and inverse
  activation count); the time to the next segment is the unit's mean over the training frames
  it won.

Why the default is not the chain: units are shared between a pick-up and the put-down at the
end of the use that follows it (same poses, same object in the hand) and Eq. 6's inverse class
frequency labels those units with the rarer pick-up label, so from inside "drink mug" the chain
reaches a "pick_up mug" unit first and predicts the segment that came *before*; a first-order
chain over shared units cannot see which way it runs. The next-segment label links learn what
followed each unit in training instead. The predicted next tuple gets the same causal
majority vote over ``next_window`` frames (its share of the votes is the confidence).

*Need forecast* (``Prediction.need_probs``): every temporal link followed with its weight, one
second at a time, the label links read at each step (:mod:`~hoi_assist_env.predictors.gwr.needs`),
averaged over the last ``next_window`` frames as the next tuple is voted. (Chaining the
``next_links`` read-out the same way is not built.)

*Horizon to steps*: consecutive frames often share a best unit, so one step along the chain
lasts on average ``dwell`` frames (the mean length of best-unit runs on the training segments);
:meth:`GWRPredictor.label_ahead` is the paper's multi-step prediction -- ``ceil(horizon_s * 30 /
dwell)`` strongest-link steps from the current best unit, Eq. 6 on the unit reached (``horizon_s``
= 0.5 s: 15 frames, ``ceil(15 / dwell)`` steps). For the chain read-outs the next segment's
``horizon_s`` is the steps to reach it times ``dwell / 30``.

Table I values are the defaults of the learning parameters (``activation_threshold``,
``firing_threshold``, ``eps_b``, ``eps_n``, ``tau_b``, ``tau_n``, ``kappa``, ``max_edge_age``,
``epochs``, ``mu``, ``gamma``) and ``window`` / ``lag``. Ours, where the paper is silent:

- the skeleton is smoothed by a causal exponential filter (weight ``smoothing`` = 0.2 on the new
  frame) before poses and motions are taken -- with 1 cm sensor jitter a raw frame difference
  is mostly noise;
- inputs are scaled -- poses and motions by one global factor each so that their mean distance
  to the training mean is ``input_scale`` (0.05), appearance features so that each has standard
  deviation 0.05 -- so that a_T = 0.98 (insert beyond a distance of 0.02) means "two fifths of
  the typical spread" in every stream;
- GWR_a's weighted distance gives each embedded pose/motion component the weight
  ``1 / (2 * components)`` and each object dimension ``object_weight * 0.5 * input_scale**2``,
  so an object mismatch (two one-hot entries) weighs like one typical body spread;
- each network is capped at ``max_neurons`` = (600, 300, 200, 1000) for (p, m, o, a): no insertion
  beyond, which bounds memory and latency;
- ``link_epochs`` > 0 keeps only the temporal and label links of the last epochs (0: every
  epoch, as Algorithm 1); training frames may be subsampled with ``stride`` (1: all).

``smoothing`` = 0.2, GWR_m's cap of 300 and the ``next_links`` read-out were chosen by a small
search on validation splits of the training subjects (the README lists it); the other values of
ours were set once and not searched.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.metrics import next_segment_labels, segments_of
from hoi_assist_env.perception.appearance import N_APPEARANCE
from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.predictors.base import NEED_HORIZONS_S, NO_PREDICTION, BasePredictor, Prediction
from hoi_assist_env.predictors.features import N_OBJECTS
from hoi_assist_env.predictors.gwr.associative import AssociativeGWR
from hoi_assist_env.predictors.gwr.needs import ChainNeeds
from hoi_assist_env.predictors.gwr.network import GWR, GWRParams
from hoi_assist_env.skeleton import HAND_L, HAND_R
from hoi_assist_env.vocabulary import LABELS

N_LABELS = len(LABELS)
NEAR_HAND_M = 0.35
READOUTS = ("strongest", "beam", "next_links")


def frames_to_boundary(labels: np.ndarray) -> np.ndarray:
    """(T,) frames from each frame to the end of its segment (1 on a segment's last frame)."""
    out = np.zeros(len(labels))
    for _, start, end in segments_of(np.asarray(labels)):
        out[start:end] = np.arange(end - start, 0, -1)
    return out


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


class GWRPredictor(BasePredictor):
    """See the module docstring. Defaults are the paper's Table I."""

    name = "gwr"
    uses_appearance = True
    learns = True
    forecasts_needs = True
    can_rollout = True

    def __init__(
        self,
        commit_threshold: float = 0.5,
        activation_threshold: float = 0.98,
        firing_threshold: float = 0.1,
        eps_b: float = 0.1,
        eps_n: float = 0.01,
        tau_b: float = 0.3,
        tau_n: float = 0.1,
        kappa: float = 1.05,
        max_edge_age: tuple[int, int, int] = (100, 100, 200),
        epochs: int = 50,
        mu: float = 0.3,
        gamma: float = 0.5,
        window: int = 15,
        lag: int = 3,
        horizon_s: float = 0.5,
        stride: int = 1,
        max_neurons: tuple[int, int, int, int] = (600, 300, 200, 1000),
        max_chain: int = 60,
        input_scale: float = 0.05,
        smoothing: float = 0.2,
        next_window: int = 15,
        readout: str = "next_links",
        object_weight: float = 1.0,
        link_epochs: int = 0,
    ) -> None:
        super().__init__(commit_threshold)
        if window < lag or lag < 1:
            raise ValueError(f"need window >= lag >= 1, got window={window}, lag={lag}")
        self.options = {
            "activation_threshold": activation_threshold,
            "firing_threshold": firing_threshold,
            "eps_b": eps_b,
            "eps_n": eps_n,
            "tau_b": tau_b,
            "tau_n": tau_n,
            "kappa": kappa,
            "max_edge_age": list(max_edge_age),
            "epochs": int(epochs),
            "mu": mu,
            "gamma": gamma,
            "window": int(window),
            "lag": int(lag),
            "horizon_s": horizon_s,
            "stride": int(stride),
            "max_neurons": list(max_neurons),
            "max_chain": int(max_chain),
            "input_scale": float(input_scale),
            "smoothing": float(smoothing),
            "next_window": int(next_window),
            "readout": readout,
            "object_weight": float(object_weight),
            "link_epochs": int(link_epochs),
        }
        if readout not in READOUTS:
            raise ValueError(f"readout must be one of {list(READOUTS)}, got {readout!r}")
        if not 0 <= link_epochs <= epochs:
            raise ValueError(f"link_epochs must be in [0, epochs={epochs}], got {link_epochs}")
        if horizon_s <= 0:
            raise ValueError(f"horizon_s must be > 0, got {horizon_s}")
        if object_weight <= 0:
            raise ValueError(f"object_weight must be > 0, got {object_weight}")
        if not 0.0 < smoothing <= 1.0:
            raise ValueError(f"smoothing must be in (0, 1], got {smoothing}")
        self.components = int(math.ceil(window / lag))
        self.lags = np.arange(self.components) * lag
        base = dict(
            activation_threshold=activation_threshold,
            firing_threshold=firing_threshold,
            eps_b=eps_b,
            eps_n=eps_n,
            tau_b=tau_b,
            tau_n=tau_n,
            kappa=kappa,
        )
        self.gwr_p = GWR(33, GWRParams(**base, max_edge_age=max_edge_age[0]), max_neurons=max_neurons[0])
        self.gwr_m = GWR(33, GWRParams(**base, max_edge_age=max_edge_age[1]), max_neurons=max_neurons[1])
        self.gwr_o = GWR(
            N_APPEARANCE, GWRParams(**base, max_edge_age=max_edge_age[1]), max_neurons=max_neurons[2]
        )
        dim_a = 2 * 33 * self.components + N_OBJECTS
        # Body part: the mean squared distance between the 2 x components embedded pose/motion
        # vectors; object part: a mismatch (two one-hot entries) weighs like a body difference
        # of one typical spread -- the two halves of a segment count equally.
        part_weights = (1.0 / (2 * self.components), object_weight * 0.5 * input_scale**2)
        self.gwr_a = AssociativeGWR(
            dim_a,
            N_LABELS,
            N_OBJECTS,
            GWRParams(**base, max_edge_age=max_edge_age[2]),
            mu=mu,
            gamma=gamma,
            max_neurons=max_neurons[3],
            part_weights=part_weights,
        )
        self.scales = np.ones(3)  # pose, motion (global factors); appearance uses per-feature std
        self.pose_mean = np.zeros(33)
        self.appearance_mean = np.zeros(N_APPEARANCE)
        self.appearance_std = np.ones(N_APPEARANCE)
        self.object_of_unit = np.zeros(0, dtype=np.int64)
        self._object_classes: dict[bytes, int] = {}  # appearance features -> GWR_o class
        self.dwell = 1.0
        self._beam: tuple[np.ndarray, np.ndarray] | None = None
        self.next_links = np.zeros((0, N_LABELS))  # (GWR_a size, labels) after training
        self.frames_to_next = np.zeros(0)
        self._chain_needs: ChainNeeds | None = None  # the need forecast's tables, built on first use
        self.fitted = False
        self.reset()

    def config(self) -> dict:
        return {**super().config(), **self.options}

    # ------------------------------------------------------------------ encoding
    def _smoothed(self, skeletons: np.ndarray) -> np.ndarray:
        """(T, 33) skeletons after the causal exponential filter the online path applies."""
        alpha = self.options["smoothing"]
        out = np.empty((len(skeletons), 33))
        state = None
        for t, s in enumerate(np.asarray(skeletons, dtype=np.float64).reshape(len(skeletons), -1)):
            state = s if state is None else (1.0 - alpha) * state + alpha * s
            out[t] = state
        return out

    def _pose(self, skeleton: np.ndarray) -> np.ndarray:
        return (np.asarray(skeleton, dtype=np.float64).reshape(-1) - self.pose_mean) / self.scales[0]

    def _object_class(self, appearance: np.ndarray) -> int:
        """GWR_o's class for one object's appearance features (-1: none or not finite)."""
        appearance = np.asarray(appearance, dtype=np.float64)
        key = appearance.tobytes()  # an episode's appearance features repeat on every frame
        cls = self._object_classes.get(key)
        if cls is None:
            cls = -1
            if np.all(np.isfinite(appearance)):
                unit, _ = self.gwr_o.best((appearance - self.appearance_mean) / self.appearance_std)
                cls = int(self.object_of_unit[unit]) if unit < self.object_of_unit.size else -1
            if len(self._object_classes) > 4096:
                self._object_classes.clear()
            self._object_classes[key] = cls
        return cls

    def _object_onehot(self, frame: Frame) -> np.ndarray:
        """Eq. 2's object part: the one-hot of GWR_o's class for the involved object (zeros: none)."""
        onehot = np.zeros(N_OBJECTS)
        obj = involved_object(frame)
        if obj >= 0 and frame.object_appearance is not None:
            cls = self._object_class(frame.object_appearance[obj])
            if cls >= 0:
                onehot[cls] = 1.0
        return onehot

    def _segments(self, episode: Episode) -> tuple[np.ndarray, np.ndarray]:
        """(frames (T',), action-object segments (T', dim)) of an episode, once the window is full.

        The same segments as the online path builds frame by frame, computed for the whole
        episode at once.
        """
        poses = (self._smoothed(episode.skeleton_3d) - self.pose_mean) / self.scales[0]
        motion = np.diff(poses, axis=0, prepend=poses[:1]) * (self.scales[0] / self.scales[1])
        wp = self.gwr_p.weights[self.gwr_p.best_batch(poses)]
        wm = self.gwr_m.weights[self.gwr_m.best_batch(motion)]
        frames = np.arange(self.lags[-1], episode.n_frames)
        if not len(frames):
            return frames, np.zeros((0, self.gwr_a.dim))
        rows = frames[:, None] - self.lags[None, :]  # t, t - lag, ..., oldest last
        objects = involved_objects(
            episode.held[frames],
            episode.skeleton_3d[frames],
            episode.object_positions[frames],
            episode.object_visible[frames],
        )
        classes = np.array([self._object_class(a) for a in episode.object_appearance] + [-1])
        cls = classes[objects]  # objects == -1 picks the trailing -1
        onehot = np.zeros((len(frames), N_OBJECTS))
        has = cls >= 0
        onehot[np.flatnonzero(has), cls[has]] = 1.0
        return frames, np.concatenate(
            [wp[rows].reshape(len(frames), -1), wm[rows].reshape(len(frames), -1), onehot], axis=1
        )

    # ------------------------------------------------------------------ training
    def fit(self, episodes: Sequence[Episode]) -> None:
        if not episodes:
            raise ValueError("gwr needs training episodes")
        epochs, stride = self.options["epochs"], self.options["stride"]
        smoothed = [self._smoothed(e.skeleton_3d) for e in episodes]
        skeletons = np.concatenate(smoothed)
        self.pose_mean = skeletons.mean(axis=0)
        centred = skeletons - self.pose_mean
        spread = self.options["input_scale"]
        self.scales[0] = (float(np.linalg.norm(centred, axis=1).mean()) or 1.0) / spread
        motions = np.concatenate([np.diff(sk, axis=0) for sk in smoothed])
        self.scales[1] = (float(np.linalg.norm(motions, axis=1).mean()) or 1.0) / spread
        poses = centred / self.scales[0]
        motions = motions / self.scales[1]
        self.gwr_p.fit(poses[::stride], epochs)
        self.gwr_m.fit(motions[::stride], epochs)

        samples, classes = [], []
        for e in episodes:
            for obj in range(N_OBJECTS):
                if np.all(np.isfinite(e.object_appearance[obj])):
                    samples.append(e.object_appearance[obj])
                    classes.append(obj)
        if samples:
            samples = np.asarray(samples, dtype=np.float64)
            self.appearance_mean = samples.mean(axis=0)
            self.appearance_std = np.where(samples.std(axis=0) > 1e-6, samples.std(axis=0), 1.0) / spread
            z = (samples - self.appearance_mean) / self.appearance_std
            self.gwr_o.fit(z, epochs)
            votes = np.zeros((self.gwr_o.size, N_OBJECTS))
            np.add.at(votes, (self.gwr_o.best_batch(z), classes), 1.0)
            self.object_of_unit = label_every_unit(self.gwr_o, votes)
        self._object_classes.clear()

        sequences = [(*self._segments(e), e.labels) for e in episodes]
        training = [
            (data[::stride], labels[frames[::stride]]) for frames, data, labels in sequences if len(frames)
        ]
        link_epochs = self.options["link_epochs"]
        if 0 < link_epochs < epochs:  # the links of the first epochs would describe moved units
            self.gwr_a.fit_sequences(training, epochs - link_epochs)
            self.gwr_a.reset_links()
            self.gwr_a.fit_sequences(training, link_epochs)
        else:
            self.gwr_a.fit_sequences(training, epochs)
        self.gwr_a.normalise_labels()
        runs = []
        n = self.gwr_a.size
        next_links, next_counts = np.zeros((n, N_LABELS)), np.zeros(N_LABELS)
        to_boundary, wins = np.zeros(n), np.zeros(n)
        for frames, data, labels in sequences:
            if not len(frames):
                continue
            units = self.gwr_a.best_batch(data)
            changes = np.flatnonzero(np.diff(units)) + 1
            runs.append(np.diff(np.concatenate([[0], changes, [len(units)]])))
            diff = data - self.gwr_a.weights[units]
            activity = np.exp(-np.sqrt((diff * diff) @ self.gwr_a.feature_weights))
            nxt, remaining = next_segment_labels(labels)[frames], frames_to_boundary(labels)[frames]
            has = nxt >= 0
            np.add.at(next_links, (units[has], nxt[has]), self.gwr_a.gamma * activity[has])
            np.add.at(next_counts, nxt[has], 1.0)
            np.add.at(to_boundary, units, remaining)
            np.add.at(wins, units, 1.0)
        self.dwell = float(np.mean(np.concatenate(runs))) if runs else 1.0
        # Eq. 5's label links for the label of the *next* segment, normalised as Eq. 6's are: by
        # the inverse frequency of that label and the inverse activation count of the unit.
        self.next_links = (
            next_links
            / np.where(next_counts > 0, next_counts, 1.0)[None, :]
            / np.where(wins > 0, wins, 1.0)[:, None]
        )
        self.frames_to_next = to_boundary / np.where(wins > 0, wins, 1.0)
        self._beam = None  # the beam read-out's table, computed on first use
        self._chain_needs = None
        self.fitted = True

    @property
    def chain_needs(self) -> ChainNeeds:
        """The need forecast over GWR_a's chain (:mod:`~hoi_assist_env.predictors.gwr.needs`)."""
        if self._chain_needs is None:
            n = self.gwr_a.size
            self._chain_needs = ChainNeeds(
                self.gwr_a.temporal[:n, :n],
                self.gwr_a.alive[:n],
                self.gwr_a.normalised[:n],
                max(1, round(30.0 / self.options["stride"])),
                NEED_HORIZONS_S,
            )
        return self._chain_needs

    def _marginal_needs(self) -> np.ndarray:
        """(K, H) the forecast averaged over GWR_a's units by their training wins (before the
        first full window: no unit is recognised yet)."""
        n = self.gwr_a.size
        wins = np.where(self.gwr_a.alive[:n], self.gwr_a.activations[:n], 0.0)
        table = self.chain_needs.table(NO_PREDICTION)
        return (np.tensordot(wins, table, axes=1) / max(wins.sum(), 1.0)).astype(np.float32)

    def beam_table(self) -> tuple[np.ndarray, np.ndarray]:
        """(size, labels) probability mass and mass-weighted steps of the beam read-out, per unit."""
        if self._beam is None:
            self._beam = self._precompute_next()
        return self._beam

    def _precompute_next(
        self, depth: int = 40, beam: int = 8, branches: int = 3
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per unit: probability mass and expected steps of each *next* label along its chains.

        A beam search over the temporal links (``branches`` strongest links per unit, the
        ``beam`` most probable partial paths, up to ``depth`` steps; link probabilities are the
        normalised outgoing weights, self-links skipped) stops a path at the first unit whose
        label differs from the start unit's and adds the path's probability to that label.
        """
        net = self.gwr_a
        n = net.size
        labels = np.array([net.label_of(u) if net.alive[u] else -1 for u in range(n)])
        temporal = net.temporal[:n, :n].copy()
        np.fill_diagonal(temporal, 0.0)
        temporal[:, ~net.alive[:n]] = 0.0
        totals = temporal.sum(axis=1)
        next_mass = np.zeros((n, N_LABELS))
        next_steps = np.zeros((n, N_LABELS))
        for unit in np.flatnonzero(net.alive[:n]):
            start = labels[unit]
            paths = [(int(unit), 1.0)]
            for step in range(1, depth + 1):
                grown = []
                for node, prob in paths:
                    if totals[node] <= 0:
                        continue
                    row = temporal[node]
                    top = np.argpartition(row, -branches)[-branches:] if n > branches else np.arange(n)
                    for t in top:
                        if row[t] <= 0:
                            continue
                        p = prob * row[t] / totals[node]
                        if labels[t] >= 0 and labels[t] != start:
                            next_mass[unit, labels[t]] += p
                            next_steps[unit, labels[t]] += p * step
                        else:
                            grown.append((int(t), p))
                if not grown:
                    break
                grown.sort(key=lambda item: -item[1])
                paths = grown[:beam]
        return next_mass, next_steps

    # ------------------------------------------------------------------ online
    def reset(self) -> None:
        super().reset()
        size = int(self.lags[-1]) + 1 if hasattr(self, "lags") else 1
        self._wp: deque = deque(maxlen=size)
        self._wm: deque = deque(maxlen=size)
        self._previous_pose: np.ndarray | None = None
        self._filtered: np.ndarray | None = None
        window = self.options["window"] if hasattr(self, "options") else 15
        self._votes: deque = deque(maxlen=window)
        self._unit = -1  # GWR_a's best unit for the last frame (-1 before the window is full)
        self._next_votes: deque = deque(
            maxlen=self.options["next_window"] if hasattr(self, "options") else window
        )
        # the last next_window frames' need forecasts, averaged (as the next tuple is voted)
        self._need_history: deque = deque(maxlen=self._next_votes.maxlen)

    def _observe(self, frame: Frame) -> Prediction:
        if not self.fitted:
            raise RuntimeError("the gwr predictor is not trained: call fit() or load a checkpoint first")
        raw = np.asarray(frame.skeleton_3d, dtype=np.float64).reshape(-1)
        alpha = self.options["smoothing"]
        self._filtered = raw if self._filtered is None else (1.0 - alpha) * self._filtered + alpha * raw
        pose = self._pose(self._filtered)
        motion = (
            np.zeros(33)
            if self._previous_pose is None
            else (pose - self._previous_pose) * (self.scales[0] / self.scales[1])
        )
        self._previous_pose = pose
        self._wp.append(self.gwr_p.weights[self.gwr_p.best(pose)[0]])
        self._wm.append(self.gwr_m.weights[self.gwr_m.best(motion)[0]])
        if len(self._wp) < self._wp.maxlen:  # the window is not full yet
            return Prediction(NO_PREDICTION, NO_PREDICTION, 0.0, math.inf, self._marginal_needs())
        wp, wm = list(self._wp), list(self._wm)
        rows = [len(wp) - 1 - lag for lag in self.lags]
        phi = np.concatenate(
            [np.ravel([wp[r] for r in rows]), np.ravel([wm[r] for r in rows]), self._object_onehot(frame)]
        )
        label, unit, _ = self.gwr_a.recognise(phi)
        self._unit = unit
        self._votes.append(label)
        votes = [v for v in self._votes if v >= 0]
        current = int(np.bincount(votes).argmax()) if votes else NO_PREDICTION
        self._need_history.append(self.chain_needs.forecast(unit, current))
        need_probs = np.mean(self._need_history, axis=0).astype(np.float32)
        readout = self.options["readout"]
        if readout == "beam":
            nxt, steps, confidence = self._next_from_table(unit, current)
        elif readout == "next_links":
            nxt, steps, confidence = self._next_from_links(unit, current)
        else:
            nxt, steps, confidence = self._next_segment(unit, current)
        # The same causal majority vote over the window smooths the predicted next tuple.
        self._next_votes.append((nxt, steps, confidence))
        candidates = [v[0] for v in self._next_votes if v[0] >= 0 and v[0] != current]
        if not candidates:
            return Prediction(current, NO_PREDICTION, 0.0, math.inf, need_probs)
        voted = int(np.bincount(candidates).argmax())
        share = candidates.count(voted) / len(self._next_votes)
        steps = min(v[1] for v in self._next_votes if v[0] == voted)
        return Prediction(current, voted, float(share), steps * self.dwell / 30.0, need_probs)

    def _next_from_table(self, unit: int, current: int) -> tuple[int, int, float]:
        """(label, steps, confidence) from the precomputed next-label mass of ``unit``."""
        table, steps = self.beam_table()
        mass = table[unit].copy()
        if current >= 0:
            mass[current] = 0.0
        total = mass.sum()
        if total <= 0:
            return NO_PREDICTION, 0, 0.0
        label = int(np.argmax(mass))
        return label, int(round(steps[unit, label] / mass[label])), float(mass[label] / total)

    def _next_from_links(self, unit: int, current: int) -> tuple[int, int, float]:
        """(label, steps, confidence) from the next-segment label links of ``unit``."""
        row = self.next_links[unit].copy()
        if current >= 0:
            row[current] = 0.0
        total = row.sum()
        if total <= 0:
            return NO_PREDICTION, 0, 0.0
        label = int(np.argmax(row))
        return label, int(round(self.frames_to_next[unit] / self.dwell)), float(row[label] / total)

    def _next_segment(self, unit: int, current: int) -> tuple[int, int, float]:
        """(label, steps, confidence) of the first unit along the chain with another label."""
        confidence, visited = 1.0, {unit}
        for step in range(1, self.options["max_chain"] + 1):
            row = self.gwr_a.temporal[unit, : self.gwr_a.size].copy()
            row[unit] = 0.0
            total = row.sum()
            nxt = self.gwr_a.next_unit(unit)
            if nxt < 0 or nxt in visited:
                return NO_PREDICTION, 0, 0.0
            confidence *= row[nxt] / total
            label = self.gwr_a.label_of(nxt)
            if label >= 0 and label != current:
                return label, step, float(confidence)
            visited.add(nxt)
            unit = nxt
        return NO_PREDICTION, 0, 0.0

    def steps_for(self, seconds: float) -> int:
        """Chain steps that span ``seconds``: ``ceil(seconds * 30 / dwell)`` (at least 1)."""
        if seconds <= 0:
            raise ValueError(f"the horizon must be > 0 s, got {seconds}")
        return max(1, math.ceil(seconds * 30.0 / self.dwell))

    def label_ahead(self, seconds: float | None = None) -> int:
        """The paper's multi-step prediction from the last observed frame.

        Follows the strongest outgoing temporal link (self-links skipped) from GWR_a's best unit
        for :meth:`steps_for` ``(seconds)`` steps (default: the ``horizon_s`` option, 0.5 s) and
        returns the Eq. 6 label of the unit reached (the chain's last unit where it ends
        earlier); -1 before the first full window.
        """
        if self._unit < 0:
            return NO_PREDICTION
        steps = self.steps_for(self.options["horizon_s"] if seconds is None else seconds)
        return self.gwr_a.label_of(self.gwr_a.follow(self._unit, steps)[-1])

    def rollout(self, seconds: float) -> np.ndarray:
        """The paper's chain prediction carried on: from GWR_a's best unit, the strongest outgoing
        link (self-links skipped) step after step -- loops followed round, a chain's end held --
        each unit lasting its dwell time (``stride / (1 - self-link share)`` frames), labelled
        by Eq. 6 (-1 before the first full window)."""
        n = self._rollout_frames(seconds)
        out = np.full(n, NO_PREDICTION, dtype=np.int64)
        unit, t = self._unit, 0
        if unit < 0:
            return out
        size = self.gwr_a.size
        while t < n:
            row = self.gwr_a.temporal[unit, :size]
            total = float(row.sum())
            stay = float(row[unit]) / total if total > 0 else 0.0
            length = max(1, int(round(self.options["stride"] / max(1.0 - stay, 1e-3))))
            out[t : t + length] = self.gwr_a.label_of(unit)
            t += length
            nxt = self.gwr_a.next_unit(unit)
            if nxt < 0:
                out[t:] = self.gwr_a.label_of(unit)
                break
            unit = nxt
        return out

    # ------------------------------------------------------------------ generation
    def start_unit(self, label: int) -> int:
        """The GWR_a unit that most strongly carries ``label`` (Eq. 6 weights)."""
        if not self.fitted:
            raise RuntimeError("the gwr predictor is not trained: call fit() or load a checkpoint first")
        column = self.gwr_a.normalised[: self.gwr_a.size, label].copy()
        column[~self.gwr_a.alive[: self.gwr_a.size]] = 0.0
        if column.max() <= 0:
            raise ValueError(f"no unit of the trained network carries label {label}")
        return int(np.argmax(column))

    def decode_pose(self, unit: int) -> np.ndarray:
        """(11, 3) pose in the torso frame (m) stored in a GWR_a unit (its newest pose component)."""
        scaled = self.gwr_a.weights[unit, :33]
        return (scaled * self.scales[0] + self.pose_mean).reshape(11, 3)

    def generate(
        self, start_label: int, prefer_label: int | None = None, max_steps: int = 900
    ) -> tuple[np.ndarray, list[int]]:
        """Motion generation (the paper's Fig. 7): poses along the learned chain.

        Starts at the unit that best carries ``start_label``, follows the strongest temporal
        links until a unit without outgoing links (or a loop, or ``max_steps``), choosing at a
        bifurcation the link whose target carries ``prefer_label`` when given. Returns the
        (steps, 11, 3) pose trajectory (torso frame, m) and the Eq. 6 label of every unit.
        """
        unit = self.start_unit(start_label)
        path, seen = [unit], {unit}
        while len(path) < max_steps:
            nxt = self.gwr_a.next_unit(path[-1], prefer_label=prefer_label)
            if nxt < 0 or nxt in seen:
                break
            path.append(nxt)
            seen.add(nxt)
        return np.stack([self.decode_pose(u) for u in path]), [self.gwr_a.label_of(u) for u in path]

    # ------------------------------------------------------------------ checkpoints
    def _state(self) -> dict[str, np.ndarray]:
        return {
            **self.gwr_p.state("p_"),
            **self.gwr_m.state("m_"),
            **self.gwr_o.state("o_"),
            **self.gwr_a.state("a_"),
            "scales": self.scales,
            "pose_mean": self.pose_mean,
            "appearance_mean": self.appearance_mean,
            "appearance_std": self.appearance_std,
            "object_of_unit": self.object_of_unit,
            "dwell": np.array(self.dwell),
            # the beam table when it was computed (else empty: it is recomputed from the links)
            "next_mass": self._beam[0] if self._beam is not None else np.zeros((0, N_LABELS)),
            "next_steps": self._beam[1] if self._beam is not None else np.zeros((0, N_LABELS)),
            "next_links": self.next_links,
            "frames_to_next": self.frames_to_next,
        }

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        from hoi_assist_env.predictors.checkpoint import CheckpointError

        missing = sorted(set(self._state()) - set(arrays))
        if missing:
            raise CheckpointError(
                f"this gwr checkpoint lacks {missing}: it was written by an older version of the "
                "predictor; train it again (hoi-assist benchmark prediction or fit) and save"
            )
        for net, prefix in ((self.gwr_p, "p_"), (self.gwr_m, "m_"), (self.gwr_o, "o_"), (self.gwr_a, "a_")):
            net.restore(arrays, prefix)
        self.scales = np.asarray(arrays["scales"], dtype=np.float64)
        self.pose_mean = np.asarray(arrays["pose_mean"], dtype=np.float64)
        self.appearance_mean = np.asarray(arrays["appearance_mean"], dtype=np.float64)
        self.appearance_std = np.asarray(arrays["appearance_std"], dtype=np.float64)
        self.object_of_unit = np.asarray(arrays["object_of_unit"], dtype=np.int64)
        self._object_classes.clear()
        self.dwell = float(arrays["dwell"])
        mass = np.asarray(arrays["next_mass"], dtype=np.float64)
        steps = np.asarray(arrays["next_steps"], dtype=np.float64)
        self._beam = (mass, steps) if len(mass) else None
        self.next_links = np.asarray(arrays["next_links"], dtype=np.float64)
        self.frames_to_next = np.asarray(arrays["frames_to_next"], dtype=np.float64)
        self._chain_needs = None
        self.fitted = True

"""The ``gwr`` predictor: the first paper's hierarchy of GWR networks with action chains.

Streams (Section III-A): GWR_p learns body poses ``p`` (the 11 joints in the torso frame,
33 values), GWR_m body motion ``m`` (frame differences of ``p``), GWR_o object appearance (the
17 colour/shape features of the object's crop in the observer image, see
``perception.appearance``), labelled with object classes by majority vote of the samples each
neuron wins -- a unit that won none takes the class of its nearest voted unit, or an unseen
subject's object could come out as no object at all (:mod:`~hoi_assist_env.predictors.gwr.objects`).
Eq. 1: the best-unit
weights of GWR_p and GWR_m are delay-embedded with lag ``lag`` = 3 over the components that fit
in ``window`` = 15 frames: t, t-3, ..., t-12, five per stream, so the embedding spans 13 frames
(the paper states segments of 15 video frames; ``window`` is also the majority vote's length). Eq. 2: the two embeddings and the one-hot of the GWR_o class of
the *involved* object -- the object in a hand, else the visible object nearest to a hand within
0.35 m, else none -- form the action-object segment that GWR_a learns with temporal and label
links (Algorithm 1, Eqs. 3, 5).

Online (Section III-C/D): the current label is Eq. 6 on GWR_a's best unit, with a majority
vote over the last ``window`` frames (the paper's vote per sequence, made causal). The *next
segment* is read out by ``readout`` (:mod:`~hoi_assist_env.predictors.gwr.readouts`, which also
says why the default is ours): ``"strongest"`` (the paper's rule), ``"beam"`` or
``"next_links"`` (the default); the predicted next tuple gets the same causal majority vote
over ``next_window`` frames (its share of the votes is the confidence). Rollouts and motion
generation follow the chain without observing (:mod:`~hoi_assist_env.predictors.gwr.generation`).

*Need forecast* (``Prediction.need_probs``): every temporal link followed with its weight, one
second at a time, the label links read at each step (:mod:`~hoi_assist_env.predictors.gwr.needs`),
averaged over the last ``next_window`` frames as the next tuple is voted. ``need_readout``
chooses what is read at each step: ``"labels"`` (the default) the units' own label links,
``"next_links"`` the ``next_links`` read-out's label of the next segment, chained the same way.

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
  ``1 / (2 * components)`` and each object dimension ``o["object_weight"] * 0.5 * o["input_scale"] ** 2``,
  so an object mismatch (two one-hot entries) weighs like one typical body spread;
- each network is capped at ``max_neurons`` = (600, 300, 200, 1000) for (p, m, o, a): no insertion
  beyond, which bounds memory and latency;
- ``link_epochs`` > 0 keeps only the temporal and label links of the last epochs (0: every
  epoch, as Algorithm 1); training frames may be subsampled with ``stride`` (1: all);
- ``object_context`` (:data:`~hoi_assist_env.predictors.gwr.objects.OBJECT_CONTEXTS`): ``"held"``
  (the default) the GWR_o class of the object in a hand, else of the one nearest a hand -- the
  dataset's ``held`` is the simulator's exact state --; ``"near_hands"``, the paper's, the GWR_o
  classes of every visible object near a hand merged into one vector, without ``held``.

Every option is a constructor argument, checked and recorded by ``options.py``.
``smoothing`` = 0.2, GWR_m's cap of 300 and the ``next_links`` read-out were chosen by a small
search on validation splits of the training subjects (the CHANGELOG keeps it); the other values
of ours were set once and not searched.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence

import numpy as np

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.predictors.base import NEED_HORIZONS_S, NO_PREDICTION, BasePredictor, Prediction
from hoi_assist_env.predictors.features import N_OBJECTS
from hoi_assist_env.predictors.gwr import generation, readouts
from hoi_assist_env.predictors.gwr.associative import AssociativeGWR
from hoi_assist_env.predictors.gwr.needs import ChainNeeds
from hoi_assist_env.predictors.gwr.network import GWR, GWRParams
from hoi_assist_env.predictors.gwr.objects import ObjectClasses
from hoi_assist_env.predictors.gwr.options import SHARED_GWR_PARAMS, checked_options
from hoi_assist_env.timing import FPS
from hoi_assist_env.vocabulary import LABELS

N_LABELS = len(LABELS)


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
        need_readout: str = "labels",
        object_weight: float = 1.0,
        link_epochs: int = 0,
        object_context: str = "held",
    ) -> None:
        super().__init__(commit_threshold)
        arguments = dict(locals())  # every constructor argument but commit_threshold is an option
        for name in ("self", "commit_threshold", "__class__"):
            arguments.pop(name, None)
        self.options = checked_options(arguments)
        self.components = int(math.ceil(window / lag))
        self.lags = np.arange(self.components) * lag
        self._build_networks()
        self.scales = np.ones(3)  # pose, motion (global factors); appearance uses per-feature std
        self.pose_mean = np.zeros(33)
        self.dwell = 1.0
        self._beam: tuple[np.ndarray, np.ndarray] | None = None
        self.next_links = np.zeros((0, N_LABELS))  # (GWR_a size, labels) after training
        self.frames_to_next = np.zeros(0)
        self._chain_needs: ChainNeeds | None = None  # the need forecast's tables, built on first use
        self.fitted = False
        self.reset()

    def _build_networks(self) -> None:
        """GWR_p, GWR_m (33-d pose and motion), GWR_o (:class:`ObjectClasses`) and the associative
        GWR_a over the delay-embedded pose and motion plus the object context, from :attr:`options`."""
        o = self.options
        base = {k: o[k] for k in SHARED_GWR_PARAMS}
        max_edge_age, max_neurons = o["max_edge_age"], o["max_neurons"]
        object_context = o["object_context"]
        self.gwr_p = GWR(33, GWRParams(**base, max_edge_age=max_edge_age[0]), max_neurons=max_neurons[0])
        self.gwr_m = GWR(33, GWRParams(**base, max_edge_age=max_edge_age[1]), max_neurons=max_neurons[1])
        #: GWR_o and its units' object classes (:mod:`~hoi_assist_env.predictors.gwr.objects`)
        self.objects = ObjectClasses(
            GWRParams(**base, max_edge_age=max_edge_age[1]), max_neurons[2], object_context
        )
        dim_a = 2 * 33 * self.components + N_OBJECTS
        # Body part: the mean squared distance between the 2 x components embedded pose/motion
        # vectors; object part: a mismatch (two one-hot entries) weighs like a body difference
        # of one typical spread -- the two halves of a segment count equally.
        part_weights = (1.0 / (2 * self.components), o["object_weight"] * 0.5 * o["input_scale"] ** 2)
        self.gwr_a = AssociativeGWR(
            dim_a,
            N_LABELS,
            N_OBJECTS,
            GWRParams(**base, max_edge_age=max_edge_age[2]),
            mu=o["mu"],
            gamma=o["gamma"],
            max_neurons=max_neurons[3],
            part_weights=part_weights,
            object_sets=object_context == "near_hands",
        )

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
        onehot = self.objects.onehots(episode, frames)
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

        self.objects.fit(episodes, epochs, spread)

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
        self.next_links, self.frames_to_next, self.dwell = readouts.next_label_links(self.gwr_a, sequences)
        self._beam = None  # the beam read-out's table, computed on first use
        self._chain_needs = None
        self.fitted = True

    @property
    def chain_needs(self) -> ChainNeeds:
        """The need forecast over GWR_a's chain (:mod:`~hoi_assist_env.predictors.gwr.needs`)."""
        if self._chain_needs is None:
            n = self.gwr_a.size
            own_labels = self.options["need_readout"] == "labels"
            self._chain_needs = ChainNeeds(
                self.gwr_a.temporal[:n, :n],
                self.gwr_a.alive[:n],
                self.gwr_a.normalised[:n] if own_labels else self.next_links[:n],
                max(1, round(FPS / self.options["stride"])),
                NEED_HORIZONS_S,
                exclude_current=own_labels,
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
        """(size, labels) probability mass and mass-weighted steps of the beam read-out, per unit
        (:func:`~hoi_assist_env.predictors.gwr.readouts.beam_table`, computed on first use)."""
        if self._beam is None:
            self._beam = readouts.beam_table(self.gwr_a)
        return self._beam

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
            [np.ravel([wp[r] for r in rows]), np.ravel([wm[r] for r in rows]), self.objects.onehot(frame)]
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
            nxt, steps, confidence = readouts.next_from_table(self.beam_table(), unit, current)
        elif readout == "next_links":
            nxt, steps, confidence = readouts.next_from_links(
                self.next_links, self.frames_to_next, self.dwell, unit, current
            )
        else:
            nxt, steps, confidence = readouts.next_along_chain(
                self.gwr_a, unit, current, self.options["max_chain"]
            )
        # The same causal majority vote over the window smooths the predicted next tuple.
        self._next_votes.append((nxt, steps, confidence))
        candidates = [v[0] for v in self._next_votes if v[0] >= 0 and v[0] != current]
        if not candidates:
            return Prediction(current, NO_PREDICTION, 0.0, math.inf, need_probs)
        voted = int(np.bincount(candidates).argmax())
        share = candidates.count(voted) / len(self._next_votes)
        steps = min(v[1] for v in self._next_votes if v[0] == voted)
        return Prediction(current, voted, float(share), steps * self.dwell / FPS, need_probs)

    def steps_for(self, seconds: float) -> int:
        """Chain steps that span ``seconds``: ``ceil(seconds * 30 / dwell)`` (at least 1)."""
        if seconds <= 0:
            raise ValueError(f"the horizon must be > 0 s, got {seconds}")
        return max(1, math.ceil(seconds * FPS / self.dwell))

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
        """The paper's chain prediction carried on from GWR_a's best unit
        (:func:`~hoi_assist_env.predictors.gwr.generation.chain_rollout`; -1 before the first
        full window)."""
        return generation.chain_rollout(
            self.gwr_a, self._unit, self._rollout_frames(seconds), self.options["stride"]
        )

    def generate(
        self, start_label: int, prefer_label: int | None = None, max_steps: int = 900
    ) -> tuple[np.ndarray, list[int]]:
        """Motion generation (the paper's Fig. 7): the (steps, 11, 3) poses (torso frame, m) and
        unit labels along the learned chain from the unit that best carries ``start_label``
        (:func:`~hoi_assist_env.predictors.gwr.generation.generate`)."""
        if not self.fitted:
            raise RuntimeError("the gwr predictor is not trained: call fit() or load a checkpoint first")
        # scales[0] stays a NumPy float64: a Python float would keep the float32 weights' precision
        return generation.generate(
            self.gwr_a, start_label, self.scales[0], self.pose_mean, prefer_label, max_steps
        )

    def continue_motion(self, plan: list[int], max_steps: int = 900) -> tuple[np.ndarray, np.ndarray]:
        """Motion generation from what was observed (the first paper's Section IV-B: fed the
        first action-object segment, the chain completes the sequence): from GWR_a's best unit
        for the last observed frame, the chain label-guided at bifurcations by ``plan``
        (segment labels, :func:`~hoi_assist_env.predictors.gwr.generation.follow_plan`), at the
        frame rate: (T, 11, 3) poses (torso frame, m) and (T,) labels
        (:func:`~hoi_assist_env.predictors.gwr.generation.motion_frames`). ValueError before a
        full window was observed."""
        if self._unit < 0:
            raise ValueError("nothing recognised yet: observe at least one full window of frames first")
        path = generation.follow_plan(self.gwr_a, self._unit, plan, max_steps)
        return generation.motion_frames(
            self.gwr_a, path, self.options["stride"], self.scales[0], self.pose_mean
        )

    # ------------------------------------------------------------------ checkpoints
    def _state(self) -> dict[str, np.ndarray]:
        return {
            **self.gwr_p.state("p_"),
            **self.gwr_m.state("m_"),
            **self.objects.state(),
            **self.gwr_a.state("a_"),
            "scales": self.scales,
            "pose_mean": self.pose_mean,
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
        for net, prefix in ((self.gwr_p, "p_"), (self.gwr_m, "m_"), (self.gwr_a, "a_")):
            net.restore(arrays, prefix)
        self.objects.restore(arrays)
        self.scales = np.asarray(arrays["scales"], dtype=np.float64)
        self.pose_mean = np.asarray(arrays["pose_mean"], dtype=np.float64)
        self.dwell = float(arrays["dwell"])
        mass = np.asarray(arrays["next_mass"], dtype=np.float64)
        steps = np.asarray(arrays["next_steps"], dtype=np.float64)
        self._beam = (mass, steps) if len(mass) else None
        self.next_links = np.asarray(arrays["next_links"], dtype=np.float64)
        self.frames_to_next = np.asarray(arrays["frames_to_next"], dtype=np.float64)
        self._chain_needs = None
        self.fitted = True

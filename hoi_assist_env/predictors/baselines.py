"""Baselines that bracket the scale.

- ``oracle`` -- **privileged upper bound**: given the episode's true labels, it knows the
  current tuple, the next one and exactly when it starts, and its need forecast is the truth
  (1 where the object is needed within the horizon, else 0). Never a method; every table marks
  it. (In the environment the policy reads the script instead: see ``envs.policy``.)
- ``reactive`` -- recognises the current tuple and predicts nothing ahead (``next`` = -1), so
  its lead time is zero by construction. In the environment it is the robot that acts once it
  sees the human wait.
- ``markov`` -- transition statistics and a semi-Markov need forecast over the recognised
  segments, optionally per recognised person: :mod:`~hoi_assist_env.predictors.markov`.
- ``random`` -- uniform over the labels seen in training (all labels when not trained); its need
  forecast is uniform noise sorted along the horizons (a second generator, so the labels it
  draws are those it drew before it had a forecast); seeded.
- ``prior`` -- **blind**: ignores the frames but for the clock. It learns from the training
  episodes only how often and how soon each fetchable object is first needed, and forecasts
  ``need_probs`` as those frequencies conditioned on the time elapsed: P(first needed within
  h s | not needed yet at t). No recognition, no next segment. A predictor earns its row by
  beating it.

``reactive`` and ``markov`` recognise the current tuple with :class:`SoftmaxRecogniser`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.metrics.needs import first_need_times, need_targets
from hoi_assist_env.metrics.segmental import segments_of
from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.predictors.base import (
    NEED_HORIZONS_S,
    NO_PREDICTION,
    BasePredictor,
    Prediction,
    PrivilegedPredictor,
)
from hoi_assist_env.predictors.recogniser import N_LABELS, SoftmaxRecogniser
from hoi_assist_env.timing import FPS
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS


class OraclePredictor(PrivilegedPredictor):
    """Reads the true labels (privileged): the upper bound on prediction."""

    name = "oracle"
    forecasts_needs = True
    can_rollout = True

    def __init__(self, commit_threshold: float = 0.5) -> None:
        super().__init__(commit_threshold)
        self._labels = np.zeros(0, dtype=np.int64)
        self._next = np.zeros(0, dtype=np.int64)
        self._boundary = np.zeros(0, dtype=np.int64)
        self._needs = np.zeros((0, len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S)), dtype=np.float32)
        self._t = 0

    def set_episode(self, labels: np.ndarray) -> None:
        labels = np.asarray(labels, dtype=np.int64)
        self._labels = labels
        self._next = np.full(labels.size, NO_PREDICTION, dtype=np.int64)
        self._boundary = np.full(labels.size, labels.size, dtype=np.int64)
        segs = segments_of(labels)
        for (_, start, end), (label, _, _) in zip(segs[:-1], segs[1:]):
            self._next[start:end] = label
            self._boundary[start:end] = end
        tau = need_targets(labels, FPS)  # (T, K) seconds to each object's next need
        self._needs = (tau[:, :, None] <= np.asarray(NEED_HORIZONS_S)).astype(np.float32)
        self._t = 0

    def reset(self) -> None:
        super().reset()
        self._t = 0

    def rollout(self, seconds: float) -> np.ndarray:
        """The true labels after the last observed frame (the last label past the episode's end)."""
        n = self._rollout_frames(seconds)
        if not self._labels.size:
            raise RuntimeError("the oracle was not given this episode's labels (set_episode)")
        idx = np.minimum(np.arange(self._t, self._t + n), self._labels.size - 1)
        return self._labels[idx].copy()

    def _observe(self, frame: Frame) -> Prediction:
        if self._t >= self._labels.size:
            raise RuntimeError(
                "the oracle was not given this episode's labels (set_episode) or ran past them"
            )
        t = self._t
        self._t += 1
        nxt = int(self._next[t])
        horizon = (self._boundary[t] - t) / FPS if nxt != NO_PREDICTION else math.inf
        return Prediction(
            int(self._labels[t]), nxt, 1.0 if nxt != NO_PREDICTION else 0.0, float(horizon), self._needs[t]
        )


class RecognisingPredictor(BasePredictor):
    """A predictor built on the :class:`SoftmaxRecogniser` of the current tuple (``reactive``, ``markov``)."""

    learns = True

    def __init__(self, commit_threshold: float = 0.5, iterations: int = 300, smoothing: float = 0.1) -> None:
        super().__init__(commit_threshold)
        self.recogniser = SoftmaxRecogniser(iterations=iterations, smoothing=smoothing)

    def config(self) -> dict:
        return {
            **super().config(),
            "iterations": self.recogniser.iterations,
            "smoothing": self.recogniser.smoothing,
        }

    def fit(self, episodes: Sequence[Episode]) -> None:
        self.recogniser.fit(episodes)

    def reset(self) -> None:
        super().reset()
        self.recogniser.reset()

    def _state(self) -> dict[str, np.ndarray]:
        return self.recogniser.state()

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        self.recogniser.restore(arrays)


class ReactivePredictor(RecognisingPredictor):
    """Recognises the current tuple only."""

    name = "reactive"

    def _observe(self, frame: Frame) -> Prediction:
        current = int(np.argmax(self.recogniser.probabilities(frame)))
        return Prediction(current, NO_PREDICTION, 0.0, math.inf)


class RandomPredictor(BasePredictor):
    """Uniformly random current and next tuples (seeded); chance level."""

    name = "random"
    forecasts_needs = True
    learns = True

    def __init__(self, commit_threshold: float = 0.5, seed: int = 0) -> None:
        super().__init__(commit_threshold)
        self.seed = int(seed)
        self.labels = np.arange(N_LABELS)
        self._rng = np.random.default_rng(self.seed)
        self._need_rng = np.random.default_rng([self.seed, 1])

    def config(self) -> dict:
        return {**super().config(), "seed": self.seed}

    def fit(self, episodes: Sequence[Episode]) -> None:
        seen = np.unique(np.concatenate([e.labels for e in episodes])) if episodes else np.arange(N_LABELS)
        self.labels = seen.astype(np.int64)

    def _observe(self, frame: Frame) -> Prediction:
        current, nxt = self._rng.choice(self.labels, size=2)
        horizon = float(self._rng.uniform(0.0, 3.0))
        shape = (len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S))
        need_probs = np.sort(self._need_rng.random(shape), axis=1).astype(np.float32)
        return Prediction(int(current), int(nxt), 1.0 / len(self.labels), horizon, need_probs)

    def _state(self) -> dict[str, np.ndarray]:
        return {"labels": self.labels}

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        self.labels = np.asarray(arrays["labels"], dtype=np.int64)


class PriorPredictor(BasePredictor):
    """Time-conditioned need frequencies from the training episodes; blind to the frames.

    ``fit`` keeps, per training episode and fetchable object, the seconds from the episode's
    start to the object's first need (inf: never needed), ``first_need_s`` (E, n_fetchable).
    At time ``t`` (the frame's clock, seconds since the episode start) the forecast for object
    ``o`` and horizon ``h`` is ``#(t < tau <= t + h) / #(tau > t)`` over the training episodes
    (0 where no episode has ``o`` still to come): the need is assumed not to have happened yet,
    since a predictor that sees nothing cannot tell.
    """

    name = "prior"
    forecasts_needs = True
    learns = True

    def __init__(self, commit_threshold: float = 0.5) -> None:
        super().__init__(commit_threshold)
        self.first_need_s = np.zeros((0, len(FETCHABLE_OBJECTS)))

    def fit(self, episodes: Sequence[Episode]) -> None:
        if not episodes:
            raise ValueError("prior needs at least one training episode")
        self.first_need_s = np.stack([first_need_times(ep.labels, FPS) for ep in episodes])

    def _observe(self, frame: Frame) -> Prediction:
        return Prediction(NO_PREDICTION, NO_PREDICTION, 0.0, math.inf, self.forecast(float(frame.time)))

    def forecast(self, t: float) -> np.ndarray:
        """(n_fetchable, len(NEED_HORIZONS_S)) float32 need probabilities at ``t`` seconds."""
        tau = self.first_need_s  # (E, K)
        horizons = np.asarray(NEED_HORIZONS_S)
        alive = tau > t  # (E, K)
        within = alive[:, :, None] & (tau[:, :, None] <= t + horizons)  # (E, K, H)
        n_alive = alive.sum(axis=0)[:, None]  # (K, 1)
        return np.divide(
            within.sum(axis=0), n_alive, out=np.zeros((tau.shape[1], horizons.size)), where=n_alive > 0
        ).astype(np.float32)

    def _state(self) -> dict[str, np.ndarray]:
        return {"first_need_s": self.first_need_s}

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        tau = np.asarray(arrays["first_need_s"], dtype=np.float64)
        if tau.ndim != 2 or tau.shape[1] != len(FETCHABLE_OBJECTS) or np.isnan(tau).any() or (tau < 0).any():
            raise ValueError(
                f"prior checkpoint: first_need_s must be (episodes, {len(FETCHABLE_OBJECTS)}) "
                f"non-negative seconds or inf, got shape {tau.shape}"
            )
        self.first_need_s = tau

"""``markov``: what follows the recognised segment, and a semi-Markov forecast of what is needed.

Driven by the :class:`~hoi_assist_env.predictors.recogniser.SoftmaxRecogniser`'s current
label, it keeps two chains, both semi-Markov
(:class:`~hoi_assist_env.predictors.semi_markov.SemiMarkovNeeds`: transitions plus smoothed
segment-duration distributions, learned in ``fit``):

- **the label chain**, first order over segment labels: the next segment (the most frequent
  successor of the recognised label; its frequency is the confidence), its horizon (the label's
  mean duration minus the time it has been recognised) and :meth:`MarkovPredictor.rollout`.
  This is the predictor the next-segment benchmarks have always scored.
- **the need forecast** (``need_probs``), exact dynamic programming given the time spent in
  the recognised segment, over a chain that can remember more:

  - ``context=True`` (default): the pause between activities remembers the activity before it
    (:class:`~hoi_assist_env.predictors.semi_markov.PauseContext`). The first-order chain
    forgets it at every ``idle``, where a routine's "after the call, the can" lives;
  - ``personal=True`` (default): one chain per person enrolled in training, the person
    recognised online by the bone lengths of the perceived skeleton
    (:class:`~hoi_assist_env.predictors.person.PersonIdentifier`), each person's chain fitted
    with everyone's as a prior worth ``person_prior_weight`` segments per state. A stranger
    (nobody recognised, as under leave-one-subject-out, or the first ``min_frames`` frames) gets
    everyone's chain.

  With both off, the need forecast is the label chain's: the model before these options.

Everything it reads is perceived (the recognised labels, the tracked skeleton); in the
closed-loop benchmark the people it serves are those it was trained on, in the offline
leave-one-subject-out protocol each test person is a stranger.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.metrics.segmental import segments_of
from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.predictors.base import NEED_HORIZONS_S, NO_PREDICTION, Prediction
from hoi_assist_env.predictors.baselines import RecognisingPredictor
from hoi_assist_env.predictors.person import PersonIdentifier
from hoi_assist_env.predictors.recogniser import N_LABELS
from hoi_assist_env.predictors.semi_markov import STEP_S, PauseContext, SemiMarkovNeeds
from hoi_assist_env.timing import FPS
from hoi_assist_env.vocabulary import label_id

#: The pause label between activities.
PAUSE = label_id("idle", None)
#: Key of everyone's chain among the need chains (person ids are subject ids, >= 1).
EVERYONE = -1


class MarkovPredictor(RecognisingPredictor):
    """The ``markov`` predictor (see the module docstring).

    Args (beyond the recogniser's):
        duration_smoothing_s: standard deviation (s) of the Gaussian smoothing the learned
            duration histograms.
        context: the need forecast's pause remembers the activity before it.
        personal: a need chain per enrolled person, used once the person is recognised.
        person_prior_weight: segments of everyone's chain in each person's chain (> 0).
    """

    name = "markov"
    forecasts_needs = True
    can_rollout = True

    def __init__(
        self,
        commit_threshold: float = 0.5,
        iterations: int = 300,
        smoothing: float = 0.1,
        duration_smoothing_s: float = 1.0,
        context: bool = True,
        personal: bool = True,
        person_prior_weight: float = 1.0,
    ) -> None:
        super().__init__(commit_threshold, iterations, smoothing)
        if not (np.isfinite(person_prior_weight) and person_prior_weight > 0):
            raise ValueError(
                f"person_prior_weight must be a positive number of segments, got {person_prior_weight}"
            )
        self.label_chain = SemiMarkovNeeds(N_LABELS, NEED_HORIZONS_S, smoothing_s=duration_smoothing_s)
        self.context, self.personal = bool(context), bool(personal)
        self.person_prior_weight = float(person_prior_weight)
        self.pauses = PauseContext(N_LABELS, PAUSE) if self.context else None
        self.persons = PersonIdentifier()
        #: EVERYONE or a person id -> its need chain (without context or persons: the label chain)
        self.need_chains: dict[int, SemiMarkovNeeds] = {EVERYONE: self.label_chain}
        self.mean_duration_s = np.zeros(N_LABELS)
        self._current = NO_PREDICTION
        self._elapsed = 0

    @property
    def transitions(self) -> np.ndarray:
        """(N_LABELS, N_LABELS) P[a, b]: how often a segment of ``a`` was followed by one of ``b``."""
        return self.label_chain.transitions

    def config(self) -> dict:
        return {
            **super().config(),
            "duration_smoothing_s": self.label_chain.smoothing_s,
            "context": self.context,
            "personal": self.personal,
            "person_prior_weight": self.person_prior_weight,
        }

    # ------------------------------------------------------------------ fitting
    def _new_need_chain(self) -> SemiMarkovNeeds:
        if self.pauses is None:
            return SemiMarkovNeeds(N_LABELS, NEED_HORIZONS_S, smoothing_s=self.label_chain.smoothing_s)
        return SemiMarkovNeeds(
            self.pauses.n_states,
            NEED_HORIZONS_S,
            smoothing_s=self.label_chain.smoothing_s,
            needs=self.pauses.needs(self.label_chain.needs),
        )

    def fit(self, episodes: Sequence[Episode]) -> None:
        super().fit(episodes)
        self.label_chain.fit([ep.labels for ep in episodes], FPS)
        total, n = np.zeros(N_LABELS), np.zeros(N_LABELS)
        for ep in episodes:
            for label, start, end in segments_of(ep.labels):
                if 0 <= label < N_LABELS:
                    total[label] += (end - start) / FPS
                    n[label] += 1.0
        self.mean_duration_s = np.divide(total, n, out=np.zeros_like(total), where=n > 0)
        states = [ep.labels if self.pauses is None else self.pauses.states_of(ep.labels) for ep in episodes]
        everyone = self.label_chain
        if self.pauses is not None:
            everyone = self._new_need_chain()
            everyone.fit(states, FPS)
        self.need_chains = {EVERYONE: everyone}
        if self.personal:
            self.persons.fit(episodes)
            for person in self.persons.person_ids.tolist():
                chain = self._new_need_chain()
                own = [s for s, ep in zip(states, episodes) if ep.subject_id == person]
                chain.fit(own, FPS, prior=everyone, prior_weight=self.person_prior_weight)
                self.need_chains[int(person)] = chain

    # ------------------------------------------------------------------ online
    def reset(self) -> None:
        super().reset()
        self._current, self._elapsed = NO_PREDICTION, 0
        self.persons.reset()
        if self.pauses is not None:
            self.pauses.reset()

    @property
    def person(self) -> int | None:
        """The enrolled person recognised in this episode so far (None: a stranger, or not yet)."""
        return self.persons.person if self.personal else None

    def _observe(self, frame: Frame) -> Prediction:
        current = int(np.argmax(self.recogniser.probabilities(frame)))
        if current != self._current:
            self._current, self._elapsed = current, 0
        self._elapsed += 1
        state = current if self.pauses is None else self.pauses.step(current)
        person = self.persons.observe(frame.skeleton_3d) if self.personal else None
        chain = self.need_chains.get(EVERYONE if person is None else person, self.need_chains[EVERYONE])
        need_probs = chain.forecast(state, self._elapsed / FPS).astype(np.float32)
        row = self.transitions[current]
        if row.sum() <= 0:
            return Prediction(current, NO_PREDICTION, 0.0, math.inf, need_probs)
        nxt = int(np.argmax(row))
        horizon = max(self.mean_duration_s[current] - self._elapsed / FPS, 0.0)
        return Prediction(current, nxt, float(row[nxt]), float(horizon), need_probs)

    def rollout(self, seconds: float) -> np.ndarray:
        """The label chain's most likely continuation: the recognised segment for its expected
        remaining duration given how long it has lasted (the learned duration distribution), then
        the most frequent successor for its mean duration, and so on (-1 before any frame)."""
        n = self._rollout_frames(seconds)
        out = np.full(n, NO_PREDICTION, dtype=np.int64)
        label = self._current
        if label == NO_PREDICTION:
            return out
        pmf = self.label_chain.durations[label]  # P(duration = d steps), d = 0..
        steps = np.arange(pmf.size) * STEP_S
        elapsed = self._elapsed / FPS
        later = steps > elapsed
        mass = float(pmf[later].sum())
        remaining = (float(pmf[later] @ steps[later]) / mass - elapsed) if mass > 0 else STEP_S
        t, length = 0, max(1, int(round(remaining * FPS)))
        while t < n:
            out[t : t + length] = label
            t += length
            row = self.transitions[label]
            if row.sum() <= 0:  # never seen followed: it goes on
                out[t:] = label
                break
            label = int(np.argmax(row))
            length = max(1, int(round(self.mean_duration_s[label] * FPS)))
        return out

    # ------------------------------------------------------------------ checkpoints
    def _state(self) -> dict[str, np.ndarray]:
        state = {**super()._state(), **self.label_chain.state(), "mean_duration_s": self.mean_duration_s}
        keys = sorted(self.need_chains)
        if self.context or self.personal:
            state["need_chain_keys"] = np.asarray(keys, dtype=np.int64)
            state["need_transitions"] = np.stack([self.need_chains[k].transitions for k in keys])
            state["need_durations"] = np.stack([self.need_chains[k].durations for k in keys])
        if self.personal:
            state.update(self.persons.state())
        return state

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        required = ["transitions", "durations", "mean_duration_s"]
        if self.context or self.personal:
            required += ["need_chain_keys", "need_transitions", "need_durations"]
        if self.personal:
            required += ["person_ids", "person_bones_m"]
        missing = [k for k in required if k not in arrays]
        if missing:
            raise ValueError(
                f"markov checkpoint lacks {missing} (saved by an older version, or with other "
                "context/personal options?); fit the predictor again"
            )
        super()._restore(arrays)
        self.label_chain.restore(arrays["transitions"], arrays["durations"])
        mean = np.asarray(arrays["mean_duration_s"], dtype=np.float64)
        if mean.shape != (N_LABELS,) or not np.all(np.isfinite(mean)) or (mean < 0).any():
            raise ValueError(f"markov checkpoint: mean_duration_s must be ({N_LABELS},) non-negative seconds")
        self.mean_duration_s = mean
        self.need_chains = {EVERYONE: self.label_chain}
        if self.context or self.personal:
            keys = np.asarray(arrays["need_chain_keys"], dtype=np.int64).reshape(-1)
            p, dur = arrays["need_transitions"], arrays["need_durations"]
            if EVERYONE not in keys.tolist() or len(p) != keys.size or len(dur) != keys.size:
                raise ValueError("markov checkpoint: need chains must include everyone's, one per key")
            self.need_chains = {}
            for key, p_k, d_k in zip(keys.tolist(), p, dur):
                chain = self._new_need_chain()
                chain.restore(p_k, d_k)
                self.need_chains[int(key)] = chain
        if self.personal:
            self.persons.restore(arrays["person_ids"], arrays["person_bones_m"])
            if sorted(self.need_chains) != sorted([EVERYONE, *self.persons.person_ids.tolist()]):
                raise ValueError("markov checkpoint: one need chain per enrolled person, and everyone's")

"""Need forecasts from a semi-Markov model of segments: learned transitions and durations.

A script is a chain of segments. The model (fitted on training label sequences) keeps

- ``P[a, b]``: the probability that a segment of label ``a`` is followed by one of label ``b``;
- ``dur[a, d]``: the probability that a segment of label ``a`` lasts ``d`` steps of
  :data:`STEP_S` (d = 1..T, T = max horizon / step; the mass beyond T is dropped: a segment that
  long ends after every horizon), its histogram smoothed by a Gaussian of ``smoothing_s``.

For fetchable object ``o`` and a label ``b`` whose segment *starts now*, let ``H[o, b, t]`` be the
probability that a segment needing ``o`` within reach (``metrics.needs.LABEL_NEEDS``) starts
within ``t`` steps. Exact dynamic programming over the chain (one pass after ``fit``):

    H[o, b, t] = 1                                                  if b needs o
    H[o, b, t] = sum_{d=1..t} dur[b, d] * sum_b' P[b, b'] H[o, b', t - d]   otherwise

Online, with the recognised current label ``c`` in its segment for ``e`` steps, the segment's
remaining duration is ``r(k) = dur[c, e + k] / sum_{d > e} dur[c, d]`` (k = 1..; when no training
segment of ``c`` lasted longer than ``e``, it ends at the next step), and the forecast is

    need_within(o, h) = sum_{k=1..h} r(k) * sum_b' P[c, b'] H[o, b', h - k]

The current segment itself is not "next" (``metrics.need_targets``' definition), so it counts
only through what follows it. Non-decreasing in ``h`` by construction (a cumulative sum).
Costs: ``fit`` O(T^2 L K) once (T = 240, L labels, K objects: ~0.1 s); a forecast O(T K).

The chain's states need not be labels: :class:`PauseContext` maps labels to states in which the
pause between activities remembers the activity before it (a routine's "what comes after the
call" lives there), and ``fit(..., prior=model)`` fits one person's chain with the population's
as a prior (:class:`~hoi_assist_env.predictors.markov.MarkovPredictor` uses both).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from hoi_assist_env.metrics.needs import LABEL_NEEDS
from hoi_assist_env.metrics.segmental import IGNORE, segments_of

#: Time step (s) of the duration model and the dynamic programme.
STEP_S = 0.5


class SemiMarkovNeeds:
    """Semi-Markov need forecaster over ``n_labels`` states (see the module docstring).

    Args:
        n_labels: the number of states (segment labels, or :attr:`PauseContext.n_states`).
        horizons_s: the forecast's horizons (s), increasing; the largest sets T.
        smoothing_s: standard deviation (s) of the Gaussian smoothing each label's duration
            histogram (0: none).
        needs: (K, n_labels) bool, which fetchable object each state needs within reach;
            default the labels' (``metrics.needs.LABEL_NEEDS``).
    """

    def __init__(
        self,
        n_labels: int,
        horizons_s: Iterable[float],
        smoothing_s: float = 1.0,
        needs: np.ndarray | None = None,
    ) -> None:
        self.n_labels = int(n_labels)
        self.horizons_s = np.asarray(tuple(horizons_s), dtype=float)
        if self.horizons_s.ndim != 1 or not self.horizons_s.size or np.any(np.diff(self.horizons_s) <= 0):
            raise ValueError(f"horizons_s must be increasing seconds, got {self.horizons_s.tolist()}")
        if not smoothing_s >= 0:
            raise ValueError(f"smoothing_s must be >= 0, got {smoothing_s}")
        self.smoothing_s = float(smoothing_s)
        self.steps = int(np.ceil(self.horizons_s[-1] / STEP_S))
        self._h_steps = np.round(self.horizons_s / STEP_S).astype(np.int64)
        self.needs = LABEL_NEEDS[: self.n_labels].T if needs is None else np.asarray(needs, dtype=bool)
        if self.needs.ndim != 2 or self.needs.shape[1] != self.n_labels:
            raise ValueError(f"needs must be (objects, {self.n_labels}) bool, got shape {self.needs.shape}")
        self.transitions = np.zeros((self.n_labels, self.n_labels))
        self.durations = np.zeros((self.n_labels, self.steps + 1))  # [a, d], d = 0..T (d = 0 unused)
        self.hits = np.zeros((self.needs.shape[0], self.n_labels, self.steps + 1))  # H[o, b, t]

    # ------------------------------------------------------------------ fitting
    def fit(
        self,
        label_sequences: Iterable[np.ndarray],
        fps: float,
        prior: SemiMarkovNeeds | None = None,
        prior_weight: float = 1.0,
    ) -> None:
        """Learn ``P`` and ``dur`` from per-frame state sequences (``IGNORE`` frames split
        nothing and count for no state), then solve for ``H``.

        With a fitted ``prior`` (same states and steps), each state's transitions and duration
        pmf are the posterior mean under the prior's as a Dirichlet prior worth ``prior_weight``
        segments: ``(n_a * own_a + w * prior_a) / (n_a + w)``, ``n_a`` the segments of ``a``
        seen here; a state never seen here takes the prior's rows."""
        counts = np.zeros((self.n_labels, self.n_labels))
        hist = np.zeros((self.n_labels, self.steps + 2))  # last column: longer than T
        for labels in label_sequences:
            segs = [s for s in segments_of(np.asarray(labels)) if s[0] != IGNORE]
            for (a, _, _), (b, _, _) in zip(segs[:-1], segs[1:]):
                counts[a, b] += 1.0
            for label, start, end in segs:
                d = max(int(round((end - start) / fps / STEP_S)), 1)
                hist[label, min(d, self.steps + 1)] += 1.0
        rows = counts.sum(axis=1, keepdims=True)
        self.transitions = np.divide(counts, rows, out=np.zeros_like(counts), where=rows > 0)
        self.durations = self._smoothed(hist)
        if prior is not None:
            self._shrink_to(prior, rows, hist.sum(axis=1, keepdims=True), prior_weight)
        self._solve()

    def _shrink_to(
        self, prior: SemiMarkovNeeds, n_moves: np.ndarray, n_segments: np.ndarray, w: float
    ) -> None:
        """Posterior means with ``prior``'s rows as the prior (see :meth:`fit`)."""
        if prior.transitions.shape != self.transitions.shape or prior.durations.shape != self.durations.shape:
            raise ValueError("the prior chain must have the same states and steps")
        if not (np.isfinite(w) and w > 0):
            raise ValueError(f"prior_weight must be a positive number of segments, got {w}")
        self.transitions = (n_moves * self.transitions + w * prior.transitions) / (n_moves + w)
        self.durations = (n_segments * self.durations + w * prior.durations) / (n_segments + w)

    def _smoothed(self, hist: np.ndarray) -> np.ndarray:
        """Per label, the duration pmf over d = 0..T (d = 0 is 0): the histogram (whose last
        column counts segments longer than T) smoothed over 1..T and normalised with that tail."""
        body, tail = hist[:, : self.steps + 1].copy(), hist[:, self.steps + 1]
        if self.smoothing_s > 0:
            sigma = self.smoothing_s / STEP_S
            offsets = np.arange(-int(np.ceil(3 * sigma)), int(np.ceil(3 * sigma)) + 1)
            kernel = np.exp(-0.5 * (offsets / sigma) ** 2)
            smoothed = np.zeros_like(body)
            src = np.arange(1, self.steps + 1)
            for shift, w in zip(offsets, kernel / kernel.sum()):
                dst = np.clip(src + shift, 1, self.steps)  # mass pushed past an end stays there
                np.add.at(smoothed, (slice(None), dst), w * body[:, src])
            body = smoothed
        total = body.sum(axis=1) + tail
        return np.divide(body, total[:, None], out=np.zeros_like(body), where=total[:, None] > 0)

    def _solve(self) -> None:
        """``H[o, b, t]`` for t = 0..T by the recurrence (vectorised over objects and labels)."""
        needed = self.needs
        hits = np.zeros((needed.shape[0], self.n_labels, self.steps + 1))
        hits[needed] = 1.0
        # onward[o, b, t] = sum_b' P[b, b'] H[o, b', t]: where a segment of b leads, t steps after it ends
        onward = np.zeros_like(hits)
        onward[:, :, 0] = hits[:, :, 0] @ self.transitions.T
        for t in range(1, self.steps + 1):
            d = np.arange(1, t + 1)
            # sum_d dur[b, d] * onward[o, b, t - d]
            value = np.einsum("bd,obd->ob", self.durations[:, d], onward[:, :, t - d])
            hits[:, :, t] = np.where(needed, 1.0, value)
            onward[:, :, t] = hits[:, :, t] @ self.transitions.T
        self.hits = hits

    # ------------------------------------------------------------------ forecasting
    def forecast(self, current: int, elapsed_s: float) -> np.ndarray:
        """(K, len(horizons_s)) probabilities that each object is needed within each horizon,
        the recognised ``current`` label having lasted ``elapsed_s`` seconds so far."""
        k_objects = self.needs.shape[0]
        if not 0 <= current < self.n_labels or self.transitions[current].sum() <= 0:
            return np.zeros((k_objects, self.horizons_s.size))
        e = int(elapsed_s / STEP_S)
        residual = np.zeros(self.steps + 1)  # r(k), k = 0..T (k = 0 unused)
        pmf = self.durations[current]
        if e + 1 <= self.steps:
            later = pmf[e + 1 :]
            mass = later.sum() + max(1.0 - pmf.sum(), 0.0)  # the tail beyond T is "later" too
            if mass > 1e-12:
                residual[1 : self.steps + 1 - e] = later / mass
            else:
                residual[1] = 1.0  # longer than every training segment: it ends now
        # Q[o, t] = sum_b' P[c, b'] H[o, b', t]
        onward = np.einsum("b,obt->ot", self.transitions[current], self.hits)
        out = np.empty((k_objects, self.horizons_s.size))
        for j, h in enumerate(self._h_steps):
            k = np.arange(1, h + 1)
            out[:, j] = onward[:, h - k] @ residual[k]
        return np.clip(np.maximum.accumulate(out, axis=1), 0.0, 1.0)

    # ------------------------------------------------------------------ state
    def state(self) -> dict[str, np.ndarray]:
        return {"transitions": self.transitions, "durations": self.durations}

    def restore(self, transitions: np.ndarray, durations: np.ndarray) -> None:
        """Set ``P`` and ``dur`` (checked for shape and values) and solve for ``H``."""
        p = np.asarray(transitions, dtype=np.float64)
        dur = np.asarray(durations, dtype=np.float64)
        if p.shape != (self.n_labels, self.n_labels) or dur.shape != (self.n_labels, self.steps + 1):
            raise ValueError(
                f"semi-Markov state: transitions must be ({self.n_labels}, {self.n_labels}) and durations "
                f"({self.n_labels}, {self.steps + 1}), got {p.shape} and {dur.shape}"
            )
        if not (np.all(np.isfinite(p)) and np.all(np.isfinite(dur))) or p.min() < 0 or dur.min() < 0:
            raise ValueError("semi-Markov state: transitions and durations must be finite and non-negative")
        if np.any(p.sum(axis=1) > 1 + 1e-6) or np.any(dur.sum(axis=1) > 1 + 1e-6):
            raise ValueError("semi-Markov state: a row of transitions or durations sums past 1")
        self.transitions, self.durations = p, dur
        self._solve()


class PauseContext:
    """Chain states in which the pause label remembers the label before it.

    A first-order chain over labels forgets, at every pause between activities, which activity
    it follows: ``P[pause, pick_up mug]`` mixes "after a call" with "after the biscuits". Here
    state ``label`` stands for itself, except a segment of ``pause`` that follows a segment of
    ``b`` (the last segment that was not a pause), whose state is ``n_labels + b``; a pause
    before any activity is the plain ``pause`` state. ``n_states = 2 * n_labels`` (most never
    occur). The states of a sequence depend only on its past, so the online :meth:`step`
    gives the same states as :meth:`states_of`.

    Args:
        n_labels: the number of labels.
        pause: the label id of the pause (``idle``).
    """

    def __init__(self, n_labels: int, pause: int = 0) -> None:
        if not 0 <= pause < n_labels:
            raise ValueError(f"pause must be a label id in [0, {n_labels}), got {pause}")
        self.n_labels, self.pause = int(n_labels), int(pause)
        self.n_states = 2 * self.n_labels
        self.reset()

    def needs(self, label_needs: np.ndarray) -> np.ndarray:
        """(K, n_states) bool from the labels' (K, n_labels): a remembered pause needs nothing."""
        label_needs = np.asarray(label_needs, dtype=bool)
        return np.concatenate([label_needs, np.zeros_like(label_needs)], axis=1)

    def reset(self) -> None:
        """Forget the sequence (before each episode)."""
        self._current, self._before = IGNORE, IGNORE

    def step(self, label: int) -> int:
        """The state of the next frame, labelled ``label`` (``IGNORE`` passes through)."""
        label = int(label)
        if label == IGNORE:
            return IGNORE
        if label != self._current:
            if self._current not in (IGNORE, self.pause):
                self._before = self._current
            self._current = label
        if label == self.pause and self._before != IGNORE:
            return self.n_labels + self._before
        return label

    def states_of(self, labels: np.ndarray) -> np.ndarray:
        """(T,) int64 state per frame of a (T,) label sequence (vectorised over segments)."""
        labels = np.asarray(labels, dtype=np.int64)
        out = labels.copy()
        before = IGNORE
        for label, start, end in segments_of(labels):
            if label == IGNORE:
                continue
            if label == self.pause and before != IGNORE:
                out[start:end] = self.n_labels + before
            elif label != self.pause:
                before = label
        return out

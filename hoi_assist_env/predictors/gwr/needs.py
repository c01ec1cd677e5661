"""``gwr``'s need forecast: GWR_a's temporal links followed step by step, the label links read
at each step.

The first paper's chain prediction follows the strongest temporal link; here every link is
followed with its weight. GWR_a's temporal links count consecutive best units of the training
sequences (Algorithm 1), self-links included, so row-normalised they are a chain over units with
one step per training sample: a unit's self-link is its dwell time (expected steps
``1 / (1 - T[u, u])``). ``T^m`` (``m`` steps per second: ``30 / stride``) steps the chain one
second at a time; a unit with no outgoing link ends its chain (it stays).

Each unit's label distribution is its row of Eq. 6's normalised label links, normalised to sum
1; ``r[u, k]`` = P(the unit's label needs object ``k`` within reach). The probability that ``k``
is needed within ``s`` seconds from unit ``u`` -- a need at one of the units visited at 1, 2, ...,
``s`` s, the first one absorbing -- is the dynamic programme

    F_0 = 0,    F_{s+1} = C (r + (1 - r) * F_s),    C = T^m,

for all units and objects at once (``(n, n) @ (n, K)`` per second). The need the human is in the
middle of is not the *next* one: while the recognised label ``L`` needs an object, its share of
``r`` (``q_u(L)`` for the objects ``L`` needs) is left out -- also for a later segment of the same
label within the horizon, which this first-order chain cannot tell apart (the forecast errs low
for such repeats). Tables are computed once per recognised label, when first asked for.

The ``next_links`` read-out chained the same way (``need_readout="next_links"`` of the ``gwr``
predictor): ``r`` is read from each unit's learned label of the *next* segment (Eq. 5's label
links for the next label, :func:`~hoi_assist_env.predictors.gwr.readouts.next_label_links`)
instead of its own label's, and nothing is left out (a next segment is never the current one).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hoi_assist_env.metrics.needs import LABEL_NEEDS


def step_matrix(temporal: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """(n, n) row-stochastic chain over units from GWR_a's temporal links (self-links kept);
    a dead unit or one without outgoing links stays where it is."""
    links = np.where(alive[None, :], np.asarray(temporal, dtype=np.float64), 0.0)
    totals = links.sum(axis=1)
    ends = (totals <= 0) | ~alive
    out = links / np.where(ends, 1.0, totals)[:, None]
    out[ends] = 0.0
    out[np.flatnonzero(ends), np.flatnonzero(ends)] = 1.0
    return out


def matrix_power(matrix: np.ndarray, exponent: int) -> np.ndarray:
    """``matrix ** exponent`` by repeated squaring (``exponent`` >= 1)."""
    if exponent < 1:
        raise ValueError(f"exponent must be >= 1, got {exponent}")
    result, base = None, matrix
    while exponent:
        if exponent & 1:
            result = base if result is None else result @ base
        exponent >>= 1
        if exponent:
            base = base @ base
    return result


class ChainNeeds:
    """Need forecasts per GWR_a unit (see the module docstring).

    Args:
        temporal: (n, n) temporal links of GWR_a (its first ``n`` units).
        alive: (n,) bool, the units in use.
        label_weights: (n, labels) Eq. 6's normalised label links.
        steps_per_s: chain steps per second (training samples per second: 30 / stride).
        horizons_s: the forecast's horizons, whole seconds.
        exclude_current: leave the recognised label's own need out of each unit's share (right
            for ``label_weights`` of the unit's own label; off for the ``next_links`` read-out,
            whose weights are already the label of the *next* segment).
    """

    def __init__(
        self,
        temporal: np.ndarray,
        alive: np.ndarray,
        label_weights: np.ndarray,
        steps_per_s: int,
        horizons_s: Sequence[float],
        exclude_current: bool = True,
    ) -> None:
        if any(h <= 0 or h != round(h) for h in horizons_s):
            raise ValueError(f"horizons must be whole positive seconds, got {tuple(horizons_s)}")
        self.horizons = np.asarray(horizons_s, dtype=np.int64)
        alive = np.asarray(alive, dtype=bool)
        weights = np.where(alive[:, None], np.clip(label_weights, 0.0, None), 0.0)
        totals = weights.sum(axis=1, keepdims=True)
        #: (n, labels) each unit's label distribution (rows of zeros: no label)
        self.label_dist = np.divide(weights, totals, out=np.zeros_like(weights), where=totals > 0)
        self.unit_needs = self.label_dist @ LABEL_NEEDS.astype(np.float64)  # (n, K)
        self._temporal, self._alive, self._steps_per_s = np.asarray(temporal), alive, int(steps_per_s)
        self.exclude_current = bool(exclude_current)
        self._second: np.ndarray | None = None  # T^steps_per_s, computed when first needed
        self._tables: dict[int, np.ndarray] = {}

    def table(self, current: int) -> np.ndarray:
        """(n, K, H) float32: P(object needed within each horizon | at unit u, in label ``current``)."""
        key = int(current) if self.exclude_current and current >= 0 and LABEL_NEEDS[current].any() else -1
        if key not in self._tables:
            if self._second is None:
                self._second = matrix_power(step_matrix(self._temporal, self._alive), self._steps_per_s)
            need = self.unit_needs.copy()
            if key >= 0:  # the need the human is in is not the next one
                need -= self.label_dist[:, [key]] * LABEL_NEEDS[key].astype(np.float64)[None, :]
                need = np.clip(need, 0.0, 1.0)
            out = np.zeros((need.shape[0], need.shape[1], self.horizons.size), dtype=np.float32)
            within = np.zeros_like(need)
            for s in range(1, int(self.horizons.max()) + 1):
                within = self._second @ (need + (1.0 - need) * within)
                out[:, :, self.horizons == s] = within[:, :, None]
            self._tables[key] = np.clip(np.maximum.accumulate(out, axis=2), 0.0, 1.0)
        return self._tables[key]

    def forecast(self, unit: int, current: int) -> np.ndarray:
        """(K, H) float32 forecast from ``unit`` while label ``current`` (-1: none) is recognised."""
        return self.table(current)[unit]

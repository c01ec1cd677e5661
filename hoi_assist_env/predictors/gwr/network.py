"""A vectorised Grow-When-Required network (Marsland et al. 2002; the first paper's Algorithm 1).

State lives in preallocated arrays that double when full: ``weights`` (capacity, dim), firing
counters ``habituation`` (capacity,), edge ages ``edge_age`` (capacity, capacity; -1 = no
edge, symmetric) and an ``alive`` mask (removed neurons leave a hole that the next insertion
reuses). One training step is Algorithm 1's steps 3-10 for one input sample:

3. best ``b`` and second-best ``s`` by (weighted) squared distance, one matrix-vector product
   plus two ``argmax``;
4. connect ``b``-``s`` with age 0;
5. if the activity ``a = exp(-||x - w_b||)`` is below ``a_T`` and ``h_b < f_T`` (or a subclass
   forces it), insert ``r`` at ``0.5 (x + w_b)`` with ``h_r = 1``, edges ``r-b``, ``r-s``, and
   remove ``b-s``;
6. otherwise move ``b`` by ``eps_b h_b (x - w_b)`` and its neighbours by ``eps_n h_i (x - w_i)``,
   and age ``b``'s edges by one;
9. habituate ``b`` and its neighbours: ``dh = tau kappa (1 - h) - tau``;
10. remove edges older than the maximum age, then neurons left without edges.

Where the paper is silent, our choices: step 9 runs on every sample, inserted or not (the
algorithm lists it unconditionally) and on the neighbours *after* step 5's edge changes; step 10
runs on every sample, and since only ``b``'s edges age, only they are checked; a newly inserted
neuron is never removed in its own step; the two initial neurons are drawn from the first two
samples (not random) so training is deterministic given the data order.

Speed (the training loop, :meth:`GWR._run`): the weights are stored in float32 (half the
memory traffic: GWR_a's 1000 x 339 weights then fit a core's cache) together with half their
weighted squared norms ``half_sq`` (+inf for holes), so ``weights @ (f * x) - half_sq`` ranks
the neurons in one BLAS call, and best and second best come from two ``argmax`` (cheaper here
than ``argpartition``). The winner's distance -- hence the activity and the insertion test --
and the updates of ``b`` and its neighbours are computed in float32, the stored precision
(relative rounding 6e-8, far below any learning step); the activity, the habituation and the
Hebbian links are float64. Only near-ties closer than float32 rounding can rank differently
from an exact float64 search. ``b`` and its neighbours are updated together (one gather, one
scatter); the constants, the per-sample search inputs and the arrays are bound to locals once
per call, not looked up per sample. Training GWR_p and GWR_m in lockstep on stacked storage
(one set of array operations for both) was tried and measured slower than two loops.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class GWRParams:
    """Learning parameters (defaults: the first paper's Table I)."""

    activation_threshold: float = 0.98
    firing_threshold: float = 0.1
    eps_b: float = 0.1
    eps_n: float = 0.01
    tau_b: float = 0.3
    tau_n: float = 0.1
    kappa: float = 1.05
    max_edge_age: int = 100

    def __post_init__(self) -> None:
        if not 0.0 < self.eps_n < self.eps_b < 1.0:
            raise ValueError("learning rates must satisfy 0 < eps_n < eps_b < 1")
        if not 0.0 < self.activation_threshold < 1.0:
            raise ValueError("activation_threshold must be in (0, 1)")
        if self.max_edge_age < 1:
            raise ValueError("max_edge_age must be >= 1")

    def as_dict(self) -> dict:
        return asdict(self)


class GWR:
    """A Grow-When-Required network over ``dim``-dimensional inputs.

    Args:
        dim: input dimension.
        params: :class:`GWRParams`.
        feature_weights: (dim,) non-negative weights of the squared distance (default ones).
        capacity: initial number of neuron slots (doubles when full).
        max_neurons: optional cap; at the cap a sample that would insert adapts the best unit.
    """

    #: Subclasses that implement :meth:`_force_insert` / :meth:`_after_step` set this.
    _hooks = False

    def __init__(
        self,
        dim: int,
        params: GWRParams | None = None,
        feature_weights: np.ndarray | None = None,
        capacity: int = 64,
        max_neurons: int | None = None,
    ) -> None:
        self.dim = int(dim)
        self.params = params or GWRParams()
        self.feature_weights = (
            np.ones(dim) if feature_weights is None else np.asarray(feature_weights, dtype=np.float64)
        )
        if self.feature_weights.shape != (dim,) or np.any(self.feature_weights < 0):
            raise ValueError(f"feature_weights must be ({dim},) and non-negative")
        self.weights = np.zeros((capacity, dim), dtype=np.float32)
        self.half_sq = np.full(capacity, np.inf, dtype=np.float32)  # 0.5 ||w||^2_f; inf: no neuron
        self.habituation = np.ones(capacity)
        self.edge_age = np.full((capacity, capacity), -1, dtype=np.int32)
        self.alive = np.zeros(capacity, dtype=bool)
        self.size = 0  # slots in use (alive or holes), [0, size)
        self.inserted = 0
        self.removed = 0
        self.max_neurons = max_neurons

    # ------------------------------------------------------------------ storage
    @property
    def capacity(self) -> int:
        return self.weights.shape[0]

    @property
    def n_neurons(self) -> int:
        return int(self.alive[: self.size].sum())

    def _grow(self) -> None:
        old = self.capacity
        new = 2 * old
        self.weights = np.concatenate([self.weights, np.zeros((old, self.dim), dtype=np.float32)])
        self.half_sq = np.concatenate([self.half_sq, np.full(old, np.inf, dtype=np.float32)])
        self.habituation = np.concatenate([self.habituation, np.ones(old)])
        age = np.full((new, new), -1, dtype=np.int32)
        age[:old, :old] = self.edge_age
        self.edge_age = age
        self.alive = np.concatenate([self.alive, np.zeros(old, dtype=bool)])
        self._grow_extra(old, new)

    def _grow_extra(self, old: int, new: int) -> None:
        """Subclasses enlarge their per-neuron arrays here."""

    def _new_slot(self) -> int:
        holes = np.flatnonzero(~self.alive[: self.size])
        if holes.size:
            return int(holes[0])
        if self.size == self.capacity:
            self._grow()
        self.size += 1
        return self.size - 1

    def _add_neuron(self, weight: np.ndarray) -> int:
        r = self._new_slot()
        self.weights[r] = weight
        self._refresh_norms(np.array([r]))
        self.habituation[r] = 1.0
        self.edge_age[r, :] = -1
        self.edge_age[:, r] = -1
        self.alive[r] = True
        self._reset_extra(r)
        self.inserted += 1
        return r

    def _reset_extra(self, r: int) -> None:
        """Subclasses clear their per-neuron state of slot ``r`` here."""

    def _remove_neuron(self, i: int) -> None:
        self.alive[i] = False
        self.edge_age[i, :] = -1
        self.edge_age[:, i] = -1
        self.weights[i] = 0.0
        self.half_sq[i] = np.inf
        self._reset_extra(i)
        self.removed += 1

    def _connect(self, i: int, j: int) -> None:
        self.edge_age[i, j] = self.edge_age[j, i] = 0

    def _refresh_norms(self, rows: np.ndarray) -> None:
        """Recompute the half weighted squared norms of ``rows`` from the stored weights."""
        w = self.weights[rows].astype(np.float64)
        self.half_sq[rows] = 0.5 * ((w * w) @ self.feature_weights)

    def _scores(self, x: np.ndarray) -> np.ndarray:
        """(size,) ``w.(f x) - 0.5 ||w||^2_f``: larger is nearer (-inf for holes)."""
        score = self.weights[: self.size] @ (self.feature_weights * x).astype(np.float32)
        score -= self.half_sq[: self.size]
        return score

    # ------------------------------------------------------------------ queries
    def squared_distances(self, x: np.ndarray) -> np.ndarray:
        """(size,) exact weighted squared distances from ``x`` to every slot (inf for holes)."""
        x = np.asarray(x, dtype=np.float64)
        diff = self.weights[: self.size] - x
        d2 = (diff * diff) @ self.feature_weights
        d2[~self.alive[: self.size]] = np.inf
        return d2

    def _distance(self, unit: int, x: np.ndarray) -> float:
        diff = x - self.weights[unit]
        return math.sqrt(float((diff * diff) @ self.feature_weights))

    def best_two(self, x: np.ndarray) -> tuple[int, int, float]:
        """(best, second-best, distance to best)."""
        x = np.asarray(x, dtype=np.float64)
        score = self._scores(x)
        b = int(score.argmax())
        score[b] = -np.inf
        s = int(score.argmax())
        return b, s, self._distance(b, x)

    def best_batch(self, data: np.ndarray, chunk: int = 4096) -> np.ndarray:
        """(N,) best-matching units of the rows of ``data`` (N, dim), by matrix products."""
        data = np.asarray(data, dtype=np.float64)
        out = np.empty(len(data), dtype=np.int64)
        for start in range(0, len(data), chunk):
            x = (data[start : start + chunk] * self.feature_weights).astype(np.float32)
            score = x @ self.weights[: self.size].T
            score -= self.half_sq[: self.size]
            out[start : start + chunk] = np.argmax(score, axis=1)
        return out

    def best(self, x: np.ndarray) -> tuple[int, float]:
        """Best-matching unit and its activity ``exp(-distance)``."""
        x = np.asarray(x, dtype=np.float64)
        b = int(self._scores(x).argmax())
        return b, math.exp(-self._distance(b, x))

    def neighbours(self, i: int) -> np.ndarray:
        return np.flatnonzero(self.edge_age[i, : self.size] >= 0)

    def quantization_error(self, data: np.ndarray) -> float:
        """Mean (weighted) distance of each sample to its best-matching unit."""
        w = self.weights[: self.size][self.alive[: self.size]]
        total = 0.0
        for chunk in np.array_split(np.asarray(data, dtype=np.float64), max(1, len(data) // 2048)):
            diff = chunk[:, None, :] - w[None, :, :]
            total += np.sqrt(((diff * diff) @ self.feature_weights).min(axis=1)).sum()
        return total / len(data)

    # ------------------------------------------------------------------ learning
    def _force_insert(self, b: int, i: int) -> bool:
        """Subclass hook (with ``_hooks``): insert regardless of activity for sample ``i`` of the run."""
        return False

    def _after_step(self, b: int, activity: float, i: int) -> None:
        """Subclass hook (with ``_hooks``): runs after step 6 with the best unit of sample ``i``."""

    def step(self, x: np.ndarray) -> int:
        """Train on one sample (Algorithm 1, steps 3-10); returns the best-matching unit."""
        return self._run(np.asarray(x, dtype=np.float64)[None, :], 1)

    def fit(self, data: np.ndarray, epochs: int = 1) -> None:
        """``epochs`` passes over ``data`` (N, dim), in order."""
        data = np.asarray(data, dtype=np.float64)
        if data.ndim != 2 or data.shape[1] != self.dim:
            raise ValueError(f"data must be (N, {self.dim}), got {data.shape}")
        self._run(data, epochs)

    def _seed(self, x: np.ndarray) -> int:
        """Step 1: the first two samples become the two initial, connected neurons."""
        self._add_neuron(x)
        if self.n_neurons == 2:
            self._connect(*np.flatnonzero(self.alive[: self.size])[:2])
        return self.size - 1

    def _run(self, data: np.ndarray, epochs: int) -> int:
        """Algorithm 1 over the rows of ``data`` (N, dim), ``epochs`` times; returns the last best unit.

        The per-sample work in the common case (no insertion, no removal) is a fixed sequence
        of about 40 array operations on locals; insertion and removal take the slower generic
        path and rebind the locals (the arrays may have grown).
        """
        data = np.ascontiguousarray(data, dtype=np.float64)
        queries = (data * self.feature_weights).astype(np.float32)  # search inputs: order-independent
        inputs = data.astype(np.float32)
        p = self.params
        a_t, f_t, eps_b, eps_n = p.activation_threshold, p.firing_threshold, p.eps_b, p.eps_n
        tau_b, tau_n, max_age = p.tau_b, p.tau_n, p.max_edge_age
        kb, kn = tau_b * p.kappa, tau_n * p.kappa
        fw = self.feature_weights.astype(np.float32)  # float32 like the rows they weigh
        half_fw = 0.5 * fw
        unit_fw = bool(np.all(fw == 1.0))
        hooks = self._hooks
        force_insert, after_step = self._force_insert, self._after_step
        cap = self.max_neurons
        neg_inf = np.float32(-np.inf)
        b = -1
        n_alive = self.n_neurons
        stale = True
        for _ in range(epochs):
            for i in range(len(data)):
                x = inputs[i]
                if self.size < 2 and n_alive < 2:
                    x = data[i]
                    b = self._seed(x)
                    n_alive = self.n_neurons
                    stale = True
                    continue
                if stale:  # (re)bind the arrays after a growth, insertion or removal
                    n = self.size
                    weights, search, half_sq = self.weights, self.weights[:n], self.half_sq[:n]
                    h, age = self.habituation, self.edge_age
                    # step 9 as h' = h (1 - tau kappa) + (tau kappa - tau): b first, then neighbours
                    h_scale = np.full(n + 1, 1.0 - kn)
                    h_scale[0] = 1.0 - kb
                    h_shift = np.full(n + 1, kn - tau_n)
                    h_shift[0] = kb - tau_b
                    head = np.empty(1, dtype=np.int64)
                    stale = False
                # step 3: best and second best
                score = search @ queries[i]
                score -= half_sq
                b = int(score.argmax())
                score[b] = neg_inf
                s = int(score.argmax())
                # step 4; b's edges (s included) and the rows to update, b first
                row = age[b]
                row[s] = 0
                age[s, b] = 0
                edges = row[:n]
                linked = edges >= 0
                nb = linked.nonzero()[0]
                head[0] = b
                rows = np.concatenate((head, nb))
                w_rows = weights[rows]
                diff = x - w_rows
                d_b = diff[0]
                d2 = float(d_b @ d_b) if unit_fw else float((d_b * d_b) @ fw)
                activity = math.exp(-math.sqrt(d2))
                h_rows = h[rows]
                h_b = float(h_rows[0])
                wants = (activity < a_t and h_b < f_t) or (hooks and force_insert(b, i))
                if wants and (cap is None or n_alive < cap):
                    n_alive += self._insert(data[i], b, s, i, activity)  # step 5 (rare)
                    stale = True
                    continue
                # step 6: adapt b and its neighbours together, age b's edges
                rate = (h_rows * eps_n).astype(np.float32)
                rate[0] = eps_b * h_b
                diff *= rate[:, None]
                diff += w_rows
                weights[rows] = diff
                half_sq[rows] = (diff * diff) @ half_fw
                np.add(edges, linked, out=edges, casting="unsafe")  # +1 on every edge of b
                age[nb, b] = edges[nb]
                if hooks:
                    after_step(b, activity, i)
                # step 9
                k = len(rows)
                h[rows] = h_rows * h_scale[:k] + h_shift[:k]
                # step 10 (rare)
                if edges.max() > max_age:
                    removed = self._remove_old_edges(b, nb, -1)
                    if removed:
                        n_alive -= removed
                        stale = True
        return b

    def _insert(self, x: np.ndarray, b: int, s: int, i: int, activity: float) -> int:
        """Algorithm 1's step 5 for sample ``i`` (``x`` (dim,), float64) with best ``b`` and second
        ``s``, and the steps after it through the generic methods: a new unit halfway between ``x``
        and ``b`` linked to both (their own edge dropped), the habituation of ``b`` and its
        neighbours, old edges removed. Returns the change in live units (+1 less the removed)."""
        p = self.params
        r = self._add_neuron(0.5 * (x + self.weights[b]))
        self._connect(r, b)
        self._connect(r, s)
        self.edge_age[b, s] = self.edge_age[s, b] = -1
        nb = self.neighbours(b)
        if self._hooks:
            self._after_step(b, activity, i)
        hab = self.habituation
        hab[b] += p.tau_b * p.kappa * (1.0 - hab[b]) - p.tau_b
        hab[nb] += p.tau_n * p.kappa * (1.0 - hab[nb]) - p.tau_n
        return 1 - self._remove_old_edges(b, nb, r)

    def _remove_old_edges(self, b: int, nb: np.ndarray, inserted: int) -> int:
        """Step 10 for ``b``'s edges: drop those past the maximum age, then isolated neurons.

        Returns the number of neurons removed (never ``inserted``, the neuron of this step).
        """
        old = nb[self.edge_age[b, nb] > self.params.max_edge_age]
        if not old.size:
            return 0
        self.edge_age[b, old] = -1
        self.edge_age[old, b] = -1
        removed = 0
        for i in np.concatenate([old, [b]]):
            if i != inserted and self.alive[i] and not np.any(self.edge_age[i, : self.size] >= 0):
                self._remove_neuron(int(i))
                removed += 1
        return removed

    # ------------------------------------------------------------------ persistence
    def state(self, prefix: str) -> dict[str, np.ndarray]:
        n = self.size
        return {
            f"{prefix}weights": self.weights[:n].copy(),
            f"{prefix}habituation": self.habituation[:n].copy(),
            f"{prefix}edge_age": self.edge_age[:n, :n].copy(),
            f"{prefix}alive": self.alive[:n].copy(),
            f"{prefix}feature_weights": self.feature_weights.copy(),
        }

    def restore(self, arrays: dict[str, np.ndarray], prefix: str) -> None:
        w = np.asarray(arrays[f"{prefix}weights"], dtype=np.float32)
        n = w.shape[0]
        cap = max(64, 1 << int(np.ceil(np.log2(max(n, 1)))))
        self.weights = np.zeros((cap, self.dim), dtype=np.float32)
        self.weights[:n] = w
        self.habituation = np.ones(cap)
        self.habituation[:n] = arrays[f"{prefix}habituation"]
        self.edge_age = np.full((cap, cap), -1, dtype=np.int32)
        self.edge_age[:n, :n] = arrays[f"{prefix}edge_age"]
        self.alive = np.zeros(cap, dtype=bool)
        self.alive[:n] = arrays[f"{prefix}alive"]
        self.feature_weights = np.asarray(arrays[f"{prefix}feature_weights"], dtype=np.float64)
        self.size = n
        self.half_sq = np.full(cap, np.inf, dtype=np.float32)
        self._refresh_norms(np.flatnonzero(self.alive[:n]))

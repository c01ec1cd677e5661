"""A vectorised Grow-When-Required network (Marsland et al. 2002; the first paper's Algorithm 1).

State lives in preallocated arrays that double when full: ``weights`` (capacity, dim), firing
counters ``habituation`` (capacity,), edge ages ``edge_age`` (capacity, capacity; -1 = no
edge, symmetric) and an ``alive`` mask (removed neurons leave a hole that the next insertion
reuses). One :meth:`GWR.step` is Algorithm 1's steps 3-10 for one input sample:

3. best ``b`` and second-best ``s`` by (weighted) squared distance, one array op plus
   ``argpartition``;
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
"""

from __future__ import annotations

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
        self.weights = np.zeros((capacity, dim))
        self.sq_norms = np.zeros(capacity)  # weighted squared norm of each weight, kept current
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
        self.weights = np.concatenate([self.weights, np.zeros((old, self.dim))])
        self.sq_norms = np.concatenate([self.sq_norms, np.zeros(old)])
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
        self._reset_extra(i)
        self.removed += 1

    def _connect(self, i: int, j: int) -> None:
        self.edge_age[i, j] = self.edge_age[j, i] = 0

    def _refresh_norms(self, rows: np.ndarray) -> None:
        w = self.weights[rows]
        self.sq_norms[rows] = (w * w) @ self.feature_weights

    # ------------------------------------------------------------------ queries
    def squared_distances(self, x: np.ndarray) -> np.ndarray:
        """(size,) weighted squared distances from ``x`` to every slot (inf for holes).

        ``||w - x||^2 = ||w||^2 - 2 w.x + ||x||^2`` in the weighted norm, with the neurons'
        norms kept up to date: one matrix-vector product per sample.
        """
        fx = self.feature_weights * x
        d2 = self.sq_norms[: self.size] - 2.0 * (self.weights[: self.size] @ fx) + float(x @ fx)
        np.maximum(d2, 0.0, out=d2)
        d2[~self.alive[: self.size]] = np.inf
        return d2

    def best_two(self, x: np.ndarray) -> tuple[int, int, float]:
        """(best, second-best, distance to best)."""
        d2 = self.squared_distances(x)
        two = np.argpartition(d2, 1)[:2]
        b, s = (two[0], two[1]) if d2[two[0]] <= d2[two[1]] else (two[1], two[0])
        return int(b), int(s), float(np.sqrt(d2[b]))

    def best_batch(self, data: np.ndarray, chunk: int = 4096) -> np.ndarray:
        """(N,) best-matching units of the rows of ``data`` (N, dim), by matrix products."""
        data = np.asarray(data, dtype=np.float64)
        w = self.weights[: self.size]
        out = np.empty(len(data), dtype=np.int64)
        for start in range(0, len(data), chunk):
            x = data[start : start + chunk]
            fx = x * self.feature_weights
            d2 = (
                self.sq_norms[: self.size][None, :] - 2.0 * (fx @ w.T) + np.einsum("ij,ij->i", x, fx)[:, None]
            )
            d2[:, ~self.alive[: self.size]] = np.inf
            out[start : start + chunk] = np.argmin(d2, axis=1)
        return out

    def best(self, x: np.ndarray) -> tuple[int, float]:
        """Best-matching unit and its activity ``exp(-distance)``."""
        d2 = self.squared_distances(x)
        b = int(np.argmin(d2))
        return b, float(np.exp(-np.sqrt(d2[b])))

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
    def _force_insert(self, b: int, x: np.ndarray) -> bool:
        """Subclass hook: insert a neuron regardless of activity (GWR_a's object mismatch)."""
        return False

    def _after_step(self, b: int, activity: float, x: np.ndarray) -> None:
        """Subclass hook: runs after step 6 with the best unit of this sample."""

    def step(self, x: np.ndarray) -> int:
        """Train on one sample (Algorithm 1, steps 3-10); returns the best-matching unit."""
        x = np.asarray(x, dtype=np.float64)
        if self.size < 2 and self.n_neurons < 2:
            self._add_neuron(x)
            if self.n_neurons == 2:
                self._connect(*np.flatnonzero(self.alive[: self.size])[:2])
            return self.size - 1
        p = self.params
        b, s, dist = self.best_two(x)
        self._connect(b, s)
        activity = float(np.exp(-dist))
        inserted = -1
        wants = (
            activity < p.activation_threshold and self.habituation[b] < p.firing_threshold
        ) or self._force_insert(b, x)
        if wants and (self.max_neurons is None or self.n_neurons < self.max_neurons):
            inserted = self._add_neuron(0.5 * (x + self.weights[b]))
            self._connect(inserted, b)
            self._connect(inserted, s)
            self.edge_age[b, s] = self.edge_age[s, b] = -1
            nb = self.neighbours(b)
        else:
            nb = self.neighbours(b)
            self.weights[b] += p.eps_b * self.habituation[b] * (x - self.weights[b])
            self.weights[nb] += p.eps_n * self.habituation[nb, None] * (x - self.weights[nb])
            self._refresh_norms(np.append(nb, b))
            self.edge_age[b, nb] += 1
            self.edge_age[nb, b] += 1
        self._after_step(b, activity, x)
        self.habituation[b] += p.tau_b * p.kappa * (1.0 - self.habituation[b]) - p.tau_b
        self.habituation[nb] += p.tau_n * p.kappa * (1.0 - self.habituation[nb]) - p.tau_n
        old = nb[self.edge_age[b, nb] > p.max_edge_age]
        if old.size:
            self.edge_age[b, old] = -1
            self.edge_age[old, b] = -1
            for i in np.concatenate([old, [b]]):
                if i != inserted and self.alive[i] and not np.any(self.edge_age[i, : self.size] >= 0):
                    self._remove_neuron(int(i))
        return b

    def fit(self, data: np.ndarray, epochs: int = 1) -> None:
        """``epochs`` passes over ``data`` (N, dim), in order."""
        data = np.asarray(data, dtype=np.float64)
        if data.ndim != 2 or data.shape[1] != self.dim:
            raise ValueError(f"data must be (N, {self.dim}), got {data.shape}")
        for _ in range(epochs):
            for x in data:
                self.step(x)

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
        w = np.asarray(arrays[f"{prefix}weights"], dtype=np.float64)
        n = w.shape[0]
        cap = max(64, 1 << int(np.ceil(np.log2(max(n, 1)))))
        self.weights = np.zeros((cap, self.dim))
        self.weights[:n] = w
        self.habituation = np.ones(cap)
        self.habituation[:n] = arrays[f"{prefix}habituation"]
        self.edge_age = np.full((cap, cap), -1, dtype=np.int32)
        self.edge_age[:n, :n] = arrays[f"{prefix}edge_age"]
        self.alive = np.zeros(cap, dtype=bool)
        self.alive[:n] = arrays[f"{prefix}alive"]
        self.feature_weights = np.asarray(arrays[f"{prefix}feature_weights"], dtype=np.float64)
        self.size = n
        self.sq_norms = np.zeros(cap)
        self._refresh_norms(np.arange(n))

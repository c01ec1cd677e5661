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
the neurons in one BLAS call. The winner's distance -- hence the activity, the insertion test and
every Hebbian update -- is then computed in float64 from ``x - w_b``, and the updates are
computed in float64 and stored rounded to float32 (relative rounding 6e-8, far below any
learning step). Only near-ties closer than float32 rounding can rank differently from an exact
float64 search. ``b`` and its neighbours are updated together (one gather, one scatter); the
constants, the per-sample search inputs and the arrays are bound to locals once per call, not
looked up per sample.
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
        of array operations on locals; insertion and removal take the slower generic path and
        rebind the locals (the arrays may have grown).
        """
        data = np.ascontiguousarray(data, dtype=np.float64)
        queries = (data * self.feature_weights).astype(np.float32)  # search inputs: order-independent
        p = self.params
        a_t, f_t, eps_b, eps_n = p.activation_threshold, p.firing_threshold, p.eps_b, p.eps_n
        tau_b, tau_n, max_age = p.tau_b, p.tau_n, p.max_edge_age
        kb, kn = tau_b * p.kappa, tau_n * p.kappa
        fw = self.feature_weights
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
                x = data[i]
                if self.size < 2 and n_alive < 2:
                    b = self._seed(x)
                    n_alive = self.n_neurons
                    stale = True
                    continue
                if stale:  # (re)bind the arrays after a growth, insertion or removal
                    n = self.size
                    weights, search, half_sq = self.weights, self.weights[:n], self.half_sq[:n]
                    h, age = self.habituation, self.edge_age
                    rates = np.empty(n + 1)
                    kk = np.full(n + 1, kn)
                    kk[0] = kb
                    tt = np.full(n + 1, tau_n)
                    tt[0] = tau_b
                    head = np.empty(1, dtype=np.int64)
                    stale = False
                # step 3: best and second best
                score = search @ queries[i]
                score -= half_sq
                b = int(score.argmax())
                score[b] = neg_inf
                s = int(score.argmax())
                # step 4
                row = age[b]
                row[s] = 0
                age[s, b] = 0
                nb = np.flatnonzero(row[:n] >= 0)
                head[0] = b
                rows = np.concatenate((head, nb))
                w_rows = weights[rows]
                diff = x - w_rows  # float64
                d_b = diff[0]
                d2 = float(d_b @ d_b) if unit_fw else float((d_b * d_b) @ fw)
                activity = math.exp(-math.sqrt(d2))
                h_b = float(h[b])
                wants = (activity < a_t and h_b < f_t) or (hooks and force_insert(b, i))
                if wants and (cap is None or n_alive < cap):
                    # step 5 (rare): insertion, through the generic methods
                    r = self._add_neuron(0.5 * (x + weights[b]))
                    self._connect(r, b)
                    self._connect(r, s)
                    self.edge_age[b, s] = self.edge_age[s, b] = -1
                    n_alive += 1
                    nb = self.neighbours(b)
                    if hooks:
                        after_step(b, activity, i)
                    hab = self.habituation
                    hab[b] += kb * (1.0 - hab[b]) - tau_b
                    hab[nb] += kn * (1.0 - hab[nb]) - tau_n
                    n_alive -= self._remove_old_edges(b, nb, r)
                    stale = True
                    continue
                # step 6: adapt b and its neighbours together, age b's edges
                k = len(rows)
                h_rows = h[rows]
                rate = rates[:k]
                np.multiply(h_rows, eps_n, out=rate)
                rate[0] = eps_b * h_b
                w_new = w_rows + rate[:, None] * diff  # float64, stored rounded to float32
                weights[rows] = w_new
                half_sq[rows] = 0.5 * ((w_new * w_new) @ fw)
                ages = row[nb] + 1
                row[nb] = ages
                age[nb, b] = ages
                if hooks:
                    after_step(b, activity, i)
                # step 9
                h[rows] = h_rows + (kk[:k] * (1.0 - h_rows) - tt[:k])
                # step 10 (rare)
                if ages.max() > max_age:
                    removed = self._remove_old_edges(b, nb, -1)
                    if removed:
                        n_alive -= removed
                        stale = True
        return b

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


def fit_together(nets: list[GWR], datas: list[np.ndarray], epochs: int = 1) -> None:
    """Train independent networks in lockstep: ``nets[k].fit(datas[k], epochs)`` for every k.

    Each network sees its own samples in its own order, exactly as with separate ``fit`` calls
    (the hierarchy's GWR_p and GWR_m are independent), but one step of every network is done
    by the same array operations on stacked storage, so the per-sample interpreter overhead is
    paid once for all of them. The networks' arrays become views into that storage.

    Lockstep needs plain :class:`GWR` networks (no subclass hooks) of one dimension with unit
    feature weights, a neuron cap each (fixed storage, no growth) and the same parameters up
    to the maximum edge age; anything else is trained one network after the other. Samples are
    paired index by index within an epoch; a longer dataset's extra samples of each epoch are
    trained on their own, after the paired ones. A step in which any network inserts a neuron
    runs each network's own single step instead (same result, slower); so does edge removal.
    """
    if len(nets) != len(datas):
        raise ValueError(f"need one dataset per network, got {len(nets)} networks and {len(datas)}")
    datas = [np.ascontiguousarray(d, dtype=np.float64) for d in datas]
    for net, data in zip(nets, datas):
        if data.ndim != 2 or data.shape[1] != net.dim:
            raise ValueError(f"data must be (N, {net.dim}), got {data.shape}")
    base = {k: v for k, v in nets[0].params.as_dict().items() if k != "max_edge_age"}
    lockstep = (
        len(nets) > 1
        and all(type(net) is GWR and net.dim == nets[0].dim for net in nets)
        and all(np.all(net.feature_weights == 1.0) for net in nets)
        and all(net.max_neurons is not None for net in nets)
        and all({k: v for k, v in n.params.as_dict().items() if k != "max_edge_age"} == base for n in nets)
        and min(len(d) for d in datas) > 0
    )
    if not lockstep:
        for net, data in zip(nets, datas):
            net.fit(data, epochs)
        return
    k_nets, dim = len(nets), nets[0].dim
    cap = max(max(net.max_neurons for net in nets), max(net.capacity for net in nets), 2)
    weights = np.zeros((k_nets, cap, dim), dtype=np.float32)
    half_sq = np.full((k_nets, cap), np.inf, dtype=np.float32)
    hab = np.ones((k_nets, cap))
    age = np.full((k_nets, cap, cap), -1, dtype=np.int32)
    alive = np.zeros((k_nets, cap), dtype=bool)
    for k, net in enumerate(nets):
        c = net.capacity
        weights[k, :c], half_sq[k, :c], hab[k, :c] = net.weights, net.half_sq, net.habituation
        age[k, :c, :c], alive[k, :c] = net.edge_age, net.alive
        net.weights, net.half_sq, net.habituation = weights[k], half_sq[k], hab[k]
        net.edge_age, net.alive = age[k], alive[k]
    flat_w, flat_hs, flat_h = weights.reshape(-1, dim), half_sq.reshape(-1), hab.reshape(-1)
    p = nets[0].params
    a_t, f_t, eps_b, eps_n = p.activation_threshold, p.firing_threshold, p.eps_b, p.eps_n
    max_age = np.array([net.params.max_edge_age for net in nets])
    caps = [net.max_neurons for net in nets]
    ones = np.ones(dim)
    nets_ar = np.arange(k_nets)
    offsets = nets_ar * cap
    kk = np.full(k_nets * cap, p.tau_n * p.kappa)  # step 9's constants: heads first, then neighbours
    kk[:k_nets] = p.tau_b * p.kappa
    tt = np.full(k_nets * cap, p.tau_n)
    tt[:k_nets] = p.tau_b
    neg_inf = np.float32(-np.inf)
    paired = min(len(d) for d in datas)
    xs = np.ascontiguousarray(np.stack([d[:paired] for d in datas], axis=1))  # (paired, K, dim)
    qs = xs.astype(np.float32)
    for _ in range(epochs):
        n_alive = [net.n_neurons for net in nets]
        n = max(net.size for net in nets)
        for i in range(paired):
            if min(n_alive) < 2 or n < 2:  # seeding: each network's own step
                for k, net in enumerate(nets):
                    net._run(xs[i, k][None, :], 1)
                n_alive = [net.n_neurons for net in nets]
                n = max(net.size for net in nets)
                continue
            x = xs[i]
            score = np.matmul(weights[:, :n], qs[i][:, :, None])[:, :, 0]
            score -= half_sq[:, :n]
            b = score.argmax(axis=1)
            score[nets_ar, b] = neg_inf
            s = score.argmax(axis=1)
            mask = age[nets_ar, b, :n] >= 0
            mask[nets_ar, s] = True  # step 4's new edge b-s
            nk, nj = np.nonzero(mask)
            rows = np.concatenate((offsets + b, nk * cap + nj))
            w_rows = flat_w[rows]
            diff = x[np.concatenate((nets_ar, nk))] - w_rows
            d_b = diff[:k_nets]
            activity = np.exp(-np.sqrt(np.einsum("ij,ij->i", d_b, d_b)))
            h_rows = flat_h[rows]
            h_b = h_rows[:k_nets]
            wants = (activity < a_t) & (h_b < f_t)
            if any(wants[k] and n_alive[k] < caps[k] for k in range(k_nets)):
                for k, net in enumerate(nets):  # insertion (rare): each network's own step
                    net._run(x[k][None, :], 1)
                n_alive = [net.n_neurons for net in nets]
                n = max(net.size for net in nets)
                continue
            age[nets_ar, b, s] = 0
            age[nets_ar, s, b] = 0
            rate = h_rows * eps_n
            rate[:k_nets] = h_b * eps_b
            w_new = w_rows + rate[:, None] * diff
            flat_w[rows] = w_new
            flat_hs[rows] = 0.5 * ((w_new * w_new) @ ones)
            nb_b = b[nk]
            ages = age[nk, nb_b, nj] + 1
            age[nk, nb_b, nj] = ages
            age[nk, nj, nb_b] = ages
            m = len(rows)
            flat_h[rows] = h_rows + (kk[:m] * (1.0 - h_rows) - tt[:m])
            old = ages > max_age[nk]
            if old.any():
                for k in np.unique(nk[old]):
                    removed = nets[k]._remove_old_edges(int(b[k]), nj[nk == k], -1)
                    n_alive[k] -= removed
        for net, data in zip(nets, datas):  # a longer dataset's extra samples of this epoch
            if len(data) > paired:
                net._run(data[paired:], 1)

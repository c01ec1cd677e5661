"""GWR_a: the first paper's modified GWR with temporal and label associations (Algorithm 1).

On top of :class:`~hoi_assist_env.predictors.gwr.network.GWR`:

- a weighted squared distance that balances the body part and the object part of an
  action-object segment: by default each part's dimensions share a total weight of 1 (body
  dims weigh ``1 / n_body``, object dims ``1 / n_object``); ``part_weights`` sets them;
- a new neuron whenever the best unit's object (argmax of its object part; for a merged context,
  ``object_sets``, the set of its entries above 0.5) differs from the input's, whatever its
  activity (step 5's ``o_b != o_x``);
- temporal Hebbian connections ``d omega_ij = mu a_j(t) a_i(t-1)`` between the best units of
  consecutive samples (Eq. 3), with no link across sequences (:meth:`reset_sequence`);
- label connections ``d pi_il = gamma a_i(t)`` (Eq. 5), normalised after training by the inverse
  class frequency and the inverse neuron activation frequency (:meth:`normalise_labels`);
- recognition by Eq. 6 and prediction by following the strongest outgoing temporal link.

Choices where the paper is silent: a unit that stays best for consecutive samples strengthens
its self-link (the rule allows i = j), but chain following skips self-links -- it asks which
*other* unit comes next; a unit with no outgoing link ends the chain.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hoi_assist_env.predictors.gwr.network import GWR, GWRParams


class AssociativeGWR(GWR):
    """GWR_a over inputs whose last ``n_objects`` dims are an object one-hot.

    Args:
        dim: input dimension (body part first, then the object part).
        n_labels: number of action labels.
        n_objects: size of the trailing object one-hot (0: no object part).
        params: GWR parameters (Table I; maximum edge age 200 for GWR_a).
        mu, gamma: temporal and label learning rates (Table I: 0.3, 0.5).
        object_sets: the object part may hold several objects (a merged context): identity is
            the set of entries above 0.5, not the largest entry (:meth:`object_identity`).
    """

    def __init__(
        self,
        dim: int,
        n_labels: int,
        n_objects: int,
        params: GWRParams | None = None,
        mu: float = 0.3,
        gamma: float = 0.5,
        capacity: int = 64,
        part_weights: tuple[float, float] | None = None,
        max_neurons: int | None = None,
        object_sets: bool = False,
    ) -> None:
        if not 0 <= n_objects < dim:
            raise ValueError(f"n_objects must be in [0, {dim}), got {n_objects}")
        n_body = dim - n_objects
        body_w, object_w = (
            part_weights if part_weights is not None else (1.0 / n_body, 1.0 / max(n_objects, 1))
        )
        weights = np.full(dim, float(body_w))
        if n_objects:
            weights[n_body:] = float(object_w)
        super().__init__(dim, params or GWRParams(max_edge_age=200), weights, capacity, max_neurons)
        self.n_labels, self.n_objects, self.n_body = int(n_labels), int(n_objects), n_body
        self.object_sets = bool(object_sets)
        self.mu, self.gamma = float(mu), float(gamma)
        self.temporal = np.zeros((capacity, capacity))
        self.label_links = np.zeros((capacity, n_labels))
        self.activations = np.zeros(capacity)
        self.label_counts = np.zeros(n_labels)
        self.normalised = np.zeros((capacity, n_labels))
        self._previous: tuple[int, float] | None = None
        self._run_labels = self._run_starts = self._run_objects = None

    # -- per-neuron arrays -------------------------------------------------------------
    def _grow_extra(self, old: int, new: int) -> None:
        temporal = np.zeros((new, new))
        temporal[:old, :old] = self.temporal
        self.temporal = temporal
        self.label_links = np.concatenate([self.label_links, np.zeros((old, self.n_labels))])
        self.normalised = np.concatenate([self.normalised, np.zeros((old, self.n_labels))])
        self.activations = np.concatenate([self.activations, np.zeros(old)])

    def _reset_extra(self, r: int) -> None:
        if not hasattr(self, "temporal"):
            return
        self.temporal[r, :] = 0.0
        self.temporal[:, r] = 0.0
        self.label_links[r] = 0.0
        self.normalised[r] = 0.0
        self.activations[r] = 0.0
        if self._previous is not None and self._previous[0] == r:
            self._previous = None

    def object_identity(self, parts: np.ndarray) -> np.ndarray:
        """(N,) the object identity of each object part (N, n_objects) (-1: none). One-hot
        contexts: the index of the largest entry. Merged contexts (``object_sets``): the set of
        entries above 0.5 as a bit code, so that {can, mug} and {mug} differ."""
        parts = np.asarray(parts, dtype=np.float64).reshape(-1, self.n_objects)
        if self.object_sets:
            code = (parts > 0.5).astype(np.int64) @ (1 << np.arange(self.n_objects, dtype=np.int64))
            return np.where(code > 0, code, -1)
        return np.where(parts.max(axis=1) > 0, parts.argmax(axis=1), -1)

    # -- learning ----------------------------------------------------------------------
    _hooks = True

    def _force_insert(self, b: int, i: int) -> bool:
        if not self.n_objects:
            return False
        if self.object_sets:
            return int(self.object_identity(self.weights[b, self.n_body :])[0]) != self._run_objects[i]
        part = self.weights[b, self.n_body :]
        j = int(part.argmax())
        return (j if part[j] > 0 else -1) != self._run_objects[i]

    def _after_step(self, b: int, activity: float, i: int) -> None:
        if self._run_starts[i]:
            self._previous = None
        if self._previous is not None:
            j, a_prev = self._previous
            if self.alive[j]:
                self.temporal[j, b] += self.mu * activity * a_prev
        label = self._run_labels[i]
        if label >= 0:
            self.label_links[b, label] += self.gamma * activity
        self.activations[b] += 1.0
        self._previous = (b, activity)

    def reset_links(self) -> None:
        """Forget the temporal and label links and the counts (the neurons and edges stay)."""
        self.temporal[:] = 0.0
        self.label_links[:] = 0.0
        self.normalised[:] = 0.0
        self.activations[:] = 0.0
        self.label_counts[:] = 0.0
        self._previous = None

    def reset_sequence(self) -> None:
        """Start a new sequence: no temporal link from the last sample to the next one."""
        self._previous = None

    def _train(self, data: np.ndarray, labels: np.ndarray, starts: np.ndarray, epochs: int) -> int:
        """Algorithm 1 over ``data`` (N, dim) with per-sample labels (-1: none) and sequence starts."""
        data = np.asarray(data, dtype=np.float64)
        labels = np.asarray(labels, dtype=np.int64)
        if data.ndim != 2 or data.shape[1] != self.dim or labels.shape != (len(data),):
            raise ValueError(f"need data (N, {self.dim}) and labels (N,), got {data.shape}, {labels.shape}")
        if np.any((labels < -1) | (labels >= self.n_labels)):
            raise ValueError(f"labels must be in [0, {self.n_labels}) (or -1 for none)")
        if self.n_objects:
            objects = self.object_identity(data[:, self.n_body :])
        else:
            objects = np.full(len(data), -1)
        # Python lists: the hooks index them once per sample.
        self._run_labels, self._run_starts, self._run_objects = (
            labels.tolist(),
            np.asarray(starts, dtype=bool).tolist(),
            objects.tolist(),
        )
        counts = np.bincount(labels[labels >= 0], minlength=self.n_labels).astype(np.float64)
        self.label_counts += counts * epochs  # integer-valued: the same sums as one by one
        try:
            return self._run(data, epochs)
        finally:
            self._run_labels = self._run_starts = self._run_objects = None

    def step(self, x: np.ndarray) -> int:
        """One sample without a label, continuing the current sequence; returns the best unit."""
        return self._train(np.asarray(x, dtype=np.float64)[None, :], np.array([-1]), np.array([False]), 1)

    def train_step(self, x: np.ndarray, label: int) -> int:
        """One sample with its action label, continuing the current sequence; returns the best unit."""
        if not 0 <= label < self.n_labels:
            raise ValueError(f"label must be in [0, {self.n_labels}), got {label}")
        return self._train(np.asarray(x, dtype=np.float64)[None, :], np.array([label]), np.array([False]), 1)

    def fit_sequences(self, sequences: Sequence[tuple[np.ndarray, np.ndarray]], epochs: int = 1) -> None:
        """``epochs`` passes over ``sequences`` of (segments (T, dim), labels (T,)), in order.

        Equivalent to :meth:`reset_sequence` before each sequence and :meth:`train_step` on
        each sample, as one loop: no temporal link crosses from one sequence to the next.
        """
        sequences = [(np.asarray(x, dtype=np.float64), np.asarray(y)) for x, y in sequences if len(x)]
        if not sequences:
            return
        data = np.concatenate([x for x, _ in sequences])
        labels = np.concatenate([y for _, y in sequences]).astype(np.int64)
        if np.any(labels < 0):
            raise ValueError(f"labels must be in [0, {self.n_labels})")
        starts = np.zeros(len(data), dtype=bool)
        starts[np.cumsum([0] + [len(x) for x, _ in sequences[:-1]])] = True
        self._train(data, labels, starts, epochs)

    def normalise_labels(self) -> None:
        """pi_il / (frequency of class l) / (activation count of neuron i), after training."""
        n = self.size
        freq = np.where(self.label_counts > 0, self.label_counts, 1.0)
        act = np.where(self.activations[:n] > 0, self.activations[:n], 1.0)
        self.normalised[:n] = self.label_links[:n] / freq[None, :] / act[:, None]

    # -- recall ------------------------------------------------------------------------
    def label_of(self, unit: int) -> int:
        """Eq. 6: the unit's strongest normalised label link (-1 if it has none)."""
        row = self.normalised[unit]
        return int(np.argmax(row)) if row.max() > 0 else -1

    def recognise(self, x: np.ndarray) -> tuple[int, int, float]:
        """(label, best unit, activity) for one input."""
        b, activity = self.best(np.asarray(x, dtype=np.float64))
        return self.label_of(b), b, activity

    def next_unit(self, unit: int, prefer_label: int | None = None) -> int:
        """The strongest outgoing temporal link to another unit; -1 at the end of a chain.

        With ``prefer_label``, a bifurcation is resolved toward the strongest link whose target
        carries that label (Eq. 6), when there is one (label-guided generation).
        """
        row = self.temporal[unit, : self.size].copy()
        row[unit] = 0.0
        row[~self.alive[: self.size]] = 0.0
        if row.max() <= 0:
            return -1
        if prefer_label is not None:
            targets = np.flatnonzero(row > 0)
            matching = [t for t in targets if self.label_of(int(t)) == prefer_label]
            if matching:
                return int(max(matching, key=lambda t: row[t]))
        return int(np.argmax(row))

    def follow(self, unit: int, steps: int) -> list[int]:
        """Units visited by following the chain ``steps`` links from ``unit`` (stops at an end)."""
        path = [unit]
        for _ in range(steps):
            nxt = self.next_unit(path[-1])
            if nxt < 0 or nxt in path:
                break
            path.append(nxt)
        return path

    def state(self, prefix: str) -> dict[str, np.ndarray]:
        n = self.size
        return {
            **super().state(prefix),
            f"{prefix}temporal": self.temporal[:n, :n].copy(),
            f"{prefix}label_links": self.label_links[:n].copy(),
            f"{prefix}normalised": self.normalised[:n].copy(),
            f"{prefix}activations": self.activations[:n].copy(),
            f"{prefix}label_counts": self.label_counts.copy(),
        }

    def restore(self, arrays: dict[str, np.ndarray], prefix: str) -> None:
        super().restore(arrays, prefix)
        n, cap = self.size, self.capacity
        self.temporal = np.zeros((cap, cap))
        self.temporal[:n, :n] = arrays[f"{prefix}temporal"]
        for name in ("label_links", "normalised"):
            full = np.zeros((cap, self.n_labels))
            full[:n] = arrays[f"{prefix}{name}"]
            setattr(self, name, full)
        self.activations = np.zeros(cap)
        self.activations[:n] = arrays[f"{prefix}activations"]
        self.label_counts = np.asarray(arrays[f"{prefix}label_counts"], dtype=np.float64)

"""GWR and GWR_a against Algorithm 1: hand-computed small cases, growth, chains, labels."""

import numpy as np
import pytest

from hoi_assist_env.predictors.gwr import GWR, AssociativeGWR, GWRParams


def two_neurons(params=None):
    net = GWR(1, params)
    net.step(np.array([0.0]))
    net.step(np.array([1.0]))
    return net


def test_first_two_samples_become_connected_neurons():
    net = two_neurons()
    assert net.n_neurons == 2 and net.edge_age[0, 1] == 0 and net.habituation[:2].tolist() == [1.0, 1.0]


def test_habituation_and_no_insertion_for_a_matched_input():
    net = two_neurons()
    b = net.step(np.array([0.0]))  # exactly on neuron 0: activity 1 >= a_T
    assert b == 0 and net.n_neurons == 2
    assert net.weights[0, 0] == 0.0
    # dh = tau kappa (1 - h) - tau from h = 1
    assert net.habituation[0] == pytest.approx(1.0 - 0.3)
    assert net.habituation[1] == pytest.approx(1.0 - 0.1)
    assert net.edge_age[0, 1] == 1  # created at age 0, aged once


def test_insertion_when_activity_and_firing_counter_are_low():
    net = two_neurons()
    net.habituation[0] = 0.05  # below f_T = 0.1: a well-trained neuron
    net.step(np.array([0.4]))  # b = 0 (distance 0.4), s = 1; activity exp(-0.4) < 0.98
    assert net.n_neurons == 3
    r = 2
    assert net.weights[r, 0] == pytest.approx(0.5 * (0.4 + 0.0))
    assert net.edge_age[r, 0] == 0 and net.edge_age[r, 1] == 0 and net.edge_age[0, 1] == -1
    assert net.habituation[0] == pytest.approx(0.05 + 0.3 * 1.05 * 0.95 - 0.3)
    assert net.habituation[r] == pytest.approx(1.0 - 0.1)  # r is b's neighbour now


def test_weight_updates_follow_the_learning_rates():
    net = two_neurons()
    net.step(np.array([0.01]))  # activity exp(-0.01) >= a_T: adapt instead of insert
    assert net.weights[0, 0] == pytest.approx(0.1 * 1.0 * 0.01)
    assert net.weights[1, 0] == pytest.approx(1.0 + 0.01 * 1.0 * (0.01 - 1.0))


def test_old_edges_and_isolated_neurons_are_removed():
    net = GWR(1, GWRParams(max_edge_age=2))
    for x in (0.0, 1.0):
        net.step(np.array([x]))
    far = net._add_neuron(np.array([10.0]))
    net._connect(0, far)
    for _ in range(3):
        net.step(np.array([0.0]))  # edge 0-1 is refreshed every step; 0-2 ages 1, 2, 3
    assert not net.alive[far] and net.n_neurons == 2 and net.removed == 1
    assert net.edge_age[0, far] == -1


def test_grows_to_cover_clusters_then_stops():
    rng = np.random.default_rng(0)
    centres = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 3.0], [3.0, 3.0]])
    data = np.concatenate([c + rng.normal(0, 0.01, (100, 2)) for c in centres])
    rng.shuffle(data)
    net = GWR(2)
    errors, sizes = [], []
    for _ in range(6):
        net.fit(data, epochs=1)
        errors.append(net.quantization_error(data))
        sizes.append(net.n_neurons)
    assert errors[-1] < errors[0] and errors[-1] < 0.03
    assert sizes[-1] - sizes[-3] <= 2, sizes
    w = net.weights[: net.size][net.alive[: net.size]]
    for c in centres:
        assert np.min(np.linalg.norm(w - c, axis=1)) < 0.05


def test_capacity_doubles_and_state_round_trips():
    net = GWR(3, capacity=4)
    rng = np.random.default_rng(1)
    data = rng.uniform(0, 5, (400, 3))
    net.fit(data, epochs=2)
    assert net.capacity >= net.size > 4
    copy = GWR(3)
    copy.restore(net.state("g_"), "g_")
    x = rng.uniform(0, 5, 3)
    assert copy.best(x) == net.best(x)


def one_hot(i, n=2):
    v = np.zeros(n)
    v[i] = 1.0
    return v


def test_object_mismatch_always_inserts():
    net = AssociativeGWR(dim=3, n_labels=2, n_objects=2)
    net.train_step(np.array([0.0, *one_hot(0)]), 0)
    net.train_step(np.array([0.001, *one_hot(0)]), 0)
    assert net.n_neurons == 2 and net.habituation[0] > net.params.firing_threshold
    net.train_step(np.array([0.0, *one_hot(1)]), 0)  # same body part, other object
    assert net.n_neurons == 3


def chain_data(order, repeats=3):
    """Well-separated 1-D 'segments' A, B, C (at 0, 10, 20) held for a few frames each."""
    position = {"A": 0.0, "B": 10.0, "C": 20.0}
    label = {"A": 0, "B": 1, "C": 2}
    return [(np.array([position[s]]), label[s]) for s in order for _ in range(repeats)]


def train_sequences(net, sequences, epochs=10):
    for _ in range(epochs):
        for seq in sequences:
            net.reset_sequence()
            for x, label in seq:
                net.train_step(x, label)
    net.normalise_labels()


def test_temporal_links_learn_a_chain_and_prediction_follows_it():
    net = AssociativeGWR(dim=1, n_labels=3, n_objects=0)
    train_sequences(net, [chain_data("ABC")] * 4)
    a, _ = net.best(np.array([0.0]))
    b, _ = net.best(np.array([10.0]))
    c, _ = net.best(np.array([20.0]))
    assert net.label_of(a) == 0 and net.label_of(b) == 1 and net.label_of(c) == 2
    assert net.next_unit(a) == b and net.next_unit(b) == c and net.next_unit(c) == -1
    assert [net.label_of(u) for u in net.follow(a, 5)] == [0, 1, 2]
    assert net.temporal[c, a] == 0.0, "no link across sequences"


def test_bifurcation_follows_the_stronger_branch_and_label_guidance_takes_the_other():
    net = AssociativeGWR(dim=1, n_labels=3, n_objects=0)
    train_sequences(net, [chain_data("AB")] * 7 + [chain_data("AC")] * 3)
    a, _ = net.best(np.array([0.0]))
    b, _ = net.best(np.array([10.0]))
    c, _ = net.best(np.array([20.0]))
    assert net.next_unit(a) == b
    assert net.next_unit(a, prefer_label=2) == c


def test_label_normalisation_makes_a_rare_class_recognisable():
    net = AssociativeGWR(dim=1, n_labels=2, n_objects=0)
    shared = [(np.array([0.0]), 0)] * 60 + [(np.array([0.0]), 1)] * 15
    common = [(np.array([5.0]), 0)] * 240
    rare = [(np.array([10.0]), 1)] * 5
    for seq in (shared, common, rare):
        net.reset_sequence()
        for x, label in seq:
            net.train_step(x, label)
    unit, _ = net.best(np.array([0.0]))
    assert int(np.argmax(net.label_links[unit])) == 0  # raw counts favour the frequent class
    net.normalise_labels()
    assert net.label_of(unit) == 1  # 15 / 20 of class 1 beats 60 / 300 of class 0


def test_associative_state_round_trips():
    net = AssociativeGWR(dim=1, n_labels=3, n_objects=0)
    train_sequences(net, [chain_data("ABC")] * 2)
    copy = AssociativeGWR(dim=1, n_labels=3, n_objects=0)
    copy.restore(net.state("a_"), "a_")
    for x in (0.0, 10.0, 20.0):
        assert copy.recognise(np.array([x]))[:2] == net.recognise(np.array([x]))[:2]
        unit = net.best(np.array([x]))[0]
        assert copy.next_unit(unit) == net.next_unit(unit)


def test_a_capped_network_adapts_instead_of_growing():
    net = GWR(1, max_neurons=2)
    net.step(np.array([0.0]))
    net.step(np.array([1.0]))
    net.habituation[0] = 0.05
    net.step(np.array([0.4]))  # would insert without the cap
    assert net.n_neurons == 2 and net.weights[0, 0] == pytest.approx(0.1 * 0.05 * 0.4)


def test_batch_best_units_match_one_by_one():
    rng = np.random.default_rng(3)
    net = GWR(4)
    net.fit(rng.normal(size=(300, 4)), epochs=1)
    data = rng.normal(size=(50, 4))
    assert net.best_batch(data).tolist() == [net.best(x)[0] for x in data]


class PlainAlgorithm1:
    """Algorithm 1 written plainly in float64, one sample at a time (Python lists of edges).

    The reference the fused training loop must reproduce: same insertions, removals and edges,
    weights and links equal up to float32 rounding.
    """

    def __init__(self, dim, params, fw, max_neurons=None, n_objects=0, mu=0.3, gamma=0.5):
        self.p, self.fw, self.cap, self.n_objects = params, fw, max_neurons, n_objects
        self.mu, self.gamma = mu, gamma
        self.w, self.h, self.alive = [], [], []
        self.edges = {}  # (i, j), i < j -> age
        self.temporal, self.labels = {}, {}
        self.previous = None

    def _neighbours(self, b):
        return [j if i == b else i for (i, j) in self.edges if b in (i, j)]

    def _object(self, v):
        if not self.n_objects:
            return -1
        part = v[len(v) - self.n_objects :]
        return int(np.argmax(part)) if part.max() > 0 else -1

    def _add(self, w):
        holes = [i for i, a in enumerate(self.alive) if not a]
        r = holes[0] if holes else len(self.w)
        if holes:
            self.w[r], self.h[r], self.alive[r] = w.copy(), 1.0, True
        else:
            self.w.append(w.copy())
            self.h.append(1.0)
            self.alive.append(True)
        for key in [k for k in self.temporal if r in k]:
            del self.temporal[key]
        for key in [k for k in self.labels if k[0] == r]:
            del self.labels[key]
        if self.previous is not None and self.previous[0] == r:
            self.previous = None
        return r

    def step(self, x, label=-1, start=False):
        p = self.p
        if start:
            self.previous = None
        if len(self.w) < 2 and sum(self.alive) < 2:
            self._add(x)
            if len(self.w) == 2:
                self.edges[(0, 1)] = 0
            return
        d = [np.sqrt(((x - w) ** 2) @ self.fw) if a else np.inf for w, a in zip(self.w, self.alive)]
        b, s = (int(i) for i in np.argsort(d, kind="stable")[:2])
        self.edges[(min(b, s), max(b, s))] = 0
        activity = np.exp(-d[b])
        wants = (activity < p.activation_threshold and self.h[b] < p.firing_threshold) or (
            self.n_objects > 0 and self._object(self.w[b]) != self._object(x)
        )
        inserted = -1
        if wants and (self.cap is None or sum(self.alive) < self.cap):
            inserted = self._add(0.5 * (x + self.w[b]))
            self.edges[(min(inserted, b), max(inserted, b))] = 0
            self.edges[(min(inserted, s), max(inserted, s))] = 0
            del self.edges[(min(b, s), max(b, s))]
            nb = self._neighbours(b)
        else:
            nb = self._neighbours(b)
            self.w[b] = self.w[b] + p.eps_b * self.h[b] * (x - self.w[b])
            for i in nb:
                self.w[i] = self.w[i] + p.eps_n * self.h[i] * (x - self.w[i])
                key = (min(b, i), max(b, i))
                self.edges[key] += 1
        if self.previous is not None:
            i, a_prev = self.previous
            self.temporal[(i, b)] = self.temporal.get((i, b), 0.0) + self.mu * activity * a_prev
        if label >= 0:
            self.labels[(b, label)] = self.labels.get((b, label), 0.0) + self.gamma * activity
        self.previous = (b, activity)
        self.h[b] += p.tau_b * p.kappa * (1 - self.h[b]) - p.tau_b
        for i in nb:
            self.h[i] += p.tau_n * p.kappa * (1 - self.h[i]) - p.tau_n
        for i in nb:
            key = (min(b, i), max(b, i))
            if self.edges[key] > p.max_edge_age:
                del self.edges[key]
                for j in (i, b):
                    if j != inserted and self.alive[j] and not self._neighbours(j):
                        self.alive[j] = False
                        for k in [k for k in self.edges if j in k]:
                            del self.edges[k]


def assert_same_network(ref, net):
    n = len(ref.w)
    assert net.size == n and net.alive[:n].tolist() == ref.alive
    live = np.flatnonzero(ref.alive)
    np.testing.assert_allclose(net.weights[live], np.array(ref.w)[live], atol=2e-5)
    np.testing.assert_allclose(net.habituation[live], np.array(ref.h)[live], atol=1e-6)
    ages = np.full((n, n), -1)
    for (i, j), a in ref.edges.items():
        ages[i, j] = ages[j, i] = a
    np.testing.assert_array_equal(net.edge_age[:n, :n], ages)


@pytest.mark.parametrize("max_edge_age", [2, 30])
def test_training_loop_matches_plain_algorithm_1(max_edge_age):
    rng = np.random.default_rng(7)
    data = rng.normal(size=(300, 3))
    fw = np.array([1.0, 0.5, 2.0])
    params = GWRParams(activation_threshold=0.6, max_edge_age=max_edge_age)
    ref = PlainAlgorithm1(3, params, fw)
    for _ in range(3):
        for x in data:
            ref.step(x)
    net = GWR(3, params, fw)
    net.fit(data, epochs=3)
    assert net.inserted > 100 and (max_edge_age > 2 or net.removed > 20)  # both paths exercised
    assert_same_network(ref, net)


def test_associative_loop_matches_plain_algorithm_1():
    rng = np.random.default_rng(8)
    n_obj, n_labels = 3, 4
    body = rng.normal(0, 0.3, (300, 4))
    objects = rng.integers(0, n_obj, 300)
    data = np.concatenate([body, np.eye(n_obj)[objects]], axis=1)
    labels = rng.integers(0, n_labels, 300)
    sequences = [(data[i : i + 60], labels[i : i + 60]) for i in range(0, 300, 60)]
    params = GWRParams(activation_threshold=0.7, max_edge_age=20)
    net = AssociativeGWR(7, n_labels, n_obj, params, max_neurons=80)
    ref = PlainAlgorithm1(7, params, net.feature_weights, max_neurons=80, n_objects=n_obj)
    for _ in range(2):
        for x, y in sequences:
            for t, (xi, yi) in enumerate(zip(x, y)):
                ref.step(xi, int(yi), start=t == 0)
    net.fit_sequences(sequences, epochs=2)
    assert net.inserted > 20 and net.removed >= 1
    assert_same_network(ref, net)
    n = net.size
    temporal = np.zeros((n, n))
    for (i, j), v in ref.temporal.items():
        temporal[i, j] = v
    label_links = np.zeros((n, n_labels))
    for (i, lab), v in ref.labels.items():
        label_links[i, lab] = v
    np.testing.assert_allclose(net.temporal[:n, :n], temporal, atol=1e-5)
    np.testing.assert_allclose(net.label_links[:n], label_links, atol=1e-5)
    assert net.label_counts.tolist() == (2 * np.bincount(labels, minlength=n_labels)).tolist()

"""Targets: tuples split into action and object, the one-segment label shift, node features."""

import numpy as np
import pytest

from hoi_assist_env.predictors.gcn.features import N_NODES, FeatureScaler, node_features, node_positions
from hoi_assist_env.predictors.gcn.targets import (
    NO_OBJECT,
    Targets,
    next_segment_targets,
    split_labels,
)
from hoi_assist_env.vocabulary import ACTIONS, OBJECTS, label_id

IDLE = label_id("idle", None)
PICK = label_id("pick_up", "can")
POUR = label_id("pour_into_mug", "can")
DRINK = label_id("drink", "mug")


def test_label_shift_on_a_hand_built_sequence():
    labels = np.array([IDLE, IDLE, IDLE, PICK, PICK, POUR, POUR, POUR, POUR, DRINK, DRINK])
    nxt, horizon = next_segment_targets(labels, fps=10.0)
    np.testing.assert_array_equal(nxt, [PICK, PICK, PICK, POUR, POUR, DRINK, DRINK, DRINK, DRINK, -1, -1])
    np.testing.assert_allclose(horizon[:9], [0.3, 0.2, 0.1, 0.2, 0.1, 0.4, 0.3, 0.2, 0.1])
    assert np.all(np.isnan(horizon[9:])), "the last segment has no target"
    t = Targets.from_labels(labels, fps=10.0)
    assert t.next_action[0] == ACTIONS.index("pick_up") and t.next_object[0] == OBJECTS.index("can")
    assert t.next_action[5] == ACTIONS.index("drink") and t.next_object[5] == OBJECTS.index("mug")
    assert np.all(t.next_action[9:] == -1) and np.all(t.next_object[9:] == -1)
    assert t.current_action[0] == ACTIONS.index("idle") and t.current_object[0] == NO_OBJECT


def test_ignored_frames_are_neither_targets_nor_given_one():
    labels = np.array([IDLE, IDLE, -1, -1, PICK, PICK, DRINK])
    nxt, _ = next_segment_targets(labels)
    np.testing.assert_array_equal(nxt, [-1, -1, -1, -1, DRINK, DRINK, -1])
    action, obj = split_labels(labels)
    assert action[2] == obj[2] == -1


def test_node_features_are_normalised_positions_and_backward_velocities():
    skeleton = np.zeros((3, 11, 2))
    skeleton[:, 8] = [[320, 240], [330, 236], [350, 236]]  # right hand
    boxes = np.full((3, 9, 4), np.nan)
    boxes[:, 1] = [100, 200, 140, 260]  # the can, seen in frames 0 and 2 only
    visible = np.zeros((3, 9), bool)
    visible[[0, 2], 1] = True
    raw = node_features(node_positions(skeleton, boxes, visible, (640, 480)))
    assert raw.shape == (3, N_NODES, 5)
    np.testing.assert_allclose(raw[1, 8], [330 / 640, 236 / 480, 10 / 640, -4 / 480, 1.0])
    np.testing.assert_allclose(raw[0, 8, 2:4], 0.0)  # first frame: no velocity
    can_min, can_max = 11 + 2, 11 + 3
    np.testing.assert_allclose(raw[0, can_min], [100 / 640, 200 / 480, 0, 0, 1])
    np.testing.assert_allclose(raw[0, can_max, :2], [140 / 640, 260 / 480])
    assert np.all(raw[1, can_min] == 0) and np.all(raw[1, can_max] == 0), "a missed detection is all zero"
    np.testing.assert_allclose(raw[2, can_min, 2:], [0, 0, 1])  # reappears without a velocity
    positions = node_positions(skeleton, boxes, visible, (640, 480))
    online = node_features(positions[1:2], previous=positions[0])  # one frame at a time
    np.testing.assert_array_equal(online[0], raw[1])


def test_scaler_standardises_present_nodes_only():
    rng = np.random.default_rng(0)
    raw = np.concatenate([rng.normal(0.5, 0.1, (50, N_NODES, 4)), np.ones((50, N_NODES, 1))], axis=-1)
    raw[:, 20] = 0.0  # never seen
    scaler = FeatureScaler()
    scaler.fit([raw])
    z = scaler(raw)
    assert z.dtype == np.float32
    np.testing.assert_allclose(z[:, 0, :2].mean(axis=0), 0.0, atol=1e-5)
    np.testing.assert_allclose(z[:, 0, :4].std(axis=0), 1.0, atol=1e-4)
    assert np.all(z[:, 20] == 0)
    with pytest.raises(ValueError, match="no node is ever seen"):
        FeatureScaler().fit([np.zeros((3, N_NODES, 5))])


def test_need_targets_mark_needs_within_each_horizon_and_censor_the_end():
    from hoi_assist_env.predictors import NEED_HORIZONS_S
    from hoi_assist_env.predictors.gcn.targets import need_targets_of
    from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS

    fps = 30.0
    labels = np.array(
        [label_id("idle", None)] * 300 + [label_id("pick_up", "mug")] * 30 + [label_id("idle", None)] * 300
    )
    y = need_targets_of(labels, fps)
    mug, can = FETCHABLE_OBJECTS.index("mug"), FETCHABLE_OBJECTS.index("can")
    five = NEED_HORIZONS_S.index(5.0)
    assert y.shape == (labels.size, len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S)) and y.dtype == np.float32
    assert (
        y[0, mug, five] == 0.0 and y[150, mug, five] == 1.0 and y[300, mug, five] == 1.0
    )  # 10 s / 0 s before
    assert y[301, mug, five] == 0.0  # inside the need: the next one is not in the episode
    assert np.isnan(y[-1, mug, five]) and np.isnan(y[-1, can, five])  # under 5 s left, no need seen
    assert y[0, mug, NEED_HORIZONS_S.index(10.0)] == 1.0 and y[0, mug, -1] == 1.0
    assert np.isnan(y[0, can, -1])  # a 21 s episode without the can says nothing about 120 s

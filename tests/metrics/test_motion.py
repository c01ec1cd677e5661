"""Motion-generation scores: DTW against a brute-force table, joint errors, labels reached."""

import numpy as np
import pytest

from hoi_assist_env.metrics.motion import dtw_distance, joint_errors, labels_reached, segment_labels


def brute_dtw(a: np.ndarray, b: np.ndarray) -> float:
    cost = np.linalg.norm(a[:, None] - b[None], axis=3).mean(axis=2)
    n, m = cost.shape
    total, steps = np.full((n + 1, m + 1), np.inf), np.zeros((n + 1, m + 1))
    total[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            options = [
                (total[i - 1, j - 1], steps[i - 1, j - 1]),
                (total[i - 1, j], steps[i - 1, j]),
                (total[i, j - 1], steps[i, j - 1]),
            ]
            best = min(range(3), key=lambda k: options[k][0])
            total[i, j] = options[best][0] + cost[i - 1, j - 1]
            steps[i, j] = options[best][1] + 1
    return total[n, m] / steps[n, m]


def test_dtw_matches_a_brute_force_table():
    rng = np.random.default_rng(0)
    for n, m in [(1, 1), (1, 5), (7, 9), (12, 4)]:
        a, b = rng.normal(size=(n, 11, 3)), rng.normal(size=(m, 11, 3))
        assert dtw_distance(a, b) == pytest.approx(brute_dtw(a, b), rel=1e-12)


def test_dtw_forgives_pace_and_not_place():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(20, 11, 3))
    assert dtw_distance(a, a) == 0.0
    assert dtw_distance(a, np.repeat(a, 3, axis=0)) == 0.0, "the same motion, slower"
    assert dtw_distance(a, a + [0.1, 0.0, 0.0]) == pytest.approx(0.1)
    assert np.mean(joint_errors(a, np.repeat(a, 3, axis=0))) > 0, "frame by frame, pace counts"


def test_joint_errors_cover_the_frames_both_have_and_keep_missing_joints_missing():
    a, b = np.zeros((5, 11, 3)), np.ones((3, 11, 3))
    b[1, 4] = np.nan
    errors = joint_errors(a, b)
    assert errors.shape == (3, 11)
    assert np.isnan(errors[1, 4]) and errors[0, 0] == pytest.approx(np.sqrt(3))
    with pytest.raises(ValueError, match="poses must be"):
        joint_errors(np.zeros((5, 11, 3)), np.zeros((5, 10, 3)))
    with pytest.raises(ValueError, match="non-empty"):
        dtw_distance(np.zeros((0, 11, 3)), np.zeros((5, 11, 3)))


def test_labels_reached_in_order():
    assert segment_labels(np.array([-1, 1, 1, 2, 2, -1, 3])) == [1, 2, 3]
    assert labels_reached([1, 4, 2, 3], [1, 2, 3]) == 1.0
    assert labels_reached([3, 1], [1, 3]) == 0.5, "out of order counts once"
    assert labels_reached([5], [1, 2]) == 0.0
    assert np.isnan(labels_reached([1], []))

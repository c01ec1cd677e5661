"""Long-term anticipation: windows, per-class counts and the mean over classes."""

import numpy as np
import pytest

from hoi_assist_env.metrics.long_term import class_counts, mean_over_classes, windows


def test_windows_follow_the_observed_share_and_stop_at_the_end():
    assert windows(100, 0.2, 0.1) == (20, 30)
    assert windows(100, 0.3, 0.5) == (30, 80)
    assert windows(10, 0.3, 0.9) == (3, 10)
    with pytest.raises(ValueError, match="observed"):
        windows(100, 1.0, 0.1)


def test_the_mean_is_over_classes_not_frames():
    true = np.array([0, 0, 0, 0, 0, 0, 0, 0, 1, 1])
    pred = np.array([0, 0, 0, 0, 0, 0, 0, 0, 0, 1])
    counts = class_counts(true, pred, 3)
    assert counts.tolist() == [[8, 1, 0], [8, 2, 0]]
    assert mean_over_classes(counts) == pytest.approx(100 * (1.0 + 0.5) / 2)  # frame accuracy: 90%
    assert class_counts(np.array([-1, 2]), np.array([2, 2]), 3).tolist() == [[0, 0, 1], [0, 0, 1]]
    assert np.isnan(mean_over_classes(np.zeros((2, 3))))
    with pytest.raises(ValueError, match="differ in length"):
        class_counts(true, pred[:3], 3)

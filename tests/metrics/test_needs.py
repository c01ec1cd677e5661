import math

import numpy as np
import pytest

from hoi_assist_env.metrics import first_need_times, need_targets
from hoi_assist_env.metrics.assistance import paired_difference
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS, IGNORE, label_id

L = label_id
MUG, CAN = FETCHABLE_OBJECTS.index("mug"), FETCHABLE_OBJECTS.index("can")


def test_need_targets_count_to_the_next_segment_that_needs_the_object():
    # idle 0-2, pick_up can 3-4, pour_into_mug can 5-6 (needs the mug), drink mug 7, pick_up mug 8
    labels = np.array(
        [0, 0, 0]
        + [L("pick_up", "can")] * 2
        + [L("pour_into_mug", "can")] * 2
        + [L("drink", "mug")]
        + [L("pick_up", "mug")]
    )
    tau = need_targets(labels, fps=1.0)
    assert tau.shape == (labels.size, len(FETCHABLE_OBJECTS))
    assert tau[:, CAN].tolist() == [3, 2, 1, 0, math.inf, math.inf, math.inf, math.inf, math.inf]
    # the pour needs the mug from frame 5; after it started, the next need is pick_up at 8
    assert tau[:, MUG].tolist() == [5, 4, 3, 2, 1, 0, 2, 1, 0]
    assert np.isinf(tau[:, FETCHABLE_OBJECTS.index("bottle")]).all()
    assert first_need_times(labels, fps=2.0)[CAN] == 1.5


def test_need_targets_skip_ignored_frames_and_refuse_bad_labels():
    labels = np.array([IGNORE, IGNORE, L("approach", "test_tube"), L("lift", "test_tube")])
    assert need_targets(labels, 30.0)[0, FETCHABLE_OBJECTS.index("test_tube")] == pytest.approx(2 / 30)
    with pytest.raises(ValueError, match="outside"):
        need_targets(np.array([0, 99]))
    with pytest.raises(ValueError, match="one-dimensional"):
        need_targets(np.zeros((2, 2), dtype=int))
    assert np.isinf(first_need_times(np.zeros(0, dtype=int))).all()


def test_paired_difference_is_the_mean_of_the_differences_with_a_seeded_interval():
    a = np.array([10.0, 12.0, 30.0, 8.0, 20.0])
    b = a + np.array([4.0, 5.0, 6.0, 4.5, 5.5])
    p = paired_difference(a, b)
    assert p["n"] == 5 and p["mean"] == pytest.approx(-5.0)
    lo, hi = p["ci95"]
    assert -6.0 <= lo < -5.0 < hi <= -4.0 and p["separates"]
    assert p == paired_difference(a, b)  # seeded
    same = paired_difference(a, a + np.array([1.0, -1.0, 2.0, -2.0, 0.0]))
    assert not same["separates"]
    with pytest.raises(ValueError, match="equally long"):
        paired_difference([1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="finite"):
        paired_difference([np.nan], [1.0])
    assert paired_difference([], [])["n"] == 0

"""The need forecast (``Prediction.need_probs``) and the blind ``prior`` predictor."""

import math

import numpy as np
import pytest

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.metrics import segments_of
from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.predictors import NEED_HORIZONS_S, Prediction, check_need_probs, make_predictor
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS, OBJECTS, label_id

K, H = len(FETCHABLE_OBJECTS), len(NEED_HORIZONS_S)


def _forecast(row: dict[str, list[float]]) -> np.ndarray:
    out = np.zeros((K, H), dtype=np.float32)
    for obj, values in row.items():
        out[FETCHABLE_OBJECTS.index(obj)] = values
    return out


def test_need_within_interpolates_and_time_to_need_is_the_median():
    pred = Prediction(-1, -1, 0.0, need_probs=_forecast({"mug": [0.1, 0.2, 0.4, 0.6, 0.9, 1.0]}))
    assert pred.need_within("mug", 0.0) == 0.0
    assert pred.need_within("mug", 2.5) == pytest.approx(0.05)
    assert pred.need_within("mug", 25.0) == pytest.approx(0.5)
    assert pred.need_within("mug", 500.0) == pytest.approx(1.0)
    assert pred.time_to_need("mug") == pytest.approx(25.0)
    assert pred.time_to_need("can") == math.inf
    with pytest.raises(ValueError, match="unknown fetchable object"):
        pred.need_within("laptop", 5.0)
    with pytest.raises(ValueError, match="no need forecast"):
        Prediction(1, 2, 0.5).need_within("mug", 5.0)


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        (np.zeros((K, H + 1)), "shape"),
        (np.full((K, H), np.nan), "NaN"),
        (np.full((K, H), 1.5), "within"),
        (_forecast({"cup": [0.9, 0.5, 0.5, 0.5, 0.5, 0.5]}), "decrease"),
    ],
)
def test_malformed_forecasts_are_refused_naming_who(bad, message):
    with pytest.raises(ValueError, match=f"predictor 'x'.*{message}"):
        check_need_probs(bad, "predictor 'x'")


def _episode(labels: list[int], index: int) -> Episode:
    n, o = len(labels), len(OBJECTS)
    return Episode(
        subject_id=1,
        index=index,
        seed=0,
        activity_set="daily",
        time=np.arange(n, dtype=np.float32) / 30.0,
        skeleton_3d=np.zeros((n, 11, 3), np.float32),
        skeleton_2d=np.zeros((n, 11, 2), np.float32),
        object_boxes=np.zeros((n, o, 4), np.float32),
        object_positions=np.zeros((n, o, 3), np.float32),
        object_visible=np.zeros((n, o), bool),
        held=np.full((n, 2), -1, np.int8),
        labels=np.asarray(labels, np.int16),
        script=np.zeros(1, np.int16),
        object_appearance=np.zeros((o, 17), np.float32),
    )


def _frame(t: float) -> Frame:
    o = len(OBJECTS)
    return Frame(
        time=t,
        skeleton_3d=np.zeros((11, 3)),
        skeleton_2d=np.zeros((11, 2)),
        object_boxes=np.full((o, 4), np.nan),
        object_positions=np.full((o, 3), np.nan),
        object_visible=np.zeros(o, bool),
        held=np.full(2, -1),
    )


def test_prior_learns_how_often_and_how_soon_and_sees_nothing_else(tmp_path):
    mug = label_id("pick_up", "mug")
    # the mug first needed 10 s in (episode 0), 40 s in (episode 1), never (episode 2)
    eps = [_episode([0] * 300 + [mug] * 30, 0), _episode([0] * 1200 + [mug] * 30, 1), _episode([0] * 600, 2)]
    prior = make_predictor("prior")
    prior.fit(eps)
    m = FETCHABLE_OBJECTS.index("mug")
    at0 = prior.observe(_frame(0.0)).need_probs
    assert at0.dtype == np.float32 and at0.shape == (K, H)
    # within 5, 10, 20, 30, 60, 120 s of t = 0: 0, 1/3 (10 s), 1/3, 1/3, 2/3, 2/3
    assert at0[m].tolist() == pytest.approx([0, 1 / 3, 1 / 3, 1 / 3, 2 / 3, 2 / 3])
    # at 15 s the 10 s need is past: of the two left, one comes 25 s later
    assert prior.observe(_frame(15.0)).need_probs[m].tolist() == pytest.approx([0, 0, 0, 0.5, 0.5, 0.5])
    assert np.all(np.diff(prior.observe(_frame(3.0)).need_probs, axis=1) >= 0)
    pred = prior.observe(_frame(0.0))
    assert pred.next == -1 and pred.current == -1  # no recognition, no next segment
    prior.save(tmp_path / "p")
    again = make_predictor("prior")
    again.load(tmp_path / "p")
    assert np.array_equal(again.observe(_frame(7.0)).need_probs, prior.observe(_frame(7.0)).need_probs)
    with pytest.raises(ValueError, match="at least one training episode"):
        make_predictor("prior").fit([])


def test_rollouts_continue_what_was_observed():
    from hoi_assist_env.predictors import OraclePredictor

    idle, pick, drink = label_id("idle", None), label_id("pick_up", "mug"), label_id("drink", "mug")
    labels = np.array([idle] * 30 + [pick] * 30 + [drink] * 60)
    oracle = OraclePredictor()
    oracle.set_episode(labels)
    for t in range(45):
        oracle.observe(_frame(t / 30.0))
    assert oracle.rollout(1.0).tolist() == labels[45:75].tolist()
    assert oracle.rollout(10.0)[-1] == drink and oracle.rollout(10.0).size == 300  # held past the end
    assert make_predictor("markov").rollout(2.0).tolist() == [-1] * 60  # nothing observed yet
    with pytest.raises(NotImplementedError, match="'reactive' cannot roll out"):
        make_predictor("reactive").rollout(1.0)
    with pytest.raises(ValueError, match="non-negative"):
        oracle.rollout(-1.0)


def test_markov_rolls_out_the_remaining_duration_then_the_successors(small_dataset):
    markov = make_predictor("markov", iterations=30)
    markov.fit(small_dataset.episodes)
    markov.reset()
    for frame in list(small_dataset.episodes[0].frames())[:200]:
        markov.observe(frame)
    rolled = markov.rollout(60.0)
    assert rolled.shape == (1800,) and rolled[0] == markov._current
    labels = [int(v) for v, _, _ in segments_of(rolled)]
    for a, b in zip(labels[:-1], labels[1:]):
        assert b == int(np.argmax(markov.transitions[a])), "each segment is its predecessor's best successor"

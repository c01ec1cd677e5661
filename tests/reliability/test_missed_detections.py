"""Non-finite perception values are missed detections: one bad frame never poisons a predictor."""

from dataclasses import replace

import numpy as np
import pytest

from hoi_assist_env.perception.frame import Frame
from hoi_assist_env.perception.missed import MissedDetections
from hoi_assist_env.predictors import check_need_probs, make_predictor
from hoi_assist_env.vocabulary import OBJECTS

O = len(OBJECTS)


def _frame(t: float, **fields) -> Frame:
    base = dict(
        time=t,
        skeleton_3d=np.arange(33, dtype=float).reshape(11, 3) * 0.01,
        skeleton_2d=np.arange(22, dtype=float).reshape(11, 2),
        object_boxes=np.full((O, 4), np.nan),
        object_positions=np.full((O, 3), np.nan),
        object_visible=np.zeros(O, bool),
        held=np.full(2, -1),
    )
    return Frame(**{**base, **fields})


def test_a_human_box_with_a_bad_value_is_not_seen():
    clean = MissedDetections()
    good = _frame(0.0, human_box=np.array([10.0, 20.0, 30.0, 40.0]))
    assert clean(good) is good
    unseen = _frame(0.1, human_box=np.full(4, np.nan))
    assert clean(unseen) is unseen  # all NaN already means "not seen"
    out = clean(_frame(0.2, human_box=np.array([10.0, np.inf, 30.0, 40.0])))
    assert np.isnan(out.human_box).all()


def test_a_missed_joint_keeps_its_last_position_and_a_bad_object_is_not_seen():
    clean = MissedDetections()
    first = _frame(0.0)
    assert clean(first) is first  # nothing to clean: the frame itself
    skeleton = first.skeleton_3d.copy()
    skeleton[4] = np.nan
    out = clean(_frame(0.1, skeleton_3d=skeleton))
    np.testing.assert_array_equal(out.skeleton_3d[4], first.skeleton_3d[4])
    np.testing.assert_array_equal(out.skeleton_3d[5], first.skeleton_3d[5])
    boxes, positions, visible = np.full((O, 4), np.nan), np.full((O, 3), np.nan), np.zeros(O, bool)
    boxes[0], positions[0], visible[0] = [1, 2, 3, np.inf], [0.1, 0.2, 0.3], True
    boxes[1], positions[1], visible[1] = [1, 2, 3, 4], [0.1, 0.2, 0.3], True
    out = clean(
        _frame(
            0.2,
            object_boxes=boxes,
            object_positions=positions,
            object_visible=visible,
            held=np.array([0, 99]),
        )
    )
    assert out.object_visible[:2].tolist() == [False, True] and np.isnan(out.object_boxes[0]).all()
    assert out.held.tolist() == [0, -1]
    fresh = MissedDetections()
    assert np.all(fresh(_frame(0.0, skeleton_2d=np.full((11, 2), np.inf))).skeleton_2d == 0.0)  # none before
    with pytest.raises(ValueError, match="time must be a finite"):
        fresh(_frame(float("nan")))


@pytest.fixture(scope="module")
def predictors(small_dataset):
    train = [e for e in small_dataset.episodes if e.subject_id != 1]
    options = {
        "reactive": {"iterations": 30},
        "markov": {"iterations": 30},
        "random": {},
        "prior": {},
        "gwr": {"epochs": 1, "stride": 2},
        "gcn": {
            "epochs": 1,
            "hidden": 16,
            "frame_dim": 16,
            "head_dim": 16,
            "progress": False,
            "device": "cpu",
        },
    }
    out = {}
    for name, config in options.items():
        p = make_predictor(name, **config)
        p.fit(train)
        out[name] = p
    return out


def _corrupt(frames: list[Frame]) -> list[Frame]:
    frames = list(frames)
    frames[60] = replace(
        frames[60], skeleton_3d=np.full((11, 3), np.nan), skeleton_2d=np.full((11, 2), np.nan)
    )
    s3 = frames[61].skeleton_3d.copy()
    s3[2] = np.inf
    frames[61] = replace(frames[61], skeleton_3d=s3)
    boxes = frames[90].object_boxes.copy()
    boxes[:] = np.nan
    frames[90] = replace(frames[90], object_boxes=boxes, object_visible=np.ones(O, bool))
    frames[91] = replace(frames[91], held=np.array([99, -7]))
    return frames


@pytest.mark.parametrize("name", ["reactive", "markov", "random", "prior", "gwr", "gcn"])
def test_one_bad_frame_never_poisons_a_predictor(predictors, small_dataset, name):
    predictor = predictors[name]
    episode = next(e for e in small_dataset.episodes if e.subject_id == 1)
    frames = list(episode.frames())
    outputs = {}
    for kind, stream in (("clean", frames), ("corrupt", _corrupt(frames))):
        predictor.reset()
        if name == "random":
            predictor.__init__(**predictor.config())  # the same draws for both streams
            predictor.fit([e for e in small_dataset.episodes if e.subject_id != 1])
        outputs[kind] = [predictor.observe(f) for f in stream]
    for p in outputs["corrupt"]:
        assert np.isfinite(p.confidence) and not np.isnan(p.horizon_s)
        if p.need_probs is not None:
            check_need_probs(p.need_probs, name)
    later = slice(200, None)
    agree = np.mean(
        [a.current == b.current for a, b in zip(outputs["clean"][later], outputs["corrupt"][later])]
    )
    assert agree >= 0.9, f"{name}: {agree:.2f} of the later frames agree with the clean run"

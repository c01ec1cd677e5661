"""The gcn predictor end to end on small data: learning, causality, checkpoints, determinism."""

import json

import numpy as np
import pytest
import torch

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.evaluation.prediction import markdown_row, run_episode
from hoi_assist_env.metrics import f1_at_k, next_segment_labels, segments_of
from hoi_assist_env.predictors import CheckpointError, GCNPredictor, available_predictors, make_predictor
from hoi_assist_env.vocabulary import LABELS, label_id

TINY = dict(
    embed_dim=8,
    adjacency_dim=4,
    gcn_dim=8,
    frame_dim=32,
    hidden=32,
    head_dim=32,
    dropout=0.0,
    augment_scale=0.0,
    augment_shift=0.0,
    device="cpu",
    progress=False,
)


def _tiny(**overrides) -> GCNPredictor:
    return make_predictor("gcn", **{**TINY, **overrides})


@pytest.fixture(scope="module")
def trained(small_dataset):
    predictor = _tiny(epochs=3, validation_subjects=1)
    predictor.fit([e for e in small_dataset.episodes if e.subject_id != 1])
    return predictor


@pytest.fixture(scope="module")
def test_episode(small_dataset):
    return next(e for e in small_dataset.episodes if e.subject_id == 1)


def test_registered_and_options_checked():
    assert "gcn" in available_predictors()
    with pytest.raises(ValueError, match="temporal"):
        make_predictor("gcn", temporal="sideways")
    with pytest.raises(ValueError, match="hidden"):
        make_predictor("gcn", hidden=0)
    with pytest.raises(ValueError, match="smoothing"):
        make_predictor("gcn", smoothing=0.0)
    with pytest.raises(ValueError, match="device"):
        make_predictor("gcn", device="tpu")
    with pytest.raises(RuntimeError, match="not trained"):
        make_predictor("gcn").predict_sequence([])


def test_early_stopping_holds_out_a_training_subject(trained, small_dataset):
    held = trained.history["validation"]
    assert len(held) == 1 and held[0] in (2, 3), "validation comes from the training subjects only"
    assert len(trained.history["train_loss"]) == len(trained.history["validation_loss"]) <= 3
    assert 0 <= trained.history["best_epoch"] < 3
    assert np.all(np.isfinite(trained.history["validation_loss"]))


def test_online_predictions_are_valid_tuples(trained, test_episode):
    run = run_episode(trained, test_episode)
    seen = np.flatnonzero(trained.label_mask)
    assert np.all(np.isin(run.current, seen))
    has_next = run.next >= 0
    assert np.all(np.isin(run.next[has_next], seen))
    assert np.all(run.next[has_next] != run.current[has_next]), "the next segment is never the current one"
    assert np.all((run.confidence >= 0) & (run.confidence <= 1))
    assert np.all((run.at_horizon >= 0) & (run.at_horizon < len(LABELS)))


def test_online_observe_equals_the_causal_whole_sequence_pass(trained, test_episode):
    online = run_episode(trained, test_episode)
    offline = trained.predict_sequence(list(test_episode.frames()))
    np.testing.assert_array_equal(online.current, [p.current for p in offline])
    np.testing.assert_array_equal(online.next, [p.next for p in offline])
    np.testing.assert_allclose(online.confidence, [p.confidence for p in offline], atol=1e-5)


def test_online_prediction_does_not_depend_on_future_frames(trained, test_episode):
    frames = list(test_episode.frames())
    cut = len(frames) // 2
    rng = np.random.default_rng(0)
    scrambled = frames[:cut] + [
        type(f)(
            f.time,
            f.skeleton_3d,
            f.skeleton_2d + rng.normal(0, 80, f.skeleton_2d.shape),
            f.object_boxes,
            f.object_positions,
            f.object_visible,
            f.held,
        )
        for f in frames[cut:]
    ]
    a = trained.predict_sequence(frames)
    b = trained.predict_sequence(scrambled)
    assert [(p.current, p.next, p.confidence) for p in a[:cut]] == [
        (p.current, p.next, p.confidence) for p in b[:cut]
    ]
    # ...and what comes after the cut does reach the outputs (the confidences at least).
    assert [(p.next, round(p.confidence, 6)) for p in a[cut:]] != [
        (p.next, round(p.confidence, 6)) for p in b[cut:]
    ]


def test_save_load_gives_identical_outputs(trained, test_episode, tmp_path):
    trained.save(tmp_path / "gcn")
    assert (tmp_path / "gcn.safetensors").is_file() and (tmp_path / "gcn.json").is_file()
    meta = json.loads((tmp_path / "gcn.json").read_text())
    assert meta["array_format"] == "safetensors" and meta["predictor"] == "gcn"
    restored = make_predictor("gcn")
    restored.load(tmp_path / "gcn.safetensors")
    assert restored.config() == trained.config()
    assert restored.history == trained.history
    a, b = trained.outputs(test_episode), restored.outputs(test_episode)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])
    ra, rb = run_episode(trained, test_episode), run_episode(restored, test_episode)
    np.testing.assert_array_equal(ra.current, rb.current)
    np.testing.assert_array_equal(ra.next, rb.next)
    np.testing.assert_array_equal(ra.confidence, rb.confidence)


def test_checkpoint_errors(trained, tmp_path):
    path = tmp_path / "g.safetensors"
    trained.save(path)
    meta_path = path.with_suffix(".json")
    meta = json.loads(meta_path.read_text())
    meta_path.write_text(json.dumps({**meta, "predictor": "markov"}))
    with pytest.raises(CheckpointError, match="is a 'markov' checkpoint, not 'gcn'"):
        make_predictor("gcn").load(path)
    meta_path.write_text(json.dumps({**meta, "array_format": "npz"}))
    with pytest.raises(CheckpointError, match="'npz' arrays"):
        make_predictor("gcn").load(path)
    meta_path.write_text(json.dumps(meta))
    path.write_bytes(b"\x08\x00\x00\x00\x00\x00\x00\x00not json")
    with pytest.raises(CheckpointError, match="corrupt"):
        make_predictor("gcn").load(path)
    with pytest.raises(CheckpointError, match="no checkpoint"):
        make_predictor("gcn").load(tmp_path / "missing.safetensors")
    with pytest.raises(RuntimeError, match="not trained"):
        make_predictor("gcn").save(tmp_path / "untrained")


def test_cpu_training_is_deterministic_for_a_seed(small_dataset):
    train = [e for e in small_dataset.episodes if e.subject_id == 2]
    runs = [_tiny(epochs=2, validation_subjects=0, seed=seed) for seed in (5, 5, 6)]
    for predictor in runs:
        predictor.fit(train)
    same = [
        torch.equal(a, b)
        for a, b in zip(runs[0].model.state_dict().values(), runs[1].model.state_dict().values())
    ]
    other = [
        torch.equal(a, b)
        for a, b in zip(runs[0].model.state_dict().values(), runs[2].model.state_dict().values())
    ]
    assert all(same) and not all(other)
    assert runs[0].history["train_loss"] == runs[1].history["train_loss"]


def _prediction_f1(predictor, episodes) -> float:
    truth = [next_segment_labels(e.labels) for e in episodes]
    pred = [np.array([p.next for p in predictor.predict_sequence(list(e.frames()))]) for e in episodes]
    return f1_at_k(truth, pred, 0.10, "pooled")


#: a fixed cycle of six tuples and where the right hand goes during each (observer pixels)
CYCLE = [
    label_id(a, o)
    for a, o in (
        ("pick_up", "mug"),
        ("drink", "mug"),
        ("pick_up", "phone"),
        ("talk", "phone"),
        ("pick_up", "biscuit_box"),
        ("eat", "biscuit_box"),
    )
]
HAND_TARGETS = np.array([[420, 330], [330, 170], [200, 330], [290, 160], [420, 250], [350, 200]], float)


def _synthetic_episode(index: int, shuffled: bool = False, n: int = 120) -> Episode:
    """A hand-built episode: segments of 15-30 frames follow CYCLE from a random start, the right
    arm moving towards each segment's target; three objects sit still. ``shuffled`` keeps the
    motion and the boundaries but draws every segment's label at random: the labels then follow
    neither the motion nor each other."""
    rng = np.random.default_rng(index)
    seg, k = [], int(rng.integers(len(CYCLE)))
    while len(seg) < n:
        seg += [k] * int(rng.integers(15, 31))
        k = (k + 1) % len(CYCLE)
    seg = np.array(seg[:n])
    hand, position = np.empty((n, 2)), HAND_TARGETS[seg[0]].copy()
    for t in range(n):
        position += 0.25 * (HAND_TARGETS[seg[t]] - position)
        hand[t] = position + rng.normal(0.0, 1.0, 2)
    if shuffled:
        previous = -1
        for _, start, end in segments_of(seg):
            previous = int(rng.choice([j for j in range(len(CYCLE)) if j != previous]))
            seg[start:end] = previous
    skeleton = np.tile(np.array([[320.0, 150.0 + 15 * j] for j in range(11)]), (n, 1, 1))
    skeleton[:, 8] = hand  # right hand; the right shoulder, elbow and the head follow it
    skeleton[:, 6] += 0.15 * (hand - hand.mean(axis=0))
    skeleton[:, 7] = 0.5 * (skeleton[:, 6] + hand)
    skeleton[:, 0] += 0.1 * (hand - hand.mean(axis=0))
    boxes, visible = np.full((n, 9, 4), np.nan), np.zeros((n, 9), bool)
    positions = np.full((n, 9, 3), np.nan)
    for obj, (x, y) in ((0, (430, 340)), (3, (190, 340)), (2, (430, 260))):  # mug, phone, biscuit box
        boxes[:, obj], visible[:, obj] = [x - 15, y - 15, x + 15, y + 15], True
        positions[:, obj] = [(x - 320) / 800, (240 - y) / 800, 0.5]  # a seen object has a position
    return Episode(
        subject_id=1,
        index=index,
        seed=0,
        activity_set="daily",
        time=np.arange(n) / 30.0,
        skeleton_3d=np.zeros((n, 11, 3), np.float32),
        skeleton_2d=skeleton.astype(np.float32),
        object_boxes=boxes.astype(np.float32),
        object_positions=positions.astype(np.float32),
        object_visible=visible,
        held=np.full((n, 2), -1, np.int8),
        labels=np.array([CYCLE[k] for k in seg], np.int16),
        script=np.array(CYCLE, np.int16),
        object_appearance=np.full((9, 17), np.nan, np.float32),
        human_box=np.concatenate([skeleton.min(axis=1) - 20, skeleton.max(axis=1) + 20], axis=1).astype(
            np.float32
        ),
    )


@pytest.mark.slow
def test_learns_a_tiny_dataset_but_not_shuffled_labels():
    options = dict(
        epochs=120, validation_subjects=0, learning_rate=0.01, batch_size=8, crop_s=4.0, smoothing=0.3
    )
    real = [_synthetic_episode(i) for i in range(8)]
    learned = _tiny(**options)
    learned.fit(real)
    assert _prediction_f1(learned, real) > 90.0, "the next tuple follows the current one: learnable"
    shuffled = [_synthetic_episode(i, shuffled=True) for i in range(8)]
    control = _tiny(**options)
    control.fit(shuffled)
    assert _prediction_f1(control, shuffled) < 50.0, "random next tuples cannot be learned from the motion"


def test_bidirectional_variant_is_offline_and_labelled(small_dataset, test_episode):
    predictor = _tiny(epochs=1, temporal="bidirectional", validation_subjects=0)
    assert predictor.offline and predictor.model.bidirectional
    predictor.fit([e for e in small_dataset.episodes if e.subject_id == 2])
    with pytest.raises(RuntimeError, match="bidirectional"):
        predictor.observe(next(test_episode.frames()))
    run = run_episode(predictor, test_episode)  # the benchmark calls predict_sequence
    assert run.current.shape == test_episode.labels.shape and np.all(run.current >= 0)
    assert np.all(run.latency_ms == run.latency_ms[0])
    results = {
        "predictor": "gcn",
        "evaluation": "offline",
        "overall": {
            "detection": {f"f1@{k}_pooled": 0.0 for k in (10, 25, 50)},
            "prediction": {
                **{f"f1@{k}_{a}": 0.0 for k in (10, 25, 50) for a in ("pooled", "sequence")},
                "edit": 0.0,
            },
            "lead_time": {"median_s": 0.0, "mean_s": 0.0, "miss_rate": 1.0},
            "false_commit_rate": 0.0,
            "latency_ms": {"median": 0.0, "p99": 0.0},
        },
    }
    assert "gcn (offline, non-causal)" in markdown_row(results)


def test_every_prediction_carries_a_valid_need_forecast(trained, test_episode):
    from hoi_assist_env.evaluation.anticipation import run_forecasts

    run = run_forecasts(trained, test_episode)  # refuses a missing or malformed forecast
    assert run.probs.min() >= 0.0 and run.probs.max() <= 1.0 and np.all(np.diff(run.probs, axis=2) >= 0)


def test_a_checkpoint_without_the_need_head_is_refused_clearly(trained, tmp_path):
    from safetensors.numpy import load_file, save_file

    path = tmp_path / "g.safetensors"
    trained.save(path)
    arrays = {k: v for k, v in load_file(path).items() if not k.startswith("model.needs.")}
    save_file(arrays, path)  # as an older version wrote it: its metadata lists no need head
    meta_path = path.with_suffix(".json")
    meta = json.loads(meta_path.read_text())
    meta_path.write_text(json.dumps({**meta, "arrays": sorted(arrays)}))
    with pytest.raises(CheckpointError, match="lacks the weights.*before the need head"):
        make_predictor("gcn").load(path)

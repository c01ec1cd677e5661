"""The gcn predictor's two networks: the two-level 2G-GCN (``variant="2g_gcn"``, detection and
prediction trained apart by default) beside the light ``geometric_gru``, and old checkpoints."""

import json

import numpy as np
import pytest
import torch

from hoi_assist_env.evaluation.prediction import run_episode
from hoi_assist_env.predictors import CheckpointError, make_predictor
from hoi_assist_env.predictors.gcn.model import GeometricGCN
from hoi_assist_env.predictors.gcn.two_level import TwoLevelGCN

from .test_predictor import TINY, _prediction_f1, _synthetic_episode

TWO_LEVEL = dict(TINY, variant="2g_gcn", entity_dim=8, segment_dim=8, message_dim=4)
TWO_LEVEL.pop("frame_dim")


@pytest.fixture(scope="module")
def two_level(small_dataset):
    predictor = make_predictor("gcn", **TWO_LEVEL, epochs=2, validation_subjects=1)
    predictor.fit([e for e in small_dataset.episodes if e.subject_id != 1])
    return predictor


@pytest.fixture(scope="module")
def test_episode(small_dataset):
    return next(e for e in small_dataset.episodes if e.subject_id == 1)


def test_variant_and_training_options():
    assert make_predictor("gcn").options["variant"] == "geometric_gru"
    assert make_predictor("gcn").options["training"] == "joint" and make_predictor("gcn").detector is None
    separate = make_predictor("gcn", variant="2g_gcn")
    assert separate.options["training"] == "separate"
    assert isinstance(separate.model, TwoLevelGCN) and isinstance(separate.detector, TwoLevelGCN)
    joint = make_predictor("gcn", variant="2g_gcn", training="joint")
    assert joint.detector is None
    assert isinstance(make_predictor("gcn", training="separate").detector, GeometricGCN)
    with pytest.raises(ValueError, match=r"variant must be one of \['geometric_gru', '2g_gcn'\]"):
        make_predictor("gcn", variant="assign")
    with pytest.raises(ValueError, match=r"training must be one of \['joint', 'separate'\]"):
        make_predictor("gcn", training="both")
    with pytest.raises(ValueError, match="segmentation_weight"):
        make_predictor("gcn", segmentation_weight=-1.0)
    with pytest.raises(ValueError, match="segment_dim"):
        make_predictor("gcn", variant="2g_gcn", segment_dim=0)


def test_separate_training_trains_a_detector_and_a_predictor(two_level):
    history = two_level.history
    assert len(history["train_loss"]) <= 2 and len(history["detector"]["train_loss"]) <= 2
    assert history["detector"]["train_loss"] != history["train_loss"], "different objectives and seeds"
    a = {k: v.clone() for k, v in two_level.model.state_dict().items()}
    b = two_level.detector.state_dict()
    assert any(not torch.equal(a[k], b[k]) for k in a)


def test_two_level_online_equals_the_whole_sequence_and_gives_valid_tuples(two_level, test_episode):
    online = run_episode(two_level, test_episode)
    whole = two_level.predict_sequence(list(test_episode.frames()))
    np.testing.assert_array_equal(online.current, [p.current for p in whole])
    np.testing.assert_array_equal(online.next, [p.next for p in whole])
    np.testing.assert_allclose(online.confidence, [p.confidence for p in whole], atol=1e-5)
    has_next = online.next >= 0
    assert np.all(online.next[has_next] != online.current[has_next])
    outputs = two_level.outputs(test_episode)
    detected = two_level.detector(torch.from_numpy(two_level.episode_features(test_episode))[None])[0]
    np.testing.assert_allclose(
        outputs["current_action"], detected["current_action"][0].detach().numpy(), atol=1e-6
    )


def test_two_level_save_load_gives_identical_outputs(two_level, test_episode, tmp_path):
    two_level.save(tmp_path / "g2")
    restored = make_predictor("gcn")
    restored.load(tmp_path / "g2.safetensors")
    assert restored.config() == two_level.config() and restored.history == two_level.history
    a, b = two_level.outputs(test_episode), restored.outputs(test_episode)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


def test_a_checkpoint_from_before_the_variant_option_loads_as_the_light_model(small_dataset, tmp_path):
    light = make_predictor("gcn", **TINY, epochs=1, validation_subjects=0)
    light.fit([e for e in small_dataset.episodes if e.subject_id == 2])
    path = tmp_path / "old.safetensors"
    light.save(path)
    meta_path = path.with_suffix(".json")
    meta = json.loads(meta_path.read_text())
    old = {
        k: v
        for k, v in meta["config"].items()
        if k not in ("variant", "training", "entity_dim", "segment_dim", "message_dim", "segmentation_weight")
    }
    meta_path.write_text(json.dumps({**meta, "config": old}))
    restored = make_predictor("gcn", variant="2g_gcn")
    restored.load(path)
    assert restored.options["variant"] == "geometric_gru" and restored.detector is None
    assert restored.config() == light.config()


def test_a_two_level_checkpoint_without_its_detector_is_refused(two_level, tmp_path):
    from safetensors.numpy import load_file, save_file

    path = tmp_path / "g.safetensors"
    two_level.save(path)
    arrays = {k: v for k, v in load_file(path).items() if not k.startswith("detector.")}
    save_file(arrays, path)
    meta_path = path.with_suffix(".json")
    meta_path.write_text(json.dumps({**json.loads(meta_path.read_text()), "arrays": sorted(arrays)}))
    with pytest.raises(CheckpointError, match="lacks the weights detector"):
        make_predictor("gcn").load(path)


@pytest.mark.slow
def test_two_level_learns_a_tiny_dataset_but_not_shuffled_labels():
    options = dict(
        epochs=120, validation_subjects=0, learning_rate=0.01, batch_size=8, crop_s=4.0, smoothing=0.3
    )
    options.update(entity_dim=16, segment_dim=16, message_dim=8)  # 8/8/4 reaches only ~78
    real = [_synthetic_episode(i) for i in range(8)]
    learned = make_predictor("gcn", **{**TWO_LEVEL, **options})
    learned.fit(real)
    assert _prediction_f1(learned, real) > 85.0, "the next tuple follows the current one: learnable"
    shuffled = [_synthetic_episode(i, shuffled=True) for i in range(8)]
    control = make_predictor("gcn", **{**TWO_LEVEL, **options})
    control.fit(shuffled)
    assert _prediction_f1(control, shuffled) < 50.0, "random next tuples cannot be learned from the motion"


def test_the_two_level_variant_refuses_frames_without_the_human_box(small_dataset):
    from dataclasses import replace

    old = [replace(e, human_box=None) for e in small_dataset.episodes[:2]]
    with pytest.raises(ValueError, match="reads the human's box.*record the dataset again"):
        make_predictor("gcn", **TWO_LEVEL, epochs=1).fit(old)
    light = make_predictor("gcn", **TINY, epochs=1, validation_subjects=0)
    light.fit(old)  # the light model has no box nodes
    assert light.episode_features(old[0]).shape[1] == 29


@pytest.fixture(scope="module")
def visual_dataset(tmp_path_factory):
    from hoi_assist_env.data import generate_dataset, load_dataset

    out = tmp_path_factory.mktemp("visual") / "ds"
    generate_dataset(
        out, subjects=2, episodes_per_subject=1, seed=3, n_activities=2, progress=False, visual=True
    )
    return load_dataset(out)


def test_the_visual_stream_trains_runs_online_as_offline_and_saves(visual_dataset, tmp_path):
    from dataclasses import replace

    predictor = make_predictor("gcn", **TWO_LEVEL, visual=True, visual_dim=4, epochs=1, validation_subjects=0)
    assert predictor.uses_visual and predictor.model.crop_encoder is not None
    predictor.fit(visual_dataset.episodes)
    episode = visual_dataset.episodes[0]
    online = run_episode(predictor, episode)
    whole = predictor.predict_sequence(list(episode.frames()))
    np.testing.assert_array_equal(online.next, [p.next for p in whole])
    blank = replace(episode, visual_crops=np.zeros_like(episode.visual_crops))
    assert not np.allclose(predictor.outputs(blank)["next_action"], predictor.outputs(episode)["next_action"])
    predictor.save(tmp_path / "v")
    restored = make_predictor("gcn")
    restored.load(tmp_path / "v.safetensors")
    np.testing.assert_array_equal(
        restored.outputs(episode)["next_action"], predictor.outputs(episode)["next_action"]
    )
    with pytest.raises(ValueError, match="record the dataset with hoi-assist dataset --visual"):
        predictor.outputs(replace(episode, visual_crops=None, visual_frames=None))
    with pytest.raises(ValueError, match="visual=True needs variant='2g_gcn'"):
        make_predictor("gcn", visual=True)

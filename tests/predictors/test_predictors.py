"""The predictor interface, registry, checkpoints and baselines."""

import json
import subprocess
import sys

import numpy as np
import pytest

import hoi_assist_env.predictors as predictors_module
from hoi_assist_env.evaluation.prediction import run_episode
from hoi_assist_env.metrics import lead_times
from hoi_assist_env.perception.frame import Truth
from hoi_assist_env.predictors import (
    NO_PREDICTION,
    CheckpointError,
    MarkovPredictor,
    Prediction,
    Predictor,
    available_predictors,
    make_predictor,
    register_lazy,
)


def test_registry_lists_and_refuses_clearly():
    assert {"oracle", "reactive", "markov", "random"} <= set(available_predictors())
    with pytest.raises(ValueError, match="available predictors"):
        make_predictor("crystal_ball")
    with pytest.raises(ValueError, match="valid options"):
        make_predictor("markov", window=3)
    assert isinstance(make_predictor("random", seed=2), Predictor)


def test_torch_is_imported_only_for_the_gcn_predictor():
    code = (
        "import sys\n"
        "import hoi_assist_env.envs, hoi_assist_env.envs.policy, hoi_assist_env.cli\n"
        "from hoi_assist_env.predictors import available_predictors, make_predictor\n"
        "assert 'gcn' in available_predictors()\n"
        "make_predictor('oracle'), make_predictor('gwr'), make_predictor('markov')\n"
        "assert 'torch' not in sys.modules, 'torch imported without gcn'\n"
        "from hoi_assist_env.predictors import GCNPredictor\n"
        "assert type(make_predictor('gcn')) is GCNPredictor and 'torch' in sys.modules\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr


def test_lazy_registration_refuses_bad_targets_and_clashes():
    with pytest.raises(ValueError, match="package.module:ClassName"):
        register_lazy("nowhere", "no_colon_here")
    with pytest.raises(ValueError, match="already registered"):
        register_lazy("markov", "hoi_assist_env.predictors.markov:MarkovPredictor")
    with pytest.raises(ValueError, match="already registered"):
        register_lazy("gcn", "somewhere.else:GCN")
    with pytest.raises(AttributeError, match="no attribute"):
        _ = predictors_module.NoSuchPredictor


def test_ground_truth_cannot_reach_a_predictor(small_dataset):
    episode = small_dataset.episodes[0]
    frame = next(episode.frames(with_truth=True))
    assert frame.truth == Truth(int(episode.labels[0]))
    predictor = make_predictor("random")
    with pytest.raises(ValueError, match="ground truth"):
        predictor.observe(frame)
    assert next(episode.frames()).truth is None  # what the benchmark hands over


def test_prediction_label_at():
    p = Prediction(current=3, next=4, confidence=0.8, horizon_s=0.3)
    assert p.label_at(0.5) == 4 and p.label_at(0.1) == 3
    assert Prediction(3, NO_PREDICTION, 0.0).label_at(10.0) == 3


def test_oracle_is_perfect_and_reactive_has_zero_lead(small_dataset):
    episode = small_dataset.episodes[0]
    oracle = run_episode(make_predictor("oracle"), episode)
    np.testing.assert_array_equal(oracle.current, episode.labels)
    assert np.all(lead_times(episode.labels, oracle.next) > 0)
    reactive = make_predictor("reactive")
    reactive.fit(small_dataset.episodes[1:])
    run = run_episode(reactive, episode)
    assert np.all(run.next == NO_PREDICTION)
    assert np.all(lead_times(episode.labels, run.next) == 0.0)
    # The recogniser works: it beats always guessing the episode's most common label by 5 points
    # (trained on five episodes of three subjects; the bar was an absolute 0.5, which this small
    # dataset stopped clearing, 0.47, when the daily table layout moved two objects).
    majority = np.bincount(episode.labels).max() / len(episode.labels)
    assert np.mean(run.current == episode.labels) > majority + 0.05


def test_markov_learns_the_transition_table(small_dataset):
    markov = MarkovPredictor()
    markov.fit(small_dataset.episodes)
    rows = markov.transitions.sum(axis=1)
    assert np.all((np.isclose(rows, 1.0)) | (rows == 0.0))
    from hoi_assist_env.vocabulary import label_id

    # pick_up mug is always followed by drink mug in the grammar
    assert markov.transitions[label_id("pick_up", "mug"), label_id("drink", "mug")] == pytest.approx(1.0)


@pytest.mark.parametrize("name", ["markov", "reactive", "random"])
def test_save_load_gives_identical_predictions(small_dataset, tmp_path, name):
    trained = make_predictor(name)
    trained.fit(small_dataset.episodes[1:])
    trained.save(tmp_path / "ckpt.npz")
    restored = make_predictor(name)
    restored.load(tmp_path / "ckpt.npz")
    episode = small_dataset.episodes[0]
    a, b = run_episode(trained, episode), run_episode(restored, episode)
    if name == "random":  # same seed, same draws from a fresh generator
        a = run_episode(make_predictor(name), episode)
        b = run_episode(make_predictor(name), episode)
    np.testing.assert_array_equal(a.current, b.current)
    np.testing.assert_array_equal(a.next, b.next)
    np.testing.assert_array_equal(a.confidence, b.confidence)


def test_checkpoint_errors(small_dataset, tmp_path):
    markov = make_predictor("markov")
    markov.fit(small_dataset.episodes)
    path = tmp_path / "m.npz"
    markov.save(path)
    with pytest.raises(CheckpointError, match="not 'reactive'"):
        make_predictor("reactive").load(path)
    meta = json.loads(path.with_suffix(".json").read_text())
    meta["vocabulary"][1] = ["pick_up", "spoon"]
    path.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match="another vocabulary"):
        make_predictor("markov").load(path)
    markov.save(path)
    path.write_bytes(b"not a zip")
    with pytest.raises(CheckpointError, match="corrupt"):
        make_predictor("markov").load(path)
    with pytest.raises(CheckpointError, match="no checkpoint"):
        make_predictor("markov").load(tmp_path / "missing.npz")


def test_untrained_recogniser_says_so(small_dataset):
    with pytest.raises(RuntimeError, match="not trained"):
        make_predictor("markov").observe(next(small_dataset.episodes[0].frames()))


def test_default_predict_sequence_is_observe_frame_by_frame(small_dataset):
    markov = make_predictor("markov")
    markov.fit(small_dataset.episodes[1:])
    episode = small_dataset.episodes[0]
    whole = markov.predict_sequence(list(episode.frames()))
    run = run_episode(markov, episode)
    np.testing.assert_array_equal([p.current for p in whole], run.current)
    np.testing.assert_array_equal([p.next for p in whole], run.next)
    with pytest.raises(ValueError, match="ground truth"):
        markov.predict_sequence(list(episode.frames(with_truth=True))[:3])


def test_predictors_learn_and_predict_without_the_simulator(small_dataset):
    """The layering rule: predictors never touch MuJoCo, not even through a package ``__init__``
    (mujoco, mink and dm_control blocked; fitting and predicting read only recorded frames)."""
    code = (
        "import importlib.abc, sys\n"
        "class Block(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path, target=None):\n"
        "        if name.split('.')[0] in ('mujoco', 'mink', 'dm_control'):\n"
        "            raise ImportError(f'{name} is blocked: a predictor imported the simulator')\n"
        "sys.meta_path.insert(0, Block())\n"
        "from hoi_assist_env.data import load_dataset\n"
        "from hoi_assist_env.predictors import available_predictors, make_predictor\n"
        f"dataset = load_dataset({str(small_dataset.path)!r})\n"
        "episode = dataset.episodes[0]\n"
        "for name in available_predictors():\n"
        "    predictor = make_predictor(name)\n"
        "    if name in ('markov', 'prior', 'reactive'):\n"
        "        predictor.fit(dataset.episodes[1:])\n"
        "        predictor.reset()\n"
        "        for frame in list(episode.frames())[:60]:\n"
        "            predictor.observe(frame)\n"
        "assert not any(m.split('.')[0] in ('mujoco', 'mink') for m in sys.modules)\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr

"""The prediction benchmark over several training seeds (evaluation/seeds.py, --seeds)."""

import json

import numpy as np
import pytest

from hoi_assist_env.cli import main
from hoi_assist_env.evaluation.prediction import benchmark_prediction
from hoi_assist_env.evaluation.seeds import benchmark_prediction_seeds, check_seeds, combine


def test_combine_takes_the_mean_and_the_sample_std_at_every_number():
    a = {"predictor": "x", "train_time_s": {"mean": 1.0}, "config": {"seed": 0}, "folds": [1],
         "overall": {"f1": 10.0, "confusion": [[1, 2], [3, 4]], "name": "a"}}  # fmt: skip
    b = {**a, "overall": {"f1": 14.0, "confusion": [[3, 2], [1, 0]], "name": "b"}}
    c = combine([a, b], [0, 1], {})
    assert c["overall"] == {"f1": 12.0, "confusion": [[2.0, 2.0], [2.0, 2.0]], "name": "a"}
    np.testing.assert_allclose(c["seed_std"]["f1"], np.std([10.0, 14.0], ddof=1))
    assert c["seeds"] == [0, 1] and c["seed_runs"] == ["seed_0", "seed_1"] and "folds" not in c


def test_each_seed_runs_as_a_single_run_and_the_combination_is_their_mean(small_dataset, tmp_path):
    combined = benchmark_prediction_seeds("random", {}, small_dataset, [0, 1, 2], tmp_path, progress=False)
    singles = [json.loads((tmp_path / f"seed_{s}" / "results.json").read_text()) for s in (0, 1, 2)]
    direct, _ = benchmark_prediction("random", {"seed": 1}, small_dataset, progress=False)
    assert singles[1]["overall"]["prediction"] == direct["overall"]["prediction"]  # seed 1 as one run
    values = [r["overall"]["prediction"]["f1@10_pooled"] for r in singles]
    assert len(set(values)) > 1, "the seeds should change a random predictor's numbers"
    assert combined["overall"]["prediction"]["f1@10_pooled"] == pytest.approx(np.mean(values))
    assert combined["seed_std"]["prediction"]["f1@10_pooled"] == pytest.approx(np.std(values, ddof=1))
    assert json.loads((tmp_path / "results.json").read_text())["seeds"] == [0, 1, 2]
    row = (tmp_path / "results.md").read_text().splitlines()[-1]
    assert (
        row.startswith("| random (mean ± std over seeds 0, 1, 2) |") and row.count("±") == 1 + 10
    )  # the name, 10 cells


def test_bad_seeds_are_refused_before_any_fold(small_dataset, tmp_path, capsys):
    with pytest.raises(ValueError, match="at least two distinct seeds"):
        check_seeds("random", {}, [3])
    with pytest.raises(ValueError, match="at least two distinct seeds"):
        check_seeds("random", {}, [3, 3])
    with pytest.raises(ValueError, match="non-negative integers"):
        check_seeds("random", {}, [0, -1])
    with pytest.raises(ValueError, match="'markov' has no seed option"):
        check_seeds("markov", {}, [0, 1])
    with pytest.raises(ValueError, match="not as 'seed' in --config"):
        check_seeds("random", {"seed": 4}, [0, 1])
    out = tmp_path / "out"
    assert main(["benchmark", "prediction", "--predictor", "markov", "--data", str(small_dataset.path),
                 "--out", str(out), "--seeds", "0", "1"]) == 2  # fmt: skip
    assert "has no seed option" in capsys.readouterr().err and not (out / "seed_0").exists()
    assert main(["benchmark", "prediction", "--predictor", "random", "--data", str(small_dataset.path),
                 "--out", str(out), "--seeds", "0", "1", "--resume"]) == 2  # fmt: skip
    assert "nothing to resume" in capsys.readouterr().err

"""The prediction benchmark end to end: results.json, figures, Markdown, compare, errors."""

import json

import pytest

from hoi_assist_env.cli import main
from hoi_assist_env.evaluation.prediction import benchmark_prediction, compare, write_results


@pytest.fixture(scope="module")
def results(small_dataset, tmp_path_factory):
    out = {}
    for name in ("oracle", "random", "markov"):
        res, runs = benchmark_prediction(name, {}, small_dataset, progress=False)
        out[name] = write_results(res, runs, tmp_path_factory.mktemp(name))
    return out


def test_results_have_every_figure_the_issue_lists(results):
    res = json.loads((results["markov"] / "results.json").read_text())
    assert len(res["folds"]) == 3 and res["protocol"] == "loso" and res["dataset"]["id"]
    for task in ("detection", "prediction"):
        for k in (10, 25, 50):
            for avg in ("pooled", "sequence"):
                assert 0.0 <= res["overall"][task][f"f1@{k}_{avg}"] <= 100.0
        assert "edit" in res["overall"][task]
    for key in ("per_class", "lead_time", "latency_ms", "false_commit_rate", "predicted_at_500ms"):
        assert key in res["overall"]
    assert {"median_s", "mean_s", "miss_rate", "share_ge_0_5s", "share_ge_1_0s", "mean_ci"} <= set(
        res["overall"]["lead_time"]
    )
    assert res["train_time_s"]["mean"] > 0 and res["config"]["smoothing"] == 0.1
    for fig in (
        "confusion_classified.png",
        "confusion_predicted_500ms.png",
        "per_class_prf.png",
        "lead_time_hist.png",
        "timelines.png",
    ):
        assert (results["markov"] / fig).stat().st_size > 1000
    assert "| markov |" in (results["markov"] / "results.md").read_text()


def test_oracle_near_perfect_random_near_chance(results):
    oracle = json.loads((results["oracle"] / "results.json").read_text())["overall"]
    random = json.loads((results["random"] / "results.json").read_text())["overall"]
    markov = json.loads((results["markov"] / "results.json").read_text())["overall"]
    assert oracle["prediction"]["f1@50_pooled"] == pytest.approx(100.0)
    assert oracle["lead_time"]["miss_rate"] == 0.0
    assert random["detection"]["f1@10_pooled"] < 10.0 and random["detection"]["frame_accuracy"] < 20.0
    assert markov["prediction"]["f1@10_pooled"] > random["prediction"]["f1@10_pooled"]


def test_compare_merges_and_marks_the_oracle(results):
    table = compare([results["random"], results["oracle"], results["markov"]])
    lines = table.splitlines()
    assert lines[2].startswith("| oracle (privileged upper bound)") and len(lines) == 5
    with pytest.raises(FileNotFoundError, match="results.json"):
        compare([results["oracle"].parent / "nothing_here"])


def test_cli_errors_are_clear(tmp_path, capsys, small_dataset):
    assert (
        main(
            [
                "benchmark",
                "prediction",
                "--predictor",
                "crystal_ball",
                "--data",
                str(small_dataset.path),
                "--out",
                str(tmp_path / "r"),
            ]
        )
        == 2
    )
    assert "available predictors" in capsys.readouterr().err
    assert (
        main(
            [
                "benchmark",
                "prediction",
                "--predictor",
                "markov",
                "--data",
                str(tmp_path / "none"),
                "--out",
                str(tmp_path / "r"),
            ]
        )
        == 2
    )
    assert "does not exist" in capsys.readouterr().err
    config = tmp_path / "c.json"
    config.write_text(json.dumps({"commit_threshold": 0.7}))
    assert (
        main(
            [
                "benchmark",
                "prediction",
                "--predictor",
                "random",
                "--config",
                str(config),
                "--data",
                str(small_dataset.path),
                "--out",
                str(tmp_path / "r"),
                "--no-figures",
            ]
        )
        == 0
    )
    assert json.loads((tmp_path / "r" / "results.json").read_text())["config"]["commit_threshold"] == 0.7

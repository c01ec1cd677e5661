"""Motion generation, scored fold by fold: activities, the chain from an observed segment, the command."""

import json

import numpy as np
import pytest

from hoi_assist_env.evaluation.generation import activities_of, generate_activity
from hoi_assist_env.predictors import make_predictor
from hoi_assist_env.vocabulary import label_id

IDLE, PICK, DRINK = label_id("idle", None), label_id("pick_up", "mug"), label_id("drink", "mug")


def test_an_activity_is_a_run_of_two_or_more_segments_between_idles():
    labels = np.array(
        [IDLE] * 3 + [PICK] * 4 + [DRINK] * 5 + [IDLE] * 2 + [PICK] * 3 + [IDLE] + [PICK] * 2 + [DRINK]
    )
    assert activities_of(labels) == [(3, 7, 12), (18, 20, 21)], "a single segment is no activity"


@pytest.fixture(scope="module")
def trained(small_dataset):
    predictor = make_predictor("gwr", epochs=1, stride=2)
    predictor.fit([e for e in small_dataset.episodes if e.subject_id != 1])
    return predictor


def test_the_chain_continues_an_observed_segment(trained, small_dataset):
    episode = next(e for e in small_dataset.episodes if e.subject_id == 1)
    start, first_end, end = activities_of(episode.labels)[0]
    result = generate_activity(trained, episode, start, first_end, end)
    assert result is not None
    assert result["observed_s"] == pytest.approx((first_end - start) / 30)
    assert result["recorded_labels"] and result["generated_labels"]
    assert 0.0 <= result["labels_reached"] <= 1.0
    assert 0.0 < result["dtw_m"] < 0.5 and 0.0 < result["mean_error_m"] < 0.5  # metres, torso frame
    assert len(result["error_curve_m"]) == min(round(result["generated_s"] * 30), end - first_end)
    assert result["hold"]["error_curve_m"][0] == pytest.approx(
        float(
            np.nanmean(
                np.linalg.norm(episode.skeleton_3d[first_end] - episode.skeleton_3d[first_end - 1], axis=1)
            )
        ),
        abs=1e-4,
    ), "the reference holds the last observed pose"
    # a first segment shorter than the window: nothing recognised, nothing generated
    assert generate_activity(trained, episode, start, start + 5, end) is None


def test_nothing_observed_nothing_continued(trained):
    trained.reset()
    with pytest.raises(ValueError, match="nothing recognised yet"):
        trained.continue_motion([PICK])


def test_the_command_scores_every_fold_and_refuses_bad_options(small_dataset, tmp_path):
    from hoi_assist_env.cli import main

    config = tmp_path / "gwr.json"

    def command(out):
        return [
            "benchmark",
            "generation",
            "--config",
            str(config),
            "--data",
            str(small_dataset.path),
            "--out",
            str(out),
        ]

    config.write_text(json.dumps({"epochs": 1, "stride": 2}))
    out = tmp_path / "generation"
    assert main(command(out)) == 0
    results = json.loads((out / "results.json").read_text())
    assert [f["test_subject"] for f in results["folds"]] == small_dataset.subjects
    overall = results["overall"]
    assert overall["activities"] > 0
    assert set(overall["chain"]) == set(overall["hold"]) == {"dtw_m", "mean_error_m", "error_at"}
    assert (out / "generation.png").is_file() and (out / "generation_example.png").is_file()
    assert main([*command(out), "--resume"]) == 0, "every fold kept: nothing to rerun"
    config.write_text(json.dumps({"epochs": 0}))
    assert main(command(tmp_path / "bad")) == 2, "refused in one line before any fold"
    assert not (tmp_path / "bad").exists()

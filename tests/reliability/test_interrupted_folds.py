"""An interrupted fold-by-fold benchmark keeps its finished folds; ``--resume`` runs the others
and gives the results an uninterrupted run gives."""

import json

import hoi_assist_env.evaluation.folds as folds
from hoi_assist_env.cli import main
from hoi_assist_env.cli_errors import EXIT_INTERRUPTED, EXIT_REFUSED


def _without_train_times(results: dict) -> dict:
    results = json.loads(json.dumps(results))
    for fold in results["folds"]:
        fold.pop("train_time_s")
    return results


def test_resume_runs_only_the_unfinished_folds_and_matches_an_uninterrupted_run(
    tmp_path, capsys, monkeypatch, small_dataset
):
    base = [
        "benchmark",
        "anticipation",
        "--predictor",
        "prior",
        "--data",
        str(small_dataset.path),
        "--no-figures",
    ]
    assert main([*base, "--out", str(tmp_path / "whole")]) == 0
    whole = json.loads((tmp_path / "whole" / "results.json").read_text())

    made = []
    original = folds.make_predictor

    def interrupt_the_second_fold(name, **config):
        made.append(name)
        if len(made) == 2:
            raise KeyboardInterrupt
        return original(name, **config)

    monkeypatch.setattr(folds, "make_predictor", interrupt_the_second_fold)
    out = tmp_path / "cut"
    assert main([*base, "--out", str(out)]) == EXIT_INTERRUPTED
    assert "1 finished fold(s) kept" in capsys.readouterr().err
    assert not (out / "results.json").exists()
    assert sorted(p.name for p in (out / "folds").glob("fold_*")) == ["fold_1.json", "fold_1.npz"]

    made.clear()
    monkeypatch.setattr(
        folds, "make_predictor", lambda name, **config: made.append(name) or original(name, **config)
    )
    assert main([*base, "--out", str(out), "--resume"]) == 0
    assert len(made) == len(small_dataset.subjects) - 1  # fold 1 read back, not refitted
    resumed = json.loads((out / "results.json").read_text())
    assert _without_train_times(resumed)["overall"] == _without_train_times(whole)["overall"]
    assert _without_train_times(resumed)["folds"] == _without_train_times(whole)["folds"]


def test_resume_of_nothing_or_of_another_run_is_refused_before_any_fold(tmp_path, capsys, small_dataset):
    base = ["benchmark", "anticipation", "--data", str(small_dataset.path), "--no-figures"]
    assert main([*base, "--predictor", "prior", "--out", str(tmp_path / "none"), "--resume"]) == EXIT_REFUSED
    assert "no interrupted run to resume" in capsys.readouterr().err
    out = tmp_path / "r"
    assert main([*base, "--predictor", "prior", "--out", str(out)]) == 0
    capsys.readouterr()
    before = sorted(p.stat().st_mtime_ns for p in (out / "folds").iterdir())
    assert main([*base, "--predictor", "random", "--out", str(out), "--resume"]) == EXIT_REFUSED
    err = capsys.readouterr().err
    assert "holds a different run (predictor differ" in err and "'prior'" in err
    assert (
        main([*base, "--predictor", "prior", "--lead-s", "10", "--out", str(out), "--resume"]) == EXIT_REFUSED
    )
    assert "lead_s" in capsys.readouterr().err
    assert sorted(p.stat().st_mtime_ns for p in (out / "folds").iterdir()) == before  # nothing touched

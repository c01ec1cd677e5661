"""Exit status: 2 for a command line refused before any work, 1 for a failure of the work, 130
for Ctrl-C; always one ``error:`` line, never a traceback."""

import pytest

from hoi_assist_env.cli import main
from hoi_assist_env.cli_errors import EXIT_FAILED, EXIT_INTERRUPTED, EXIT_REFUSED, Refused, refusing


def _one_line(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err, err
    return err


def test_refusing_turns_user_errors_into_refusals_and_lets_bugs_through():
    for err in (ValueError("bad"), KeyError("missing key"), FileNotFoundError("no file"), RuntimeError("x")):
        with pytest.raises(Refused):
            with refusing():
                raise err
    with pytest.raises(Refused, match="^missing key$"):  # a KeyError's message without its quotes
        with refusing():
            raise KeyError("missing key")
    with pytest.raises(ZeroDivisionError):  # a bug is not the user's mistake: traceback
        with refusing():
            raise ZeroDivisionError


def test_a_failure_while_the_folds_run_exits_1(tmp_path, capsys, monkeypatch, small_dataset):
    import hoi_assist_env.evaluation.prediction as prediction

    def failing(*args, **kwargs):
        raise ValueError("fold 2 of 6: the training frames are all missed detections")

    monkeypatch.setattr(prediction, "benchmark_prediction", failing)
    args = ["benchmark", "prediction", "--predictor", "markov", "--data", str(small_dataset.path)]
    assert main([*args, "--out", str(tmp_path / "r")]) == EXIT_FAILED
    assert "fold 2 of 6" in _one_line(capsys)
    # the same command with a dataset that does not load is refused before the folds: 2
    assert main([*args[:-1], str(tmp_path / "nowhere"), "--out", str(tmp_path / "s")]) == EXIT_REFUSED
    _one_line(capsys)


def test_an_episode_that_raises_exits_1_and_the_others_are_kept(tmp_path, capsys, monkeypatch):
    import hoi_assist_env.evaluation.runner as runner

    original = runner.run_assist_episode

    def flaky(env, policy, seed, *args, **kwargs):
        if seed == 1:
            raise RuntimeError("simulated fault in episode 1")
        return original(env, policy, seed, *args, **kwargs)

    monkeypatch.setattr(runner, "run_assist_episode", flaky)
    out = tmp_path / "run"
    args = ["benchmark", "assist", "--policy", "fetch_all", "--episodes", "2", "--scenario", "v0"]
    assert main([*args, "--max-seconds", "3", "--no-figures", "--out", str(out)]) == EXIT_FAILED
    err = capsys.readouterr().err
    assert "simulated fault in episode 1" in err and "Traceback" not in err
    kept = sorted(p.name for p in (out / "episodes").rglob("e*.json"))
    # every row's episode 0 kept (fetch_all, reactive, prior), episode 1's error recorded
    assert kept == ["e0000.json"] * 3 + ["e0001.error.json"] * 3, kept


def test_a_bad_checkpoint_is_refused_before_anything_is_written_or_fitted(tmp_path, capsys, monkeypatch):
    import hoi_assist_env.evaluation.assistance as assistance

    monkeypatch.setattr(assistance, "training_episodes", lambda *a, **k: pytest.fail("it trained"))
    forged = tmp_path / "markov.npz"
    forged.write_bytes(b"not a checkpoint")
    out = tmp_path / "run"
    args = ["benchmark", "assist", "--predictor", "markov", "--predictor", "gwr", "--episodes", "1"]
    assert main([*args, "--checkpoint", f"markov={forged}", "--out", str(out)]) == EXIT_REFUSED
    _one_line(capsys)
    assert not out.exists()  # a retry with a good checkpoint can use the same --out
    assert main(["demo", "--checkpoint", str(forged), "--out", str(tmp_path / "d.mp4")]) == EXIT_REFUSED
    _one_line(capsys)


def test_output_files_are_checked_before_the_work(tmp_path, capsys, monkeypatch):
    import hoi_assist_env.evaluation.scenarios as scenarios

    monkeypatch.setattr(scenarios, "scenario_statistics", lambda *a, **k: pytest.fail("it ran"))
    assert main(["scenarios", "--episodes", "1", "--out", str(tmp_path)]) == EXIT_REFUSED
    assert "is a directory" in _one_line(capsys)
    assert main(["scenarios", "--fetch-time", "0"]) == EXIT_REFUSED
    assert "--fetch-time" in _one_line(capsys)
    a_file = tmp_path / "f"
    a_file.write_text("mine")
    assert main(["render-scene", "--camera", "observer", "--out", str(a_file / "x.png")]) == EXIT_REFUSED
    _one_line(capsys)
    assert (
        main(["demo", "--out", str(tmp_path / "d.mp4"), "--rerun", str(tmp_path / "d.txt")]) == EXIT_REFUSED
    )
    assert ".rrd" in _one_line(capsys)
    assert a_file.read_text() == "mine"


def test_ctrl_c_anywhere_exits_130_without_a_traceback(capsys, monkeypatch):
    import hoi_assist_env.cli as cli

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "cmd_info", interrupted)
    assert main(["info"]) == EXIT_INTERRUPTED
    assert "Traceback" not in capsys.readouterr().err

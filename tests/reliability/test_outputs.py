"""Output paths are checked before any work, and result files are written whole."""

import os

import pytest

from hoi_assist_env.cli import main
from hoi_assist_env.evaluation.files import write_atomic


@pytest.mark.parametrize("command", ["prediction", "anticipation"])
def test_a_bad_out_is_refused_before_the_folds_run(tmp_path, capsys, monkeypatch, small_dataset, command):
    import hoi_assist_env.evaluation.anticipation as anticipation
    import hoi_assist_env.evaluation.prediction as prediction

    for module, name in ((prediction, "benchmark_prediction"), (anticipation, "benchmark_anticipation")):
        monkeypatch.setattr(module, name, lambda *a, **k: pytest.fail("the benchmark ran"))
    a_file = tmp_path / "results.txt"
    a_file.write_text("a user's file")
    for out, message in (
        (a_file, "exists and is not a directory"),
        (a_file / "sub", "cannot write into --out"),
    ):
        args = [
            "benchmark",
            command,
            "--predictor",
            "markov",
            "--data",
            str(small_dataset.path),
            "--out",
            str(out),
        ]
        assert main(args) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and "\n" not in err, err
    assert a_file.read_text() == "a user's file"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_a_read_only_out_is_refused(tmp_path, capsys, small_dataset):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    args = [
        "benchmark",
        "prediction",
        "--predictor",
        "markov",
        "--data",
        str(small_dataset.path),
        "--out",
        str(locked),
    ]
    assert main(args) == 2
    assert "cannot write into --out" in capsys.readouterr().err


def test_fetch_benchmark_checks_its_out_first(tmp_path, capsys, monkeypatch):
    import hoi_assist_env.evaluation.fetch as fetch

    monkeypatch.setattr(fetch, "benchmark_fetch", lambda *a, **k: pytest.fail("the trials ran"))
    a_file = tmp_path / "f"
    a_file.write_text("x")
    assert main(["benchmark", "fetch", "--trials", "1", "--out", str(a_file)]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err


def test_write_atomic_replaces_whole_files_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "results.json"
    target.write_text("old")
    write_atomic(target, '{"new": 1}')
    assert target.read_text() == '{"new": 1}'
    write_atomic(target, b"bytes")
    assert target.read_bytes() == b"bytes" and sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]

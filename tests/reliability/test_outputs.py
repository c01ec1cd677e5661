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


def test_a_full_disk_keeps_the_old_file_and_exits_1(tmp_path, capsys, monkeypatch):
    import errno
    from pathlib import Path

    import hoi_assist_env.evaluation.scenarios as scenarios

    target = tmp_path / "results.json"
    target.write_text("old")
    real_write = Path.write_bytes

    def disk_full(self, data):
        real_write(self, data[: len(data) // 2])  # half of it reached the disk
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_bytes", disk_full)
    with pytest.raises(OSError, match="No space left"):
        write_atomic(target, "new " * 1000)
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]
    # the same at the end of a command's work: one line, exit 1 (the work failed), the old file kept
    monkeypatch.setattr(scenarios, "scenario_statistics", lambda *a, **k: {"episodes": 1})
    monkeypatch.setattr(scenarios, "format_statistics", lambda stats: "statistics")
    assert main(["scenarios", "--episodes", "1", "--out", str(target)]) == 1
    err = capsys.readouterr().err.strip()
    assert err == f"error: cannot write {target}: No space left on device" and target.read_text() == "old"

"""`dataset --overwrite` builds the new dataset beside the old one and swaps at the end: an
interruption leaves the old one, a user's file is never deleted, a refused run leaves nothing."""

import pytest

import hoi_assist_env.data.generate as generate
from hoi_assist_env.data import generate_dataset, load_dataset
from hoi_assist_env.data.storage import DatasetError

SMALL = dict(subjects=1, episodes_per_subject=2, n_activities=1, progress=False)


@pytest.fixture
def old(tmp_path):
    return generate_dataset(tmp_path / "ds", seed=1, **SMALL)


def _leftovers(parent):
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


def test_an_interrupted_overwrite_leaves_the_old_dataset(old, monkeypatch):
    before = load_dataset(old).metadata["seed"]
    calls = []
    real = generate.record_episode

    def interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    monkeypatch.setattr(generate, "record_episode", interrupted)
    with pytest.raises(KeyboardInterrupt):
        generate_dataset(old, seed=2, overwrite=True, **SMALL)
    assert load_dataset(old).metadata["seed"] == before and len(load_dataset(old).episodes) == 2
    assert _leftovers(old.parent) == [], "the partial build was removed"
    monkeypatch.undo()
    generate_dataset(old, seed=2, overwrite=True, **SMALL)  # and a rerun is not blocked
    assert load_dataset(old).metadata["seed"] == 2 and _leftovers(old.parent) == []


def test_a_user_s_file_blocks_the_overwrite_and_is_kept(old):
    (old / "notes.txt").write_text("mine")
    (old / "episodes" / "extra").mkdir()
    with pytest.raises(DatasetError, match=r"files the dataset did not write \(episodes/extra, notes.txt\)"):
        generate_dataset(old, seed=2, overwrite=True, **SMALL)
    assert (old / "notes.txt").read_text() == "mine" and len(load_dataset(old).episodes) == 2


def test_a_refused_run_leaves_no_directory(tmp_path):
    with pytest.raises(ValueError, match="n_activities must be a positive integer"):
        generate_dataset(tmp_path / "new", subjects=1, episodes_per_subject=1, n_activities=0, progress=False)
    assert not (tmp_path / "new").exists() and _leftovers(tmp_path) == []


def test_sigint_during_the_dataset_command_ends_cleanly(tmp_path, capsys, monkeypatch):
    from hoi_assist_env.cli import main

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(generate, "record_episode", interrupted)
    out = tmp_path / "ds"
    assert main(["dataset", "--out", str(out), "--subjects", "1", "--episodes-per-subject", "1"]) == 130
    assert "interrupted: nothing was written" in capsys.readouterr().err
    assert not out.exists() and _leftovers(tmp_path) == []

"""The assistance benchmark's runner: paired rows, processes, Ray, resume, failures (teleport double)."""

import json

import pytest

from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.evaluation.assist_results import format_errors
from hoi_assist_env.evaluation.assist_run import benchmark_assist
from hoi_assist_env.predictors import make_predictor
from tests.envs.doubles import TeleportController, crashing_factory, dying_factory, teleport_factory

CONFIG = AssistConfig(scenario="v0", max_episode_seconds=20.0)  # short: the runner, not the scenario


@pytest.fixture(scope="module")
def checkpoints(small_dataset, tmp_path_factory):
    """The learning baselines fitted once on the small dataset (no on-the-fly training here)."""
    folder = tmp_path_factory.mktemp("checkpoints")
    out = {}
    for name, options in (("reactive", {"iterations": 30}), ("prior", {})):
        model = make_predictor(name, **options)
        model.fit(small_dataset.episodes)
        model.save(folder / name)
        out[name] = folder / f"{name}.npz"
    return out


def _run(out, checkpoints, episodes=3, factory=teleport_factory, **kw):
    return benchmark_assist(
        out,
        ["oracle"],
        episodes=episodes,
        config=CONFIG,
        checkpoints=checkpoints,
        progress=False,
        figures=False,
        scenario_statistics=False,
        env_options={"controller_factory": factory},
        **kw,
    )


def _episodes(results):
    """Every row's episodes without the wall-clock timing."""
    return {
        name: [{k: v for k, v in e.items() if k != "wall_s"} for e in row["per_episode"]]
        for name, row in results["rows"].items()
    }


def test_rows_are_paired_and_processes_give_the_same_results(tmp_path, checkpoints):
    one = _run(tmp_path / "one", checkpoints)
    assert one["row_names"] == ["oracle", "reactive", "fetch_all", "prior"] and one["complete"]
    for row in one["rows"].values():
        assert [(e["subject_id"], e["seed"]) for e in row["per_episode"]] == [
            (e["subject_id"], e["seed"]) for e in one["rows"]["oracle"]["per_episode"]
        ], "every row ran the same episodes"
    paired = one["paired"]["oracle"]["reactive"]
    assert paired["n"] == 3 and paired["mean"] < 0, "the oracle's early requests beat the human's asks"
    two = _run(tmp_path / "two", checkpoints, workers=2)
    assert _episodes(two) == _episodes(one)
    assert two["paired"] == one["paired"]
    written = json.loads((tmp_path / "two" / "results.json").read_text())
    assert written["timing"]["workers"] == 2 and written["rows"]["fetch_all"]["blind"]


class _Interrupt(TeleportController):
    def step(self, frame=None):
        if self.world.subject.subject_id == 3:
            raise KeyboardInterrupt
        return super().step(frame)


def test_an_interrupted_run_keeps_its_episodes_and_resume_completes_it(tmp_path, checkpoints):
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        _run(out, checkpoints, factory=lambda world, config: _Interrupt(world))
    kept = sorted(p.name for p in (out / "episodes").glob("*/e*.json"))
    assert len(kept) == 8, "episodes 0 and 1 of all four rows were written before the interruption"
    with pytest.raises(ValueError, match="--resume to complete it"):
        _run(out, checkpoints)
    resumed = benchmark_assist(
        out,
        resume=True,
        progress=False,
        figures=False,
        scenario_statistics=False,
        env_options={"controller_factory": teleport_factory},
    )
    assert resumed["complete"] and resumed["timing"]["episodes_run"] == 4
    fresh = _run(tmp_path / "fresh", checkpoints)
    assert _episodes(resumed) == _episodes(fresh)


def test_resume_adds_rows_paired_with_the_run_s_episodes(tmp_path, checkpoints, small_dataset):
    out = tmp_path / "run"
    first = _run(out, checkpoints, episodes=2)
    markov = make_predictor("markov", iterations=30)
    markov.fit(small_dataset.episodes)
    markov.save(tmp_path / "markov")
    added = benchmark_assist(
        out,
        ["markov"],
        resume=True,
        checkpoints={"markov": tmp_path / "markov.npz"},
        progress=False,
        figures=False,
        scenario_statistics=False,
        env_options={"controller_factory": teleport_factory},
    )
    assert added["row_names"] == ["oracle", "markov", "reactive", "fetch_all", "prior"]
    assert added["timing"]["episodes_run"] == 2, "only the new row's episodes ran"
    assert [t["episodes_run"] for t in added["timing"]["earlier"]] == [8], "the first part's timing is kept"
    assert added["timing"]["earlier"][0]["measured_utc"] == first["measured_utc"]
    assert added["timing"]["earlier"][0]["machine"] == first["machine"]
    assert json.loads((out / "run.json").read_text())["row_names"] == added["row_names"]
    for name in first["row_names"]:
        assert _episodes(added)[name] == _episodes(first)[name]
    seeds = {name: [e["seed"] for e in row["per_episode"]] for name, row in added["rows"].items()}
    assert seeds["markov"] == seeds["oracle"] and len(seeds["markov"]) == 2
    assert added["paired"]["markov"]["reactive"]["n"] == 2
    together = benchmark_assist(
        tmp_path / "together",
        ["oracle", "markov"],
        episodes=2,
        config=CONFIG,
        checkpoints={**checkpoints, "markov": tmp_path / "markov.npz"},
        progress=False,
        figures=False,
        scenario_statistics=False,
        env_options={"controller_factory": teleport_factory},
    )
    assert _episodes(added) == _episodes(together)


def test_a_failed_episode_is_reported_with_its_seed_never_dropped(tmp_path, checkpoints):
    results = _run(tmp_path / "run", checkpoints, factory=crashing_factory)
    assert not results["complete"]
    failed = {(e["task"]["row"], e["task"]["index"], e["task"]["seed"]) for e in results["errors"]}
    assert failed == {(row, 1, 1) for row in results["row_names"]}, "episode 1 is subject 2's"
    line = format_errors(results["errors"])[0]
    assert "episode 1 (subject 2, seed 1)" in line and "controller double failed on purpose" in line
    assert all(row["episodes"] == 2 for row in results["rows"].values())
    assert results["paired"]["oracle"]["reactive"]["n"] == 2, "pairs over the episodes both rows ran"


@pytest.mark.slow
def test_a_dead_worker_process_is_reported_too(tmp_path, checkpoints):
    results = _run(tmp_path / "run", checkpoints, factory=dying_factory, workers=2)
    died = [e for e in results["errors"] if "died" in e["error"]]
    assert {(e["task"]["row"], e["task"]["seed"]) for e in died} == {(row, 1) for row in results["row_names"]}
    assert all(row["episodes"] == 2 for row in results["rows"].values())


def test_bad_settings_are_refused_before_anything_runs(tmp_path, checkpoints):
    with pytest.raises(ValueError, match="workers must be a positive integer"):
        _run(tmp_path / "a", checkpoints, workers=0)
    with pytest.raises(ValueError, match="unknown policy 'fetch_some'; available policies"):
        benchmark_assist(tmp_path / "b", policies=["fetch_some"], config=CONFIG, progress=False)
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "mine.txt").write_text("a user's file")
    with pytest.raises(ValueError, match="is not empty"):
        _run(tmp_path / "c", checkpoints)
    assert (tmp_path / "c" / "mine.txt").read_text() == "a user's file"
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


def test_ray_tasks_give_the_same_results(tmp_path, checkpoints):
    ray = pytest.importorskip("ray")
    from pathlib import Path

    root = str(Path(__file__).resolve().parents[2])
    ray.init(num_cpus=2, include_dashboard=False, runtime_env={"env_vars": {"PYTHONPATH": root}})
    try:
        by_ray = _run(tmp_path / "ray", checkpoints, episodes=2, ray_address="auto")
    finally:
        ray.shutdown()
    local = _run(tmp_path / "local", checkpoints, episodes=2)
    assert by_ray["complete"] and by_ray["timing"]["ray"] == "auto"
    assert _episodes(by_ray) == _episodes(local)


def test_a_labelled_row_runs_one_predictor_under_options_of_its_own(tmp_path, checkpoints, small_dataset):
    from hoi_assist_env.evaluation.assistance import RowSpec, policy_from_spec, row_predictor

    markov = make_predictor("markov", iterations=30)
    markov.fit(small_dataset.episodes)
    markov.save(tmp_path / "markov")
    saved = tmp_path / "markov.npz"
    results = benchmark_assist(
        tmp_path / "run",
        ["markov", "markov-eager"],
        episodes=2,
        config=CONFIG,
        checkpoints={**checkpoints, "markov": saved, "markov-eager": saved},
        options={"markov-eager": {"commit_threshold": 0.05}},
        progress=False,
        figures=False,
        scenario_statistics=False,
        env_options={"controller_factory": teleport_factory},
    )
    assert results["row_names"] == ["markov", "markov-eager", "reactive", "fetch_all", "prior"]
    rows = results["rows"]
    assert rows["markov-eager"]["config"] == {"commit_threshold": 0.05} and rows["markov"]["config"] == {}
    assert [e["seed"] for e in rows["markov-eager"]["per_episode"]] == [
        e["seed"] for e in rows["markov"]["per_episode"]
    ]
    assert results["paired"]["markov-eager"]["reactive"]["n"] == 2
    policy = policy_from_spec(RowSpec("markov-eager", "predictor", {"commit_threshold": 0.05}))
    assert policy.predictor.name == "markov" and policy.predictor.commit_threshold == 0.05
    assert row_predictor("gwr-next_links") == "gwr"
    with pytest.raises(ValueError, match=r"unknown predictor 'crystal-ball'.*NAME-LABEL"):
        row_predictor("crystal-ball")
    with pytest.raises(ValueError, match=r"unknown predictor 'markov-'"):
        row_predictor("markov-")

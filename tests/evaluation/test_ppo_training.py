"""The PPO baseline: a short training run (subprocess envs) and its row in the assistance benchmark."""

import csv
import json

import pytest

from hoi_assist_env.envs.agent import AgentSetup
from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.evaluation.assistance import check_rows, row_names
from hoi_assist_env.evaluation.runner import benchmark_assist
from hoi_assist_env.predictors import make_predictor
from tests.envs.doubles import teleport_factory

pytest.importorskip("stable_baselines3", reason="the rl extra is not installed")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """64 decisions of PPO over two spawned env copies, on 5 s episodes (about 12 episodes)."""
    from hoi_assist_env.evaluation.ppo_training import PPOSettings, train_ppo

    out = tmp_path_factory.mktemp("ppo")
    meta = train_ppo(
        out,
        AgentSetup(max_episode_seconds=5.0),
        total_steps=64,
        envs=2,
        seed=1,
        max_hours=None,
        settings=PPOSettings(n_steps=16, batch_size=16, n_epochs=1),
        progress=False,
    )
    return out, meta


@pytest.mark.slow
def test_training_writes_the_agent_its_logs_and_its_learning_curve(trained):
    out, meta = trained
    for name in ("ppo.zip", "ppo.json", "episodes.csv", "learning_curve.png"):
        assert (out / name).is_file(), name
    assert list((out / "tensorboard").rglob("events.out.tfevents.*")), "TensorBoard logs"
    t = meta["training"]
    assert t["env_steps"] == 64 and t["envs"] == 2 and t["stopped_by"] == "total_steps"
    assert json.loads((out / "ppo.json").read_text())["setup"]["max_episode_seconds"] == 5.0
    with open(out / "episodes.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == t["episodes"] == 6, "5 s episodes of 10 decisions: 3 on each copy"
    assert all(float(r["human_wait_s"]) >= 0 for r in rows)
    assert [int(r["env_steps"]) for r in rows] == sorted(int(r["env_steps"]) for r in rows)


@pytest.mark.slow
def test_the_trained_agent_is_a_paired_row_of_the_assistance_benchmark(trained, tmp_path, small_dataset):
    out, _ = trained
    baselines = {}
    for name, options in (("reactive", {"iterations": 30}), ("prior", {})):
        model = make_predictor(name, **options)  # fitted here: no on-the-fly training
        model.fit(small_dataset.episodes)
        model.save(tmp_path / name)
        baselines[name] = tmp_path / f"{name}.npz"
    results = benchmark_assist(
        tmp_path / "run",
        policies=["ppo"],
        episodes=2,
        config=AssistConfig(scenario="v1", max_episode_seconds=10.0),
        checkpoints={"ppo": out, **baselines},
        progress=False,
        figures=False,
        scenario_statistics=False,
        env_options={"controller_factory": teleport_factory},
    )
    assert results["row_names"] == ["ppo", "reactive", "fetch_all", "prior"] and results["complete"]
    seeds = {name: [e["seed"] for e in row["per_episode"]] for name, row in results["rows"].items()}
    assert seeds["ppo"] == seeds["reactive"] and len(seeds["ppo"]) == 2
    assert results["paired"]["ppo"]["reactive"]["n"] == 2
    saved = json.loads((tmp_path / "run" / "checkpoints" / "ppo" / "row.json").read_text())
    assert saved["training"]["env_steps"] == 64 and saved["kind"] == "policy"
    with pytest.raises(ValueError, match="learned on HOIAssist-v1 'daily'; the benchmark runs .*'lab'"):
        benchmark_assist(
            tmp_path / "lab",
            policies=["ppo"],
            episodes=1,
            config=AssistConfig(scenario="v1", activity_set="lab"),
            checkpoints={"ppo": out, **baselines},
            progress=False,
        )
    assert not (tmp_path / "lab").exists(), "refused before anything was written"


def test_the_ppo_row_needs_a_checkpoint_and_is_no_default_row(tmp_path):
    assert "ppo" not in row_names()
    with pytest.raises(ValueError, match=r"policy 'ppo' plays a trained agent: give its checkpoint"):
        check_rows(["ppo"])
    with pytest.raises(ValueError, match="holds no trained PPO agent"):
        check_rows(["ppo"], {"ppo": tmp_path})
    with pytest.raises(ValueError, match="fetch_all is a policy, not a predictor: it takes no checkpoint"):
        check_rows(["fetch_all"], {"fetch_all": tmp_path})
    with pytest.raises(ValueError, match=r"unknown policy 'dqn'; available policies: \['fetch_all', 'ppo'\]"):
        row_names(policies=["dqn"])

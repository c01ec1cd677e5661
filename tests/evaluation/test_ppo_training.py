"""The PPO baseline: a short training run (subprocess envs) and its row in the assistance benchmark."""

import csv
import json

import pytest

from hoi_assist_env.envs.agent import AgentSetup
from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.evaluation.assist_run import benchmark_assist
from hoi_assist_env.evaluation.assistance import check_rows, row_names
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
        policies=["ppo", "ppo-again"],
        episodes=2,
        config=AssistConfig(scenario="v1", max_episode_seconds=10.0),
        checkpoints={"ppo": out, "ppo-again": out, **baselines},
        progress=False,
        figures=False,
        scenario_statistics=False,
        env_options={"controller_factory": teleport_factory},
    )
    assert results["row_names"] == ["ppo", "ppo-again", "reactive", "fetch_all", "prior"]
    assert results["complete"]
    seeds = {name: [e["seed"] for e in row["per_episode"]] for name, row in results["rows"].items()}
    assert seeds["ppo"] == seeds["reactive"] == seeds["ppo-again"] and len(seeds["ppo"]) == 2
    waits = {n: [e["human_wait_s"] for e in results["rows"][n]["per_episode"]] for n in ("ppo", "ppo-again")}
    assert waits["ppo"] == waits["ppo-again"], "a labelled row plays its own checkpoint: here the same agent"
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
    assert row_names(policies=["ppo-markov"])[0] == "ppo-markov"
    for bad in ("ppo-", "ppo-a/b", "fetch_all-x", "dqn-x"):  # a label only for a trained agent
        with pytest.raises(ValueError, match=f"unknown policy '{bad}'.*ppo-LABEL"):
            row_names(policies=[bad])
    with pytest.raises(ValueError, match=r"policy 'ppo-markov' plays a trained agent: give its checkpoint"):
        check_rows(["ppo-markov"])


def _episode_rows(folder):
    with open(folder / "episodes.csv", newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.slow
def test_a_training_cut_off_resumes_from_its_last_save(tmp_path):
    """A training killed (SIGKILL) after a periodic save continues from it; both limits count over
    all parts, the episodes logged after the save are dropped and the numbering continues."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from hoi_assist_env.evaluation.ppo_training import resume_ppo

    out = tmp_path / "agent"
    script = (
        "import hoi_assist_env.viz.gl\n"
        "from hoi_assist_env.envs.agent import AgentSetup\n"
        "from hoi_assist_env.evaluation.ppo_training import PPOSettings, train_ppo\n"
        f"train_ppo({str(out)!r}, AgentSetup(max_episode_seconds=5.0), total_steps=10**6, envs=1, "
        "max_hours=None, settings=PPOSettings(n_steps=16, batch_size=16, n_epochs=1), progress=False, "
        "save_every_s=0.5)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            meta_file = out / "ppo.json"
            if meta_file.is_file() and json.loads(meta_file.read_text())["training"]["env_steps"] >= 32:
                break
            assert proc.poll() is None, "the training ended on its own"
            time.sleep(0.2)
        else:
            pytest.fail("no periodic save within 240 s")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    saved = json.loads((out / "ppo.json").read_text())["training"]
    assert saved["stopped_by"] == "cut off (saved while training)"
    done = saved["env_steps"]
    meta = resume_ppo(out, total_steps=done + 32, envs=1, save_every_s=None)
    t = meta["training"]
    assert t["env_steps"] == done + 32 and t["stopped_by"] == "total_steps"
    assert [p["part"] for p in t["parts"]] == [0, 1] and t["parts"][1]["env_steps_at_start"] == done
    assert t["parts"][1]["episode_seeds_from"] != t["parts"][0]["episode_seeds_from"]
    rows = _episode_rows(out)
    assert [int(r["episode"]) for r in rows] == list(range(len(rows))) == list(range(t["episodes"]))
    steps = [int(r["env_steps"]) for r in rows]
    assert steps == sorted(steps) and steps[-1] <= done + 32
    assert sum(s > done for s in steps) >= 2, "the resumed part logged its own episodes"
    with pytest.raises(ValueError, match="nothing to resume"):
        resume_ppo(out, save_every_s=None)


def test_resume_and_a_second_training_in_one_folder_are_refused(tmp_path):
    from hoi_assist_env.evaluation.ppo_training import resume_ppo, train_ppo

    with pytest.raises(ValueError, match="holds no training to resume"):
        resume_ppo(tmp_path)
    (tmp_path / "ppo.json").write_text("{}")
    with pytest.raises(ValueError, match="already holds a trained agent: resume it"):
        train_ppo(tmp_path, AgentSetup(), total_steps=8)
    with pytest.raises(ValueError, match="not a resumable training's metadata"):
        resume_ppo(tmp_path)
    with pytest.raises(ValueError, match="save_every_s must be a positive number"):
        train_ppo(tmp_path / "new", AgentSetup(), total_steps=8, save_every_s=0.0)

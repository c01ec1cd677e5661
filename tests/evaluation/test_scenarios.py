"""Scenario statistics: nominal timelines, need times, routine entropy, the ``scenarios`` command."""

import copy
import json

import numpy as np
import pytest

from hoi_assist_env.cli import main
from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.envs.hoi_assist import episode_seed
from hoi_assist_env.envs.scenario import v1_scenario
from hoi_assist_env.evaluation.scenarios import (
    benchmark_scenarios,
    first_needs,
    need_times,
    nominal_timeline,
    scenario_statistics,
)
from hoi_assist_env.human.subjects import subject_profile
from hoi_assist_env.vocabulary import label_id

L = label_id


def _short_scenario():
    """Subject 2: a call, then the can poured into the mug (both away), then the mug again."""
    script = [0, L("pick_up", "phone"), L("talk", "phone"), 0, L("pick_up", "can"), L("pour_into_mug", "can")]
    script += [0, L("pick_up", "mug"), L("drink", "mug")]
    return v1_scenario(np.random.default_rng(1), subject_profile(2), "daily", script, ["can", "mug"])


def test_the_kinematic_timeline_equals_the_physical_one_and_gives_the_need_times():
    scenario = _short_scenario()
    rng = np.random.default_rng(5)
    kinematic = nominal_timeline(scenario, copy.deepcopy(rng))
    physical = nominal_timeline(scenario, copy.deepcopy(rng), physics=True)
    assert np.array_equal(kinematic, physical)
    assert kinematic.shape == (len(scenario.script) + 1,) and np.all(np.diff(kinematic) > 0)
    needs = first_needs(scenario, kinematic)
    can_start, pour_start = kinematic[4], kinematic[5]
    assert needs == [("can", pytest.approx(can_start)), ("mug", pytest.approx(pour_start))]
    assert need_times(needs) == pytest.approx([can_start, pour_start - can_start])
    assert can_start > 15.0, "the call (20-60 s for subject 2) comes first"


def test_benchmark_scenarios_are_the_episodes_the_env_plays():
    from hoi_assist_env.envs import HOIAssistEnv
    from tests.envs.doubles import teleport_factory

    config = AssistConfig(scenario="v1")
    (scenario, _), (second, _) = benchmark_scenarios(2, 7, config)
    env = HOIAssistEnv(
        scenario="v1", controller_factory=teleport_factory, object_appearance=False, privileged_info=True
    )
    _, info = env.reset(seed=8, options={"subject": 2})
    assert info["episode_seed"] == episode_seed(8)
    assert info["truth"]["script"] == list(second.script) and info["truth"]["away"] == list(second.away)
    assert scenario.subject_id == 1 and second.subject_id == 2
    env.close()


def test_statistics_and_the_scenarios_command(tmp_path, capsys):
    stats = scenario_statistics(AssistConfig(scenario="v1"), episodes=2, seed=0, entropy_scripts=200)
    assert stats["need_time_s"]["n"] == sum(len(e["need_times_s"]) for e in stats["per_episode"])
    assert set(stats["entropy"]) == {"1", "2", "3", "4", "5", "6"}
    assert 0 <= stats["share_before_one_fetch"] <= 1
    with pytest.raises(ValueError, match="fetch_time_s"):
        scenario_statistics(AssistConfig(), episodes=1, fetch_time_s=0.0)
    out = tmp_path / "s.json"
    assert main(["scenarios", "--episodes", "2", "--quiet", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "need time [s]" in printed and "routine entropy" in printed
    assert json.loads(out.read_text())["episodes"] == 2
    assert main(["scenarios", "--scenario", "v7"]) == 2
    assert "unknown scenario 'v7'; valid: v0, v1" in capsys.readouterr().err

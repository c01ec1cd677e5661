"""Fetches made one after another in one episode: a fetch must not depend on what came before."""

import pytest

from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.envs.policy import robot_free
from hoi_assist_env.envs.spaces import NO_FETCH, encode_fetch
from hoi_assist_env.evaluation.assistance import make_env, run_assist_episode


class FetchInTurn:
    """Asks for each object in turn, each once the robot is free (a test policy)."""

    name = "fetch_in_turn"
    privileged = False
    last_prediction = None

    def __init__(self, objects: list[str]) -> None:
        self.objects = objects

    def reset(self, info: dict) -> None:
        self.todo = list(self.objects)
        self.wait = 0

    def act(self, obs: dict, info: dict) -> int:
        self.wait -= 1
        if self.todo and self.wait <= 0 and robot_free(obs):
            self.wait = 30
            return encode_fetch(self.todo.pop(0))
        return NO_FETCH


@pytest.mark.slow
def test_a_fetch_after_a_delivery_is_not_dragged_by_the_other_arm():
    """HOIAssist-v1 `daily`, seed 33: after the mug's delivery the retreat leaves the l arm at its
    joint limits, short of its tuck pose. During the biscuit box's pre-grasp (r arm, the base free)
    that arm's tuck target, moving with the base, dragged the base 0.5 m and the reach failed;
    an empty other arm now keeps its pose relative to the base there (``PreGrasp``)."""
    policy = FetchInTurn(["mug", "biscuit_box"])
    env = make_env(AssistConfig(scenario="v1", activity_set="daily", max_episode_seconds=80.0), policy)
    seen: list = []

    def on_step(env, obs, info, policy):
        seen[:] = list(env.session.controller.events)

    run_assist_episode(env, policy, seed=33, subject=4, on_step=on_step)
    delivered = [e.object for e in seen if e.kind == "delivered"]
    failures = [(e.object, e.detail) for e in seen if e.kind == "failed"]
    assert delivered == ["mug", "biscuit_box"], (delivered, failures)
    assert not failures

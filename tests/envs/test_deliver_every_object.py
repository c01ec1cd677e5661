"""Every fetchable object of both activity sets, delivered end to end in HOIAssist-v1 (slow).

The physical controller, camera perception. Objects a script needs are asked for while the human
waits and the human then uses them (the test tube comes in its rack: once a request for it was
refused as an unknown label); distractors -- kitchen objects the script never needs -- are
requested by the agent while the human is busy, and count as wrong fetches.
"""

import numpy as np
import pytest

from hoi_assist_env.envs import NO_FETCH, HOIAssistEnv, encode_fetch
from hoi_assist_env.envs.hoi_assist import CONTROL_DT_S
from hoi_assist_env.envs.policy import PredictorPolicy
from hoi_assist_env.envs.scenario import KITCHEN, v1_scenario
from hoi_assist_env.human.grammar import IDLE
from hoi_assist_env.human.subjects import subject_profile
from hoi_assist_env.predictors import make_predictor
from hoi_assist_env.vocabulary import label_id
from hoi_assist_env.world.objects import FETCHED_FOR

L = label_id
#: An activity that needs each object, per set (the other objects it needs stay within reach).
USES = {
    "daily": {
        "mug": [L("pick_up", "mug"), L("drink", "mug")],
        "can": [L("pick_up", "can"), L("drink", "can")],
        "biscuit_box": [L("pick_up", "biscuit_box"), L("eat", "biscuit_box")],
    },
    "lab": {
        obj: [L("approach", a), L("lift", a), L("pour_into_cup", a), L("place", a), L("retreat", a)]
        for obj, a in (("bottle", "bottle"), ("cup", "bottle"))
    }
    | {"test_tube": [L(x, "test_tube") for x in ("approach", "lift", "check", "place", "retreat")]},
}
#: A long activity that needs nothing fetchable: keeps the human busy while a distractor comes.
BUSY = {"daily": [L("pick_up", "phone"), L("talk", "phone")], "lab": [L("work", "laptop")]}

CASES = [(s, o) for s in ("daily", "lab") for o in KITCHEN[s]]


def _script(activity_set: str, obj: str) -> list[int]:
    if obj in USES[activity_set]:
        return [IDLE, *USES[activity_set][obj]]
    return [IDLE, *BUSY[activity_set], IDLE, *BUSY[activity_set], IDLE, *BUSY[activity_set]]


@pytest.mark.slow
@pytest.mark.parametrize(("activity_set", "obj"), CASES)
def test_every_fetchable_object_is_delivered(activity_set, obj):
    subject = 1  # the longest calls and work sessions: a distractor arrives while they last
    needed = obj in USES[activity_set]
    script = _script(activity_set, obj)
    scenario = v1_scenario(
        np.random.default_rng(7), subject_profile(subject), activity_set, script, [obj] if needed else []
    )
    fetched = FETCHED_FOR.get(obj, obj)
    assert fetched in scenario.away and (fetched in scenario.distractors) != needed
    env = HOIAssistEnv(
        subject=subject,
        scenario="v1",
        activity_set=activity_set,
        object_appearance=False,
        privileged_info=True,
        decision_interval_s=CONTROL_DT_S,
    )
    obs, info = env.reset(seed=3, options={"scenario": scenario})
    oracle = PredictorPolicy(make_predictor("oracle"))
    oracle.reset(info)
    events = []
    action = encode_fetch(obj)  # distractors: the agent asks at once
    while True:
        obs, _, terminated, truncated, info = env.step(oracle.act(obs, info) if needed else action)
        action = NO_FETCH
        events += info["events"]
        if terminated or truncated or (not needed and info["scores"]["deliveries"]):
            break
    s = info["scores"]
    env.close()
    delivered = [e for e in events if e["kind"] == "delivered"]
    assert [e["object"] for e in delivered] == [fetched], events
    assert s["failed_fetches"] == 0 and s["human_contacts"] == 0, s
    assert s["wrong_fetches"] == (0 if needed else 1)
    if needed:
        assert terminated and not truncated, s  # the human waited, got it, and finished the activity
        assert s["waits"] >= 1 and s["delivery_margins_s"]

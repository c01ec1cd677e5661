"""The controller's IK below the control rate: solves every N control steps, the rates held in
between, a new solve at once when the motion changes kind; the rule for valid rates."""

import numpy as np
import pytest

from hoi_assist_env.evaluation.fetch import run_trial
from hoi_assist_env.robot import FetchDeliverController
from hoi_assist_env.timing import CONTROL_HZ, steps_per_update
from hoi_assist_env.vocabulary import label_id
from hoi_assist_env.world import build_world


@pytest.mark.parametrize(("rate", "steps"), [(30, 1), (15.0, 2), (10, 3), (7.5, 4), (6, 5), (1, 30)])
def test_a_rate_that_divides_the_control_rate_gives_its_steps_per_update(rate, steps):
    assert steps_per_update(rate) == steps


@pytest.mark.parametrize("rate", [0, -10, 20, 45, 12.5, float("nan"), True, "10"])
def test_any_other_rate_is_refused_naming_the_valid_ones(rate):
    with pytest.raises(ValueError, match=r"ik_rate_hz .*(30, 15, 10, 7\.5|positive number)"):
        steps_per_update(rate, "ik_rate_hz")


def test_the_controller_refuses_a_bad_ik_rate_before_building_anything():
    world = build_world(1, seed=0)
    with pytest.raises(ValueError, match="ik_rate_hz must be the control rate"):
        FetchDeliverController(world, ik_rate_hz=20.0)


def test_at_10_hz_the_ik_solves_once_per_three_steps_and_holds_its_rates_in_between():
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle", ik_rate_hz=10.0)
    assert controller.ik.dt == pytest.approx(3 / CONTROL_HZ)
    assert controller.request(label_id("pick_up", "can")).accepted
    body, idx = controller.body, world.index
    arm_cmds, solves_before, held_before = [], [], []
    for _ in range(240):  # 8 s: the drive to the can and the start of the reach
        solves_before.append(len(controller.ik.solve_times))
        held_before.append(body.ik_held)
        ctrl = controller.step()
        arm_cmds.append(np.concatenate([ctrl[idx.arm_actuators[s]] for s in ("r", "l")]))
        world.step(ctrl)
    solves = len(controller.ik.solve_times)
    assert solves + body.ik_held + body.ik_skipped == 240, "every step solves, holds or skips"
    assert body.ik_held > 0
    assert solves <= 240 / 3 + 40, "at most a third of the steps solve, but for changes of kind"
    # A held step sends the arms exactly the last solve's rates.
    new_solve = np.diff([*solves_before, solves]) > 0
    held = np.diff([*held_before, body.ik_held]) > 0
    checked = 0
    for k in range(1, 240):
        if held[k] and new_solve[k - 1]:
            np.testing.assert_array_equal(arm_cmds[k], arm_cmds[k - 1])
            checked += 1
    assert checked > 0


def test_the_default_rate_solves_on_every_step_it_does_not_skip():
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    assert controller.request(label_id("pick_up", "can")).accepted
    for _ in range(60):
        world.step(controller.step())
    assert controller.body.ik_held == 0
    assert len(controller.ik.solve_times) + controller.body.ik_skipped == 60


@pytest.mark.slow
def test_a_fetch_with_the_ik_at_10_hz_succeeds():
    record = run_trial(1, ik_rate_hz=10.0)  # the cup on the counter (tests/robot/test_each_object.py)
    assert record["success"], (record["failure"], record["events"])
    assert record["human_contacts"] == 0

import numpy as np
import pytest

from hoi_assist_env.envs.scenario import FETCH_CANDIDATES, needed_objects, sample_scenario
from hoi_assist_env.human.subjects import subject_profile
from hoi_assist_env.world import build_world


def test_scenarios_are_seeded_and_always_ask_for_help():
    profile = subject_profile(3)
    for activity_set in ("daily", "lab"):
        for seed in range(6):
            a = sample_scenario(np.random.default_rng(seed), profile, activity_set)
            b = sample_scenario(np.random.default_rng(seed), profile, activity_set)
            assert a == b
            assert a.away, "every episode has at least one object out of reach"
            assert set(a.away) <= set(FETCH_CANDIDATES[activity_set].values())
            assert set(a.needed) == set(needed_objects(a.script))


def test_away_objects_start_out_of_reach_and_apart():
    profile = subject_profile(1)
    world = build_world(1, randomize=False)
    for seed in range(8):
        scenario = sample_scenario(np.random.default_rng(seed), profile, "daily", p_away=1.0)
        world.reset()
        world.place_objects(scenario.layout)
        for name in scenario.away:
            assert not world.reach_zone.contains(world.object_position(name))
        for name in set(scenario.needed) - set(scenario.away) - {"phone"}:
            assert world.reach_zone.contains(world.object_position(name))
        positions = {n: world.object_position(n) for n in world.index.object_names}
        for name in scenario.away:
            same_surface = [
                n
                for n in positions
                if n not in (name, "phone", "test_tube") and abs(positions[n][2] - positions[name][2]) < 0.05
            ]
            for other in same_surface:
                assert np.linalg.norm(positions[name][:2] - positions[other][:2]) >= 0.15, (name, other)
        world.step(n_control_steps=15)
        assert not world.physics_warnings()


def test_away_objects_are_not_needed_by_the_first_activity_when_avoidable():
    from hoi_assist_env.envs.scenario import _first_activity

    profile = subject_profile(2)
    for seed in range(20):
        scenario = sample_scenario(np.random.default_rng(seed), profile, "daily")
        first = _first_activity(scenario.script)
        later = [o for o in scenario.needed if o in FETCH_CANDIDATES["daily"] and first[o] >= 1]
        if later:
            assert all(first[o] >= 1 for o in scenario.away), (seed, scenario.away, first)


@pytest.mark.parametrize(
    ("subject", "seed", "activity_set"), [(1, 0, "daily"), (3, 7, "daily"), (2, 5, "lab")]
)
def test_scenario_worlds_start_at_rest(subject, seed, activity_set):
    """Away objects keep footprint radii apart: nothing starts inside anything else."""
    scenario = sample_scenario(np.random.default_rng(seed), subject_profile(subject), activity_set)
    world = build_world(subject, layout=scenario.layout, seed=seed)
    start = {n: world.object_position(n).copy() for n in world.index.object_names}
    for _ in range(30):
        world.step(np.zeros(world.model.nu))
    moved = {n: float(np.linalg.norm(world.object_position(n) - start[n])) for n in start}
    assert max(moved.values()) < 0.005, moved

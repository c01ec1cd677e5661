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


# ---------------------------------------------------------------------------- scenario v1
def test_v1_scenarios_hold_distractors_and_a_needed_away_object():
    from hoi_assist_env.envs.scenario import KITCHEN, MIN_DISTRACTORS
    from hoi_assist_env.world.objects import FETCHED_FOR

    for activity_set in ("daily", "lab"):
        for subject in (1, 4):
            profile = subject_profile(subject)
            for seed in range(25):
                a = sample_scenario(np.random.default_rng(seed), profile, activity_set, scenario="v1")
                assert a == sample_scenario(np.random.default_rng(seed), profile, activity_set, scenario="v1")
                assert a.version == "v1" and dict(a.hold_s)
                activities = sum(1 for label in a.script if label == 0)
                assert 4 <= activities <= 8
                kitchen = {FETCHED_FOR.get(o, o) for o in KITCHEN[activity_set]}
                unneeded = {FETCHED_FOR.get(o, o) for o in KITCHEN[activity_set] if o not in a.needed}
                assert set(a.distractors) == unneeded and len(a.distractors) >= MIN_DISTRACTORS
                assert set(a.away) <= kitchen and set(a.distractors) <= set(a.away)
                assert set(a.away) - set(a.distractors), "at least one needed object starts away"


@pytest.mark.parametrize(
    ("subject", "seed", "activity_set"), [(1, 0, "daily"), (5, 3, "daily"), (2, 5, "lab"), (6, 1, "lab")]
)
def test_v1_worlds_start_at_rest_with_the_kitchen_full(subject, seed, activity_set):
    scenario = sample_scenario(
        np.random.default_rng(seed), subject_profile(subject), activity_set, scenario="v1"
    )
    world = build_world(subject, layout=scenario.layout, seed=seed)
    for name in scenario.away:
        assert not world.reach_zone.contains(world.object_position(name)), name
    for name in set(scenario.needed) - set(scenario.away) - {"phone", "test_tube"}:
        assert world.reach_zone.contains(world.object_position(name)), name
    start = {n: world.object_position(n).copy() for n in world.index.object_names}
    for _ in range(30):
        world.step(np.zeros(world.model.nu))
    moved = {n: float(np.linalg.norm(world.object_position(n) - start[n])) for n in start}
    assert max(moved.values()) < 0.005, moved
    assert not world.physics_warnings()


def test_v1_scenario_of_a_given_script_and_its_errors():
    from hoi_assist_env.envs.scenario import v1_scenario
    from hoi_assist_env.vocabulary import label_id

    profile = subject_profile(2)
    script = [0, label_id("pick_up", "can"), label_id("pour_into_mug", "can")]
    s = v1_scenario(np.random.default_rng(0), profile, "daily", script, ["mug"])
    assert s.away == ("biscuit_box", "bottle", "cup", "mug", "tube_rack")
    assert s.distractors == ("biscuit_box", "bottle", "cup", "tube_rack")
    with pytest.raises(ValueError, match="not objects of the 'daily' kitchen the script needs"):
        v1_scenario(np.random.default_rng(0), profile, "daily", script, ["bottle"])
    everything = [
        0,
        label_id("pick_up", "can"),
        label_id("pour_into_mug", "can"),
        0,
        label_id("pick_up", "biscuit_box"),
    ]
    with pytest.raises(ValueError, match="distractors"):
        v1_scenario(
            np.random.default_rng(0),
            profile,
            "daily",
            everything
            + [
                0,
                label_id("approach", "bottle"),
                label_id("lift", "bottle"),
                label_id("pour_into_cup", "bottle"),
            ],
            [],
        )


def test_unknown_scenario_is_refused_with_the_valid_ones():
    from hoi_assist_env.envs import AssistConfig, HOIAssistEnv

    with pytest.raises(ValueError, match=r"unknown scenario 'v2'; valid: \['v0', 'v1'\]"):
        sample_scenario(np.random.default_rng(0), subject_profile(1), scenario="v2")
    with pytest.raises(ValueError, match="unknown scenario"):
        AssistConfig(scenario="v2")
    with pytest.raises(ValueError, match="unknown scenario"):
        HOIAssistEnv(scenario="V1")


def test_scenario_defaults_follow_the_version():
    from hoi_assist_env.envs import AssistConfig

    assert AssistConfig().max_episode_seconds == 300.0 and AssistConfig().n_activities == 3
    v1 = AssistConfig(scenario="v1")
    assert v1.max_episode_seconds == 600.0 and v1.n_activities is None
    assert AssistConfig(scenario="v1", activity_set="lab").max_episode_seconds == 900.0
    assert AssistConfig(scenario="v1", max_episode_seconds=90.0, n_activities=5).n_activities == 5


def test_v1_kitchen_objects_take_one_slot_each():
    from hoi_assist_env.envs.scenario import KITCHEN_SLOTS, SLOT_JITTER_M, SLOT_SURFACES

    for activity_set in ("daily", "lab"):
        for seed in range(30):
            s = sample_scenario(
                np.random.default_rng(seed), subject_profile(1 + seed % 6), activity_set, scenario="v1"
            )
            used = []
            for name in s.away:
                p = s.layout.placements[name]
                slot = min(
                    KITCHEN_SLOTS, key=lambda k: (k[0] != p.surface, np.hypot(k[1] - p.dx, k[2] - p.dy))
                )
                assert (
                    slot[0] == p.surface and np.hypot(slot[1] - p.dx, slot[2] - p.dy) <= SLOT_JITTER_M * 1.5
                )
                assert p.surface in SLOT_SURFACES.get(name, ("counter",)), (name, p)
                used.append(slot)
            assert len(used) == len(set(used)), "one object per slot"

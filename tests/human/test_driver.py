"""The scripted human in the world: labels, durations, preconditions, grasps, waiting."""

import mujoco
import numpy as np
import pytest

from hoi_assist_env.data import record_episode, segments
from hoi_assist_env.human.driver import HumanDriver
from hoi_assist_env.human.subjects import DEFAULT_SUBJECTS, subject_profile
from hoi_assist_env.perception.noise import NoiseModel
from hoi_assist_env.vocabulary import LABELS, OBJECTS, label_id, label_of, wait_label
from hoi_assist_env.world import build_world, default_layout

#: Plausible segment durations (s) per action, after speed and timing noise.
DURATION_RANGES = {
    "idle": (0.05, 3.5),
    "pick_up": (0.4, 2.5),
    "drink": (2.5, 10.0),
    "talk": (3.5, 20.0),
    "eat": (1.5, 7.0),
    "pour_into_mug": (2.5, 10.0),
    "approach": (0.4, 2.0),
    "lift": (0.2, 1.5),
    "pour_into_cup": (1.5, 6.0),
    "pour_into_tube": (1.5, 6.0),
    "check": (1.5, 6.0),
    "place": (0.4, 2.0),
    "retreat": (0.3, 2.0),
    "work": (2.5, 13.0),
    "solve": (2.5, 13.0),
}
#: Segments whose object is in hand throughout, and those that end by putting it back.
HELD_THROUGHOUT = {"lift", "pour_into_cup", "pour_into_tube", "check"}
HELD_THEN_PUT_BACK = {"drink", "talk", "pour_into_mug"}


@pytest.fixture(scope="module")
def episodes():
    out = []
    for subject in DEFAULT_SUBJECTS:
        for activity_set in ("daily", "lab"):
            out.append(record_episode(subject, 0, 3, activity_set, 4, NoiseModel.clean()))
    return out


def test_labels_are_vocabulary_tuples_with_plausible_durations(episodes):
    for ep in episodes:
        assert np.all((ep.labels >= 0) & (ep.labels < len(LABELS)))
        for label, start, end in segments(ep.labels)[1:-1]:  # first and last may be cut
            action, _ = label_of(label)
            lo, hi = DURATION_RANGES[action]
            assert lo <= (end - start) / 30.0 <= hi, (ep.subject_id, action, (end - start) / 30.0)


def test_preconditions_hold_in_every_frame(episodes):
    """No drinking from a mug that is not in hand: the object of a using segment is held."""
    for ep in episodes:
        for label, start, end in segments(ep.labels):
            action, obj = label_of(label)
            if action in HELD_THROUGHOUT | HELD_THEN_PUT_BACK:
                in_hand = np.any(ep.held[start:end] == OBJECTS.index(obj), axis=1)
                assert in_hand[0], (ep.subject_id, action, obj, "not in hand when the segment starts")
                if action in HELD_THROUGHOUT:
                    assert np.all(in_hand), (ep.subject_id, action, obj)
                else:  # in hand until it is set down, never picked up again within the segment
                    released = np.argmin(in_hand) if not np.all(in_hand) else len(in_hand)
                    assert np.all(in_hand[:released]) and not np.any(in_hand[released:])
                    assert released > 0.6 * len(in_hand)


def test_drinking_and_eating_bring_the_hand_to_the_mouth(episodes):
    """Some frame of every drink / eat segment has a hand within 20 cm of the head joint."""
    head, hands = 0, (8, 5)  # SKELETON_SITES: head, ..., hand_l at 5, hand_r at 8
    checked = 0
    for ep in episodes:
        for label, start, end in segments(ep.labels):
            if label_of(label)[0] in ("drink", "eat"):
                sk = ep.skeleton_3d[start:end]
                closest = min(np.linalg.norm(sk[:, h] - sk[:, head], axis=1).min() for h in hands)
                assert closest < 0.20, (ep.subject_id, label_of(label), closest)
                checked += 1
    assert checked > 3


def test_the_script_is_played_in_order(episodes):
    for ep in episodes:
        played = [lab for lab, _, _ in segments(ep.labels) if label_of(lab)[0] != "wait"]
        merged = [lab for i, lab in enumerate(ep.script) if i == 0 or lab != ep.script[i - 1]]
        assert played == merged


@pytest.mark.parametrize("subject", [s.subject_id for s in DEFAULT_SUBJECTS])
def test_hands_reach_the_objects_at_each_grasp(subject):
    from hoi_assist_env.data.record import episode_generators
    from hoi_assist_env.human.grammar import sample_script
    from hoi_assist_env.world.layout import table_layout

    profile = subject_profile(subject)
    errors = []
    for activity_set in ("daily", "lab"):
        world_seed, script_rng, motion_rng, _ = episode_generators(5, subject, 0)
        world = build_world(profile.body, layout=table_layout(activity_set), seed=world_seed % 2**31)
        driver = HumanDriver(
            world, profile, sample_script(script_rng, profile.habits, activity_set, 4), motion_rng
        )
        for _ in range(30 * 120):
            if driver.done:
                break
            driver.step()
            world.step()
        assert driver.done, f"the {activity_set} script did not finish (waiting for {driver.waiting_for})"
        errors += driver.grasps
    assert errors, "the scripts grasp something"
    worst = max(errors, key=lambda e: e[2])
    assert worst[2] < 0.02, f"hand {worst[2] * 100:.1f} cm from the {worst[1]} at its grasp"


def test_waits_exactly_while_the_object_is_out_of_reach():
    profile = subject_profile(1)
    world = build_world(profile.body, layout=default_layout(), randomize=False)  # the can is on the counter
    script = [label_id("idle", None), label_id("pick_up", "can"), label_id("drink", "can")]
    driver = HumanDriver(world, profile, script, np.random.default_rng(0))
    labels, arrive = [], 150
    while not driver.done and len(labels) < 900:
        if len(labels) == arrive:  # the object is delivered into the reach zone
            adr = world.index.object_qpos["can"]
            world.data.qpos[adr : adr + 3] = world.reach_zone.centre + [0.0, 0.15, 0.001]
            world.data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
            world.wake(world.index.object_body["can"])
            mujoco.mj_forward(world.model, world.data)
        labels.append(driver.step())
        world.step()
    labels = np.array(labels)
    wait = labels == wait_label("can")
    first_wait = int(np.argmax(wait))
    assert first_wait > 0 and np.all(wait[first_wait:arrive]) and not np.any(wait[arrive:])
    assert labels[arrive] == label_id("pick_up", "can"), "it resumes at once"
    assert label_id("drink", "can") in labels[arrive:]
    assert np.all(labels[:first_wait] == label_id("idle", None))
    # While waiting the human looks toward the can: the neck turns.
    assert driver.done


def test_missing_object_in_hand_is_a_precondition_error():
    profile = subject_profile(1)
    world = build_world(profile.body, randomize=False)
    with pytest.raises(RuntimeError, match="not in hand"):
        driver = HumanDriver(world, profile, [label_id("drink", "mug")], np.random.default_rng(0))
        driver.step()


def test_subjects_move_measurably_differently(episodes):
    daily = {ep.subject_id: ep for ep in episodes if ep.activity_set == "daily"}
    widths = {
        s: np.linalg.norm(ep.skeleton_3d[:, 3] - ep.skeleton_3d[:, 6], axis=1).mean()
        for s, ep in daily.items()
    }
    assert widths[6] - widths[1] > 0.05  # shoulder width follows height
    picks = {}
    for s, ep in daily.items():
        picks[s] = [e - st for lab, st, e in ep.segments() if label_of(lab)[0] == "pick_up"]
    assert np.mean(picks[5]) > np.mean(picks[1])  # subject 5 is the slowest mover


@pytest.mark.parametrize(
    ("activity_set", "obj", "script"),
    [
        ("daily", "mug", [("idle", None), ("pick_up", "mug"), ("drink", "mug")]),
        ("daily", "phone", [("idle", None), ("pick_up", "phone"), ("talk", "phone")]),
        (
            "lab",
            "test_tube",
            [
                ("idle", None),
                ("approach", "test_tube"),
                ("lift", "test_tube"),
                ("check", "test_tube"),
                ("place", "test_tube"),
                ("retreat", "test_tube"),
            ],
        ),
    ],
)
def test_carried_objects_follow_the_hand_and_are_put_back(activity_set, obj, script):
    """What renders and collides (the geoms) moves with the hand; afterwards it rests upright in reach."""
    from hoi_assist_env.world.layout import table_layout

    profile = subject_profile(2)
    world = build_world(profile.body, layout=table_layout(activity_set), seed=2)
    driver = HumanDriver(world, profile, [label_id(*p) for p in script], np.random.default_rng(2))
    geom = world.model.geom(f"{obj}_body").id
    start = world.data.geom_xpos[geom].copy()
    highest, carried = 0.0, 0
    while not driver.done:
        driver.step()
        world.step()
        side = driver.hands.side_holding(obj)
        if side is not None:
            hand = world.data.site_xpos[world.index.site(f"human_grasp_{side}")]
            assert np.linalg.norm(world.data.geom_xpos[geom] - hand) < 0.09
            carried += 1
        highest = max(highest, world.data.geom_xpos[geom][2] - start[2])
    assert carried > 30 and highest > 0.10
    for _ in range(30):
        world.step()
    body = world.index.object_body[obj]
    assert world.reach_zone.contains(world.data.xpos[body])
    assert world.data.xmat[body].reshape(3, 3)[2, 2] > 0.95, "upright again"
    assert world.physics_warnings() == {}


@pytest.mark.parametrize("near", [False, True])
def test_a_waiting_human_turns_the_waist_only_toward_a_far_object(near):
    """Looking around for a far object turns the waist; watching one that is near (in the
    robot's hand at the table) turns the head alone, so the hands stay where they rest."""
    profile = subject_profile(1)
    world = build_world(profile.body, layout=default_layout(), randomize=False)
    zone = world.reach_zone
    # Near: on the table next to the zone, not in it; far: on the floor 2.5 m to the left.
    where = [zone.centre[0], 0.47, zone.centre[2] + 0.001] if near else [zone.centre[0] - 0.5, 2.5, 0.04]
    adr = world.index.object_qpos["can"]
    world.data.qpos[adr : adr + 3] = where
    world.data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
    mujoco.mj_forward(world.model, world.data)
    assert not zone.contains(world.object_position("can"))
    script = [label_id("idle", None), label_id("pick_up", "can")]
    driver = HumanDriver(world, profile, script, np.random.default_rng(0))
    waist = world.model.jnt_qposadr[world.model.joint("human_waist_twist").id]
    neck = world.model.jnt_qposadr[world.model.joint("human_neck_twist").id]
    turns = []
    for _ in range(240):
        label = driver.step()
        world.step()
        if label == wait_label("can"):
            turns.append((abs(world.data.qpos[waist]), abs(world.data.qpos[neck])))
    turns = np.array(turns)
    assert len(turns) > 60 and turns[:, 1].max() > 0.3, "the head turns toward the can"
    if near:
        assert turns[:, 0].max() < 0.07, "the waist stays at rest (its noise is 0.02 rad)"
    else:
        assert turns[:, 0].max() > 0.25


@pytest.mark.parametrize("subject", [s.subject_id for s in DEFAULT_SUBJECTS])
def test_hands_reach_the_objects_on_the_v1_tables(subject):
    """Routine scripts (scenario v1) on the v1 table layouts; the long holds shortened for speed."""
    from hoi_assist_env.human.routines import routine_of, sample_routine_script
    from hoi_assist_env.world.layout import table_layout

    profile = subject_profile(subject)
    errors = []
    for activity_set in ("daily", "lab"):
        rng = np.random.default_rng([subject, 7])
        world = build_world(profile.body, layout=table_layout(activity_set, "v1"), seed=subject)
        script = sample_routine_script(rng, profile, routine_of(subject, activity_set), 5)
        short = {a: (1.0, 2.0) for a in ("talk", "work", "solve")}
        driver = HumanDriver(world, profile, script, rng, hold_s=short)
        for _ in range(30 * 150):
            if driver.done:
                break
            driver.step()
            world.step()
        assert driver.done, f"the {activity_set} script did not finish (waiting for {driver.waiting_for})"
        assert not world.physics_warnings()
        errors += driver.grasps
    worst = max(errors, key=lambda e: e[2])
    assert worst[2] < 0.02, f"hand {worst[2] * 100:.1f} cm from the {worst[1]} at its grasp"

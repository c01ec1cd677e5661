"""The label table: stable ids, valid objects, clear errors."""

import pytest

from hoi_assist_env.vocabulary import (
    ACTIONS,
    ACTIVITIES,
    LABELS,
    OBJECTS,
    label_id,
    label_name,
    label_of,
    wait_label,
)
from hoi_assist_env.world.objects import OBJECTS as WORLD_OBJECTS


def test_ids_are_stable():
    # These ids are written into datasets and checkpoints: they must never change.
    assert label_id("idle", None) == 0
    assert label_id("pick_up", "mug") == 1
    assert label_id("pour_into_mug", "can") == 9
    assert label_id("pour_into_tube", "bottle") == 13
    assert label_id("solve", "notebook") == 22
    assert label_id("wait", "mug") == 23


def test_labels_are_unique_and_use_known_actions_and_objects():
    assert len(set(LABELS)) == len(LABELS)
    for action, obj in LABELS:
        assert action in ACTIONS
        assert obj is None or obj in OBJECTS
    assert set(OBJECTS) <= set(WORLD_OBJECTS)


def test_both_papers_are_covered():
    for pair in [
        ("pick_up", "mug"),
        ("drink", "mug"),
        ("talk", "phone"),
        ("eat", "biscuit_box"),
        ("pour_into_mug", "can"),
    ]:
        label_id(*pair)
    for pair in [
        ("approach", "bottle"),
        ("retreat", "test_tube"),
        ("lift", "bottle"),
        ("place", "test_tube"),
        ("pour_into_cup", "bottle"),
        ("pour_into_tube", "bottle"),
        ("check", "test_tube"),
        ("work", "laptop"),
        ("solve", "notebook"),
    ]:
        label_id(*pair)
    assert ACTIVITIES["having_meal"].labels == tuple(
        label_id(*p)
        for p in [("pick_up", "can"), ("pour_into_mug", "can"), ("pick_up", "mug"), ("drink", "mug")]
    )


def test_lookups_and_errors():
    assert label_of(wait_label("can")) == ("wait", "can")
    assert label_name(label_id("drink", "mug")) == "drink mug"
    assert label_name(0) == "idle"
    with pytest.raises(KeyError, match="valid labels"):
        label_id("juggle", "mug")
    with pytest.raises(KeyError, match="out of range"):
        label_of(len(LABELS))

"""The request rules read where objects lie from the robot's sightings, never the simulator."""

import numpy as np
import pytest

from hoi_assist_env.robot.requests import MOVED_M, RETRY_AFTER_S, RequestRules
from hoi_assist_env.world import build_world


class _Sightings:
    """A perception double: the last sighting of each object, set by the test."""

    def __init__(self) -> None:
        self.seen: dict[str, tuple[np.ndarray, float]] = {}

    def last_seen(self, name):
        return self.seen.get(name)


@pytest.fixture(scope="module")
def world():
    return build_world(1, seed=0)


def test_a_failed_fetch_is_refused_until_the_object_is_seen_elsewhere_or_the_time_is_up(world):
    world.reset()
    sightings = _Sightings()
    rules = RequestRules(world, sightings)
    on_table = world.data.xpos[world.index.object_body["can"]].copy()
    sightings.seen["can"] = (on_table, 0.0)
    assert rules.cannot_retry("can", None, None) is None
    rules.failed("can", "unreachable")
    refused = rules.cannot_retry("can", None, None)
    assert refused is not None and "failed (unreachable)" in refused and "not been seen elsewhere" in refused
    # the simulator moving the can changes nothing the rules read
    adr = world.index.object_qpos["can"]
    world.data.qpos[adr : adr + 2] += 0.3
    world.step()
    assert rules.cannot_retry("can", None, None) is not None
    # seen again, moved: it may be tried; seen again where it was: still refused
    now = float(world.data.time)
    sightings.seen["can"] = (on_table + [0.5 * MOVED_M, 0.0, 0.0], now)
    assert rules.cannot_retry("can", None, None) is not None
    sightings.seen["can"] = (on_table + [2 * MOVED_M, 0.0, 0.0], now)
    assert rules.cannot_retry("can", None, None) is None
    sightings.seen["can"] = (on_table, 0.0)
    assert rules.cannot_retry("can", None, None) is not None
    world.data.time = now + RETRY_AFTER_S  # the retry delay is over
    assert rules.cannot_retry("can", None, None) is None


def test_an_object_never_seen_is_tried_and_one_seen_on_the_floor_is_refused(world):
    world.reset()
    sightings = _Sightings()
    rules = RequestRules(world, sightings)
    assert rules.cannot_retry("bottle", None, None) is None, "not seen yet: tried"
    sightings.seen["bottle"] = (np.array([1.0, 1.0, 0.03]), 0.0)
    assert "last seen off the table" in rules.cannot_retry("bottle", None, None)

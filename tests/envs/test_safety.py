"""The referee's distance queries and the hand-off rule built on them."""

import mujoco
import numpy as np

from hoi_assist_env.envs.safety import SafetyMonitor
from hoi_assist_env.envs.session import HAND_OFF_M, AssistSession
from hoi_assist_env.world import build_world
from tests.envs.doubles import teleport_factory


def _brute_force(world, robot, geoms, limit):
    m, d = world.model, world.data
    fromto = np.zeros(6)
    return min(
        min(mujoco.mj_geomDistance(m, d, int(a), int(b), limit, fromto) for a in robot for b in geoms), limit
    )


def test_robot_distance_matches_every_pair_computed_exactly():
    world = build_world(1, seed=3)
    monitor = SafetyMonitor(world)
    for name in ("can", "mug", "phone_stand"):
        geoms = world.index.object_geoms(name)
        for limit in (0.35, 3.0):
            expected = max(_brute_force(world, monitor.robot_geoms, geoms, limit), 0.0)
            assert abs(monitor.robot_distance(geoms, limit) - expected) < 1e-9


def _put(world, name, position):
    adr = world.index.object_qpos[name]
    world.data.qpos[adr : adr + 3] = position
    world.data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
    mujoco.mj_forward(world.model, world.data)


def test_the_human_takes_a_delivered_object_only_once_all_of_the_robot_is_clear():
    session = AssistSession(subject=1, controller_factory=teleport_factory)
    session.start(0)
    world, controller = session.world, session.controller
    obj = next(n for n in ("can", "mug", "biscuit_box") if n in world.index.object_body)
    controller.status, controller.target, controller.released = "delivering", obj, True
    # Right under the right arm's forearm link (not its hand): the robot is in the way.
    link = world.data.xpos[world.model.body("yumi_link_4_r").id]
    _put(world, obj, link - [0.0, 0.0, 0.15])
    geoms = world.index.object_geoms(obj)
    assert session.safety.robot_distance(geoms, HAND_OFF_M) < HAND_OFF_M
    assert not session._available(obj)
    # 2 m from every robot geom: free to take.
    base = world.data.qpos[world.index.base_qpos]
    _put(world, obj, [base[0] + 2.0, base[1], 0.8])
    assert session.safety.robot_distance(geoms, HAND_OFF_M) == HAND_OFF_M
    assert session._available(obj)
    controller.released = False  # not let go of yet
    assert not session._available(obj)


def test_a_failed_request_counts_once_however_many_attempts_it_logged():
    from tests.envs.doubles import _Event

    session = AssistSession(subject=1, controller_factory=teleport_factory)
    session.start(0)
    events = session.controller.events
    events += [
        _Event(1.0, "failed", "can", "r arm: hover pose not reached (17 mm off)"),
        _Event(2.0, "failed", "can", "base blocked 123 cm short of the end delivery pose"),
        _Event(2.0, "failed", "can", "unreachable"),
    ]
    records = session._controller_events(2.0)
    assert [r["kind"] for r in records[-3:]] == ["failed", "failed", "fetch_failed"]
    assert session.scores.failed_fetches == 1 and session.scores.failure_causes == {"unreachable": 1}


def test_a_delivery_outside_the_reach_zone_is_a_misplaced_fetch():
    from tests.envs.doubles import _Event

    session = AssistSession(subject=1, controller_factory=teleport_factory)
    session.start(0)
    world = session.world
    obj = next(n for n in ("can", "mug", "biscuit_box") if n in world.index.object_body)
    zone = world.reach_zone
    _put(world, obj, zone.centre + [0.0, zone.half_extents[1] + 0.05, 0.002])  # 5 cm past the edge
    session.controller.events.append(_Event(1.0, "delivered", obj, "at the zone's edge"))
    record = session._controller_events(1.0)[-1]
    assert record["kind"] == "fetch_failed" and record["detail"].startswith("misplaced")
    assert session.scores.deliveries == 0 and session.scores.failure_causes == {"misplaced": 1}
    _put(world, obj, zone.centre + [0.0, 0.0, 0.002])
    session.controller.events.append(_Event(2.0, "delivered", obj, "in the zone"))
    assert session._controller_events(2.0)[-1]["kind"] == "delivered" and session.scores.deliveries == 1

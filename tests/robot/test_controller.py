"""The fetch-and-deliver controller end to end: requests, a physical fetch, the refusal policy."""

import mujoco
import numpy as np
import pytest

from hoi_assist_env.robot import ControllerStatus, FetchDeliverController
from hoi_assist_env.vocabulary import label_id
from hoi_assist_env.world import build_world
from hoi_assist_env.world.yumi import ARM_JOINTS, ARM_VELOCITY_LIMITS, BASE_VELOCITY_LIMITS


def min_human_distance(world) -> float:
    """Smallest distance (m) between any robot geom and any human geom in the world."""
    m, d = world.model, world.data
    robot = np.flatnonzero(m.geom_contype == 2)
    human = np.flatnonzero(m.geom_contype == 8)
    fromto = np.zeros(6)
    return min(mujoco.mj_geomDistance(m, d, int(a), int(b), 1.0, fromto) for a in robot for b in human)


def run_until_idle(world, controller, max_s: float = 90.0) -> dict:
    """Step until the controller is idle; returns the closest approach to the human and peak rates."""
    steps = int(max_s / world.control_dt)
    idx = world.index
    stats = {"closest_human_m": np.inf, "arm_rate": np.zeros(7), "base_rate": np.zeros(3)}
    for k in range(steps):
        if not controller.busy:
            break
        ctrl = controller.step()
        for s in ("r", "l"):
            stats["arm_rate"] = np.maximum(stats["arm_rate"], np.abs(ctrl[idx.arm_actuators[s]]))
        stats["base_rate"] = np.maximum(stats["base_rate"], np.abs(ctrl[idx.base_actuators]))
        world.step(ctrl)
        if k % 5 == 0:
            stats["closest_human_m"] = min(stats["closest_human_m"], min_human_distance(world))
    return stats


def assert_delivered_upright(world, name: str) -> None:
    pos = world.object_position(name)
    z_axis = world.data.xmat[world.index.object_body[name]].reshape(3, 3)[:, 2]
    assert world.reach_zone.contains(pos), f"{name} ended at {pos}, outside the reach zone"
    assert z_axis[2] > np.cos(np.deg2rad(10)), f"{name} is not upright (z axis {z_axis})"
    assert abs(pos[2] - world.reach_zone.centre[2]) < 0.01, f"{name} does not rest on the table: {pos}"


@pytest.mark.parametrize("perception", ["camera", "oracle"])
def test_fetch_can_from_counter(perception):
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception=perception)
    result = controller.request(("pick_up", "can"))
    assert result.accepted and result.reason == "accepted"
    assert controller.status == ControllerStatus.APPROACHING and controller.busy
    stats = run_until_idle(world, controller)
    assert controller.status == ControllerStatus.DONE, (controller.reason, controller.events)
    assert_delivered_upright(world, "can")
    assert stats["closest_human_m"] >= 0.15, f"robot came {stats['closest_human_m']:.3f} m from the human"
    assert np.all(stats["arm_rate"] <= ARM_VELOCITY_LIMITS + 1e-9)
    assert np.all(stats["base_rate"] <= BASE_VELOCITY_LIMITS + 1e-9)
    q = world.data.qpos
    for s in ("r", "l"):
        lo, hi = world.model.jnt_range[[world.model.joint(n).id for n in ARM_JOINTS[s]]].T
        assert np.all(q[world.index.arm_qpos[s]] >= lo - 0.01) and np.all(
            q[world.index.arm_qpos[s]] <= hi + 0.01
        )
    kinds = [e.kind for e in controller.events]
    assert kinds.index("grasped") < kinds.index("delivered")
    assert controller.human_contacts == 0
    assert world.physics_warnings() == {}


def test_invalid_requests_are_refused_and_controller_stays_usable():
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    for label, words in [
        (("idle", None), "names no object"),
        (("work", "laptop"), "not fetchable"),
        (("talk", "phone"), "phone_stand"),
        (("pick_up", "spoon"), "unknown label"),
        (999, "out of range"),
        ("can", "label id"),
    ]:
        result = controller.request(label)
        assert not result.accepted
        assert words in result.reason, result.reason
        assert controller.status == ControllerStatus.IDLE
    assert [e.kind for e in controller.events] == ["refused"] * 6
    ctrl = controller.step()
    assert ctrl.shape == (world.model.nu,) and np.all(np.isfinite(ctrl))
    result = controller.request(label_id("pick_up", "can"))
    assert result.accepted and controller.target == "can"

"""Servo tracking, joint ranges and the base's velocity and acceleration limits."""

import numpy as np
import pytest

from hoi_assist_env.robot.servo import base_velocity
from hoi_assist_env.world import build_world
from hoi_assist_env.world.yumi import (
    ARM_JOINTS,
    ARM_VELOCITY_LIMITS,
    BASE_ACCELERATION_LIMITS,
    BASE_VELOCITY_LIMITS,
    HOME_POSE,
    SIDES,
)
from tests.helpers import hold_and_step


@pytest.fixture()
def world():
    return build_world(1, seed=0, randomize=False)


def test_arm_servos_track_a_step(world):
    """A 0.3 rad step on every arm joint: velocity-limited ramp, then settles within 2 mrad."""
    m, d, idx = world.model, world.data, world.index
    ctrl = np.zeros(m.nu)
    targets = {s: HOME_POSE[s] + np.array([0.3, 0.3, -0.3, -0.3, 0.3, 0.3, -0.3]) for s in SIDES}
    peak_speed = np.zeros(7)
    for _ in range(45):  # 1.5 s
        hold_and_step(world, targets, {}, ctrl)
        for s in SIDES:
            peak_speed = np.maximum(peak_speed, np.abs(d.qvel[idx.arm_dof[s]]))
    for s in SIDES:
        np.testing.assert_allclose(d.qpos[idx.arm_qpos[s]], targets[s], atol=2e-3)
        assert np.all(np.abs(d.qvel[idx.arm_dof[s]]) < 0.02)
    assert np.all(peak_speed <= ARM_VELOCITY_LIMITS * 1.05)
    assert world.physics_warnings() == {}


def test_setpoints_saturate_at_published_velocity(world):
    """A command beyond the limit moves the setpoint at exactly the velocity limit."""
    m, d, idx = world.model, world.data, world.index
    ctrl = np.zeros(m.nu)
    ctrl[idx.arm_actuators["r"]] = 100.0
    adr = m.actuator_actadr[idx.arm_actuators["r"]]
    before = d.act[adr].copy()
    world.step(ctrl, n_control_steps=1)
    rate = (d.act[adr] - before) / world.control_dt
    hi = m.actuator_actrange[idx.arm_actuators["r"], 1]
    expected = np.minimum(ARM_VELOCITY_LIMITS, (hi - before) / world.control_dt)
    np.testing.assert_allclose(rate, expected, rtol=1e-6)


@pytest.mark.parametrize("side", SIDES)
def test_joints_stay_within_range(world, side):
    """Each arm joint driven at full speed past both limits (others at home): it stays in range."""
    m, d, idx = world.model, world.data, world.index
    ctrl = np.zeros(m.nu)
    joint_ids = [m.joint(n).id for n in ARM_JOINTS[side]]
    for k in range(7):
        world.reset()
        lo, hi = m.jnt_range[joint_ids[k]]
        for direction in (1.0, -1.0):
            steps = int(np.ceil((hi - lo) / (ARM_VELOCITY_LIMITS[k] * world.control_dt))) + 15
            for _ in range(steps):
                ctrl[:] = 0.0
                ctrl[idx.arm_actuators[side][k]] = direction * ARM_VELOCITY_LIMITS[k]
                world.step(ctrl)
                q = d.qpos[idx.arm_qpos[side][k]]
                assert lo - 5e-3 <= q <= hi + 5e-3, (
                    f"{ARM_JOINTS[side][k]} at {q:.4f} outside [{lo:.4f}, {hi:.4f}]"
                )
            limit = hi if direction > 0 else lo
            blocked = any(
                m.body_rootid[m.geom_bodyid[c.geom1]] == m.body_rootid[m.geom_bodyid[c.geom2]]
                for c in d.contact[: d.ncon]
            )
            assert abs(q - limit) < 5e-3 or blocked, (
                "the joint reaches its limit unless the arm blocks itself"
            )
    assert world.physics_warnings() == {}


def _drive_base(world, command, seconds):
    """Drive from the middle of the free floor, facing +x; returns (n, 3) base velocities."""
    m, d, idx = world.model, world.data, world.index
    ctrl = np.zeros(m.nu)
    hold = {s: HOME_POSE[s] for s in SIDES}
    ctrl[idx.base_actuators] = command
    velocities = []
    for _ in range(int(round(seconds / world.control_dt))):
        hold_and_step(world, hold, {}, ctrl)
        velocities.append(d.qvel[idx.base_dof].copy())
    return np.array(velocities)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_base_respects_velocity_and_acceleration_limits(world, axis):
    """A command beyond the limits along one axis: speed clamps at the limit, acceleration at its limit."""
    world.data.qpos[world.index.base_qpos] = [0.9, -1.7, 0.0]  # 1.7 m of free floor ahead
    command = np.zeros(3)
    command[axis] = 10.0 * BASE_VELOCITY_LIMITS[axis]
    v = np.concatenate([_drive_base(world, command, 1.2), _drive_base(world, -command, 2.4)])
    speed = np.abs(v[:, axis])
    assert speed.max() <= BASE_VELOCITY_LIMITS[axis] * 1.01
    assert speed.max() >= BASE_VELOCITY_LIMITS[axis] * 0.98
    accel = np.abs(np.diff(v[:, axis])) / world.control_dt
    # Yaw: the achieved angular acceleration depends a little on the arm pose (README).
    assert accel.max() <= BASE_ACCELERATION_LIMITS[axis] * (1.10 if axis == 2 else 1.05)
    assert world.physics_warnings() == {}


def test_base_combined_spin_and_drive_stays_near_limits(world):
    """Full translation and full spin at once: coupling forces exceed the acceleration-sized
    force limits, so the world-frame speed may exceed 1 m/s by a little (documented bound 15%)."""
    world.data.qpos[world.index.base_qpos] = [1.9, -1.6, 0.0]
    v = _drive_base(world, [5.0, 5.0, 50.0], 1.0)
    assert np.all(np.abs(v).max(axis=0) <= BASE_VELOCITY_LIMITS * 1.15)
    assert world.physics_warnings() == {}


def test_base_velocity_law_stops_at_target():
    v = np.zeros(3)
    pos = np.zeros(3)
    target = np.array([1.0, -0.5, 2.0])
    dt = 1.0 / 30.0
    for _ in range(300):
        v = base_velocity(target, pos, v, BASE_VELOCITY_LIMITS, BASE_ACCELERATION_LIMITS, dt)
        pos = pos + v * dt
    np.testing.assert_allclose(pos, target, atol=1e-3)

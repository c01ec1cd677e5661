"""Physical grasps: close on the can and on the mug handle, lift 20 cm, hold while the base
accelerates at its limit. Friction only; no weld, no attachment."""

import mujoco
import numpy as np
import pytest

from hoi_assist_env.world import ObjectLayout, Placement, build_world
from hoi_assist_env.world.yumi import BASE_ACCELERATION_LIMITS, BASE_VELOCITY_LIMITS, HOME_POSE
from tests.helpers import arm_ik, arm_ik_away_from_limits, hold_and_step, move_arm


def _finger_normal_forces(world, side, obj):
    """Sum of contact normal forces (N) between each finger pad and the object's geoms."""
    m, d = world.model, world.data
    obj_geoms = set(world.index.object_geoms(obj).tolist())
    forces = {}
    wrench = np.zeros(6)
    for pad in ("r", "l"):
        pad_geom = m.geom(f"gripper_{side}_pad_{pad}").id
        total = 0.0
        for i, c in enumerate(d.contact[: d.ncon]):
            if {c.geom1, c.geom2} & {pad_geom} and ({c.geom1, c.geom2} & obj_geoms):
                mujoco.mj_contactForce(m, d, i, wrench)
                total += wrench[0]
        forces[pad] = total
    return forces


def _staged_world(obj: str, side: str):
    """The object on the table's far side, the robot parked facing the table."""
    dy = 0.2 if side == "r" else -0.2  # the robot faces -x: its right arm is on world +y
    world = build_world(1, layout=ObjectLayout({obj: Placement("table", dx=0.12, dy=dy)}), randomize=False)
    world.data.qpos[world.index.base_qpos] = [0.86, 0.0, np.pi]
    mujoco.mj_forward(world.model, world.data)
    return world


def _path(world, side, start_q, positions, rot):
    qs = [start_q]
    for p in positions:
        qs.append(arm_ik(world, side, p, rot, qs[-1]))
    return qs


@pytest.mark.parametrize(("obj", "side"), [("can", "r"), ("can", "l"), ("mug", "r")])
def test_grasp_lift_and_hold_under_base_acceleration(obj, side):
    world = _staged_world(obj, side)
    m, d, idx = world.model, world.data, world.index
    ctrl = np.zeros(m.nu)
    hold_and_step(world, {s: HOME_POSE[s] for s in ("r", "l")}, {}, ctrl, steps=10)
    site = d.site(f"{obj}_grasp")
    grasp_pos, grasp_rot = site.xpos.copy(), site.xmat.reshape(3, 3).copy()
    start_height = world.object_position(obj)[2]

    pre = arm_ik_away_from_limits(world, side, grasp_pos + [0, 0, 0.10], grasp_rot)
    move_arm(world, side, HOME_POSE[side], pre, 1.5, ctrl)
    down = _path(world, side, pre, [grasp_pos + [0, 0, 0.10 * (1 - k / 5)] for k in range(1, 6)], grasp_rot)
    for a, b in zip(down[:-1], down[1:]):
        move_arm(world, side, a, b, 0.3, ctrl)
    hold_and_step(world, {side: down[-1]}, {side: 0.0}, ctrl, steps=45)  # close: 25 mm/s, 1.5 s

    forces = _finger_normal_forces(world, side, obj)
    # Both fingers press on the object with the servo's force limit: 20 N each.
    assert forces["r"] == pytest.approx(20.0, abs=1.0), forces
    assert forces["l"] == pytest.approx(20.0, abs=1.0), forces

    up = _path(world, side, down[-1], [grasp_pos + [0, 0, 0.20 * k / 5] for k in range(1, 6)], grasp_rot)
    for a, b in zip(up[:-1], up[1:]):
        move_arm(world, side, a, b, 0.4, ctrl, {side: 0.0})
    hold_and_step(world, {side: up[-1]}, {side: 0.0}, ctrl, steps=15)
    assert world.object_position(obj)[2] - start_height == pytest.approx(0.20, abs=0.01)

    tcp = idx.tcp_site[side]
    offset = world.object_position(obj) - d.site_xpos[tcp]
    deviation, peak_accel, previous_v = 0.0, 0.0, 0.0
    for k in range(90):  # accelerate away at the limit for 1.5 s, brake, stop
        ctrl[idx.base_actuators] = [
            BASE_VELOCITY_LIMITS[0] if k < 45 else -BASE_VELOCITY_LIMITS[0] if k < 75 else 0.0,
            0,
            0,
        ]
        hold_and_step(world, {side: up[-1]}, {side: 0.0}, ctrl)
        deviation = max(deviation, np.linalg.norm(world.object_position(obj) - d.site_xpos[tcp] - offset))
        v = d.qvel[idx.base_dof[0]]
        peak_accel = max(peak_accel, abs(v - previous_v) / world.control_dt)
        previous_v = v
    assert peak_accel == pytest.approx(BASE_ACCELERATION_LIMITS[0], rel=0.1), (
        "the base really accelerates at its limit"
    )
    assert deviation < 0.005, f"the {obj} slipped {deviation * 1e3:.1f} mm in the gripper"
    assert world.object_position(obj)[2] > start_height + 0.15
    assert world.physics_warnings() == {}


def test_open_gripper_releases_the_can():
    world = _staged_world("can", "r")
    m, d = world.model, world.data
    ctrl = np.zeros(m.nu)
    hold_and_step(world, {s: HOME_POSE[s] for s in ("r", "l")}, {}, ctrl, steps=10)
    site = d.site("can_grasp")
    pos, rot = site.xpos.copy(), site.xmat.reshape(3, 3).copy()
    q = arm_ik_away_from_limits(world, "r", pos + [0, 0, 0.10], rot)
    move_arm(world, "r", HOME_POSE["r"], q, 1.5, ctrl)
    path = _path(world, "r", q, [pos + [0, 0, 0.10 * (1 - k / 5)] for k in range(1, 6)], rot)
    for a, b in zip(path[:-1], path[1:]):
        move_arm(world, "r", a, b, 0.3, ctrl)
    hold_and_step(world, {"r": path[-1]}, {"r": 0.0}, ctrl, steps=45)
    hold_and_step(world, {"r": path[-1]}, {"r": 0.025}, ctrl, steps=45)
    assert _finger_normal_forces(world, "r", "can") == {"r": 0.0, "l": 0.0}
    np.testing.assert_allclose(d.qpos[world.index.gripper_qpos["r"]], 0.025, atol=1e-3)


@pytest.mark.parametrize("side", ["r", "l"])
def test_the_finger_pads_face_each_other_across_the_tcp_axis(side):
    """Each finger's origin is 6.5 mm off the centre line (the URDF's); its pad is not: the two
    pads overlap over their whole 19 mm width, centred on the TCP's axis, at any opening."""
    world = build_world(1, seed=0)
    m, d = world.model, world.data
    for opening in (0.0, 0.012, 0.025):
        d.qpos[world.index.gripper_qpos[side]] = opening
        mujoco.mj_kinematics(m, d)
        tcp = d.site(f"gripper_{side}_tcp")
        rot, origin = tcp.xmat.reshape(3, 3), tcp.xpos
        pads = [rot.T @ (d.geom(f"gripper_{side}_pad_{p}").xpos - origin) for p in ("r", "l")]
        # In the TCP frame the fingers close along x: the pads differ along x only, mirrored.
        np.testing.assert_allclose([pads[0][1], pads[1][1]], 0.0, atol=1e-6)
        np.testing.assert_allclose(pads[0][[0, 2]] * [-1, 1], pads[1][[0, 2]], atol=1e-6)

"""Whole-body IK: joint and velocity limits, and the clearance to the human."""

import mujoco
import numpy as np
import pytest

from hoi_assist_env.robot.context import _DOWN
from hoi_assist_env.robot.grasp import robot_boxes
from hoi_assist_env.robot.ik import WholeBodyIK
from hoi_assist_env.world import build_world
from hoi_assist_env.world.yumi import ARM_VELOCITY_LIMITS, BASE_VELOCITY_LIMITS, SIDES, TCP_SITES


def _world_at(base):
    world = build_world(1, seed=0, randomize=False)
    world.data.qpos[world.index.base_qpos] = base
    mujoco.mj_forward(world.model, world.data)
    return world


def _integrate(ik, result):
    v = np.concatenate([result.base_velocity, result.arm_velocity["r"], result.arm_velocity["l"]])
    ik.configuration.integrate_inplace(v, ik.dt)
    return v


def test_ik_respects_joint_and_velocity_limits():
    world = _world_at((1.8, -1.4, 0.3))
    ik = WholeBodyIK(world)
    ik.sync()
    rng = np.random.default_rng(3)
    lo, hi = ik.ik_model.lo, ik.ik_model.hi
    base = world.data.qpos[world.index.base_qpos]
    for _ in range(4):  # far targets, some out of reach, both arms, base free
        targets = {
            s: (base + np.array([0.0, 0.0, 0.0]) + [*rng.uniform(-0.9, 0.9, 2), rng.uniform(0.4, 1.5)], _DOWN)
            for s in SIDES
        }
        for _ in range(60):
            result = ik.solve(targets, base_cost=1.0)
            assert result.feasible
            for s in SIDES:
                assert np.all(np.abs(result.arm_velocity[s]) <= ARM_VELOCITY_LIMITS + 1e-6)
            assert np.all(np.abs(result.base_velocity) <= 0.2 * BASE_VELOCITY_LIMITS + 1e-6)
            _integrate(ik, result)
            q = ik.configuration.q
            assert np.all(q[3:] >= lo[3:] - 1e-6) and np.all(q[3:] <= hi[3:] + 1e-6)
    assert len(ik.solve_times) == 240


def test_ik_keeps_the_clearance_to_the_human_even_when_asked_to_touch():
    world = _world_at((0.765, 0.0, np.pi))  # the delivery pose at the table
    ik = WholeBodyIK(world, clearance_m=0.15)
    ik.set_human(_avatar_body(world))
    ik.sync()
    hand = world.data.site_xpos[world.index.site("human_hand_r")].copy()
    start = ik.min_human_distance()
    assert start > 0.15
    closest, closest_true = np.inf, np.inf
    for _ in range(120):  # ask the right TCP to go to the human's hand
        result = ik.solve({"l": (hand, _DOWN)}, base_cost=np.inf, arm_speed_scale=0.5)  # as near the human
        _integrate(ik, result)
        closest = min(closest, ik.min_human_distance())
        closest_true = min(closest_true, _true_clearance(world, ik))
    # The IK keeps its clearance from the perceived body's capsules to within the velocity
    # damper's linearisation error against a gripper's box corners (the pair's nearest features
    # jump as the gripper turns: 1.3 cm here, with the finger pads centred between the fingers); the
    # avatar's own geoms lie inside the capsules.
    assert closest >= 0.15 - 0.014, f"robot came {closest:.3f} m from the body's capsules"
    assert closest_true >= 0.15, f"robot came {closest_true:.3f} m from the avatar's geoms"
    tcp = ik.tcp_pose("l").translation()
    assert np.linalg.norm(tcp - hand) > 0.1, "the TCP stopped short of the hand"


def _true_clearance(world, ik) -> float:
    """The IK configuration's smallest distance to the avatar's own geoms, in the world model."""
    from hoi_assist_env.world.collision import HUMAN, ROBOT, geoms_in

    m, d = world.model, world.data
    d.qpos[ik.ik_model.world_qpos] = ik.configuration.q[ik.ik_model.ik_qpos]
    mujoco.mj_kinematics(m, d)
    fromto = np.zeros(6)
    return min(
        mujoco.mj_geomDistance(m, d, int(r), int(h), 1.0, fromto)
        for r in geoms_in(m, ROBOT)
        for h in geoms_in(m, HUMAN)
    )


def _avatar_body(world):
    """The avatar's body as the IK's capsules (from its true joints)."""
    from hoi_assist_env.robot.human_model import PerceivedHuman

    human = PerceivedHuman(np.zeros(3), np.eye(3), world.control_dt)
    human.observe_truth(world.data.site_xpos[world.index.skeleton_sites])
    return human.capsules()[0]


def test_without_a_body_the_ik_keeps_clear_of_nothing_and_bad_bodies_are_refused():
    world = _world_at((0.765, 0.0, np.pi))
    ik = WholeBodyIK(world, clearance_m=0.15)
    ik.sync()
    assert ik.min_human_distance() >= 1.0  # parked far away until set_human (capped at 1 m)
    ik.set_human(_avatar_body(world))
    ik.sync()
    assert 0.15 < ik.min_human_distance() < 1.0
    with pytest.raises(ValueError, match="human capsule ends must be"):
        ik.set_human(np.zeros((3, 2, 3)))


def test_dry_run_vets_against_the_plain_clearance_and_restores_the_widened_one():
    world = _world_at((0.765, 0.0, np.pi))
    ik = WholeBodyIK(world, clearance_m=0.15)
    ik.sync()
    ik.set_clearance(0.20)  # the controller widens it while the human moves
    seen = []
    solve = ik.solve

    def recording(*args, **kwargs):
        seen.append(ik.human_limit.minimum_distance_from_collisions)
        return solve(*args, **kwargs)

    ik.solve = recording
    tcp = ik.tcp_pose("r").translation()
    ok, cause = ik.reachable({"r": (tcp + [0.05, 0.0, 0.0], _DOWN)})
    assert seen and all(abs(v - (0.15 + ik_margin())) < 1e-12 for v in seen)
    assert abs(ik.human_limit.minimum_distance_from_collisions - (0.20 + ik_margin())) < 1e-12


def ik_margin() -> float:
    from hoi_assist_env.robot.ik import HUMAN_MARGIN_M

    return HUMAN_MARGIN_M


def test_dry_run_gives_up_once_it_stalls_and_still_reaches_what_it_can():
    from hoi_assist_env.robot.ik import DRY_RUN_MIN_ITERATIONS, DRY_RUN_STALL_WINDOW

    world = _world_at((1.8, -1.4, 0.3))
    ik = WholeBodyIK(world)
    ik.sync()
    calls = []
    solve = ik.solve

    def counting(*args, **kwargs):
        calls.append(1)
        return solve(*args, **kwargs)

    ik.solve = counting
    base = world.data.qpos[world.index.base_qpos].copy()
    far = np.array([base[0] + 2.0, base[1], 0.9])  # 2 m away, base frozen: out of reach
    ok, cause = ik.reachable({"r": (far, _DOWN)}, iterations=150)
    assert not ok and cause in ("out_of_reach", "joint_limit")
    assert len(calls) <= DRY_RUN_MIN_ITERATIONS + DRY_RUN_STALL_WINDOW + 5, f"{len(calls)} solves"
    q_before = ik.configuration.q.copy()
    calls.clear()
    near = ik.tcp_pose("r").translation() + np.array([0.03, 0.02, -0.03])
    ok, cause = ik.reachable({"r": (near, ik.tcp_pose("r").rotation().as_matrix())})
    assert ok and cause == "reached"
    np.testing.assert_array_equal(ik.configuration.q, q_before)  # the dry run leaves no trace


def test_furniture_clearance_sweeps_base_poses_and_restores_the_configuration():
    world = _world_at((1.8, -1.4, 0.3))
    ik = WholeBodyIK(world)
    ik.sync()
    q0 = ik.configuration.q.copy()
    wall_x = 4.5  # the front wall's inner face (x = 1.0 clear of the counter and the shelf)
    ahead = robot_boxes(world)[:, 1].max()  # the robot's front (arms at home), m ahead of the base
    poses = np.array([[1.8, -1.4, 0.3], [wall_x - ahead - 0.05, 1.0, 0.0], [wall_x - ahead + 0.10, 1.0, 0.0]])
    clear = ik.furniture_clearance(poses)
    assert clear.shape == (3,)
    assert clear[0] == ik.furniture_limit.collision_detection_distance  # nothing within 8 cm
    assert 0.05 - 1e-9 <= clear[1] < 0.08  # the front box 5 cm from the wall (boxes bound the geoms)
    assert clear[2] < 0.0  # the front box 10 cm into it
    np.testing.assert_array_equal(ik.configuration.q, q0)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        ik.furniture_clearance(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="finite"):
        ik.furniture_clearance(np.array([[np.nan, 0.0, 0.0]]))


def _box_in_right_hand():
    """A world with the biscuit box (20 cm long) at the right TCP, its long axis horizontal."""
    world = _world_at((1.8, -1.4, 0.3))
    tcp = world.data.site_xpos[world.model.site(TCP_SITES["r"]).id].copy()
    adr = world.index.object_qpos["biscuit_box"]
    world.data.qpos[adr : adr + 7] = [*tcp, 1.0, 0.0, 0.0, 0.0]
    mujoco.mj_forward(world.model, world.data)
    return world


def test_a_held_object_is_stood_in_for_on_the_gripper_and_kept_off_the_other_arm():
    world = _box_in_right_hand()
    box_geom = world.model.geom("biscuit_box_body").id
    closest = {}
    for held in (False, True):
        ik = WholeBodyIK(world)
        ik.hold("r", "biscuit_box") if held else ik.hold(None, None)
        ik.sync()
        m, d = ik.model, ik.configuration.data
        stand_in = ik.ik_model.held_proxy["r"][int(mujoco.mjtGeom.mjGEOM_BOX)]
        if held:  # the stand-in is the box where it is; the other shapes are parked
            assert np.allclose(d.geom_xpos[stand_in], world.data.geom_xpos[box_geom], atol=1e-9)
            assert np.allclose(d.geom_xmat[stand_in], world.data.geom_xmat[box_geom], atol=1e-9)
            assert np.allclose(m.geom_size[stand_in], world.model.geom_size[box_geom])
            parked = d.geom_xpos[ik.ik_model.held_proxy["r"][int(mujoco.mjtGeom.mjGEOM_CYLINDER)]]
            assert np.linalg.norm(parked - d.geom_xpos[stand_in]) > 50.0
        # The box: the stand-in moving with the right hand, else the world's box where it is.
        box = stand_in if held else ik.ik_model.mirror_geom[box_geom]
        end = d.geom_xpos[box] + 0.08 * d.geom_xmat[box].reshape(3, 3)[:, 0]  # 8 cm along it
        left_arm = [  # the left arm's links and gripper, by body name
            g
            for g in range(m.ngeom)
            if m.geom_contype[g]
            and (n := m.body(m.geom_bodyid[g]).name).startswith(("yumi_link_", "gripper_l_"))
            and n.endswith("_l")
        ]
        fromto, best = np.zeros(6), np.inf
        for _ in range(150):  # the left hand is sent to the box's end at a fifth of its speed limit (5 s)
            _integrate(
                ik,
                ik.solve(
                    {"l": (end, _DOWN)},
                    base_cost=np.inf,
                    ignore_objects=("biscuit_box",),
                    arm_speed_scale=0.2,
                ),
            )
            mujoco.mj_kinematics(m, d)
            best = min(best, min(mujoco.mj_geomDistance(m, d, g, box, 0.5, fromto) for g in left_arm))
        closest[held] = best
    assert closest[False] < 0.0, "not held, the left hand reaches into the box (the test's premise)"
    # A damper, not a wall (as mink's other limits): pressed on for long, a pair creeps inside
    # the 1 cm by ~0.1 mm per step; within these 5 s it keeps it.
    assert closest[True] >= 0.01 - 2e-3, f"the left arm came {closest[True]:.3f} m from the held box"


def test_hold_refuses_unknown_sides_and_objects():
    ik = WholeBodyIK(_world_at((1.8, -1.4, 0.3)))
    with pytest.raises(ValueError, match="hold needs a side in"):
        ik.hold("x", "can")
    with pytest.raises(ValueError, match="'laptop_x'"):
        ik.hold("r", "laptop_x")


def test_no_pair_of_a_held_stand_in_within_reach_is_left_out_of_its_limit():
    """mink's broadphase keeps each pair's bounding-sphere sum from when the limit was built; a
    stand-in built 1 cm across and sized per sync to the held object had its pairs culled (a
    held biscuit box's pairs with the arm never reached the QP). Every pair nearer than the
    detection distance must give a row."""
    world = _world_at((0.765, 0.0, np.pi))
    ik = WholeBodyIK(world)
    grip = world.data.xpos[world.model.body("gripper_r_base").id]
    adr = world.index.object_qpos["biscuit_box"]
    world.data.qpos[adr : adr + 3] = grip + [0.0, 0.0, -0.12]  # in the right hand's grip, below it
    mujoco.mj_forward(world.model, world.data)
    ik.hold("r", "biscuit_box")
    ik.sync()
    limit = ik.held_limits["r"]
    m, d = ik.model, ik.configuration.data
    fromto = np.zeros(6)
    cap = limit.collision_detection_distance
    near = [
        pair for pair in limit.geom_id_pairs if mujoco.mj_geomDistance(m, d, *pair, cap, fromto) < cap - 1e-9
    ]
    assert near, "the staged box should come within the detection distance of the arm"
    rows = limit.compute_qp_inequalities(ik.configuration, ik.dt).G
    assert rows is not None and rows.shape[0] == len(near)

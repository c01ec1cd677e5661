"""The fetch-and-deliver controller end to end: requests, a physical fetch, the refusal policy."""

import mujoco
import numpy as np
import py_trees
import pytest

from hoi_assist_env.envs.safety import SafetyMonitor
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
    """Step until the controller is idle; returns the closest approach to the human, the robot-human
    contacts (the referee's count) and peak rates."""
    steps = int(max_s / world.control_dt)
    idx = world.index
    stats = {"closest_human_m": np.inf, "arm_rate": np.zeros(7), "base_rate": np.zeros(3), "contacts": 0}
    referee = SafetyMonitor(world)
    for k in range(steps):
        if not controller.busy:
            break
        ctrl = controller.step()
        for s in ("r", "l"):
            stats["arm_rate"] = np.maximum(stats["arm_rate"], np.abs(ctrl[idx.arm_actuators[s]]))
        stats["base_rate"] = np.maximum(stats["base_rate"], np.abs(ctrl[idx.base_actuators]))
        world.step(ctrl)
        stats["contacts"] += referee.update()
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
    assert stats["contacts"] == 0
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


def test_an_idle_robot_skips_the_ik_only_when_its_answer_is_zero_arm_velocity():
    """Arms home, no target, nobody near: the skipped solve's answer is what the IK gives."""
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    for _ in range(90):  # settle at rest: the arms' setpoints reach home
        world.step(controller.step())
    skipped = controller.body.ik_skipped
    ctrl = controller.step()
    assert controller.body.ik_skipped == skipped + 1, "an idle robot with its arms home skips the solve"
    # The IK's own answer for that step: zero arm velocity (to the solver's precision).
    controller.ik.sync(controller.body.arm_setpoints())
    result = controller.ik.solve({}, base_cost=np.inf)
    for s in ("r", "l"):
        np.testing.assert_allclose(ctrl[world.index.arm_actuators[s]], 0.0)
        np.testing.assert_allclose(result.arm_velocity[s], 0.0, atol=1e-9)
    # A TCP target, or a human within reach of the IK's collision rows, brings the solve back.
    motion = controller.ctx.motion
    motion.arm_targets["r"] = controller.ctx.tcp("r")
    assert not controller.body.arms_at_rest(motion, controller.body.arm_setpoints())
    motion.arm_targets.clear()
    assert controller.body.arms_at_rest(motion, controller.body.arm_setpoints())
    controller.watch.clearance = 0.2  # the guard reads the watch's measurement
    assert not controller.body.arms_at_rest(motion, controller.body.arm_setpoints())


def test_holding_squeezes_just_inside_the_fingers_so_letting_go_starts_at_once():
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    ctx = controller.ctx
    gap = world.index.gripper_qpos["r"]
    world.data.qpos[gap] = 0.0225  # fingers around a 45 mm can
    mujoco.mj_forward(world.model, world.data)
    assert ctx.squeeze("r") == pytest.approx(0.0225 - 0.006)
    ctx.held = "r"
    ctx.reset_motion()
    assert ctx.motion.gripper["r"] == pytest.approx(0.0165)
    # 6 mm at the servo's 16 kN/m is 96 N, beyond its 40 N limit: the same grip as a closed setpoint.
    kp = float(world.model.actuator_gainprm[world.index.gripper_actuator["r"], 0])
    limit = float(world.model.actuator_forcerange[world.index.gripper_actuator["r"], 1])
    assert kp * 0.006 > limit


def test_a_hand_next_to_the_free_spots_is_noticed():
    from hoi_assist_env.robot.behaviours.find_spot import HAND_NEAR_SPOTS_M, hand_near
    from hoi_assist_env.robot.delivery_spots import RankedSpots

    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    hands = controller.human_hands()
    hand = hands[0]

    def spots(xy):
        xy = np.asarray(xy, dtype=float).reshape(-1, 2)
        return RankedSpots(xy, np.full(len(xy), 0.1), np.zeros(len(xy)))

    near = [[hand[0] + 0.5 * HAND_NEAR_SPOTS_M, hand[1]]]
    far = [[hand[0] + 3.0, hand[1] + 3.0]]
    assert hand_near(spots(near), hands)
    assert not hand_near(spots(far), hands)
    assert not hand_near(spots(np.zeros((0, 2))), hands)
    assert hand_near(spots(far * 10 + near), hands, first=11)
    assert not hand_near(spots(far * 10 + near), hands, first=10)  # only the best-ranked count


def test_driving_back_after_a_yield_holds_the_hand_where_it_is():
    """The yield's end clears the straight-line setpoints; driving back to the placing pose, the
    holding arm must keep its hand in place, not drop its target (it then swung home, flinging
    a mug)."""
    from hoi_assist_env.robot.behaviours.place import StraightOverTable
    from hoi_assist_env.robot.behaviours.place_attempt import PlaceAttempt

    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    ctx = controller.ctx
    ctx.target, ctx.held, ctx.carry_rot = "can", "r", np.eye(3)
    attempt = PlaceAttempt(vetted_only=False, side="r")
    attempt.anchor = ctx.base_pose + np.array([0.3, 0.0, 0.0])  # the base backed away 30 cm
    attempt.above = ctx.tcp("r")[0] + np.array([0.0, 0.0, -0.1])
    above = StraightOverTable("above", ctx, attempt, "above")
    above.initialise()
    controller.guard.backed_away = True
    ctx.cart.clear()
    ctx.reset_motion()
    assert above.update() == py_trees.common.Status.RUNNING
    assert ctx.motion.base_velocity is not None, "the base drives back"
    target = ctx.motion.arm_targets["r"]
    np.testing.assert_allclose(target[0], ctx.tcp("r")[0])
    np.testing.assert_allclose(target[1], ctx.tcp("r")[1])


def test_a_yield_while_letting_go_finishes_opening_and_keeps_the_hand_over_the_object():
    from hoi_assist_env.world.yumi import GRIPPER_OPEN_M

    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    ctx = controller.ctx
    ctx.target, ctx.held = "can", "r"
    for letting_go in (False, True):
        ctx.letting_go = letting_go
        ctx.reset_motion()
        controller.guard.reset()
        held_at = {"r": 0.0165, "l": GRIPPER_OPEN_M}
        controller.guard.back_off(ctx, np.zeros(3), held_at)
        grip = ctx.motion.gripper["r"]
        if letting_go:
            assert grip == GRIPPER_OPEN_M and ctx.motion.ignore_objects == ctx.target_objects
        else:
            assert grip == pytest.approx(held_at["r"])  # holds
        # Backed off up and, unless letting go, toward the base (not sideways out of the grasp).
        base = ctx.base_rot().T @ (controller.guard._retreat["r"][0] - ctx.tcp("r")[0])
        assert base[2] == pytest.approx(0.05)
        assert (base[0] == pytest.approx(0.0)) == letting_go


def test_time_limit_running_out_after_the_delivery_is_no_failure():
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    controller.request(("pick_up", "can"))
    for _ in range(int(60.0 / world.control_dt)):
        world.step(controller.step())
        if controller.released or not controller.busy:
            break
    assert controller.released and controller.busy, controller.events
    # the retreat is still running: let the time limit run out now
    controller.timeout_s = float(world.data.time) - controller._started - 0.01
    world.step(controller.step())
    assert controller.status == ControllerStatus.DONE and controller.reason is None
    assert not any(e.kind == "failed" for e in controller.events)
    assert controller.events[-1].kind == "late_retreat"


def test_unknown_failure_cause_is_a_programming_error():
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    controller.request(("pick_up", "can"))
    with pytest.raises(ValueError, match="unknown failure cause"):
        controller._finish(False, "bad_luck")


def test_the_arm_whose_part_of_the_reach_zone_has_more_room_fetches_first():
    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle", first_arm="r")
    zone = world.reach_zone
    empty = {side: controller.spots.zone_room(side, "can") for side in ("r", "l")}
    assert empty["r"] == empty["l"] > 0  # the zone is symmetric about the table's long axis
    # The right arm delivers from the +y side: an object it set down there leaves less room.
    controller.spots.remember("mug", np.array([zone.centre[0], zone.centre[1] + 0.3]))
    room = {side: controller.spots.zone_room(side, "can") for side in ("r", "l")}
    assert room["l"] == empty["l"] and room["r"] < empty["r"]
    assert controller.spots.zone_room("r", "biscuit_box") < controller.spots.zone_room(
        "r", "can"
    )  # a bigger spot radius
    assert controller.request(("pick_up", "can")).accepted
    assert controller.ctx.first_arm == "l"
    # With equal room the preferred arm goes first.
    controller = FetchDeliverController(world, perception="oracle", first_arm="r")
    assert controller.request(("pick_up", "can")).accepted
    assert controller.ctx.first_arm == "r"


@pytest.mark.parametrize(
    ("option", "value", "message"),
    [
        ("clearance_m", 5.0, r"clearance_m must be within \[0, 0.3\] m, got 5.0: .*yielding forever"),
        ("clearance_m", -0.1, "clearance_m must be within"),
        ("guard_m", 2.0, "guard_m must be within"),
    ],
)
def test_a_clearance_the_robot_cannot_keep_is_refused(default_world, option, value, message):
    with pytest.raises(ValueError, match=message):
        FetchDeliverController(default_world, perception="oracle", **{option: value})


def test_grasping_is_a_subtree_of_small_behaviours():
    """The grasp is drawn as a tree (no stage machine inside one leaf): per arm, the arm's choice,
    the reach stages under the retry after a miss, and the lift."""
    import py_trees

    from hoi_assist_env.robot.bt import build_tree

    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    drawn = py_trees.display.ascii_tree(build_tree(controller.ctx))
    for name in (
        "GraspFirstArm",
        "GraspOtherArm",
        "ChooseArm",
        "Rehome",
        "ParkOtherArm",
        "OtherArmParksHere",
        "DriveToOtherArmPose",
        "LocaliseForOtherArm",
        "RetryAfterMiss",
        "PlanGrasp",
        "PreGrasp",
        "Hover",
        "Insert",
        "Close",
        "BackOut",
        "Lift",
    ):
        assert name in drawn, name
    assert drawn.count("Rehome") == 1  # only the other arm lets the first go home


def test_placing_is_a_subtree_of_small_behaviours():
    """Placing is drawn as a tree too: the look, the shift and the spot's choice under the look
    again, then the arm's stages; both delivery poses place with their own subtree."""
    from hoi_assist_env.robot.bt import build_tree

    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    drawn = py_trees.display.ascii_tree(build_tree(controller.ctx))
    for name in (
        "StartPlacing",
        "LookAgain",
        "LookAtTable",
        "ShiftAlongTable",
        "ChooseSpot",
        "OverTable",
        "LowerAgainAfterPause",
        "AboveSpot",
        "DownOnSpot",
        "Release",
        "LiftAway",
    ):
        assert drawn.count(name) == 2, name


def test_a_pause_during_the_descent_starts_it_again_from_above():
    """The tree not ticked for a while (the robot yielded, the arm backed off): the descent
    starts again from the point above the spot, in the step the tree resumes."""
    from hoi_assist_env.robot.behaviours.place import DownOnSpot, LowerAgainAfterPause, StraightOverTable
    from hoi_assist_env.robot.behaviours.place_attempt import PlaceAttempt

    world = build_world(1, seed=0)
    controller = FetchDeliverController(world, perception="oracle")
    ctx = controller.ctx
    ctx.target, ctx.held, ctx.carry_rot = "can", "r", np.eye(3)
    attempt = PlaceAttempt(vetted_only=False, side="r", anchor=ctx.base_pose)
    tcp = ctx.tcp("r")[0]
    attempt.spot = tcp - np.array([0.0, 0.0, 0.3])
    attempt.above, attempt.down = tcp, tcp - np.array([0.0, 0.0, 0.25])  # above reached already
    above, down = (
        StraightOverTable("AboveSpot", ctx, attempt, "above"),
        DownOnSpot("DownOnSpot", ctx, attempt),
    )
    lower = LowerAgainAfterPause(
        "LowerAgainAfterPause",
        py_trees.composites.Sequence("Lower", memory=True, children=[above, down]),
        attempt,
    )

    def tick():
        ctx.reset_motion()
        lower.tick_once()
        world.data.time += world.control_dt

    for _ in range(2):  # above reached; its end reported a step late, the descent begins then
        tick()
    assert down.status == py_trees.common.Status.RUNNING and down.k == 1
    world.data.time += 20 * world.control_dt  # paused for the human
    tick()
    assert lower.status == py_trees.common.Status.RUNNING
    assert above.status == py_trees.common.Status.RUNNING and above.k == 1, "again from above"
    assert down.status == py_trees.common.Status.INVALID

"""The robot knows the human only through perception (camera mode): the perceived skeleton in the
world frame, the body as capsules, and what the controller reads from it."""

from dataclasses import replace

import numpy as np
import pytest

from hoi_assist_env.perception import NoiseModel, PerceptionStream
from hoi_assist_env.robot import FetchDeliverController
from hoi_assist_env.robot.human_model import BODY_CAPSULES, PerceivedHuman
from hoi_assist_env.skeleton import HAND_R, N_JOINTS, TORSO
from hoi_assist_env.world import build_world


@pytest.fixture(scope="module")
def world():
    return build_world(1, seed=0)


def _perceived(world, stream) -> PerceivedHuman:
    human = PerceivedHuman(stream.camera.position, stream.sensor_axes, world.control_dt)
    frame = stream.observe(0.0)
    human.observe(frame.skeleton_3d, frame.torso_camera)
    return human


def test_a_frame_takes_the_skeleton_to_the_world(world):
    stream = PerceptionStream(world, NoiseModel.named("clean"))
    human = _perceived(world, stream)
    truth = world.data.site_xpos[world.index.skeleton_sites]
    assert np.allclose(human.joints, truth, atol=1e-5)  # float32 frames
    assert np.allclose(human.torso(), truth[TORSO], atol=1e-5)
    # with the default noise: each joint off by the sensor's noise (1 cm sigma), no more
    noisy = _perceived(world, PerceptionStream(world, rng=np.random.default_rng(3)))
    assert 0.0 < np.abs(noisy.joints - truth).max() < 0.05


def test_a_missed_joint_keeps_its_last_sighting_and_moving_joints_have_speed(world):
    stream = PerceptionStream(world, NoiseModel.named("clean"))
    human = _perceived(world, stream)
    frame = stream.observe(0.0)
    last = human.joints.copy()
    lost = frame.skeleton_3d.copy()
    lost[HAND_R] = np.nan
    human.observe(lost, frame.torso_camera)
    assert np.allclose(human.joints[HAND_R], last[HAND_R]) and np.all(np.isfinite(human.joints))
    human.observe(frame.skeleton_3d, np.full(3, np.nan))  # no torso: the whole frame is missed
    assert np.all(np.isfinite(human.joints))
    # a hand moving at 0.6 m/s along world x: after the smoothing settles, ~0.6 m/s
    for k in range(40):
        shift = np.zeros((N_JOINTS, 3))
        shift[HAND_R] = [0.6 * world.control_dt * k, 0.0, 0.0]
        human.observe(frame.skeleton_3d + shift @ stream.sensor_axes, frame.torso_camera)
    velocity = human.velocities()[HAND_R]
    assert velocity[0] == pytest.approx(0.6, abs=0.05) and np.abs(velocity[1:]).max() < 0.01
    assert human.velocities()[TORSO] == pytest.approx(np.zeros(3), abs=1e-9)


def test_the_capsules_cover_the_avatar_and_the_legs_lie_in_front(world):
    stream = PerceptionStream(world, NoiseModel.named("clean"))
    human = _perceived(world, stream)
    ends, radii = human.capsules()
    assert ends.shape == (len(BODY_CAPSULES), 2, 3) and radii.shape == (len(BODY_CAPSULES),)
    boxes = human.footprints()
    legs = boxes[-1]
    hips_x = human.joints[[9, 10], 0].mean()
    assert legs[0, 0] == pytest.approx(hips_x, abs=1e-6) and legs[1, 0] > hips_x + 0.5  # toward +x: the table


def test_with_camera_perception_the_controller_reads_the_frames_not_the_avatar(world):
    world.reset()
    stream = PerceptionStream(world, NoiseModel.named("clean"))
    controller = FetchDeliverController(world, perception="camera")
    frame = stream.observe(0.0)
    away = np.array([-0.8, 0.0, 0.0])  # world metres: perception says the human sits 0.8 m back
    ghost = replace(frame, torso_camera=frame.torso_camera + (away @ stream.sensor_axes).astype(np.float32))
    for _ in range(30):
        controller.step(ghost)
    true_torso = world.data.site_xpos[world.index.site("human_torso")]
    assert np.allclose(controller.human_position(), true_torso + away, atol=1e-4)
    true_hand = world.data.site_xpos[world.index.skeleton_sites[HAND_R]]
    assert np.allclose(controller.human_hands()[0], true_hand + away, atol=1e-4)
    # the IK keeps clear of the perceived body: its torso capsule stands where the frames say
    ends, _ = controller.watch.human.capsules()
    assert np.allclose(ends[2, 1], true_torso + away, atol=1e-4)
    # the oracle reads the avatar itself (privileged)
    oracle = FetchDeliverController(world, perception="oracle")
    oracle.step(ghost)
    assert np.allclose(oracle.human_position(), true_torso)


@pytest.mark.parametrize("subject", [1, 6])
def test_the_legs_footprint_covers_the_feet_of_short_and_tall_people(subject):
    """The seated legs are not perceived: their footprint is sized from the perceived stature
    and must hold the avatar's feet (the tallest reach 0.70 m in front of the hips)."""
    import mujoco

    from hoi_assist_env.world.anthropometry import DEFAULT_BODIES

    world = build_world(subject, seed=0)
    human = _perceived(world, PerceptionStream(world, rng=np.random.default_rng(subject)))
    height = next(b.height_m for b in DEFAULT_BODIES if b.subject_id == subject)
    assert human.stature_m() == pytest.approx(height, abs=0.04)
    lo, hi = human.footprints()[-1]
    m, d = world.model, world.data
    for side in ("l", "r"):
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"human_foot_{side}")
        corners = np.array([[sx, sy, 0.0] for sx in (-1, 1) for sy in (-1, 1)]) * m.geom_size[g]
        xy = (d.geom_xpos[g] + corners @ d.geom_xmat[g].reshape(3, 3).T)[:, :2]
        assert np.all(xy >= lo) and np.all(xy <= hi), (side, xy, lo, hi)
    assert PerceivedHuman(np.zeros(3), np.eye(3), 1 / 30).stature_m() == 2.0, "unseen: the tallest"

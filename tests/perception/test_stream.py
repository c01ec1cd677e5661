"""The perception stream: projection consistent with the 3D skeleton, noise, visibility, occlusion."""

import mujoco
import numpy as np
import pytest

from hoi_assist_env.perception import NoiseModel, PerceptionStream, PinholeCamera, Truth
from hoi_assist_env.vocabulary import OBJECTS
from hoi_assist_env.world import build_world
from hoi_assist_env.world.layout import table_layout


@pytest.fixture()
def world():
    return build_world(2, layout=table_layout("daily"), seed=1)


def test_skeleton_2d_matches_3d_through_the_camera_model(world):
    stream = PerceptionStream(world, NoiseModel.clean())
    frame = stream.observe(0.0)
    assert frame.skeleton_3d.shape == (11, 3) and frame.skeleton_2d.shape == (11, 2)
    assert np.all((frame.skeleton_2d >= 0) & (frame.skeleton_2d <= [640, 480]))
    torso = world.data.site_xpos[world.index.site("human_torso")]
    world_points = torso + frame.skeleton_3d @ stream.sensor_axes.T
    pixels, depth = stream.camera.project(world_points)
    np.testing.assert_allclose(pixels, frame.skeleton_2d, atol=1e-3)
    np.testing.assert_allclose(frame.skeleton_3d[2], 0.0, atol=1e-6)  # the torso is the origin
    assert frame.skeleton_3d[0, 1] > 0.25  # the head is up (y up)


def test_camera_model_matches_the_renderer():
    """The pinhole projection agrees with MuJoCo's depth image at a projected point."""
    import hoi_assist_env.viz.gl  # noqa: F401
    from hoi_assist_env.viz.render import SceneRenderer

    world = build_world(1, layout=table_layout("daily"), randomize=False)
    camera = PinholeCamera.from_world(world, "observer", 320, 240)
    point = world.data.site("mug_top").xpos
    (u, v), depth = camera.project(point[None])[0][0], camera.project(point[None])[1][0]
    with SceneRenderer(world, 320, 240) as r:
        assert r.depth("observer")[int(v), int(u)] == pytest.approx(depth, abs=0.05)


def test_objects_on_the_table_are_seen_and_far_ones_are_not(world):
    frame = PerceptionStream(world, NoiseModel.clean()).observe(0.0)
    for name in ("mug", "can", "biscuit_box", "phone"):
        i = OBJECTS.index(name)
        assert frame.object_visible[i]
        x0, y0, x1, y1 = frame.object_boxes[i]
        assert 0 <= x0 < x1 <= 640 and 0 <= y0 < y1 <= 480
    for name in ("bottle", "cup", "test_tube"):  # on the shelf, outside the observer's view
        i = OBJECTS.index(name)
        assert not frame.object_visible[i] and np.all(np.isnan(frame.object_boxes[i]))


def test_occlusion_by_the_body(world):
    """A can moved behind the avatar's torso (seen from the camera) is hidden, unless clean."""
    m, d = world.model, world.data
    camera = PinholeCamera.from_world(world, "observer")
    torso = d.site_xpos[world.index.site("human_torso")]
    behind = torso + 0.35 * (torso - camera.position) / np.linalg.norm(torso - camera.position)
    adr = world.index.object_qpos["can"]
    d.qpos[adr : adr + 3] = behind - [0, 0, 0.05]
    mujoco.mj_forward(m, d)
    i = OBJECTS.index("can")
    noisy = NoiseModel(0, 0, 0, 0, 0.0, True)
    assert not PerceptionStream(world, noisy).observe(0.0).object_visible[i]
    assert PerceptionStream(world, NoiseModel.clean()).observe(0.0).object_visible[i]


def test_noise_is_seeded_and_bounded(world):
    clean = PerceptionStream(world, NoiseModel.clean()).observe(0.0)
    a = PerceptionStream(world, NoiseModel.default(), np.random.default_rng(3)).observe(0.0)
    b = PerceptionStream(world, NoiseModel.default(), np.random.default_rng(3)).observe(0.0)
    np.testing.assert_array_equal(a.skeleton_3d, b.skeleton_3d)
    jitter = np.abs(a.skeleton_3d - clean.skeleton_3d)
    assert 0 < jitter.max() < 0.06
    misses = []
    stream = PerceptionStream(world, NoiseModel(0, 0, 0, 0, 0.5, False), np.random.default_rng(0))
    for _ in range(200):
        misses.append(~stream.observe(0.0).object_visible[OBJECTS.index("mug")])
    assert 0.4 < np.mean(misses) < 0.6


def test_truth_is_kept_apart(world):
    frame = PerceptionStream(world).observe(0.0, Truth(3), held=("mug", None))
    assert frame.truth == Truth(3)
    assert frame.without_truth().truth is None
    np.testing.assert_array_equal(frame.held, [OBJECTS.index("mug"), -1])
    with pytest.raises(ValueError, match="valid"):
        NoiseModel.named("loud")


def test_the_human_box_holds_the_skeleton_and_leaves_the_other_draws_alone(world):
    frame = PerceptionStream(world, NoiseModel.clean()).observe(0.0)
    x0, y0, x1, y1 = frame.human_box
    assert 0 <= x0 < x1 <= 640 and 0 <= y0 < y1 <= 480
    joints = frame.skeleton_2d
    assert np.all((joints >= [x0, y0]) & (joints <= [x1, y1])), "the body's box holds its joints"
    # its noise comes from a spawned generator: the stream's own draws are those without it
    from hoi_assist_env.perception.stream import _spawned

    a, b = np.random.default_rng(7), np.random.default_rng(7)
    child = _spawned(a)
    assert a.random() == b.random() and child.random() != np.random.default_rng(7).random()

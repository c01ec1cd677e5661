"""Off-screen rendering from every camera: RGB, depth and segmentation."""

import numpy as np
import pytest

from hoi_assist_env.viz.render import CAMERAS, SceneRenderer, camera_intrinsics


@pytest.fixture(scope="module")
def renderer(default_world):
    default_world.reset()
    with SceneRenderer(default_world, 320, 240) as r:
        yield r


@pytest.mark.parametrize("camera", CAMERAS)
def test_every_camera_renders_a_non_blank_image(renderer, camera):
    rgb = renderer.rgb(camera)
    assert rgb.shape == (240, 320, 3) and rgb.dtype == np.uint8
    assert rgb.std() > 10.0
    assert len(np.unique(rgb.reshape(-1, 3), axis=0)) > 50


@pytest.mark.parametrize("camera", CAMERAS)
def test_depth_is_metric_and_finite(renderer, camera):
    depth = renderer.depth(camera)
    assert depth.shape == (240, 320) and depth.dtype == np.float32
    assert np.all(np.isfinite(depth))
    seen = depth[depth > 0]
    assert seen.size > 0.5 * depth.size
    assert 0.02 < seen.min() < seen.max() < 20.0


def test_observer_sees_the_human_and_the_mug(renderer, default_world):
    seg = renderer.segmentation("observer")
    m = default_world.model
    seen = {m.geom(g).name for g in np.unique(seg) if g >= 0}
    assert "human_head_geom" in seen and "table_top" in seen
    objects = renderer.object_segmentation("observer")
    mug = default_world.index.object_names.index("mug")
    assert (objects == mug).sum() > 20


def test_robot_camera_sees_its_grippers(renderer, default_world):
    seg = renderer.segmentation("robot_head")
    m = default_world.model
    bodies = {m.body(m.geom_bodyid[g]).name for g in np.unique(seg) if g >= 0}
    assert {"gripper_r_base", "gripper_l_base"} & bodies


def test_depth_agrees_with_the_pinhole_model(renderer, default_world):
    """The depth at the pixel where the mug's top projects equals its distance along the axis."""
    world = default_world
    K = camera_intrinsics(world, "observer", 320, 240)
    cam = world.model.camera("observer").id
    point = world.data.site("mug_top").xpos
    rot = world.data.cam_xmat[cam].reshape(3, 3)
    local = rot.T @ (point - world.data.cam_xpos[cam])
    z = -local[2]
    u = K[0, 0] * local[0] / z + K[0, 2]
    v = -K[1, 1] * local[1] / z + K[1, 2]
    depth = renderer.depth("observer")
    assert depth[int(v), int(u)] == pytest.approx(z, abs=0.05)


def test_bad_camera_and_size_are_refused(renderer, default_world):
    with pytest.raises(ValueError, match="valid cameras"):
        renderer.rgb("ceiling")
    with pytest.raises(ValueError, match="image size"):
        SceneRenderer(default_world, 5000, 10)

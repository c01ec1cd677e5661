"""One-pass depth and segmentation: the same pixels as mujoco.Renderer's two passes."""

import mujoco
import numpy as np
import pytest

from hoi_assist_env.perception.rgbd import DepthSegmentationRenderer
from hoi_assist_env.world import build_world


@pytest.mark.parametrize("camera", ["robot_head", "observer"])
def test_depth_and_ids_match_mujoco_renderer(camera):
    world = build_world(2, seed=5)
    m, d = world.model, world.data
    cam = world.index.camera(camera)
    option = mujoco.MjvOption()
    option.geomgroup[:4] = 1
    reference = mujoco.Renderer(m, height=120, width=160)
    reference.enable_depth_rendering()
    reference.update_scene(d, camera=cam, scene_option=option)
    depth_ref = reference.render().copy()
    reference.enable_segmentation_rendering()
    reference.update_scene(d, camera=cam, scene_option=option)
    seg = reference.render()
    reference.close()
    ids_ref = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
    with DepthSegmentationRenderer(m, 160, 120) as renderer:
        depth, ids = renderer.render(d, cam, option)
    np.testing.assert_array_equal(depth, depth_ref)
    np.testing.assert_array_equal(ids, ids_ref)
    assert depth.dtype == np.float32 and ids.dtype == np.int32 and depth.shape == (120, 160)
    assert (ids >= 0).mean() > 0.5 and np.isfinite(depth).all()


def test_bad_size_and_camera_are_refused():
    world = build_world(1)
    with pytest.raises(ValueError, match="image size"):
        DepthSegmentationRenderer(world.model, 5000, 10)
    renderer = DepthSegmentationRenderer(world.model, 32, 24)
    with pytest.raises(ValueError, match="camera id"):
        renderer.render(world.data, world.model.ncam, mujoco.MjvOption())
    renderer.close()
    with pytest.raises(RuntimeError, match="after close"):
        renderer.render(world.data, 0, mujoco.MjvOption())

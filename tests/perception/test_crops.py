"""Entity crops of the observer image: the right pixels, scaled boxes, unseen entities blank."""

import numpy as np

from hoi_assist_env.perception.crops import (
    CROP_PX,
    N_ENTITIES,
    VISUAL_STRIDE,
    crop_entities,
    entity_boxes,
)
from hoi_assist_env.vocabulary import OBJECTS


def _image() -> np.ndarray:
    rgb = np.zeros((120, 160, 3), np.uint8)
    rgb[30:60, 40:80] = [200, 10, 10]  # a red block, in the 160 x 120 image's pixels
    rgb[80:100, 100:140] = [10, 10, 200]  # a blue one
    return rgb


def test_a_box_around_a_block_crops_that_block_scaled_from_the_frame_pixels():
    frame_boxes = np.array([[160, 120, 320, 240], [400, 320, 560, 400]], float)  # 640 x 480 pixels
    crops, valid = crop_entities(_image(), frame_boxes, (640, 480))
    assert crops.shape == (2, CROP_PX, CROP_PX, 3) and crops.dtype == np.uint8 and valid.all()
    inner = slice(2, CROP_PX - 2)  # inside the 10% margin
    assert np.all(crops[0, inner, inner] == [200, 10, 10])
    assert np.all(crops[1, inner, inner] == [10, 10, 200])
    assert np.all(crops[0, 0, 0] == 0), "the margin reaches past the block"


def test_unseen_and_degenerate_boxes_give_blank_invalid_crops_and_off_image_reads_black():
    boxes = np.array([[np.nan] * 4, [100, 100, 100, 140], [600, 440, 700, 520]], float)
    crops, valid = crop_entities(_image(), boxes, (640, 480))
    assert valid.tolist() == [False, False, True]
    assert not crops[:2].any()
    assert not crops[2, -4:, -4:].any(), "beyond the image's edge is black"


def test_entity_boxes_put_the_human_first_and_hide_unseen_objects():
    human = np.array([1.0, 2.0, 3.0, 4.0])
    objects = np.arange(4 * len(OBJECTS), dtype=float).reshape(-1, 4)
    visible = np.zeros(len(OBJECTS), bool)
    visible[2] = True
    boxes = entity_boxes(human, objects, visible)
    assert boxes.shape == (N_ENTITIES, 4)
    np.testing.assert_array_equal(boxes[0], human)
    np.testing.assert_array_equal(boxes[3], objects[2])
    assert np.isnan(boxes[1]).all() and np.isnan(entity_boxes(None, objects, visible)[0]).all()
    assert VISUAL_STRIDE == 15

"""Entity crops of the observer image: what the two-level ``gcn``'s visual stream embeds.

The second paper extracts visual features inside each detected box with a Faster R-CNN backbone;
here every entity's box -- the human's, then each vocabulary object's, as the perception stream
reports them (with their noise) -- is cut out of a small rendering of the observer image and
resampled to a :data:`CROP_PX` square, RGB uint8. Entities: E = 1 + O (the human, then
:data:`~hoi_assist_env.vocabulary.OBJECTS` order); an entity not seen has an all-zero crop and
``valid`` False.

Crops are taken every :data:`VISUAL_STRIDE` control steps (at :data:`VISUAL_RATE_HZ`) from a
:data:`VISUAL_IMAGE_SIZE` rendering -- a dataset with them measured 13% larger than one without
(43 against 38 MB per hour) -- and a consumer holds the last crops in between.

Resampling: each box, enlarged by :data:`CROP_MARGIN` of its size on every side, is sampled at
the centres of a ``CROP_PX x CROP_PX`` grid (nearest pixel; points outside the image read
black), vectorised over entities.
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.timing import CONTROL_HZ
from hoi_assist_env.vocabulary import OBJECTS

CROP_PX = 16
#: (width, height) of the observer rendering the crops are cut from, pixels
VISUAL_IMAGE_SIZE = (160, 120)
VISUAL_RATE_HZ = 2.0
VISUAL_STRIDE = int(round(CONTROL_HZ / VISUAL_RATE_HZ))
CROP_MARGIN = 0.1
N_ENTITIES = 1 + len(OBJECTS)


def entity_boxes(
    human_box: np.ndarray | None, object_boxes: np.ndarray, object_visible: np.ndarray
) -> np.ndarray:
    """(E, 4) boxes x_min, y_min, x_max, y_max in observer pixels, NaN rows for entities not seen.

    Args:
        human_box: (4,) the human's box (NaN or None: not seen).
        object_boxes: (O, 4) the objects' boxes.
        object_visible: (O,) detection flags.
    """
    out = np.full((N_ENTITIES, 4), np.nan)
    if human_box is not None:
        out[0] = human_box
    out[1:] = np.where(np.asarray(object_visible, dtype=bool)[:, None], object_boxes, np.nan)
    return out


def crop_entities(
    rgb: np.ndarray, boxes: np.ndarray, frame_size: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """((E, CROP_PX, CROP_PX, 3) uint8 crops, (E,) valid) of ``boxes`` in an image.

    Args:
        rgb: (H, W, 3) uint8 rendering of the observer camera (any size: ``VISUAL_IMAGE_SIZE``
            in datasets).
        boxes: (E, 4) boxes in the pixels of the ``frame_size`` image the perception stream's
            coordinates refer to (NaN rows: not seen).
        frame_size: (width, height) of that image (the stream's 640 x 480).
    """
    rgb = np.asarray(rgb)
    height, width = rgb.shape[:2]
    boxes = np.asarray(boxes, dtype=np.float64)
    valid = np.isfinite(boxes).all(axis=1) & (boxes[:, 2] > boxes[:, 0]) & (boxes[:, 3] > boxes[:, 1])
    scale = np.array([width / frame_size[0], height / frame_size[1]] * 2)
    scaled = np.where(valid[:, None], boxes, 0.0) * scale
    lo, hi = scaled[:, :2], scaled[:, 2:]
    margin = CROP_MARGIN * (hi - lo)
    lo, hi = lo - margin, hi + margin
    grid = (np.arange(CROP_PX) + 0.5) / CROP_PX  # sample centres in [0, 1]
    xs = lo[:, None, 0] + grid[None, :] * (hi - lo)[:, None, 0]  # (E, CROP_PX)
    ys = lo[:, None, 1] + grid[None, :] * (hi - lo)[:, None, 1]
    cols, rows = np.floor(xs).astype(np.int64), np.floor(ys).astype(np.int64)
    inside = (
        (rows[:, :, None] >= 0)
        & (rows[:, :, None] < height)
        & (cols[:, None, :] >= 0)
        & (cols[:, None, :] < width)
    )
    crops = rgb[np.clip(rows, 0, height - 1)[:, :, None], np.clip(cols, 0, width - 1)[:, None, :]]
    crops = np.where((inside & valid[:, None, None])[..., None], crops, 0).astype(np.uint8)
    return crops, valid

"""Object appearance features from the observer image: what GWR_o learns to classify.

For each object seen at the start of an episode, the object's pixels are segmented in the
observer camera's image (MuJoCo's segmentation render stands in for the first paper's table-top
point-cloud segmentation) and described by colour and shape statistics of that crop -- never
by the object's id:

- mean and standard deviation of R, G, B over the object's pixels (6, in [0, 1]);
- an 8-bin hue histogram of those pixels, weighted by saturation (8, sums to 1 or 0);
- shape: box aspect ratio (height / width), fill ratio (pixels / box area), and the box's
  diagonal in pixels divided by 100 (3).

:data:`N_APPEARANCE` = 17 features per object; NaN rows for objects not in view.
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.vocabulary import OBJECTS

N_APPEARANCE = 17


def _hue(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mx, mn = rgb.max(axis=1), rgb.min(axis=1)
    delta = mx - mn
    safe = np.where(delta > 1e-9, delta, 1.0)
    r, g, b = rgb[:, 0], rgb[:, 1], rgb[:, 2]
    hue = (
        np.where(
            mx == r, ((g - b) / safe) % 6.0, np.where(mx == g, (b - r) / safe + 2.0, (r - g) / safe + 4.0)
        )
        / 6.0
    )
    saturation = np.where(mx > 1e-9, delta / np.where(mx > 1e-9, mx, 1.0), 0.0)
    return hue, saturation


def appearance_features(
    rgb: np.ndarray, object_mask: np.ndarray, object_names: tuple[str, ...]
) -> np.ndarray:
    """(len(OBJECTS), N_APPEARANCE) features from an image and its object segmentation.

    Args:
        rgb: (H, W, 3) uint8 observer image.
        object_mask: (H, W) int, index into ``object_names`` per pixel, -1 elsewhere.
        object_names: the world's objects in that index order.
    """
    out = np.full((len(OBJECTS), N_APPEARANCE), np.nan, dtype=np.float32)
    pixels = rgb.reshape(-1, 3).astype(np.float64) / 255.0
    mask = object_mask.reshape(-1)
    height, width = object_mask.shape
    for index, name in enumerate(object_names):
        if name not in OBJECTS:
            continue
        where = np.flatnonzero(mask == index)
        if where.size < 12:
            continue
        colours = pixels[where]
        hue, saturation = _hue(colours)
        hist = np.bincount(np.minimum((hue * 8).astype(int), 7), weights=saturation, minlength=8)
        hist = hist / hist.sum() if hist.sum() > 0 else hist
        rows, cols = np.divmod(where, width)
        box_h, box_w = rows.max() - rows.min() + 1, cols.max() - cols.min() + 1
        shape = [box_h / box_w, where.size / (box_h * box_w), np.hypot(box_h, box_w) / 100.0]
        out[OBJECTS.index(name)] = np.concatenate([colours.mean(0), colours.std(0), hist, shape])
    return out

"""Geometric node features of the second paper (Section III-A-1), from the observer camera.

Nodes (D = 29): the K = 11 skeleton joints in :data:`~hoi_assist_env.skeleton.SKELETON_JOINTS`
order (the upper body of the seated avatar: head, neck, torso, shoulders, elbows, hands, hips),
then two box corners per vocabulary object, ``(x_min, y_min)`` and ``(x_max, y_max)``, in
:data:`~hoi_assist_env.vocabulary.OBJECTS` order. With the human's box (the two-level variant,
D = 31, :data:`N_NODES_WITH_BOX`), its two corners come right after the joints.

Channels (C = 5) per node and frame: ``x, y`` -- observer pixels divided by the image width and
height (so in [0, 1] inside the image) -- ``vx, vy`` -- the same positions' frame differences,
``p_t - p_{t-1}`` (backward, so the features at t use no future frame; the paper writes the
forward difference, which an online predictor cannot have) -- and ``present``, 1 for a detected
node and 0 for a missed or unseen one (our addition: without it a missed detection would read
as a node at some position). A node that is not present has all five channels 0; its velocity is
also 0 in the first frame it reappears, and every node's velocity is 0 in an episode's first
frame.
"""

from __future__ import annotations

import numpy as np

from hoi_assist_env.skeleton import SKELETON_JOINTS
from hoi_assist_env.vocabulary import OBJECTS

N_JOINTS = len(SKELETON_JOINTS)
N_NODES = N_JOINTS + 2 * len(OBJECTS)
#: the human's nodes with its box: the joints, then the box's two corners
N_HUMAN_NODES_WITH_BOX = N_JOINTS + 2
N_NODES_WITH_BOX = N_NODES + 2
N_CHANNELS = 5
CHANNELS = ("x", "y", "vx", "vy", "present")


def node_positions(
    skeleton_2d: np.ndarray,
    object_boxes: np.ndarray,
    object_visible: np.ndarray,
    image_size: tuple[int, int],
    human_box: np.ndarray | None = None,
) -> np.ndarray:
    """(T, D, 2) node positions normalised by the image size; NaN where a node is not seen.

    Args:
        skeleton_2d: (T, K, 2) joint pixels (u, v).
        object_boxes: (T, O, 4) boxes x_min, y_min, x_max, y_max in pixels (NaN when unseen).
        object_visible: (T, O) detection flags.
        image_size: (width, height) of the observer image, pixels.
        human_box: (T, 4) the human's box in pixels (NaN when unseen), or None: no box nodes.
    """
    width, height = image_size
    skeleton = np.asarray(skeleton_2d, dtype=np.float64)
    boxes = np.asarray(object_boxes, dtype=np.float64).copy()
    visible = np.asarray(object_visible, dtype=bool)
    boxes[~visible] = np.nan
    corners = boxes.reshape(boxes.shape[0], -1, 2)  # (T, 2 O, 2): (x_min, y_min), (x_max, y_max), ...
    parts = [skeleton, corners]
    if human_box is not None:
        parts.insert(1, np.asarray(human_box, dtype=np.float64).reshape(-1, 2, 2))
    positions = np.concatenate(parts, axis=1)
    return positions / np.array([width, height], dtype=np.float64)


def node_features(positions: np.ndarray, previous: np.ndarray | None = None) -> np.ndarray:
    """(T, D, 5) raw features ``x, y, vx, vy, present`` from (T, D, 2) positions.

    ``previous`` is the (D, 2) positions of the frame before the first one (online use), or
    None at an episode's start.
    """
    positions = np.asarray(positions, dtype=np.float64)
    before = np.concatenate(
        [np.full_like(positions[:1], np.nan) if previous is None else previous[None], positions[:-1]]
    )
    present = np.all(np.isfinite(positions), axis=-1)
    velocity = positions - before
    velocity = np.where(np.all(np.isfinite(velocity), axis=-1, keepdims=True), velocity, 0.0)
    out = np.concatenate([positions, velocity, present[..., None].astype(np.float64)], axis=-1)
    out[~present] = 0.0
    return out


class FeatureScaler:
    """Standardises the four geometric channels per node with training statistics.

    Positions: ``(x - mean) / std`` per node and channel, so that a joint's or a corner's own
    motion spans about one unit (pooled over nodes, the spread between nodes would dominate and
    a hand's movement would be a tenth of a unit); velocities: ``v / std`` per node and channel
    (their mean is ~0 by construction). Statistics over the frames where the node is present;
    std floored at 1e-3 of the image (0.6 px) so a still node is not blown up. Nodes that are not
    present stay all-zero.
    """

    def __init__(self, n_nodes: int = N_NODES) -> None:
        self.mean = np.zeros((n_nodes, 4))
        self.std = np.ones((n_nodes, 4))

    def fit(self, features: list[np.ndarray]) -> None:
        x = np.concatenate(features)  # (N, D, 5)
        present = x[..., 4] > 0  # (N, D)
        counts = present.sum(axis=0)
        if not counts.any():
            raise ValueError("no node is ever seen in the training frames")
        w = present[..., None].astype(np.float64)
        mean = (x[..., :4] * w).sum(axis=0) / np.maximum(counts, 1)[:, None]
        var = (((x[..., :4] - mean) ** 2) * w).sum(axis=0) / np.maximum(counts, 1)[:, None]
        mean[:, 2:] = 0.0
        self.mean = np.where(counts[:, None] > 0, mean, 0.0)
        self.std = np.where(counts[:, None] > 0, np.maximum(np.sqrt(var), 1e-3), 1.0)

    def __call__(self, features: np.ndarray) -> np.ndarray:
        out = np.array(features, dtype=np.float64)
        present = out[..., 4] > 0
        out[..., :4] = (out[..., :4] - self.mean) / self.std
        out[~present] = 0.0
        return out.astype(np.float32)

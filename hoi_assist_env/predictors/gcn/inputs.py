"""What the ``gcn`` networks read from frames and recorded episodes, besides the node features
of ``features.py``: the per-frame arrays those features are computed from, and the visual
stream's input -- the entities' crop sets and, for every frame, the newest set taken at or
before it (``perception.crops``; ``two_level.held_crop_features`` embeds them)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.perception.crops import CROP_PX, N_ENTITIES
from hoi_assist_env.perception.frame import Frame

#: the error's remedy when crops are missing
RECORD_CROPS = "record the dataset with hoi-assist dataset --visual"


def frame_arrays(frames: Sequence[Frame]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """(T, 11, 2) skeleton pixels, (T, K, 4) object boxes, (T, K) visibility and (T, 4) human
    boxes (None unless every frame has one) of ``frames``."""
    boxes = [f.human_box for f in frames]
    return (
        np.stack([f.skeleton_2d for f in frames]),
        np.stack([f.object_boxes for f in frames]),
        np.stack([f.object_visible for f in frames]),
        None if any(b is None for b in boxes) else np.stack(boxes),
    )


def _crop_sets(crops: np.ndarray, taken: np.ndarray, n_frames: int) -> tuple[torch.Tensor, torch.Tensor]:
    """(1, S, E, 16, 16, 3) crop sets taken at the increasing frames ``taken`` (S,) and (1, T)
    the newest set at or before each of ``n_frames`` frames (-1 before the first)."""
    held = np.searchsorted(taken, np.arange(n_frames), side="right") - 1
    return torch.from_numpy(crops)[None], torch.from_numpy(held.astype(np.int64))[None]


def episode_crops(episode: Episode) -> tuple[torch.Tensor, torch.Tensor]:
    """A recorded episode's crop sets, (1, S, E, 16, 16, 3) uint8, and (1, T) the set each frame
    holds (-1 before the first); a ``ValueError`` for an episode recorded without crops."""
    if episode.visual_crops is None:
        raise ValueError(
            "this gcn predictor has a visual stream (visual=True), which reads the entities' crops "
            f"(a dataset's visual_crops), and this episode has none: {RECORD_CROPS}"
        )
    return _crop_sets(episode.visual_crops, episode.visual_frames, episode.n_frames)


def frames_crops(frames: Sequence[Frame]) -> tuple[torch.Tensor, torch.Tensor]:
    """:func:`episode_crops` from frames: the crop sets they carry (``Frame.visual_crops``)."""
    taken = [t for t, f in enumerate(frames) if f.visual_crops is not None]
    if not taken:
        raise ValueError(
            "this gcn predictor has a visual stream (visual=True) and none of these frames "
            "carries crops (Frame.visual_crops): record them (hoi-assist dataset --visual)"
        )
    return _crop_sets(np.stack([frames[t].visual_crops for t in taken]), np.array(taken), len(frames))


def one_crop_set(crops: np.ndarray | None, device: torch.device) -> tuple[torch.Tensor, torch.Tensor]:
    """One frame's visual input: its (E, 16, 16, 3) crop set as (1, 1, E, 16, 16, 3) with index
    0, or, for None (no set seen yet), zeros with index -1."""
    if crops is None:
        shape = (1, 1, N_ENTITIES, CROP_PX, CROP_PX, 3)
        return torch.zeros(shape, dtype=torch.uint8, device=device), torch.full(
            (1, 1), -1, dtype=torch.long, device=device
        )
    tensor = torch.from_numpy(np.asarray(crops, dtype=np.uint8)).to(device)[None, None]
    return tensor, torch.zeros((1, 1), dtype=torch.long, device=device)

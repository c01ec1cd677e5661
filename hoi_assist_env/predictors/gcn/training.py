"""Training the ``gcn`` predictor's network: targets, batches, the losses and the loop.

:func:`train_network` is what ``GCNPredictor.fit`` runs once it has the features: Adam on random
crops of ``crop_s`` seconds (``batch_size`` per step, each crop scaled and shifted at random,
:func:`augment`), up to ``epochs`` passes; after each epoch the loss on the held-out subject's
whole episodes, the weights with the lowest kept, a stop after ``patience`` epochs without
improvement. :func:`branch_loss` is the paper's Eq. 8 (binary cross-entropy of the softmax
outputs against one-hot targets) for each of the four branches plus the horizon term;
:func:`need_loss` trains the need head, which reads the trunk's output detached. Seeded: the same
options and data give the same weights on the CPU, bit for bit.

What a network is trained on is its :class:`Objective`: all four branches with the horizon and
need terms (``"joint"`` training, one network), or -- as the second paper trains detection and
prediction apart -- the two current-tuple branches for a detector and the two next-tuple branches
with the horizon and need terms for a predictor (``"separate"``). A network with a learned
segmentation (``two_level.TwoLevelGCN``) adds :func:`segmentation_loss`.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.predictors.gcn.features import FeatureScaler
from hoi_assist_env.predictors.gcn.model import HEADS, N_NEED_HORIZONS, N_NEED_OBJECTS, GeometricGCN
from hoi_assist_env.predictors.gcn.targets import N_ACTIONS, N_OBJECT_CLASSES, Targets, need_targets_of
from hoi_assist_env.predictors.gcn.two_level import TwoLevelGCN
from hoi_assist_env.timing import FPS

#: target key of each head
TARGET_OF = {
    "current_action": "current_action",
    "current_object": "current_object",
    "next_action": "next_action",
    "next_object": "next_object",
}
CLASSES_OF = {
    "current_action": N_ACTIONS,
    "current_object": N_OBJECT_CLASSES,
    "next_action": N_ACTIONS,
    "next_object": N_OBJECT_CLASSES,
}
#: frames at the start of every segment that the segmentation target marks as a boundary
BOUNDARY_FRAMES = 5
#: weight of a boundary frame against a within-segment one in :func:`segmentation_loss`
BOUNDARY_POS_WEIGHT = 10.0
Network = GeometricGCN | TwoLevelGCN


@dataclass(frozen=True)
class Objective:
    """What one network's loss trains: its branches (a subset of ``HEADS``, in that order) and
    the weights of the horizon, need and segmentation terms (0: left out)."""

    heads: tuple[str, ...] = HEADS
    horizon_weight: float = 0.1
    need_weight: float = 1.0
    segmentation_weight: float = 0.0


#: One training item: (T, D, C) features, the targets of its frames (:func:`target_tensors`; with
#: a visual stream also ``"crop_index"`` (T,): the crop set each frame holds, -1 before the first)
#: and the episode's (S, E, 16, 16, 3) uint8 crop sets, or None without a visual stream.
Item = tuple[torch.Tensor, dict[str, torch.Tensor], torch.Tensor | None]


@contextmanager
def torch_threads(n: int):
    """Run with ``n`` intra-op threads (0: leave PyTorch's setting), restored afterwards.

    The network's operations are small; on a few shared cores, more threads than one mostly
    spin and wait (7x slower per training step measured on the project's 2-core machine).
    """
    before = torch.get_num_threads()
    change = n > 0 and n != before
    if change:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if change:
            torch.set_num_threads(before)


def split_subjects(
    episodes: Sequence[Episode], validation_subjects: int, seed: int
) -> tuple[list[int], list[int], list[int]]:
    """(training episode indices, validation indices, the held-out subjects): up to
    ``validation_subjects`` of the episodes' subjects, drawn with ``seed``, never all of them."""
    subjects = sorted({e.subject_id for e in episodes})
    n_val = min(validation_subjects, len(subjects) - 1)
    rng = np.random.default_rng(seed)
    held = sorted(int(s) for s in rng.choice(subjects, size=n_val, replace=False)) if n_val > 0 else []
    train = [i for i, e in enumerate(episodes) if e.subject_id not in held]
    val = [i for i, e in enumerate(episodes) if e.subject_id in held]
    return train, val, held


def target_tensors(episode: Episode) -> dict[str, torch.Tensor]:
    """Per frame: the four heads' class targets (-1: masked), log1p of the seconds to the next
    segment (NaN: masked) and the need targets (T, K, J) (NaN: censored)."""
    t = Targets.from_labels(episode.labels, FPS)
    out = {key: torch.from_numpy(getattr(t, key).astype(np.int64)) for key in TARGET_OF.values()}
    out["horizon"] = torch.from_numpy(np.log1p(t.horizon_s).astype(np.float32))
    out["needs"] = torch.from_numpy(need_targets_of(episode.labels))
    out["boundary"] = torch.from_numpy(boundary_targets(episode.labels))
    return out


def boundary_targets(labels: np.ndarray, frames: int = BOUNDARY_FRAMES) -> np.ndarray:
    """(T,) float32 segmentation targets: 1 on the first ``frames`` frames of every segment
    after the first, 0 inside segments, NaN on the first segment's first frames (no boundary
    to tell) and on ignored (-1) frames. A causal model sees a segment start only once the new
    motion has begun, so the target spans a few frames rather than one."""
    labels = np.asarray(labels, dtype=np.int64)
    out = np.zeros(labels.shape, dtype=np.float32)
    starts = np.flatnonzero(np.diff(labels) != 0) + 1
    for start in starts:
        out[start : start + frames] = 1.0
    out[: min(frames, len(out))] = np.where(out[: min(frames, len(out))] > 0, 1.0, np.nan)
    out[labels < 0] = np.nan
    return out


def collate(items: list[Item], device: torch.device):
    """Pad ``items`` to one (B, T, D, C) batch on ``device``; returns (x, targets, lengths (B,)).

    With crops, ``targets`` also holds ``"crops"`` (B, S, E, 16, 16, 3) uint8 -- per sequence the
    crop sets its frames use, padded with zeros -- and ``"crop_index"`` (B, T) into them (-1:
    none yet, and padding)."""
    lengths = torch.tensor([item[0].shape[0] for item in items])
    longest = int(lengths.max())
    x = torch.zeros((len(items), longest, *items[0][0].shape[1:]))
    y = {k: torch.full((len(items), longest), -1, dtype=torch.long) for k in TARGET_OF.values()}
    y["horizon"] = torch.full((len(items), longest), float("nan"))
    y["needs"] = torch.full((len(items), longest, N_NEED_OBJECTS, N_NEED_HORIZONS), float("nan"))
    y["boundary"] = torch.full((len(items), longest), float("nan"))
    visual = items[0][2] is not None
    if visual:
        y["crop_index"] = torch.full((len(items), longest), -1, dtype=torch.long)
        used = [torch.unique(yi["crop_index"][yi["crop_index"] >= 0]) for _, yi, _ in items]
        y["crops"] = torch.zeros(
            (len(items), max(1, max(len(u) for u in used)), *items[0][2].shape[1:]), dtype=torch.uint8
        )
    for b, (xi, yi, crops) in enumerate(items):
        n = xi.shape[0]
        x[b, :n] = xi
        for k, v in yi.items():
            if k != "crop_index":
                y[k][b, :n] = v
        if visual:
            index = yi["crop_index"]
            y["crops"][b, : len(used[b])] = crops[used[b]]
            y["crop_index"][b, :n] = torch.where(
                index >= 0, torch.searchsorted(used[b], index.clamp(min=0)), -1
            )
    return x.to(device), {k: v.to(device) for k, v in y.items()}, lengths


def forward(
    model: Network,
    x: torch.Tensor,
    lengths: torch.Tensor | None = None,
    state=None,
    targets: dict[str, torch.Tensor] | None = None,
):
    """The network on a padded batch; padding never reaches a valid frame's output. The
    two-level network reads the batch's crops from ``targets`` (see :func:`collate`)."""
    if isinstance(model, TwoLevelGCN):
        crops = (
            None if targets is None or "crops" not in targets else (targets["crops"], targets["crop_index"])
        )
        return model(x, state, lengths, crops)
    if lengths is None or bool(torch.all(lengths == x.shape[1])):
        return model(x, state)
    frames, _ = model.encode_frames(x)
    packed = torch.nn.utils.rnn.pack_padded_sequence(frames, lengths, batch_first=True, enforce_sorted=False)
    h, state = model.gru(packed, state)
    h, _ = torch.nn.utils.rnn.pad_packed_sequence(h, batch_first=True, total_length=x.shape[1])
    return model.heads(h), state


def branch_loss(
    outputs: dict[str, torch.Tensor],
    targets: dict[str, torch.Tensor],
    horizon_weight: float,
    heads: Sequence[str] = HEADS,
) -> torch.Tensor:
    """Eq. 8 (BCE on the softmax outputs vs one-hot targets) per branch of ``heads`` + the
    horizon term (``horizon_weight`` times smooth-L1 on log1p seconds)."""
    total = outputs["horizon"].new_zeros(())
    for head in heads:
        y = targets[TARGET_OF[head]]
        mask = y >= 0
        if not bool(mask.any()):
            continue
        prob = torch.softmax(outputs[head][mask], dim=-1).clamp(1e-7, 1.0 - 1e-7)
        onehot = F.one_hot(y[mask], CLASSES_OF[head]).to(prob.dtype)
        total = total + F.binary_cross_entropy(prob, onehot)
    h = targets["horizon"]
    mask = torch.isfinite(h)
    if horizon_weight > 0 and bool(mask.any()):
        total = total + horizon_weight * F.smooth_l1_loss(outputs["horizon"][mask], h[mask])
    return total


def segmentation_loss(outputs: dict[str, torch.Tensor], targets: dict[str, torch.Tensor]) -> torch.Tensor:
    """Binary cross-entropy of the boundary logits against :func:`boundary_targets`, boundary
    frames weighted :data:`BOUNDARY_POS_WEIGHT` (they are rare), masked frames out."""
    y = targets["boundary"]
    mask = torch.isfinite(y)
    if not bool(mask.any()):
        return outputs["boundary"].new_zeros(())
    weight = torch.tensor(BOUNDARY_POS_WEIGHT, dtype=y.dtype, device=y.device)
    return F.binary_cross_entropy_with_logits(outputs["boundary"][mask], y[mask], pos_weight=weight)


def objective_loss(
    outputs: dict[str, torch.Tensor], targets: dict[str, torch.Tensor], objective: Objective
) -> torch.Tensor:
    """The monitored loss of ``objective``: :func:`branch_loss` plus the segmentation term (the
    need term is added in training only: it trains a head the others do not reach)."""
    loss = branch_loss(outputs, targets, objective.horizon_weight, objective.heads)
    if objective.segmentation_weight > 0 and "boundary" in outputs:
        loss = loss + objective.segmentation_weight * segmentation_loss(outputs, targets)
    return loss


def need_loss(outputs: dict[str, torch.Tensor], targets: dict[str, torch.Tensor]) -> torch.Tensor:
    """Binary cross-entropy of the need head against "needed within h", censored frames out."""
    y = targets["needs"]
    mask = torch.isfinite(y)
    if not bool(mask.any()):
        return outputs["needs"].new_zeros(())
    return F.binary_cross_entropy_with_logits(outputs["needs"][mask], y[mask])


def crop_windows(data: list[Item], crop_s: float, rng: np.random.Generator) -> list[Item]:
    """Random crops of ``crop_s`` seconds, about one pass over every training frame, shuffled."""
    crop = max(2, int(round(crop_s * FPS)))
    items = []
    for x, y, crops in data:
        n = x.shape[0]
        if n <= crop:
            items.append((x, y, crops))
            continue
        for start in np.sort(rng.integers(0, n - crop + 1, size=math.ceil(n / crop))):
            items.append((x[start : start + crop], {k: v[start : start + crop] for k, v in y.items()}, crops))
    order = rng.permutation(len(items))
    return [items[i] for i in order]


def augment(
    x: torch.Tensor, rng: np.random.Generator, scale_range: float, shift_range: float
) -> torch.Tensor:
    """Raw (B, T, D, C) features with one random 2D scale and shift per sequence.

    Our addition for cross-subject generalisation: subjects differ in size and sit at slightly
    different places in the image, and per-node standardisation makes such offsets look large.
    Positions scale about the image centre by U(1 - a, 1 + a) and move by U(-c, c) image
    widths/heights (a = ``scale_range``, c = ``shift_range``); velocities scale alike; absent
    nodes stay zero.
    """
    if scale_range == 0.0 and shift_range == 0.0:
        return x
    b = x.shape[0]
    scale = torch.from_numpy(rng.uniform(1.0 - scale_range, 1.0 + scale_range, size=(b, 1, 1, 1))).to(x)
    shift = torch.from_numpy(rng.uniform(-shift_range, shift_range, size=(b, 1, 1, 2))).to(x)
    present = x[..., 4:5]
    positions = ((x[..., :2] - 0.5) * scale + 0.5 + shift) * present
    return torch.cat([positions, x[..., 2:4] * scale, present], dim=-1)


def standardise(x: torch.Tensor, scaler: FeatureScaler) -> torch.Tensor:
    """:class:`FeatureScaler` on a (B, T, D, C) tensor of raw features."""
    mean = torch.from_numpy(scaler.mean).to(x)
    std = torch.from_numpy(scaler.std).to(x)
    present = x[..., 4:5]
    return torch.cat([(x[..., :4] - mean) / std * present, present], dim=-1)


def evaluation_loss(model: Network, data: list[Item], device: torch.device, objective: Objective) -> float:
    """:func:`objective_loss` over whole (standardised) episodes, weighted by their frames."""
    model.eval()
    with torch.no_grad():
        losses, weights = [], []
        for item in data:
            x, y, lengths = collate([item], device)
            outputs, _ = forward(model, x, lengths, targets=y)
            losses.append(float(objective_loss(outputs, y, objective)))
            weights.append(x.shape[1])
    return float(np.average(losses, weights=weights))


def train_epoch(
    model: Network,
    optimiser: torch.optim.Optimizer,
    windows: list[Item],
    scaler: FeatureScaler,
    options: dict,
    objective: Objective,
    device: torch.device,
    rng: np.random.Generator,
) -> float:
    """One pass over the crops ``windows`` in batches of ``options["batch_size"]`` (augmented with
    ``rng``, standardised with ``scaler``); returns the mean of :func:`objective_loss` per crop."""
    model.train()
    total, count = 0.0, 0
    for b in range(0, len(windows), options["batch_size"]):
        x, y, lengths = collate(windows[b : b + options["batch_size"]], device)
        x = standardise(augment(x, rng, options["augment_scale"], options["augment_shift"]), scaler)
        outputs, _ = forward(model, x, lengths, targets=y)
        loss = objective_loss(outputs, y, objective)
        optimiser.zero_grad()
        # The need head reads the trunk's output detached: its loss trains it alone.
        if objective.need_weight > 0:
            (loss + objective.need_weight * need_loss(outputs, y)).backward()
        else:
            loss.backward()
        torch.nn.utils.clip_grad_norm_(model.trunk_parameters(), 5.0)
        torch.nn.utils.clip_grad_norm_(model.needs.parameters(), 5.0)
        optimiser.step()
        total, count = total + float(loss.detach()) * x.shape[0], count + x.shape[0]
    return total / max(count, 1)


def train_network(
    build_model: Callable[[], Network],
    train: list[Item],
    val: list[Item],
    scaler: FeatureScaler,
    options: dict,
    device: torch.device,
    validation: list[int],
    objective: Objective | None = None,
    seed: int | None = None,
) -> tuple[Network, dict]:
    """The training loop (see the module docstring); returns the network with the kept weights
    and its history (losses per epoch, the best epoch, the ``validation`` subjects).

    ``train`` holds raw features (augmented, then standardised with ``scaler`` per batch),
    ``val`` standardised ones; ``options`` are the predictor's; ``objective`` what the loss
    trains (default: every branch with the options' horizon and need weights); ``seed`` the
    seed of the weights, crops and augmentation (default: the options')."""
    o = options
    if objective is None:
        objective = Objective(HEADS, o["horizon_weight"], o["need_weight"])
    seed = o["seed"] if seed is None else seed
    rng = np.random.default_rng(seed)
    history = {"train_loss": [], "validation_loss": [], "best_epoch": -1, "validation": validation}
    devices = [device.index or 0] if device.type == "cuda" else []
    with torch.random.fork_rng(devices=devices), torch_threads(o["threads"]):
        torch.manual_seed(seed)
        model = build_model()
        optimiser = torch.optim.Adam(
            model.parameters(), lr=o["learning_rate"], weight_decay=o["weight_decay"]
        )
        best, best_state, stale = math.inf, None, 0
        bar = tqdm(
            range(o["epochs"]), desc="gcn epochs", unit="epoch", leave=False, disable=not o["progress"]
        )
        for epoch in bar:
            history["train_loss"].append(
                train_epoch(
                    model, optimiser, crop_windows(train, o["crop_s"], rng), scaler, o, objective, device, rng
                )
            )
            monitored = evaluation_loss(model, val, device, objective) if val else history["train_loss"][-1]
            history["validation_loss"].append(monitored if val else float("nan"))
            bar.set_postfix(train=f"{history['train_loss'][-1]:.4f}", val=f"{monitored:.4f}" if val else "-")
            if not val:  # nothing held out: keep the last epoch
                best_state, history["best_epoch"] = copy.deepcopy(model.state_dict()), epoch
            elif monitored < best - 1e-6:
                best, best_state, stale = monitored, copy.deepcopy(model.state_dict()), 0
                history["best_epoch"] = epoch
            else:
                stale += 1
                if stale >= o["patience"]:
                    break
        bar.close()
    model.load_state_dict(best_state)
    model.eval()
    return model, history

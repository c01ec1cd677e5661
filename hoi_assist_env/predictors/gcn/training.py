"""Training the ``gcn`` predictor's network: targets, batches, the losses and the loop.

:func:`train_network` is what ``GCNPredictor.fit`` runs once it has the features: Adam on random
crops of ``crop_s`` seconds (``batch_size`` per step, each crop scaled and shifted at random,
:func:`augment`), up to ``epochs`` passes; after each epoch the loss on the held-out subject's
whole episodes, the weights with the lowest kept, a stop after ``patience`` epochs without
improvement. :func:`branch_loss` is the paper's Eq. 8 (binary cross-entropy of the softmax
outputs against one-hot targets) for each of the four branches plus the horizon term;
:func:`need_loss` trains the need head, which reads the trunk's output detached. Seeded: the same
options and data give the same weights on the CPU, bit for bit.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from contextlib import contextmanager

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from hoi_assist_env.data.episode import Episode
from hoi_assist_env.predictors.gcn.features import N_CHANNELS, N_NODES, FeatureScaler
from hoi_assist_env.predictors.gcn.model import HEADS, N_NEED_HORIZONS, N_NEED_OBJECTS, GeometricGCN
from hoi_assist_env.predictors.gcn.targets import N_ACTIONS, N_OBJECT_CLASSES, Targets, need_targets_of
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
#: One training item: (T, D, C) features and the targets of its frames (see :func:`target_tensors`).
Item = tuple[torch.Tensor, dict[str, torch.Tensor]]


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
    return out


def collate(items: list[Item], device: torch.device):
    """Pad ``items`` to one (B, T, D, C) batch on ``device``; returns (x, targets, lengths (B,))."""
    lengths = torch.tensor([x.shape[0] for x, _ in items])
    longest = int(lengths.max())
    x = torch.zeros((len(items), longest, N_NODES, N_CHANNELS))
    y = {k: torch.full((len(items), longest), -1, dtype=torch.long) for k in TARGET_OF.values()}
    y["horizon"] = torch.full((len(items), longest), float("nan"))
    y["needs"] = torch.full((len(items), longest, N_NEED_OBJECTS, N_NEED_HORIZONS), float("nan"))
    for b, (xi, yi) in enumerate(items):
        n = xi.shape[0]
        x[b, :n] = xi
        for k, v in yi.items():
            y[k][b, :n] = v
    return x.to(device), {k: v.to(device) for k, v in y.items()}, lengths


def forward(model: GeometricGCN, x: torch.Tensor, lengths: torch.Tensor | None = None, state=None):
    """The network on a padded batch; padding never reaches a valid frame's output."""
    if lengths is None or bool(torch.all(lengths == x.shape[1])):
        return model(x, state)
    frames, _ = model.encode_frames(x)
    packed = torch.nn.utils.rnn.pack_padded_sequence(frames, lengths, batch_first=True, enforce_sorted=False)
    h, state = model.gru(packed, state)
    h, _ = torch.nn.utils.rnn.pad_packed_sequence(h, batch_first=True, total_length=x.shape[1])
    return model.heads(h), state


def branch_loss(
    outputs: dict[str, torch.Tensor], targets: dict[str, torch.Tensor], horizon_weight: float
) -> torch.Tensor:
    """Eq. 8 (BCE on the softmax outputs vs one-hot targets) per branch + the horizon term
    (``horizon_weight`` times smooth-L1 on log1p seconds)."""
    total = outputs["horizon"].new_zeros(())
    for head in HEADS:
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
    for x, y in data:
        n = x.shape[0]
        if n <= crop:
            items.append((x, y))
            continue
        for start in np.sort(rng.integers(0, n - crop + 1, size=math.ceil(n / crop))):
            items.append((x[start : start + crop], {k: v[start : start + crop] for k, v in y.items()}))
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


def evaluation_loss(
    model: GeometricGCN, data: list[Item], device: torch.device, horizon_weight: float
) -> float:
    """:func:`branch_loss` over whole (standardised) episodes, weighted by their frames."""
    model.eval()
    with torch.no_grad():
        losses, weights = [], []
        for x, y in data:
            x, y, lengths = collate([(x, y)], device)
            outputs, _ = forward(model, x, lengths)
            losses.append(float(branch_loss(outputs, y, horizon_weight)))
            weights.append(x.shape[1])
    return float(np.average(losses, weights=weights))


def train_network(
    build_model: Callable[[], GeometricGCN],
    train: list[Item],
    val: list[Item],
    scaler: FeatureScaler,
    options: dict,
    device: torch.device,
    validation: list[int],
) -> tuple[GeometricGCN, dict]:
    """The training loop (see the module docstring); returns the network with the kept weights
    and its history (losses per epoch, the best epoch, the ``validation`` subjects).

    ``train`` holds raw features (augmented, then standardised with ``scaler`` per batch),
    ``val`` standardised ones; ``options`` are the predictor's."""
    o = options
    rng = np.random.default_rng(o["seed"])
    history = {"train_loss": [], "validation_loss": [], "best_epoch": -1, "validation": validation}
    devices = [device.index or 0] if device.type == "cuda" else []
    with torch.random.fork_rng(devices=devices), torch_threads(o["threads"]):
        torch.manual_seed(o["seed"])
        model = build_model()
        optimiser = torch.optim.Adam(
            model.parameters(), lr=o["learning_rate"], weight_decay=o["weight_decay"]
        )
        best, best_state, stale = math.inf, None, 0
        bar = tqdm(
            range(o["epochs"]), desc="gcn epochs", unit="epoch", leave=False, disable=not o["progress"]
        )
        for epoch in bar:
            model.train()
            windows = crop_windows(train, o["crop_s"], rng)
            total, count = 0.0, 0
            for b in range(0, len(windows), o["batch_size"]):
                x, y, lengths = collate(windows[b : b + o["batch_size"]], device)
                x = standardise(augment(x, rng, o["augment_scale"], o["augment_shift"]), scaler)
                outputs, _ = forward(model, x, lengths)
                loss = branch_loss(outputs, y, o["horizon_weight"])
                optimiser.zero_grad()
                # The need head reads the trunk's output detached: its loss trains it alone.
                (loss + o["need_weight"] * need_loss(outputs, y)).backward()
                torch.nn.utils.clip_grad_norm_(model.trunk_parameters(), 5.0)
                torch.nn.utils.clip_grad_norm_(model.needs.parameters(), 5.0)
                optimiser.step()
                total, count = total + float(loss.detach()) * x.shape[0], count + x.shape[0]
            history["train_loss"].append(total / max(count, 1))
            monitored = (
                evaluation_loss(model, val, device, o["horizon_weight"]) if val else history["train_loss"][-1]
            )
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

"""The ``gcn`` predictor's options: their valid choices, their checks and the JSON-ready record.

:class:`~hoi_assist_env.predictors.gcn.predictor.GCNPredictor` takes every option as a
constructor argument (so ``make_predictor`` and ``--config`` list them); :func:`checked_options`
turns those arguments into the record the predictor, its networks and its checkpoints read
(``GCNPredictor.options``), or raises a ``ValueError`` naming the first option out of its range.
"""

from __future__ import annotations

import torch

TEMPORAL = ("causal", "bidirectional")
#: the networks: the light geometric graph + GRU (``model.py``) and the two-level 2G-GCN (``two_level.py``)
VARIANTS = ("geometric_gru", "2g_gcn")
#: "joint": one network trains every branch; "separate": a detector and a predictor network
TRAINING = ("joint", "separate")
#: the training each variant gets when ``training`` is not given
DEFAULT_TRAINING = {"geometric_gru": "joint", "2g_gcn": "separate"}

#: the options that are positive integers (sizes, epochs, patience, batch)
POSITIVE_INTEGERS = (
    "embed_dim",
    "adjacency_dim",
    "gcn_dim",
    "gcn_layers",
    "frame_dim",
    "hidden",
    "head_dim",
    "entity_dim",
    "segment_dim",
    "message_dim",
    "visual_dim",
    "epochs",
    "patience",
    "batch_size",
)
#: the options that are real numbers (rates, weights, seconds, augmentation, smoothing)
REALS = (
    "dropout",
    "learning_rate",
    "weight_decay",
    "crop_s",
    "horizon_weight",
    "need_weight",
    "segmentation_weight",
    "augment_scale",
    "augment_shift",
    "smoothing",
)


def resolve_device(device: str) -> torch.device:
    """``"auto"`` -> CUDA when available, else the CPU; ``"cpu"``; ``"cuda"`` / ``"cuda:N"``."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device == "cpu":
        return torch.device("cpu")
    if device.startswith("cuda"):
        if not torch.cuda.is_available():
            raise ValueError(f"device {device!r} requested but CUDA is not available; use 'auto' or 'cpu'")
        return torch.device(device)
    raise ValueError(f"unknown device {device!r}; valid: 'auto', 'cpu', 'cuda', 'cuda:N'")


def checked_options(arguments: dict) -> dict:
    """The option record of ``GCNPredictor``'s constructor ``arguments`` (name -> value, every
    option but ``commit_threshold``): checked, with ``training`` resolved to the variant's
    default when None, numbers as ``int`` / ``float`` and ``image_size`` as ``[width, height]``
    pixels. A ``ValueError`` names the first option out of its range."""
    o = dict(arguments)
    if o["training"] is None:
        o["training"] = DEFAULT_TRAINING.get(o["variant"], "joint")
    if o["visual"] and o["variant"] != "2g_gcn":
        raise ValueError(
            f"visual=True needs variant='2g_gcn' (the light network has no visual stream), got {o['variant']!r}"
        )
    _check_choices(o)
    for key in POSITIVE_INTEGERS:
        if int(o[key]) != o[key] or o[key] < 1:
            raise ValueError(f"{key} must be a positive integer, got {o[key]!r}")
    _check_ranges(o)
    record = {**o, **{k: int(o[k]) for k in POSITIVE_INTEGERS}, **{k: float(o[k]) for k in REALS}}
    record.update(
        visual=bool(o["visual"]),
        validation_subjects=int(o["validation_subjects"]),
        image_size=[int(o["image_size"][0]), int(o["image_size"][1])],
        seed=int(o["seed"]),
        threads=int(o["threads"]),
        progress=bool(o["progress"]),
    )
    return record


def _check_choices(o: dict) -> None:
    if o["temporal"] not in TEMPORAL:
        raise ValueError(f"temporal must be one of {list(TEMPORAL)}, got {o['temporal']!r}")
    if o["variant"] not in VARIANTS:
        raise ValueError(f"variant must be one of {list(VARIANTS)}, got {o['variant']!r}")
    if o["training"] not in TRAINING:
        raise ValueError(
            f"training must be one of {list(TRAINING)} (or None: the variant's default), got {o['training']!r}"
        )


def _check_ranges(o: dict) -> None:
    if not 0.0 <= o["dropout"] < 1.0:
        raise ValueError(f"dropout must be in [0, 1), got {o['dropout']}")
    if not 0.0 < o["smoothing"] <= 1.0:
        raise ValueError(f"smoothing must be in (0, 1], got {o['smoothing']}")
    if (
        min(o["weight_decay"], o["horizon_weight"], o["need_weight"], o["segmentation_weight"]) < 0
        or min(o["learning_rate"], o["crop_s"]) <= 0
    ):
        raise ValueError(
            "learning_rate and crop_s must be > 0, weight_decay, horizon_weight, need_weight and "
            "segmentation_weight >= 0"
        )
    validation = o["validation_subjects"]
    if int(validation) != validation or validation < 0:
        raise ValueError(f"validation_subjects must be a non-negative integer, got {validation!r}")
    if not 0.0 <= o["augment_scale"] < 1.0 or o["augment_shift"] < 0:
        raise ValueError(
            "need 0 <= augment_scale < 1 and augment_shift >= 0, got "
            f"{o['augment_scale']}, {o['augment_shift']}"
        )
    if int(o["threads"]) != o["threads"] or o["threads"] < 0:
        raise ValueError(
            f"threads must be a non-negative integer (0: PyTorch's default), got {o['threads']!r}"
        )
    if len(o["image_size"]) != 2 or min(o["image_size"]) <= 0:
        raise ValueError(f"image_size must be (width, height) in pixels, got {o['image_size']!r}")

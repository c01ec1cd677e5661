"""Checkpoints without pickle: ``<path>`` holds NumPy arrays (.npz), ``<path>.json`` metadata.

The metadata records the format, the predictor's name and configuration, the package version
and the vocabulary; loading refuses a different predictor, a different vocabulary, a missing
or corrupt file, each with a message that says which.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from hoi_assist_env import __version__
from hoi_assist_env.vocabulary import LABELS

FORMAT = "hoi-assist-checkpoint"


class CheckpointError(ValueError):
    """A checkpoint that cannot be loaded, with the reason."""


def _paths(path: str | Path) -> tuple[Path, Path]:
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
    return path, path.with_suffix(".json")


def save_checkpoint(path: str | Path, name: str, config: dict, arrays: dict[str, np.ndarray]) -> Path:
    """Write the arrays and the metadata; returns the .npz path."""
    npz, meta = _paths(path)
    npz.parent.mkdir(parents=True, exist_ok=True)
    np.savez(npz, **{k: np.asarray(v) for k, v in arrays.items()})
    meta.write_text(
        json.dumps(
            {
                "format": FORMAT,
                "predictor": name,
                "config": config,
                "package_version": __version__,
                "vocabulary": [list(label) for label in LABELS],
                "arrays": sorted(arrays),
            },
            indent=1,
        )
    )
    return npz


def load_checkpoint(path: str | Path, expected_name: str) -> tuple[dict, dict[str, np.ndarray]]:
    """(config, arrays) of a checkpoint written for predictor ``expected_name``."""
    npz, meta = _paths(path)
    if not meta.is_file() or not npz.is_file():
        raise CheckpointError(f"no checkpoint at {npz} (needs both {npz.name} and {meta.name})")
    try:
        info = json.loads(meta.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise CheckpointError(f"corrupt checkpoint metadata {meta}: {err}") from None
    if not isinstance(info, dict) or info.get("format") != FORMAT:
        raise CheckpointError(f"{meta} is not a hoi-assist checkpoint")
    if info.get("predictor") != expected_name:
        raise CheckpointError(f"{npz} is a {info.get('predictor')!r} checkpoint, not {expected_name!r}")
    if info.get("vocabulary") != [list(label) for label in LABELS]:
        raise CheckpointError(f"{npz} was trained with another vocabulary; retrain it with this version")
    try:
        with np.load(npz, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as err:
        raise CheckpointError(f"corrupt checkpoint arrays {npz}: {err}") from None
    missing = set(info.get("arrays", [])) - set(arrays)
    if missing:
        raise CheckpointError(f"{npz} lacks arrays {sorted(missing)}")
    return dict(info.get("config", {})), arrays

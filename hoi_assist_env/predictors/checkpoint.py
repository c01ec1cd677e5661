"""Checkpoints without pickle: ``<path>`` holds the arrays, ``<path>.json`` the metadata.

Two array formats: NumPy ``.npz`` (the default) and ``.safetensors`` (the ``gcn`` predictor's
network weights). The metadata records the format, the predictor's name and configuration, the
package version, the vocabulary and the array names; loading refuses a different predictor, a
different vocabulary, a missing or corrupt file, each with a message that says which.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from hoi_assist_env import __version__
from hoi_assist_env.vocabulary import LABELS

FORMAT = "hoi-assist-checkpoint"
ARRAY_FORMATS = ("npz", "safetensors")


class CheckpointError(ValueError):
    """A checkpoint that cannot be loaded, with the reason."""


def _paths(path: str | Path, array_format: str = "npz") -> tuple[Path, Path]:
    if array_format not in ARRAY_FORMATS:
        raise ValueError(f"unknown checkpoint array format {array_format!r}; valid: {list(ARRAY_FORMATS)}")
    suffix = "." + array_format
    path = Path(path)
    if path.suffix != suffix:
        path = path.with_suffix(path.suffix + suffix) if path.suffix else path.with_suffix(suffix)
    return path, path.with_suffix(".json")


def save_checkpoint(
    path: str | Path,
    name: str,
    config: dict,
    arrays: dict[str, np.ndarray],
    array_format: str = "npz",
) -> Path:
    """Write the arrays and the metadata; returns the array file's path."""
    data, meta = _paths(path, array_format)
    data.parent.mkdir(parents=True, exist_ok=True)
    if array_format == "npz":
        np.savez(data, **{k: np.asarray(v) for k, v in arrays.items()})
    else:
        from safetensors.numpy import save_file

        save_file({k: np.ascontiguousarray(np.asarray(v)) for k, v in arrays.items()}, str(data))
    meta.write_text(
        json.dumps(
            {
                "format": FORMAT,
                "array_format": array_format,
                "predictor": name,
                "config": config,
                "package_version": __version__,
                "vocabulary": [list(label) for label in LABELS],
                "arrays": sorted(arrays),
            },
            indent=1,
        )
    )
    return data


def _read_arrays(data: Path, array_format: str) -> dict[str, np.ndarray]:
    if array_format == "npz":
        try:
            with np.load(data, allow_pickle=False) as npz:
                return {k: npz[k] for k in npz.files}
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as err:
            raise CheckpointError(f"corrupt checkpoint arrays {data}: {err}") from None
    from safetensors import SafetensorError
    from safetensors.numpy import load_file

    try:
        return load_file(str(data))
    except (OSError, ValueError, SafetensorError) as err:
        raise CheckpointError(f"corrupt checkpoint arrays {data}: {err}") from None


def load_checkpoint(
    path: str | Path, expected_name: str, array_format: str = "npz"
) -> tuple[dict, dict[str, np.ndarray]]:
    """(config, arrays) of a checkpoint written for predictor ``expected_name``."""
    data, meta = _paths(path, array_format)
    if not meta.is_file() or not data.is_file():
        raise CheckpointError(f"no checkpoint at {data} (needs both {data.name} and {meta.name})")
    try:
        info = json.loads(meta.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise CheckpointError(f"corrupt checkpoint metadata {meta}: {err}") from None
    if not isinstance(info, dict) or info.get("format") != FORMAT:
        raise CheckpointError(f"{meta} is not a hoi-assist checkpoint")
    if info.get("predictor") != expected_name:
        raise CheckpointError(f"{data} is a {info.get('predictor')!r} checkpoint, not {expected_name!r}")
    if info.get("array_format", "npz") != array_format:
        raise CheckpointError(
            f"{meta} describes {info.get('array_format')!r} arrays, but {expected_name!r} reads {array_format!r}"
        )
    if info.get("vocabulary") != [list(label) for label in LABELS]:
        raise CheckpointError(f"{data} was trained with another vocabulary; retrain it with this version")
    arrays = _read_arrays(data, array_format)
    missing = set(info.get("arrays", [])) - set(arrays)
    if missing:
        raise CheckpointError(f"{data} lacks arrays {sorted(missing)}")
    return dict(info.get("config", {})), arrays

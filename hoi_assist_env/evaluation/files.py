"""Result files written whole or not at all: to a temporary name beside the target, then renamed
into place (an interrupted write leaves the previous file, or none, never half of one)."""

from __future__ import annotations

import os
from pathlib import Path


def write_atomic(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` atomically; returns the path. A failed write
    (``OSError``: disk full, read-only) leaves ``path`` as it was and no temporary file."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)
        os.replace(tmp, path)
    except OSError as err:  # a full disk, a read-only directory: no temporary left, the old file kept
        tmp.unlink(missing_ok=True)
        raise OSError(err.errno, f"cannot write {path}: {err.strerror or err}") from err
    except BaseException:  # Ctrl-C mid-write
        tmp.unlink(missing_ok=True)
        raise
    return path

"""Where and when a result was measured: stamped into every benchmark's ``results.json``."""

from __future__ import annotations

import datetime
import platform
from importlib import metadata

from hoi_assist_env import __version__


def machine() -> str:
    """The processor (or architecture) and the Python version, e.g. ``x86_64, Python 3.11.7``."""
    return f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"


def mujoco_version() -> str | None:
    """The installed MuJoCo's version (read from the package metadata, without importing it)."""
    try:
        return metadata.version("mujoco")
    except metadata.PackageNotFoundError:
        return None


def provenance() -> dict:
    """``package_version``, ``mujoco_version`` (physics differ between MuJoCo versions: a seed
    replays bit for bit only on the same one), ``machine`` and ``measured_utc`` (the date, UTC,
    ``YYYY-MM-DD``)."""
    return {
        "package_version": __version__,
        "mujoco_version": mujoco_version(),
        "machine": machine(),
        "measured_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"),
    }

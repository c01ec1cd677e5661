"""Where and when a result was measured: stamped into every benchmark's ``results.json``."""

from __future__ import annotations

import datetime
import platform

from hoi_assist_env import __version__


def machine() -> str:
    """The processor (or architecture) and the Python version, e.g. ``x86_64, Python 3.11.7``."""
    return f"{platform.processor() or platform.machine()}, Python {platform.python_version()}"


def provenance() -> dict:
    """``package_version``, ``machine`` and ``measured_utc`` (the date, UTC, ``YYYY-MM-DD``)."""
    return {
        "package_version": __version__,
        "machine": machine(),
        "measured_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d"),
    }

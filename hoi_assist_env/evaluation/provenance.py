"""Where and when a result was measured, stamped into every benchmark's ``results.json``, and
how its tables name it."""

from __future__ import annotations

import datetime
import os
import platform
from importlib import metadata

from hoi_assist_env import __version__


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else the processor or the architecture."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> str:
    """The CPU model, its core count and the Python version, e.g.
    ``AMD EPYC 7B13, 2 cores, Python 3.11.7`` (speeds differ by 3x between machines)."""
    return f"{cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}"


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


def result_name(results: dict) -> str:
    """How a table or figure names an offline (prediction or anticipation) result: the predictor,
    and the options it was given (``--config``) where there are any, e.g. ``gwr (readout=beam)``.
    A result written before ``options`` was recorded ran with the predictor's defaults."""
    options = results.get("options") or {}
    given = [f"{k}={v}" for k, v in options.items()]
    if "seeds" in results:  # evaluation/seeds.py: the mean over several training seeds
        given.append(f"mean ± std over seeds {', '.join(str(s) for s in results['seeds'])}")
    return results["predictor"] + (f" ({', '.join(given)})" if given else "")

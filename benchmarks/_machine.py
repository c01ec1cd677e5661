"""Describe the machine a benchmark ran on (printed next to every figure)."""

from __future__ import annotations

import os
import platform


def machine_description() -> str:
    """CPU model, core count, Python and MuJoCo versions, e.g. for a benchmark header."""
    cpu = platform.processor() or "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    import mujoco

    return (
        f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"MuJoCo {mujoco.__version__}, MUJOCO_GL={os.environ.get('MUJOCO_GL', 'unset')}"
    )

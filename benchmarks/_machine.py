"""Describe the machine a benchmark ran on (printed next to every figure)."""

from __future__ import annotations

import os

from hoi_assist_env.evaluation.provenance import machine


def machine_description() -> str:
    """CPU model, core count, Python and MuJoCo versions, e.g. for a benchmark header."""
    import mujoco

    return f"{machine()}, MuJoCo {mujoco.__version__}, MUJOCO_GL={os.environ.get('MUJOCO_GL', 'unset')}"

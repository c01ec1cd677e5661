"""Shared fixtures: headless rendering and one world reused where tests only read it."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])

import pytest  # noqa: E402

from hoi_assist_env.world import build_world  # noqa: E402


@pytest.fixture(scope="session")
def default_world():
    """The default world (subject 1, seed 0). Tests that step it must reset it first."""
    return build_world(1, seed=0)

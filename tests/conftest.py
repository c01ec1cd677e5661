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


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory):
    """Three subjects, two episodes each, clean perception: shared by predictor tests."""
    from hoi_assist_env.data import generate_dataset, load_dataset

    out = tmp_path_factory.mktemp("datasets") / "small"
    generate_dataset(
        out, subjects=3, episodes_per_subject=2, seed=11, noise="clean", n_activities=3, progress=False
    )
    return load_dataset(out)

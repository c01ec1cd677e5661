"""A plain (non-editable) install ships the MJCF assets and builds the world anywhere."""

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_contains_assets_and_builds_the_world(tmp_path):
    wheel_dir = tmp_path / "wheel"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(wheel_dir),
            str(ROOT),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = wheel_dir.glob("hoi_assist_env-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for asset in ("mobile_yumi.xml", "room.xml", "objects.xml"):
        assert f"hoi_assist_env/assets/{asset}" in names
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target), str(wheel)],
        check=True,
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target)}
    code = "import hoi_assist_env.world as w, sys; world = w.build_world(1); print(world.model.nbody, w.__file__)"
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True, check=True
    )
    nbody, location = result.stdout.split()
    assert int(nbody) > 40
    assert location.startswith(str(target))

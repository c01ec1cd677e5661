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
    code = (
        "import hoi_assist_env.world as w, hoi_assist_env.robot as r; world = w.build_world(1); "
        'r.FetchDeliverController(world, perception="oracle"); print(world.model.nbody, w.__file__)'
    )
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=elsewhere, env=env, capture_output=True, text=True, check=True
    )
    nbody, location = result.stdout.split()
    assert int(nbody) > 40
    assert location.startswith(str(target))


def test_every_package_directory_is_listed_for_the_wheel():
    """``[tool.setuptools] packages`` is an explicit list: a subpackage left off it (the robot's
    behaviours and IK were) is missing from a plain install, though an editable one finds it."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {
        ".".join(init.parent.relative_to(ROOT).parts)
        for init in (ROOT / "hoi_assist_env").rglob("__init__.py")
    }
    assert found - listed == set(), f"not in pyproject.toml's packages: {sorted(found - listed)}"

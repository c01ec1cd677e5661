"""The benchmark scripts run and print their figures (tiny budgets; speed is never asserted)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def _run(script: str, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run(
        [sys.executable, str(BENCHMARKS / script), *args],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )


@pytest.mark.slow
def test_agent_speed_prints_the_time_per_decision_and_the_mj_step_ratio():
    done = _run("agent_speed.py", "--decisions", "4")
    assert done.returncode == 0, done.stderr
    assert "4 decisions (0 episodes finished, 60 control steps" in done.stdout
    assert "ms per decision" in done.stdout and "env time over mj_step time (same run):" in done.stdout


def test_env_speed_refuses_an_ik_rate_that_does_not_divide_the_control_rate():
    done = _run("env_speed.py", "--ik-rate-hz", "12")
    assert done.returncode == 2 and "--ik-rate-hz must be the control rate (30 Hz)" in done.stderr
    done = _run("env_speed.py", "--teleport", "--ik-rate-hz", "10")
    assert done.returncode == 2 and "applies to the physical controller" in done.stderr


def test_agent_speed_refuses_a_bad_budget():
    done = _run("agent_speed.py", "--decisions", "0")
    assert done.returncode == 2 and "--decisions and --envs-for-budget must be positive" in done.stderr


def test_readme_figures_write_the_scene_and_a_demo_frame(tmp_path):
    import imageio.v3 as iio
    import numpy as np

    scene = tmp_path / "scene.png"
    done = _run("readme_figures.py", "scene", "--out", str(scene))
    assert done.returncode == 0, done.stderr
    assert iio.imread(scene).shape == (300, 1200, 3)
    video = tmp_path / "clip.mp4"
    frames = np.zeros((3, 32, 48, 3), dtype=np.uint8)
    frames[2] = 200
    iio.imwrite(video, frames, fps=30)
    frame = tmp_path / "frame.png"
    done = _run("readme_figures.py", "demo-frame", "--video", str(video), "--frame", "2", "--out", str(frame))
    assert done.returncode == 0, done.stderr
    image = iio.imread(frame)
    assert image.shape == (32, 48, 3) and image.mean() > 150  # the third frame, not the first
    done = _run("readme_figures.py", "demo-frame", "--video", str(tmp_path / "none.mp4"), "--out", str(frame))
    assert done.returncode != 0 and "run `make demo`" in done.stderr


def test_readme_figures_take_a_subject_in_its_activity(tmp_path):
    import imageio.v3 as iio

    tile = tmp_path / "subject.png"
    done = _run("readme_figures.py", "subjects", "--only", "2", "--out", str(tile))
    assert done.returncode == 0, done.stderr
    assert iio.imread(tile).shape == (270, 300, 3)


def test_spots_speed_checks_the_counts_and_keeps_its_figures_with_out(tmp_path):
    import json

    done = _run("spots_speed.py", "--points", "500", "--repeats", "1", "--out", str(tmp_path / "spots"))
    assert done.returncode == 0, done.stderr
    assert "identical counts" in done.stdout and "x; identical counts)" in done.stdout, (
        "printed as well as kept"
    )
    results = json.loads((tmp_path / "spots" / "results.json").read_text())
    assert results["benchmark"] == "speed"
    assert results["command"] == "python benchmarks/spots_speed.py --points 500 --repeats 1", "--out left out"
    names = [name for name, _ in results["figures"]]
    assert names[0].startswith("load average") and any("delivery-spot counts" in n for n in names)
    assert results["machine"] and results["measured_utc"] and results["package_version"]

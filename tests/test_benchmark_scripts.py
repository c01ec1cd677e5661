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


def test_agent_speed_refuses_a_bad_budget():
    done = _run("agent_speed.py", "--decisions", "0")
    assert done.returncode == 2 and "--decisions and --envs-for-budget must be positive" in done.stderr

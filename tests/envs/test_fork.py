"""A forked vector env after the parent rendered: a clear error naming the fix, never a hang."""

import subprocess
import sys
import textwrap

CODE = textwrap.dedent(
    """
    import gymnasium as gym
    import hoi_assist_env  # noqa: F401

    env = gym.make("hoi_assist_env/HOIAssist-v1", max_episode_seconds=2.0)
    env.reset(seed=0)  # renders the observer image: the parent now has an EGL context
    vec = gym.make_vec("hoi_assist_env/HOIAssist-v1", num_envs=1, vectorization_mode="async", max_episode_seconds=2.0)
    try:
        vec.reset(seed=0)
        print("NO ERROR")
    except RuntimeError as err:
        print("REFUSED:", err)
    finally:
        vec.close(terminate=True)
    """
)


def test_a_forked_worker_after_the_parent_rendered_refuses_with_the_fix():
    # In a subprocess with a time limit: were the guard missed, the child would hang, not the suite.
    result = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=300)
    assert "REFUSED:" in result.stdout, result.stdout + result.stderr
    assert "spawn" in result.stdout and "would hang" in result.stdout

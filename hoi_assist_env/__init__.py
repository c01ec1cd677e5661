"""hoi-assist-env: a MuJoCo benchmark for anticipatory robotic assistance.

A scripted human avatar performs daily human-object interactions at a table; a mobile ABB
YuMi predicts the next ``<action, object>`` segment and fetches the object before it is
needed. See the README for the layers and the two commands that set everything up.
"""

import os as _os

# Off-screen rendering needs a headless OpenGL backend chosen before MuJoCo is imported;
# a user's explicit MUJOCO_GL wins.
_os.environ.setdefault("MUJOCO_GL", "egl")
_os.environ.setdefault("PYOPENGL_PLATFORM", _os.environ["MUJOCO_GL"])

__version__ = "0.1.0"


def _register_envs() -> None:
    import gymnasium as gym

    for version in ("v0", "v1"):  # one id per scenario (envs/scenario.py SCENARIOS)
        if f"hoi_assist_env/HOIAssist-{version}" not in gym.registry:
            gym.register(
                id=f"hoi_assist_env/HOIAssist-{version}",
                entry_point="hoi_assist_env.envs.hoi_assist:HOIAssistEnv",
                kwargs={"scenario": version},
                disable_env_checker=False,
            )


_register_envs()

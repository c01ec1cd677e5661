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

    # One id per scenario (envs/scenario.py SCENARIOS). The step limit is the longest default
    # episode in decisions: v1 900 s (lab) at 0.5 s, v0 300 s at 1/30 s (envs/config.py
    # SCENARIO_DEFAULTS, envs/hoi_assist.py DECISION_INTERVAL_S; tests/envs pin the agreement).
    for version, max_steps in (("v0", 9000), ("v1", 1800)):
        if f"hoi_assist_env/HOIAssist-{version}" not in gym.registry:
            gym.register(
                id=f"hoi_assist_env/HOIAssist-{version}",
                entry_point="hoi_assist_env.envs.hoi_assist:HOIAssistEnv",
                kwargs={"scenario": version},
                max_episode_steps=max_steps,
                disable_env_checker=False,
                # outside gym.make's TimeLimit: names its truncations (info["truncation_reason"])
                additional_wrappers=(
                    gym.envs.registration.WrapperSpec(
                        "TruncationReason", "hoi_assist_env.envs.truncation:TruncationReason", {}
                    ),
                ),
            )


_register_envs()

"""``TruncationReason``: the step limit of ``gym.make`` named in ``info`` when it truncates.

``gym.make`` wraps the env in Gymnasium's ``TimeLimit`` (``spec.max_episode_steps``, or the
``max_episode_steps`` given to ``make``), which truncates without saying why. The registered
HOIAssist specs add this wrapper outside it (``additional_wrappers``): where the env named no
reason of its own (its time limit in simulated seconds, a physics warning), a truncation is the
step limit's, and ``info["truncation_reason"]`` says so. At construction it warns when that limit
would end episodes before the env's own ``max_episode_seconds``.
"""

from __future__ import annotations

import gymnasium as gym


class TruncationReason(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """See the module docstring. ``env``: a HOIAssist env as ``gym.make`` wraps it."""

    def __init__(self, env: gym.Env) -> None:
        gym.utils.RecordConstructorArgs.__init__(self)
        gym.Wrapper.__init__(self, env)
        self.max_episode_steps = None if env.spec is None else env.spec.max_episode_steps
        base = env.unwrapped
        interval = getattr(base, "decision_interval_s", None)
        seconds = getattr(getattr(base, "config", None), "max_episode_seconds", None)
        if self.max_episode_steps is not None and interval is not None and seconds is not None:
            if self.max_episode_steps * interval < seconds - 1e-9:
                gym.logger.warn(
                    f"max_episode_steps={self.max_episode_steps} steps of {interval:g} s end episodes at "
                    f"{self.max_episode_steps * interval:g} s, before max_episode_seconds={seconds:g}; "
                    f"pass max_episode_steps={int(-(-seconds // interval))} to gym.make for full episodes"
                )

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if truncated and "truncation_reason" not in info:
            info["truncation_reason"] = (
                f"step limit ({self.max_episode_steps} steps: max_episode_steps of gym.make)"
            )
        return obs, reward, terminated, truncated, info

"""The same assistance episodes as a dm_control environment, for DeepMind-style (``dm_env``) agents.

``load(subject=1)`` returns a :class:`dm_control.rl.control.Environment` whose
:class:`dm_control.mujoco.Physics` shares the model and data of the subject's world, and whose
:class:`AssistTask` runs the scripted human, the perception stream and the fetch-and-deliver
controller around each physics step (``before_step``: the request, the human's pose and the
robot's ctrl; the physics advances 16 substeps; ``after_step``: perception and scoring). So
dm_control's wrappers (for example ``dm_control.suite.wrappers.pixels``, which renders through
``physics.render``) and ``dm_env`` agents work unchanged.

Specs mirror :mod:`hoi_assist_env.envs.spaces` for the config's scenario: the action is an
int64 ``BoundedArray`` -- a scalar 0..6 in ``v1`` (0 = no request, k = fetch object k - 1), shape
(2,) in ``v0`` -- observations the same keys, shapes and bounds as the Gymnasium ``Dict``
(discrete entries as int64 bounded arrays). One ``step`` is one 30 Hz control step (the twin
has no decision interval: a dm_env agent that wants one repeats its action, or acts on every
step). Reward as in ``HOIAssist-v0``. The
episode ends with discount 0 when the script ends, and with discount 1 at the time limit or
on a physics warning (truncation).
"""

from __future__ import annotations

import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_env import specs
from gymnasium import spaces as gym_spaces

from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.envs.session import AssistSession, ControllerFactory
from hoi_assist_env.envs.spaces import ObservationEncoder, action_space, decode


def _spec(name: str, space) -> specs.Array:
    if isinstance(space, gym_spaces.Box):
        return specs.BoundedArray(space.shape, np.float32, space.low, space.high, name=name)
    if isinstance(space, gym_spaces.Discrete):
        return specs.BoundedArray((), np.int64, 0, int(space.n) - 1, name=name)
    if isinstance(space, gym_spaces.MultiDiscrete):
        return specs.BoundedArray(space.shape, np.int64, 0, space.nvec - 1, name=name)
    if isinstance(space, gym_spaces.MultiBinary):
        return specs.BoundedArray(space.shape, np.int64, 0, 1, name=name)
    raise TypeError(f"no dm_env spec for {type(space).__name__}")  # pragma: no cover


class AssistTask(control.Task):
    """Runs an :class:`AssistSession` around dm_control's physics steps.

    Args:
        session: the session whose world the physics wraps.
        random: seed or ``np.random.RandomState`` drawing each episode's seed.
    """

    def __init__(self, session: AssistSession, random: int | np.random.RandomState | None = None) -> None:
        self.session = session
        self._random = random if isinstance(random, np.random.RandomState) else np.random.RandomState(random)
        self.encoder = ObservationEncoder(session.world, session.config.max_episode_seconds, (640, 480))
        self._action_space = action_space(session.config.scenario)
        self._reward = 0.0
        self._result = None
        self.last_info: dict = {}

    @property
    def random(self) -> np.random.RandomState:
        return self._random

    def initialize_episode(self, physics) -> None:
        self.session.start(int(self._random.randint(0, 2**31 - 1)))
        self._result = None
        self._reward = 0.0

    def before_step(self, action, physics) -> None:
        label, refusal = decode(self.session.config.scenario, np.asarray(action))
        ctrl, events = self.session.before_physics(label)
        if refusal is not None:
            events.insert(0, {"kind": "request", "by": "agent", "accepted": False, "reason": refusal})
        physics.set_control(ctrl)

    def after_step(self, physics) -> None:
        self._result = self.session.after_physics()
        self._reward = float(self._result.reward)
        self.last_info = {"events": self._result.events, "truth": self.session.truth()}

    def action_spec(self, physics) -> specs.BoundedArray:
        """The Gymnasium env's action space as a dm_env spec (``v1``: a scalar 0..6, ``v0``: (2,))."""
        return _spec(
            "fetch" if isinstance(self._action_space, gym_spaces.Discrete) else "request", self._action_space
        )

    def observation_spec(self, physics) -> dict:
        return {k: _spec(k, s) for k, s in self.encoder.space.spaces.items()}

    def get_observation(self, physics) -> dict:
        s = self.session
        obs = self.encoder(s.frame, s.controller, s.time)
        return {
            k: np.asarray(v, dtype=np.float32 if v.dtype == np.float32 else np.int64) for k, v in obs.items()
        }

    def get_reward(self, physics) -> float:
        return self._reward

    def get_termination(self, physics) -> float | None:
        if self._result is None:
            return None
        if self._result.terminated:
            return 0.0
        if self._result.truncated:
            return 1.0
        return None


def load(
    subject: int = 1,
    random: int | np.random.RandomState | None = None,
    controller_factory: ControllerFactory | None = None,
    **config,
) -> control.Environment:
    """A dm_control environment of ``subject``'s assistance episodes.

    Args:
        subject: subject id 1..6 (fixed for the environment: the physics is built for one body).
        random: seed (or RandomState) of the episode seeds.
        controller_factory: as for ``HOIAssist-v0`` (tests swap in doubles).
        **config: :class:`~hoi_assist_env.envs.session.AssistConfig` fields; ``max_episode_seconds``
            becomes the dm_control time limit.
    """
    cfg = AssistConfig(**config)
    session = AssistSession(subject, cfg, controller_factory)
    physics = dm_mujoco.Physics(wrapper.MjData(session.world.data))  # shares the world's model and data
    task = AssistTask(session, random)
    return control.Environment(
        physics,
        task,
        time_limit=cfg.max_episode_seconds,
        n_sub_steps=session.world.n_substeps,
        legacy_step=False,  # the human's pose is written before the step: no stale mj_step1
    )

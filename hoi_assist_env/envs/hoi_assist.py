"""``hoi_assist_env/HOIAssist-v0`` and ``HOIAssist-v1``: the Gymnasium environment.

A thin front end over :class:`~hoi_assist_env.envs.session.AssistSession`: the agent is the
decision maker of the robot -- each step it may send one request to the fetch-and-deliver
controller (spaces in :mod:`hoi_assist_env.envs.spaces`): in ``v1`` which object to fetch
(``Discrete(7)``), in ``v0`` an ``<action, object>`` label. One step is one decision interval
(``decision_interval_s``: 0.5 s, 15 control steps, in ``v1``; one 30 Hz control step of 16 physics
substeps in ``v0``). The versions differ in the episode set-up (``scenario``,
:mod:`hoi_assist_env.envs.scenario`), the action and the decision interval.

Reward per control step (summed over a decision interval): ``-wait_cost_per_s * dt`` while the human waits, ``-wrong_fetch_penalty`` per
wrong delivery, ``-contact_penalty`` per robot-human contact onset (weights in
:class:`~hoi_assist_env.envs.session.AssistConfig`; defaults 1 per second, 5, 10).

``info`` (every step): ``truth`` only when the env was made with ``privileged_info=True``
(**privileged**: current label, planned and next planned labels, the script, what the human waits
for, which objects started away and which of them are distractors), ``controller_status``, ``controller_target``, ``events`` (requests, human asks,
deliveries, failures, contacts of this step), ``waiting``, ``scores`` (the episode's
:class:`EpisodeScores` so far, as a dict) and, when truncated, ``truncation_reason``. The reset
``info`` adds ``episode_seed``, ``scenario`` (which action the env takes: policies read it),
``decision_interval_s``, ``step_observations`` (whether steps carry every control step's
observation, ``info["step_observations"]``) and ``object_appearance``: (O, 17) appearance features of each
object in one observer image of the first state (what the ``gwr`` predictor's object network
reads), or None when the env was made with ``object_appearance=False`` (saves one off-screen
render per reset). Terminates when the script ends; truncates at ``max_episode_seconds``, on a
MuJoCo physics warning, or (made by ``gym.make``) at ``spec.max_episode_steps`` -- 1800 decisions
in ``v1`` (900 s, the longest default episode), 9000 in ``v0`` (300 s) -- each with its
``truncation_reason`` (the step limit's from :class:`~hoi_assist_env.envs.truncation.TruncationReason`).

Version history:

- v1: scenario ``v1`` -- scripts of 4-8 activities that follow each subject's routine, with long
  activities (15-90 s) that need nothing the robot fetches; the kitchen holds every fetchable
  object of the set that is not on the table, at least two of them distractors the script never
  needs (fetching one is a wrong fetch); ``max_episode_seconds`` 600 s (daily) or 900 s (lab)
  by default. The action names the object to fetch (``Discrete(1 + 6)``, every action a valid
  request); the agent decides every 0.5 s; ``spec.max_episode_steps`` 1800. Same observation
  space and reward as v0.
- v0: initial version (scenario ``v0``: 3 activities drawn from start weights; every away object
  is needed).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from hoi_assist_env.data.record import observe_appearance
from hoi_assist_env.envs.config import AssistConfig
from hoi_assist_env.envs.scenario import Scenario
from hoi_assist_env.envs.session import AssistSession, ControllerFactory
from hoi_assist_env.envs.spaces import ObservationEncoder, action_space, decode
from hoi_assist_env.envs.visual_crops import VISUAL_SPACES, VisualCrops
from hoi_assist_env.timing import CONTROL_HZ
from hoi_assist_env.world.anthropometry import DEFAULT_BODIES

CAMERAS = ("overview", "observer", "robot_head")
#: The control step (s): the controller, the human and the perception run at 30 Hz.
CONTROL_DT_S = 1.0 / CONTROL_HZ
#: Default seconds between the agent's decisions, per scenario: ``v1`` acts every 0.5 s (15
#: control steps, their rewards summed): a fetch takes ~30 s, and one decision per control step
#: put the decision that matters ~900 steps before its reward. ``v0``: every control step.
DECISION_INTERVAL_S: dict[str, float] = {"v0": CONTROL_DT_S, "v1": 0.5}


def episode_seed(reset_seed: int) -> int:
    """The session seed that ``reset(seed=reset_seed)`` plays when the subject is fixed (by the
    env or the ``subject`` option): the episode's scenario, motion, noise and robot start follow
    from it (:func:`~hoi_assist_env.envs.session.episode_generators`)."""
    rng, _ = gym.utils.seeding.np_random(int(reset_seed))
    return _draw_episode_seed(rng)


def _draw_episode_seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**31 - 1))


def control_steps_per_decision(decision_interval_s: float) -> int:
    """Control steps in one decision interval; ValueError unless it is a positive multiple of
    the control step (1/30 s)."""
    steps = float(decision_interval_s) / CONTROL_DT_S if np.isfinite(decision_interval_s) else np.nan
    if not (steps >= 1.0 - 1e-9 and abs(steps - round(steps)) < 1e-6):
        raise ValueError(
            f"decision_interval_s must be a positive multiple of the control step (1/{CONTROL_HZ} s), "
            f"e.g. {CONTROL_DT_S:.6f}, 0.1 or 0.5; got {decision_interval_s!r}"
        )
    return int(round(steps))


class HOIAssistEnv(gym.Env):
    """See the module docstring.

    Args:
        render_mode: ``None`` or ``"rgb_array"``.
        subject: subject id 1..6, or None to draw one per episode from the reset seed.
        noise: perception noise, ``"default"`` or ``"clean"``.
        max_episode_seconds: time limit, simulated seconds (None: the scenario's default,
            300 s in ``v0``; in ``v1`` 600 s daily, 900 s lab).
        camera: the camera :meth:`render` uses (``overview``, ``observer``, ``robot_head``).
        width: render width, pixels.
        height: render height, pixels.
        controller_factory: builds the controller (tests swap in doubles; default: the product's).
        object_appearance: render the observer image at reset for ``info["object_appearance"]``
            (needed by predictors with ``uses_appearance``, e.g. ``gwr``); False gives None.
        decision_interval_s: seconds between the agent's decisions, a multiple of the 1/30 s
            control step (None: :data:`DECISION_INTERVAL_S`, 0.5 s in ``v1``, one control step
            in ``v0``). One :meth:`step` runs that many control steps: the action's request goes
            to the controller in the first, the rewards are summed, ``info["events"]`` holds
            all of them, the observation is the last one's; an episode's end stops it early.
            The benchmarks act every control step (their predictors read every frame).
        step_observations: also put every control step's observation of the interval in
            ``info["step_observations"]`` (a list, the last one the step's observation): what
            a predictor that reads every frame needs when the agent decides less often
            (:class:`~hoi_assist_env.envs.policy.PredictorPolicy`,
            :class:`~hoi_assist_env.envs.forecast_observation.ForecastObservation`).
        visual_crops: also observe the entities' crops of the observer image, 2 Hz
            (``visual_crops``, ``visual_crops_new``: :mod:`~hoi_assist_env.envs.visual_crops`;
            one 160 x 120 off-screen render every 15 control steps), for predictors with
            ``uses_visual`` (the two-level ``gcn`` with ``visual=True``). Default False.
        privileged_info: put ``info["truth"]`` (the script, the current and next planned label,
            what the human waits for, which objects started away) in every step's info --
            **privileged**, for the oracle policy, the benchmarks' timelines and the demo's
            captions; False (default): no truth in ``info``, so a wrapper that feeds ``info`` to an
            agent cannot leak the answer.
        **config: any other :class:`AssistConfig` field (``scenario``, ``activity_set``,
            ``n_activities``, ``p_away``, ``perception``, ``ask_after_s``, reward weights,
            ``clearance_m``). ``gym.make("hoi_assist_env/HOIAssist-v1")`` sets ``scenario="v1"``.

    Reset options: ``subject`` (1..6) and ``scenario`` (a
    :class:`~hoi_assist_env.envs.scenario.Scenario` of that subject to play instead of the
    drawn one: replaying a set-up, or a test's hand-made one).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": CONTROL_HZ}

    def __init__(
        self,
        render_mode: str | None = None,
        subject: int | None = None,
        noise: str = "default",
        max_episode_seconds: float | None = None,
        camera: str = "overview",
        width: int = 640,
        height: int = 480,
        controller_factory: ControllerFactory | None = None,
        object_appearance: bool = True,
        privileged_info: bool = False,
        decision_interval_s: float | None = None,
        step_observations: bool = False,
        visual_crops: bool = False,
        **config: object,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"unknown render_mode {render_mode!r}; valid: {self.metadata['render_modes']} or None"
            )
        if subject is not None and subject not in range(1, len(DEFAULT_BODIES) + 1):
            raise ValueError(f"unknown subject {subject!r}; valid: 1..{len(DEFAULT_BODIES)} or None (random)")
        if camera not in CAMERAS:
            raise ValueError(f"unknown camera {camera!r}; valid: {list(CAMERAS)}")
        valid = set(AssistConfig.__dataclass_fields__) - {"noise", "max_episode_seconds"}
        unknown = sorted(set(config) - valid)
        if unknown:
            raise TypeError(f"unknown option(s) {unknown}; valid options: {sorted(valid)}")
        self.config = AssistConfig(noise=noise, max_episode_seconds=max_episode_seconds, **config)
        if decision_interval_s is None:
            decision_interval_s = DECISION_INTERVAL_S[self.config.scenario]
        self.control_steps_per_decision = control_steps_per_decision(decision_interval_s)
        self.decision_interval_s = self.control_steps_per_decision * CONTROL_DT_S
        self.step_observations = bool(step_observations)
        self.render_mode = render_mode
        self.fixed_subject = subject
        self.camera = camera
        self.width, self.height = int(width), int(height)
        self._factory = controller_factory
        self.object_appearance = bool(object_appearance)
        self.visual_crops = bool(visual_crops)
        self._crops = VisualCrops() if self.visual_crops else None
        self.privileged_info = bool(privileged_info)
        self._sessions: dict[int, AssistSession] = {}
        self.session = self._session(subject or 1)
        self.action_space = action_space(self.config.scenario)
        self.observation_space = self._encoder.space
        if self._crops is not None:
            self.observation_space = spaces.Dict({**self._encoder.space.spaces, **VISUAL_SPACES})
        self._renderer = None
        #: the 320 x 240 observer renderer of ``object_appearance``, kept across resets
        self._appearance_renderer = None
        self._needs_reset = True

    def _session(self, subject: int) -> AssistSession:
        if subject not in self._sessions:
            self._sessions[subject] = AssistSession(subject, self.config, self._factory)
        session = self._sessions[subject]
        self._encoder = ObservationEncoder(session.world, self.config.max_episode_seconds, (640, 480))
        for attr in ("_renderer", "_appearance_renderer"):
            renderer = getattr(self, attr, None)
            if renderer is not None and renderer.world is not session.world:
                renderer.close()
                setattr(self, attr, None)
        return session

    # ------------------------------------------------------------------ gym API
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        unknown = sorted(set(options) - {"subject", "scenario"})
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; valid: ['scenario', 'subject']")
        scenario = options.get("scenario")
        if scenario is not None and not isinstance(scenario, Scenario):
            raise ValueError(f"reset option 'scenario' must be a Scenario, got {type(scenario).__name__}")
        subject = options.get("subject", self.fixed_subject if scenario is None else scenario.subject_id)
        if subject is None:
            subject = int(self.np_random.integers(1, len(DEFAULT_BODIES) + 1))
        elif subject not in range(1, len(DEFAULT_BODIES) + 1):
            raise ValueError(f"unknown subject {subject!r}; valid: 1..{len(DEFAULT_BODIES)}")
        self.session = self._session(int(subject))
        session_seed = _draw_episode_seed(self.np_random)
        frame = self.session.start(session_seed, scenario)
        self._needs_reset = False
        if self._crops is not None:
            camera = self.session.stream.camera
            self._crops.start(self.session.world, frame, (camera.width, camera.height))
        obs = self._observe(frame)
        info = self._info([], waiting=False)
        info["episode_seed"] = session_seed
        info["scenario"] = self.config.scenario
        info["decision_interval_s"] = self.decision_interval_s
        info["step_observations"] = self.step_observations
        info["visual_crops"] = self.visual_crops
        info["object_appearance"] = self._appearance() if self.object_appearance else None
        return obs, info

    def _observe(self, frame) -> dict:
        """The observation of ``frame`` now (with the held crop set when ``visual_crops``)."""
        obs = self._encoder(frame, self.session.controller, self.session.time)
        return obs if self._crops is None else self._crops.add(obs)

    def _appearance(self) -> np.ndarray:
        if self._appearance_renderer is None:
            from hoi_assist_env.viz.render import SceneRenderer

            self._appearance_renderer = SceneRenderer(self.session.world, 320, 240)
        return observe_appearance(self.session.world, renderer=self._appearance_renderer)

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError("call reset() before step(), and again after an episode ends")
        label, refusal = decode(self.config.scenario, action)
        session = self.session
        reward, events, step_obs = 0.0, [], []
        for k in range(self.control_steps_per_decision):
            ctrl, _ = session.before_physics(label if k == 0 else None)
            session.world.step(ctrl)
            result = session.after_physics()
            if self._crops is not None:
                self._crops.advance(result.frame)
            reward += float(result.reward)
            events.extend(result.events)
            if self.step_observations:
                step_obs.append(self._observe(result.frame))
            if result.terminated or result.truncated:
                break
        if refusal is not None:
            events.insert(
                0,
                {
                    "time_s": session.time,
                    "kind": "request",
                    "by": "agent",
                    "accepted": False,
                    "reason": refusal,
                },
            )
        truncated, reason = bool(result.truncated), result.truncation_reason
        obs = step_obs[-1] if step_obs else self._observe(result.frame)
        info = self._info(events, result.waiting)
        if self.step_observations:
            info["step_observations"] = step_obs
        if reason is not None:
            info["truncation_reason"] = reason
        if result.terminated or truncated:
            self._needs_reset = True
        return obs, reward, bool(result.terminated), truncated, info

    def _info(self, events: list[dict], waiting: bool) -> dict:
        session = self.session
        controller = session.controller
        info = {"truth": session.truth()} if self.privileged_info else {}
        return info | {
            "controller_status": str(getattr(controller.status, "value", controller.status)),
            "controller_target": controller.target,
            "events": events,
            "waiting": bool(waiting),
            "scores": session.scores.as_dict(),
            "subject": session.profile.subject_id,
        }

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; make the env with render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from hoi_assist_env.viz.render import SceneRenderer

            self._renderer = SceneRenderer(self.session.world, self.width, self.height)
        return self._renderer.rgb(self.camera)

    def close(self) -> None:
        for attr in ("_renderer", "_appearance_renderer"):
            renderer = getattr(self, attr)
            if renderer is not None:
                renderer.close()
                setattr(self, attr, None)
        if self._crops is not None:
            self._crops.close()

"""HOIAssist-v0 throughput: env steps per second with the oracle policy and the controller active.

Usage: python benchmarks/env_speed.py [--episodes 2] [--subject 1] [--seed 0] [--perception camera|oracle]
       [--teleport] [--ik-rate-hz 30] [--visual-crops] [--vector] [--out DIR]

Prints, without rendering: env steps per second and the multiple of real time (one step =
1/30 s), the ratio of env step time to ``mj_step`` time (the world's physics step, measured in
the same run: the figure that does not depend on the machine), the slowest 1% of steps against
the median step, the median ``reset()``, the share of step time spent inside ``mj_step``
against our Python (human, perception, controller, bookkeeping), the controller's share, peak resident
memory of the process holding one environment, and (``--vector``) the scaling of
``AsyncVectorEnv`` over 2 processes (the same episode in each worker, then two different ones).
``--teleport`` swaps the controller for the test double that teleports objects
(``tests/envs/doubles.py``): the environment's own cost, without the robot's.
``--visual-crops`` makes the env with ``visual_crops=True`` (the entities' crops, one 160 x 120
render every 15 control steps): its cost, against a run without.
Targets: >= 20x real time on one core (step / ``mj_step`` <= 2.0), the slowest 1% of steps
within 10x the median, ``reset()`` median <= 100 ms, < 500 MB. Printed, never asserted.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(1, str(Path(__file__).resolve().parents[1]))  # tests.envs.doubles for --teleport

import numpy as np  # noqa: E402
from _record import SpeedRecord, add_out_argument  # noqa: E402
from _timing import Timed  # noqa: E402

from hoi_assist_env.envs import HOIAssistEnv  # noqa: E402
from hoi_assist_env.envs.policy import PredictorPolicy  # noqa: E402
from hoi_assist_env.envs.session import default_controller  # noqa: E402
from hoi_assist_env.perception.modes import PERCEPTION_MODES  # noqa: E402
from hoi_assist_env.predictors import make_predictor  # noqa: E402
from hoi_assist_env.timing import CONTROL_HZ, steps_per_update  # noqa: E402


@dataclass
class EpisodeTimes:
    """What :func:`single` measures over its episodes (seconds)."""

    step_s: list[float] = field(default_factory=list)  # each env step's wall time
    reset_s: list[float] = field(default_factory=list)
    wall: float = 0.0  # the episodes' loops: policy and env steps
    ik_skipped: int = 0  # control steps without an IK solve (physical controller)
    ik_held: int = 0  # control steps that reused the last solve's rates (IK below 30 Hz)
    perceive_s: float = 0.0  # the perception stream's frames
    perceive_calls: int = 0


def _run_episodes(env, policy, episodes: int, seed: int, record: SpeedRecord, teleport: bool) -> EpisodeTimes:
    times = EpisodeTimes()
    for i in range(episodes):
        start = time.perf_counter()
        obs, info = env.reset(seed=seed + i)
        times.reset_s.append(time.perf_counter() - start)
        observe = Timed(env.session.stream.observe)  # the stream is made anew by each reset
        env.session.stream.observe = observe
        policy.reset(info)
        start = time.perf_counter()
        while True:
            action = policy.act(obs, info)
            t0 = time.perf_counter()
            obs, _, terminated, truncated, info = env.step(action)
            times.step_s.append(time.perf_counter() - t0)
            if terminated or truncated:
                break
        times.wall += time.perf_counter() - start
        times.perceive_s += observe.seconds
        times.perceive_calls += observe.calls
        if not teleport:
            times.ik_skipped += env.session.controller.body.ik_skipped  # reset with each episode
            times.ik_held += env.session.controller.body.ik_held
        s = info["scores"]
        record.note(
            f"  episode {i}: {s['duration_s']:.1f} s simulated, wait {s['human_wait_s']:.1f} s, "
            f"deliveries {s['deliveries']}, failed {s['failed_fetches']}"
        )
    return times


def _record_figures(
    record: SpeedRecord,
    times: EpisodeTimes,
    world_step: Timed,
    controller_step: Timed,
    what: str,
    teleport: bool,
) -> None:
    per_step = np.asarray(times.step_s)
    steps, wall = per_step.size, times.wall
    rate = steps / wall
    record.figure(
        f"env steps per second: {what}",
        f"{rate:.0f} steps/s = {rate / 30:.1f}x real time" + ("" if teleport else " (target 20x)"),
    )
    median, p99 = np.median(per_step), np.percentile(per_step, 99)
    mj_step_ms = 1e3 * world_step.seconds / max(world_step.calls, 1)
    record.figure(
        "env step time against `mj_step`'s, measured in the same run",
        f"{1e3 * per_step.mean():.2f} ms against {mj_step_ms:.2f} ms: ratio {1e3 * per_step.mean() / mj_step_ms:.1f} "
        "(target <= 2.0)",
    )
    record.figure(
        "the slowest 1% of steps",
        f"from {1e3 * p99:.1f} ms = {p99 / median:.1f}x the median step of {1e3 * median:.2f} ms (target <= 10x); "
        f"the slowest {1e3 * per_step.max():.0f} ms",
    )
    record.figure(
        f"`reset()` median over {len(times.reset_s)}",
        f"{1e3 * np.median(times.reset_s):.0f} ms (target <= 100 ms; the first of a process "
        f"{1e3 * times.reset_s[0]:.0f} ms)",
    )
    record.figure(
        "share of step time",
        f"`mj_step` {100 * world_step.seconds / wall:.0f}%, controller {100 * controller_step.seconds / wall:.0f}%, "
        f"the rest of our Python {100 * (wall - world_step.seconds - controller_step.seconds) / wall:.0f}%"
        + (
            ""
            if teleport
            else f"; IK solve skipped (arms at rest, nobody near) on {100 * times.ik_skipped / steps:.0f}% of steps"
            + (
                f", the last solve's rates held on {100 * times.ik_held / steps:.0f}%"
                if times.ik_held
                else ""
            )
        ),
    )
    record.figure(
        "perception frame (`PerceptionStream.observe`: the skeleton, the objects, occlusion rays, default noise)",
        f"{1e3 * times.perceive_s / max(times.perceive_calls, 1):.2f} ms mean over {times.perceive_calls} frames",
    )
    record.figure(
        "peak resident memory, one environment with its controller and the oracle policy",
        f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB (target < 500 MB)",
    )


def single(
    record: SpeedRecord,
    episodes: int,
    subject: int,
    seed: int,
    perception: str,
    teleport: bool,
    ik_rate_hz: float = CONTROL_HZ,
    visual_crops: bool = False,
) -> None:
    factory = None
    if teleport:
        from tests.envs.doubles import teleport_factory as factory
    elif ik_rate_hz != CONTROL_HZ:
        factory = partial(default_controller, ik_rate_hz=ik_rate_hz)
    env = HOIAssistEnv(
        subject=subject,
        perception=perception,
        privileged_info=True,  # the oracle reads the script
        controller_factory=factory,
        visual_crops=visual_crops,
    )
    policy = PredictorPolicy(make_predictor("oracle"))
    world_step = Timed(env.session.world.step)
    env.session.world.step = world_step
    controller_step = Timed(env.session.controller.step)
    env.session.controller.step = controller_step
    times = _run_episodes(env, policy, episodes, seed, record, teleport)
    what = (
        f"HOIAssist-v0, {episodes} episode(s) from seed {seed}, no rendering, oracle policy, "
        + (
            "the teleporting controller double (the environment's own cost)"
            if teleport
            else f"physical controller, {perception} perception"
            + ("" if ik_rate_hz == CONTROL_HZ else f", IK at {ik_rate_hz:g} Hz")
        )
        + (", with the entities' crops (visual_crops=True)" if visual_crops else "")
    )
    _record_figures(record, times, world_step, controller_step, what, teleport)
    env.close()


class _StepTimedEnv(HOIAssistEnv):
    """``HOIAssistEnv`` that sums the CPU time of its own steps (read from a worker with
    ``AsyncVectorEnv.get_attr``)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.step_cpu_s, self.steps_taken = 0.0, 0

    def step(self, action):
        cpu = time.process_time()
        try:
            return super().step(action)
        finally:
            self.step_cpu_s += time.process_time() - cpu
            self.steps_taken += 1


def _make(subject: int) -> HOIAssistEnv:
    return _StepTimedEnv(subject=subject)


def _run_vector(subjects: list[int], seeds: list[int], steps: int) -> tuple[float, list[float]]:
    """Env steps per second in all, and each worker's CPU ms per step, of ``steps`` vector steps
    of ``AsyncVectorEnv`` workers (one per subject, reset with ``seeds``) sending no requests
    (the human still asks for what it waits for, so the robot works)."""
    import gymnasium as gym

    n = len(subjects)
    envs = gym.vector.AsyncVectorEnv([partial(_make, s) for s in subjects], context="spawn")
    try:
        envs.reset(seed=seeds)
        action = np.zeros((n, 2), dtype=np.int64)
        start = time.perf_counter()
        for _ in range(steps):
            envs.step(action)
        wall = time.perf_counter() - start
        cpu = envs.get_attr("step_cpu_s")
        taken = envs.get_attr("steps_taken")
    finally:
        envs.close()
    return n * steps / wall, [1e3 * c / max(k, 1) for c, k in zip(cpu, taken)]


def vector(record: SpeedRecord, steps: int, subject: int, seed: int) -> None:
    """Scaling over 1 and 2 processes on the same episode, then 2 different episodes.

    An ``AsyncVectorEnv`` steps its workers in lockstep: each vector step waits for the slowest
    worker. Scaling is measured with the same episode in every worker (equal work); with
    different episodes the throughput follows the busiest one (printed per worker).
    """
    rates, cpu = {}, {}
    for n in (1, 2):
        rates[n], cpu[n] = _run_vector([subject] * n, [seed] * n, steps)
    record.figure(
        f"`AsyncVectorEnv` over 1 and 2 processes, {steps} steps, the same episode in each worker "
        f"(subject {subject}, seed {seed}; no agent requests: the human asks, so the robot works)",
        f"x1 {rates[1]:.0f}, x2 {rates[2]:.0f} env steps/s in all (x2: {rates[2] / 30:.1f}x real time): "
        f"{rates[2] / rates[1]:.2f}x scaling; worker CPU per step x1 {cpu[1][0]:.2f} ms, "
        f"x2 {' / '.join(f'{c:.2f}' for c in cpu[2])} ms",
    )
    rate, two = _run_vector([subject, subject + 1], [seed, seed + 1], steps)
    record.figure(
        f"`AsyncVectorEnv` x2, different episodes (subjects {subject}, {subject + 1}; seeds {seed}, {seed + 1})",
        f"{rate:.0f} env steps/s in all; worker CPU per step {' / '.join(f'{c:.2f}' for c in two)} ms "
        "(lockstep: each vector step waits for the busier worker)",
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--subject", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--perception", default="camera", choices=PERCEPTION_MODES)
    parser.add_argument(
        "--vector", action="store_true", help="also time AsyncVectorEnv over 1 and 2 processes"
    )
    parser.add_argument("--vector-steps", type=int, default=600)
    parser.add_argument(
        "--teleport",
        action="store_true",
        help="the teleporting controller double: the environment's own cost",
    )
    parser.add_argument(
        "--ik-rate-hz",
        type=float,
        default=float(CONTROL_HZ),
        help="the controller's IK rate: 30 (every control step, the default), 15, 10, ...",
    )
    parser.add_argument(
        "--visual-crops", action="store_true", help="observe the entities' crops (visual_crops=True)"
    )
    add_out_argument(parser)
    args = parser.parse_args()
    if args.teleport and args.ik_rate_hz != CONTROL_HZ:
        parser.error("--ik-rate-hz applies to the physical controller, not to --teleport")
    try:
        steps_per_update(args.ik_rate_hz, "--ik-rate-hz")
    except ValueError as err:
        parser.error(str(err))
    record = SpeedRecord()
    single(
        record,
        args.episodes,
        args.subject,
        args.seed,
        args.perception,
        args.teleport,
        args.ik_rate_hz,
        args.visual_crops,
    )
    if args.vector:
        vector(record, args.vector_steps, args.subject, args.seed)
    record.write(args.out)


if __name__ == "__main__":
    main()

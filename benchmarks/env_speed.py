"""HOIAssist-v0 throughput: env steps per second with the oracle policy and the controller active.

Usage: python benchmarks/env_speed.py [--episodes 2] [--subject 1] [--seed 0] [--vector]

Prints, without rendering: env steps per second and the multiple of real time (one step =
1/30 s), the ratio of env step time to ``mj_step`` time (the world's physics step, measured in
the same run: the figure that does not depend on the machine), the slowest 1% of steps against
the median step, the median ``reset()``, the share of step time spent inside ``mj_step``
against our Python (human, perception, controller, bookkeeping), the controller's share, peak resident
memory of the process holding one environment, and (``--vector``) the scaling of
``AsyncVectorEnv`` over 2 processes (the same episode in each worker, then two different ones).
Targets: >= 20x real time on one core (step / ``mj_step`` <= 2.0), the slowest 1% of steps
within 10x the median, ``reset()`` median <= 100 ms, < 500 MB. Printed, never asserted.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from functools import partial
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _machine import machine_description  # noqa: E402
from _timing import Timed  # noqa: E402

from hoi_assist_env.envs import HOIAssistEnv  # noqa: E402
from hoi_assist_env.envs.policy import PredictorPolicy  # noqa: E402
from hoi_assist_env.predictors import make_predictor  # noqa: E402


def single(episodes: int, subject: int, seed: int, perception: str) -> None:
    env = HOIAssistEnv(
        subject=subject, perception=perception, privileged_info=True
    )  # the oracle reads the script
    policy = PredictorPolicy(make_predictor("oracle"))
    world_step = Timed(env.session.world.step)
    env.session.world.step = world_step
    controller_step = Timed(env.session.controller.step)
    env.session.controller.step = controller_step
    steps, wall, skipped = 0, 0.0, 0
    step_s: list[float] = []  # each env step's wall time
    reset_s: list[float] = []
    for i in range(episodes):
        start = time.perf_counter()
        obs, info = env.reset(seed=seed + i)
        reset_s.append(time.perf_counter() - start)
        policy.reset(info)
        start = time.perf_counter()
        while True:
            action = policy.act(obs, info)
            t0 = time.perf_counter()
            obs, _, terminated, truncated, info = env.step(action)
            step_s.append(time.perf_counter() - t0)
            steps += 1
            if terminated or truncated:
                break
        wall += time.perf_counter() - start
        skipped += env.session.controller.body.ik_skipped  # reset with each episode
        s = info["scores"]
        print(
            f"  episode {i}: {s['duration_s']:.1f} s simulated, wait {s['human_wait_s']:.1f} s, "
            f"deliveries {s['deliveries']}, failed {s['failed_fetches']}"
        )
    rate = steps / wall
    print(
        f"env steps/s (no rendering, oracle policy, {perception} perception): {rate:.0f} = {rate / 30:.1f}x real time"
    )
    per_step = np.asarray(step_s)
    median, p99 = np.median(per_step), np.percentile(per_step, 99)
    mj_step_ms = 1e3 * world_step.seconds / max(world_step.calls, 1)
    print(
        f"  env step {1e3 * per_step.mean():.2f} ms mean against mj_step {mj_step_ms:.2f} ms in the same run: "
        f"ratio {1e3 * per_step.mean() / mj_step_ms:.1f} (target <= 2.0)"
    )
    print(
        f"  step time median {1e3 * median:.2f} ms, slowest 1% from {1e3 * p99:.1f} ms = {p99 / median:.1f}x the median "
        f"(target <= 10x), slowest {1e3 * per_step.max():.0f} ms; reset() median {1e3 * np.median(reset_s):.0f} ms "
        f"over {len(reset_s)} (target <= 100 ms)"
    )
    print(
        f"  share of step time: mj_step {100 * world_step.seconds / wall:.0f}%, "
        f"controller {100 * controller_step.seconds / wall:.0f}%, "
        f"rest of our Python {100 * (wall - world_step.seconds - controller_step.seconds) / wall:.0f}%"
    )
    print(f"  IK solves skipped (arms at rest, nobody near): {100 * skipped / steps:.0f}% of steps")
    print(f"  peak resident memory: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")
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


def vector(steps: int, subject: int, seed: int) -> None:
    """Scaling over 1 and 2 processes on the same episode, then 2 different episodes.

    An ``AsyncVectorEnv`` steps its workers in lockstep: each vector step waits for the slowest
    worker. Scaling is measured with the same episode in every worker (equal work); with
    different episodes the throughput follows the busiest one (printed per worker).
    """
    rates = {}
    for n in (1, 2):
        rates[n], cpu = _run_vector([subject] * n, [seed] * n, steps)
        print(
            f"AsyncVectorEnv x{n}, the same episode in each worker (subject {subject}, seed {seed}): "
            f"{rates[n]:.0f} env steps/s in all ({rates[n] / 30:.1f}x real time); "
            f"worker CPU per step {' / '.join(f'{c:.2f}' for c in cpu)} ms"
        )
    print(f"  scaling 1 -> 2 processes: {rates[2] / rates[1]:.2f}x")
    rate, cpu = _run_vector([subject, subject + 1], [seed, seed + 1], steps)
    print(
        f"AsyncVectorEnv x2, different episodes (subjects {subject}, {subject + 1}; seeds {seed}, {seed + 1}): "
        f"{rate:.0f} env steps/s in all; worker CPU per step {' / '.join(f'{c:.2f}' for c in cpu)} ms "
        "(lockstep: each vector step waits for the busier worker)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2)
    parser.add_argument("--subject", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--perception", default="camera", choices=("camera", "oracle"))
    parser.add_argument(
        "--vector", action="store_true", help="also time AsyncVectorEnv over 1 and 2 processes"
    )
    parser.add_argument("--vector-steps", type=int, default=600)
    args = parser.parse_args()
    print(machine_description())
    single(args.episodes, args.subject, args.seed, args.perception)
    if args.vector:
        vector(args.vector_steps, args.subject, args.seed)


if __name__ == "__main__":
    main()

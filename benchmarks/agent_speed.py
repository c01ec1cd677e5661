"""The agent's env speed: wall time per decision of HOIAssist-v1 as the PPO baseline sees it.

Usage:
  python benchmarks/agent_speed.py [--decisions 2400] [--activities daily] [--seed 0]
      [--agent DIR] [--envs-for-budget 2] [--hours 2]

Steps ``make_agent_env`` (0.5 s decisions = 15 control steps, no truth, one fetch in flight)
for ``--decisions`` decisions over as many episodes as that takes, with seeded uniform random
actions -- or, with ``--agent DIR`` (a folder written by ``benchmarks/train_ppo.py``), with that
agent's own network and forecast predictor, so the forecast's and the network's cost are in the
figure. Prints wall ms per decision, the share inside ``mj_step`` (the world's physics step) and
inside the forecast predictor, the env's step time over ``mj_step`` time measured in the same
run (the machine-independent figure), the multiple of real time, and how many decisions and
episodes a training of ``--hours`` on ``--envs-for-budget`` env copies could see at this speed
(assuming copies scale linearly up to the machine's cores). Printed, never asserted.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine_description  # noqa: E402
from _timing import Timed  # noqa: E402

import hoi_assist_env.viz.gl  # noqa: E402, F401  (EGL before mujoco)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--decisions", type=int, default=2400, help="decisions to time (default 2400)")
    parser.add_argument("--activities", default="daily", choices=("daily", "lab"))
    parser.add_argument("--seed", type=int, default=0, help="first episode seed and the actions' seed")
    parser.add_argument("--agent", help="a trained agent's folder: act with its network and forecast")
    parser.add_argument("--envs-for-budget", type=int, default=2, help="env copies of the projected training")
    parser.add_argument("--hours", type=float, default=2.0, help="length of the projected training (h)")
    args = parser.parse_args(argv)
    if args.decisions < 1 or args.envs_for_budget < 1 or not args.hours > 0:
        parser.error("--decisions and --envs-for-budget must be positive integers, --hours positive")

    import numpy as np

    from hoi_assist_env.envs.agent import AgentSetup, make_agent_env
    from hoi_assist_env.envs.hoi_assist import CONTROL_DT_S

    policy, predictor = None, None
    setup = AgentSetup(activity_set=args.activities)
    if args.agent is not None:
        from hoi_assist_env.envs.ppo_policy import PPOPolicy

        try:
            policy = PPOPolicy(args.agent)
        except (ValueError, ImportError) as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        setup, predictor = policy.setup, policy.predictor
        if setup.activity_set != args.activities:
            print(f"  (the agent learned on {setup.activity_set!r}: timing that set)")
    env = make_agent_env(setup, predictor)
    world_step = Timed(None)

    def instrument() -> None:
        """Time the physics of the world the env holds now (a reset may build a new one)."""
        world = env.unwrapped.session.world
        if not isinstance(world.step, Timed):
            world_step.fn = world.step
            world.step = world_step

    observe = None
    if predictor is not None:
        observe = Timed(predictor.observe)
        predictor.observe = observe
    rng = np.random.default_rng(args.seed)
    steps_per_decision = int(round(setup.decision_interval_s / CONTROL_DT_S))
    print(machine_description())
    decisions = episodes = control_steps = 0
    simulated = wall = act_s = 0.0
    obs, _ = env.reset(seed=args.seed)
    instrument()
    while decisions < args.decisions:
        start = time.perf_counter()
        if policy is None:
            action = int(rng.integers(env.action_space.n))
        else:
            action, _ = policy.model.predict(obs, deterministic=True)
            action = int(np.asarray(action).reshape(-1)[0])
        act_s += time.perf_counter() - start
        obs, _, terminated, truncated, info = env.step(action)
        wall += time.perf_counter() - start
        decisions += 1
        control_steps += steps_per_decision
        if terminated or truncated:
            episodes += 1
            simulated += float(info["scores"]["duration_s"])
            obs, _ = env.reset(seed=args.seed + episodes)
            instrument()
    simulated += float(env.unwrapped.session.time)
    env.close()
    per_decision = wall / decisions
    mj = world_step.seconds
    print(
        f"{decisions} decisions ({episodes} episodes finished, {control_steps} control steps, "
        f"{simulated:.0f} s simulated) in {wall:.1f} s wall"
    )
    print(
        f"  {1e3 * per_decision:.1f} ms per decision = {simulated / wall:.1f}x real time; "
        f"mj_step {100 * mj / wall:.0f}% of it"
        + (f", the forecast predictor {100 * observe.seconds / wall:.0f}%" if observe else "")
        + (f", the network {100 * act_s / wall:.0f}%" if policy is not None else "")
    )
    print(f"  env time over mj_step time (same run): {wall / mj:.2f}")
    budget = 3600.0 * args.hours * args.envs_for_budget
    per_episode = decisions / max(episodes, 1) if episodes else None
    line = f"  a {args.hours:g} h training on {args.envs_for_budget} copies: ~{budget / per_decision:,.0f} decisions"
    if per_episode is not None:
        line += f", ~{budget / per_decision / per_episode:,.0f} episodes of {per_episode:.0f} decisions"
    print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Train the PPO baseline on HOIAssist-v1 (Stable-Baselines3; `pip install .[rl]`).

Usage:
  python benchmarks/train_ppo.py --out DIR [--activities daily|lab] [--forecast markov]
      [--envs 2] [--steps 200000] [--max-hours 2] [--seed 0]
      [--n-steps 512] [--batch-size 256] [--gamma 0.995] [--ent-coef 0.01] [--learning-rate 3e-4]

Writes DIR/ppo.zip, ppo.json, episodes.csv, tensorboard/, learning_curve.png (and forecast.*
with --forecast); `hoi-assist benchmark assist --policy ppo --checkpoint ppo=DIR` then plays it
on the benchmark's paired episodes. Prints the training summary; nothing is asserted.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine_description  # noqa: E402

import hoi_assist_env.viz.gl  # noqa: E402, F401  (EGL before mujoco)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="folder for the trained agent and its logs")
    parser.add_argument("--activities", default="daily", choices=("daily", "lab"))
    parser.add_argument(
        "--forecast", help="a forecasting predictor whose need_probs the agent sees (e.g. markov)"
    )
    parser.add_argument("--envs", type=int, default=2, help="env copies, each in a subprocess (spawn)")
    parser.add_argument("--steps", type=int, default=200_000, help="decisions to train for, all copies")
    parser.add_argument("--max-hours", type=float, default=2.0, help="wall-time limit (hours)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--n-steps", type=int, default=512, help="rollout decisions per env copy")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--n-epochs", type=int, default=10)
    parser.add_argument("--gamma", type=float, default=0.995)
    parser.add_argument("--ent-coef", type=float, default=0.01)
    parser.add_argument("--learning-rate", type=float, default=3e-4)
    parser.add_argument("--device", default="cpu", help="torch device for the networks (cpu, cuda)")
    parser.add_argument("--torch-threads", type=int, default=1, help="torch threads in this process")
    args = parser.parse_args(argv)

    from hoi_assist_env.envs.agent import AgentSetup
    from hoi_assist_env.evaluation.ppo_training import PPOSettings, train_ppo
    from hoi_assist_env.predictors.registry import available_predictors

    if args.forecast is not None and args.forecast not in available_predictors():
        parser.error(f"unknown --forecast {args.forecast!r}; available predictors: {available_predictors()}")
    if args.torch_threads < 1:
        parser.error(f"--torch-threads must be a positive integer, got {args.torch_threads}")
    try:
        settings = PPOSettings(
            n_steps=args.n_steps,
            batch_size=args.batch_size,
            n_epochs=args.n_epochs,
            gamma=args.gamma,
            ent_coef=args.ent_coef,
            learning_rate=args.learning_rate,
        )
        setup = AgentSetup(activity_set=args.activities, forecast=args.forecast)
    except ValueError as err:
        parser.error(str(err))
    import torch

    torch.set_num_threads(args.torch_threads)
    print(machine_description())
    try:
        meta = train_ppo(
            args.out,
            setup,
            total_steps=args.steps,
            envs=args.envs,
            seed=args.seed,
            max_hours=args.max_hours,
            settings=settings,
            device=args.device,
        )
    except (ValueError, ImportError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    t = meta["training"]
    print(
        f"trained {t['env_steps']} decisions ({t['episodes']} episodes) in {t['wall_s']:.0f} s on "
        f"{t['envs']} env copies, stopped by {t['stopped_by']}"
    )
    print(f"wrote {Path(args.out).resolve()}/ppo.zip, ppo.json, episodes.csv, learning_curve.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())

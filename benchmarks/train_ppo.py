"""Train the PPO baseline on HOIAssist-v1 (Stable-Baselines3; `pip install .[rl]`).

Usage:
  python benchmarks/train_ppo.py --out DIR [--activities daily|lab] [--forecast markov]
      [--envs 2] [--steps 200000] [--max-hours 2] [--seed 0]
      [--n-steps 512] [--batch-size 256] [--gamma 0.995] [--ent-coef 0.01] [--learning-rate 3e-4]
      [--save-every-min 10]
  python benchmarks/train_ppo.py --out DIR --resume [--steps N] [--max-hours H] [--envs N]

Writes DIR/ppo.zip, ppo.json, episodes.csv, tensorboard/, learning_curve.png (and forecast.*
with --forecast), the agent saved every --save-every-min minutes too; --resume continues a training
that was cut off (or raises its limits) from the last save, with its own setup and hyper-parameters,
both limits counted over all its parts. `hoi-assist benchmark assist --policy ppo --checkpoint
ppo=DIR` then plays it on the benchmark's paired episodes. Prints the training summary; nothing is
asserted.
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
    parser.add_argument("--activities", choices=("daily", "lab"), help="activity set (default daily)")
    parser.add_argument(
        "--forecast", help="a forecasting predictor whose need_probs the agent sees (e.g. markov)"
    )
    parser.add_argument("--envs", type=int, help="env copies, each in a subprocess (spawn; default 2)")
    parser.add_argument("--steps", type=int, help="decisions to train for, all copies (default 200000)")
    parser.add_argument("--max-hours", type=float, help="wall-time limit, hours (default 2)")
    parser.add_argument("--seed", type=int, help="default 0")
    parser.add_argument("--n-steps", type=int, help="rollout decisions per env copy (default 512)")
    parser.add_argument("--batch-size", type=int, help="default 256")
    parser.add_argument("--n-epochs", type=int, help="default 10")
    parser.add_argument("--gamma", type=float, help="default 0.995")
    parser.add_argument("--ent-coef", type=float, help="default 0.01")
    parser.add_argument("--learning-rate", type=float, help="default 3e-4")
    parser.add_argument("--device", default="cpu", help="torch device for the networks (cpu, cuda)")
    parser.add_argument("--torch-threads", type=int, default=1, help="torch threads in this process")
    parser.add_argument(
        "--save-every-min", type=float, default=10.0, help="save the agent every N minutes of training"
    )
    parser.add_argument(
        "--resume",
        action="store_true",
        help="continue the training saved in --out (its setup and hyper-parameters; --steps, "
        "--max-hours and --envs may raise or change its limits)",
    )
    args = parser.parse_args(argv)

    from hoi_assist_env.envs.agent import AgentSetup
    from hoi_assist_env.evaluation.ppo_training import PPOSettings, resume_ppo, train_ppo
    from hoi_assist_env.predictors.registry import available_predictors

    hyper = ("n_steps", "batch_size", "n_epochs", "gamma", "ent_coef", "learning_rate")
    if args.resume:
        given = [
            f"--{k.replace('_', '-')}"
            for k in ("activities", "forecast", "seed", *hyper)
            if getattr(args, k) is not None
        ]
        if given:
            parser.error(
                f"--resume keeps the training's own setup and hyper-parameters; drop {', '.join(given)}"
            )
    if args.forecast is not None and args.forecast not in available_predictors():
        parser.error(f"unknown --forecast {args.forecast!r}; available predictors: {available_predictors()}")
    if args.torch_threads < 1:
        parser.error(f"--torch-threads must be a positive integer, got {args.torch_threads}")
    if not args.save_every_min > 0:
        parser.error(f"--save-every-min must be a positive number of minutes, got {args.save_every_min}")
    save_every_s = 60.0 * args.save_every_min
    import torch

    torch.set_num_threads(args.torch_threads)
    try:
        if args.resume:
            print(machine_description())
            meta = resume_ppo(args.out, args.steps, args.max_hours, args.envs, args.device, save_every_s)
        else:
            settings = PPOSettings(**{k: getattr(args, k) for k in hyper if getattr(args, k) is not None})
            chosen = {"activity_set": args.activities} if args.activities is not None else {}
            setup = AgentSetup(**chosen, forecast=args.forecast)
            limits = {
                "total_steps": args.steps,
                "envs": args.envs,
                "seed": args.seed,
                "max_hours": args.max_hours,
            }
            print(machine_description())
            meta = train_ppo(
                args.out,
                setup,
                **{k: v for k, v in limits.items() if v is not None},  # the rest: train_ppo's defaults
                settings=settings,
                device=args.device,
                save_every_s=save_every_s,
            )
    except (ValueError, ImportError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    t = meta["training"]
    print(
        f"trained {t['env_steps']} decisions ({t['episodes']} episodes) in {t['wall_s']:.0f} s on "
        f"{t['envs']} env copies, stopped by {t['stopped_by']}"
        + (f" ({len(t['parts'])} parts)" if len(t["parts"]) > 1 else "")
    )
    print(f"wrote {Path(args.out).resolve()}/ppo.zip, ppo.json, episodes.csv, learning_curve.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())

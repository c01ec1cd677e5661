"""Physics steps per second of the full world (robot, human, room, all objects).

Usage: python benchmarks/world_speed.py [--seconds 10] [--subject 1] [--seed 0] [--out DIR]

Runs the scripted robot tour (arms, grippers and base moving; objects resting), timing only
``mj_step``, and reports steps per second, the multiple of real time, and MuJoCo's own
per-stage timers. Printed, never asserted.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from _record import SpeedRecord, add_out_argument  # noqa: E402

from hoi_assist_env.robot.tour import default_tour, run_tour  # noqa: E402
from hoi_assist_env.world import build_world  # noqa: E402

#: The MuJoCo timers whose share of ``mj_step`` time is printed.
STAGES = (
    "mjTIMER_POS_COLLISION",
    "mjTIMER_POS_MAKE",
    "mjTIMER_CONSTRAINT",
    "mjTIMER_POS_KINEMATICS",
    "mjTIMER_POS_INERTIA",
)


def stage_shares(data: mujoco.MjData) -> str:
    """Each of :data:`STAGES`' share of the ``mj_step`` time ``data.timer`` has summed."""
    timers = {mujoco.mjtTimer(i).name: data.timer[i] for i in range(int(mujoco.mjtTimer.mjNTIMER))}
    step_total = timers["mjTIMER_STEP"].duration or 1.0
    return ", ".join(
        f"{name[8:].lower()} {100 * timers[name].duration / step_total:.1f}%"
        for name in STAGES
        if name in timers
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per repeat")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--subject", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    add_out_argument(parser)
    args = parser.parse_args()
    record = SpeedRecord()

    t0 = time.perf_counter()
    world = build_world(args.subject, seed=args.seed)
    build_s = time.perf_counter() - t0
    m = world.model
    record.figure(
        "world",
        f"{m.nbody} bodies, {m.nv} dofs, {m.nu} actuators, {m.ngeom} geoms; build {build_s * 1e3:.0f} ms",
    )
    record.figure(
        "physics step", f"{m.opt.timestep * 1e3:.4f} ms, {world.n_substeps} substeps per 1/30 s control step"
    )

    rates = []
    for _ in range(args.repeats):
        world.reset()
        tour = default_tour()
        steps = 0
        elapsed = 0.0

        def timed_step(model, data, nstep=1, mujoco_step=mujoco.mj_step):
            nonlocal steps, elapsed
            t = time.perf_counter()
            mujoco_step(model, data, nstep=nstep)
            elapsed += time.perf_counter() - t
            steps += nstep

        original = mujoco.mj_step
        mujoco.mj_step = timed_step
        try:
            while steps * m.opt.timestep < args.seconds:
                run_tour(world, tour)
        finally:
            mujoco.mj_step = original
        rates.append(steps / elapsed)
        ncon = world.data.ncon
    rate = float(np.median(rates))
    record.figure(
        "mj_step, full world, scripted robot tour",
        f"{rate:,.0f} steps/s (median of {args.repeats}) = {rate * m.opt.timestep:.1f}x real time, "
        f"{rate / world.n_substeps:,.0f} control steps/s; {ncon} contacts at the end",
    )
    record.figure("MuJoCo stage shares of mj_step time (MjData.timer)", stage_shares(world.data))
    record.write(args.out)


if __name__ == "__main__":
    main()

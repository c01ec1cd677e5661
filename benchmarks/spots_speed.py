"""Delivery-spot ranking speed: the per-spot point counts on the spot lattice against the full table.

Usage: python benchmarks/spots_speed.py [--points 20000] [--repeats 5] [--out DIR]

Counts, for every candidate spot of the reach zone, the bare-table points within half a spot
radius (3 cm) -- what ``DeliverySpots.ranked`` does with every head-camera look at the table --
once with ``SpotLattice.count_within`` (the spots a few lattice steps around each point) and
once with the full (spots, points) distance table it replaced, on seeded uniform points over the
zone and 0.3 m around it; checks that both count the same and prints the milliseconds per call
of each and their ratio (the machine-independent figure). Printed, never asserted.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402
from _record import SpeedRecord, add_out_argument  # noqa: E402

import hoi_assist_env.viz.gl  # noqa: E402, F401  (EGL before mujoco)
from hoi_assist_env.robot.delivery_spots import DeliverySpots, pairwise_distances  # noqa: E402
from hoi_assist_env.world import build_world  # noqa: E402


def per_call_ms(function, repeats: int) -> float:
    start = time.perf_counter()
    for _ in range(repeats):
        function()
    return (time.perf_counter() - start) / repeats * 1e3


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--points", type=int, default=20_000)
    parser.add_argument("--repeats", type=int, default=5)
    add_out_argument(parser)
    args = parser.parse_args()
    if args.points < 1 or args.repeats < 1:
        parser.error("--points and --repeats must be positive")
    world = build_world(1, seed=0)
    spots = DeliverySpots(world)
    zone = world.reach_zone
    rng = np.random.default_rng(0)
    lo, hi = zone.centre[:2] - zone.half_extents - 0.3, zone.centre[:2] + zone.half_extents + 0.3
    points = rng.uniform(lo, hi, size=(args.points, 2))
    radius = 0.03
    lattice = spots.lattice.count_within(points, radius)
    full = np.count_nonzero(pairwise_distances(spots.grid, points) < radius, axis=1)
    if not np.array_equal(lattice, full):
        print("error: the lattice and the full table count differently", file=sys.stderr)
        return 1
    lattice_ms = per_call_ms(lambda: spots.lattice.count_within(points, radius), args.repeats)
    full_ms = per_call_ms(
        lambda: np.count_nonzero(pairwise_distances(spots.grid, points) < radius, axis=1), args.repeats
    )
    record = SpeedRecord()
    record.figure(
        f"delivery-spot counts per head-camera look: {len(spots.grid)} spots x {args.points} points within "
        f"{100 * radius:.0f} cm, on the spot lattice vs the full distance table",
        f"{lattice_ms:.1f} ms vs {full_ms:.1f} ms per call ({full_ms / lattice_ms:.0f}x; identical counts)",
    )
    record.write(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

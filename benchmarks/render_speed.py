"""Off-screen rendering speed: frames per second from each camera at 320x240 and 640x480.

Usage: python benchmarks/render_speed.py [--frames 60] [--subject 1] [--out DIR]

Uses the settings the package renders with (no shadows, no multisampling; see the README) and,
for comparison, the same scene with shadows and 4x multisampling turned back on. Printed,
never asserted.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import hoi_assist_env.viz.gl  # noqa: E402,F401  (selects EGL before mujoco loads)

# isort: split
from _record import SpeedRecord, add_out_argument  # noqa: E402

from hoi_assist_env.viz.render import CAMERAS, SceneRenderer  # noqa: E402
from hoi_assist_env.world import build_world  # noqa: E402

SIZES = ((320, 240), (640, 480))


def fps(renderer: SceneRenderer, camera: str, frames: int) -> float:
    renderer.rgb(camera)  # warm up
    start = time.perf_counter()
    for _ in range(frames):
        renderer.rgb(camera)
    return frames / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--subject", type=int, default=1)
    add_out_argument(parser)
    args = parser.parse_args()
    record = SpeedRecord()
    world = build_world(args.subject)
    for w, h in SIZES:
        rates = []
        for camera in CAMERAS:
            with SceneRenderer(world, w, h) as r:
                rates.append(fps(r, camera, args.frames))
        record.figure(
            f"off-screen fps at {w}x{h} ({' / '.join(CAMERAS)}), package settings",
            " / ".join(f"{v:.0f}" for v in rates),
        )

    # The same scene with shadows and multisampling, for the record.
    world.model.vis.quality.shadowsize = 4096
    world.model.vis.quality.offsamples = 4
    for light in range(world.model.nlight):
        world.model.light_castshadow[light] = 1
    with SceneRenderer(world, 640, 480) as r:
        slow = fps(r, "overview", max(10, args.frames // 4))
    record.figure("overview 640x480 with shadows and 4x multisampling (for comparison)", f"{slow:.1f} fps")
    record.write(args.out)


if __name__ == "__main__":
    main()

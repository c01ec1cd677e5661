"""Record one fetch (the can from the counter, head-camera perception) as docs/media/fetch.mp4.

Usage: python benchmarks/fetch_video.py [--out docs/media/fetch.mp4] [--seed 0] [--object can]

Overview camera at 480x360, one frame every third control step (10 fps, played at 20 fps: 2x
speed), with the controller's status and the last event drawn on top.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import hoi_assist_env.viz.gl  # noqa: E402, F401
from hoi_assist_env.evaluation.fetch import REQUEST_LABELS  # noqa: E402
from hoi_assist_env.robot import FetchDeliverController  # noqa: E402
from hoi_assist_env.viz.overlay import caption  # noqa: E402
from hoi_assist_env.viz.render import SceneRenderer  # noqa: E402
from hoi_assist_env.viz.video import VideoWriter  # noqa: E402
from hoi_assist_env.world import build_world  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="docs/media/fetch.mp4")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--object", default="can", choices=sorted(REQUEST_LABELS))
    args = parser.parse_args()
    world = build_world(1, seed=args.seed)
    controller = FetchDeliverController(world, perception="camera")
    controller.request(REQUEST_LABELS[args.object])
    with SceneRenderer(world, 480, 360) as renderer, VideoWriter(args.out, fps=20) as video:
        k = 0
        while controller.busy and k < 3000:
            world.step(controller.step())
            if k % 3 == 0:
                last = controller.events[-1] if controller.events else None
                lines = [
                    f"t = {world.data.time:5.1f} s   {controller.status.value}",
                    "" if last is None else f"{last.kind}: {last.object} {last.detail}"[:60],
                ]
                video.append(caption(renderer.rgb("overview"), lines))
            k += 1
    print(f"{controller.status.value} after {world.data.time:.1f} s simulated; wrote {args.out}")


if __name__ == "__main__":
    main()

"""Write the README's and the docs' pictures of the scene and of the demo.

    python benchmarks/readme_figures.py scene [--out docs/media/scene.png]
    python benchmarks/readme_figures.py demo-frame --video outputs/demo.mp4 [--frame 1500] [--out docs/media/demo.png]

``scene``: the world as ``hoi-assist render-scene`` builds it (subject 1, seed 0), seen by the
overview, observer (dataset) and robot head cameras at 400x300 each, side by side (1200x300).
``demo-frame``: one frame of the video ``make demo`` writes (``hoi-assist demo``: frame 1500 is
the README's, 50 s into the episode), as a PNG.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import hoi_assist_env.viz.gl  # noqa: F401  (EGL before mujoco)

SCENE_CAMERAS = ("overview", "observer", "robot_head")


def scene(out: str, width: int = 400, height: int = 300) -> Path:
    from hoi_assist_env.viz.render import SceneRenderer
    from hoi_assist_env.viz.video import write_png
    from hoi_assist_env.world import build_world

    world = build_world(1, seed=0)
    with SceneRenderer(world, width, height) as renderer:
        tiles = [renderer.rgb(camera) for camera in SCENE_CAMERAS]
    return write_png(out, np.concatenate(tiles, axis=1))


def demo_frame(video: str, frame: int, out: str) -> Path:
    import imageio.v3 as iio

    from hoi_assist_env.viz.video import write_png

    if not Path(video).is_file():
        raise SystemExit(
            f"error: no video at {video}: run `make demo` (or `hoi-assist demo --out {video}`) first"
        )
    try:
        image = iio.imread(video, index=frame)
    except (IndexError, StopIteration):
        raise SystemExit(f"error: {video} has no frame {frame}") from None
    return write_png(out, np.asarray(image)[..., :3])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="figure", required=True)
    p = sub.add_parser("scene", help="the three cameras side by side")
    p.add_argument("--out", default="docs/media/scene.png")
    p = sub.add_parser("demo-frame", help="one frame of the demo video")
    p.add_argument("--video", default="outputs/demo.mp4")
    p.add_argument("--frame", type=int, default=1500)
    p.add_argument("--out", default="docs/media/demo.png")
    args = parser.parse_args()
    if args.figure == "scene":
        path = scene(args.out)
    else:
        if args.frame < 0:
            raise SystemExit(f"error: --frame must be >= 0, got {args.frame}")
        path = demo_frame(args.video, args.frame, args.out)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Write the README's and the docs' pictures of the scene and of the demo.

    python benchmarks/readme_figures.py scene [--out docs/media/scene.png]
    python benchmarks/readme_figures.py demo-frame --video outputs/demo.mp4 [--frame 1500] [--out docs/media/demo.png]
    python benchmarks/readme_figures.py subjects [--out docs/media/subjects.png]

``scene``: the world as ``hoi-assist render-scene`` builds it (subject 1, seed 0), seen by the
overview, observer (dataset) and robot head cameras at 400x300 each, side by side (1200x300).
``demo-frame``: one frame of the video ``make demo`` writes (``hoi-assist demo``: frame 1500 is
the README's, 50 s into the episode), as a PNG. ``subjects``: the six default subjects, each
1.5 s into one activity of a recorded dataset episode (``hoi-assist dataset``'s recorder, dataset
seed 0, the first episode index whose script holds it), seen by the observer camera at 300x270,
captioned with the subject's stature, dominant hand and the label, in a 3 x 2 grid (900x540).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import hoi_assist_env.viz.gl  # noqa: F401  (EGL before mujoco)

SCENE_CAMERAS = ("overview", "observer", "robot_head")
#: (subject, activity set, action, object) of each tile of the subjects figure
SUBJECT_ACTIVITIES = (
    (1, "daily", "drink", "mug"),
    (2, "daily", "talk", "phone"),
    (3, "daily", "pour_into_mug", "can"),
    (4, "daily", "eat", "biscuit_box"),
    (5, "lab", "check", "test_tube"),
    (6, "lab", "work", "laptop"),
)
#: frames into the activity's segment at which a tile is taken (1.5 s)
INTO_SEGMENT_FRAMES = 45


class _Captured(Exception):
    """Ends a recording once the tile is taken."""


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


def subject_tile(
    subject: int, activity_set: str, action: str, obj: str, width: int, height: int
) -> np.ndarray:
    """The observer camera's image :data:`INTO_SEGMENT_FRAMES` into ``(action, obj)`` of the first
    dataset episode of ``subject`` (dataset seed 0) whose script holds it, captioned."""
    from hoi_assist_env.data.record import record_episode
    from hoi_assist_env.human.subjects import subject_profile
    from hoi_assist_env.viz.overlay import caption
    from hoi_assist_env.viz.render import SceneRenderer
    from hoi_assist_env.vocabulary import label_id, label_name

    label = label_id(action, obj)
    taken: dict[str, np.ndarray] = {}
    frames_in = [0]

    def on_frame(world, current: int) -> None:
        frames_in[0] = frames_in[0] + 1 if current == label else 0
        if frames_in[0] == INTO_SEGMENT_FRAMES:
            with SceneRenderer(world, width, height) as renderer:
                taken["image"] = renderer.rgb("observer")
            raise _Captured

    for index in range(40):
        try:
            record_episode(subject, index, seed=0, activity_set=activity_set, on_frame=on_frame)
        except _Captured:
            profile = subject_profile(subject)
            hand = "right" if profile.dominant_side == "r" else "left"
            text = f"subject {subject} ({profile.body.height_m:.2f} m, {hand}): {label_name(label)}"
            return caption(taken["image"], [text])
    raise SystemExit(f"error: no episode of subject {subject} within 40 holds {label_name(label)}")


def subjects(out: str, only: int | None = None, width: int = 300, height: int = 270) -> Path:
    from hoi_assist_env.viz.video import write_png

    rows = [r for r in SUBJECT_ACTIVITIES if only is None or r[0] == only]
    tiles = [subject_tile(*row, width, height) for row in rows]
    if only is not None:
        return write_png(out, tiles[0])
    return write_png(
        out, np.concatenate([np.concatenate(tiles[:3], axis=1), np.concatenate(tiles[3:], axis=1)])
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="figure", required=True)
    p = sub.add_parser("scene", help="the three cameras side by side")
    p.add_argument("--out", default="docs/media/scene.png")
    p = sub.add_parser("demo-frame", help="one frame of the demo video")
    p.add_argument("--video", default="outputs/demo.mp4")
    p.add_argument("--frame", type=int, default=1500)
    p.add_argument("--out", default="docs/media/demo.png")
    p = sub.add_parser("subjects", help="the six subjects, each in one activity")
    p.add_argument("--out", default="docs/media/subjects.png")
    p.add_argument("--only", type=int, choices=[r[0] for r in SUBJECT_ACTIVITIES], help="one subject's tile")
    args = parser.parse_args()
    if args.figure == "scene":
        path = scene(args.out)
    elif args.figure == "subjects":
        path = subjects(args.out, args.only)
    else:
        if args.frame < 0:
            raise SystemExit(f"error: --frame must be >= 0, got {args.frame}")
        path = demo_frame(args.video, args.frame, args.out)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

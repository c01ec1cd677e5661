"""The ``hoi-assist`` command line: ``info``, ``render-scene``, ``dataset``, ``benchmark``, ``scenarios`` and ``demo``.

Run ``hoi-assist COMMAND --help`` for each command's options. Rendering commands select the
headless EGL backend unless ``MUJOCO_GL`` is already set. Exit status: 0 done, 1 the work
failed, 2 the command line was refused before any work, 130 interrupted
(:mod:`hoi_assist_env.cli_errors`).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import hoi_assist_env.viz.gl  # noqa: F401  (must precede the first mujoco import)
from hoi_assist_env.cli_benchmark_parsers import add_benchmark_parsers
from hoi_assist_env.cli_benchmarks import nonneg_seed, writable_dir, writable_file
from hoi_assist_env.cli_demo import SUBJECT_IDS, cmd_demo
from hoi_assist_env.cli_errors import (
    EXIT_FAILED,
    EXIT_INTERRUPTED,
    EXIT_REFUSED,
    USER_ERRORS,
    Refused,
    message,
    refusing,
)
from hoi_assist_env.perception.modes import PERCEPTION_MODES


def _world_args(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--subject", type=int, default=1, choices=SUBJECT_IDS, help="subject id (default 1)")
    parser.add_argument("--seed", type=int, default=0, help="non-negative seed (default 0)")


def cmd_info(args: argparse.Namespace) -> int:
    import mujoco
    import numpy as np

    from hoi_assist_env.world import OBJECTS, build_world

    with refusing():
        nonneg_seed(args.seed)
    world = build_world(args.subject, seed=args.seed)
    m, idx = world.model, world.index
    name = lambda kind, i: mujoco.mj_id2name(m, kind, i)  # noqa: E731
    robot_root = idx.body("mobile_base")
    robot_mass = float(m.body_subtreemass[robot_root])
    yumi_mass = float(m.body_subtreemass[idx.body("yumi_body")])
    print(
        f"hoi-assist world  subject {world.subject.subject_id} "
        f"(H {world.subject.height_m:.2f} m, M {world.subject.mass_kg:.0f} kg, {world.subject.handedness}-handed), "
        f"seed {world.seed}"
    )
    print(
        f"timestep {m.opt.timestep * 1e3:.4f} ms, {world.n_substeps} substeps per {1 / world.control_dt:.0f} Hz "
        f"control step; integrator {mujoco.mjtIntegrator(m.opt.integrator).name}, "
        f"cone {mujoco.mjtCone(m.opt.cone).name}, impratio {m.opt.impratio:g}"
    )
    print(
        f"counts: {m.nbody} bodies, {m.njnt} joints, {m.nq} qpos, {m.nv} dofs, {m.nu} actuators, "
        f"{m.ngeom} geoms, {m.nsite} sites, {m.ncam} cameras"
    )
    print(
        f"robot mass {robot_mass:.1f} kg (YuMi {yumi_mass:.1f} kg, base and mast {robot_mass - yumi_mass:.1f} kg)"
    )
    print("\nbodies:")
    print("  " + ", ".join(name(mujoco.mjtObj.mjOBJ_BODY, i) for i in range(1, m.nbody)))
    print("\njoints (range):")
    for j in range(m.njnt):
        jtype = mujoco.mjtJoint(m.jnt_type[j]).name[6:].lower()
        rng = f"[{m.jnt_range[j, 0]:+.4f}, {m.jnt_range[j, 1]:+.4f}]" if m.jnt_limited[j] else "unlimited"
        print(f"  {name(mujoco.mjtObj.mjOBJ_JOINT, j):28s} {jtype:6s} {rng}")
    print("\nactuators (ctrl is a velocity: m/s or rad/s; range, force limit in N or N m):")
    for a in range(m.nu):
        lo, hi = m.actuator_ctrlrange[a]
        print(
            f"  {name(mujoco.mjtObj.mjOBJ_ACTUATOR, a):28s} [{lo:+.4f}, {hi:+.4f}]  force <= {m.actuator_forcerange[a, 1]:g}"
        )
    print("\ncameras (vertical field of view):")
    for c in range(m.ncam):
        print(f"  {name(mujoco.mjtObj.mjOBJ_CAMERA, c):12s} fovy {m.cam_fovy[c]:.0f} deg")
    print("\nobjects (mass, fetchable, position):")
    for obj in idx.object_names:
        info = OBJECTS[obj]
        mass = float(m.body_subtreemass[idx.object_body[obj]])
        pos = np.array2string(world.object_position(obj), precision=3, suppress_small=True)
        print(
            f"  {obj:12s} {mass:5.3f} kg  {'fetchable' if info.fetchable else 'fixed    '}  {pos}  {info.grasp_part}"
        )
    return 0


def cmd_render_scene(args: argparse.Namespace) -> int:
    import numpy as np

    from hoi_assist_env.viz.render import CAMERAS, SceneRenderer
    from hoi_assist_env.viz.video import write_png
    from hoi_assist_env.world import build_world

    with refusing():
        if args.camera not in CAMERAS:
            raise Refused(f"unknown camera {args.camera!r}; valid cameras: {', '.join(CAMERAS)}")
        if Path(args.out).suffix.lower() != ".png":
            raise Refused(f"--out must name a .png file, got {args.out!r}")
        if args.width < 16 or args.height < 16:
            raise Refused(f"--width and --height must be at least 16 pixels, got {args.width}x{args.height}")
        nonneg_seed(args.seed)
        writable_file(args.out)
    world = build_world(args.subject, seed=args.seed)
    with SceneRenderer(world, args.width, args.height) as renderer:
        if args.mode == "rgb":
            image = renderer.rgb(args.camera)
        elif args.mode == "depth":
            depth_mm = np.clip(renderer.depth(args.camera) * 1000.0, 0, 65535)
            image = depth_mm.astype(np.uint16)
        else:
            seg = renderer.segmentation(args.camera)
            palette = np.random.default_rng(0).integers(
                40, 256, size=(world.model.ngeom + 1, 3), dtype=np.uint8
            )
            palette[-1] = 0
            image = palette[seg]
    path = write_png(args.out, image)
    print(f"wrote {path} ({args.mode}, {args.width}x{args.height}, camera {args.camera})")
    return 0


def cmd_dataset(args: argparse.Namespace) -> int:
    from hoi_assist_env.data import check_dataset_request, generate_dataset, load_dataset

    request = {
        "subjects": args.subjects,
        "episodes_per_subject": args.episodes_per_subject,
        "seed": args.seed,
        "noise": args.noise,
        "activity_set": args.activities,
        "n_activities": args.activities_per_episode,
        "overwrite": args.overwrite,
        "scenario": args.scenario,
    }
    with refusing():  # before any episode is recorded
        nonneg_seed(args.seed)
        check_dataset_request(args.out, **request)
        writable_dir(
            str(Path(args.out).resolve().parent), "--out's directory"
        )  # the new dataset is staged there
    start = time.perf_counter()
    try:
        out = generate_dataset(args.out, video=args.video, visual=args.visual, **request)
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: nothing was written to {args.out} (a dataset there is as it was)",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    wall = time.perf_counter() - start
    dataset = load_dataset(out)
    seconds = sum(e.duration_s for e in dataset.episodes)
    size = sum(f.stat().st_size for f in (out / "episodes").glob("*.npz"))
    print(
        f"wrote {len(dataset.episodes)} episodes ({seconds / 60:.1f} min of 30 Hz frames) to {out.resolve()}"
    )
    print(
        f"  {seconds / wall:.1f}x real time ({wall:.1f} s wall), {size / 1e6:.1f} MB of arrays "
        f"({size / 1e6 / (seconds / 3600):.0f} MB per hour)"
    )
    return 0


def cmd_gwr_generate(args: argparse.Namespace) -> int:
    import numpy as np

    from hoi_assist_env.predictors import make_predictor
    from hoi_assist_env.viz.skeleton import skeleton_frames
    from hoi_assist_env.viz.video import VideoWriter, write_png
    from hoi_assist_env.vocabulary import label_id, label_name

    def parse(pair):
        action, obj = pair
        return label_id(action, None if obj in ("none", "null", "-") else obj)

    out = Path(args.out)
    with refusing():  # the labels, the checkpoint and --out before generating
        if out.suffix.lower() not in (".mp4", ".png"):
            raise Refused(f"--out must end in .mp4 or .png, got {args.out!r}")
        writable_file(args.out)
        start, prefer = parse(args.start), parse(args.prefer) if args.prefer else None
        predictor = make_predictor("gwr")
        predictor.load(args.checkpoint)
    poses, labels = predictor.generate(start, prefer)
    titles = [f"step {i}: {label_name(lab) if lab >= 0 else '?'}" for i, lab in enumerate(labels)]
    if out.suffix.lower() == ".png":
        picks = np.linspace(0, len(poses) - 1, min(6, len(poses))).round().astype(int)
        frames = skeleton_frames(poses[picks], [titles[i] for i in picks])
        write_png(out, np.concatenate(frames, axis=0))
    else:
        with VideoWriter(out, fps=10) as video:
            for frame in skeleton_frames(poses, titles):
                video.append(frame)
    chain = [label_name(lab) for i, lab in enumerate(labels) if lab >= 0 and (i == 0 or lab != labels[i - 1])]
    print(f"generated {len(poses)} steps along the chain: {' -> '.join(chain)}")
    print(f"wrote {out.resolve()}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hoi-assist", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    _add_world_commands(sub)
    _add_dataset_command(sub)
    add_benchmark_parsers(sub)
    _add_gwr_commands(sub)
    _add_demo_command(sub)
    return parser


def _add_world_commands(sub) -> None:
    """``info`` and ``render-scene``: the world as it is built."""
    p = sub.add_parser("info", help="print the model summary: bodies, joints, actuators, cameras, objects")
    _world_args(p)
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("render-scene", help="render one image of the scene from a named camera")
    p.add_argument("--camera", required=True, help="observer, robot_head or overview")
    p.add_argument("--out", required=True, help="output .png file")
    p.add_argument(
        "--mode",
        default="rgb",
        choices=("rgb", "depth", "segmentation"),
        help="rgb (default), depth (16-bit PNG in mm) or segmentation (one colour per geom)",
    )
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    _world_args(p)
    p.set_defaults(func=cmd_render_scene)


def _add_dataset_command(sub) -> None:
    """``dataset``'s options."""
    p = sub.add_parser("dataset", help="record episodes of the scripted human (no rendering) to a directory")
    p.add_argument("--out", required=True, help="output directory (must be new or empty)")
    p.add_argument(
        "--subjects", type=int, default=6, help="how many of the default subjects 1..6 (default 6)"
    )
    p.add_argument("--episodes-per-subject", type=int, default=4, help="episodes per subject (default 4)")
    p.add_argument("--seed", type=int, default=0, help="dataset seed (default 0)")
    p.add_argument(
        "--noise", default="default", choices=("clean", "default"), help="perception noise (default: default)"
    )
    p.add_argument(
        "--activities",
        default="daily",
        choices=("daily", "lab"),
        help="daily: the first paper's activities; lab: the second paper's SPHOI set (default daily)",
    )
    p.add_argument(
        "--activities-per-episode",
        type=int,
        default=None,
        help="activities in each script (default 4; scenario v1: drawn from 4..8)",
    )
    p.add_argument(
        "--scenario",
        default="v0",
        choices=("v0", "v1"),
        help="v0: scripts from the subjects' start weights (default); v1: their routines with long "
        "activities, as HOIAssist-v1 plays them",
    )
    p.add_argument("--video", action="store_true", help="also render each episode with the true tuple drawn")
    p.add_argument(
        "--visual",
        action="store_true",
        help="also record the human's and objects' crops of the observer image (2 Hz, 16 x 16 px), "
        "for the two-level gcn's visual stream",
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing hoi-assist dataset in --out")
    p.set_defaults(func=cmd_dataset)


def _add_gwr_commands(sub) -> None:
    """``gwr generate``'s options."""
    gwr = sub.add_parser("gwr", help="GWR predictor tools: `gwr generate`")
    gwr_sub = gwr.add_subparsers(dest="gwr", required=True)
    p = gwr_sub.add_parser(
        "generate", help="motion generation from a first action-object segment (paper 1, Fig. 7)"
    )
    p.add_argument("--checkpoint", required=True, help="a gwr checkpoint (.npz with its .json)")
    p.add_argument("--start", nargs=2, metavar=("ACTION", "OBJECT"), required=True, help="e.g. pick_up can")
    p.add_argument(
        "--prefer",
        nargs=2,
        metavar=("ACTION", "OBJECT"),
        help="label to take at bifurcations, e.g. pour_into_mug can",
    )
    p.add_argument("--out", required=True, help=".mp4 animation or .png contact sheet")
    p.set_defaults(func=cmd_gwr_generate)


def _add_demo_command(sub) -> None:
    """``demo``'s options (the main job)."""
    p = sub.add_parser(
        "demo", help="the main job: one assistance episode, video with overlays, printed scores"
    )
    p.add_argument(
        "--predictor", default="markov", help="registered predictor driving the robot (default markov)"
    )
    p.add_argument(
        "--checkpoint", help="predictor checkpoint; without it a learning predictor is fitted on the fly"
    )
    p.add_argument("--out", default="outputs/demo.mp4", help="output .mp4 (default outputs/demo.mp4)")
    p.add_argument("--rerun", help="also write a rerun recording to this .rrd file")
    p.add_argument("--camera", default="overview", choices=("observer", "robot_head", "overview"))
    p.add_argument("--width", type=int, default=640)
    p.add_argument("--height", type=int, default=480)
    p.add_argument(
        "--scenario",
        default="v1",
        choices=("v0", "v1"),
        help="HOIAssist-v1 (default: routines, long activities) or -v0",
    )
    p.add_argument("--subject", type=int, default=4, help="subject id 1..6 (default 4)")
    p.add_argument(
        "--seed",
        type=int,
        default=1,
        help="episode seed (default 1: with subject 4 on v1, a call, then the biscuit box, which starts away)",
    )
    p.add_argument(
        "--max-seconds",
        type=float,
        default=70.0,
        help="episode time limit, simulated s (default 70: the call and the first fetch)",
    )
    p.add_argument("--perception", default="camera", choices=PERCEPTION_MODES, help="controller perception")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_demo)


def main(argv: list[str] | None = None) -> int:
    """Run one command; returns its exit status (argparse's refusals exit 2 themselves)."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except Refused as err:  # the command line, refused before any work
        print(f"error: {err}", file=sys.stderr)
        return EXIT_REFUSED
    except BrokenPipeError:  # e.g. `hoi-assist info | head`
        sys.stderr.close()
        return 0
    except USER_ERRORS as err:  # the work failed (what it finished is kept)
        print(f"error: {message(err)}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("\ninterrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())

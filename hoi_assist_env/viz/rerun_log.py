"""Rerun recordings (``.rrd``) of assistance episodes, written in columns.

Entities, on the timelines ``frame`` (control step) and ``sim_time`` (seconds):

- ``world/bodies/<body>/<geom>``: every visible geom of the MuJoCo model -- robot, human avatar,
  objects and furniture -- as its own primitive (box, cylinder, capsule, ellipsoid; a plane as a
  thin box) with the model's size, colour and pose in its body, logged once (static);
- ``world/bodies/<body>``: each body's pose (world frame, metres) every control step; bodies
  welded to the world once;
- ``world/human/skeleton``: the 11 upper-body joints every step (what perception tracks);
- ``world/reach_zone``: the human's reach zone (a box, once);
- ``camera/<name>``: JPEG images (quality 80) from the chosen cameras every ``image_every``
  steps (default 10: 3 per second);
- ``labels/true``, ``labels/predicted_next``, ``controller/status``: text whenever it changes;
  ``events``: the environment's events as text;
- ``labels/true_id``, ``labels/predicted_next_id`` and, for a policy whose predictor forecasts
  needs, ``forecast/<object>``: ``need_within(object, lead_s)`` every step, as scalar series.

The per-step values are kept in memory (~1 KB per step) and sent with ``rr.send_columns`` at
:meth:`AssistRecording.close` (or when a new world starts): one chunk per entity and batch, not
one per logged row.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import imageio.v3 as iio
import mujoco
import numpy as np
import rerun as rr

from hoi_assist_env.viz.skeleton import BONES
from hoi_assist_env.vocabulary import FETCHABLE_OBJECTS, label_name


def _wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    return np.asarray(q)[..., [1, 2, 3, 0]]


def moves(model: mujoco.MjModel, body: int) -> bool:
    """Whether ``body`` or a body it hangs from has a joint or is a mocap body."""
    while body > 0:
        if model.body_jntnum[body] > 0 or model.body_mocapid[body] >= 0:
            return True
        body = int(model.body_parentid[body])
    return False


def geom_archetype(model: mujoco.MjModel, geom: int):
    """The rerun primitive of one geom in its own frame (None for a type not drawn)."""
    kind, size = int(model.geom_type[geom]), model.geom_size[geom]
    rgba = model.mat_rgba[model.geom_matid[geom]] if model.geom_matid[geom] >= 0 else model.geom_rgba[geom]
    color = [(np.clip(rgba, 0, 1) * 255).astype(np.uint8)]
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return rr.Boxes3D(half_sizes=[size], colors=color, fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_PLANE:
        half = [size[0] or 5.0, size[1] or 5.0, 0.001]
        return rr.Boxes3D(half_sizes=[half], colors=color, fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return rr.Ellipsoids3D(half_sizes=[[size[0]] * 3], colors=color, fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        return rr.Ellipsoids3D(half_sizes=[size], colors=color, fill_mode="solid")
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return rr.Cylinders3D(lengths=[2 * size[1]], radii=[size[0]], centers=[[0, 0, 0]], colors=color)
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:  # rerun's capsule starts at its origin, along +z
        return rr.Capsules3D(
            lengths=[2 * size[1]], radii=[size[0]], translations=[[0, 0, -size[1]]], colors=color
        )
    return None


class AssistRecording:
    """Write one ``.rrd`` file while an episode runs; call it as ``on_step(env, obs, info, policy)``.

    Args:
        path: the ``.rrd`` file to write.
        cameras: cameras whose images are logged (rendered off-screen; empty for none).
        image_every: log images every this many steps.
        image_size: (width, height) of the logged images.
    """

    def __init__(
        self,
        path: str | Path,
        cameras: tuple[str, ...] = ("overview",),
        image_every: int = 10,
        image_size: tuple[int, int] = (320, 240),
    ) -> None:
        self.path = Path(path)
        if self.path.suffix != ".rrd":
            raise ValueError(f"a rerun recording must end in .rrd, got {self.path.name!r}")
        if image_every < 1:
            raise ValueError(f"image_every must be >= 1, got {image_every}")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.rec = rr.RecordingStream("hoi_assist_env")
        self.rec.save(self.path)
        self.cameras = tuple(cameras)
        self.image_every = int(image_every)
        self.image_size = image_size
        self._renderer = None
        self._frame = 0
        self._world = None
        self._reset_buffers()

    def _reset_buffers(self) -> None:
        self._frames: list[int] = []
        self._times: list[float] = []
        self._poses: list[np.ndarray] = []  # (B, 7) per step: xpos, xquat (wxyz)
        self._joints: list[np.ndarray] = []  # (11, 3) per step
        self._scalars: dict[str, list[float]] = defaultdict(list)
        self._texts: dict[str, list[tuple[int, float, str]]] = defaultdict(list)
        self._images: dict[str, list[tuple[int, float, bytes]]] = defaultdict(list)

    def __call__(self, env, obs: dict, info: dict, policy) -> None:
        world = env.unwrapped.session.world
        if world is not self._world:
            self._flush()
            self._start_world(world)
        d, idx = world.data, world.index
        frame, time_s = self._frame, float(d.time)
        self._frames.append(frame)
        self._times.append(time_s)
        self._poses.append(np.concatenate([d.xpos[self._moving], d.xquat[self._moving]], axis=1))
        self._joints.append(d.site_xpos[idx.skeleton_sites].copy())
        pred = policy.last_prediction if policy is not None else None
        if "truth" not in info:
            raise ValueError("the recording logs the true labels: make the env with privileged_info=True")
        self._scalars["labels/true_id"].append(float(info["truth"]["label"]))
        self._scalars["labels/predicted_next_id"].append(-1.0 if pred is None else float(pred.next))
        lead_s = getattr(policy, "lead_s", None)
        for obj in FETCHABLE_OBJECTS:
            has = pred is not None and pred.need_probs is not None and lead_s is not None
            self._scalars[f"forecast/{obj}"].append(float(pred.need_within(obj, lead_s)) if has else np.nan)
        predicted = "-" if pred is None or pred.next < 0 else label_name(int(pred.next))
        status = f"{info['controller_status']} {info['controller_target'] or ''}".strip()
        self._text("labels/true", label_name(int(info["truth"]["label"])), frame, time_s)
        self._text("labels/predicted_next", predicted, frame, time_s)
        self._text("controller/status", status, frame, time_s)
        for event in info.get("events", []):
            text = ", ".join(f"{k}={v}" for k, v in event.items() if k != "time_s")
            self._texts["events"].append((frame, time_s, text))
        if self.cameras and frame % self.image_every == 0:
            for camera in self.cameras:
                jpeg = iio.imwrite("<bytes>", self._renderer.rgb(camera), extension=".jpg", quality=80)
                self._images[f"camera/{camera}"].append((frame, time_s, jpeg))
        self._frame += 1

    def _text(self, entity: str, text: str, frame: int, time_s: float) -> None:
        rows = self._texts[entity]
        if not rows or rows[-1][2] != text:
            rows.append((frame, time_s, text))

    # ------------------------------------------------------------------ static geometry
    def _start_world(self, world) -> None:
        from hoi_assist_env.viz.render import SceneRenderer

        if self._renderer is not None:
            self._renderer.close()
        self._world = world
        self._renderer = SceneRenderer(world, *self.image_size) if self.cameras else None
        m, d = world.model, world.data
        self._paths = [
            f"world/bodies/{mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) or f'body{b}'}"
            for b in range(m.nbody)
        ]
        self._moving = np.array([b for b in range(1, m.nbody) if moves(m, b)], dtype=np.int64)
        for b in range(1, m.nbody):
            if not moves(m, b):  # welded to the world: its pose never changes
                self.rec.log(
                    self._paths[b],
                    rr.Transform3D(translation=d.xpos[b], quaternion=_wxyz_to_xyzw(d.xquat[b])),
                    static=True,
                )
        for g in range(m.ngeom):
            shape = geom_archetype(m, g)
            if shape is None or m.geom_rgba[g][3] <= 0:
                continue
            body = int(m.geom_bodyid[g])
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
            path = f"{self._paths[body]}/{name}" if body else f"world/bodies/world/{name}"
            pose = rr.Transform3D(translation=m.geom_pos[g], quaternion=_wxyz_to_xyzw(m.geom_quat[g]))
            self.rec.log(path, pose, shape, static=True)
        zone = world.reach_zone
        self.rec.log(
            "world/reach_zone",
            rr.Boxes3D(
                centers=[zone.centre + [0, 0, 0.1]],
                half_sizes=[[*zone.half_extents, 0.1]],
                colors=[80, 200, 80],
            ),
            static=True,
        )

    # ------------------------------------------------------------------ columns
    def _indexes(self, frames, times) -> list:
        return [rr.TimeColumn("frame", sequence=frames), rr.TimeColumn("sim_time", duration=times)]

    def _flush(self) -> None:
        """Send what was buffered since the last flush, one column batch per entity."""
        if not self._frames:
            return
        rec, index = self.rec, self._indexes(self._frames, self._times)
        poses = np.stack(self._poses)  # (T, B, 7)
        for j, b in enumerate(self._moving):
            columns = rr.Transform3D.columns(
                translation=poses[:, j, :3], quaternion=_wxyz_to_xyzw(poses[:, j, 3:])
            )
            rr.send_columns(self._paths[b], indexes=index, columns=columns, recording=rec)
        joints = np.stack(self._joints)  # (T, 11, 3)
        n = joints.shape[1]
        rr.send_columns(
            "world/human/skeleton/joints",
            indexes=index,
            columns=rr.Points3D.columns(positions=joints.reshape(-1, 3)).partition([n] * len(joints)),
            recording=rec,
        )
        strips = joints[:, [a for a, _ in BONES]], joints[:, [b for _, b in BONES]]
        segments = np.stack(strips, axis=2).reshape(-1, 2, 3)  # (T * bones, 2, 3)
        rr.send_columns(
            "world/human/skeleton/bones",
            indexes=index,
            columns=rr.LineStrips3D.columns(strips=segments).partition([len(BONES)] * len(joints)),
            recording=rec,
        )
        for entity, values in self._scalars.items():
            rr.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=values), recording=rec)
        for entity, rows in self._texts.items():
            frames, times, texts = zip(*rows)
            rr.send_columns(
                entity, self._indexes(frames, times), rr.TextLog.columns(text=texts), recording=rec
            )
        for entity, rows in self._images.items():
            frames, times, blobs = zip(*rows)
            columns = rr.EncodedImage.columns(blob=list(blobs), media_type=["image/jpeg"] * len(blobs))
            rr.send_columns(entity, self._indexes(frames, times), columns, recording=rec)
        self._reset_buffers()

    def close(self) -> None:
        self._flush()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.rec.flush()
        self.rec.disconnect()

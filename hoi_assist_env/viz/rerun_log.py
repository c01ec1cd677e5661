"""Rerun recordings (``.rrd``) of assistance episodes.

Entities, logged every control step on the timelines ``frame`` (sequence) and ``sim_time``
(seconds):

- ``world/human/skeleton``: the 11 upper-body joints (world frame, metres) and the bones
  between them;
- ``world/objects``: object centres with their names;
- ``world/robot``: the robot's body origins and its gripper tool-centre points;
- ``world/reach_zone``: the human's reach zone (a box, logged once);
- ``camera/<name>``: RGB images (JPEG, quality 80) from the chosen cameras every ``image_every``
  frames (default 10: 3 images per second);
- ``labels/true``, ``labels/predicted_next``, ``controller/status``: text logs whenever they
  change, and ``labels/true_id`` / ``labels/predicted_next_id`` as scalar timelines.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr

from hoi_assist_env.viz.skeleton import BONES
from hoi_assist_env.vocabulary import label_name


class AssistRecording:
    """Write one ``.rrd`` file while an episode runs; call it as ``on_step(env, obs, info, policy)``.

    Args:
        path: the ``.rrd`` file to write.
        cameras: cameras whose images are logged (rendered off-screen; empty for none).
        image_every: log images every this many frames.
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
        self._last: dict[str, str] = {}
        self._world = None

    def __call__(self, env, obs: dict, info: dict, policy) -> None:
        session = env.unwrapped.session
        world = session.world
        rec = self.rec
        if world is not self._world:
            self._start_world(world)
        rec.set_time("frame", sequence=self._frame)
        rec.set_time("sim_time", duration=float(world.data.time))
        d, idx = world.data, world.index
        joints = d.site_xpos[idx.skeleton_sites]
        rec.log("world/human/skeleton/joints", rr.Points3D(joints, radii=0.02, colors=[230, 160, 60]))
        rec.log(
            "world/human/skeleton/bones",
            rr.LineStrips3D([joints[[a, b]] for a, b in BONES], radii=0.008, colors=[230, 160, 60]),
        )
        names = list(idx.object_names)
        rec.log(
            "world/objects",
            rr.Points3D(d.xpos[idx.object_body_ids], labels=names, radii=0.025, colors=[60, 140, 230]),
        )
        rec.log(
            "world/robot/bodies", rr.Points3D(d.xpos[self._robot_bodies], radii=0.03, colors=[120, 120, 120])
        )
        rec.log(
            "world/robot/tcp",
            rr.Points3D(
                np.stack([d.site_xpos[idx.tcp_site[s]] for s in ("r", "l")]),
                labels=["tcp_r", "tcp_l"],
                radii=0.02,
            ),
        )
        true = label_name(int(info["truth"]["label"]))
        pred = policy.last_prediction if policy is not None else None
        predicted = "-" if pred is None or pred.next < 0 else label_name(int(pred.next))
        self._text("labels/true", true)
        self._text("labels/predicted_next", predicted)
        self._text(
            "controller/status", f"{info['controller_status']} {info['controller_target'] or ''}".strip()
        )
        rec.log("labels/true_id", rr.Scalars(float(info["truth"]["label"])))
        rec.log("labels/predicted_next_id", rr.Scalars(-1.0 if pred is None else float(pred.next)))
        for event in info.get("events", []):
            rec.log("events", rr.TextLog(", ".join(f"{k}={v}" for k, v in event.items() if k != "time_s")))
        if self.cameras and self._frame % self.image_every == 0:
            for camera in self.cameras:
                rec.log(f"camera/{camera}", rr.Image(self._renderer.rgb(camera)).compress(jpeg_quality=80))
        self._frame += 1

    def _start_world(self, world) -> None:
        from hoi_assist_env.viz.render import SceneRenderer

        if self._renderer is not None:
            self._renderer.close()
        self._world = world
        self._renderer = SceneRenderer(world, *self.image_size) if self.cameras else None
        m = world.model
        base = world.index.body("mobile_base")
        self._robot_bodies = np.array(
            [b for b in range(m.nbody) if b == base or _descends(m, b, base)], dtype=np.int64
        )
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

    def _text(self, entity: str, text: str) -> None:
        if self._last.get(entity) != text:
            self._last[entity] = text
            self.rec.log(entity, rr.TextLog(text))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.rec.flush()
        self.rec.disconnect()


def _descends(model, body: int, ancestor: int) -> bool:
    while body > 0:
        body = int(model.body_parentid[body])
        if body == ancestor:
            return True
    return False

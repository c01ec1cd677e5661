"""A test double for the fetch-and-deliver controller: it teleports objects.

It honours the controller interface the session uses (request / step / status / events) and
delivers each accepted request ``delay_s`` seconds later by moving the object to a free spot
of the reach zone, so the environment's bookkeeping (wait, margins, wrong fetches, asks) can
be tested quickly and exactly, apart from the physical controller.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hoi_assist_env.vocabulary import LABELS, label_of

#: A two-level gcn small enough to fit in a second (the env tests only need it to run).
TINY_TWO_LEVEL_GCN = dict(
    variant="2g_gcn",
    embed_dim=4,
    adjacency_dim=4,
    gcn_dim=4,
    hidden=8,
    head_dim=8,
    entity_dim=8,
    segment_dim=8,
    message_dim=4,
    epochs=1,
    validation_subjects=0,
    progress=False,
)


@dataclass(frozen=True)
class _Result:
    accepted: bool
    reason: str


@dataclass(frozen=True)
class _Event:
    time_s: float
    kind: str
    object: str | None
    detail: str = ""


class TeleportController:
    def __init__(self, world, delay_s: float = 3.0) -> None:
        self.world = world
        self.delay_s = delay_s
        self.reset()

    def reset(self) -> None:
        self.status = "idle"
        self.reason = None
        self.target = None
        self.events: list[_Event] = []
        self.recoveries = {"spin_search": 0, "other_arm": 0, "regrasp": 0, "other_pose": 0}
        self._due = None
        # delivery is instantaneous: never holding, never busy with a let-go object
        self.released = False
        self.held_object = None

    @property
    def busy(self) -> bool:
        return self.status in ("approaching", "grasping", "delivering")

    def request(self, label) -> _Result:
        action, obj = label_of(label) if isinstance(label, (int, np.integer)) else tuple(label)
        now = float(self.world.data.time)
        if obj is None or obj not in self.world.index.object_body:
            self.events.append(_Event(now, "refused", obj, "no such object"))
            return _Result(False, f"cannot fetch {obj!r}")
        if self.busy and obj == self.target:
            return _Result(True, "already fetching")
        self.target, self.status, self._due = obj, "approaching", now + self.delay_s
        self.events.append(_Event(now, "request", obj))
        return _Result(True, "accepted")

    def step(self, frame=None) -> np.ndarray:
        now = float(self.world.data.time)
        if self.busy and now >= self._due - 1e-9:
            w = self.world
            adr = w.index.object_qpos[self.target]
            centre, half = w.reach_zone.centre, w.reach_zone.half_extents
            others = [w.object_position(n)[:2] for n in w.index.object_names if n != self.target]
            spots = [
                centre[:2] + [dx, dy]
                for dx in np.linspace(half[0] - 0.05, -half[0] + 0.05, 4)
                for dy in np.linspace(-half[1] + 0.05, half[1] - 0.05, 9)
            ]
            spot = next(p for p in spots if min(np.linalg.norm(p - o) for o in others) > 0.13)
            w.data.qpos[adr : adr + 3] = [spot[0], spot[1], centre[2] + 0.002]
            w.data.qpos[adr + 3 : adr + 7] = [1, 0, 0, 0]
            body = w.index.object_body[self.target]
            dof = w.model.jnt_dofadr[w.model.body_jntadr[body]]
            w.data.qvel[dof : dof + 6] = 0
            w.wake(body)
            mujoco.mj_forward(w.model, w.data)
            self.events.append(_Event(now, "delivered", self.target))
            self.status, self.target = "done", None
        ctrl = np.zeros(self.world.model.nu)
        return ctrl


def teleport_factory(world, config) -> TeleportController:
    return TeleportController(world)


assert LABELS  # the vocabulary import is used by label_of


class _FailOnSubject(TeleportController):
    """Fails (``how``) at the first step of an episode of subject 2."""

    how = "raise"

    def step(self, frame=None) -> np.ndarray:
        if self.world.subject.subject_id == 2:
            if self.how == "die":
                import os

                os._exit(3)  # the worker process dies, as after a segfault
            raise RuntimeError("controller double failed on purpose")
        return super().step(frame)


class _DieOnSubject(_FailOnSubject):
    how = "die"


def crashing_factory(world, config) -> TeleportController:
    """A controller that raises in every episode of subject 2 (the runner reports it)."""
    return _FailOnSubject(world)


def dying_factory(world, config) -> TeleportController:
    """A controller whose process exits in every episode of subject 2 (a dead worker)."""
    return _DieOnSubject(world)

"""The avatar driver: runs a script on the world's human, one 30 Hz control step at a time.

Each call of :meth:`HumanDriver.step` writes the avatar's joint angles for the current frame,
moves the objects the hands hold (kinematic attachment: the object keeps its pose relative to
the hand from the moment of the grasp; while held it is gravity compensated, kept awake and
its contacts are off, so a carried object never shoves what it passes -- a person carrying a
tube into its rack adapts in ways a kinematic script cannot), and returns the frame's
ground-truth label. Call it before ``world.step()``.

The driver never cheats: before a segment that needs an object within reach (pick up, approach,
or the receiver of a pour, the laptop, the notebook) it reads the object's position from the
simulation, and while the object is outside the world's reach zone the human performs
``(wait, object)`` -- looks toward it, hands at rest -- re-checking every frame, until it is
there. Preconditions are enforced: a segment that needs an object in hand raises
``RuntimeError`` when it is not.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping

import mujoco
import numpy as np

from hoi_assist_env.human.hand_frames import GRASP_HEIGHT
from hoi_assist_env.human.kinematics import AvatarIK
from hoi_assist_env.human.motion import SegmentPlanner
from hoi_assist_env.human.phases import (
    Attach,
    EatBiscuit,
    HandState,
    ObjectState,
    Phase,
    Release,
    Scene,
    TakeBiscuit,
)
from hoi_assist_env.human.subjects import SubjectProfile
from hoi_assist_env.vocabulary import label_id, required_in_reach, wait_label
from hoi_assist_env.world.builder import World
from hoi_assist_env.world.geometry import geom_corners_in_body, min_jerk

IDLE = label_id("idle", None)


def object_heights(world: World) -> dict[str, float]:
    """Top of each object above its origin (m), from its geoms' bounding boxes."""
    model, index = world.model, world.index
    return {
        name: float(geom_corners_in_body(model, index.object_geoms(name))[:, 2].max())
        for name in index.object_names
    }


def _mat_to_quat(mat: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mat.reshape(9))
    return quat


class HumanDriver:
    """Plays ``script`` (a list of label ids) on the avatar of ``world``.

    Args:
        world: the world whose avatar is driven (built for ``subject.body``).
        subject: the subject's motion figures and habits.
        script: planned segment labels (see :func:`hoi_assist_env.human.grammar.sample_script`).
        rng: generator for motion and timing noise (seeded by the caller).
        ik: reuse an :class:`AvatarIK` built for the same body (optional).
        available: ``available(obj)`` is False while someone else still handles ``obj`` (the
            robot placing it): the human treats it as not yet within reach. Default: always True.
        hold_s: durations of the long actions' held part (see
            :class:`~hoi_assist_env.human.motion.SegmentPlanner`); default: the datasets' ranges.
    """

    def __init__(
        self,
        world: World,
        subject: SubjectProfile,
        script: list[int],
        rng: np.random.Generator,
        ik: AvatarIK | None = None,
        available: Callable[[str], bool] | None = None,
        hold_s: Mapping[str, tuple[float, float]] | None = None,
    ) -> None:
        if world.subject.height_m != subject.body.height_m:
            raise ValueError("the world's avatar was built for another body than this subject's")
        if not script:
            raise ValueError("the script is empty")
        self.world = world
        self.subject = subject
        self.available = available
        self.script = list(script)
        self.rng = rng
        self.ik = ik if ik is not None else AvatarIK(subject.body)
        self.planner = SegmentPlanner(self.ik, subject, hold_s)
        self.hands = HandState()
        self.heights = object_heights(world)
        self.dt = world.control_dt
        self.time = 0.0
        self.frame = 0
        self.q = world.data.qpos[world.index.human_qpos].copy()
        self.script_index = 0
        self.waiting_for: str | None = None
        self.done = False
        self._attached: dict[str, tuple[str, np.ndarray, np.ndarray]] = {}
        self._phases: list[Phase] = []
        self._phase_index = 0
        self._phase_elapsed = 0.0
        self._phase_start_q = self.q.copy()
        self.label = IDLE
        #: (frame, object, distance in m from the hand's grasp site to the object's grasp point)
        self.grasps: list[tuple[int, str, float]] = []
        self._start_segment()

    # ------------------------------------------------------------------ scene
    def scene(self) -> Scene:
        """Objects' poses and the avatar's head, torso and shoulders, read from the simulation."""
        d, idx = self.world.data, self.world.index
        objects = {
            name: ObjectState(d.xpos[body].copy(), d.xmat[body].reshape(3, 3).copy(), self.heights[name])
            for name, body in idx.object_body.items()
        }
        site = lambda n: d.site_xpos[idx.site(n)].copy()  # noqa: E731
        return Scene(
            objects=objects,
            table_z=float(self.world.reach_zone.centre[2]),
            head=site("human_head"),
            torso=site("human_torso"),
            shoulders={"r": site("human_shoulder_r"), "l": site("human_shoulder_l")},
            reach_centre=self.world.reach_zone.centre.copy(),
            reach_half=self.world.reach_zone.half_extents.copy(),
        )

    def in_reach(self, obj: str) -> bool:
        """Whether ``obj`` lies in the reach zone now (read from the simulation, an object in its
        holder judged by the holder: :meth:`~hoi_assist_env.world.builder.World.within_reach`) and
        is free to take."""
        if obj not in self.world.index.object_body:
            return False
        if self.available is not None and not self.available(obj):
            return False
        return self.world.within_reach(obj)

    # ------------------------------------------------------------------ segments
    def _start_segment(self) -> None:
        if self.script_index >= len(self.script):
            self.done = True
            self.label = IDLE
            self._phases = [Phase(1e9, self.q.copy())]
            self._reset_phase()
            return
        planned = self.script[self.script_index]
        missing = [obj for obj in required_in_reach(planned) if not self.in_reach(obj)]
        if missing:
            self.waiting_for = missing[0]
            self.label = wait_label(missing[0])
        else:
            self.waiting_for = None
            self.label = planned
        self._phases = self.planner.plan(self.label, self.q, self.scene(), self.hands, self.rng)
        self._reset_phase()

    def _reset_phase(self) -> None:
        self._phase_index = 0
        self._phase_elapsed = 0.0
        self._phase_start_q = self.q.copy()

    def _apply(self, event) -> None:
        if isinstance(event, Attach):
            self.hands.held[event.side] = event.obj
            pos, rot = self.ik.site_pose(self.q, f"human_grasp_{event.side}")
            body = self.world.index.object_body[event.obj]
            obj_pos = self.world.data.xpos[body].copy()
            obj_rot = self.world.data.xmat[body].reshape(3, 3).copy()
            grasp_point = obj_pos + obj_rot[:, 2] * GRASP_HEIGHT.get(event.obj, 0.5) * self.heights[event.obj]
            self.grasps.append((self.frame, event.obj, float(np.linalg.norm(pos - grasp_point))))
            self.hands.grasp_rotations[event.obj] = rot
            self._attached[event.obj] = (event.side, rot.T @ (obj_pos - pos), rot.T @ obj_rot)
            self.world.model.body_gravcomp[body] = 1.0
            self.world.keep_awake(body)
            self.world.set_object_collisions(event.obj, False)
        elif isinstance(event, Release):
            self.hands.held[event.side] = None
            self._attached.pop(event.obj, None)
            body = self.world.index.object_body[event.obj]
            self.world.model.body_gravcomp[body] = 0.0
            self.world.keep_awake(body, False)
            self.world.set_object_collisions(event.obj, True)
        elif isinstance(event, TakeBiscuit):
            self.hands.held[event.side] = "biscuit"
        elif isinstance(event, EatBiscuit):
            self.hands.held[event.side] = None

    # ------------------------------------------------------------------ stepping
    def step(self) -> int:
        """Write this frame's pose and held objects; return the frame's label id."""
        if self.waiting_for is not None and self.in_reach(self.waiting_for):
            self._start_segment()  # the object arrived: resume the planned segment now
        label = self.label
        phase = self._phases[self._phase_index]
        s = min_jerk(min(self._phase_elapsed / phase.duration, 1.0))
        self.q = self._phase_start_q + s * (phase.q - self._phase_start_q)
        self._write()
        self.time += self.dt
        self.frame += 1
        self._advance()
        return label

    def _advance(self) -> None:
        self._phase_elapsed += self.dt
        while not self.done and self._phase_elapsed >= self._phases[self._phase_index].duration - 1e-9:
            phase = self._phases[self._phase_index]
            overshoot = self._phase_elapsed - phase.duration
            self.q = phase.q.copy()
            if phase.event is not None:
                self._apply(phase.event)
            self._phase_index += 1
            self._phase_start_q = self.q.copy()
            self._phase_elapsed = overshoot
            if self._phase_index >= len(self._phases):
                if self.waiting_for is None:
                    self.script_index += 1
                self._start_segment()
                self._phase_elapsed = overshoot

    def _write(self) -> None:
        world = self.world
        world.set_human_qpos(self.q)
        if not self._attached:
            return
        d, idx = world.data, world.index
        for obj, (side, offset, rel_rot) in self._attached.items():
            pos, rot = self.ik.site_pose(self.q, f"human_grasp_{side}")
            adr = idx.object_qpos[obj]
            body = idx.object_body[obj]
            d.qpos[adr : adr + 3] = pos + rot @ offset
            d.qpos[adr + 3 : adr + 7] = _mat_to_quat(rot @ rel_rot)
            dof = world.model.jnt_dofadr[world.model.body_jntadr[body]]
            d.qvel[dof : dof + 6] = 0.0

"""The fetch-and-deliver behaviour tree (py_trees), after the second paper's Fig. 4.

```
FetchAndDeliver            Sequence
  GetObject                Sequence
    ApproachTarget         Sequence
      FindTarget           Selector: Localise | SpinSearch (recovery "spin_search")
      DriveToTarget        plan on the occupancy grid, drive to the parking pose
      LocaliseFine         Selector: Localise (fine) | SpinSearch
    GraspObject            Selector: grasp with the first arm | the other arm (recovery "other_arm"),
                           each a subtree (robot/behaviours/grasp.py)
  DeliverObject            Sequence
    LocateHuman            one look for the human (and more while driving)
    DeliverAtTable         Selector: FromTheSide | FromTheEnd (recovery "other_pose")
      FromTheSide          Sequence
        DriveToHuman       plan and drive to the delivery pose at the table's side
        LocateHumanAtTable not seen yet: turn toward the table / spin until the human is seen
        PlaceObject        free spot in the reach zone (the base slides along the table edge to
                           face it) that the IK dry runs reach; place upright, release, lift up:
                           a subtree (robot/behaviours/place.py)
      FromTheEnd           the same from the table's far end, facing the human
    Retreat                arms home, drive to the parking spot out of the human's way
```

The root is wrapped in :class:`Regrasp`: when the object slips or drops and can still be seen
where the robot can reach it, the whole fetch restarts once (recovery ``"regrasp"``).

Every tick is one control step. Behaviours do not touch the actuators: they write a
:class:`~hoi_assist_env.robot.context.Motion` (TCP targets, base velocity, gripper openings) into
the shared :class:`~hoi_assist_env.robot.context.FetchContext`, which the controller turns into
the ``ctrl`` vector through the whole-body IK. The leaves that look and drive are in
:mod:`hoi_assist_env.robot.behaviours.drive`. A leaf that fails sets ``ctx.cause``
(``not_found``, ``unreachable``, ``slipped``, ``dropped``, ``fallen``) before returning FAILURE.
"""

from __future__ import annotations

import py_trees
from py_trees.common import Status

from hoi_assist_env.robot.behaviours.drive import DriveToHuman, DriveToTarget, Retreat, SetPhase
from hoi_assist_env.robot.behaviours.grasp import grasp_with
from hoi_assist_env.robot.behaviours.look import Localise, LocateHuman, SpinSearch
from hoi_assist_env.robot.behaviours.place import place_object
from hoi_assist_env.robot.context import FetchContext

#: After a slip or a drop the fetch restarts this long (s) later: the object first comes to rest.
#: Restarted at once, the search saw a cup dropped over the table's side still falling (8 cm
#: above the table top), "on no known surface" -- the fetch failed as ``fallen``, and the cup,
#: which came to rest upright on the table in front of the robot, was never picked up again.
REGRASP_SETTLE_S = 1.5


class Regrasp(py_trees.decorators.Decorator):
    """Restart the fetch once when the object slipped or dropped (recovery ``"regrasp"``),
    :data:`REGRASP_SETTLE_S` after it (the arms and the base hold meanwhile)."""

    def __init__(
        self, name: str, child: py_trees.behaviour.Behaviour, ctx: FetchContext, attempts: int = 1
    ) -> None:
        super().__init__(name=name, child=child)
        self.ctx = ctx
        self.attempts = attempts
        self.used = 0
        self.settle_steps = 0

    def initialise(self) -> None:
        self.used = 0
        self.settle_steps = 0

    def tick(self):
        """While the object settles, do not tick the child (it restarts afterwards)."""
        if self.settle_steps > 0:
            self.settle_steps -= 1
            if self.settle_steps == 0:
                self.decorated.stop(Status.INVALID)
            self.status = Status.RUNNING
            yield self
            return
        yield from super().tick()

    def update(self) -> Status:
        status = self.decorated.status
        if (
            status == Status.FAILURE
            and self.ctx.cause in ("slipped", "dropped")
            and self.used < self.attempts
        ):
            self.used += 1
            self.ctx.recoveries["regrasp"] += 1
            self.ctx.event("recovery", "regrasp")
            self.ctx.held = None
            self.ctx.lost = False
            self.ctx.cart.clear()
            self.ctx.tried.clear()
            self.settle_steps = max(1, int(round(REGRASP_SETTLE_S / self.ctx.world.control_dt)))
            return Status.RUNNING
        return status


def build_tree(ctx: FetchContext, deliver_only: bool = False) -> py_trees.behaviour.Behaviour:
    """The tree above, for the context's current target.

    ``deliver_only``: the object is already in hand (its last delivery failed): only
    ``DeliverObject``.
    """
    deliver = _deliver_object(ctx)
    if deliver_only:
        return Regrasp(
            "Regrasp", py_trees.composites.Sequence("Redeliver", memory=True, children=[deliver]), ctx, 0
        )
    fetch = py_trees.composites.Sequence("FetchAndDeliver", memory=True, children=[_get_object(ctx), deliver])
    return Regrasp("Regrasp", fetch, ctx)


def _get_object(ctx: FetchContext) -> py_trees.behaviour.Behaviour:
    """``GetObject``: find the target, drive to it, look again closely, grasp it."""
    find = py_trees.composites.Selector(
        "FindTarget", memory=True, children=[Localise("Localise", ctx), SpinSearch("SpinSearch", ctx)]
    )
    find_fine = py_trees.composites.Selector(
        "LocaliseFine",
        memory=True,
        children=[Localise("LocaliseFine", ctx, fine=True), SpinSearch("SpinSearchAgain", ctx)],
    )
    approach = py_trees.composites.Sequence(
        "ApproachTarget",
        memory=True,
        children=[
            SetPhase("Approaching", ctx, "approach"),
            find,
            DriveToTarget("DriveToTarget", ctx),
            find_fine,
        ],
    )
    grasp = py_trees.composites.Sequence(
        "GraspObjectPhase",
        memory=True,
        children=[
            SetPhase("Grasping", ctx, "grasp"),
            py_trees.composites.Selector(
                "GraspObject",
                memory=True,
                children=[
                    grasp_with("GraspFirstArm", ctx, "first"),
                    grasp_with("GraspOtherArm", ctx, "other"),
                ],
            ),
        ],
    )
    return py_trees.composites.Sequence("GetObject", memory=True, children=[approach, grasp])


def _deliver_object(ctx: FetchContext) -> py_trees.behaviour.Behaviour:
    """``DeliverObject``: to the table's side (or, failing that, its far end), place, retreat."""

    def deliver_from(name: str, where: str, drive: str, locate: str, place: str, vetted: bool):
        return py_trees.composites.Sequence(
            name,
            memory=True,
            children=[
                DriveToHuman(drive, ctx, where=where),
                LocateHuman(locate, ctx),
                place_object(place, ctx, vetted_only=vetted),
            ],
        )

    at_table = py_trees.composites.Selector(
        "DeliverAtTable",
        memory=True,
        children=[
            deliver_from("FromTheSide", "side", "DriveToHuman", "LocateHumanAtTable", "PlaceObject", True),
            deliver_from(
                "FromTheEnd",
                "end",
                "DriveToTableEnd",
                "LocateHumanAtTableEnd",
                "PlaceObjectFromTheEnd",
                False,
            ),
        ],
    )
    return py_trees.composites.Sequence(
        "DeliverObject",
        memory=True,
        children=[
            SetPhase("Delivering", ctx, "deliver"),
            LocateHuman("LocateHuman", ctx, glance=True),
            at_table,
            Retreat("Retreat", ctx),
        ],
    )

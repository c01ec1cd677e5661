"""What the fetch-and-deliver controller reports: its status, the answer to a request, the
entries of its event log and the causes a fetch can fail with."""

from __future__ import annotations

import enum
from dataclasses import dataclass


class ControllerStatus(str, enum.Enum):
    IDLE = "idle"
    APPROACHING = "approaching"
    GRASPING = "grasping"
    DELIVERING = "delivering"
    DONE = "done"
    FAILED = "failed"


@dataclass(frozen=True)
class RequestResult:
    """The answer to :meth:`FetchDeliverController.request`.

    ``reason``: why it was refused, or "accepted" / "queued" / "pre-empted <old object>" /
    "already fetching".
    """

    accepted: bool
    reason: str


#: Why a request failed: the detail of the one "failed" event that ends it. Other "failed"
#: events describe an attempt (one arm, one pose) that a recovery may still rescue.
#: ``fallen``: the object stands on no surface the robot picks from (tipped over, or on the floor).
FAILURE_CAUSES: tuple[str, ...] = ("not_found", "unreachable", "fallen", "slipped", "dropped", "timeout")


@dataclass(frozen=True)
class FetchEvent:
    """One entry of the controller's log.

    Attributes:
        time_s: simulated seconds (``world.data.time``).
        kind: "request", "refused", "grasped", "delivered", "failed", "dropped", "recovery",
            "yield" (paused for a human moving close), "resumed"; and notes on how a fetch went:
            "parked", "retry" (a missed grasp), "shift" (the base slid along the table),
            "look_again" (a hand next to the free spots), "turned", "direct" (a stalled
            straight line), "side_step" (the last leg passed furniture too close: stepped
            sideways first), "late_retreat" (the time limit ran out after the delivery: the
            fetch is done, not failed).
        object: the object concerned (None for a refused label without one).
        detail: failure cause ("not_found", "unreachable", "slipped", "timeout"), recovery
            name, or a short description.
    """

    time_s: float
    kind: str
    object: str | None
    detail: str

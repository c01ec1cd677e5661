"""What every behaviour of the fetch tree shares: the context and a control-step counter."""

from __future__ import annotations

import py_trees
from py_trees.common import Status


class Leaf(py_trees.behaviour.Behaviour):
    """A leaf with the shared context and a step counter since it started."""

    def __init__(self, name: str, ctx) -> None:
        super().__init__(name)
        self.ctx = ctx
        self.k = 0

    def initialise(self) -> None:
        self.k = 0

    def update(self) -> Status:
        self.k += 1
        return self.run()

    def run(self) -> Status:  # pragma: no cover - overridden
        raise NotImplementedError

    def fail(self, cause: str) -> Status:
        self.ctx.cause = cause
        return Status.FAILURE

    def lost_object(self, doing: str) -> Status | None:
        """FAILURE ("dropped") when the fingers no longer hold the object, else None.

        Logged once per loss: the delivery's fallback (``FromTheEnd``) checks again on its first
        tick, and each check logged a drop (every drop was counted twice)."""
        if not self.ctx.lost and self.ctx.holding_ok():
            return None
        if not self.ctx.lost:
            self.ctx.lost = True
            self.ctx.event("dropped", f"object lost while {doing}")
        return self.fail("dropped")

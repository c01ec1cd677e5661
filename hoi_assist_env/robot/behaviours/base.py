"""What the behaviours of the fetch tree share: the context, a control-step counter, the late
finish of a stage (:class:`StageLeaf`) and the restart of a subtree on request
(:class:`RestartWhenAsked`)."""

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


class StageLeaf(Leaf):
    """A stage of a subtree that may report its end one control step late.

    Where the step that ends one stage must not also start the next (the next starts at the
    following control step), :meth:`finish` returns RUNNING and the status is reported at the next
    tick, with no work then; the next stage starts in that tick.
    """

    def initialise(self) -> None:
        super().initialise()
        self._finished: Status | None = None

    def update(self) -> Status:
        if self._finished is not None:  # the end reported one control step late: no work now
            return self._finished
        return super().update()

    def finish(self, status: Status) -> Status:
        """End with ``status`` at the next control step (the next stage starts then)."""
        self._finished = status
        return Status.RUNNING


class RestartWhenAsked(py_trees.decorators.Decorator):
    """Restart the child at the next control step when it failed with ``state.<flag>`` set (the
    flag is cleared): a behaviour inside asks for another attempt by setting it and failing."""

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, state: object, flag: str) -> None:
        super().__init__(name=name, child=child)
        self.state, self.flag = state, flag

    def update(self) -> Status:
        status = self.decorated.status
        if status == Status.FAILURE and getattr(self.state, self.flag):
            setattr(self.state, self.flag, False)
            self.decorated.stop(Status.INVALID)
            return Status.RUNNING
        return status

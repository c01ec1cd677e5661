"""A clear error instead of a hang: an OpenGL (EGL) context in a process forked after its parent
made one.

Mesa's software EGL keeps process-wide state from the first context on; a child ``fork``-ed after
that hangs, without an error, in its first context of its own (``gym.make_vec(...,
vectorization_mode="async")`` or Stable-Baselines3's ``SubprocVecEnv(start_method="fork")`` once
the parent has reset an env: the reset renders the observer image, and with camera perception
every step renders the robot's head camera). Every context this package creates goes through
:func:`before_context`, which refuses in such a child, naming the fix: the ``spawn`` start method.
"""

from __future__ import annotations

import os

_made_in: int | None = None  # the pid of the first process that made a context
_inherited = False  # this process was forked after its parent had made one


def _after_fork_in_child() -> None:
    global _inherited, _made_in
    if _made_in is not None:
        _inherited = True
        _made_in = None


os.register_at_fork(after_in_child=_after_fork_in_child)


def before_context() -> None:
    """Call before creating an OpenGL context: RuntimeError in a child forked after its parent had
    made one; otherwise it notes that this process makes one."""
    global _made_in
    if _inherited:
        raise RuntimeError(
            "this process was forked after its parent created an OpenGL (EGL) context, and a new "
            "context here would hang (Mesa's EGL does not survive fork): start worker processes with "
            "'spawn' -- gym.make_vec(..., vectorization_mode='async', vector_kwargs={'context': 'spawn'}), "
            "SubprocVecEnv(..., start_method='spawn') -- or create the envs before anything renders"
        )
    if _made_in is None:
        _made_in = os.getpid()

"""Timing helpers shared by the benchmark scripts."""

from __future__ import annotations

import time


class Timed:
    """Wraps a callable and sums its wall time (``seconds``) over its ``calls``."""

    def __init__(self, fn) -> None:
        self.fn, self.seconds, self.calls = fn, 0.0, 0

    def __call__(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - start
            self.calls += 1

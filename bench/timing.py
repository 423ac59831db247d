"""Timing helper shared by the benchmarks in this folder."""

from __future__ import annotations

import time
from collections.abc import Callable


def per_call_us(function: Callable[[], object], repeat: int, batches: int = 5) -> float:
    """Fastest of ``batches`` batches of the mean time per call, in microseconds (the least-disturbed run)."""
    best = float("inf")
    for _ in range(batches):
        start = time.perf_counter()
        for _ in range(repeat):
            function()
        best = min(best, (time.perf_counter() - start) / repeat * 1e6)
    return best

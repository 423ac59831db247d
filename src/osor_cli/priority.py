"""Real-time scheduling of the driver's process.

The driver's latency tail comes from waiting for a core (docs/BENCHMARKS.md): a SCHED_FIFO process
runs as soon as its frame arrives, ahead of every ordinary process. Its read thread then runs one
level above its other threads (osor_driver.driver).
"""

from __future__ import annotations

import os
import sys

#: SCHED_FIFO priority of the driver's process by default: the middle of the range, as ros2_control
#: and the UR driver use for their real-time threads.
DEFAULT_REALTIME_PRIORITY = 50


def enter_realtime(priority: int) -> bool:
    """Run this process SCHED_FIFO at ``priority`` (0: leave it alone); call it before any thread
    starts, so DDS, executor and read threads inherit it. Returns whether it is real-time now.

    Where the system does not permit it (no CAP_SYS_NICE, no rtprio limit), say so and go on at
    normal priority: the driver works, with a longer latency tail."""
    if priority == 0:
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        print(
            f"osor up: real-time scheduling (SCHED_FIFO {priority}) is not permitted here; the driver runs at "
            "normal priority (README: 'Latency and real-time scheduling')",
            file=sys.stderr,
            flush=True,
        )
        return False
    return True

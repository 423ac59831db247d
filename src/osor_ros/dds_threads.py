"""Keeping Fast DDS's event thread from preempting the driver's read thread.

Every write on a reliable writer wakes the participant's event thread (``dds.ev.<n>``, which runs
the heartbeat and retransmission timers), and Linux ran it at once on the writer's core: with the
default topics it preempted the read thread ~2000 times a second, mostly in the middle of a
publish, which then resumed with cold caches and sometimes waited behind another process. A
SCHED_BATCH thread never preempts on wake-up: it runs when a core is free or at the next tick,
which only delays those timers by a few milliseconds. In bench/bench_driver.py (8 interleaved
pairs of runs) this cut the read thread's involuntary context switches ~10x and the driver's CPU
by ~2 points of a core.

A real-time process (``chrt -f``, ``osor up --realtime-priority``) is left alone: there its read
thread already runs above every other thread of the process (osor_driver.driver). Moving the event
threads to SCHED_BATCH there too saved 5 points of a core, but a real-time thread then waited
for them busily: with the driver on a core of its own, Fast DDS's asynchronous writer thread
(``dds.asyn``) was seen at 80-90 % of that core and the driver stalled for 0.9 s (the kernel's
real-time throttling budget) in 2 of 3 runs; with the event threads left real-time, never.
"""

from __future__ import annotations

import os
from pathlib import Path

EVENT_THREAD_PREFIX = "dds.ev"  # how Fast DDS names its timed-event threads
TASKS = Path("/proc/self/task")


def keep_dds_event_threads_from_preempting() -> int:
    """Move this process's Fast DDS event threads to SCHED_BATCH; returns how many were moved.

    Does nothing in a real-time process, off Linux, or where no thread has that name (another RMW)."""
    if not TASKS.is_dir() or os.sched_getscheduler(0) != os.SCHED_OTHER:
        return 0
    moved = 0
    for task in TASKS.iterdir():
        try:
            if not (task / "comm").read_text().startswith(EVENT_THREAD_PREFIX):
                continue
            thread_id = int(task.name)
            if os.sched_getscheduler(thread_id) == os.SCHED_OTHER:
                os.sched_setscheduler(thread_id, os.SCHED_BATCH, os.sched_param(0))
                moved += 1
        except (FileNotFoundError, ProcessLookupError):  # the thread ended meanwhile
            continue
    return moved

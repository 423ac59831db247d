"""Every real-time measure the driver takes, in one place (what each buys: docs/realtime.md).

* The driver's process runs SCHED_FIFO where the system permits it (:func:`enter_realtime`), so
  its read thread runs ahead of every ordinary process as soon as a frame arrives.
* Within a real-time process the read thread runs one level above the process's other threads
  (:func:`raise_above_process`), so the executor and DDS threads never hold it off a core.
* In an ordinary process, Fast DDS's event threads run SCHED_BATCH
  (:func:`keep_dds_event_threads_from_preempting`). Every reliable write wakes them, and Linux
  otherwise ran them at once on the writer's core, preempting the read thread mid-publish. A
  real-time process leaves them alone: its read thread may wait for them.
* CPU placement: a process may be moved to CPUs of its own (:func:`place`).
* A kernel that preempts only partly lets other tasks' system calls delay a woken real-time
  thread; :func:`kernel_preemption_model` tells which kernel this is.
"""

from __future__ import annotations

import contextlib
import gzip
import os
import re
from collections.abc import Iterable
from pathlib import Path

#: SCHED_FIFO priority of the driver's process by default: the middle of the range, as ros2_control
#: and the UR driver use for their real-time threads.
DEFAULT_REALTIME_PRIORITY = 50
#: How Fast DDS names its timed-event threads.
DDS_EVENT_THREAD_PREFIX = "dds.ev"
TASKS = Path("/proc/self/task")
#: Kernel preemption models under which a woken real-time thread may wait for another task's system call.
PARTLY_PREEMPTIBLE = ("none", "voluntary")
_BUILD_DEFAULTS = {"CONFIG_PREEMPT_NONE": "none", "CONFIG_PREEMPT_VOLUNTARY": "voluntary", "CONFIG_PREEMPT": "full"}


def enter_realtime(priority: int) -> bool:
    """Run this process SCHED_FIFO at ``priority`` (0: leave it alone). Call it before any thread
    starts, so the DDS, executor and read threads inherit it. Returns whether it is real-time now:
    False also where the system does not permit it (no CAP_SYS_NICE, no rtprio limit)."""
    if priority == 0:
        return False
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        return False
    return True


def raise_above_process() -> None:
    """Under a real-time process, run the calling thread one priority level above the others."""
    policy = os.sched_getscheduler(0)
    if policy in (os.SCHED_FIFO, os.SCHED_RR):
        priority = min(os.sched_getparam(0).sched_priority + 1, os.sched_get_priority_max(policy))
        os.sched_setscheduler(0, policy, os.sched_param(priority))


def keep_dds_event_threads_from_preempting() -> int:
    """Move this process's Fast DDS event threads to SCHED_BATCH; returns how many were moved.

    Does nothing in a real-time process, off Linux, or where no thread has that name (another RMW)."""
    if not TASKS.is_dir() or os.sched_getscheduler(0) != os.SCHED_OTHER:
        return 0
    moved = 0
    for task in TASKS.iterdir():
        try:
            if not (task / "comm").read_text().startswith(DDS_EVENT_THREAD_PREFIX):
                continue
            thread_id = int(task.name)
            if os.sched_getscheduler(thread_id) == os.SCHED_OTHER:
                os.sched_setscheduler(thread_id, os.SCHED_BATCH, os.sched_param(0))
                moved += 1
        except (FileNotFoundError, ProcessLookupError):  # the thread ended meanwhile
            continue
    return moved


def place(pid: int, cpus: Iterable[int]) -> None:
    """Move process ``pid`` to ``cpus`` (none: leave it); where a cpuset forbids them, it stays put.

    For a child that is still starting Python: no other thread exists yet, so all it runs inherits this."""
    cpus = set(cpus)
    if cpus:
        with contextlib.suppress(OSError):
            os.sched_setaffinity(pid, cpus)


def preemption_model(sched_preempt: str | None, cmdline: str, kernel_version: str, config: str | None) -> str | None:
    """The kernel's preemption model ("none", "voluntary", "full", "lazy", "rt"), or None if unknown.

    From, in order: debugfs's ``sched/preempt`` (the active model in parentheses), PREEMPT_RT in
    ``uname -v``, a ``preempt=`` boot option of a PREEMPT_DYNAMIC kernel, the build's default."""
    if sched_preempt and (active := re.search(r"\((\w+)\)", sched_preempt)):
        return active.group(1)
    if "PREEMPT_RT" in kernel_version:
        return "rt"
    if "PREEMPT_DYNAMIC" in kernel_version and (option := re.search(r"(?:^|\s)preempt=(\w+)", cmdline)):
        return option.group(1)
    if config is not None:
        for option, model in _BUILD_DEFAULTS.items():
            if re.search(rf"^{option}=y$", config, re.MULTILINE):
                return model
    return None


def kernel_preemption_model() -> str | None:
    """:func:`preemption_model` of the running kernel, from what this process may read."""

    def text(path: str) -> str | None:
        try:
            data = Path(path).read_bytes()
        except OSError:
            return None
        return (gzip.decompress(data) if path.endswith(".gz") else data).decode(errors="replace")

    kernel = os.uname()
    config = text("/proc/config.gz") or text(f"/boot/config-{kernel.release}")
    active = text("/sys/kernel/debug/sched/preempt")
    return preemption_model(active, text("/proc/cmdline") or "", kernel.version, config)

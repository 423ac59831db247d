"""Real-time scheduling of the driver's process.

The driver's latency tail comes from waiting for a core (docs/BENCHMARKS.md): a SCHED_FIFO process
runs ahead of every ordinary process as soon as its frame arrives, or, on a kernel without full
preemption, as soon as the task on its CPU leaves the kernel. Its read thread then runs one level
above its other threads (osor_driver.driver).
"""

from __future__ import annotations

import gzip
import os
import re
import sys
from pathlib import Path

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


#: Kernel preemption models under which a woken real-time thread may wait for another task's
#: system call to finish (milliseconds, here: docs/BENCHMARKS.md).
PARTLY_PREEMPTIBLE = ("none", "voluntary")
_BUILD_DEFAULTS = {"CONFIG_PREEMPT_NONE": "none", "CONFIG_PREEMPT_VOLUNTARY": "voluntary", "CONFIG_PREEMPT": "full"}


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


def warn_if_partly_preemptible() -> None:
    """One line for a real-time driver on a kernel that lets other tasks' system calls delay it."""
    model = kernel_preemption_model()
    if model in PARTLY_PREEMPTIBLE:
        print(
            f"osor up: this kernel preempts only partly (preempt={model}): the real-time driver can still wait "
            "for other tasks' system calls; boot with preempt=full or a PREEMPT_RT kernel for a hard latency tail",
            file=sys.stderr,
            flush=True,
        )

"""Real-time smoke tests of the driver on real ports: the simulated hand on a pty, ``loop://``, a port
that is gone, a controller that stops reading; and the real-time scheduling measures.

Everything else about the driver is tested in simulated time (test_driver.py, test_faults.py)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import threading
import time
import tty

import numpy as np
import pytest

from osor_driver.core import DriverCore, DriverSettings, LinkState
from osor_driver.link import LinkError, SerialLink
from osor_driver.runner import DriverRunner
from osor_estimator import JointFrames
from osor_protocol.messages import StatusFlag

from .simhand import Log
from .tolerances import LIVE_ANGLE_TOLERANCE_RAD

pytestmark = pytest.mark.realtime


class Published:
    """The runner's publish callback: keeps the samples, lets a test wait for a condition."""

    def __init__(self) -> None:
        self.samples: list = []
        self.changed = threading.Condition()

    def __call__(self, result) -> None:
        with self.changed:
            self.samples += result.samples
            self.changed.notify_all()

    def wait_for(self, predicate, timeout_s: float) -> bool:
        with self.changed:
            return self.changed.wait_for(lambda: bool(self.samples) and predicate(self.samples[-1]), timeout_s)


def _runner(url: str, kinematics, settings: DriverSettings | None = None) -> tuple[DriverRunner, Published, Log]:
    published, log = Published(), Log()
    core = DriverCore(JointFrames.from_kinematics(kinematics), kinematics, settings or DriverSettings())
    return DriverRunner(core, SerialLink(url), published, log), published, log


def test_the_runner_drives_the_simulated_hand_on_a_pty_in_real_time(sim_server, kinematics):
    runner, published, log = _runner(sim_server.device_path, kinematics)
    runner.core.set_output_every(5)
    assert runner.connect().num_channels == 12
    runner.start()
    try:
        runner.command(np.full(12, 80e3))  # from this thread, while the read thread rests
        assert published.wait_for(lambda s: np.abs(s.pressure_pa - 80e3).max() < 3e3, 5.0)
        plant = sim_server.firmware.plant
        assert published.wait_for(lambda s: np.abs(s.angle_rad - plant.angle_rad).max() < LIVE_ANGLE_TOLERANCE_RAD, 3.0)
        assert runner.core.decoder_stats.crc_errors == 0 and runner.failed is None
    finally:
        assert runner.close()
    assert runner.core.state is LinkState.CLOSED and not runner.link.is_open
    assert np.abs(published.samples[-1].pressure_pa).max() < 2e3
    assert ("info", "chambers vented") in log.lines


def test_a_hand_at_rest_on_the_pty_streams_at_the_idle_rate_until_a_command(sim_server, kinematics):
    """The pty server rests while its controller is idle (waiting on the port, the next idle frame
    and the watchdog), and a command brings the full rate back at once."""
    runner, published, _ = _runner(sim_server.device_path, kinematics)
    runner.core.set_output_every(5)
    runner.connect()
    runner.start()
    try:
        assert published.wait_for(lambda s: StatusFlag.IDLE in s.status, 5.0)
        start = len(published.samples)
        time.sleep(1.0)
        idle = published.samples[start:]
        idle_hz = runner.core.settings.idle_telemetry_rate_hz
        assert 0.6 * idle_hz <= len(idle) <= 1.2 * idle_hz
        assert all(StatusFlag.IDLE in s.status and s.joint_valid.all() for s in idle)
        runner.command(np.full(12, 30e3))
        assert published.wait_for(lambda s: StatusFlag.IDLE not in s.status, 0.5)
        start = len(published.samples)
        time.sleep(0.3)
        moving = published.samples[start:]
        # every fifth frame of 1 kHz again (a simulated hand short of CPU skips some: the median)
        assert len(moving) > 10 and np.median(np.diff([s.device_time_s for s in moving])) < 0.006
        assert sim_server.firmware.watchdog_trips == 0 and runner.failed is None
    finally:
        assert runner.close()


@pytest.mark.realtime(hand=False)
def test_a_silent_port_fails_the_handshake_clearly(kinematics):
    runner, _, _ = _runner("loop://", kinematics, DriverSettings(handshake_timeout_s=0.3))
    # loop:// echoes our own HELLO back: not a controller, so no HELLO_ACK ever arrives.
    with pytest.raises(LinkError, match=re.escape("loop://: no HELLO_ACK within 0.3 s")):
        runner.connect()


@pytest.mark.realtime(hand=False)
def test_an_unopenable_port_is_reported_with_its_name():
    with pytest.raises(LinkError, match="cannot open '/dev/does-not-exist'"):
        SerialLink("/dev/does-not-exist").open()


def test_a_controller_that_stops_reading_fails_the_write_clearly_and_in_bounded_time():
    """Once the pty's buffers are full, write() gives up after the write timeout with a reason
    instead of blocking forever."""
    master, slave = os.openpty()
    tty.setraw(slave)
    link = SerialLink(os.ttyname(slave), write_timeout_s=0.2)
    try:
        link.open()
        started_s = time.monotonic()
        with pytest.raises(LinkError, match=r"took no output for 0\.2 s .* the controller stopped reading"):
            for _ in range(100_000):  # far more than the pty buffers hold
                link.write(b"\x01\x02\x03\x00")
        assert 0.2 <= time.monotonic() - started_s < 5.0
    finally:
        link.close()
        os.close(master)
        os.close(slave)


_PRIORITY_PROBE = """
import os, threading
from osor_driver.realtime import raise_above_process
seen = []
def probe():
    raise_above_process()
    seen.append(os.sched_getparam(0).sched_priority)
thread = threading.Thread(target=probe)
thread.start()
thread.join()
print(os.sched_getparam(0).sched_priority, seen[0])
"""


def _realtime_permitted() -> bool:
    return (
        shutil.which("chrt") is not None and subprocess.run(["chrt", "-f", "10", "true"], check=False).returncode == 0
    )


def test_under_a_real_time_process_the_read_thread_runs_one_level_above_the_others():
    """What `chrt -f 10 osor up` gives the driver: the calling thread 11, the rest of the process 10;
    an ordinary process stays as it is."""
    ordinary = subprocess.run([sys.executable, "-c", _PRIORITY_PROBE], capture_output=True, text=True, check=True)
    assert ordinary.stdout.split() == ["0", "0"]
    if not _realtime_permitted():
        pytest.skip("real-time scheduling is not permitted here")
    realtime = subprocess.run(
        ["chrt", "-f", "10", sys.executable, "-c", _PRIORITY_PROBE], capture_output=True, text=True, check=True
    )
    assert realtime.stdout.split() == ["10", "11"]


_EVENT_THREAD_PROBE = """
import os
from pathlib import Path
import rclpy
from osor_driver.realtime import DDS_EVENT_THREAD_PREFIX, keep_dds_event_threads_from_preempting
rclpy.init()
node = rclpy.create_node("probe")
moved = keep_dds_event_threads_from_preempting()
tasks = Path("/proc/self/task").iterdir()
events = [int(t.name) for t in tasks if (t / "comm").read_text().startswith(DDS_EVENT_THREAD_PREFIX)]
batch = sum(os.sched_getscheduler(tid) == os.SCHED_BATCH for tid in events)
print(len(events), moved, batch)
node.destroy_node()
rclpy.shutdown()
"""


def test_dds_event_threads_cannot_preempt_the_read_thread_and_a_real_time_process_is_left_alone():
    """Fast DDS's event threads become SCHED_BATCH (no wake-up preemption); under `chrt -f` nothing
    moves (a real-time thread may wait for them: osor_driver.realtime)."""
    ordinary = subprocess.run([sys.executable, "-c", _EVENT_THREAD_PROBE], capture_output=True, text=True, check=True)
    events, moved, batch = map(int, ordinary.stdout.split())
    assert events >= 1 and moved == events and batch == events
    if not _realtime_permitted():
        pytest.skip("real-time scheduling is not permitted here")
    realtime = subprocess.run(
        ["chrt", "-f", "10", sys.executable, "-c", _EVENT_THREAD_PROBE], capture_output=True, text=True, check=True
    )
    assert realtime.stdout.split()[1:] == ["0", "0"]

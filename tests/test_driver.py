"""The driver core against the simulated hand on a real pty (no ROS)."""

import dataclasses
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

from osor_driver.commands import CommandError, PressureLimits, validate_command
from osor_driver.driver import DriverSettings, HandDriver, LinkState
from osor_driver.link import ControllerLink, LinkError
from osor_msgs_py.layout import IMU_NAMES
from osor_protocol.messages import Heartbeat
from osor_sim.firmware import build_firmware
from osor_sim.pty_server import PtyServer

from .tolerances import LIVE_ANGLE_TOLERANCE_RAD


class Samples:
    """A sink that keeps what it is given and lets a test wait for a condition."""

    def __init__(self):
        self.items = []
        self.changed = threading.Condition()

    def __call__(self, sample):
        with self.changed:
            self.items.append(sample)
            self.changed.notify_all()

    def wait_for(self, predicate, timeout_s):
        with self.changed:
            return self.changed.wait_for(lambda: bool(self.items) and predicate(self.items[-1]), timeout_s)


@pytest.fixture
def connected(sim_server, kinematics):
    samples = Samples()
    errors = []
    driver = HandDriver(
        ControllerLink(sim_server.device_path),
        kinematics,
        sink=samples,
        clock_ns=time.monotonic_ns,
        on_error=errors.append,
    )
    driver.connect()
    driver.start_reading()
    yield driver, samples, errors
    driver.vent_and_close()


def test_handshake_reports_the_hand_and_telemetry_streams(connected):
    driver, samples, _ = connected
    assert (driver.hello.num_channels, driver.hello.num_imus) == (12, 13)
    assert samples.wait_for(lambda s: True, 2.0)
    time.sleep(0.5)  # a rate measurement needs a window of real time
    count = driver.samples_received
    time.sleep(0.5)
    assert 350 < driver.samples_received - count < 650  # 1 kHz telemetry
    assert driver.link.decoder_stats.crc_errors == 0


def test_commanded_pressures_move_the_joints_and_vent_on_close(connected, sim_server):
    driver, samples, _ = connected
    plant = sim_server.firmware.plant
    target = np.full(12, 80e3)
    driver.command(target)
    assert samples.wait_for(lambda s: np.abs(s.pressure_pa - target).max() < 3e3, 5.0)
    # Every joint flexed, and the estimate follows the simulated hand's true joint angles.
    assert np.all(plant.angle_rad - plant.actuators.model.rest_angle_rad > np.deg2rad(10))
    assert samples.wait_for(lambda s: np.abs(s.angle_rad - plant.angle_rad).max() < LIVE_ANGLE_TOLERANCE_RAD, 3.0)
    assert driver.vent_and_close()
    assert driver.state is LinkState.CLOSED
    assert np.abs(samples.items[-1].pressure_pa).max() < 2e3


def test_with_decimated_outputs_every_frame_is_still_fused_and_commands_still_act(connected, sim_server):
    """Outputs every 5th frame: the read thread rests and fuses in batches, but it sees every frame
    (no sequence gap), hands over every 5th sample, and a command moves the hand (it wakes the
    resting thread)."""
    driver, samples, _ = connected
    driver.set_output_every(5)
    assert samples.wait_for(lambda s: s.index % 5 == 0, 2.0)
    first = len(samples.items)
    target = np.full(12, 60e3)
    driver.command(target)
    assert samples.wait_for(lambda s: np.abs(s.pressure_pa - target).max() < 3e3, 5.0)
    delivered = samples.items[first:]
    steps = np.diff([s.index for s in delivered])
    assert {s.index % 5 for s in delivered} == {0} and np.all(steps % 5 == 0)
    if np.any(steps > 5):  # an output is skipped only if it came late (a stall of this machine)
        assert driver.counters.late_frames > 0
    assert np.all(np.diff([s.device_time_s for s in delivered]) > 0)
    assert driver.link.stats.frames_lost == 0
    plant = sim_server.firmware.plant
    assert samples.wait_for(lambda s: np.abs(s.angle_rad - plant.angle_rad).max() < LIVE_ANGLE_TOLERANCE_RAD, 3.0)


def test_a_commands_first_setpoint_goes_out_from_the_calling_thread_at_once(connected):
    """Even while the read thread rests between outputs, the first slew step is on the wire when
    command() returns (the service -> wire latency); the read thread streams the steps after it."""
    driver, samples, _ = connected
    driver.set_output_every(20)  # long rests
    assert samples.wait_for(lambda s: s.index % 20 == 0, 2.0)
    sent = driver.link.stats.frames_sent
    driver.command(np.full(12, 60e3))
    assert driver.link.stats.frames_sent > sent
    first_step = driver.setpoint_pa.copy()
    assert 0.0 < first_step.min() < 60e3  # one slew step toward the target, not all of it
    assert samples.wait_for(lambda s: np.array_equal(driver.setpoint_pa, driver.target_pa), 2.0)


def test_bad_commands_never_reach_the_wire(connected):
    driver, _, _ = connected
    sent = driver.link.stats.frames_sent
    with pytest.raises(CommandError, match="non-finite pressure for pinky_distal"):
        driver.command(np.array([0, np.nan] + [0] * 10))
    with pytest.raises(CommandError, match="expected 12 chamber pressures"):
        driver.command(np.zeros(11))
    assert driver.link.stats.frames_sent - sent <= 2  # at most heartbeats went out meanwhile


def test_commands_are_clamped_to_the_configured_limits():
    command = validate_command(np.array([-90e3, 200e3] + [10e3] * 10), PressureLimits.uniform(-50e3, 140e3))
    assert command.pressure_pa[:2].tolist() == [-50e3, 140e3]
    assert command.clamp_report() == "clamped to limits: pinky_proximal, pinky_distal"


def test_a_silent_port_fails_the_handshake_clearly(kinematics):
    driver = HandDriver(
        ControllerLink("loop://"),
        kinematics,
        sink=lambda s: None,
        clock_ns=time.monotonic_ns,
        settings=DriverSettings(handshake_timeout_s=0.3),
    )
    # loop:// echoes our own HELLO back: not a controller, so no HELLO_ACK ever arrives.
    with pytest.raises(LinkError, match=re.escape("no HELLO_ACK from 'loop://' within 0.3 s")):
        driver.connect()


def test_an_unopenable_port_is_reported_with_its_name(kinematics):
    with pytest.raises(LinkError, match="cannot open '/dev/does-not-exist'"):
        ControllerLink("/dev/does-not-exist").open()


def test_a_controller_that_stops_reading_fails_the_write_clearly_and_in_bounded_time(firmware):
    """A controller that answers the handshake, then takes no more input: once the pty's buffers
    are full, send() gives up after the write timeout with a reason instead of blocking forever."""
    master, slave = os.openpty()
    tty.setraw(slave)

    def answer_the_handshake_only():
        reply = b""
        while not reply:
            reply = firmware.receive(os.read(master, 4096), 0.0)
        os.write(master, reply)

    threading.Thread(target=answer_the_handshake_only, daemon=True).start()
    link = ControllerLink(os.ttyname(slave), write_timeout_s=0.2)
    try:
        link.open(handshake_timeout_s=2.0)
        started_s = time.monotonic()
        with pytest.raises(LinkError, match=r"took no output for 0\.2 s .* the controller stopped reading"):
            for _ in range(100_000):  # far more than the pty buffers hold
                link.send(Heartbeat())
        assert 0.2 <= time.monotonic() - started_s < 5.0
        assert link.stats.frames_sent > 100  # the writes that fit went out whole, one frame each
    finally:
        link.close()
        os.close(master)
        os.close(slave)


def test_limits_beyond_the_controllers_are_refused(sim_server, kinematics):
    settings = DriverSettings(limits=PressureLimits.uniform(-50e3, 200e3))
    driver = HandDriver(
        ControllerLink(sim_server.device_path),
        kinematics,
        sink=lambda s: None,
        clock_ns=time.monotonic_ns,
        settings=settings,
    )
    with pytest.raises(LinkError, match=re.escape("exceed the controller's -50000..140000 Pa")):
        driver.connect()


def test_heartbeats_too_sparse_for_the_controllers_watchdog_are_refused(sim_server, kinematics):
    driver = HandDriver(
        ControllerLink(sim_server.device_path),
        kinematics,
        sink=lambda s: None,
        clock_ns=time.monotonic_ns,
        settings=DriverSettings(heartbeat_period_s=0.3),  # the simulated controller's watchdog: 0.5 s
    )
    with pytest.raises(LinkError, match=re.escape("more than half the controller's watchdog timeout (0.5 s)")):
        driver.connect()


def test_commands_are_refused_once_shutdown_has_begun(connected):
    driver, samples, _ = connected
    driver.command(np.full(12, 60e3))
    assert samples.wait_for(lambda s: s.pressure_pa.min() > 50e3, 5.0)
    closer = threading.Thread(target=driver.vent_and_close)
    closer.start()
    time.sleep(0.05)
    with pytest.raises(CommandError, match="shutting down"):
        driver.command(np.full(12, 60e3))
    closer.join()
    assert np.abs(samples.items[-1].pressure_pa).max() < 2e3


@pytest.mark.parametrize("fused", [("palm_base", "thumb_proximal", "thumb_distal"), IMU_NAMES])
def test_imus_that_fuse_on_board_are_understood(sim_settings, kinematics, fused):
    """A controller announcing quaternion IMUs: the driver turns them into gravity and rates and
    the joint angles still follow the simulated hand."""
    imu = dataclasses.replace(sim_settings.imu, quaternion_imus=tuple(IMU_NAMES.index(name) for name in fused))
    firmware = build_firmware(dataclasses.replace(sim_settings, imu=imu))
    server = PtyServer(firmware)
    stop = threading.Event()
    thread = threading.Thread(target=server.run, args=(stop,), daemon=True)
    thread.start()
    samples = Samples()
    driver = HandDriver(ControllerLink(server.device_path), kinematics, sink=samples, clock_ns=time.monotonic_ns)
    try:
        assert driver.connect().quaternion_imu_mask == sum(1 << IMU_NAMES.index(name) for name in fused)
        driver.start_reading()
        driver.command(np.full(12, 80e3))
        plant = firmware.plant
        assert samples.wait_for(lambda s: np.abs(s.pressure_pa - 80e3).max() < 3e3, 5.0)
        assert samples.wait_for(lambda s: np.abs(s.angle_rad - plant.angle_rad).max() < LIVE_ANGLE_TOLERANCE_RAD, 3.0)
        assert samples.items[-1].imu_valid.all()
    finally:
        driver.vent_and_close()
        stop.set()
        thread.join(timeout=2.0)
        server.close()


_PRIORITY_PROBE = """
import os, threading
from osor_driver.driver import _above_the_other_threads_if_realtime
seen = []
def probe():
    _above_the_other_threads_if_realtime()
    seen.append(os.sched_getparam(0).sched_priority)
thread = threading.Thread(target=probe)
thread.start()
thread.join()
print(os.sched_getparam(0).sched_priority, seen[0])
"""


def test_under_a_real_time_process_the_read_thread_runs_one_level_above_the_others():
    """What `chrt -f 10 osor up` gives the driver: the calling thread 11, the rest of the process 10;
    an ordinary process stays as it is."""
    ordinary = subprocess.run([sys.executable, "-c", _PRIORITY_PROBE], capture_output=True, text=True, check=True)
    assert ordinary.stdout.split() == ["0", "0"]
    if shutil.which("chrt") is None or subprocess.run(["chrt", "-f", "10", "true"], check=False).returncode:
        pytest.skip("real-time scheduling is not permitted here")
    realtime = subprocess.run(
        ["chrt", "-f", "10", sys.executable, "-c", _PRIORITY_PROBE], capture_output=True, text=True, check=True
    )
    assert realtime.stdout.split() == ["10", "11"]


_EVENT_THREAD_PROBE = """
import os
from pathlib import Path
import rclpy
from osor_ros.dds_threads import EVENT_THREAD_PREFIX, keep_dds_event_threads_from_preempting
rclpy.init()
node = rclpy.create_node("probe")
moved = keep_dds_event_threads_from_preempting()
tasks = Path("/proc/self/task").iterdir()
events = [int(t.name) for t in tasks if (t / "comm").read_text().startswith(EVENT_THREAD_PREFIX)]
batch = sum(os.sched_getscheduler(tid) == os.SCHED_BATCH for tid in events)
print(len(events), moved, batch)
node.destroy_node()
rclpy.shutdown()
"""


def test_dds_event_threads_cannot_preempt_the_read_thread_and_a_real_time_process_is_left_alone():
    """Fast DDS's event threads become SCHED_BATCH (no wake-up preemption); under `chrt -f` nothing
    moves (a real-time thread may wait for them in a sched_yield loop: osor_ros.dds_threads)."""
    ordinary = subprocess.run([sys.executable, "-c", _EVENT_THREAD_PROBE], capture_output=True, text=True, check=True)
    events, moved, batch = map(int, ordinary.stdout.split())
    assert events >= 1 and moved == events and batch == events
    if shutil.which("chrt") is None or subprocess.run(["chrt", "-f", "10", "true"], check=False).returncode:
        pytest.skip("real-time scheduling is not permitted here")
    realtime = subprocess.run(
        ["chrt", "-f", "10", sys.executable, "-c", _EVENT_THREAD_PROBE], capture_output=True, text=True, check=True
    )
    assert realtime.stdout.split()[1:] == ["0", "0"]

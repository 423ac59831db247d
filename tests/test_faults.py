"""Each fault the simulated hand can inject: the driver survives it, reports it, and what it had
already received stays intact (the sample stream before the fault is complete and in order)."""

from __future__ import annotations

import dataclasses
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from osor_driver.driver import HandDriver, LinkState
from osor_driver.link import ControllerLink
from osor_msgs_py.layout import JOINT_CHILD_IMU, JOINT_PARENT_IMU, joint_index
from osor_sim.faults import FaultSettings
from osor_sim.firmware import build_firmware
from osor_sim.pty_server import PtyServer

from .tolerances import LIVE_ANGLE_TOLERANCE_RAD

COMMAND_PA = np.full(12, 60e3)


class Rig:
    """The simulated hand with faults on a pty (behind a symlink) and a driver connected to it."""

    def __init__(self, sim_settings, kinematics, link: Path, faults: FaultSettings) -> None:
        self.firmware = build_firmware(dataclasses.replace(sim_settings, faults=faults))
        self.server = PtyServer(self.firmware, link)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.server.run, args=(self._stop,), daemon=True)
        self._thread.start()
        self.samples: list = []
        self.errors: list[str] = []
        self.driver = HandDriver(
            ControllerLink(str(link)), kinematics, sink=self.samples.append, clock_ns=time.monotonic_ns,
            on_error=self.errors.append,
        )  # fmt: skip
        self.driver.connect()
        self.driver.start_reading()

    def run(self, seconds: float, condition=lambda rig: False) -> bool:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            if condition(self):
                return True
            time.sleep(0.01)
        return condition(self)

    def close(self) -> None:
        self.driver.vent_and_close()
        self._stop.set()
        self._thread.join(timeout=3.0)
        self.server.close()


@pytest.fixture
def rig(sim_settings, kinematics, tmp_path):
    made: list[Rig] = []

    def make(**faults: object) -> Rig:
        made.append(Rig(sim_settings, kinematics, tmp_path / "hand", FaultSettings(**faults)))
        return made[-1]

    yield make
    for each in made:
        each.close()


def _device_times_increase(samples: list) -> bool:
    times = np.array([s.device_time_s for s in samples])
    return bool(np.all(np.diff(times) > 0))


def test_dropped_bytes_are_counted_and_the_stream_goes_on(rig):
    hand = rig(drop_byte_probability=2e-4)
    hand.driver.command(COMMAND_PA)
    hand.run(2.5)
    stats = hand.driver.link.decoder_stats
    assert stats.crc_errors + stats.framing_errors > 5
    assert hand.driver.link.stats.frames_lost > 5
    # Every frame the dropped bytes did not destroy reached the outputs, except those still in
    # flight: produced after the newest sample (computed ahead, buffered, being decoded, or
    # destroyed with no later frame to show the gap yet). How many the simulator produced depends
    # on the CPU it got, so no rate is asserted.
    received = len(hand.samples)
    accounted = received + hand.driver.link.stats.frames_lost + hand.driver.counters.late_frames
    newest_us = hand.samples[-1].device_time_us
    produced = hand.firmware.telemetry_frames  # read last: anything counted above was produced before
    in_flight = round((hand.firmware.time_s * 1e6 - newest_us) * hand.firmware.settings.telemetry_rate_hz * 1e-6)
    assert produced - in_flight - 3 <= accounted <= produced and received > 1000
    assert hand.driver.state is LinkState.CONNECTED
    assert _device_times_increase(hand.samples)
    assert np.abs(hand.samples[-1].pressure_pa - COMMAND_PA).max() < 3e3


def test_corrupted_bytes_never_reach_the_outputs(rig):
    hand = rig(corrupt_byte_probability=2e-4)
    hand.driver.command(COMMAND_PA)
    # A count, not a duration: a simulator short of CPU skips frames to keep real time.
    assert hand.run(15.0, lambda r: len(r.samples) > 2500 and r.driver.link.decoder_stats.crc_errors > 5)
    assert _device_times_increase(hand.samples)
    pressures = np.array([s.pressure_pa for s in hand.samples[-500:]])  # 2 s after the command, at least
    assert np.all(np.abs(pressures - COMMAND_PA) < 5e3)  # no corrupted value slipped through the CRC


def test_latency_spikes_mark_outputs_stale_and_old_frames_are_not_published(rig):
    hand = rig(latency_spike_probability=0.003, latency_spike_s=0.3)
    seen_stale = hand.run(4.0, lambda r: r.driver.stale and r.driver.samples_received > 100)
    assert seen_stale
    assert hand.run(4.0, lambda r: r.driver.counters.late_frames > 0)
    assert hand.driver.state is LinkState.CONNECTED and hand.driver.counters.link_losses == 0
    # Published samples are the fresh ones only: their read times never run backwards, and there
    # are fewer of them than frames decoded.
    assert len(hand.samples) < hand.driver.samples_received
    assert np.all(np.diff([s.read_time_s for s in hand.samples]) >= 0)


def test_a_stuck_valve_latches_a_fault_and_vents_the_rest(rig):
    hand = rig(stuck_valve_channel=3, stuck_valve="fill", stuck_open=True)
    hand.driver.command(COMMAND_PA)
    assert hand.run(5.0, lambda r: r.driver.counters.tracking_faults > 0)
    assert not hand.driver.enabled and "[3]" in hand.driver.fault
    assert hand.run(3.0, lambda r: np.abs(np.delete(r.samples[-1].pressure_pa, 3)).max() < 2.5e3)
    with pytest.raises(Exception, match="e-stop latched"):
        hand.driver.command(COMMAND_PA)
    assert any("stuck valve" in message for message in hand.errors)


def test_a_leaking_chamber_shows_as_valve_activity(rig):
    hand = rig(leak_channel=5, leak_conductance=2e-11)
    hand.driver.command(COMMAND_PA)
    hand.run(3.5)
    activity = hand.driver.valve_activity
    assert activity[5] > 0.05 and activity[5] > 5 * np.delete(activity, 5).max()
    assert abs(hand.samples[-1].pressure_pa[5] - COMMAND_PA[5]) < 3e3  # regulation still holds it
    assert hand.driver.enabled  # a leak the controller keeps up with is reported, not a fault


def test_an_imu_that_stops_is_counted_and_its_joints_hold(rig):
    imu = 4  # pinky_distal
    hand = rig(imu_stop=imu, imu_fault_at_s=1.0)
    hand.run(1.5)
    hand.driver.command(COMMAND_PA)
    hand.run(2.0)
    assert hand.driver.counters.invalid_imu_samples[imu] > 500
    assert not hand.samples[-1].imu_valid[imu]
    held = joint_index("pinky_distal")
    moving = [j for j in range(12) if imu not in (JOINT_CHILD_IMU[j], JOINT_PARENT_IMU[j])]
    plant = hand.firmware.plant
    assert np.abs(hand.samples[-1].angle_rad[moving] - plant.angle_rad[moving]).max() < LIVE_ANGLE_TOLERANCE_RAD
    assert np.rad2deg(abs(hand.samples[-1].angle_rad[held] - plant.angle_rad[held])) > 5  # held, not guessed


def test_an_imu_sending_garbage_is_rejected_and_corrupts_nothing(rig):
    imu = 7  # middle_distal
    hand = rig(imu_garbage=imu, imu_fault_at_s=0.5)
    hand.driver.command(COMMAND_PA)
    hand.run(3.0)
    assert hand.driver.counters.implausible_imu_samples[imu] > 1000
    assert np.all(np.isfinite(hand.samples[-1].angle_rad))
    others = [j for j in range(12) if imu not in (JOINT_CHILD_IMU[j], JOINT_PARENT_IMU[j])]
    error = np.abs(hand.samples[-1].angle_rad[others] - hand.firmware.plant.angle_rad[others])
    assert error.max() < LIVE_ANGLE_TOLERANCE_RAD


def test_a_controller_reset_is_detected_and_the_session_restored(rig):
    hand = rig(controller_reset_at_s=1.0)
    hand.driver.command(COMMAND_PA)
    assert hand.run(5.0, lambda r: r.driver.counters.reconnects == 1 and r.driver.state is LinkState.CONNECTED)
    before = hand.driver.samples_received
    assert hand.run(2.0, lambda r: r.driver.samples_received > before + 500)
    assert any("no session" in message for message in hand.errors)
    # The handshake vented the hand; it holds 0 Pa until a new command, which works again.
    assert hand.run(3.0, lambda r: np.abs(r.samples[-1].pressure_pa).max() < 3e3)
    hand.driver.command(COMMAND_PA)
    assert hand.run(3.0, lambda r: np.abs(r.samples[-1].pressure_pa - COMMAND_PA).max() < 3e3)


def test_port_loss_reconnects_with_backoff_when_the_device_returns(rig):
    hand = rig(port_loss_at_s=1.0, port_loss_s=0.8)
    hand.driver.command(COMMAND_PA)
    assert hand.run(3.0, lambda r: r.driver.state is LinkState.LOST or r.driver.counters.link_losses > 0)
    received_before = len(hand.samples)
    assert hand.run(6.0, lambda r: r.driver.counters.reconnects == 1 and r.driver.state is LinkState.CONNECTED)
    assert hand.driver.counters.reconnect_failures >= 1  # it retried while the device was gone
    assert hand.run(2.0, lambda r: len(r.samples) > received_before + 500)
    assert _device_times_increase(hand.samples[:received_before])  # nothing received before was lost
    assert any("serial link lost" in message for message in hand.errors)

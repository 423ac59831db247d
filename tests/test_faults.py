"""Each fault the simulated hand can inject, in simulated time: the driver survives it, reports it on
/diagnostics, and publishes nothing a consumer could take for a measurement."""

from __future__ import annotations

import re

import numpy as np
import pytest

from osor_driver.commands import CommandError
from osor_driver.core import LinkState
from osor_driver.diagnostics import Level, chamber_report, imu_report, link_report
from osor_msgs_py.layout import IMU_NAMES, JOINT_CHILD_IMU, JOINT_PARENT_IMU

from .simhand import SimulatedHand
from .tolerances import LIVE_ANGLE_TOLERANCE_RAD

COMMAND_PA = np.full(12, 60e3)


@pytest.fixture
def rig(sim_settings, kinematics):
    def make(**faults: object) -> SimulatedHand:
        return SimulatedHand(sim_settings, kinematics, output_every=5, **faults)

    return make


def _device_times_increase(samples: list) -> bool:
    return bool(np.all(np.diff([s.device_time_s for s in samples]) > 0))


def _joints_of(imu: int) -> list[int]:
    return [j for j in range(12) if imu in (JOINT_PARENT_IMU[j], JOINT_CHILD_IMU[j])]


def test_dropped_bytes_are_counted_and_every_other_frame_reaches_the_outputs(rig):
    hand = rig(drop_byte_probability=2e-4)
    hand.command(COMMAND_PA)
    hand.run(2.0)
    core = hand.core
    assert core.decoder_stats.crc_errors + core.decoder_stats.framing_errors > 5
    assert core.counters.frames_lost > 5 and core.state is LinkState.CONNECTED
    # Every frame the controller produced is received, or counted lost, or still in flight.
    in_flight = round((hand.firmware.time_s - hand.samples[-1].device_time_s) * 1000)
    accounted = core.samples_received + core.counters.frames_lost
    assert hand.firmware.telemetry_frames - in_flight - 5 <= accounted <= hand.firmware.telemetry_frames
    assert _device_times_increase(hand.samples)
    assert np.abs(hand.samples[-1].pressure_pa - COMMAND_PA).max() < 3e3


def test_corrupted_bytes_never_reach_the_outputs(rig):
    hand = rig(corrupt_byte_probability=2e-4)
    hand.command(COMMAND_PA)
    hand.run(3.0)
    assert hand.core.decoder_stats.crc_errors > 5
    assert _device_times_increase(hand.samples)
    pressures = np.array([s.pressure_pa for s in hand.samples[-200:]])  # the last second
    assert np.all(np.abs(pressures - COMMAND_PA) < 5e3)  # no corrupted value slipped through the CRC


def test_latency_spikes_mark_the_outputs_stale_and_old_frames_are_not_published(rig):
    hand = rig(latency_spike_probability=0.003, latency_spike_s=0.3)
    assert hand.run(4.0, lambda h: h.core.stale)
    assert hand.run(4.0, lambda h: h.core.counters.late_frames > 0)
    assert hand.core.state is LinkState.CONNECTED and hand.core.counters.link_losses == 0
    assert link_report(hand.core, "", False, 0.0, _latency()).values["late_frames_not_published"] != "0"
    # What is published is fresh: read times never run backwards, and fewer than were decoded.
    assert len(hand.samples) < hand.core.samples_received // 5
    assert np.all(np.diff([s.read_time_s for s in hand.samples]) >= 0)


def _latency():
    from osor_driver.diagnostics import LatencyWindow

    return LatencyWindow()


@pytest.mark.parametrize(
    ("stuck_open", "kind", "named"),
    [
        (True, "do not follow their setpoints", "ring_distal at 12"),
        (False, "do not follow their setpoints", "for 60.0"),
    ],
)
def test_a_stuck_fill_valve_latches_a_fault_naming_the_chamber_and_vents_the_rest(rig, stuck_open, kind, named):
    """Stuck open, the chamber settles where the exhaust valve balances the supply (about 123 kPa);
    stuck shut, it never fills: either is a fault, named, the other chambers vented, commands
    refused until enabled."""
    hand = rig(stuck_valve_channel=3, stuck_valve="fill", stuck_open=stuck_open)
    hand.command(COMMAND_PA)
    assert hand.run(5.0, lambda h: bool(h.core.fault))
    assert kind in hand.core.fault and named in hand.core.fault
    assert not hand.core.enabled and any(kind in line for line in hand.log.messages("error"))
    assert hand.run(3.0, lambda h: np.abs(np.delete(h.samples[-1].pressure_pa, 3)).max() < 2.5e3)
    assert np.array_equal(hand.setpoints[-1], np.zeros(12))  # what was sent: the vent
    with pytest.raises(CommandError, match="e-stop latched after a fault"):
        hand.command(COMMAND_PA)
    if stuck_open:  # still far above its vented setpoint, once that has lasted: named, as an error
        assert hand.run(1.0, lambda h: chamber_report(h.core).level is Level.ERROR)
        assert "ring_distal" in chamber_report(hand.core).message


def test_a_healthy_hand_shows_no_chamber_warning_after_gestures_or_while_venting(rig):
    hand = rig()
    levels = []
    for target in (np.full(12, 120e3), np.linspace(-50e3, 140e3, 12), np.full(12, -50e3), np.zeros(12)):
        hand.command(target)
        for _ in range(40):  # 2 s, a report every 50 ms
            hand.run(0.05)
            levels.append(chamber_report(hand.core).level)
    assert set(levels) == {Level.OK}


def test_a_leaking_chamber_is_named_while_the_others_hold(rig):
    hand = rig(leak_channel=5, leak_conductance=2e-11)
    hand.command(COMMAND_PA)
    assert hand.run(5.0, lambda h: chamber_report(h.core).level is Level.WARN)
    report = chamber_report(hand.core)
    assert report.message == "valves keep opening while holding (leak?): middle_proximal"
    assert abs(hand.samples[-1].pressure_pa[5] - COMMAND_PA[5]) < 3e3  # regulation still holds it
    assert hand.core.enabled  # a leak the controller keeps up with is reported, not a fault


@pytest.mark.parametrize(
    ("fault", "imu_name", "cause"),
    [
        ("imu_stop", "pinky_distal", "stale: pinky_distal"),
        ("imu_garbage", "middle_distal", "implausible: middle_distal"),
        ("imu_frozen", "index_proximal", "frozen: index_proximal"),
    ],
)
def test_a_failed_imu_leaves_its_joints_unknown_and_the_others_measured(rig, fault, imu_name, cause):
    """Stopped, sending garbage flagged valid, or frozen: the IMU's joints are published as NaN and
    named on /diagnostics (ERROR); the other joints stay within tolerance of the truth."""
    imu = IMU_NAMES.index(imu_name)
    hand = rig(**{fault: imu, "imu_fault_at_s": 1.0})
    hand.run(0.9)
    hand.command(COMMAND_PA)  # the hand moves while the IMU is failed
    hand.run(2.5)
    sample = hand.samples[-1]
    affected = _joints_of(imu)
    others = [j for j in range(12) if j not in affected]
    assert np.isnan(sample.angle_rad[affected]).all() and np.isnan(sample.velocity_rad_s[affected]).all()
    assert not sample.imu_valid[imu]
    assert np.abs(sample.angle_rad[others] - hand.plant.angle_rad[others]).max() < LIVE_ANGLE_TOLERANCE_RAD
    report = imu_report(hand.core)
    assert report.level is Level.ERROR and cause in report.message
    for j in affected:
        from osor_msgs_py.layout import JOINT_NAMES

        assert JOINT_NAMES[j] in report.values["unknown_joints"]
    # Never published as a measurement: from the fault on, every sample either had the joints as NaN
    # or within tolerance of the truth (checked at the sample's own time is not possible here, so
    # within the published history: no wild value such as the 175 deg garbage once gave).
    published = np.array([s.angle_rad[affected] for s in hand.samples])
    finite = published[np.isfinite(published)]
    assert np.all((finite > -0.5) & (finite < 2.5))


def test_a_controller_reset_is_detected_and_the_session_restored_without_a_false_sample(rig):
    hand = rig(controller_reset_at_s=1.0)
    hand.command(COMMAND_PA)
    assert hand.run(3.0, lambda h: h.core.counters.reconnects == 1 and h.core.state is LinkState.CONNECTED)
    assert any("no session" in line for line in hand.log.messages("error"))
    link = link_report(hand.core, "", False, 0.0, _latency()).values
    assert re.fullmatch(r"[A-Z_]+ #\d+: NO_SESSION", link["last_nack"]), link["last_nack"]
    assert int(link["frames_sent"]) > 0 and int(link["bytes_received"]) > int(link["frames_ok"]) > 0
    assert hand.core.counters.frames_lost < 10  # the controller's sequence restarted: not tens of thousands lost
    assert hand.run(3.0, lambda h: np.abs(h.samples[-1].pressure_pa).max() < 3e3)  # vented by the handshake
    angles = np.array([s.angle_rad for s in hand.samples])
    assert not np.any(np.all(angles == 0.0, axis=1))  # no all-zero JointState, ever
    hand.command(COMMAND_PA)
    assert hand.run(3.0, lambda h: np.abs(h.samples[-1].pressure_pa - COMMAND_PA).max() < 3e3)


def test_port_loss_reconnects_with_backoff_when_the_device_returns(rig):
    hand = rig(port_loss_at_s=1.0, port_loss_s=0.8)
    hand.command(COMMAND_PA)
    assert hand.run(2.0, lambda h: h.core.counters.link_losses == 1)
    before = len(hand.samples)
    assert hand.run(4.0, lambda h: h.core.counters.reconnects == 1 and h.core.state is LinkState.CONNECTED)
    assert hand.core.counters.reconnect_failures >= 1  # it retried while the device was gone
    assert hand.run(2.0, lambda h: len(h.samples) > before + 100)
    assert _device_times_increase(hand.samples[:before])  # nothing received before the loss was lost
    assert any("serial link lost" in line for line in hand.log.messages("error"))
    assert (
        "info",
        "reconnected; the controller vented on the handshake and holds 0 Pa until a command",
    ) in hand.log.lines
    assert hand.core.counters.frames_lost < 10


def test_a_simulated_hand_that_falls_behind_real_time_keeps_every_joint_measured(rig):
    """The emulator starved of CPU runs the missed periods unsent (osor_sim.pty_server) while the
    fingers swing: its IMUs are sampled across the gap, not differentiated over one period of it,
    so the driver sees no absurd acceleration and no joint goes unknown."""
    hand = rig()
    hand.run(1.0)
    for k in range(8):
        hand.command(140e3 if k % 2 == 0 else -50e3)
        hand.run(0.3)
        hand.link.fall_behind(0.08)
    hand.run(0.5)
    assert not hand.core.imu_health.implausible_samples.any(), hand.core.imu_health.implausible_samples
    assert all(sample.joint_valid.all() for sample in hand.samples), hand.log.messages()[:4]

"""The driver (runner and core) against the simulated firmware, in simulated time: the session,
commands and slewing, limits, the e-stop, the watchdog, shutdown. No pty, no thread, no sleep:
every count here is exact."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from osor_driver.commands import CommandError, PressureLimits, validate_command
from osor_driver.core import DriverCore, DriverSettings, LinkState
from osor_driver.diagnostics import Level as DiagnosticLevel
from osor_driver.diagnostics import chamber_report, imu_report, safety_report
from osor_driver.link import LinkError
from osor_estimator import JointFrames
from osor_msgs_py.layout import IMU_NAMES, JOINT_NAMES

from .simhand import SimulatedHand
from .tolerances import LIVE_ANGLE_TOLERANCE_RAD


@pytest.fixture
def make(sim_settings, kinematics):
    def build(settings: DriverSettings | None = None, **options) -> SimulatedHand:
        return SimulatedHand(sim_settings, kinematics, settings, **options)

    return build


def _follows(hand: SimulatedHand) -> bool:
    sample = hand.samples[-1]
    return bool(np.abs(sample.angle_rad - hand.plant.angle_rad).max() < LIVE_ANGLE_TOLERANCE_RAD)


def test_a_session_streams_every_frame_in_order_and_nothing_else(make):
    hand = make()
    assert (hand.core.hello.num_channels, hand.core.hello.num_imus) == (12, 13)
    hand.run(0.5)
    assert abs(hand.core.samples_received - 500) <= hand.firmware.settings.ticks_per_wake  # 1 kHz
    indices = [s.index for s in hand.samples]
    assert indices == list(range(1, len(indices) + 1))  # every frame an output: nothing skipped, nothing late
    counters = hand.core.counters
    assert (hand.core.decoder_stats.crc_errors, counters.frames_lost, counters.late_frames) == (0, 0, 0)
    assert hand.log.lines == []


def test_commanded_pressures_move_the_joints_the_estimate_follows_and_closing_vents(make):
    hand = make(output_every=5)
    hand.command(80e3)
    assert hand.run(5.0, lambda h: np.abs(h.samples[-1].pressure_pa - 80e3).max() < 3e3)
    rest = hand.plant.actuators.model.rest_angle_rad
    assert hand.run(1.0, lambda h: np.all(h.plant.angle_rad - rest > np.deg2rad(10)) and _follows(h))
    assert hand.close()
    assert hand.core.state is LinkState.CLOSED and not hand.link.is_open
    assert np.abs(hand.samples[-1].pressure_pa).max() < 2e3
    assert ("info", "chambers vented") in hand.log.lines


@pytest.mark.parametrize("mounting_std_rad", [0.0, 0.05])
def test_the_imus_diagnostics_say_how_certain_each_joint_is_and_what_tilts_it_learnt(make, mounting_std_rad):
    estimator = dataclasses.replace(DriverSettings().estimator, mounting_std_rad=mounting_std_rad)
    hand = make(DriverSettings(estimator=estimator), output_every=5)
    hand.command(60e3)
    hand.run(1.0)
    values = imu_report(hand.core).values
    assert values["joint_order"].split() == list(JOINT_NAMES)
    angle_std_deg = np.array(values["angle_std_deg"].split(), dtype=float)
    assert np.allclose(angle_std_deg, np.rad2deg(hand.core.estimator.angle_std_rad), atol=0.01)
    assert angle_std_deg.max() < 1.0  # every joint measured by now
    assert values["reacquisitions"].split() == ["0"] * len(JOINT_NAMES)
    if not mounting_std_rad:
        assert "hinge_tilt_deg" not in values
        return
    tilt_deg = np.array(values["hinge_tilt_deg"].split(), dtype=float)
    assert tilt_deg.shape == (len(JOINT_NAMES),) and (tilt_deg >= 0.0).all()
    assert np.allclose(tilt_deg, np.rad2deg(np.abs(hand.core.estimator.axis_tilt_rad).max(axis=1)), atol=0.01)


def test_decimated_outputs_fuse_every_frame_and_hand_over_every_fifth(make):
    hand = make(output_every=5)
    hand.run(0.3)
    hand.command(60e3)
    hand.run(1.5)
    indices = np.array([s.index for s in hand.samples])
    assert np.all(indices % 5 == 0) and np.all(np.diff(indices) == 5)
    assert hand.core.counters.frames_lost == 0
    assert np.all(np.diff([s.device_time_s for s in hand.samples]) > 0)
    assert _follows(hand)


def test_a_commands_first_setpoint_step_is_written_by_the_command_itself(make):
    hand = make(DriverSettings(slew_pa_per_s=1e6), output_every=20)  # long rests between outputs
    hand.run(0.2)
    written = hand.link.bytes_written
    hand.command(60e3)
    assert hand.link.bytes_written > written
    assert np.allclose(hand.core.setpoint_pa, 10e3)  # one 10-ms slew step toward 60 kPa, not all of it
    assert hand.run(0.1, lambda h: np.array_equal(h.core.setpoint_pa, h.core.target_pa))


def test_bad_commands_never_reach_the_wire(make):
    hand = make()
    written = hand.link.bytes_written
    with pytest.raises(CommandError, match="non-finite pressure for pinky_distal"):
        hand.command(np.array([0, np.nan] + [0] * 10))
    with pytest.raises(CommandError, match="expected 12 chamber pressures"):
        hand.runner.command(np.zeros(11))
    assert hand.link.bytes_written == written
    assert hand.core.counters.commands_rejected == 2


def test_commands_are_clamped_to_the_configured_limits():
    command = validate_command(np.array([-90e3, 200e3] + [10e3] * 10), PressureLimits.uniform(-50e3, 140e3))
    assert command.pressure_pa[:2].tolist() == [-50e3, 140e3]
    assert command.clamp_report() == "clamped to limits: pinky_proximal, pinky_distal"


@pytest.mark.parametrize(
    ("settings", "reason"),
    [
        (DriverSettings(limits=PressureLimits.uniform(-50e3, 200e3)), "exceed the controller's -50000..140000 Pa"),
        (DriverSettings(heartbeat_period_s=0.3), "more than half the controller's watchdog timeout (0.5 s)"),
    ],
)
def test_settings_the_controller_cannot_honour_are_refused_at_connect(make, settings, reason):
    hand = make(settings, connect=False)
    with pytest.raises(LinkError, match=re.escape(reason)):
        hand.runner.connect()
    assert not hand.link.is_open


def test_commands_are_refused_once_shutdown_has_begun(make):
    hand = make()
    hand.command(60e3)
    hand.run(1.0)
    result = hand.core.close(hand.now_s)  # the shutdown's first step, as the runner's close() takes it
    assert result.refusal == "the driver is shutting down and venting"
    with pytest.raises(CommandError, match="shutting down"):
        hand.core.command(np.full(12, 60e3), hand.now_s)


@pytest.mark.parametrize("fused", [("palm_base", "thumb_proximal", "thumb_distal"), IMU_NAMES])
def test_imus_that_fuse_on_board_are_understood(sim_settings, kinematics, fused):
    """A controller announcing quaternion IMUs: the driver turns them into gravity and rates and the
    joint angles still follow the simulated hand."""
    imu = dataclasses.replace(sim_settings.imu, quaternion_imus=tuple(IMU_NAMES.index(name) for name in fused))
    hand = SimulatedHand(dataclasses.replace(sim_settings, imu=imu), kinematics, output_every=5)
    assert hand.core.hello.quaternion_imu_mask == sum(1 << IMU_NAMES.index(name) for name in fused)
    hand.command(80e3)
    assert hand.run(4.0, lambda h: np.abs(h.samples[-1].pressure_pa - 80e3).max() < 3e3 and _follows(h))
    assert hand.samples[-1].imu_valid.all() and hand.samples[-1].joint_valid.all()


# ---- limits, e-stop, setpoints ------------------------------------------------------------------------


def test_holding_the_maximum_on_every_chamber_never_trips_the_guard(make):
    """The controller's regulation ripple at 140 kPa stays inside its overpressure margin,
    through the rise and over ten seconds at the maximum."""
    hand = make(output_every=5)
    hand.command(140e3)
    hand.run(15.0)
    assert hand.core.enabled and not hand.core.fault
    assert hand.core.counters.overpressure_vents == 0
    assert [message for level, message in hand.log.lines if level != "info"] == []
    assert np.abs(hand.samples[-1].pressure_pa - 140e3).max() < 2.5e3


def test_a_controller_clock_that_steps_back_is_resynchronised_and_the_stream_goes_on(make):
    """Every frame's delay jumps by 0.3 s at once: at first a backlog, not published as fresh; still
    late after a backlog would have drained, the clock is taken to have stepped, with a warning. (At
    the full rate throughout, so that the count of samples says how long publishing stopped.)"""
    hand = make(DriverSettings(idle_telemetry_rate_hz=0), output_every=5)
    hand.run(1.0)
    hand.clock.offset_s = 0.3
    published = len(hand.samples)
    hand.run(0.5)
    assert len(hand.samples) == published  # late: fused, not published
    hand.run(2.0)
    assert hand.core.counters.clock_resyncs == 1
    assert any("resynchronised" in message for message in hand.log.messages("warning"))
    assert len(hand.samples) - published > 0.8 * 200  # published again, at 200 Hz, for most of the last second
    assert hand.core.enabled and not hand.core.fault


def test_lowering_a_limit_while_holding_slews_the_hand_down_without_a_fault(make):
    hand = make(output_every=5)
    hand.command(123e3)
    assert hand.run(5.0, lambda h: np.abs(h.samples[-1].pressure_pa - 123e3).max() < 3e3)
    published = len(hand.setpoints)
    lowered = dataclasses.replace(hand.core.settings, limits=PressureLimits.uniform(-50e3, 60e3))
    hand.runner.reconfigure(lowered)
    assert np.all(hand.core.target_pa == 60e3)
    assert hand.run(5.0, lambda h: np.abs(h.samples[-1].pressure_pa - 60e3).max() < 3e3)
    assert hand.core.enabled and not hand.core.fault
    steps = np.array(hand.setpoints[published:])[:, 0]
    assert steps[0] < 123e3 and steps[-1] == 60e3 and np.all(np.diff(steps) <= 0)  # slewed, published as sent


def test_the_estop_vents_and_refuses_commands_until_enabled(make):
    hand = make(output_every=5)
    hand.command(60e3)
    hand.run(1.0)
    hand.runner.estop()
    assert np.array_equal(hand.setpoints[-1], np.zeros(12))  # the vent, as published
    assert hand.refusals[-1].startswith("e-stop latched")
    with pytest.raises(CommandError, match="e-stop latched"):
        hand.command(60e3)
    assert hand.run(3.0, lambda h: np.abs(h.samples[-1].pressure_pa).max() < 2e3)
    hand.runner.enable(True)
    assert hand.refusals[-1] == ""
    hand.command(40e3)
    assert hand.run(3.0, lambda h: np.abs(h.samples[-1].pressure_pa - 40e3).max() < 3e3)


def test_the_setpoints_published_are_the_slew_limited_ones_actually_sent(make):
    hand = make(DriverSettings(slew_pa_per_s=100e3), output_every=5)  # 1 kPa per 10-ms step
    hand.command(20e3)
    hand.run(0.5)
    sent = np.array(hand.setpoints)[1:, 0]  # after the handshake's zeros
    assert np.allclose(np.diff(sent), 1e3) and sent[-1] == 20e3


# ---- the controller's watchdog, handshakes --------------------------------------------------------------


def test_a_host_frozen_past_the_watchdog_finds_the_hand_vented_and_the_next_command_recovers(make):
    hand = make(output_every=5)
    hand.command(60e3)
    hand.run(1.5)
    hand.link.rest(0.6)  # the driver does nothing for 0.6 s: no heartbeat reaches the controller
    hand.run(0.3)
    assert hand.firmware.watchdog_trips == 1
    assert any("watchdog vented the hand" in message for message in hand.log.messages("warning"))
    assert np.array_equal(hand.setpoints[-1], np.zeros(12))  # what the controller holds now
    assert hand.run(3.0, lambda h: np.abs(h.samples[-1].pressure_pa).max() < 3e3)
    assert hand.core.enabled and not hand.core.fault  # venting by the watchdog is not a valve fault
    assert safety_report(hand.core).message.startswith("the controller's watchdog vented the hand")
    assert chamber_report(hand.core).level is DiagnosticLevel.OK  # no valve blamed
    hand.command(60e3)
    assert hand.run(3.0, lambda h: np.abs(h.samples[-1].pressure_pa - 60e3).max() < 3e3)
    assert safety_report(hand.core).message == "enabled"


def test_a_stall_just_short_of_the_watchdog_keeps_the_hand_pressurised(make):
    hand = make(output_every=5)
    hand.command(60e3)
    hand.run(1.5)
    hand.link.rest(0.39)  # with the heartbeat period (0.1 s), the last heartbeat is < 0.5 s old
    hand.run(0.5)
    assert hand.firmware.watchdog_trips == 0
    assert np.abs(hand.samples[-1].pressure_pa - 60e3).max() < 3e3


def test_a_controller_that_never_answers_fails_the_handshake_with_the_reason(sim_settings, kinematics):
    hand = SimulatedHand(sim_settings, kinematics, DriverSettings(handshake_timeout_s=0.3), connect=False)
    hand.firmware.receive = lambda data, now_s: b""  # a device that never answers
    with pytest.raises(LinkError, match=re.escape("virtual:osor-hand: no HELLO_ACK within 0.3 s")):
        hand.runner.connect()


@settings(max_examples=25, deadline=None)
@given(st.lists(st.integers(1, 600), min_size=5, max_size=60))
def test_frames_torn_at_any_point_across_reads_decode_exactly_as_whole_ones(sim_settings, kinematics, cuts):
    """The same bytes, split anywhere: the same samples, in the same order."""
    stream = _recorded_stream(sim_settings)
    whole, torn = _whole_stream_core(sim_settings, kinematics), _core(kinematics)
    start, pieces = 0, []
    for cut in cuts:
        pieces.append(stream[start : start + cut])
        start += cut
    pieces.append(stream[start:])
    for piece in pieces:
        torn.step(piece, 0.0)
    assert torn.samples_received == whole.samples_received > 0
    assert np.array_equal(torn.last_sample.pressure_pa, whole.last_sample.pressure_pa)
    assert np.array_equal(torn.estimator.angle_rad, whole.estimator.angle_rad)


_STREAM: list[bytes] = []


def _recorded_stream(sim_settings) -> bytes:
    """What a controller sends from its HELLO_ACK on, for 0.3 s, moving toward 50 kPa (recorded once)."""
    if not _STREAM:
        from osor_kinematics import load_hand_kinematics

        hand = SimulatedHand(sim_settings, load_hand_kinematics(), connect=False)
        read = hand.link.read
        received = bytearray()

        def recording(timeout_s: float) -> bytes:
            data = read(timeout_s)
            received.extend(data)
            return data

        hand.link.read = recording
        hand.runner.connect()
        hand.command(50e3)
        hand.run(0.3)
        _STREAM.append(bytes(received))
    return _STREAM[0]


_WHOLE: list[DriverCore] = []


def _whole_stream_core(sim_settings, kinematics) -> DriverCore:
    """A core that was given the recorded stream in 4096-byte reads (computed once)."""
    if not _WHOLE:
        stream, core = _recorded_stream(sim_settings), _core(kinematics)
        for data in (stream[i : i + 4096] for i in range(0, len(stream), 4096)):
            core.step(data, 0.0)
        _WHOLE.append(core)
    return _WHOLE[0]


def _core(kinematics) -> DriverCore:
    core = DriverCore(JointFrames.from_kinematics(kinematics), kinematics)
    core.port_opened(0.0)
    return core


def test_a_bug_in_the_step_is_not_a_lost_link_it_vents_and_stops_the_driver_loudly(make):
    """A programming error (here a numpy one, a ValueError) is logged with its traceback, the hand is
    vented, the read thread stops and ``failed`` holds the error: never "link lost, reconnecting"."""
    hand = make(output_every=5)
    hand.command(60e3)
    hand.run(1.0)

    def broken(*_args, **_kwargs):
        raise ValueError("operands could not be broadcast together")

    hand.core.estimator.predict_batch = broken
    written = hand.link.bytes_written
    hand.runner.run()  # the read thread's loop: it returns, having stopped
    assert isinstance(hand.runner.failed, ValueError)
    errors = hand.log.messages("error")
    assert any("internal error" in line and "Traceback" in line and "broadcast" in line for line in errors)
    assert not any("link lost" in line for line in errors) and hand.core.counters.link_losses == 0
    assert hand.link.bytes_written > written and not hand.link.is_open  # the vent went out, the port is closed
    assert hand.firmware.setpoint_pa.max() == 0.0  # the controller got the vent


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=2000))
def test_any_bytes_into_a_connected_core_never_raise(sim_settings, kinematics, data):
    """The driver's input boundary: after a handshake, whatever arrives is decoded, counted or dropped."""
    core = _core(kinematics)
    core.step(_recorded_stream(sim_settings)[:3000], 0.0)  # HELLO_ACK and a few frames: connected
    assert core.state is LinkState.CONNECTED
    core.step(data, 0.01)
    core.finish()
    assert core.state in (LinkState.CONNECTED, LinkState.LOST)

"""Idle telemetry: a hand at rest streams at the host's idle rate, anything that changes brings the
full rate back at once, safety keeps its timing, and the driver publishes through it as measured."""

import numpy as np
import pytest

from osor_config import ConfigError
from osor_config.parameters import with_defaults
from osor_driver.core import DriverSettings
from osor_driver.decimation import RateGate
from osor_driver.diagnostics import LatencyWindow, link_report
from osor_driver.parameters import DRIVER_PARAMETERS, settings_from_parameters
from osor_protocol.messages import (
    Heartbeat,
    Hello,
    IdleTelemetry,
    Nack,
    NackReason,
    Setpoints,
    Status,
    StatusFlag,
    Telemetry,
    ValveMode,
    ValveOverride,
)
from osor_sim.firmware import build_firmware

from .simhand import SimulatedHand
from .test_simulator import DT, Host
from .tolerances import LIVE_ANGLE_TOLERANCE_RAD

IDLE_HZ, AFTER_S = 25, 0.2


def _telemetry(host: Host) -> list[Telemetry]:
    return [m for m in host.received if isinstance(m, Telemetry)]


def _idle_host(firmware) -> Host:
    host = Host(firmware)
    host.send(Hello())
    host.send(IdleTelemetry(IDLE_HZ, round(AFTER_S * 1e3)))
    host.run(1.0)
    host.received.clear()
    return host


def test_a_hand_at_rest_streams_at_the_idle_rate_with_its_status(firmware):
    host = _idle_host(firmware)
    host.run(1.0)
    frames = _telemetry(host)
    assert len(frames) == IDLE_HZ and all(StatusFlag.IDLE in f.status for f in frames)
    assert set(np.diff([f.device_time_us for f in frames])) == {round(1e6 / IDLE_HZ)}
    assert sum(isinstance(m, Status) for m in host.received) == 10  # STATUS keeps its own rate


@pytest.mark.parametrize(
    ("change", "wakes"),
    [
        (Setpoints(np.zeros(12)), False),  # the setpoints in force, repeated
        (Heartbeat(), False),
        (Setpoints(np.full(12, 20e3)), True),
        (ValveOverride((ValveMode.HOLD,) * 12), True),
    ],
    ids=["same setpoints", "heartbeat", "new setpoints", "valve override"],
)
def test_a_command_that_changes_something_streams_the_full_rate_from_its_period(firmware, change, wakes):
    host = _idle_host(firmware)
    host.send(change)
    host.run(0.05)
    frames = _telemetry(host)
    if wakes:
        assert len(frames) == 50 and not any(StatusFlag.IDLE in f.status for f in frames)
    else:
        assert 1 <= len(frames) <= 2 and all(StatusFlag.IDLE in f.status for f in frames)


def test_the_watchdog_trips_on_time_while_idle(firmware):
    host = _idle_host(firmware)
    last_message_s = host.time_s
    while host.time_s < last_message_s + 0.499:
        host.time_s += DT
        firmware.ticks(np.array([host.time_s]), np.array([DT]))
    assert not firmware.watchdog_vented
    for _ in range(3):
        host.time_s += DT
        firmware.ticks(np.array([host.time_s]), np.array([DT]))
    assert firmware.watchdog_vented and firmware.watchdog_trips == 1


def test_an_idle_rate_above_the_full_rate_is_refused_and_hello_turns_it_off(firmware):
    host = Host(firmware)
    host.send(Hello())
    host.send(IdleTelemetry(firmware.settings.telemetry_rate_hz + 1, 0))
    assert host.last(Nack).reason is NackReason.OUT_OF_RANGE
    host.send(IdleTelemetry(IDLE_HZ, 0))
    host.send(Hello())
    host.received.clear()
    host.run(0.5)
    assert len(_telemetry(host)) == 500


class WireHost(Host):
    """A host that also keeps every byte the controller sent."""

    def __init__(self, firmware) -> None:
        super().__init__(firmware)
        self.wire = bytearray()

    def _collect(self, data) -> None:
        self.wire += data
        super()._collect(data)


def test_idle_periods_run_at_once_stream_exactly_what_period_by_period_runs_do(sim_settings):
    """The idle fast path against the firmware with it turned off, through rest, a move whose
    regulation ripples, rest again and a watchdog vent: the same bytes."""
    wires, quiet_runs = [], []
    for fast in (True, False):
        firmware = build_firmware(sim_settings)
        run_quiet = firmware._quiet_periods

        def quiet_periods(*args, run_quiet=run_quiet, fast=fast) -> int:
            quiet_runs.append(run_quiet(*args) if fast else 0)
            return quiet_runs[-1]

        firmware._quiet_periods = quiet_periods
        host = WireHost(firmware)
        host.send(Hello())
        host.send(IdleTelemetry(IDLE_HZ, 100))
        host.run(1.0)
        host.send(Setpoints(np.linspace(-30e3, 90e3, 12)))
        host.run(6.0)
        host.run(0.8, heartbeat=False)
        assert firmware.watchdog_trips == 1
        wires.append(bytes(host.wire))
    assert wires[0] == wires[1]
    assert sum(quiet_runs) > 2000  # periods the fast path ran at once


@pytest.fixture
def rig(sim_settings, kinematics):
    def build(settings: DriverSettings | None = None) -> SimulatedHand:
        return SimulatedHand(sim_settings, kinematics, settings, output_every=5)

    return build


def test_the_driver_publishes_an_idle_hand_as_measured_and_a_command_at_the_full_rate(rig):
    hand = rig()
    hand.run(2.0)
    idle = [s for s in hand.samples if StatusFlag.IDLE in s.status]
    assert len(idle) > 0.9 * 1.5 * DriverSettings().idle_telemetry_rate_hz
    assert all(s.joint_valid.all() for s in idle)
    assert np.abs(idle[-1].angle_rad - hand.plant.angle_rad).max() < LIVE_ANGLE_TOLERANCE_RAD
    assert not hand.log.messages("warning") and not hand.log.messages("error")
    assert _link(hand)["controller_idle"] == "True"
    hand.samples.clear()
    hand.command(40e3)
    hand.run(0.1)
    times_s = np.array([s.device_time_s for s in hand.samples])
    assert len(times_s) >= 19 and np.diff(times_s).max() < 0.006  # every fifth frame of 1 kHz again
    assert not any(StatusFlag.IDLE in s.status for s in hand.samples)
    assert _link(hand)["controller_idle"] == "False"


def _link(hand: SimulatedHand) -> dict[str, str]:
    return link_report(hand.core, "", False, 0.0, LatencyWindow()).values


@pytest.mark.parametrize("idle_hz", [DriverSettings().idle_telemetry_rate_hz, 5])
def test_a_hand_at_rest_is_never_stale_between_idle_frames_and_a_silent_controller_is(rig, idle_hz):
    """Freshness is judged against when the next frame is due: an idle period apart at rest, so a
    rate whose period exceeds stale_after_s still reads fresh, while a controller that falls
    silent is reported stale once its frame is that late, and fresh again when it resumes."""
    settings = DriverSettings(idle_telemetry_rate_hz=idle_hz)
    assert 1.0 / idle_hz >= settings.stale_after_s
    hand = rig(settings)
    hand.run(1.0)
    assert StatusFlag.IDLE in hand.samples[-1].status
    assert not hand.run(3.0, until=lambda h: h.core.stale)
    hand.link.fall_behind(1.0 / idle_hz + 0.4)
    assert hand.run(1.0 / idle_hz + 0.4, until=lambda h: h.core.stale)
    assert hand.run(1.0, until=lambda h: not h.core.stale)
    assert hand.core.enabled and not hand.core.fault


def test_an_idle_rate_whose_frames_would_outlast_half_the_link_timeout_is_refused():
    values = with_defaults(DRIVER_PARAMETERS, {"idle_telemetry_rate_hz": 1, "link_timeout_s": 1.0})
    with pytest.raises(ConfigError, match=r"half of link_timeout_s \(1.0 s\).*at least 2 Hz, or 0"):
        settings_from_parameters(values)
    assert settings_from_parameters(values | {"idle_telemetry_rate_hz": 2}).idle_telemetry_rate_hz == 2
    assert settings_from_parameters(values | {"idle_telemetry_rate_hz": 0}).idle_telemetry_rate_hz == 0


def test_a_controller_that_refuses_idle_telemetry_is_used_at_its_full_rate(rig):
    hand = rig(DriverSettings(idle_telemetry_rate_hz=5000))  # above the simulated hand's 1 kHz
    hand.run(2.0)
    assert any("full rate only" in message for message in hand.log.messages("info"))
    assert len(hand.samples) == pytest.approx(2.0 * 200, rel=0.02)
    assert hand.core.enabled and not hand.core.fault


def test_topic_gates_count_frames_at_the_full_rate_and_take_every_idle_frame():
    gate = RateGate(100.0, 1e-3)
    full_rate = [gate.passes(k * 5e-3) for k in range(20)]  # handed over every fifth frame of 1 kHz
    assert full_rate == [k % 2 == 0 for k in range(20)]
    assert all(gate.passes(0.1 + k * 0.04) for k in range(10))  # idle frames, slower than the topic
    assert gate.passes(0.0)  # a new session's clock starts over
    assert not any(RateGate(0.0, 1e-3).passes(t) for t in (0.0, 1.0))


def test_a_controller_that_streams_idle_unasked_is_judged_at_its_full_rate(rig):
    """The driver asked no idle rate, yet the controller reports IDLE (a firmware of its own mind):
    its frames are published as measured, and freshness keeps the full rate's timing."""
    hand = rig(DriverSettings(idle_telemetry_rate_hz=0))
    hand.run(0.5)
    host = Host(hand.firmware)
    host.send(IdleTelemetry(IDLE_HZ, round(AFTER_S * 1e3)))  # as if the host had asked
    assert hand.run(2.0, until=lambda h: StatusFlag.IDLE in h.samples[-1].status)
    assert hand.core.enabled and not hand.core.fault and not hand.log.messages("error")
    hand.run(0.5)
    assert hand.samples[-1].joint_valid.all()
    # Frames 40 ms apart (25 Hz) are late against the full rate's 0.1 s allowance only when one
    # is missed, so the outputs read fresh; a silent controller reads stale after 0.1 s.
    assert not hand.run(1.0, until=lambda h: h.core.stale)
    hand.link.fall_behind(0.3)
    assert hand.run(0.3, until=lambda h: h.core.stale)

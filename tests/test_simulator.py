"""The emulated controller: handshake, regulation, limits, watchdog, NACKs and determinism."""

import dataclasses

import numpy as np
import pytest

from osor_protocol.frames import FrameDecoder, encode_frame
from osor_protocol.messages import (
    OVERPRESSURE_MARGIN_PA,
    ClearFaults,
    Codec,
    Heartbeat,
    Hello,
    HelloAck,
    Nack,
    NackReason,
    Setpoints,
    StatusFlag,
    Telemetry,
    TelemetryScale,
    Vent,
)
from osor_sim.firmware import build_firmware

CODEC = Codec(12, 13)
DT = 1e-3


class Host:
    """Talks to a ControllerFirmware in simulated time, as the driver would over the wire."""

    def __init__(self, firmware):
        self.firmware = firmware
        self.decoder = FrameDecoder()
        self.time_s = 0.0
        self.seq = 0
        self.received = []

    def send(self, message):
        self.seq += 1
        msg_type, payload = CODEC.encode(message)
        self.send_bytes(encode_frame(msg_type, self.seq, payload))

    def send_bytes(self, data):
        self._collect(self.firmware.receive(data, self.time_s))

    def run(self, seconds, heartbeat=True, decode=True):
        """Tick for ``seconds``, 10 periods at a time (a heartbeat every 100 ms); ``decode``: keep
        every message received, for the test to look at."""
        for _ in range(round(seconds / DT / 10)):
            times = self.time_s + DT * np.arange(1, 11)
            self.time_s = float(times[-1])
            if heartbeat and round(self.time_s / DT) % 100 == 0:
                self.send(Heartbeat())
            for frames in self.firmware.ticks(times, np.full(10, DT)):
                if decode:
                    self._collect(frames)

    def _collect(self, data):
        self.received += [CODEC.decode(f.msg_type, f.payload) for f in self.decoder.feed(data)]

    def last(self, kind):
        return [m for m in self.received if isinstance(m, kind)][-1]


def test_silent_until_hello_then_identifies_itself(firmware):
    host = Host(firmware)
    host.run(0.1)
    assert not [m for m in host.received if isinstance(m, Telemetry)]
    host.send(Hello())
    ack = host.last(HelloAck)
    assert (ack.num_channels, ack.num_imus, ack.min_pressure_pa, ack.max_pressure_pa) == (12, 13, -50000, 140000)
    host.run(0.1)
    assert len([m for m in host.received if isinstance(m, Telemetry)]) == 100


def test_regulates_every_chamber_to_its_setpoint_within_the_deadband(firmware):
    host = Host(firmware)
    host.send(Hello())
    target = np.linspace(-40e3, 130e3, 12)
    host.send(Setpoints(target))
    host.run(2.0)
    np.testing.assert_allclose(host.last(Telemetry).pressure_pa, target, atol=2.5e3)


def test_setpoints_are_clamped_to_the_firmware_limits(firmware):
    host = Host(firmware)
    host.send(Hello())
    host.send(Setpoints(np.full(12, 400e3)))
    host.run(2.0)
    pressure = host.last(Telemetry).pressure_pa
    assert pressure.max() < 140e3 + 2.5e3


def test_periods_an_emulator_starved_of_cpu_runs_unsent_still_regulate(firmware):
    """A pty server that fell 300 ms behind while every chamber fills to the maximum: those periods
    still regulate, so no chamber passes the overpressure margin, and the stream resumes after them."""
    host = Host(firmware)
    host.send(Hello())
    host.send(Setpoints(np.full(12, 140e3)))
    highest_pa = np.zeros(12)
    for _ in range(20):
        host.run(0.05)
        host.send(Heartbeat())  # read before the stall, as the server reads before it catches up
        firmware.run_unsent(host.time_s, host.time_s + 0.3)
        host.time_s += 0.3
        highest_pa = np.maximum(highest_pa, firmware.plant.measured_pressure_pa())
    host.run(0.05)
    assert highest_pa.max() < 140e3 + OVERPRESSURE_MARGIN_PA
    assert highest_pa.min() > 135e3
    assert not any(m.status & StatusFlag.OVERPRESSURE for m in host.received if isinstance(m, Telemetry))
    assert host.last(Telemetry).device_time_us == pytest.approx(host.time_s * 1e6, abs=2e3)


def test_a_clock_that_starts_over_samples_the_imus_as_one_period(firmware):
    """Ticks at times before the last sampled one (a caller whose clock started over): the IMUs
    are sampled over the tick's own period, never a negative interval (NaN counts)."""
    firmware.session_active = True
    firmware._last_host_message_s = 1e12  # no watchdog: only the sampling is looked at
    with np.errstate(invalid="raise"):
        firmware.ticks(1.0 + np.arange(4) * 1e-3, np.full(4, 1e-3))
        frames = firmware.ticks(0.5 + np.arange(4) * 1e-3, np.full(4, 1e-3))
    assert all(frames)


def test_watchdog_vents_and_latches_until_cleared(firmware):
    host = Host(firmware)
    host.send(Hello())
    host.send(Setpoints(np.full(12, 100e3)))
    host.run(1.0)
    host.run(3.0, heartbeat=False)  # host goes silent beyond the 0.5 s timeout; the palms vent slowest
    telemetry = host.last(Telemetry)
    assert StatusFlag.WATCHDOG_VENTED in telemetry.status
    assert np.abs(telemetry.pressure_pa).max() < 2.5e3
    assert firmware.watchdog_trips == 1
    host.send(Setpoints(np.full(12, 100e3)))
    assert host.last(Nack).reason is NackReason.LATCHED
    host.send(ClearFaults())
    host.send(Setpoints(np.full(12, 50e3)))
    host.run(1.0)
    assert StatusFlag.WATCHDOG_VENTED not in host.last(Telemetry).status
    assert host.last(Telemetry).pressure_pa.min() > 45e3


def test_vent_empties_only_the_masked_channels(firmware):
    host = Host(firmware)
    host.send(Hello())
    host.send(Setpoints(np.full(12, 80e3)))
    host.run(1.5)
    host.send(Vent(0b1))
    host.run(1.5)
    pressure = host.last(Telemetry).pressure_pa
    assert abs(pressure[0]) < 2.5e3
    assert pressure[1:].min() > 75e3


def test_malformed_and_sessionless_messages_are_nacked(firmware):
    host = Host(firmware)
    host.send(Setpoints(np.zeros(12)))
    assert host.last(Nack).reason is NackReason.NO_SESSION
    host.send(Hello())
    host.send_bytes(encode_frame(0x10, 99, b"\x01\x02"))
    assert host.last(Nack).reason is NackReason.BAD_LENGTH
    host.send_bytes(encode_frame(0x55, 100, b""))
    assert host.last(Nack).reason is NackReason.UNKNOWN_TYPE
    host.send_bytes(b"\x13\x37garbage\x00")
    assert firmware.decoder.stats.framing_errors + firmware.decoder.stats.crc_errors == 1


@pytest.mark.parametrize("seed", [1, 7])
def test_same_seed_same_bytes(sim_settings, seed):
    settings = dataclasses.replace(sim_settings, seed=seed)

    def run() -> bytes:
        firmware = build_firmware(settings)
        host = Host(firmware)
        host.send(Hello())
        host.send(Setpoints(np.full(12, 60e3)))
        out = bytearray()
        for tick in range(300):
            out += firmware.tick((tick + 1) * DT, DT)
        return bytes(out)

    assert run() == run()


def test_ticks_computed_together_stream_what_ticks_one_by_one_do(sim_settings):
    """The pty server computes several periods per wake-up. Valves, pressures, status and times come
    out exactly as period by period (the pressure sensors draw from their own stream); the IMU
    samples differ only by their noise draws."""

    def telemetry(ticks_per_call: int) -> list[Telemetry]:
        firmware = build_firmware(sim_settings)
        host = Host(firmware)
        host.send(Hello())
        host.send(Setpoints(np.linspace(-40e3, 130e3, 12)))  # every joint moves, some valves switch
        decoder, frames = FrameDecoder(), []
        for start in range(0, 400, ticks_per_call):
            times_s = (start + 1 + np.arange(ticks_per_call)) * DT
            for data in firmware.ticks(times_s, np.full(ticks_per_call, DT)):
                frames += [CODEC.decode(f.msg_type, f.payload) for f in decoder.feed(data)]
        return [m for m in frames if isinstance(m, Telemetry)]

    scale = TelemetryScale.for_ranges(sim_settings.imu.accel_range_g, sim_settings.imu.gyro_range_dps)
    one_by_one, together = telemetry(1), telemetry(4)
    assert len(one_by_one) == len(together) == 400
    for single, batched in zip(one_by_one, together, strict=True):
        assert single.device_time_us == batched.device_time_us and single.status == batched.status
        np.testing.assert_array_equal(single.pressure_pa, batched.pressure_pa)
        np.testing.assert_array_equal(single.fill_open, batched.fill_open)
        np.testing.assert_array_equal(single.exhaust_open, batched.exhaust_open)
        noise = np.abs(single.imu_raw.astype(int) - batched.imu_raw.astype(int))  # counts
        assert noise[:, :3].max() * scale.accel_lsb_m_s2 < 0.6  # m/s^2: 12 sigma of the accelerometer noise
        assert noise[:, 3:].max() * scale.gyro_lsb_rad_s < 0.06  # rad/s: 12 sigma of the gyro noise
    assert any(not np.array_equal(a.imu_raw, b.imu_raw) for a, b in zip(one_by_one, together, strict=True))


def test_recorded_pressure_angle_curves_show_loops_and_spread(firmware):
    """What the paper's Fig. 7-8 show: a loading/unloading loop, and digits that differ slightly."""
    host = Host(firmware)
    host.send(Hello())
    plant = firmware.plant
    path = np.concatenate([np.linspace(0, 100e3, 21), np.linspace(100e3, 0, 21)])
    samples = []
    for pressure in path:
        host.send(Setpoints(np.full(12, pressure)))
        host.run(0.4, decode=False)  # slow steps: quasi-static
        samples.append((plant.pressure_pa.copy(), plant.angle_rad.copy()))
    pressures = np.array([p for p, _ in samples])
    angles = np.array([a for _, a in samples])
    index = 8  # index_distal
    loading, unloading = angles[10, index], angles[31, index]  # both near 50 kPa
    assert abs(pressures[10, index] - pressures[31, index]) < 3e3
    assert np.rad2deg(unloading - loading) > 1.5  # the loop opens
    # ...and closes at 0 kPa, up to the +-1 kPa regulation deadband (about 0.6 deg).
    assert np.rad2deg(abs(angles[-1, index] - angles[0, index])) < 1.0
    proximal = angles[20, [0, 2, 5, 7, 9]]  # every proximal joint at the 100 kPa peak
    assert np.rad2deg(np.ptp(proximal)) > 0.2  # a print is not the nominal design


def test_timestamps_jitter_around_the_sampling_times_and_never_go_back(sim_settings):
    imu = dataclasses.replace(sim_settings.imu, timestamp_jitter_s=50e-6)
    host = Host(build_firmware(dataclasses.replace(sim_settings, imu=imu)))
    host.send(Hello())
    host.run(1.0)
    stamps_us = np.array([m.device_time_us for m in host.received if isinstance(m, Telemetry)], dtype=np.int64)
    assert np.all(np.diff(stamps_us) > 0)
    offsets_us = stamps_us - np.round(np.arange(1, stamps_us.size + 1) * DT * 1e6)
    assert 30.0 < np.std(offsets_us) < 70.0 and abs(np.mean(offsets_us)) < 10.0


def test_imus_that_fuse_on_board_send_unit_quaternions(sim_settings):
    imu = dataclasses.replace(sim_settings.imu, quaternion_imus=(0, 12))
    host = Host(build_firmware(dataclasses.replace(sim_settings, imu=imu)))
    host.send(Hello())
    assert host.last(HelloAck).quaternion_imu_mask == (1 << 0) | (1 << 12)
    host.run(0.1)
    raw = host.last(Telemetry).imu_raw
    norms = np.linalg.norm(raw[[0, 12], :4] / 32767.0, axis=1)
    np.testing.assert_allclose(norms, 1.0, atol=1e-3)
    assert (raw[[0, 12], 4:] == 0).all()


def test_the_simulator_knows_nothing_of_the_driver_or_the_estimator():
    """They meet only on the wire; shared maths lives in osor_kinematics."""
    import subprocess
    import sys

    probe = "import sys, osor_cli.sim, osor_sim.scenario; print(sorted({m.split('.')[0] for m in sys.modules}))"
    loaded = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    assert "osor_estimator" not in loaded and "osor_driver" not in loaded, loaded

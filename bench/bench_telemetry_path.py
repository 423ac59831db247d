"""Cost of each stage a telemetry frame goes through, against a reference run in the same process.

Stages: deframe (COBS + CRC), decode (struct + int16 views for one frame, one structured view for a
batch), joint-angle estimation for 12 joints from 13 IMUs (the hinge filter, one frame at a time
and in batches as the driver runs it), the JointState's CDR bytes, the simulated controller's tick,
and the driver core's whole step on the bytes of five frames as the read thread gets them (every
stage above plus IMU health, the hardware guard and the session's bookkeeping), against the sum of
the stages it is made of. References: ``struct.unpack`` of the same payload (the least any decoder must do), a
per-joint pure-Python implementation of the same estimator (its error against ours is reported
too), and rclpy building and serialising the JointState. Prints a Markdown table for
docs/BENCHMARKS.md.

    .venv/bin/python bench/bench_telemetry_path.py [--frames N]
"""

from __future__ import annotations

import argparse
import cmath
import dataclasses
import math
import platform
import struct
import time

import numpy as np
from rclpy.serialization import serialize_message

from osor_driver.core import DriverCore
from osor_estimator import EstimatorSettings, HingeFilter, JointFrames
from osor_kinematics import load_hand_kinematics
from osor_kinematics.hand import STANDARD_GRAVITY_M_S2
from osor_msgs_py.cdr import JointStateCdr
from osor_msgs_py.convert import joint_state_msg
from osor_msgs_py.layout import JOINT_CHILD_IMU, JOINT_PARENT_IMU, NUM_IMUS
from osor_protocol.frames import FrameDecoder, encode_frame
from osor_protocol.messages import Codec, Heartbeat, MsgType, Telemetry, TelemetryScale
from osor_sim.firmware import ControllerFirmware, build_firmware
from osor_sim.settings import load_sim_settings
from timing import per_call_us

DT = 1e-3


class LoopHingeFilter:
    """The same filter as osor_estimator.HingeFilter, joint by joint in plain Python (the reference).

    Clean samples only (the recorded stream has no invalid or saturated ones)."""

    def __init__(self, frames: JointFrames, settings: EstimatorSettings, initial: np.ndarray) -> None:
        self.s = settings
        self.sides = [
            (int(JOINT_PARENT_IMU[j]), frames.parent_from_sensor[j].tolist(), frames.parent_lever_m[j].tolist(),
             int(JOINT_CHILD_IMU[j]), frames.child_from_sensor[j].tolist(), frames.child_lever_m[j].tolist())
            for j in range(12)
        ]  # fmt: skip
        self.angle, self.bias = [float(a) for a in initial], [0.0] * 12
        self.p_aa = [settings.initial_angle_std_rad**2] * 12
        self.p_ab, self.p_bb = [0.0] * 12, [settings.initial_bias_std_rad_s**2] * 12
        self.rejecting, self.unmeasured = [0.0] * 12, 0
        self.baseline, self.baseline_age = None, 0.0  # the gyros at the last angle measurement, and since when
        # Each joint's parent and child accelerometer bias in its plane, their 4x4 covariance, and
        # per side the lever's squared length and its in-plane part (x - i z, conjugated).
        self.force_bias = [[0j, 0j] for _ in range(12)]
        prior = settings.accel_bias_std_m_s2**2
        self.bias_cov = [[[prior * (a == b) for b in range(4)] for a in range(4)] for _ in range(12)]
        self.levers = [
            [(sum(x * x for x in lever), complex(_dot(rot[0], lever), -_dot(rot[2], lever)).conjugate())
             for rot, lever in ((rot_p, lever_p), (rot_c, lever_c))]
            for _, rot_p, lever_p, _, rot_c, lever_c in self.sides
        ]  # fmt: skip
        # While biases are learnt, the shortest baseline over which every joint's gyro-difference
        # noise stays within ten times the two accelerometers' own: no angle is measured sooner.
        longest_sq = max(lever_p + lever_c for (lever_p, _), (lever_c, _) in self.levers)
        quiet_sq = longest_sq * settings.gyro_noise_rad_s**2 / (9.0 * settings.accel_noise_m_s2**2)
        self.quiet_after = math.sqrt(quiet_sq) if settings.accel_bias_std_m_s2 > 0 else 0.0
        # Biases are learnt only while a joint and every joint up its chain to the palm base are
        # still: each joint's mean rate between measurements, averaged over 20 ms.
        parent_joint = {int(JOINT_CHILD_IMU[i]): i for i in range(12)}
        self.chain = []
        for j in range(12):
            joints, imu = [j], int(JOINT_PARENT_IMU[j])
            while imu in parent_joint:
                joints.append(parent_joint[imu])
                imu = int(JOINT_PARENT_IMU[parent_joint[imu]])
            self.chain.append(joints)
        self.mean_rate, self.angle_measured = [0.0] * 12, list(self.angle)

    @staticmethod
    def _hinge_force(accel, w, baseline, lever, rotation, *, age):
        """The hinge point's specific force in the joint frame: (plane as complex, axis component)."""
        wd = [(w[k] - baseline[k]) / age for k in range(3)]
        along = sum(w[k] * lever[k] for k in range(3))
        spin = sum(w[k] * w[k] for k in range(3))
        cross = [
            wd[1] * lever[2] - wd[2] * lever[1],
            wd[2] * lever[0] - wd[0] * lever[2],
            wd[0] * lever[1] - wd[1] * lever[0],
        ]
        f = [accel[k] - cross[k] - w[k] * along + lever[k] * spin for k in range(3)]
        v = [sum(rotation[r][k] * f[k] for k in range(3)) for r in range(3)]
        return complex(v[0], -v[2]), v[1]

    def update(self, accel: list[list[float]], gyro: list[list[float]], dt: float) -> None:
        s = self.s
        self.unmeasured += 1
        self.baseline_age += dt
        measure = self.unmeasured >= s.gravity_every and self.baseline_age + 0.5 * dt >= self.quiet_after
        first = measure and self.baseline is None  # no angular acceleration yet: nothing is fused
        self._predict(gyro, dt)
        if not measure:
            return
        learning = s.accel_bias_std_m_s2 > 0
        still = self._still(self.baseline_age) if learning else []
        for j, (p, rot_p, lever_p, c, rot_c, lever_c) in enumerate(self.sides):
            p_aa, p_ab, p_bb = self.p_aa[j], self.p_ab[j], self.p_bb[j]
            if first:
                self.rejecting[j] = 0.0
                if learning:
                    self._walk(j, self.baseline_age)
                continue
            age = self.baseline_age
            zp, fy_p = self._hinge_force(accel[p], gyro[p], self.baseline[p], lever_p, rot_p, age=age)
            zc, fy_c = self._hinge_force(accel[c], gyro[c], self.baseline[c], lever_c, rot_c, age=age)
            # Each IMU's force noise: the accelerometer's, and the gyro's in the angular acceleration.
            turn = 2 * s.gyro_noise_rad_s**2 / (age * age)
            var_p = s.accel_noise_m_s2**2 + turn * sum(x * x for x in lever_p)
            var_c = s.accel_noise_m_s2**2 + turn * sum(x * x for x in lever_c)
            if s.accel_bias_std_m_s2 > 0:
                zp, zc = zp - self.force_bias[j][0], zc - self.force_bias[j][1]
            if learning:
                axis_sq, pair_var = (fy_c - fy_p) ** 2, var_p + var_c
                self._learn_bias(j, zp, zc, axis_sq=axis_sq, pair_var=pair_var, turn=turn, period=age, still=still[j])
            innovation = cmath.phase(zp * zc.conjugate() * cmath.exp(-1j * self.angle[j]))
            rho_p, rho_c = max(abs(zp) ** 2, 1e-12), max(abs(zc) ** 2, 1e-12)
            disagreement = (fy_c - fy_p) ** 2 + (abs(zc) - abs(zp)) ** 2
            excess = max(disagreement - 2 * (var_p + var_c), 0)
            noise_var = var_p / rho_p + var_c / rho_c + s.dynamic_noise_gain * excess / min(rho_p, rho_c)
            variance = p_aa + noise_var
            if innovation**2 > s.gate_sigma**2 * variance and p_aa < 0.25:
                self.rejecting[j] += age
                if self.rejecting[j] > s.reacquire_after_s:
                    self.p_aa[j], self.p_ab[j], self.rejecting[j] = s.initial_angle_std_rad**2, 0.0, 0.0
                continue
            self.rejecting[j] = 0.0
            gain_a, gain_b = p_aa / variance, p_ab / variance
            self.angle[j] += gain_a * innovation
            self.bias[j] += gain_b * innovation
            self.p_aa[j], self.p_ab[j], self.p_bb[j] = (1 - gain_a) * p_aa, (1 - gain_a) * p_ab, p_bb - gain_b * p_ab
        self.baseline, self.baseline_age, self.unmeasured = gyro, 0.0, 0
        self.angle_measured = list(self.angle)

    def _predict(self, gyro: list[list[float]], dt: float) -> None:
        s = self.s
        for j, (p, rot_p, _, c, rot_c, _) in enumerate(self.sides):
            rate = sum(rot_c[1][k] * gyro[c][k] for k in range(3)) - sum(rot_p[1][k] * gyro[p][k] for k in range(3))
            self.angle[j] += (rate - self.bias[j]) * dt
            p_aa = self.p_aa[j] - 2 * dt * self.p_ab[j] + dt * dt * self.p_bb[j] + 2 * s.gyro_noise_rad_s**2 * dt * dt
            self.p_ab[j] -= dt * self.p_bb[j]
            self.p_aa[j], self.p_bb[j] = p_aa, self.p_bb[j] + s.bias_drift_rad_s_per_sqrt_s**2 * dt

    def _still(self, period: float) -> list[bool]:
        """Whether each joint and every joint up its chain turned slower than ``still_rate_rad_s``,
        by their mean rates since the last measurement, averaged over 20 ms."""
        decay = math.exp(-period / 0.02)
        for j in range(12):
            rate = (self.angle[j] - self.angle_measured[j]) / period
            self.mean_rate[j] = decay * self.mean_rate[j] + (1 - decay) * rate
        return [all(abs(self.mean_rate[i]) <= self.s.still_rate_rad_s for i in self.chain[j]) for j in range(12)]

    def _learn_bias(
        self,
        j: int,
        zp: complex,
        zc: complex,
        *,
        axis_sq: float,
        pair_var: float,
        turn: float,
        period: float,
        still: bool,
    ) -> None:
        """One least-squares step on joint j's two in-plane accelerometer biases from the difference
        of its two force magnitudes, each less what noise across its direction adds to it."""
        s = self.s
        lengthened, units = [], []
        for z, (lever_sq, lever_conj) in zip((zp, zc), self.levers[j], strict=True):
            rho = max(abs(z), 1e-9)
            unit = z / rho
            across = (unit * lever_conj).imag
            lengthened.append(rho - 0.5 * (s.accel_noise_m_s2**2 + turn * (lever_sq - across * across)) / rho)
            units.append(unit)
        residual = lengthened[0] - lengthened[1]
        slope = [-units[0].real, -units[0].imag, units[1].real, units[1].imag]
        cov = self.bias_cov[j]
        cov_slope = [sum(cov[a][b] * slope[b] for b in range(4)) for a in range(4)]
        excess = max(axis_sq - 2 * pair_var, 0.0)
        variance = sum(slope[a] * cov_slope[a] for a in range(4)) + pair_var + s.dynamic_noise_gain * excess
        quiet = pair_var <= 10.0 * 2 * s.accel_noise_m_s2**2
        if still and quiet and residual**2 <= s.gate_sigma**2 * variance:
            gain = [x / variance for x in cov_slope]
            self.force_bias[j][0] += complex(-gain[0] * residual, -gain[1] * residual)
            self.force_bias[j][1] += complex(-gain[2] * residual, -gain[3] * residual)
            for a in range(4):
                for b in range(4):
                    cov[a][b] -= gain[a] * cov_slope[b]
        self._walk(j, period)

    def _walk(self, j: int, period: float) -> None:
        for a in range(4):
            self.bias_cov[j][a][a] += self.s.accel_bias_drift_m_s2_per_sqrt_s**2 * period


def _dot(a: list[float], b: list[float]) -> float:
    return sum(x * y for x, y in zip(a, b, strict=True))


def recorded_stream(firmware: ControllerFirmware, codec: Codec) -> tuple[list[Telemetry], np.ndarray]:
    """Two seconds of real simulator telemetry, chambers moving toward varied setpoints, and the
    simulated hand's true joint angles at each frame."""
    firmware.session_active = True
    firmware.setpoint_pa = np.linspace(-40e3, 130e3, 12)
    stream, truth = [], []
    for tick in range(2000):
        for frame in FrameDecoder().feed(firmware.tick((tick + 1) * DT, DT)):
            if frame.msg_type == MsgType.TELEMETRY:
                stream.append(codec.decode(frame.msg_type, frame.payload))
                truth.append(firmware.plant.angle_rad.copy())
    return stream, np.array(truth)


BATCH = 5  # frames per batch at the default JointState rate (200 Hz from 1 kHz telemetry)


def codec_rows(codec: Codec, stream: list[Telemetry], n: int) -> list[tuple[str, float, str, str]]:
    payloads = [codec.encode(t)[1] for t in stream[-BATCH:]]
    wire = encode_frame(MsgType.TELEMETRY, 1, payloads[-1])
    layout = struct.Struct("<IHH12hI78h")
    decoder = FrameDecoder()
    deframe = per_call_us(lambda: decoder.feed(wire), n)
    single = per_call_us(lambda: codec.decode(MsgType.TELEMETRY, payloads[-1]), n)
    batched = per_call_us(lambda: codec.decode_telemetry_batch(payloads), n) / BATCH
    unpack = per_call_us(lambda: layout.unpack(payloads[-1]), n)
    return [
        ("deframe: COBS + CRC-16", deframe, "—", "—"),
        ("decode to SI arrays, one frame", single, f"{single / unpack:.1f}× `struct.unpack` ({unpack:.1f} µs)", "—"),
        (f"decode to SI arrays, batches of {BATCH}", batched, f"{batched / single:.2f}× one frame", "—"),
    ]


def estimator_rows(
    stream: list[Telemetry], truth: np.ndarray, scale: TelemetryScale, n: int
) -> tuple[list[tuple], HingeFilter]:
    """The filter one frame at a time against the per-joint reference, then in batches (also as
    published: the prediction before each batch's measurement); all against the simulated hand's
    true angles over the second second (after convergence)."""
    kinematics = load_hand_kinematics()
    accel = np.array([scale.accel_m_s2(t.imu_raw) for t in stream])
    gyro = np.array([scale.gyro_rad_s(t.imu_raw) for t in stream])
    valid = np.ones(NUM_IMUS, bool)
    frames, settings, initial = JointFrames.from_kinematics(kinematics), EstimatorSettings(), np.full(12, 0.8)
    vectorised, looped = HingeFilter(frames, settings, initial), LoopHingeFilter(frames, settings, initial)
    batched = HingeFilter(frames, settings, initial)
    learning = dataclasses.replace(settings, accel_bias_std_m_s2=0.05)
    learner, looped_learner = HingeFilter(frames, learning, initial), LoopHingeFilter(frames, learning, initial)
    worst = worst_learning = 0.0
    single_error, batch_error, published_error = [], [], []
    valid_batch, dt_batch = np.ones((BATCH, NUM_IMUS), bool), np.full(BATCH, DT)
    for k, (a, g) in enumerate(zip(accel, gyro, strict=True)):
        vectorised.update(a, g, valid, DT)
        looped.update(a.tolist(), g.tolist(), DT)
        worst = max(worst, float(np.max(np.abs(vectorised.angle_rad - np.array(looped.angle)))))
        learner.update(a, g, valid, DT)
        looped_learner.update(a.tolist(), g.tolist(), DT)
        difference = np.abs(learner.angle_rad - np.array(looped_learner.angle))
        worst_learning = max(worst_learning, float(np.max(difference)))
        if (k + 1) % BATCH == 0:
            # As the driver runs it: the prediction is published, then the measurement is fused.
            batched.predict_batch(accel[k + 1 - BATCH : k + 1], gyro[k + 1 - BATCH : k + 1], valid_batch, dt_batch)
            published = batched.angle_rad
            batched.measure_pending()
            if k >= len(stream) // 2:
                single_error.append(vectorised.angle_rad - truth[k])
                batch_error.append(batched.angle_rad - truth[k])
                published_error.append(published - truth[k])
    rms_deg = [float(np.rad2deg(np.sqrt(np.mean(np.square(e))))) for e in (single_error, batch_error, published_error)]
    a0, g0, a0_list, g0_list = accel[-1], gyro[-1], accel[-1].tolist(), gyro[-1].tolist()
    estimate = per_call_us(lambda: vectorised.update(a0, g0, valid, DT), n)
    loop = per_call_us(lambda: looped.update(a0_list, g0_list, DT), n)
    a5, g5 = accel[-BATCH:], gyro[-BATCH:]
    batch = per_call_us(lambda: batched.update_batch(a5, g5, valid_batch, dt_batch), n) / BATCH
    learnt_mg = np.abs(learner.accel_bias_in_plane_m_s2).max() / (1e-3 * STANDARD_GRAVITY_M_S2)
    learn = per_call_us(lambda: learner.update(a0, g0, valid, DT), n)
    learn_loop = per_call_us(lambda: looped_learner.update(a0_list, g0_list, DT), n)
    rows = [
        (
            "estimator, 12 joints / 13 IMUs, one frame",
            estimate,
            f"{estimate / loop:.2f}× per-joint Python ({loop:.1f} µs)",
            f"{worst:.1e} rad",
        ),
        (
            f"estimator, batches of {BATCH} (one angle measurement each)",
            batch,
            f"{batch / estimate:.2f}× one frame",
            f"{rms_deg[1]:.2f}° RMS from the true angles (as published, before the batch's measurement: "
            f"{rms_deg[2]:.2f}°; one frame at a time: {rms_deg[0]:.2f}°)",
        ),
        (
            "estimator learning accelerometer biases, one frame",
            learn,
            f"{learn / learn_loop:.2f}× per-joint Python ({learn_loop:.1f} µs)",
            f"{worst_learning:.1e} rad (biases up to {learnt_mg:.1f} mg learnt)",
        ),
    ]
    return rows, vectorised


def message_row(angles: np.ndarray, rates: np.ndarray, n: int) -> tuple[str, float, str, str]:
    """The JointState's bytes from the template, against rclpy building and serialising the message."""
    encoder = JointStateCdr()
    template = per_call_us(lambda: encoder.encode(123, angles, rates), n)
    rclpy_way = per_call_us(lambda: serialize_message(joint_state_msg(123, angles, rates)), n)
    return (
        "JointState CDR bytes (template)",
        template,
        f"{template / rclpy_way:.2f}× message + `serialize_message` ({rclpy_way:.1f} µs)",
        "—",
    )


def core_row(firmware: ControllerFirmware, codec: Codec, n: int, stages_us: float) -> tuple[str, float, str, str]:
    """DriverCore.step on the wire bytes of 5 frames at a time, per frame, after a handshake."""
    kinematics = load_hand_kinematics()
    core = DriverCore(JointFrames.from_kinematics(kinematics), kinematics)
    core.set_output_every(BATCH)
    core.port_opened(0.0)
    msg_type, payload = codec.encode(firmware.hello_ack)
    core.step(encode_frame(msg_type, 1, payload), 0.0)
    calls = max(1, n // BATCH)
    # Fresh frames for every call of every timing batch (5 of them), a heartbeat now and then so the
    # controller's watchdog stays quiet: the stream the core sees in a session.
    heartbeat, frames = codec.encode(Heartbeat()), []
    for tick in range(5 * calls * BATCH):
        if tick % 100 == 0:
            firmware.receive(encode_frame(heartbeat[0], tick // 100 + 2, heartbeat[1]), firmware.time_s)
        frames.append(firmware.tick(firmware.time_s + DT, DT))
    batches = iter([b"".join(frames[k : k + BATCH]) for k in range(0, len(frames), BATCH)])
    now_s = [0.0]

    def step() -> None:
        now_s[0] += BATCH * DT
        core.step(next(batches), now_s[0])
        core.finish()

    per_frame = per_call_us(step, calls) / BATCH
    return (
        f"driver core: step() on {BATCH} frames' bytes, per frame",
        per_frame,
        f"{per_frame / stages_us:.2f}× the sum of its stages above ({stages_us:.1f} µs)",
        "—",
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=3000, help="frames per timing batch")
    n = parser.parse_args().frames

    firmware = build_firmware(load_sim_settings())
    codec = Codec(12, 13)
    stream, truth = recorded_stream(firmware, codec)
    rows = codec_rows(codec, stream, n)
    estimate_rows, estimator = estimator_rows(stream, truth, TelemetryScale.from_hello(firmware.hello_ack), n)
    message = message_row(estimator.angle_rad, estimator.velocity_rad_s, n)
    rows += [*estimate_rows, message]
    tick_us = per_call_us(lambda: firmware.tick(1.0, DT), n)
    rows.append(("simulated controller tick (1 kHz)", tick_us, f"{1e3 / tick_us:.1f}× real time", "—"))
    one_by_one = rows[0][1] + rows[1][1] + estimate_rows[0][1] + message[1]
    batched = rows[0][1] + rows[2][1] + estimate_rows[1][1] + message[1] / BATCH
    rows.append(core_row(firmware, codec, n, rows[0][1] + rows[2][1] + estimate_rows[1][1]))

    print(
        f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, Python {platform.python_version()}, "
        f"numpy {np.__version__}; fastest of 5 batches of {n}.\n"
    )
    print("| stage | µs per frame | against the reference | difference |")
    print("|---|---:|---|---:|")
    for name, cost, reference, error in rows:
        print(f"| {name} | {cost:.1f} | {reference} | {error} |")
    print(
        f"\nDriver work per frame (deframe + decode + estimate + JointState), before ROS publishing: "
        f"{one_by_one:.1f} µs one frame at a time (JointState at 1 kHz), {batched:.1f} µs in batches of {BATCH} "
        f"(JointState at the default 200 Hz): {one_by_one / 10:.1f} and {batched / 10:.1f} % of a core at 1 kHz; "
        f"the whole core step, {rows[-1][1] / 10:.1f} %."
    )


if __name__ == "__main__":
    main()

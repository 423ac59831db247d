"""Cost of each stage a telemetry frame goes through, against a reference run in the same process.

Stages: deframe (COBS + CRC), decode (numpy structured view -> SI arrays), joint-angle estimation
for 12 joints from 13 IMUs, JointState construction, and the simulated controller's tick.
References: ``struct.unpack`` of the same payload (the least any decoder must do), a per-joint
pure-Python implementation of the same estimator (its error against ours is reported too), and a
JointState filled from Python lists. Prints a Markdown table for docs/BENCHMARKS.md.

    .venv/bin/python bench/bench_telemetry_path.py [--frames N]
"""

from __future__ import annotations

import argparse
import math
import platform
import struct
import time

import numpy as np
from sensor_msgs.msg import JointState

from osor_driver.estimator import JointAngleEstimator
from osor_kinematics import load_hand_kinematics
from osor_msgs_py.convert import joint_state_msg, stamp_from_ns
from osor_msgs_py.layout import JOINT_CHILD_IMU, JOINT_NAMES, JOINT_PARENT_IMU, NUM_IMUS
from osor_protocol.frames import FrameDecoder, encode_frame
from osor_protocol.messages import Codec, MsgType, Telemetry, TelemetryScale
from osor_sim.firmware import ControllerFirmware, build_firmware
from osor_sim.settings import load_sim_settings
from timing import per_call_us

DT = 1e-3


class LoopEstimator:
    """The same filter as JointAngleEstimator, written joint by joint in plain Python (the reference)."""

    def __init__(self, attach: np.ndarray, gain: float = 2.0, rejection: float = 2.0, visibility: float = 0.25):
        self.attach_t = [a.T.tolist() for a in attach]
        self.gain, self.rejection, self.visibility = gain, rejection, visibility
        self.angle = [0.0] * 12
        self.initialised = [False] * 12

    def update(self, accel: list[list[float]], gyro: list[list[float]], dt: float) -> None:
        g = 9.80665
        norms = [math.sqrt(a[0] ** 2 + a[1] ** 2 + a[2] ** 2) for a in accel]
        for j in range(12):
            p, c = JOINT_PARENT_IMU[j], JOINT_CHILD_IMU[j]
            at = self.attach_t[j]
            up = [sum(at[r][k] * accel[p][k] for k in range(3)) for r in range(3)]
            cu = accel[c]
            rate = gyro[c][1] - sum(at[1][k] * gyro[p][k] for k in range(3))
            measured = math.atan2(-up[2], up[0]) - math.atan2(-cu[2], cu[0])
            seen = min(math.hypot(up[0], up[2]), math.hypot(cu[0], cu[2]))
            usable = abs(norms[p] - g) < self.rejection and abs(norms[c] - g) < self.rejection
            usable = usable and seen > self.visibility * g
            if usable and not self.initialised[j]:
                self.angle[j] = math.pi - (math.pi - measured) % (2 * math.pi)
                self.initialised[j] = True
                continue
            self.angle[j] += rate * dt
            if usable:
                innovation = math.pi - (math.pi - (measured - self.angle[j])) % (2 * math.pi)
                self.angle[j] += min(1.0, self.gain * dt) * innovation


def recorded_stream(firmware: ControllerFirmware, codec: Codec) -> list[Telemetry]:
    """Two seconds of real simulator telemetry, chambers moving toward varied setpoints."""
    firmware.session_active = True
    firmware.setpoint_pa = np.linspace(-40e3, 130e3, 12)
    stream = []
    for tick in range(2000):
        for frame in FrameDecoder().feed(firmware.tick((tick + 1) * DT, DT)):
            if frame.msg_type == MsgType.TELEMETRY:
                stream.append(codec.decode(frame.msg_type, frame.payload))
    return stream


def codec_rows(codec: Codec, sample: Telemetry, n: int) -> list[tuple[str, float, str, str]]:
    payload = codec.encode(sample)[1]
    wire = encode_frame(MsgType.TELEMETRY, 1, payload)
    layout = struct.Struct("<IHH12hI78h")
    decoder = FrameDecoder()
    deframe = per_call_us(lambda: decoder.feed(wire), n)
    decode = per_call_us(lambda: codec.decode(MsgType.TELEMETRY, payload), n)
    unpack = per_call_us(lambda: layout.unpack(payload), n)
    return [
        ("deframe: COBS + CRC-16", deframe, "—", "—"),
        ("decode to SI arrays", decode, f"{decode / unpack:.1f}× `struct.unpack` ({unpack:.1f} µs)", "—"),
    ]


def estimator_row(stream: list[Telemetry], scale: TelemetryScale, n: int) -> tuple[tuple, JointAngleEstimator]:
    kinematics = load_hand_kinematics()
    accel = [scale.accel_m_s2(t.imu_raw) for t in stream]
    gyro = [scale.gyro_rad_s(t.imu_raw) for t in stream]
    valid = np.ones(NUM_IMUS, bool)
    vectorised, looped = JointAngleEstimator(kinematics), LoopEstimator(kinematics.attach)
    worst = 0.0
    for a, g in zip(accel, gyro, strict=True):
        vectorised.update(a, g, valid, DT)
        looped.update(a.tolist(), g.tolist(), DT)
        worst = max(worst, float(np.max(np.abs(vectorised.angle_rad - np.array(looped.angle)))))
    a0, g0, a0_list, g0_list = accel[-1], gyro[-1], accel[-1].tolist(), gyro[-1].tolist()
    estimate = per_call_us(lambda: vectorised.update(a0, g0, valid, DT), n)
    loop = per_call_us(lambda: looped.update(a0_list, g0_list, DT), n)
    row = (
        "estimator, 12 joints / 13 IMUs",
        estimate,
        f"{estimate / loop:.2f}× per-joint Python ({loop:.1f} µs)",
        f"{worst:.1e} rad",
    )
    return row, vectorised


def message_row(angles: np.ndarray, rates: np.ndarray, n: int) -> tuple[str, float, str, str]:
    def from_lists() -> JointState:
        msg = JointState()
        msg.header.stamp = stamp_from_ns(123)
        msg.header.frame_id = "palm_base"
        msg.name = list(JOINT_NAMES)
        msg.position = angles.tolist()
        msg.velocity = rates.tolist()
        return msg

    build = per_call_us(lambda: joint_state_msg(123, angles, rates), n)
    lists = per_call_us(from_lists, n)
    return ("JointState message", build, f"{build / lists:.2f}× filled from lists ({lists:.1f} µs)", "—")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--frames", type=int, default=3000, help="frames per timing batch")
    n = parser.parse_args().frames

    firmware = build_firmware(load_sim_settings())
    codec = Codec(12, 13)
    stream = recorded_stream(firmware, codec)
    rows = codec_rows(codec, stream[-1], n)
    row, estimator = estimator_row(stream, TelemetryScale.from_hello(firmware.hello_ack), n)
    rows += [row, message_row(estimator.angle_rad, estimator.velocity_rad_s, n)]
    tick_us = per_call_us(lambda: firmware.tick(1.0, DT), n)
    rows.append(("simulated controller tick (1 kHz)", tick_us, f"{1e3 / tick_us:.1f}× real time", "—"))
    driver_us = sum(cost for _, cost, _, _ in rows[:4])

    print(
        f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, Python {platform.python_version()}, "
        f"numpy {np.__version__}; fastest of 5 batches of {n}.\n"
    )
    print("| stage | µs per frame | against the reference | max difference |")
    print("|---|---:|---|---:|")
    for name, cost, reference, error in rows:
        print(f"| {name} | {cost:.1f} | {reference} | {error} |")
    print(
        f"\nDriver work per frame (deframe + decode + estimate + JointState): {driver_us:.1f} µs, "
        f"{driver_us / 10:.1f} % of a core at 1 kHz before ROS publishing."
    )


if __name__ == "__main__":
    main()

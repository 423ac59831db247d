"""What the fuzzers exercise: the driver's input boundaries, fed arbitrary bytes.

Each target must never raise anything but the documented error type, and never hang; both fuzzers
(hypothesis in tests/test_fuzz.py, atheris in fuzz/fuzz_driver_inputs.py) call these functions.
"""

from __future__ import annotations

import struct

import numpy as np

from osor_driver.commands import CommandError, PressureLimits, validate_command
from osor_msgs_py.layout import NUM_CHAMBERS, NUM_IMUS
from osor_protocol.errors import MessageError
from osor_protocol.frames import FrameDecoder
from osor_protocol.messages import Codec, MsgType, TelemetryPayload

CODEC = Codec(NUM_CHAMBERS, NUM_IMUS)
LIMITS = PressureLimits.uniform()


def decode_stream(data: bytes) -> int:
    """Split ``data`` into frames at arbitrary points and decode every message; returns frames decoded.

    The first byte chooses the chunk size, so the fuzzer also explores partial reads.
    """
    decoder = FrameDecoder()
    chunk = 1 + (data[0] if data else 0)
    decoded = 0
    telemetry: list[bytes] = []
    for start in range(0, len(data), chunk):
        for frame in decoder.feed(data[start : start + chunk]):
            try:
                message = CODEC.decode_lazily(frame.msg_type, frame.payload)  # the driver's way
            except MessageError:
                continue
            if isinstance(message, TelemetryPayload):
                telemetry.append(message.payload)
            decoded += 1
    if telemetry:  # as the driver decodes them: in one batch, which must agree with one by one
        batch = CODEC.decode_telemetry_batch(telemetry)
        singles = [CODEC.decode(MsgType.TELEMETRY, payload) for payload in telemetry]
        assert batch.device_time_us.tolist() == [t.device_time_us for t in singles]
        assert np.array_equal(batch.imu_raw, np.stack([t.imu_raw for t in singles]))
    stats = decoder.stats
    assert stats.frames_ok >= decoded and stats.bytes_received == len(data)
    return decoded


def validate_command_bytes(data: bytes) -> bool:
    """Interpret ``data`` as float64 values (any length, NaN and inf included) and validate them."""
    usable = len(data) // 8 * 8
    values = np.array(struct.unpack(f"<{usable // 8}d", data[:usable]))
    try:
        command = validate_command(values, LIMITS)
    except CommandError:
        return False
    assert command.pressure_pa.shape == (NUM_CHAMBERS,) and np.all(np.isfinite(command.pressure_pa))
    assert np.all(command.pressure_pa >= LIMITS.min_pa) and np.all(command.pressure_pa <= LIMITS.max_pa)
    return True

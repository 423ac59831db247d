"""Protocol v1: COBS, frames, messages. Round trips, corruption and resynchronisation."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from osor_protocol import cobs
from osor_protocol.errors import CrcError, FramingError, MessageError
from osor_protocol.frames import MAX_FRAME_BYTES, FrameDecoder, decode_frame, encode_frame
from osor_protocol.messages import (
    ClearFaults,
    Codec,
    Heartbeat,
    Hello,
    HelloAck,
    MsgType,
    Nack,
    NackReason,
    Setpoints,
    Status,
    StatusFlag,
    Telemetry,
    TelemetryPayload,
    TelemetryScale,
    ValveMode,
    ValveOverride,
    Vent,
)

CODEC = Codec(12, 13)


def _reference_cobs_decode(encoded: bytes) -> bytes | None:
    """COBS decoding straight from the paper's definition, block by block (None: not valid COBS)."""
    out, index = bytearray(), 0
    while index < len(encoded):
        code = encoded[index]
        block = encoded[index + 1 : index + code]
        if code == 0 or index + code > len(encoded) or 0 in block:
            return None
        out += block
        index += code
        if code != 255 and index < len(encoded):
            out.append(0)
    return bytes(out)


@given(st.one_of(st.binary(max_size=600), st.binary(min_size=1, max_size=600).map(cobs.encode)))
def test_cobs_decode_agrees_with_the_definition_on_any_input(encoded):
    expected = _reference_cobs_decode(encoded)
    if expected is None:
        with pytest.raises(FramingError):
            cobs.decode(encoded)
    else:
        assert cobs.decode(encoded) == expected


@given(st.binary(max_size=2000))
def test_cobs_round_trip_and_no_zero_bytes(data):
    encoded = cobs.encode(data)
    assert 0 not in encoded
    assert cobs.decode(encoded) == data
    assert len(encoded) <= len(data) + len(data) // 254 + 1


#: Frames as the IMUs make them: zero-free stretches between runs of zeros (absent IMUs' samples).
ZERO_RUN_FRAMES = st.lists(
    st.tuples(st.binary(max_size=300).map(lambda b: b.replace(b"\x00", b"\x07")), st.integers(0, 40)), max_size=12
).map(lambda parts: b"".join(block + bytes(zeros) for block, zeros in parts))


def _block_by_block_cobs(data: bytes) -> bytes:
    """COBS as the definition builds it: per zero-free block, full 254-byte chunks (code 0xFF),
    then the rest behind its length + 1."""
    out = b""
    for block in data.split(b"\x00"):
        rest = block
        while len(rest) >= 254:
            out, rest = out + b"\xff" + rest[:254], rest[254:]
        out += bytes([len(rest) + 1]) + rest
    return out


@given(ZERO_RUN_FRAMES)
def test_cobs_of_zero_runs_is_the_block_by_block_encoding(data):
    """The run-by-run encoder and the run-skipping decoder give what the definition gives."""
    expected = _block_by_block_cobs(data)
    assert _reference_cobs_decode(expected) == data
    assert cobs.encode(data) == expected
    assert cobs.decode(expected) == data


@given(st.binary(max_size=300), st.integers(0, 0xFF), st.integers(0, 0xFFFF))
def test_frame_round_trip(payload, msg_type, seq):
    frame = decode_frame(encode_frame(msg_type, seq, payload)[:-1])
    assert (frame.msg_type, frame.seq, frame.payload) == (msg_type, seq, payload)


def _telemetry(rng: np.random.Generator) -> Telemetry:
    return Telemetry(
        device_time_us=int(rng.integers(0, 2**32)),
        status=StatusFlag.SESSION_ACTIVE | StatusFlag.VENTING,
        imu_valid=rng.random(13) > 0.2,
        pressure_pa=np.round(rng.uniform(-50e3, 140e3, 12), -1),
        fill_open=rng.random(12) > 0.5,
        exhaust_open=rng.random(12) > 0.5,
        imu_raw=rng.integers(-32768, 32767, (13, 6)).astype(np.int16),
    )


def test_every_message_type_round_trips(rng):
    hello_ack = HelloAck(1, 7, 12, 13, 0, 1000, 16, 2000, -50000, 140000, 500)
    messages = [
        Hello(1),
        Vent(0x0FFF),
        ValveOverride(tuple(ValveMode(i % 4) for i in range(12))),
        Heartbeat(),
        ClearFaults(),
        hello_ack,
        Status(1, 2, 3, 4, 5, 6, 7),
        Nack(9, 0x10, NackReason.LATCHED),
    ]
    for message in messages:
        assert CODEC.decode(*CODEC.encode(message)) == message
    setpoints = CODEC.decode(*CODEC.encode(Setpoints(np.linspace(-50e3, 140e3, 12))))
    np.testing.assert_array_equal(setpoints.pressure_pa, np.rint(np.linspace(-50e3, 140e3, 12)))
    telemetry = _telemetry(rng)
    decoded = CODEC.decode(*CODEC.encode(telemetry))
    assert decoded.device_time_us == telemetry.device_time_us
    assert decoded.status == telemetry.status
    for field in ("imu_valid", "pressure_pa", "fill_open", "exhaust_open", "imu_raw"):
        np.testing.assert_array_equal(getattr(decoded, field), getattr(telemetry, field))


@pytest.mark.parametrize("count", [1, 2, 5, 17])
def test_a_batch_of_telemetry_decodes_as_each_frame_alone(rng, count):
    """decode_lazily + decode_telemetry_batch (the driver's way) against decode, field by field."""
    samples = [_telemetry(rng) for _ in range(count)]
    payloads = []
    for sample in samples:
        lazy = CODEC.decode_lazily(*CODEC.encode(sample))
        assert isinstance(lazy, TelemetryPayload)
        payloads.append(lazy.payload)
    batch = CODEC.decode_telemetry_batch(payloads)
    assert len(batch) == count
    singles = [CODEC.decode(MsgType.TELEMETRY, payload) for payload in payloads]
    assert batch.device_time_us.tolist() == [t.device_time_us for t in singles]
    assert batch.status.tolist() == [int(t.status) for t in singles]
    assert batch.status_any() == StatusFlag.SESSION_ACTIVE | StatusFlag.VENTING
    for field in ("imu_valid", "pressure_pa", "fill_open", "exhaust_open", "imu_raw"):
        np.testing.assert_array_equal(getattr(batch, field), np.stack([getattr(t, field) for t in singles]))


def test_a_telemetry_payload_of_the_wrong_length_is_refused_before_batching(rng):
    _, payload = CODEC.encode(_telemetry(rng))
    with pytest.raises(MessageError, match=f"TELEMETRY payload is {len(payload) - 1} bytes, expected {len(payload)}"):
        CODEC.decode_lazily(MsgType.TELEMETRY, payload[:-1])
    assert CODEC.decode_lazily(MsgType.HEARTBEAT, b"") == Heartbeat()


def test_telemetry_frame_is_about_200_bytes(rng):
    msg_type, payload = CODEC.encode(_telemetry(rng))
    assert msg_type is MsgType.TELEMETRY
    assert 190 <= len(encode_frame(msg_type, 1, payload)) <= 205


def test_imu_scale_quantises_and_saturates():
    ack = HelloAck(1, 1, 12, 13, 0, 1000, 16, 2000, -50000, 140000, 500)
    scale = TelemetryScale.from_hello(ack)
    accel = np.tile([0.0, 0.0, 9.80665], (13, 1))
    gyro = np.tile([0.1, -0.2, 1e3], (13, 1))  # 1000 rad/s saturates the 2000 deg/s range
    raw = scale.raw_from_si(accel, gyro)
    np.testing.assert_allclose(scale.accel_m_s2(raw), accel, atol=scale.accel_lsb_m_s2)
    assert scale.gyro_rad_s(raw)[0, 2] == pytest.approx(32767 * scale.gyro_lsb_rad_s)


def test_bad_payloads_are_rejected_with_the_reason():
    with pytest.raises(MessageError, match="unknown message type 0x7e"):
        CODEC.decode(0x7E, b"")
    with pytest.raises(MessageError, match="SETPOINTS payload is 3 bytes, expected 48"):
        CODEC.decode(MsgType.SETPOINTS, b"abc")
    with pytest.raises(MessageError, match="finite"):
        CODEC.encode(Setpoints(np.full(12, np.nan)))
    with pytest.raises(MessageError):
        CODEC.decode(MsgType.VALVE_OVERRIDE, bytes([9] * 12))


@settings(max_examples=200)
@given(st.integers(0, 199 * 8 - 1))
def test_a_flipped_bit_is_rejected_and_the_stream_resynchronises(bit):
    first = encode_frame(MsgType.TELEMETRY, 1, _payload())
    second = encode_frame(MsgType.HEARTBEAT, 2, b"")
    corrupted = bytearray(first)
    corrupted[bit // 8 % (len(first) - 1)] ^= 1 << (bit % 8)
    decoder = FrameDecoder()
    frames = decoder.feed(bytes(corrupted) + second)
    # The corrupted frame never comes out; the next intact frame always does.
    assert [f.seq for f in frames] == [2]
    stats = decoder.stats
    assert stats.crc_errors + stats.framing_errors >= 1


def _payload() -> bytes:
    return CODEC.encode(_telemetry(np.random.default_rng(5)))[1]


def test_garbage_truncation_and_oversize_are_counted_and_skipped():
    good = encode_frame(MsgType.HEARTBEAT, 7, b"")
    decoder = FrameDecoder()
    stream = b"\x00\x00garbage\x00" + good[:3] + b"\x00" + b"\x55" * (3 * MAX_FRAME_BYTES) + b"\x00" + good
    assert [f.seq for f in decoder.feed(stream)] == [7]
    assert decoder.stats.oversize_dropped == 1
    assert decoder.stats.crc_errors + decoder.stats.framing_errors == 2


@given(st.lists(st.integers(1, 50), min_size=1, max_size=20))
def test_frames_split_across_reads_arrive_whole(cuts):
    stream = b"".join(encode_frame(MsgType.HEARTBEAT, seq, b"") for seq in range(10))
    decoder = FrameDecoder()
    received, position = [], 0
    for cut in cuts * 10:
        received += decoder.feed(stream[position : position + cut])
        position += cut
    received += decoder.feed(stream[position:])
    assert [f.seq for f in received] == list(range(10))


def test_frame_level_errors_have_types():
    raw = bytearray(cobs.decode(encode_frame(MsgType.HEARTBEAT, 1, b"abc")[:-1]))
    raw[3] ^= 0x01  # a payload byte
    with pytest.raises(CrcError, match="does not match"):
        decode_frame(cobs.encode(bytes(raw)))
    with pytest.raises(FramingError):
        decode_frame(cobs.encode(b"ab"))


def test_crc_is_ccitt_false():
    from osor_protocol.frames import crc16

    assert crc16(b"123456789") == 0x29B1  # the standard check value, as docs/protocol.md states

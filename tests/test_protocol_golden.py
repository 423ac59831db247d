"""The golden frames of docs/protocol.md, checked three ways: built from their fields by an
independent packer written from the document (struct layouts, COBS, a bitwise CRC-16), decoded
by the codec to those fields, and encoded by the codec back to those bytes."""

from __future__ import annotations

import json
import re
import struct
from pathlib import Path

import numpy as np
import pytest

from osor_protocol.frames import FrameDecoder, encode_frame
from osor_protocol.messages import Codec, Telemetry

PROTOCOL_DOC = Path(__file__).resolve().parents[1] / "docs" / "protocol.md"
CODEC = Codec(12, 13)

#: Type byte and payload layout of every message, as docs/protocol.md's tables give them.
LAYOUT = {
    "HELLO": (0x01, "<B", ["protocol_version"]),
    "SETPOINTS": (0x10, "<12i", ["pressure_pa"]),
    "VENT": (0x11, "<H", ["channel_mask"]),
    "VALVE_OVERRIDE": (0x12, "<12B", ["modes"]),
    "HEARTBEAT": (0x13, "<", []),
    "CLEAR_FAULTS": (0x14, "<", []),
    "IDLE_TELEMETRY": (0x15, "<HH", ["rate_hz", "after_ms"]),
    "HELLO_ACK": (
        0x81,
        "<BHBBHHBHiiH",
        [
            "protocol_version",
            "firmware_version",
            "num_channels",
            "num_imus",
            "quaternion_imu_mask",
            "telemetry_rate_hz",
            "accel_range_g",
            "gyro_range_dps",
            "min_pressure_pa",
            "max_pressure_pa",
            "watchdog_timeout_ms",
        ],
    ),
    "STATUS": (
        0x91,
        "<7I",
        [
            "fault_flags",
            "watchdog_trips",
            "rx_frames_ok",
            "rx_crc_errors",
            "rx_framing_errors",
            "tx_frames_dropped",
            "uptime_ms",
        ],
    ),
    "NACK": (0x92, "<HBB", ["rejected_seq", "rejected_type", "reason"]),
}


def _crc16_ccitt_false(data: bytes) -> int:
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def _cobs(data: bytes) -> bytes:
    out, block = bytearray(), bytearray()
    for byte in data:
        if byte == 0:
            out += bytes([len(block) + 1]) + block
            block.clear()
        else:
            block.append(byte)
            if len(block) == 254:
                out += b"\xff" + block
                block.clear()
    return bytes(out + bytes([len(block) + 1]) + block)


def _payload(name: str, fields: dict) -> tuple[int, bytes]:
    if name == "TELEMETRY":
        pressure_10pa = [p // 10 for p in fields["pressure_pa"]]
        imu = [count for row in fields["imu_raw"] for count in row]
        payload = struct.pack("<IHH", fields["device_time_us"], fields["status"], fields["imu_valid_mask"])
        payload += struct.pack("<12h", *pressure_10pa) + struct.pack("<I", fields["valve_bits"])
        return 0x90, payload + struct.pack("<78h", *imu)
    msg_type, layout, names = LAYOUT[name]
    values = [v for key in names for v in (fields[key] if isinstance(fields[key], list) else [fields[key]])]
    return msg_type, struct.pack(layout, *values)


def _golden() -> list[tuple[str, int, dict, bytes]]:
    block = re.search(r"```golden\n(.*?)```", PROTOCOL_DOC.read_text(), re.DOTALL).group(1)
    examples = []
    for entry in block.strip().split("\n\n"):
        head, *hex_lines = entry.splitlines()
        name, seq, fields = head.split(" ", 2)
        examples.append((name, int(seq.removeprefix("seq=")), json.loads(fields), bytes.fromhex(" ".join(hex_lines))))
    return examples


GOLDEN = _golden()


def test_every_message_type_has_a_golden_frame():
    assert {name for name, *_ in GOLDEN} == {*LAYOUT, "TELEMETRY"}


@pytest.mark.parametrize(("name", "seq", "fields", "wire"), GOLDEN, ids=[g[0] for g in GOLDEN])
def test_the_golden_frame_is_what_the_document_says_and_the_codec_agrees(name, seq, fields, wire):
    msg_type, payload = _payload(name, fields)
    body = struct.pack("<BH", msg_type, seq) + payload
    assert _cobs(body + struct.pack("<H", _crc16_ccitt_false(body))) + b"\x00" == wire

    (frame,) = FrameDecoder().feed(wire)
    assert (frame.msg_type, frame.seq, frame.payload) == (msg_type, seq, payload)
    message = CODEC.decode(frame.msg_type, frame.payload)
    assert type(message).__name__.upper().replace("_", "") == name.replace("_", "")
    if isinstance(message, Telemetry):
        assert message.device_time_us == fields["device_time_us"] and int(message.status) == fields["status"]
        assert message.imu_valid.tolist() == [bool(fields["imu_valid_mask"] >> i & 1) for i in range(13)]
        assert message.pressure_pa.tolist() == fields["pressure_pa"]
        assert message.imu_raw.tolist() == fields["imu_raw"]
        valves = [bool(fields["valve_bits"] >> bit & 1) for bit in range(24)]
        assert message.fill_open.tolist() == valves[0::2] and message.exhaust_open.tolist() == valves[1::2]
    else:
        for key, value in fields.items():
            decoded = getattr(message, key)
            decoded = [int(v) for v in decoded] if isinstance(decoded, (tuple, np.ndarray)) else int(decoded)
            assert decoded == value, key
    assert encode_frame(*CODEC.encode(message)[:1], seq, CODEC.encode(message)[1]) == wire

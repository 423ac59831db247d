"""Writes the seed corpus: valid frames of every message type, and typical commands.

.venv/bin/python fuzz/make_corpus.py
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from osor_protocol.frames import encode_frame
from osor_protocol.messages import (
    ClearFaults,
    Codec,
    Heartbeat,
    Hello,
    HelloAck,
    Nack,
    NackReason,
    Setpoints,
    Status,
    StatusFlag,
    Telemetry,
    ValveMode,
    ValveOverride,
    Vent,
)

HERE = Path(__file__).resolve().parent


def main() -> None:
    codec = Codec(12, 13)
    rng = np.random.default_rng(0)
    telemetry = Telemetry(
        123456, StatusFlag.SESSION_ACTIVE, np.ones(13, bool), np.linspace(-50e3, 140e3, 12),
        np.arange(12) % 2 == 0, np.arange(12) % 3 == 0, rng.integers(-32768, 32767, (13, 6)).astype(np.int16),
    )  # fmt: skip
    messages = {
        "hello": Hello(), "setpoints": Setpoints(np.full(12, 60e3)), "vent": Vent(0x0FFF),
        "override": ValveOverride(tuple(ValveMode(i % 4) for i in range(12))), "heartbeat": Heartbeat(),
        "clear": ClearFaults(), "hello_ack": HelloAck(1, 1, 12, 13, 0, 1000, 16, 2000, -50000, 140000, 500),
        "telemetry": telemetry, "status": Status(1, 2, 3, 4, 5, 6, 7), "nack": Nack(3, 0x10, NackReason.LATCHED),
    }  # fmt: skip
    decoder = HERE / "corpus" / "decoder"
    decoder.mkdir(parents=True, exist_ok=True)
    stream = b""
    for seq, (name, message) in enumerate(messages.items()):
        frame = encode_frame(*_typed(codec, message, seq))
        (decoder / name).write_bytes(b"\x07" + frame)
        stream += frame
    (decoder / "stream").write_bytes(b"\x40" + stream)
    commands = HERE / "corpus" / "commands"
    commands.mkdir(parents=True, exist_ok=True)
    for name, values in {
        "vent": [0.0] * 12,
        "fist": [117e3] * 12,
        "nan": [float("nan")] * 12,
        "short": [1.0] * 5,
    }.items():
        (commands / name).write_bytes(struct.pack(f"<{len(values)}d", *values))


def _typed(codec: Codec, message: object, seq: int) -> tuple[int, int, bytes]:
    msg_type, payload = codec.encode(message)
    return msg_type, seq, payload


if __name__ == "__main__":
    main()

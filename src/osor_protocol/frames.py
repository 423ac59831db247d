"""Frames: ``COBS(type u8 | seq u16 | payload | crc16) 0x00`` and a resynchronising stream decoder.

The CRC is CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF), computed in C by ``binascii.crc_hqx``,
over type, sequence number and payload; all integers are little-endian.
"""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass, field

from . import cobs
from .errors import CrcError, FramingError

DELIMITER = b"\x00"
HEADER = struct.Struct("<BH")
CRC = struct.Struct("<H")
MIN_FRAME_BYTES = HEADER.size + CRC.size
#: Longest decoded frame (type + seq + payload + crc) the decoder accepts; longer input is dropped.
MAX_FRAME_BYTES = 1024
_MAX_ENCODED_BYTES = MAX_FRAME_BYTES + MAX_FRAME_BYTES // 254 + 2
SEQ_MODULO = 1 << 16


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data``."""
    return binascii.crc_hqx(data, 0xFFFF)


@dataclass(frozen=True)
class Frame:
    """A frame that passed COBS and CRC checks."""

    msg_type: int
    seq: int
    payload: bytes


def encode_frame(msg_type: int, seq: int, payload: bytes) -> bytes:
    """Bytes to put on the wire for one frame, delimiter included."""
    body = HEADER.pack(msg_type, seq % SEQ_MODULO) + payload
    if len(body) + CRC.size > MAX_FRAME_BYTES:
        raise FramingError(f"frame of {len(body) + CRC.size} bytes exceeds {MAX_FRAME_BYTES}")
    return cobs.encode(body + CRC.pack(crc16(body))) + DELIMITER


def decode_frame(encoded: bytes) -> Frame:
    """Check and decode one frame without its delimiter; raises FramingError or CrcError."""
    raw = cobs.decode(encoded)
    if len(raw) < MIN_FRAME_BYTES:
        raise FramingError(f"frame of {len(raw)} bytes is shorter than the {MIN_FRAME_BYTES}-byte minimum")
    body, (received_crc,) = raw[: -CRC.size], CRC.unpack_from(raw, len(raw) - CRC.size)
    computed = crc16(body)
    if computed != received_crc:
        raise CrcError(f"CRC 0x{received_crc:04x} does not match the computed 0x{computed:04x}")
    msg_type, seq = HEADER.unpack_from(body)
    return Frame(msg_type, seq, body[HEADER.size :])


@dataclass
class DecoderStats:
    """Counters of a FrameDecoder, one per error class."""

    frames_ok: int = 0
    crc_errors: int = 0
    framing_errors: int = 0
    oversize_dropped: int = 0
    bytes_received: int = 0


@dataclass
class FrameDecoder:
    """Splits a byte stream into checked frames; never raises on bad input.

    Bad frames are counted and dropped; the decoder resynchronises at the next delimiter. The buffer
    is bounded: input running past the longest legal frame without a delimiter is discarded up to
    the next delimiter.
    """

    stats: DecoderStats = field(default_factory=DecoderStats)
    _pending: bytearray = field(default_factory=bytearray)
    _discarding: bool = False

    def feed(self, data: bytes) -> list[Frame]:
        """Add received bytes; return the complete, valid frames they finish."""
        self.stats.bytes_received += len(data)
        frames: list[Frame] = []
        *complete, tail = data.split(DELIMITER)
        for chunk in complete:
            if self._discarding:  # the end of an oversize run: resynchronised from here
                self._discarding = False
                continue
            encoded = bytes(self._pending) + chunk if self._pending else chunk
            self._pending.clear()
            if len(encoded) > _MAX_ENCODED_BYTES:
                self.stats.oversize_dropped += 1
            elif encoded:
                frame = self._decode(encoded)
                if frame is not None:
                    frames.append(frame)
        if not self._discarding:
            self._pending += tail
            if len(self._pending) > _MAX_ENCODED_BYTES:  # no delimiter in sight: drop up to the next
                self.stats.oversize_dropped += 1
                self._pending.clear()
                self._discarding = True
        return frames

    def _decode(self, encoded: bytes) -> Frame | None:
        try:
            frame = decode_frame(encoded)
        except CrcError:
            self.stats.crc_errors += 1
            return None
        except FramingError:
            self.stats.framing_errors += 1
            return None
        self.stats.frames_ok += 1
        return frame

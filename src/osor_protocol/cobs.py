"""Consistent Overhead Byte Stuffing (Cheshire & Baker, 1999).

COBS removes every 0x00 from a frame so 0x00 can delimit frames on the wire: after any
corruption or a partial read the receiver resynchronises at the next 0x00. Overhead is at most one
byte per 254 bytes.
"""

from __future__ import annotations

from .errors import FramingError

_MAX_BLOCK = 254


_CODES = [bytes([n + 1]) for n in range(_MAX_BLOCK)]


def encode(data: bytes) -> bytes:
    """COBS-encode ``data``; the result contains no 0x00 byte (the delimiter is not appended)."""
    blocks = data.split(b"\x00")
    if max(map(len, blocks)) < _MAX_BLOCK:  # the common case: one code byte per zero-free block
        return b"".join([_CODES[len(block)] + block for block in blocks])
    out = bytearray()
    for block in blocks:
        start = 0
        while len(block) - start >= _MAX_BLOCK:
            out.append(_MAX_BLOCK + 1)
            out += block[start : start + _MAX_BLOCK]
            start += _MAX_BLOCK
        out.append(len(block) - start + 1)
        out += block[start:]
    return bytes(out)


def decode(encoded: bytes) -> bytes:
    """Invert :func:`encode`; raises FramingError for a 0x00 inside or a code overrunning the end."""
    out = bytearray()
    index = 0
    length = len(encoded)
    while index < length:
        code = encoded[index]
        if code == 0:
            raise FramingError(f"COBS: zero byte at offset {index}")
        end = index + code
        if end > length:
            raise FramingError(f"COBS: block of {code - 1} bytes at offset {index} overruns the {length}-byte frame")
        block = encoded[index + 1 : end]
        if 0 in block:
            raise FramingError(f"COBS: zero byte inside the block at offset {index}")
        out += block
        index = end
        if code != _MAX_BLOCK + 1 and index < length:
            out.append(0)
    return bytes(out)

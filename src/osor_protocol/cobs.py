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
    if 0 in encoded:
        raise FramingError(f"COBS: zero byte at offset {encoded.index(0)}")
    # Each code byte marks where a 0x00 was; with no full 254-byte block (every frame this protocol
    # sends is shorter) decoding only puts the zeros back: one pass over the code chain, no copying.
    out = bytearray(encoded)
    index, length = 0, len(out)
    while index < length:
        code = out[index]
        if code == _MAX_BLOCK + 1:
            return _decode_long_blocks(encoded)
        out[index] = 0
        index += code
    if index > length:
        raise FramingError(f"COBS: the last block overruns the {length}-byte frame by {index - length} bytes")
    return bytes(out[1:])


def _decode_long_blocks(encoded: bytes) -> bytes:
    """The general decoder, for frames with full 254-byte blocks (no zero follows those)."""
    out = bytearray()
    index = 0
    length = len(encoded)
    while index < length:
        code = encoded[index]
        end = index + code
        if end > length:
            raise FramingError(f"COBS: block of {code - 1} bytes at offset {index} overruns the {length}-byte frame")
        out += encoded[index + 1 : end]
        index = end
        if code != _MAX_BLOCK + 1 and index < length:
            out.append(0)
    return bytes(out)

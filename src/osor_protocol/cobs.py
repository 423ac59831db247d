"""Consistent Overhead Byte Stuffing (Cheshire & Baker, 1999).

COBS removes every 0x00 from a frame so 0x00 can delimit frames on the wire: after any
corruption or a partial read the receiver resynchronises at the next 0x00. Overhead is at most one
byte per 254 bytes.
"""

from __future__ import annotations

import re

from .errors import FramingError

_MAX_BLOCK = 254
#: Beyond this many zeros a frame is encoded run by run (see ``encode``).
_MANY_ZEROS = 16
_ZERO_RUNS = re.compile(rb"(\x00+)")
_ONE_CODES = re.compile(rb"\x01+")  # consecutive 1-codes: a run of zeros

_CODES = [bytes([n + 1]) for n in range(_MAX_BLOCK)]


def encode(data: bytes) -> bytes:
    """COBS-encode ``data``; the result contains no 0x00 byte (the delimiter is not appended)."""
    if data.count(0) > _MANY_ZEROS:
        # Blocks and the runs of zeros between them: a run of n zeros is the code of the block
        # before it, then n - 1 empty blocks (code 0x01 each), so a frame of zero samples (absent
        # IMUs) costs a step per run, not per zero.
        parts = _ZERO_RUNS.split(data)
        blocks, runs = parts[::2], [*parts[1::2], b"\x00"]
        if max(map(len, blocks)) < _MAX_BLOCK:
            return b"".join(
                [_CODES[len(block)] + block + b"\x01" * (len(run) - 1) for block, run in zip(blocks, runs, strict=True)]
            )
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
        if code == 1:  # a run of 1-codes, each pointing at the next byte: that many zeros in a row
            end = _ONE_CODES.match(out, index).end()
            out[index:end] = bytes(end - index)
            index = end
            continue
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

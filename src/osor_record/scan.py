"""Every complete record of an MCAP file, read from the start, even if the file was cut short.

A killed recorder, a power cut or a full disk leaves a file with no summary section and no footer,
and maybe a chunk cut in half. Reading it record by record, chunks checked by their CRC and broken
up into their records, gives everything up to the first record that does not make sense; the scan
says where and why it stopped. ``osor recover`` and ``osor info`` use it for such files. A file
that does not even begin as MCAP (its magic and header record) is an error, not an empty recording.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

import zstandard
from mcap.exceptions import EndOfFile, McapError
from mcap.records import Chunk, Footer, Header, McapRecord
from mcap.stream_reader import StreamReader, breakup_chunk

#: What reading cut-off or damaged input raises: the record layer, struct, the decompressors (lz4
#: reports corrupt frames as RuntimeError).
BROKEN_INPUT = (McapError, struct.error, ValueError, EOFError, zlib.error, zstandard.ZstdError, RuntimeError)


class RecordingReadError(Exception):
    """A file that is not a readable MCAP recording (not a RuntimeError: that is what a corrupt
    lz4 frame raises, among the BROKEN_INPUT a reader turns into this)."""


class RecordScan:
    """Iterates over the records of ``stream`` (the file at ``path``, open for reading from its
    start), a chunk's records all or none; raises RecordingReadError for a file that is not MCAP.

    ``size``: the file's length. After the iteration: ``chunks`` read whole, ``complete`` (the
    footer was reached: nothing lost), ``stopped`` (why reading ended), ``bytes_read`` (the end of
    the last complete record)."""

    def __init__(self, stream: BinaryIO, path: Path) -> None:
        self._stream = stream
        self._path = path
        self.size = path.stat().st_size
        self.chunks = 0
        self.complete = False
        self.stopped = ""
        self.bytes_read = 0

    def __iter__(self) -> Iterator[McapRecord]:
        # A length field past the end of the file is damage, not a record to allocate memory for.
        records = iter(
            StreamReader(self._stream, emit_chunks=True, validate_crcs=True, record_size_limit=self.size).records
        )
        header = False
        while True:
            try:  # only reading is guarded: a broken record ends the scan, a caller's bug does not hide
                record = next(records)
                inner = breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk) else None
            except StopIteration:
                break
            except BROKEN_INPUT as error:
                self.stopped = self._why(error)
                break
            self.bytes_read = self._stream.tell()
            if isinstance(record, Header):
                header = True
            if inner is not None:
                self.chunks += 1
                yield from inner
            elif isinstance(record, Footer):
                self.complete = True
            else:
                yield record
        if not header:
            raise RecordingReadError(f"{self._path}: not an MCAP file: {self.stopped}")
        if self.complete:
            self.stopped = "the end of the file"
        elif not self.stopped:
            self.stopped = "the end of the data, with no footer"

    def _why(self, error: Exception) -> str:
        if isinstance(error, EndOfFile) and self.bytes_read == self.size:
            return "the file ends after a complete record, with no summary or footer (its writer never finished)"
        if isinstance(error, EndOfFile):
            return f"a record cut off at the end of the file ({self.size - self.bytes_read} bytes of it)"
        return (
            f"a broken record ({type(error).__name__}: {error})"
            if str(error)
            else f"a broken record ({type(error).__name__})"
        )

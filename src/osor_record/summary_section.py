"""A file's MCAP summary section, parsed once per version of the file.

An analysis asks for it three times (topic counts, log times, the channels it decodes), and on a
10-minute recording at 1 kHz parsing it costs about a second. A file that changed (its size or
modification time) is parsed again.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import BinaryIO

from mcap.reader import make_reader
from mcap.summary import Summary

from .scan import BROKEN_INPUT

_PARSED_LIMIT = 4  # files whose summaries are kept
#: No file shorter than this has a footer to find a summary from: the leading and trailing magic
#: (8 bytes each) and the footer record (opcode, length, two offsets, a CRC: 29 bytes).
_MIN_FOOTED_BYTES = 8 + 29 + 8
_parsed: dict[tuple[str, int, int], Summary | None] = {}


def summary_section(stream: BinaryIO, path: Path) -> Summary | None:
    """The summary of ``stream`` (``path``, open for reading); None if it has none. Raises what
    mcap's reader raises on a damaged file."""
    status = os.fstat(stream.fileno())
    if status.st_size < _MIN_FOOTED_BYTES:
        return None  # seeking to where its footer would start would fail
    key = (str(path.resolve()), status.st_size, status.st_mtime_ns)
    if key not in _parsed:
        summary = make_reader(stream).get_summary()
        if len(_parsed) >= _PARSED_LIMIT:
            _parsed.clear()
        _parsed[key] = summary
    return _parsed[key]


def readable_summary(stream: BinaryIO, path: Path) -> Summary | None:
    """The summary of ``stream``, or None when the file has none or it is damaged (a file cut
    short: its records are then read by a scan)."""
    try:
        return summary_section(stream, path)
    except BROKEN_INPUT:
        return None

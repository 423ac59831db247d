"""The messages of a few topics of an MCAP file, read without touching the others.

Analysis needs a handful of channels of a recording that holds twenty. With a summary section the
reader goes from the chunk indexes to the chunks holding a wanted channel (the others are never
read), decompresses each once, and takes the wanted messages at the offsets of the chunk's message
index, as numpy gathers: no per-message Python. Messages of one channel that share a length (the
driver's fixed-layout messages always do) come out as one ``(n, length)`` byte matrix for the
decoders of ``decode.py``. A file without a summary section (cut short, or written without one)
is read record by record instead, as far as it is readable.

MCAP record layouts used here (https://mcap.dev/spec): Chunk (0x06) = start, end, uncompressed
size (u64), CRC (u32), compression (string), records (u64 length + bytes); MessageIndex (0x07) =
channel id (u16), entries (u32 byte length + (log time u64, offset u64) pairs); Message (0x05) =
channel id (u16), sequence (u32), log and publish time (u64), data.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import lz4.frame
import numpy as np
import zstandard
from mcap.records import Channel, Message, Schema

from .scan import BROKEN_INPUT, RecordingReadError, RecordScan
from .summary_section import readable_summary

_RECORD_HEADER = 9  # opcode u8 + length u64
_MESSAGE_DATA = _RECORD_HEADER + 2 + 4 + 8 + 8  # where a Message record's data starts
_CHUNK_FIXED = struct.Struct("<QQQI")  # start, end, uncompressed size, CRC
_U32 = struct.Struct("<I")
_U64 = struct.Struct("<Q")


@dataclass
class ChannelMessages:
    """The messages of one topic in log-time order: their log times, and their data as one byte
    matrix when they all have one length (``rows``), else as separate ``bytes`` (``payloads``)."""

    topic: str
    type_name: str
    log_time_ns: np.ndarray  # (n,) int64
    rows: np.ndarray | None  # (n, length) uint8, or None
    payloads: list[bytes] | None  # or None when rows holds them

    def __len__(self) -> int:
        return int(self.log_time_ns.size)

    def messages(self) -> list[bytes]:
        """Every message's data as bytes (slow for long channels: the decoders take ``rows``)."""
        return [row.tobytes() for row in self.rows] if self.rows is not None else list(self.payloads or [])


Progress = Callable[[int], None]  # called with the bytes read since its last call


def read_channels(path: Path, topics: Iterable[str], progress: Progress | None = None) -> dict[str, ChannelMessages]:
    """The messages of ``topics`` (those the file has; the others are absent from the result)."""
    wanted = set(topics)
    try:
        with path.open("rb") as stream:
            summary = readable_summary(stream, path)
            if summary is not None and summary.chunk_indexes and _indexed(summary):
                return _by_index(stream, summary, wanted, progress)
            stream.seek(0)
            return _by_scan(stream, path, wanted, progress)
    except OSError as error:
        raise RecordingReadError(f"{path}: cannot read: {error.strerror}") from None
    except BROKEN_INPUT as error:
        raise RecordingReadError(f"{path}: a damaged chunk ({type(error).__name__}: {error})") from None


def _indexed(summary) -> bool:
    """Every chunk has message indexes (a writer may leave them out)."""
    return all(index.message_index_offsets or index.message_index_length == 0 for index in summary.chunk_indexes)


class _Collector:
    """Per channel: the pieces gathered (times, and rows or payloads), in the order read."""

    def __init__(self) -> None:
        self.pieces: list[tuple[np.ndarray, np.ndarray | list[bytes]]] = []

    def add(self, times: np.ndarray, data: np.ndarray | list[bytes]) -> None:
        self.pieces.append((times, data))

    def assemble(self, topic: str, type_name: str) -> ChannelMessages:
        if not self.pieces:
            return ChannelMessages(topic, type_name, np.zeros(0, np.int64), np.zeros((0, 0), np.uint8), None)
        times = np.concatenate([piece_times for piece_times, _ in self.pieces])
        order = np.argsort(times, kind="stable")
        widths = {data.shape[1] if isinstance(data, np.ndarray) else -1 for _, data in self.pieces}
        if len(widths) == 1 and -1 not in widths:
            rows = np.concatenate([data for _, data in self.pieces])
            return ChannelMessages(topic, type_name, times[order], rows[order], None)
        payloads = [
            message
            for _, data in self.pieces
            for message in ([row.tobytes() for row in data] if isinstance(data, np.ndarray) else data)
        ]
        return ChannelMessages(topic, type_name, times[order], None, [payloads[i] for i in order])


def _by_index(stream, summary, wanted: set[str], progress: Progress | None) -> dict[str, ChannelMessages]:
    channels = {cid: channel for cid, channel in summary.channels.items() if channel.topic in wanted}
    collectors = {cid: _Collector() for cid in channels}
    for index in sorted(summary.chunk_indexes, key=lambda i: i.chunk_start_offset):
        present = [cid for cid in channels if cid in index.message_index_offsets]
        if not present:
            continue
        stream.seek(index.chunk_start_offset)
        raw = stream.read(index.chunk_length + index.message_index_length)
        records = _chunk_records(raw)
        for cid in present:
            entries = _message_index(raw, index.message_index_offsets[cid] - index.chunk_start_offset)
            _gather(records, entries, collectors[cid])
        if progress is not None:
            progress(len(raw))
    return {
        channel.topic: collectors[cid].assemble(channel.topic, _type_name(summary.schemas.get(channel.schema_id)))
        for cid, channel in channels.items()
    }


def _chunk_records(raw: bytes) -> np.ndarray:
    """The uncompressed records of the Chunk record at the start of ``raw``."""
    if raw[0] != 0x06:
        raise ValueError(f"expected a chunk record, found opcode {raw[0]:#04x}")
    position = _RECORD_HEADER
    _, _, uncompressed_size, _ = _CHUNK_FIXED.unpack_from(raw, position)
    position += _CHUNK_FIXED.size
    (name_length,) = _U32.unpack_from(raw, position)
    compression = raw[position + 4 : position + 4 + name_length].decode()
    position += 4 + name_length
    (records_length,) = _U64.unpack_from(raw, position)
    data = raw[position + 8 : position + 8 + records_length]
    if compression == "zstd":
        data = zstandard.ZstdDecompressor().decompress(data, max_output_size=uncompressed_size)
    elif compression == "lz4":
        data = lz4.frame.decompress(data)
    elif compression:
        raise ValueError(f"unknown chunk compression {compression!r}")
    return np.frombuffer(data, np.uint8)


def _message_index(raw: bytes, offset: int) -> np.ndarray:
    """(k, 2) uint64 (log time, offset in the chunk's records) of the MessageIndex at ``offset``."""
    if raw[offset] != 0x07:
        raise ValueError(f"expected a message index record, found opcode {raw[offset]:#04x}")
    (entries_length,) = _U32.unpack_from(raw, offset + _RECORD_HEADER + 2)
    return np.frombuffer(raw, "<u8", count=entries_length // 8, offset=offset + _RECORD_HEADER + 6).reshape(-1, 2)


def _gather(records: np.ndarray, entries: np.ndarray, collector: _Collector) -> None:
    """The data of the Message records at ``entries``' offsets, as rows if they share a length."""
    times = entries[:, 0].astype(np.int64)
    starts = entries[:, 1].astype(np.int64)
    if starts.size and starts.max() + _MESSAGE_DATA > records.size:
        raise ValueError("a message index points past its chunk")
    record_lengths = records[starts[:, None] + np.arange(1, 9)].view("<u8").ravel().astype(np.int64)
    data_lengths = record_lengths - (_MESSAGE_DATA - _RECORD_HEADER)
    first = starts + _MESSAGE_DATA
    if data_lengths.size and (data_lengths == data_lengths[0]).all():
        collector.add(times, records[first[:, None] + np.arange(data_lengths[0])])
    else:
        blob = records.tobytes()
        collector.add(times, [blob[a : a + n] for a, n in zip(first.tolist(), data_lengths.tolist(), strict=True)])


def _by_scan(stream, path: Path, wanted: set[str] | None, progress: Progress | None) -> dict[str, ChannelMessages]:
    """Every complete record, for files with no summary section (or no message indexes); ``wanted``
    None takes every topic."""
    schemas: dict[int, str] = {}
    channels: dict[int, Channel] = {}
    found: dict[int, tuple[list[int], list[bytes]]] = {}
    scan = RecordScan(stream, path)
    for record in scan:
        if isinstance(record, Message):
            if record.channel_id in found:
                times, payloads = found[record.channel_id]
                times.append(record.log_time)
                payloads.append(record.data)
        elif isinstance(record, Channel) and (wanted is None or record.topic in wanted) and record.id not in channels:
            channels[record.id] = record
            found[record.id] = ([], [])
        elif isinstance(record, Schema):
            schemas[record.id] = record.name
    if progress is not None:
        progress(scan.size)
    result = {}
    for cid, channel in channels.items():
        times, payloads = found[cid]
        collector = _Collector()
        if len({len(p) for p in payloads}) == 1:
            collector.add(
                np.array(times, np.int64), np.frombuffer(b"".join(payloads), np.uint8).reshape(len(times), -1)
            )
        elif payloads:
            collector.add(np.array(times, np.int64), payloads)
        result[channel.topic] = collector.assemble(channel.topic, schemas.get(channel.schema_id, "?"))
    return result


def _type_name(schema: Schema | None) -> str:
    return schema.name if schema is not None else "?"


def read_log_times(path: Path) -> dict[str, np.ndarray]:
    """Every topic's log times (sorted, int64 ns): from the message indexes alone when the file has
    them (no chunk is decompressed), else from a scan of every complete record."""
    try:
        with path.open("rb") as stream:
            summary = readable_summary(stream, path)
            if summary is None or not summary.chunk_indexes or not _indexed(summary):
                stream.seek(0)
                found = _by_scan(stream, path, None, None)
                return {topic: messages.log_time_ns for topic, messages in found.items()}
            times: dict[int, list[np.ndarray]] = {cid: [] for cid in summary.channels}
            for index in summary.chunk_indexes:
                if not index.message_index_offsets:
                    continue
                start = index.chunk_start_offset + index.chunk_length
                stream.seek(start)
                raw = stream.read(index.message_index_length)
                for cid, offset in index.message_index_offsets.items():
                    times.setdefault(cid, []).append(_message_index(raw, offset - start)[:, 0].astype(np.int64))
    except OSError as error:
        raise RecordingReadError(f"{path}: cannot read: {error.strerror}") from None
    except BROKEN_INPUT as error:
        raise RecordingReadError(f"{path}: a damaged index ({type(error).__name__}: {error})") from None
    return {
        summary.channels[cid].topic: np.sort(np.concatenate(parts)) if parts else np.zeros(0, np.int64)
        for cid, parts in times.items()
        if cid in summary.channels
    }

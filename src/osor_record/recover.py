"""Rebuilding a complete, indexed MCAP file from one that was cut short (a killed recorder, a power
cut, a full disk): every complete chunk and message is kept, in order, with its schema, channel,
metadata and attachments, and the new file gets the summary section the old one never got.

The input is read record by record until it ends or stops making sense: a record cut off, a chunk
whose CRC does not match, garbage. What follows the first broken record is lost; what precedes it
is all there. rosbag2's answer to the same problem is ``ros2 bag reindex``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from .scan import RecordScan
from .writer import RecordingError


@dataclass(frozen=True)
class RecoveryReport:
    messages: int
    chunks: int
    complete: bool  # the input had its footer: nothing was lost
    stopped: str  # why reading stopped ("the end of the file" when complete)
    bytes_read: int
    bytes_total: int


def recover(source: Path, target: Path, *, overwrite: bool = False) -> RecoveryReport:
    """Copy every complete chunk and message of ``source`` into a new, indexed ``target``; the
    target appears only once it is complete, and ``source`` is never written."""
    if target.exists() and not overwrite:
        raise RecordingError(f"{target} exists; choose another output (-o) or replace it (--overwrite)")
    if target.resolve() == source.resolve():
        raise RecordingError(f"{target}: recovering into the file being recovered would destroy it")
    try:
        input_stream = source.open("rb")
    except OSError as error:
        raise RecordingError(f"cannot read {source}: {error.strerror}") from None
    partial = target.with_name(f".{target.name}.partial")  # renamed to target once complete
    try:
        with input_stream, partial.open("wb") as output_stream:
            report = _copy(input_stream, output_stream, source)
        partial.replace(target)
    except OSError as error:
        raise RecordingError(f"cannot write {target}: {error.strerror}") from None
    finally:
        partial.unlink(missing_ok=True)
    return report


def _copy(input_stream, output_stream, source: Path) -> RecoveryReport:
    """Record by record; each input chunk becomes an output chunk, so a file whose chunks hold one
    topic each (this recorder's) keeps them so, and its readers' speed."""
    scan = RecordScan(input_stream, source)
    copy = _Copy(output_stream)
    chunks = 0
    for record in scan:
        if scan.chunks != chunks and copy.writer is not None:
            copy.writer.flush()  # the chunk before this record's: closed as it was in the input
        chunks = scan.chunks
        copy.add(record)
    copy.writer.finish()  # a scan without a header record raises
    return RecoveryReport(copy.messages, scan.chunks, scan.complete, scan.stopped, scan.bytes_read, scan.size)


class _Copy:
    """Records into a new writer, schema and channel ids renumbered as the writer gives them."""

    def __init__(self, output_stream) -> None:
        self._output = output_stream
        self.writer: Writer | None = None
        self.messages = 0
        self._schemas: dict[int, int] = {}  # input id -> output id
        self._channels: dict[int, int] = {}

    def add(self, record) -> None:
        if isinstance(record, Header):
            self.writer = Writer(self._output, compression=CompressionType.ZSTD)
            self.writer.start(profile=record.profile, library=record.library)
            return
        writer = self.writer
        if writer is None:  # the reader yields the header first, or raises
            raise RecordingError("an MCAP record before the header")
        if isinstance(record, Schema) and record.id not in self._schemas:
            self._schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
        elif isinstance(record, Channel) and record.id not in self._channels:
            schema_id = self._schemas.get(record.schema_id, 0)
            self._channels[record.id] = writer.register_channel(
                record.topic, record.message_encoding, schema_id, dict(record.metadata)
            )
        elif isinstance(record, Message) and record.channel_id in self._channels:
            channel_id = self._channels[record.channel_id]
            writer.add_message(channel_id, record.log_time, record.data, record.publish_time, record.sequence)
            self.messages += 1
        elif isinstance(record, Metadata):
            writer.add_metadata(record.name, dict(record.metadata))
        elif isinstance(record, Attachment):
            writer.add_attachment(record.create_time, record.log_time, record.name, record.media_type, record.data)

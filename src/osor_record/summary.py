"""What a recording holds: per topic, its type, message count, time span and mean rate.

From the file's summary section when it has one (the statistics and chunk indexes: no message is
read), else by a scan of every complete record (said so in the result: a file cut short, for
instance, which ``osor recover`` turns into one with a summary). With a summary, a topic's span is that of the
chunks that hold it, so a rate may be off by a chunk's length (0.5 s by default) in its span.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.records import Channel, Message, Schema

from .scan import BROKEN_INPUT, RecordingReadError, RecordScan
from .summary_section import summary_section


@dataclass(frozen=True)
class TopicSummary:
    topic: str
    type_name: str
    message_count: int
    first_log_time_ns: int
    last_log_time_ns: int

    @property
    def rate_hz(self) -> float:
        span_s = (self.last_log_time_ns - self.first_log_time_ns) * 1e-9
        return (self.message_count - 1) / span_s if span_s > 0 else 0.0


@dataclass(frozen=True)
class RecordingSummary:
    topics: list[TopicSummary]
    from_summary_section: bool  # False: the file has none, every record was read
    scan_stopped: str = ""  # without a summary section: where the scan ended, and why

    def __iter__(self) -> Iterator[TopicSummary]:
        return iter(self.topics)

    def __len__(self) -> int:
        return len(self.topics)


def summarize(path: Path) -> RecordingSummary:
    """Topic summaries of an MCAP file, from its summary section if it has one."""
    try:
        with path.open("rb") as stream:
            summary = summary_section(stream, path)
        if (
            summary is not None
            and summary.statistics is not None
            and (summary.chunk_indexes or not summary.statistics.message_count)
        ):
            return RecordingSummary(_from_summary(summary), True)
    except OSError as error:
        raise RecordingReadError(f"{path}: cannot read: {error.strerror}") from None
    except BROKEN_INPUT:
        pass  # no summary section to be found: scan the records
    with path.open("rb") as stream:
        scan = RecordScan(stream, path)
        topics = _by_scan(scan)
    stopped = "" if scan.complete else f"stopped at byte {scan.bytes_read} of {scan.size}: {scan.stopped}"
    return RecordingSummary(topics, False, stopped)


def _from_summary(summary) -> list[TopicSummary]:
    counts = summary.statistics.channel_message_counts
    spans: dict[int, list[int]] = {}
    for index in summary.chunk_indexes:
        for channel_id in index.message_index_offsets:
            span = spans.setdefault(channel_id, [index.message_start_time, index.message_end_time])
            span[0] = min(span[0], index.message_start_time)
            span[1] = max(span[1], index.message_end_time)
    rows = []
    for channel_id, channel in summary.channels.items():
        schema = summary.schemas.get(channel.schema_id)
        first, last = spans.get(channel_id, [0, 0])
        rows.append(TopicSummary(channel.topic, schema.name if schema else "?", counts.get(channel_id, 0), first, last))
    return sorted(rows, key=lambda row: row.topic)


def _by_scan(scan: RecordScan) -> list[TopicSummary]:
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}  # id -> topic, type
    seen: dict[int, list[int]] = {}  # channel id -> count, first, last log time
    for record in scan:
        if isinstance(record, Message):
            entry = seen.setdefault(record.channel_id, [0, record.log_time, record.log_time])
            entry[0] += 1
            entry[1] = min(entry[1], record.log_time)
            entry[2] = max(entry[2], record.log_time)
        elif isinstance(record, Channel):
            channels[record.id] = (record.topic, schemas.get(record.schema_id, "?"))
        elif isinstance(record, Schema):
            schemas[record.id] = record.name
    rows = [TopicSummary(*channels[channel_id], *entry) for channel_id, entry in seen.items() if channel_id in channels]
    return sorted(rows, key=lambda row: row.topic)


def format_summary(path: Path, summary: RecordingSummary) -> str:
    """A table for people."""
    if summary.from_summary_section:
        source = "from its summary section"
    elif summary.scan_stopped:
        source = f"no summary section, every complete record read; {summary.scan_stopped}. "
        source += f"osor recover {path} rebuilds its index"
    else:
        source = "no summary section: every record read"
    lines = [f"{path} ({source})", f"{'topic':34} {'type':36} {'messages':>9} {'rate Hz':>8}"]
    lines += [f"{r.topic:34} {r.type_name:36} {r.message_count:9d} {r.rate_hz:8.1f}" for r in summary]
    return "\n".join(lines)

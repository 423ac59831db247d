"""What a recording holds: per topic, its type, message count, time span and mean rate."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader


class RecordingReadError(RuntimeError):
    """A file that is not a readable MCAP recording."""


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


def summarize(path: Path) -> list[TopicSummary]:
    """Topic summaries of an MCAP file; reads every record (no message is deserialised)."""
    counts: dict[str, list[int]] = {}
    types: dict[str, str] = {}
    try:
        with path.open("rb") as stream:
            for schema, channel, message in make_reader(stream).iter_messages():
                entry = counts.setdefault(channel.topic, [0, message.log_time, message.log_time])
                entry[0] += 1
                entry[1] = min(entry[1], message.log_time)
                entry[2] = max(entry[2], message.log_time)
                types[channel.topic] = schema.name if schema else "?"
    except (OSError, McapError, ValueError, EOFError) as error:
        raise RecordingReadError(f"{path}: not a readable MCAP file: {error}") from None
    return [TopicSummary(topic, types[topic], *counts[topic]) for topic in sorted(counts)]


def format_summary(path: Path, rows: list[TopicSummary]) -> str:
    """A table for people."""
    lines = [f"{path}", f"{'topic':34} {'type':36} {'messages':>9} {'rate Hz':>8}"]
    lines += [f"{r.topic:34} {r.type_name:36} {r.message_count:9d} {r.rate_hz:8.1f}" for r in rows]
    return "\n".join(lines)

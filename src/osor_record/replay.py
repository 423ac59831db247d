"""What a replay publishes, when, and how (no ROS here: ``player.py`` is the shell).

* **Files.** An MCAP file, or a rosbag2 bag folder (its ``metadata.yaml`` lists the files in order;
  without one, the folder's ``.mcap`` files by name). Any writer's files: this recorder's, rosbag2's,
  rosbags'. A file with a summary section is read in log-time order; one without (cut short) as
  far as it is readable, its chunks (which overlap in time: one per topic) merged by log time
  within ``REORDER_WINDOW_NS``.
* **Timing.** Message k goes out at ``wall_0 + (log_k - log_start) / rate``; a replay from
  ``start_s`` skips the first seconds. Looping starts over from the same point, the next pass one
  recording-length (at the rate) later, so the timing never drifts.
* **Topics.** Include and exclude patterns (shell style, absolute names), and remaps of whole names.
* **QoS as recorded.** From each channel's ``offered_qos_profiles`` metadata (rosbag2's two
  spellings: names, or the numbers of older versions): transient local when every recorded
  publisher offered it (a latched topic stays latched), best effort only when every one was.
"""

from __future__ import annotations

import fnmatch
import heapq
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema

from .scan import RecordingReadError, RecordScan
from .summary_section import readable_summary
from .writer import QosSpec

#: How far the chunks of a file without a summary may overlap in time: several times what the
#: recorder's chunks span (``chunk_seconds``, 0.5 s by default).
REORDER_WINDOW_NS = 5_000_000_000

#: rosbag2's older metadata spells policies as the numbers of rmw's enums.
_RELIABILITY_NUMBERS = {1: "reliable", 2: "best_effort"}
_DURABILITY_NUMBERS = {1: "transient_local", 2: "volatile"}
REPLAY_MIN_DEPTH = 1000


@dataclass(frozen=True)
class ReplaySettings:
    rate: float = 1.0
    start_s: float = 0.0  # skip this much of the recording
    loop: bool = False
    include: tuple[str, ...] = ("*",)  # recorded topic names, shell patterns
    exclude: tuple[str, ...] = ()
    remap: dict[str, str] = field(default_factory=dict)  # recorded name -> published name

    def __post_init__(self) -> None:
        if not self.rate > 0:
            raise ValueError(f"rate must be > 0, got {self.rate}")
        if not self.start_s >= 0:
            raise ValueError(f"start must be >= 0 s, got {self.start_s}")


@dataclass(frozen=True)
class ReplayTopic:
    recorded: str
    published: str
    type_name: str
    qos: QosSpec
    messages: int  # in the files, -1 when unknown (no summary section)


def recording_files(path: Path) -> list[Path]:
    """The MCAP files of a recording: the file itself, or a bag folder's files in order."""
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise RecordingReadError(f"{path}: no such file or folder")
    metadata = path / "metadata.yaml"
    if metadata.is_file():
        try:
            info = yaml.safe_load(metadata.read_text())["rosbag2_bagfile_information"]
            files = [path / name for name in info["relative_file_paths"]]
        except (yaml.YAMLError, KeyError, TypeError) as error:
            raise RecordingReadError(f"{metadata}: not rosbag2 metadata ({error})") from None
        missing = [f for f in files if not f.is_file()]
        if missing:
            raise RecordingReadError(f"{path}: metadata.yaml lists {missing[0].name}, which is not there")
        if not all(f.suffix == ".mcap" for f in files):
            raise RecordingReadError(f"{path}: a bag of {files[0].suffix} files; only MCAP is read here")
        return files
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise RecordingReadError(f"{path}: a folder with no .mcap file")
    return files


def parse_offered_qos(text: str) -> list[QosSpec]:
    """The profiles of an ``offered_qos_profiles`` value ([] if it cannot be read)."""
    try:
        profiles = yaml.safe_load(text) or []
    except yaml.YAMLError:
        return []
    specs = []
    for profile in profiles if isinstance(profiles, list) else []:
        if not isinstance(profile, dict):
            continue
        reliability = profile.get("reliability", "reliable")
        durability = profile.get("durability", "volatile")
        reliability = _RELIABILITY_NUMBERS.get(reliability, reliability)
        durability = _DURABILITY_NUMBERS.get(durability, durability)
        depth = profile.get("depth", 10)
        specs.append(
            QosSpec(
                depth=int(depth) if isinstance(depth, int) and depth > 0 else 10,
                reliability="best_effort" if reliability == "best_effort" else "reliable",
                durability="transient_local" if durability == "transient_local" else "volatile",
            )
        )
    return specs


def replay_qos(offered: list[QosSpec]) -> QosSpec:
    """The QoS a replayed topic is published with, from what its recorded publishers offered.

    A reliable, volatile topic keeps at least REPLAY_MIN_DEPTH messages: a subscriber whose side of
    the match completes a moment after the replay's side still gets the first messages resent. A
    transient-local topic keeps its recorded depth, which is what late subscribers get."""
    if not offered:
        offered = [QosSpec()]
    durable = all(q.durability == "transient_local" for q in offered)
    best_effort = all(q.reliability == "best_effort" for q in offered)
    depth = max(q.depth for q in offered)
    return QosSpec(
        depth=depth if durable or best_effort else max(depth, REPLAY_MIN_DEPTH),
        reliability="best_effort" if best_effort else "reliable",
        durability="transient_local" if durable else "volatile",
    )


def _wanted(topic: str, settings: ReplaySettings) -> bool:
    return any(fnmatch.fnmatchcase(topic, p) for p in settings.include) and not any(
        fnmatch.fnmatchcase(topic, p) for p in settings.exclude
    )


def replay_topics(files: list[Path], settings: ReplaySettings) -> list[ReplayTopic]:
    """The topics a replay publishes, from the files' channels."""
    found: dict[str, ReplayTopic] = {}
    for path in files:
        for channel, type_name, count in _channels(path):
            if not _wanted(channel.topic, settings):
                continue
            previous = found.get(channel.topic)
            offered = parse_offered_qos(channel.metadata.get("offered_qos_profiles", ""))
            qos = replay_qos(offered) if previous is None else previous.qos
            total = count if previous is None or previous.messages < 0 or count < 0 else previous.messages + count
            published = settings.remap.get(channel.topic, channel.topic)
            found[channel.topic] = ReplayTopic(channel.topic, published, type_name, qos, total)
    return sorted(found.values(), key=lambda t: t.recorded)


def _channels(path: Path) -> list[tuple[Channel, str, int]]:
    """(channel, type name, message count or -1) of each channel of one file."""
    try:
        with path.open("rb") as stream:
            summary = readable_summary(stream, path)
        if summary is not None and summary.chunk_indexes:
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            return [
                (c, summary.schemas[c.schema_id].name if c.schema_id in summary.schemas else "?", counts.get(cid, -1))
                for cid, c in summary.channels.items()
            ]
    except OSError as error:
        raise RecordingReadError(f"{path}: cannot read: {error.strerror}") from None
    schemas: dict[int, str] = {}
    channels = []
    with path.open("rb") as stream:
        for record in RecordScan(stream, path):
            if isinstance(record, Schema):
                schemas[record.id] = record.name
            elif isinstance(record, Channel):
                channels.append((record, schemas.get(record.schema_id, "?"), -1))
    return channels


def messages(files: list[Path], topics: set[str], start_ns: int | None) -> Iterator[tuple[int, str, bytes]]:
    """(log time, recorded topic, data) of ``topics``, from ``start_ns`` on, file after file."""
    for path in files:
        with path.open("rb") as stream:
            summary = readable_summary(stream, path)
            if summary is not None and summary.chunk_indexes:
                stream.seek(0)
                for _, channel, message in make_reader(stream).iter_messages(topics=topics, starting_at=start_ns):
                    yield message.log_time, channel.topic, message.data
                continue
            stream.seek(0)
            yield from _scanned(stream, path, topics, start_ns)


def _scanned(stream, path: Path, topics: set[str], start_ns: int | None) -> Iterator[tuple[int, str, bytes]]:
    """The messages of a file without a summary, in log-time order: each one is held until the
    file has reached REORDER_WINDOW_NS past it, which no chunk written later can precede."""
    names: dict[int, str] = {}
    waiting: list[tuple[int, int, str, bytes]] = []  # a heap: (log time, file order, topic, data)
    for order, record in enumerate(RecordScan(stream, path)):
        if isinstance(record, Channel):
            names[record.id] = record.topic
        elif (
            isinstance(record, Message)
            and names.get(record.channel_id) in topics
            and (start_ns is None or record.log_time >= start_ns)
        ):
            heapq.heappush(waiting, (record.log_time, order, names[record.channel_id], record.data))
            while waiting[0][0] < record.log_time - REORDER_WINDOW_NS:
                log_time, _, topic, data = heapq.heappop(waiting)
                yield log_time, topic, data
    while waiting:
        log_time, _, topic, data = heapq.heappop(waiting)
        yield log_time, topic, data


def first_log_time(files: list[Path]) -> int | None:
    """The earliest log time of the recording (None if it holds no message)."""
    times = []
    for path in files:
        with path.open("rb") as stream:
            summary = readable_summary(stream, path)
        if summary is not None and summary.statistics is not None and summary.statistics.message_count:
            times.append(summary.statistics.message_start_time)
        else:
            for log_time, _, _ in messages([path], _all(path), None):
                times.append(log_time)
                break
    return min(times) if times else None


def _all(path: Path) -> set[str]:
    return {channel.topic for channel, _, _ in _channels(path)}


class Schedule:
    """When each message goes out: wall time (s, any monotonic clock) for a log time (ns)."""

    def __init__(self, settings: ReplaySettings, wall_start_s: float, log_start_ns: int) -> None:
        self._rate = settings.rate
        self._wall_start_s = wall_start_s
        self._log_start_ns = log_start_ns

    def wall_s(self, log_time_ns: int, pass_offset_s: float = 0.0) -> float:
        return self._wall_start_s + pass_offset_s + (log_time_ns - self._log_start_ns) * 1e-9 / self._rate

    def log_ns(self, wall_s: float, pass_offset_s: float = 0.0) -> int:
        """The recording's time at a wall time: what /clock says then."""
        return self._log_start_ns + round((wall_s - self._wall_start_s - pass_offset_s) * self._rate * 1e9)

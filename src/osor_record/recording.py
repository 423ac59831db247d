"""A recording as the recorder node runs it, without ROS: where it goes, what it takes, how it is cut
into files and chunks, and what happens when the disk says no.

* **The output.** Checked before anything starts (:func:`check_output`): an existing file is kept
  unless overwriting was asked for; a missing folder, a folder that is not writable, a path that is
  a folder are errors naming the path. Without a path, a new name from the start time
  (:func:`default_path`, as rosbag2 names its bags), so running twice never collides.
* **Losing at most a chunk.** A chunk is closed, compressed and written when it reaches
  ``chunk_bytes`` or is ``chunk_seconds`` old, whichever comes first. A killed recorder (SIGKILL, a
  power cut) loses what it had not written, at most ``chunk_seconds``; ``osor recover`` rebuilds
  the file's index from the chunks on disk.
* **Splitting.** Past ``split_bytes`` or ``split_seconds`` the file is finished and the next one
  begun (``name_0.mcap``, ``name_1.mcap``, ...), each complete and indexed.
* **Failures stop the recording, nothing else.** A write that fails (the disk full, an I/O error)
  ends the recording with one error (:attr:`Recording.failed`); what was written before stays
  readable (or recoverable), and later messages are counted as dropped. The graph, the driver
  included, is never stopped by it.
* **Topics.** Every topic whose absolute name matches one of ``include`` and none of ``exclude``
  (shell patterns, ``/osor/imu/*``); topics that appear later are taken as they appear. The QoS of a
  subscription follows what the topic's publishers offer (:func:`subscription_qos`), as rosbag2
  does: transient local only where every publisher offers it, best effort where any publisher is.
"""

from __future__ import annotations

import datetime
import fnmatch
import os
from dataclasses import dataclass, field
from pathlib import Path

from osor_msgs_py.names import IMU_TOPIC_PREFIX

from .writer import QosSpec, RecordingError, Ros2McapWriter

DEFAULT_FOLDER = Path("recordings")


@dataclass(frozen=True)
class RecordingSettings:
    path: Path  # the file, or the base name of the split files
    compression: str = "zstd"
    chunk_bytes: int = 1 << 20  # a chunk is closed at this size ...
    chunk_seconds: float = 0.5  # ... or this age, whichever comes first
    split_bytes: int | None = None  # a new file past this size ...
    split_seconds: float | None = None  # ... or this duration
    include: tuple[str, ...] = ("*",)  # absolute topic names, shell patterns
    exclude: tuple[str, ...] = ()
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)  # written into every file
    attachments: tuple[tuple[str, bytes], ...] = ()  # (name, data), into every file


def default_path(start: datetime.datetime, folder: Path = DEFAULT_FOLDER) -> Path:
    """``recordings/osor_2026_12_18-09_30_00.mcap``: the start time, as rosbag2 names its bags."""
    return folder / f"osor_{start:%Y_%m_%d-%H_%M_%S}.mcap"


def check_output(path: Path, overwrite: bool) -> None:
    """RecordingError naming ``path`` if a recording cannot be written there."""
    if path.is_dir():
        raise RecordingError(f"{path} is a folder; give the recording a file name, e.g. {path / 'run.mcap'}")
    if path.exists() and not overwrite:
        raise RecordingError(f"{path} exists; choose another name, or overwrite it (--overwrite)")
    folder = path.parent
    if folder.exists() and not folder.is_dir():
        raise RecordingError(f"cannot record to {path}: {folder} is a file, not a folder")
    if not folder.exists():
        raise RecordingError(f"cannot record to {path}: the folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise RecordingError(f"cannot record to {path}: the folder {folder} is not writable")


def wanted(topic: str, include: tuple[str, ...], exclude: tuple[str, ...]) -> bool:
    """Whether an absolute topic name matches an include pattern and no exclude pattern."""
    return any(fnmatch.fnmatchcase(topic, p) for p in include) and not any(
        fnmatch.fnmatchcase(topic, p) for p in exclude
    )


#: Messages a subscription holds between the recording thread's takes: 1 s of a 1 kHz topic, so a
#: recording thread held up for less than that (other threads, a page fault, a chunk being
#: compressed) loses nothing.
QUEUE_DEPTH = 1000


def subscription_qos(offered: list[QosSpec]) -> QosSpec:
    """The QoS that records what ``offered`` publishers send: transient local only if they all offer
    it (a transient-local subscription does not match a volatile publisher), best effort if any of
    them is (a reliable subscription does not match a best-effort publisher)."""
    if not offered:
        return QosSpec(depth=QUEUE_DEPTH)
    durable = all(q.durability == "transient_local" for q in offered)
    best_effort = any(q.reliability == "best_effort" for q in offered)
    return QosSpec(
        history="keep_last",
        depth=1 if durable else QUEUE_DEPTH,
        reliability="best_effort" if best_effort else "reliable",
        durability="transient_local" if durable else "volatile",
    )


def chunk_group(topic: str) -> str:
    """The chunks ``topic`` shares: the IMU topics (``.../imu/<name>``) share theirs (each alone
    would fill a few small, badly compressed chunks a second, and a reader of IMUs wants them
    all); any other topic has chunks of its own."""
    parent = topic.rpartition("/")[0]
    return parent if parent.rpartition("/")[2] == IMU_TOPIC_PREFIX else topic


def split_path(base: Path, index: int) -> Path:
    return base.with_name(f"{base.stem}_{index}{base.suffix}")


class Recording:
    """The files of one recording. Times are integers passed in (log times, ns)."""

    def __init__(self, settings: RecordingSettings) -> None:
        self.settings = settings
        self.failed = ""  # why the recording stopped, if it did
        self.messages = 0  # written
        self.dropped = 0  # arrived after a failure
        self.files: list[Path] = []
        self._writer: Ros2McapWriter | None = None
        self._topics: dict[str, tuple[str, list[QosSpec]]] = {}  # registered: type and offered QoS
        self._file_started_ns: int | None = None
        self._chunk_started_ns: int | None = None
        self._splits = settings.split_bytes is not None or settings.split_seconds is not None
        self._open(split_path(settings.path, 0) if self._splits else settings.path)

    def _open(self, path: Path) -> None:
        self._guard(lambda: self._start(path))

    def _start(self, path: Path) -> None:
        writer = Ros2McapWriter(
            path, self.settings.compression, chunk_bytes=self.settings.chunk_bytes, chunk_group=chunk_group
        )
        for name, values in self.settings.metadata.items():
            writer.add_metadata(name, values)
        for name, data in self.settings.attachments:
            writer.add_attachment(name, data)
        for topic, (type_name, offered) in self._topics.items():
            writer.add_topic(topic, type_name, offered)
        self._writer = writer
        self.files.append(path)
        self._file_started_ns = self._chunk_started_ns = None

    def add_topic(self, topic: str, type_name: str, offered: list[QosSpec]) -> None:
        """Register ``topic`` (in every file from now on) with the QoS its publishers offer."""
        if topic in self._topics:
            return
        self._topics[topic] = (type_name, offered)
        if self._writer is not None:
            self._guard(lambda: self._writer.add_topic(topic, type_name, offered))

    def has_topic(self, topic: str) -> bool:
        return topic in self._topics

    def write(self, topic: str, cdr: bytes, log_time_ns: int) -> None:
        """Add one message of a registered topic; never raises for the disk's sake."""
        self.write_batch(topic, [cdr], [log_time_ns])

    def write_batch(self, topic: str, cdrs: list[bytes], log_times_ns: list[int]) -> None:
        """Add messages of one registered topic, oldest first; never raises for the disk's sake."""
        writer = self._writer
        if writer is None:
            self.dropped += len(cdrs)
            return
        if self._file_started_ns is None:
            self._file_started_ns = self._chunk_started_ns = log_times_ns[0]
        try:
            writer.write_batch(topic, cdrs, log_times_ns)
        except (OSError, RecordingError) as error:
            self._stop(error)
            return
        self.messages += len(cdrs)
        self.tick(log_times_ns[-1])

    def tick(self, now_ns: int) -> None:
        """Close the chunks in progress (one per topic) every ``chunk_seconds``; split if due."""
        writer, s = self._writer, self.settings
        if writer is None or self._chunk_started_ns is None:
            return
        if now_ns - self._chunk_started_ns >= s.chunk_seconds * 1e9:
            self._guard(writer.flush)
            self._chunk_started_ns = now_ns
        if self._splits and self._writer is not None and self._split_due(now_ns):
            self._guard(self._writer.close)
            if self._writer is not None:
                self._writer = None
                self._open(split_path(s.path, len(self.files)))

    def _split_due(self, now_ns: int) -> bool:
        s = self.settings
        assert self._writer is not None and self._file_started_ns is not None
        too_long = s.split_seconds is not None and now_ns - self._file_started_ns >= s.split_seconds * 1e9
        too_big = s.split_bytes is not None and self._writer.bytes_written >= s.split_bytes
        return too_long or too_big

    def close(self) -> None:
        """Finish the file in progress (its summary written: complete and indexed)."""
        if self._writer is not None:
            self._guard(self._writer.close)
            self._writer = None

    def _guard(self, action) -> None:
        """Run a write; on a failure, stop the recording."""
        try:
            action()
        except (OSError, RecordingError) as error:
            self._stop(error)

    def _stop(self, error: OSError | RecordingError) -> None:
        """One error, the file closed as far as it goes, and nothing more written."""
        detail = error.strerror if isinstance(error, OSError) and error.strerror else str(error)
        where = self.files[-1] if self.files else self.settings.path
        self.failed = f"recording to {where} stopped: {detail}"
        writer, self._writer = self._writer, None
        if writer is not None:
            writer.abandon()

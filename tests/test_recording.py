"""The recorder's files without ROS: chunks closed by time, a full disk, splitting, the output
checks, and what a killed recorder leaves for ``osor recover``; read back by independent readers."""

import datetime
import os
import shutil
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.highlevel import AnyReader

from osor_msgs_py.cdr import ChamberArrayCdr
from osor_msgs_py.names import IMU_TOPICS, qualified
from osor_record.recording import (
    Recording,
    RecordingSettings,
    check_output,
    default_path,
    split_path,
    subscription_qos,
    wanted,
)
from osor_record.recover import recover
from osor_record.scan import RecordingReadError
from osor_record.summary import summarize
from osor_record.writer import QosSpec, RecordingError

from .recordings import record_session

TOPIC = "/osor/chamber_pressures"
TYPE = "std_msgs/msg/Float64MultiArray"
SCRIPT = ((0.3, np.full(12, 80e3)), (2.3, np.full(12, -30e3)), (4.3, np.full(12, 40e3)))


#: One worker runs this module, so its recorded session is made once, not on every worker.
pytestmark = pytest.mark.xdist_group("recording_session")


@pytest.fixture(scope="module")
def session(tmp_path_factory, sim_settings, kinematics):
    """6.5 s of the simulated hand, recorded as the graph records it (0.5-s chunks)."""
    return record_session(
        tmp_path_factory.mktemp("session") / "session.mcap", sim_settings, kinematics, seconds=6.5, script=SCRIPT
    )


def _write_steady(recording: Recording, seconds: float, rate_hz: float = 1000.0) -> int:
    encoder = ChamberArrayCdr()
    count = round(seconds * rate_hz)
    recording.add_topic(TOPIC, TYPE, [QosSpec()])
    for k in range(count):
        recording.write(TOPIC, encoder.encode(np.full(12, float(k))), 1_000_000_000 + round(k * 1e9 / rate_hz))
    return count


def _rosbags_count(path: Path) -> int:
    with AnyReader([path]) as reader:
        return sum(1 for _ in reader.messages())


def test_the_session_reads_back_whole_with_chunks_at_most_half_a_second_long(session):
    with session.path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    spans_s = [(c.message_end_time - c.message_start_time) * 1e-9 for c in summary.chunk_indexes]
    with session.path.open("rb") as stream:
        log_times_ns = sorted(message.log_time for _, _, message in make_reader(stream).iter_messages())
    # Closed by age, at the next message: up to the longest wait for one later (the hand at rest
    # streams at the idle rate).
    assert len(spans_s) >= 12 and max(spans_s) <= 0.5 + np.diff(log_times_ns).max() * 1e-9 + 1e-3
    assert dict(summary.statistics.channel_message_counts.items()) == {
        cid: session.messages[channel.topic] for cid, channel in summary.channels.items()
    }
    assert _rosbags_count(session.path) == sum(session.messages.values())
    setpoints = next(c for c in summary.channels.values() if c.topic == "/osor/pressure_setpoints")
    assert "durability: transient_local" in setpoints.metadata["offered_qos_profiles"]


def test_each_chunk_holds_one_topic_and_readers_merge_them_by_time(session):
    """A reader of joint states decompresses their chunks only (the IMUs share theirs); every
    reader still sees one timeline."""
    with session.path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    topics = [{summary.channels[c].topic for c in index.message_index_offsets} for index in summary.chunk_indexes]
    imus = {qualified(topic) for topic in IMU_TOPICS}
    assert all(len(chunk) == 1 or chunk <= imus for chunk in topics), topics
    assert any(len(chunk) == len(IMU_TOPICS) for chunk in topics)
    with session.path.open("rb") as stream:
        mcap_times = [message.log_time for _, _, message in make_reader(stream).iter_messages(log_time_order=True)]
    with AnyReader([session.path]) as reader:
        rosbags_times = [log_time for _, log_time, _ in reader.messages()]
    assert len(rosbags_times) == len(mcap_times) == sum(session.messages.values())
    assert rosbags_times == sorted(rosbags_times) and mcap_times == sorted(mcap_times)


def test_a_killed_recorder_leaves_all_but_its_last_chunk(tmp_path: Path):
    path = tmp_path / "killed.mcap"
    recording = Recording(RecordingSettings(path=path, chunk_seconds=0.5))
    written = _write_steady(recording, 3.0)
    killed = tmp_path / "as_killed.mcap"
    shutil.copyfile(path, killed)  # what is on disk while it still runs: no summary, no footer
    recording.close()
    report = recover(killed, tmp_path / "recovered.mcap")
    assert not report.complete and "never finished" in report.stopped
    assert written - 501 <= report.messages < written  # at most one 0.5-s chunk at 1 kHz lost
    assert _rosbags_count(tmp_path / "recovered.mcap") == report.messages
    assert summarize(tmp_path / "recovered.mcap").from_summary_section


def test_a_recording_closed_before_any_message_is_complete_and_empty(tmp_path: Path):
    recording = Recording(RecordingSettings(path=tmp_path / "empty.mcap"))
    recording.add_topic(TOPIC, TYPE, [QosSpec()])
    recording.close()
    summary = summarize(tmp_path / "empty.mcap")
    assert summary.from_summary_section and [row.message_count for row in summary] == [0]
    assert _rosbags_count(tmp_path / "empty.mcap") == 0


def test_a_full_disk_stops_the_recording_with_one_error_and_never_raises():
    recording = Recording(RecordingSettings(path=Path("/dev/full"), chunk_seconds=0.1))
    written = _write_steady(recording, 1.0)
    recording.tick(3_000_000_000)
    recording.close()
    assert recording.failed == "recording to /dev/full stopped: No space left on device"
    assert recording.messages < written and recording.messages + recording.dropped == written


def test_files_split_by_duration_and_by_size_are_each_complete(tmp_path: Path):
    by_time = Recording(RecordingSettings(path=tmp_path / "t.mcap", split_seconds=1.0, chunk_seconds=0.2))
    written = _write_steady(by_time, 3.5)
    by_time.close()
    assert by_time.files == [split_path(tmp_path / "t.mcap", k) for k in range(4)]
    assert sum(_rosbags_count(f) for f in by_time.files) == written
    assert all(summarize(f).from_summary_section for f in by_time.files)

    by_size = Recording(RecordingSettings(path=tmp_path / "s.mcap", split_bytes=20_000, chunk_seconds=0.2))
    written = _write_steady(by_size, 3.0)
    by_size.close()
    assert len(by_size.files) >= 3
    assert sum(_rosbags_count(f) for f in by_size.files) == written


def test_every_file_carries_the_metadata_and_attachments(tmp_path: Path):
    settings = RecordingSettings(
        path=tmp_path / "m.mcap",
        split_seconds=1.0,
        metadata={"osor_hand": {"software_version": "1.2.3"}},
        attachments=(("nodes.yaml", b"driver: {}\n"),),
    )
    recording = Recording(settings)
    _write_steady(recording, 1.5)
    recording.close()
    for path in recording.files:
        with path.open("rb") as stream:
            reader = make_reader(stream)
            assert [(m.name, m.metadata) for m in reader.iter_metadata()] == [
                ("osor_hand", {"software_version": "1.2.3"})
            ]
            assert [(a.name, a.data) for a in reader.iter_attachments()] == [("nodes.yaml", b"driver: {}\n")]


def test_the_output_is_checked_before_anything_is_written(tmp_path: Path):
    existing = tmp_path / "run.mcap"
    existing.write_bytes(b"keep me")
    with pytest.raises(RecordingError, match=r"run\.mcap exists; choose another name, or overwrite it"):
        check_output(existing, overwrite=False)
    check_output(existing, overwrite=True)
    with pytest.raises(RecordingError, match="is a folder; give the recording a file name"):
        check_output(tmp_path, overwrite=True)
    with pytest.raises(RecordingError, match=r"the folder .*missing does not exist"):
        check_output(tmp_path / "missing" / "run.mcap", overwrite=False)
    with pytest.raises(RecordingError, match=r"run\.mcap is a file, not a folder"):
        check_output(existing / "run.mcap", overwrite=False)
    if os.geteuid() != 0:  # root may write anywhere
        locked = tmp_path / "locked"
        locked.mkdir(mode=0o500)
        with pytest.raises(RecordingError, match="is not writable"):
            check_output(locked / "run.mcap", overwrite=False)
    assert existing.read_bytes() == b"keep me"
    start = datetime.datetime(2026, 12, 18, 9, 30, 5)
    assert default_path(start) == Path("recordings/osor_2026_12_18-09_30_05.mcap")


def test_topics_are_chosen_by_pattern_and_recorded_with_the_offered_qos():
    assert wanted("/osor/imu/palm_base", ("/osor/*",), ())
    assert not wanted("/osor/imu/palm_base", ("/osor/*",), ("/osor/imu/*",))
    assert not wanted("/rosout", ("/osor/*", "/diagnostics"), ())
    latched = QosSpec(depth=1, durability="transient_local")
    assert subscription_qos([latched]).durability == "transient_local"
    assert subscription_qos([latched, QosSpec()]).durability == "volatile"  # would miss the volatile one
    assert subscription_qos([QosSpec(), QosSpec(reliability="best_effort")]).reliability == "best_effort"
    assert subscription_qos([]) == QosSpec(depth=1000)


def _chunks(path: Path) -> list[tuple[int, int, int]]:
    """(start offset, end offset, messages) of each chunk of a complete file, in file order."""
    with path.open("rb") as stream:
        indexes = sorted(make_reader(stream).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    with path.open("rb") as stream:
        chunks = [r for r in StreamReader(stream, emit_chunks=True).records if isinstance(r, Chunk)]
    counts = [sum(isinstance(r, Message) for r in breakup_chunk(chunk)) for chunk in chunks]
    return [
        (i.chunk_start_offset, i.chunk_start_offset + i.chunk_length, n) for i, n in zip(indexes, counts, strict=True)
    ]


def test_a_file_cut_anywhere_recovers_every_complete_chunk(session, tmp_path: Path, rng):
    data = session.path.read_bytes()
    chunks = _chunks(session.path)
    ends = [end for _, end, _ in chunks]
    cuts = sorted({*rng.integers(0, len(data), 20).tolist(), ends[3], ends[3] - 1, ends[-1] + 10, len(data) - 1})
    for cut in cuts:
        truncated = tmp_path / "cut.mcap"
        truncated.write_bytes(data[:cut])
        target = tmp_path / "recovered.mcap"
        if cut < 8:  # not even the magic
            with pytest.raises(RecordingReadError, match="not an MCAP file"):
                recover(truncated, target, overwrite=True)
            assert not target.exists()
            continue
        report = recover(truncated, target, overwrite=True)
        expected = sum(n for _, end, n in chunks if end <= cut)
        assert report.messages == expected, cut
        assert _rosbags_count(target) == expected
        assert summarize(target).from_summary_section
        assert [n for _, _, n in _chunks(target)] == [n for _, end, n in chunks if end <= cut]  # as they were


def test_recovery_stops_at_a_damaged_chunk_and_refuses_to_destroy_anything(session, tmp_path: Path):
    chunks = _chunks(session.path)
    data = bytearray(session.path.read_bytes())
    data[chunks[5][1] - 20] ^= 0xFF  # inside the sixth chunk's compressed records
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data[: chunks[8][0]]))
    report = recover(damaged, tmp_path / "out.mcap")
    assert report.chunks == 5 and "broken record" in report.stopped
    with pytest.raises(RecordingError, match="exists; choose another output"):
        recover(damaged, tmp_path / "out.mcap")
    with pytest.raises(RecordingError, match="would destroy it"):
        recover(damaged, damaged, overwrite=True)
    with pytest.raises(RecordingError, match=r"cannot read .*missing\.mcap"):
        recover(tmp_path / "missing.mcap", tmp_path / "other.mcap")
    assert not (tmp_path / "other.mcap").exists()


@pytest.mark.parametrize(
    "content", [b"not an mcap file at all" * 10, b"\x89MCAP0\r\n", b"\x89MCAP0\r\n" + b"\x00" * 40, b""]
)
@pytest.mark.parametrize(
    "command",
    [["info"], ["analyze"], ["estimate", "-o", "out.csv"], ["recover", "-o", "out.mcap"],
     ["calibrate", "--output", "out.yaml"], ["replay"]],
)  # fmt: skip
def test_each_command_reading_a_recording_says_a_file_is_not_mcap(tmp_path, capsys, monkeypatch, command, content):
    from osor_cli.main import main

    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(content)
    monkeypatch.chdir(tmp_path)
    assert main([command[0], str(garbage), *command[1:]]) != 0
    assert "garbage.mcap: not an MCAP file" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["garbage.mcap"]  # nothing written

"""Recording, recovery, reading back and replay at and beyond the hand's rates, in one run.

Sections (``--sections``):

* ``record``: a publisher process sends 15 topics at 1 kHz each (the driver's joint states,
  chamber pressures and 13 IMUs at its full telemetry rate, as CDR bytes, in 5-ms bursts) to
  ``osor-recorder`` in a process of its own, for ``--record-seconds``. Counted: messages published
  and messages in the file per topic, and the recorder process's CPU per wall second
  (/proc/PID/stat) while the publisher runs.
* ``kill``: the same, with the recorder killed (SIGKILL) 10 s into publishing; then
  ``osor_record.recover``: how many seconds of joint states come back.
* ``info``: the topic summary of the ``record`` file from its summary section (``osor info``),
  against counting its messages with mcap's reader (what a reader without the summary must do).
* ``decode``: that file's joint states and chamber pressures as numpy arrays (``read_channels`` +
  ``decode``), against rosbags' and mcap_ros2's deserialisers on the same messages, in messages/s.
* ``analyze``: a one-joint analysis (topics, pressure-angle curves, step responses, tracking) of
  10-minute recordings: 30-s simulated sessions (seeded; the driver's core on the simulated
  firmware, in simulated time) at the graph's default rates (what ``osor up --record`` writes) and
  at 1 kHz on every topic, each repeated 20 times with its stamps shifted; re-estimation of that
  joint timed apart, on the 30-s session at 1 kHz.
* ``replay``: ``osor replay`` of the 30-s session at the default rates (950 messages/s), received
  by this process: every message, and the error of its receive time (DDS's) relative to the
  recording's timing (receive - log time, minus their median), at rate 1.

Prints Markdown for docs/BENCHMARKS.md.

    .venv/bin/python bench/bench_recording.py [--record-seconds 600] [--sections record kill info decode analyze replay]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import rclpy
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import QoSProfile
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64MultiArray

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from tests.recordings import SessionRecording, record_session

from osor_actuator import load_hand_model, load_hysteresis
from osor_analysis.analysis import AnalysisInputs, analyze
from osor_estimator import JointFrames
from osor_kinematics import load_hand_kinematics
from osor_msgs_py.cdr import ChamberArrayCdr, ImuCdr, JointStateCdr
from osor_msgs_py.layout import IMU_NAMES, JOINT_NAMES
from osor_msgs_py.names import CHAMBER_PRESSURES_TOPIC, IMU_TOPICS, JOINT_STATES_TOPIC, TOPIC_TYPES, qualified
from osor_msgs_py.qos import STATE_QOS
from osor_record.channels import read_channels, read_log_times
from osor_record.decode import decode_arrays, decode_joint_states
from osor_record.recording import Recording, RecordingSettings
from osor_record.recover import recover
from osor_record.replay import parse_offered_qos
from osor_record.ros_types import message_class
from osor_record.summary import summarize
from osor_record.writer import QosSpec
from osor_sim.settings import load_sim_settings

ROOT = Path(__file__).resolve().parents[1]
SECTIONS = ("record", "kill", "info", "decode", "analyze", "replay")
RATE_HZ = 1000
BURST = 5  # messages per topic per wake-up of the publisher
JOINTS = qualified(JOINT_STATES_TOPIC)
PRESSURES = qualified(CHAMBER_PRESSURES_TOPIC)
TOPICS = (JOINTS, PRESSURES, *(qualified(t) for t in IMU_TOPICS))
CLK_TCK = os.sysconf("SC_CLK_TCK")
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(40 + os.getpid() % 20))


# -- the publisher process --


def publish(seconds: float) -> None:
    """15 topics at RATE_HZ for ``seconds`` once the recorder subscribes; prints the counts as JSON."""

    rclpy.init()
    node = rclpy.create_node("bench_publisher")
    joints = node.create_publisher(message_class("sensor_msgs/msg/JointState"), JOINTS, STATE_QOS)
    pressures = node.create_publisher(Float64MultiArray, PRESSURES, STATE_QOS)
    imu_type = message_class("sensor_msgs/msg/Imu")
    imus = [node.create_publisher(imu_type, qualified(t), STATE_QOS) for t in IMU_TOPICS]
    publishers = [joints, pressures, *imus]
    deadline = time.monotonic() + 30.0
    while min(p.get_subscription_count() for p in publishers) == 0:
        assert time.monotonic() < deadline, "the recorder never subscribed"
        time.sleep(0.05)
    rng = np.random.default_rng(1)
    angle, pressure = rng.uniform(0, 1, 12), rng.uniform(0, 1e5, 12)
    accel, gyro = rng.normal(0, 1, 3), rng.normal(0, 1, 3)
    joint_cdr, chamber_cdr, imu_cdr = JointStateCdr(), ChamberArrayCdr(), [ImuCdr(n) for n in IMU_NAMES]
    print("publishing", flush=True)
    sent = 0
    start = time.monotonic()
    while sent < seconds * RATE_HZ:
        for _ in range(BURST):
            stamp_ns = time.time_ns()
            joints.publish(joint_cdr.encode(stamp_ns, angle, angle))
            pressures.publish(chamber_cdr.encode(pressure))
            for publisher, cdr in zip(imus, imu_cdr, strict=True):
                publisher.publish(cdr.encode(stamp_ns, accel, gyro))
            sent += 1
        delay = start + sent / RATE_HZ - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    for publisher in publishers:
        publisher.wait_for_all_acked()
    print(json.dumps({"sent_per_topic": sent, "seconds": time.monotonic() - start}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


# -- helpers --


def cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLK_TCK  # utime + stime


def best_s(function, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - start)
    return best


def start_recorder(path: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "osor_record.node", "--ros-args", "-p", f"path:={path}"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def start_publisher(seconds: float) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, __file__, "--publish", str(seconds)], stdout=subprocess.PIPE, text=True)


# -- sections --


def section_record(folder: Path, seconds: float) -> tuple[list[str], Path]:

    path = folder / "record.mcap"
    recorder = start_recorder(path)
    publisher = start_publisher(seconds)
    assert publisher.stdout.readline().strip() == "publishing"
    cpu_start, wall_start = cpu_s(recorder.pid), time.monotonic()
    result = json.loads(publisher.stdout.readline())
    recorder_cpu = (cpu_s(recorder.pid) - cpu_start) / (time.monotonic() - wall_start)
    publisher.wait()
    time.sleep(2.0)  # the recorder drains what DDS has delivered but it has not written yet
    recorder.send_signal(signal.SIGINT)
    assert recorder.wait(60) == 0, recorder.stderr.read()
    counts = {row.topic: row.message_count for row in summarize(path)}
    sent = result["sent_per_topic"]
    lost = {topic: sent - counts.get(topic, 0) for topic in TOPICS}
    size_mb = path.stat().st_size / 1e6
    lines = [
        f"### Recording 15 topics at {RATE_HZ} Hz for {result['seconds']:.0f} s",
        "",
        "| messages published | in the file | lost | worst topic's loss | recorder CPU (cores) | file |",
        "|---:|---:|---:|---|---:|---:|",
        f"| {sent * len(TOPICS)} | {sum(counts.get(t, 0) for t in TOPICS)} | {sum(lost.values())} | "
        f"{max(lost.values())} | {recorder_cpu:.2f} | {size_mb:.0f} MB |",
        "",
    ]
    return lines, path


def section_kill(folder: Path) -> list[str]:

    path = folder / "killed.mcap"
    recorder = start_recorder(path)
    publisher = start_publisher(30.0)
    assert publisher.stdout.readline().strip() == "publishing"
    time.sleep(10.0)
    recorder.kill()
    recorder.wait()
    publisher.kill()
    publisher.wait()
    recovered = folder / "recovered.mcap"
    start = time.perf_counter()
    report = recover(path, recovered)
    recover_s = time.perf_counter() - start
    times = read_channels(recovered, [JOINTS])[JOINTS].log_time_ns
    span_s = (times[-1] - times[0]) * 1e-9
    return [
        "### SIGKILL 10 s into a recording at 15 kHz, then `osor recover`",
        "",
        "| file left | joint states recovered | seconds of them | recovery time |",
        "|---:|---:|---:|---:|",
        f"| {path.stat().st_size / 1e6:.1f} MB | {times.size} | {span_s:.2f} s | {recover_s:.2f} s |",
        "",
        f"`osor recover` copied {report.messages} messages in {report.chunks} complete chunks; {report.stopped}.",
        "",
    ]


def section_info(path: Path) -> list[str]:

    summary_s = best_s(lambda: list(summarize(path)))

    def count() -> int:
        with path.open("rb") as stream:
            return sum(1 for _ in make_reader(stream).iter_messages())

    start = time.perf_counter()
    messages = count()
    count_s = time.perf_counter() - start
    return [
        f"### `osor info` on that file ({path.stat().st_size / 1e6:.0f} MB, {messages} messages)",
        "",
        "| from the summary section | counting with mcap's reader | ratio |",
        "|---:|---:|---:|",
        f"| {summary_s * 1e3:.1f} ms | {count_s:.2f} s | {count_s / summary_s:.0f}× |",
        "",
    ]


def section_decode(path: Path, reference_messages: int = 50_000) -> list[str]:

    rows = []
    for topic, decode in ((JOINTS, decode_joint_states), (PRESSURES, decode_arrays)):
        start = time.perf_counter()
        decoded = decode(read_channels(path, [topic])[topic])
        ours_s = time.perf_counter() - start
        count = len(decoded.stamp_ns) if hasattr(decoded, "stamp_ns") else len(decoded)

        def rosbags_rate(topic=topic) -> float:
            with AnyReader([path]) as reader:
                connections = [c for c in reader.connections if c.topic == topic]
                start = time.perf_counter()
                for n, (connection, _, raw) in enumerate(reader.messages(connections=connections)):
                    reader.deserialize(raw, connection.msgtype)
                    if n + 1 == reference_messages:
                        break
                return (n + 1) / (time.perf_counter() - start)

        def mcap_ros2_rate(topic=topic) -> float:
            with path.open("rb") as stream:
                reader = make_reader(stream, decoder_factories=[DecoderFactory()])
                start = time.perf_counter()
                for n, _ in enumerate(reader.iter_decoded_messages(topics=[topic])):
                    if n + 1 == reference_messages:
                        break
                return (n + 1) / (time.perf_counter() - start)

        ours = count / ours_s
        theirs_rosbags, theirs_mcap = rosbags_rate(), mcap_ros2_rate()
        rows.append(
            f"| {topic} | {count} | {ours / 1e3:.0f}k | {theirs_rosbags / 1e3:.1f}k | {theirs_mcap / 1e3:.1f}k | "
            f"{ours / max(theirs_rosbags, theirs_mcap):.0f}× |"
        )
    return [
        "### Decoding a channel to numpy, messages/s (file read included)",
        "",
        f"References over the first {reference_messages} messages of the same channel.",
        "",
        "| channel | messages | `read_channels` + `decode` | rosbags | mcap_ros2 | against the faster reference |",
        "|---|---:|---:|---:|---:|---:|",
        *rows,
        "",
    ]


def simulated_session(path: Path, seconds: float, every: dict[str, int] | None):

    script = tuple((0.5 + 2.5 * k, np.full(12, level)) for k, level in enumerate([60e3, 120e3, 0, -30e3, 90e3] * 3))
    script = tuple(step for step in script if step[0] < seconds - 1.0)
    return record_session(
        path, load_sim_settings(), load_hand_kinematics(), seconds=seconds, script=script, every=every
    )


def tiled(source: Path, target: Path, copies: int) -> int:
    """``source`` repeated ``copies`` times, log times and header stamps shifted by its length."""

    with source.open("rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        messages = [(summary.channels[m.channel_id].topic, m.log_time, m.data) for _, _, m in reader.iter_messages()]
    first, last = messages[0][1], messages[-1][1]
    period_ns = last - first + 1_000_000
    recording = Recording(RecordingSettings(path=target))
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        offered = parse_offered_qos(channel.metadata.get("offered_qos_profiles", "")) or [QosSpec()]
        recording.add_topic(channel.topic, schema.name, offered)
    stamped = {JOINTS} | {qualified(t) for t in IMU_TOPICS}
    written = 0
    for copy in range(copies):
        shift = copy * period_ns
        for topic, log_ns, original in messages:
            data = original
            if topic in stamped:  # builtin_interfaces/Time right after the 4-byte CDR header
                sec, nanosec = divmod(
                    int.from_bytes(data[4:8], "little", signed=True) * 10**9
                    + int.from_bytes(data[8:12], "little")
                    + shift,
                    10**9,
                )
                data = data[:4] + sec.to_bytes(4, "little", signed=True) + nanosec.to_bytes(4, "little") + data[12:]
            recording.write(topic, data, log_ns + shift)
            written += 1
        recording.tick(last + shift)
    recording.close()
    return written


def section_analyze(folder: Path, sessions: dict[str, SessionRecording]) -> list[str]:
    """One joint's analysis of each session repeated to 10 minutes; re-estimation on 30 s."""
    inputs = AnalysisInputs(load_hand_model(), load_hysteresis(), JointFrames.from_kinematics(load_hand_kinematics()))
    parts = ("topics", "curves", "steps", "tracking")
    joint = ["index_proximal"]
    rows = []
    for label, session in sessions.items():
        ten_minutes = folder / f"{session.path.stem}_10min.mcap"
        messages = tiled(session.path, ten_minutes, 20)
        start = time.perf_counter()
        result = analyze(ten_minutes, inputs, namespace="/osor", joints=joint, parts=parts)
        analysis_s = time.perf_counter() - start
        rows.append(
            f"| 10 min, {label} ({ten_minutes.stat().st_size / 1e6:.0f} MB) | {messages} | {', '.join(parts)} | "
            f"{result.messages_decoded} | {result.read_seconds:.2f} s | {analysis_s:.2f} s |"
        )
        ten_minutes.unlink()
    session = sessions["every topic at 1 kHz"]
    start = time.perf_counter()
    reestimation = analyze(session.path, inputs, namespace="/osor", joints=joint, parts=("reestimate",))
    reestimate_s = time.perf_counter() - start
    index = JOINT_NAMES.index(joint[0])
    rms = None if reestimation.reestimation is None else reestimation.reestimation.rms_rad[index]
    rms_text = "—" if rms is None else f"{np.rad2deg(rms):.2f}°"
    rows.append(
        f"| 30 s, every topic at 1 kHz | {sum(session.messages.values())} | reestimate (RMS against the "
        f"recorded angles {rms_text}) | {reestimation.messages_decoded} | {reestimation.read_seconds:.2f} s | "
        f"{reestimate_s:.2f} s |"
    )
    return [
        "### Analysis of one joint (index_proximal)",
        "",
        "| recording | messages | analyses | decoded | reading and decoding | total |",
        "|---|---:|---|---:|---:|---:|",
        *rows,
        "",
    ]


def section_replay(session_path: Path) -> list[str]:
    """Arrival times are DDS's receive times (taken from never-spun subscriptions), so the
    subscriber's own scheduling does not count against the player."""
    recorded = read_log_times(session_path)
    rclpy.init()
    node = rclpy.create_node("bench_replay_subscriber")
    relative = {qualified(t): t for t in TOPIC_TYPES}
    depth = QoSProfile(depth=1000, reliability=STATE_QOS.reliability)
    subscriptions = {
        topic: node.create_subscription(
            message_class(TOPIC_TYPES[relative[topic]]), topic, lambda _raw: None, depth, raw=True
        )
        for topic in TOPICS
    }
    arrivals: dict[str, list[int]] = {topic: [] for topic in TOPICS}

    def take_all() -> None:
        for topic, subscription in subscriptions.items():
            with subscription.handle:
                while (taken := subscription.handle.take_message(subscription.msg_type, True)) is not None:
                    arrivals[topic].append(taken[1]["received_timestamp"])

    player = subprocess.Popen(
        [sys.executable, "-m", "osor_cli.main", "replay", str(session_path), "--wait-for", JOINTS],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    expected = sum(recorded[t].size for t in TOPICS)
    deadline = time.monotonic() + 120.0
    while (player.poll() is None or sum(map(len, arrivals.values())) < expected) and time.monotonic() < deadline:
        take_all()
        time.sleep(0.005)
    output = player.communicate()[0]
    node.destroy_node()
    rclpy.shutdown()
    errors, received = [], 0
    for topic in TOPICS:
        got = np.array(arrivals[topic], dtype=np.int64)
        received += got.size
        if got.size == recorded[topic].size:
            errors.append(got - recorded[topic])
    offsets = np.concatenate(errors) if errors else np.zeros(1)
    deviation_ms = np.abs(offsets - np.median(offsets)) / 1e6
    return [
        "### `osor replay` at rate 1, 30 s at the graph's default rates",
        "",
        "| messages recorded | received | received against the recording's timing: p50 | p99 | max |",
        "|---:|---:|---:|---:|---:|",
        f"| {expected} | {received} | {np.percentile(deviation_ms, 50):.2f} ms | "
        f"{np.percentile(deviation_ms, 99):.2f} ms | {deviation_ms.max():.2f} ms |",
        "",
        *([f"Player output: {output.strip()}", ""] if received != expected else []),
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record-seconds", type=float, default=600.0)
    parser.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS))
    parser.add_argument("--publish", type=float, help=argparse.SUPPRESS)  # the publisher process
    args = parser.parse_args()
    if args.publish is not None:
        publish(args.publish)
        return
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=False
    )
    print(
        f"Measured {time.strftime('%Y-%m-%d')} at commit {commit.stdout.strip() or 'unknown'} on {platform.machine()}, "
        f"{os.cpu_count()} cores, Python {platform.python_version()}.\n"
    )
    folder = Path(tempfile.mkdtemp(prefix="bench_recording_"))
    try:
        recorded = None
        if {"record", "info", "decode"} & set(args.sections):
            lines, recorded = section_record(folder, args.record_seconds)
            print("\n".join(lines), flush=True)
        if "kill" in args.sections:
            print("\n".join(section_kill(folder)), flush=True)
        if "info" in args.sections:
            print("\n".join(section_info(recorded)), flush=True)
        if "decode" in args.sections:
            print("\n".join(section_decode(recorded)), flush=True)
        sessions = {}
        if {"analyze", "replay"} & set(args.sections):
            sessions["the graph's default rates"] = simulated_session(folder / "default_rates.mcap", 30.0, None)
        if "analyze" in args.sections:
            full_rate = {"joints": 1, "pressures": 1, "imus": 1}
            sessions["every topic at 1 kHz"] = simulated_session(folder / "full_rate.mcap", 30.0, full_rate)
            print("\n".join(section_analyze(folder, sessions)), flush=True)
        if "replay" in args.sections:
            print("\n".join(section_replay(sessions["the graph's default rates"].path)), flush=True)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()

"""Replay: which files, topics and QoS (no ROS), then real DDS: every message, in order, latched
topics latched, /clock, and the command line."""

import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_sensor_data
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from osor_record.channels import read_channels
from osor_record.decode import decode_joint_states
from osor_record.replay import (
    REPLAY_MIN_DEPTH,
    ReplaySettings,
    Schedule,
    messages,
    parse_offered_qos,
    recording_files,
    replay_qos,
    replay_topics,
)
from osor_record.scan import RecordingReadError
from osor_record.writer import QosSpec, qos_yaml

from .domains import REPLAY, worker_domain
from .recordings import record_session
from .rosutil import spin_until, user_node

SCRIPT = ((0.2, np.full(12, 50e3)), (1.2, np.full(12, 20e3)))
JOINTS = "/osor/joint_states"
SETPOINTS = "/osor/pressure_setpoints"
REPO = Path(__file__).resolve().parents[1]


#: One worker runs this module, so its recorded session is made once, not on every worker.
pytestmark = pytest.mark.xdist_group("replay_session")


@pytest.fixture(scope="module")
def session(tmp_path_factory, sim_settings, kinematics):
    return record_session(
        tmp_path_factory.mktemp("replay") / "s.mcap", sim_settings, kinematics, seconds=2.0, script=SCRIPT
    )


@pytest.fixture
def domain() -> int:
    """A domain of its own, apart from the other tests' ones."""
    return worker_domain(REPLAY)


def test_files_of_a_recording_a_bag_folder_or_a_folder_of_files(tmp_path: Path, session):
    assert recording_files(session.path) == [session.path]
    bag = tmp_path / "bag"
    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.add_connection(JOINTS, "sensor_msgs/msg/JointState", typestore=typestore)
    (listed,) = recording_files(bag)
    assert listed.parent == bag and listed.suffix == ".mcap"
    loose = tmp_path / "loose"
    loose.mkdir()
    (loose / "b.mcap").write_bytes(session.path.read_bytes())
    (loose / "a.mcap").write_bytes(session.path.read_bytes())
    assert [p.name for p in recording_files(loose)] == ["a.mcap", "b.mcap"]
    with pytest.raises(RecordingReadError, match="no such file or folder"):
        recording_files(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(RecordingReadError, match=r"a folder with no \.mcap file"):
        recording_files(tmp_path / "empty")


def test_qos_is_read_in_both_of_rosbag2s_spellings():
    latched = QosSpec(depth=1, durability="transient_local")
    assert parse_offered_qos(qos_yaml([latched])) == [latched]
    numeric = "- history: 1\n  depth: 5\n  reliability: 2\n  durability: 1\n"  # rosbag2 before Jazzy
    assert parse_offered_qos(numeric) == [QosSpec(depth=5, reliability="best_effort", durability="transient_local")]
    assert parse_offered_qos("not: [valid") == [] and parse_offered_qos("") == []
    assert replay_qos([latched]).durability == "transient_local"
    assert replay_qos([latched, QosSpec()]).durability == "volatile"
    assert replay_qos([QosSpec(reliability="best_effort"), QosSpec()]).reliability == "reliable"
    assert replay_qos([]) == QosSpec(depth=REPLAY_MIN_DEPTH)  # a late-matching subscriber misses nothing
    assert replay_qos([latched]).depth == 1


def test_topics_are_filtered_and_remapped_and_keep_their_recorded_qos(session):
    settings = ReplaySettings(include=("/osor/*",), exclude=("/osor/imu/*",), remap={JOINTS: "/replayed/joints"})
    topics = {t.recorded: t for t in replay_topics([session.path], settings)}
    assert set(topics) == {JOINTS, "/osor/chamber_pressures", SETPOINTS}
    assert topics[JOINTS].published == "/replayed/joints"
    assert topics[JOINTS].messages == session.messages[JOINTS]
    assert topics[SETPOINTS].qos.durability == "transient_local"
    with pytest.raises(ValueError, match="rate must be > 0"):
        ReplaySettings(rate=0.0)


def test_a_file_cut_short_is_read_in_log_time_order_as_far_as_it_is_whole(tmp_path: Path, session):
    """Without a summary the chunks (one per topic, overlapping in time) are merged by log time."""
    data = session.path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) * 2 // 3])
    topics = {JOINTS, "/osor/chamber_pressures"}
    read = list(messages([cut], topics, None))
    times = [log_time for log_time, _, _ in read]
    assert times == sorted(times) and {topic for _, topic, _ in read} == topics
    whole = list(messages([session.path], topics, None))
    assert len(read) > len(whole) // 2 and set(read) <= set(whole)


def test_the_schedule_maps_recording_time_to_wall_time_and_back():
    schedule = Schedule(ReplaySettings(rate=2.0), wall_start_s=100.0, log_start_ns=5_000_000_000)
    assert schedule.wall_s(7_000_000_000) == pytest.approx(101.0)  # 2 s of recording at twice the speed
    assert schedule.wall_s(7_000_000_000, pass_offset_s=10.0) == pytest.approx(111.0)
    assert schedule.log_ns(101.0) == 7_000_000_000


@pytest.mark.realtime(hand=False)
def test_every_message_is_replayed_in_order_with_latched_topics_latched_and_a_clock(session, domain, monkeypatch):
    import rclpy
    from rclpy.context import Context

    from osor_record.player import Player

    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    recorded = decode_joint_states(read_channels(session.path, [JOINTS])[JOINTS]).stamp_ns.tolist()
    context = Context()
    rclpy.init(context=context)
    player_node = rclpy.create_node("replay_under_test", context=context)
    try:
        player = Player(
            player_node, [session.path], ReplaySettings(rate=2.0, include=(JOINTS, SETPOINTS)), clock_hz=50.0
        )
        with user_node("replay_user") as (executor, node):
            stamps: list[int] = []
            clock: list[int] = []
            node.create_subscription(
                JointState, JOINTS, lambda m: stamps.append(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec), 1000
            )
            node.create_subscription(
                Clock, "/clock", lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec), qos_profile_sensor_data
            )
            matched = lambda: (  # noqa: E731
                player.subscribers(JOINTS) > 0
                and player_node.count_subscribers("/clock") > 0
                and node.count_publishers(JOINTS) > 0
            )
            assert spin_until(executor, matched, 10.0)
            stop = threading.Event()
            outcome = {}
            playing = threading.Thread(target=lambda: outcome.setdefault("result", player.run(stop)))
            playing.start()
            done = spin_until(executor, lambda: not playing.is_alive() and len(stamps) >= len(recorded), 20.0)
            assert done, (len(stamps), len(recorded), playing.is_alive(), outcome)
            playing.join()
            assert stamps == recorded  # every one, in order
            assert outcome["result"].published == len(recorded) + session.messages[SETPOINTS]
            assert len(clock) > 20 and clock == sorted(clock)
            late: list[Float64MultiArray] = []
            latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)
            node.create_subscription(Float64MultiArray, SETPOINTS, late.append, latched)
            assert spin_until(executor, lambda: bool(late), 10.0)  # the last setpoints, after the end
            assert list(late[-1].data) == pytest.approx([20e3] * 12)
    finally:
        player_node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.mark.realtime(hand=False)
def test_the_command_line_waits_for_a_subscriber_and_remaps(session, domain, monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain + 1))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain + 1), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with user_node("replay_cli_user") as (executor, node):
        got: list[JointState] = []
        node.create_subscription(JointState, "/replayed/joint_states", got.append, 1000)
        process = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "osor_cli.main",
                "replay",
                str(session.path),
                "--rate",
                "2",
                "--topics",
                JOINTS,
                "--remap",
                f"{JOINTS}:=/replayed/joint_states",
                "--wait-for",
                "/replayed/joint_states",
            ],
            cwd=REPO,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        try:
            assert spin_until(executor, lambda: process.poll() is not None, 60.0)
            spin_until(executor, lambda: len(got) >= session.messages[JOINTS], 5.0)
        finally:
            process.kill()
        output = process.stdout.read()
        assert process.returncode == 0, output
        assert len(got) == session.messages[JOINTS]
        assert f"published {session.messages[JOINTS]} messages in 1 passes" in output
    bad = subprocess.run(  # noqa: PLW1510 (the exit status is the point)
        [sys.executable, "-m", "osor_cli.main", "replay", str(session.path), "--wait-for", "/nothing"],
        cwd=REPO,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode == 2 and "not a topic this replay publishes" in bad.stderr

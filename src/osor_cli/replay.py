"""``osor replay``: republish a recording with its timing.

osor replay run.mcap                          every topic, at the recorded pace, once
osor replay run.mcap --rate 0.5 --start 10    half speed, from 10 s in
osor replay bag_folder --loop --clock 100     a rosbag2 bag, over and over, with /clock at 100 Hz
osor replay run.mcap --topics '/osor/imu/*' --remap /osor/joint_states:=/recorded/joint_states
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

WAIT_REPORT_S = 2.0  # say what the replay waits for if it is still waiting after this long


def _remap(text: str) -> tuple[str, str]:
    source, separator, target = text.partition(":=")
    if not separator or not source.startswith("/") or not target.startswith("/"):
        raise argparse.ArgumentTypeError(f"{text!r}: expected /recorded/name:=/published/name")
    return source, target


def _rate(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text}: must be > 0")
    return value


def add_command(commands: argparse._SubParsersAction) -> None:
    replay = commands.add_parser("replay", help="republish a recording (MCAP file or rosbag2 folder) with its timing")
    replay.add_argument("path", type=Path, help="an MCAP file, or a rosbag2 bag folder of MCAP files")
    replay.add_argument("--rate", type=_rate, default=1.0, help="playback speed (default 1: as recorded)")
    replay.add_argument("--start", type=float, default=0.0, metavar="SECONDS", help="skip this much of the recording")
    replay.add_argument("--loop", action="store_true", help="start over at the end, until Ctrl-C")
    replay.add_argument(
        "--topics", nargs="+", default=["*"], metavar="PATTERN", help="recorded topics to publish (default all)"
    )
    replay.add_argument("--exclude", nargs="+", default=[], metavar="PATTERN", help="recorded topics not to publish")
    replay.add_argument(
        "--remap",
        type=_remap,
        action="append",
        default=[],
        metavar="FROM:=TO",
        help="publish a topic under another name",
    )
    replay.add_argument(
        "--clock", type=_rate, nargs="?", const=100.0, metavar="HZ", help="publish /clock at HZ (default 100)"
    )
    replay.add_argument(
        "--wait-for",
        action="append",
        default=[],
        metavar="TOPIC",
        help="start once this (published) topic has a subscriber",
    )


def run_replay(args: argparse.Namespace) -> int:
    from osor_record.replay import ReplaySettings, recording_files, replay_topics
    from osor_record.scan import RecordingReadError

    try:
        settings = ReplaySettings(
            rate=args.rate,
            start_s=args.start,
            loop=args.loop,
            include=tuple(args.topics),
            exclude=tuple(args.exclude),
            remap=dict(args.remap),
        )
        files = recording_files(args.path)
        published = {t.published for t in replay_topics(files, settings)}
    except (ValueError, RecordingReadError) as error:
        print(f"osor replay: {error}", file=sys.stderr)
        return 2
    missing = [t for t in args.wait_for if t not in published]
    if missing:
        print(f"osor replay: --wait-for {missing[0]}: not a topic this replay publishes", file=sys.stderr)
        return 2
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from osor_record.player import Player

    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("osor_replay")
    try:
        player = Player(
            node,
            files,
            settings,
            clock_hz=args.clock or 0.0,
            warn=lambda text: print(f"osor replay: {text}", file=sys.stderr),
        )
        if not _wait_for_subscribers(player, args.wait_for, stop):
            return 1
        print(
            f"replaying {len(player.topics)} topics of {', '.join(str(f) for f in files)} at rate {settings.rate}",
            file=sys.stderr,
        )
        try:
            result = player.run(stop)
        except RecordingReadError as error:
            print(f"osor replay: {error}", file=sys.stderr)
            return 1
        print(
            f"published {result.published} messages in {result.passes} passes; lateness p50 "
            f"{result.lateness_percentile_ms(50):.2f} ms, p99 {result.lateness_percentile_ms(99):.2f} ms",
            file=sys.stderr,
        )
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _wait_for_subscribers(player, topics: list[str], stop: threading.Event) -> bool:
    """Wait, by condition, until every one of ``topics`` has a subscriber; False if stopped first."""
    waited_s, reported = 0.0, False
    while not stop.is_set():
        waiting = [t for t in topics if player.subscribers(t) == 0]
        if not waiting:
            return True
        if waited_s >= WAIT_REPORT_S and not reported:
            print(f"osor replay: waiting for a subscriber of {', '.join(waiting)}", file=sys.stderr)
            reported = True
        stop.wait(0.02)
        waited_s += 0.02
    return False

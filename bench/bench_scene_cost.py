"""CPU of the whole graph against what the hand does: idle, idle at the full telemetry rate, a
two-finger pinch, and the full hand cycling gestures.

Each case starts ``osor up`` (simulated hand, driver, gestures: every process of it counted, from
/proc, per wall second) and measures it over a window once it has run a warm-up. *Idle* is the
default graph with no command; *idle, full rate* is the same with the driver asking for no idle
telemetry (``idle_telemetry_rate_hz: 0``); *pinch* is ``--scene pinch`` holding its gesture,
called once during the warm-up; *cycling* is the default graph while this process calls the number
gestures 0-9, fist and open one after the other (the reference, measured in the same run). Each
call answers when its move has settled. This process's own CPU is not counted. Prints Markdown.

    .venv/bin/python bench/bench_scene_cost.py [--window 15] [--warmup 8]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", "58")

import rclpy
import yaml
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger

from osor_config.loader import config_dir
from osor_config.scenes import load_scene
from osor_msgs_py.names import DEFAULT_NAMESPACE, gesture_service

CYCLE = [f"number_{n}" for n in range(10)] + ["fist", "open"]
CLOCK_TICKS_PER_S = os.sysconf("SC_CLK_TCK")


def tree_cpu_s(root: int) -> float:
    """User and system CPU seconds of ``root`` and every process below it, so far."""
    children: dict[int, list[int]] = {}
    own: dict[int, int] = {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        own[int(entry)] = int(fields[11]) + int(fields[12])
        children.setdefault(int(fields[1]), []).append(int(entry))
    total, todo = 0, [root]
    while todo:
        pid = todo.pop()
        total += own.get(pid, 0)
        todo += children.get(pid, [])
    return total / CLOCK_TICKS_PER_S


def graph_cores(arguments: list[str], warmup_s: float, window_s: float, cycle: list[str]) -> float:
    """Cores used by one ``osor up`` over ``window_s`` after ``warmup_s``, calling the gestures of
    ``cycle`` in turn meanwhile."""
    command = [sys.executable, "-m", "osor_cli.main", "up", *arguments]
    graph = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    stop = threading.Event()
    caller = threading.Thread(target=_call_gestures, args=(stop, cycle), daemon=True) if cycle else None
    try:
        if caller is not None:
            caller.start()
        time.sleep(warmup_s)
        start_cpu_s, start_s = tree_cpu_s(graph.pid), time.monotonic()
        time.sleep(window_s)
        return (tree_cpu_s(graph.pid) - start_cpu_s) / (time.monotonic() - start_s)
    finally:
        stop.set()
        if caller is not None:
            caller.join(30)
        os.killpg(graph.pid, signal.SIGINT)
        graph.wait(30)


def _call_gestures(stop: threading.Event, cycle: list[str]) -> None:
    node = rclpy.create_node("bench_scene_cost", namespace=DEFAULT_NAMESPACE)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    clients = {name: node.create_client(Trigger, gesture_service(name)) for name in cycle}
    try:
        while not stop.is_set() and not all(client.service_is_ready() for client in clients.values()):
            executor.spin_once(timeout_sec=0.1)
        calls = 0
        while not stop.is_set() and (len(cycle) > 1 or calls == 0):  # one gesture: called once, then held
            future = clients[cycle[calls % len(cycle)]].call_async(Trigger.Request())
            while not stop.is_set() and not future.done():
                executor.spin_once(timeout_sec=0.05)
            calls += 1
    finally:
        executor.shutdown()
        node.destroy_node()


def full_rate_params(directory: Path) -> Path:
    """The packaged nodes.yaml with the driver's idle telemetry turned off."""
    values = yaml.safe_load((config_dir() / "nodes.yaml").read_text())
    values["driver"]["ros__parameters"]["idle_telemetry_rate_hz"] = 0
    path = directory / "nodes_full_rate.yaml"
    path.write_text(yaml.safe_dump(values))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--window", type=float, default=15.0, help="seconds measured per case")
    parser.add_argument("--warmup", type=float, default=8.0, help="seconds before measuring")
    args = parser.parse_args()
    rclpy.init()
    try:
        with tempfile.TemporaryDirectory() as directory:
            full_rate = full_rate_params(Path(directory))
            pinch = load_scene("pinch")
            cases = {
                "idle": graph_cores([], args.warmup, args.window, []),
                "idle, full rate (idle_telemetry_rate_hz: 0)": graph_cores(
                    ["--params", str(full_rate)], args.warmup, args.window, []
                ),
                f"--scene pinch, holding {pinch.gesture}": graph_cores(
                    ["--scene", "pinch"], args.warmup, args.window, [pinch.gesture]
                ),
                "cycling gestures": graph_cores([], args.warmup, args.window, CYCLE),
            }
    finally:
        rclpy.shutdown()
    cycling = cases["cycling gestures"]
    print("| graph | cores | of cycling gestures |")
    print("|---|---:|---:|")
    for name, cores in cases.items():
        print(f"| {name} | {cores:.3f} | {cores / cycling:.0%} |")


if __name__ == "__main__":
    main()

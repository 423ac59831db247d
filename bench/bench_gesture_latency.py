"""A gesture call to its first pressure command, through DDS, with the gesture node as ``osor up`` runs it.

The gesture node runs in ``osor up --nodes gestures`` (its own process, rclpy's EventsExecutor);
this process stands in for the driver (its latched state "accepting commands" and a subscription
to the pressure commands) and for a user calling gestures, alternately fist and open, on one
SingleThreadedExecutor. Measured: the time from the call to the first pressure command received
here, both on this process's clock. The reference in the same run: the same client's call of the
gesture list service, answered at once (a DDS round trip through the same node, with no planning
behind it). Prints Markdown.

    .venv/bin/python bench/bench_gesture_latency.py [--calls 200]
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import threading
import time

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", "57")

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rclpy.executors import SingleThreadedExecutor
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from osor_msgs_py.names import (
    DEFAULT_NAMESPACE,
    DRIVER_STATE_TOPIC,
    GESTURE_LIST_SERVICE,
    PRESSURE_COMMAND_TOPIC,
    gesture_service,
)
from osor_msgs_py.qos import COMMAND_QOS, LATCHED_QOS


def percentiles_ms(samples: list[float]) -> str:
    p50, p99 = np.percentile(np.array(samples) * 1e3, [50, 99])
    return f"{p50:.2f} ms | {p99:.2f} ms"


def measure(
    executor: SingleThreadedExecutor, clients: dict, listing, first_command: threading.Event, calls: int
) -> tuple[list[float], list[float]]:
    """Seconds from each gesture call to its first pressure command, and of each list round trip."""
    to_command, round_trip = [], []
    for call in range(calls):
        client = clients["fist" if call % 2 else "open"]
        first_command.clear()
        start = time.perf_counter()
        future = client.call_async(Trigger.Request())
        while not first_command.is_set():
            executor.spin_once(timeout_sec=0.001)
            if time.perf_counter() - start > 5.0:
                raise SystemExit(f"no pressure command after call {call}: {future.result()}")
        to_command.append(time.perf_counter() - start)
        until = time.perf_counter() + 0.05  # the next call supersedes this one, answered at once
        while time.perf_counter() < until:
            executor.spin_once(timeout_sec=0.005)
        start = time.perf_counter()
        listed = listing.call_async(Trigger.Request())
        while not listed.done():  # spun as the gesture call is, for a like reference
            executor.spin_once(timeout_sec=0.001)
            if time.perf_counter() - start > 5.0:
                raise SystemExit("the list service did not answer")
        round_trip.append(time.perf_counter() - start)
    return to_command, round_trip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--calls", type=int, default=200)
    args = parser.parse_args()
    graph = subprocess.Popen(
        [sys.executable, "-m", "osor_cli.main", "up", "--nodes", "gestures", "--duration", "600"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        process_group=0,
    )
    rclpy.init()
    try:
        stand_in = rclpy.create_node("driver", namespace=DEFAULT_NAMESPACE)
        state = stand_in.create_publisher(DiagnosticStatus, DRIVER_STATE_TOPIC, LATCHED_QOS)
        state.publish(DiagnosticStatus(message="accepting commands", values=[KeyValue(key="accepting", value="true")]))
        first_command = threading.Event()
        stand_in.create_subscription(
            Float64MultiArray, PRESSURE_COMMAND_TOPIC, lambda _m: first_command.set(), COMMAND_QOS
        )
        user = rclpy.create_node("bench_user", namespace=DEFAULT_NAMESPACE)
        executor = SingleThreadedExecutor()
        for node in (stand_in, user):
            executor.add_node(node)
        clients = {name: user.create_client(Trigger, gesture_service(name)) for name in ("fist", "open")}
        listing = user.create_client(Trigger, GESTURE_LIST_SERVICE)
        deadline = time.monotonic() + 60.0
        while not all(c.service_is_ready() for c in (*clients.values(), listing)) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        # The node refuses until it has seen the stand-in's latched state: wait for a real move.
        while time.monotonic() < deadline:
            answer = clients["open"].call_async(Trigger.Request())
            executor.spin_until_future_complete(answer, timeout_sec=10.0)
            if answer.done() and "refuses" not in answer.result().message:
                break
        to_command, round_trip = measure(executor, clients, listing, first_command, args.calls)
    finally:
        os.killpg(graph.pid, signal.SIGINT)
        graph.wait(timeout=30)
    print(f"{args.calls} calls, alternately fist and open; the gesture node in `osor up --nodes gestures`.\n")
    print("| | p50 | p99 |")
    print("|---|---:|---:|")
    print(f"| gesture call → first pressure command | {percentiles_ms(to_command)} |")
    print(f"| list service round trip (reference) | {percentiles_ms(round_trip)} |")
    executor.shutdown()
    rclpy.shutdown()


if __name__ == "__main__":
    main()

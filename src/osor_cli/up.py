"""``osor up``: the simulated hand (or a real port), then driver, gestures, recorder and demo on one executor.

Shutdown is always the same, whatever ends the run (Ctrl-C, SIGTERM, ``--duration``, end of the
demo): stop commanding (demo, gestures), vent every chamber and wait until the pressures read near
zero while the recorder still records, close the port, finalise the MCAP file, shut ROS down and
stop the simulator. Nodes run in this process on one executor: rclpy's experimental
EventsExecutor by default (in the driver benchmark it used 4-5 points less of a core than the
SingleThreadedExecutor and had the shortest latency tail; docs/BENCHMARKS.md), or the
SingleThreadedExecutor with ``--executor single``. The simulated hand runs as its own process so it
behaves like a device (and uses the other core).
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions

from osor_actuator import load_hand_model
from osor_config import config_dir, read_config
from osor_driver.link import LinkError
from osor_kinematics import load_hand_kinematics

from .sim import DEVICE_LINE_PREFIX

SIM_START_TIMEOUT_S = 15.0
FLUSH_S = 0.3


@dataclass(frozen=True)
class UpOptions:
    nodes: list[str]
    port: str | None
    demo: bool
    duration_s: float | None
    record: Path | None
    params: Path | None
    sim_link: Path | None
    executor: str = "events"  # or "single"


class SimulatorProcess:
    """``osor sim`` as a child process; the device path is read from its first line.

    It stands in for a device, so it does not share the graph's CPUs when the graph was given only
    some (``taskset -c 0 osor up``): a busy process on the driver's core is what lengthens its
    latency tail (docs/BENCHMARKS.md). Otherwise it inherits them, as any child does."""

    def __init__(self, link: Path | None) -> None:
        command = [sys.executable, "-m", "osor_cli.main", "sim"] + (["--link", str(link)] if link else [])
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, text=True)
        self._keep_off_the_graphs_cpus()
        self.device_path = self._read_device_path()

    def _keep_off_the_graphs_cpus(self) -> None:
        """Move the child to the CPUs this process was not given, if any. It is still starting
        Python and has no other thread yet, so all it will run inherits this."""
        others = set(range(os.cpu_count() or 1)) - os.sched_getaffinity(0)
        if others:
            with contextlib.suppress(OSError):  # CPUs a cpuset does not allow: stay on the inherited ones
                os.sched_setaffinity(self.process.pid, others)

    def _read_device_path(self) -> str:
        found: list[str] = []
        reader = threading.Thread(target=lambda: found.append(self.process.stdout.readline()), daemon=True)
        reader.start()
        reader.join(SIM_START_TIMEOUT_S)
        line = found[0] if found else ""
        if not line.startswith(DEVICE_LINE_PREFIX):
            self.stop()
            raise LinkError(f"the simulated hand did not start (first output: {line!r})")
        return line[len(DEVICE_LINE_PREFIX) :].strip()

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def _check_params_file(path: Path) -> None:
    """Reject an unreadable or malformed ros__parameters file before rcl parses it."""
    nodes = read_config(path)
    for node_name in nodes:
        entry = nodes.raw(node_name)
        if not isinstance(entry, dict) or not isinstance(entry.get("ros__parameters"), dict):
            raise nodes.error(node_name, "expected a 'ros__parameters' mapping")


def run_up(options: UpOptions) -> int:
    params = options.params or config_dir() / "nodes.yaml"
    _check_params_file(params)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    try:
        with contextlib.ExitStack() as cleanup:  # unwinds in reverse order, even when a step raises
            _run_graph(options, params, stop, cleanup)
    except (LinkError, ValueError) as error:
        print(f"osor up: {error}", file=sys.stderr)
        return 1
    return 0


def _run_graph(options: UpOptions, params: Path, stop: threading.Event, cleanup: contextlib.ExitStack) -> None:
    port = options.port
    if "driver" in options.nodes and port is None:
        simulator = SimulatorProcess(options.sim_link)
        cleanup.callback(simulator.stop)  # registered first, so it stops last: after the vent
        port = simulator.device_path
        print(f"osor up: simulated hand on {port}", flush=True)
    context = Context()
    rclpy.init(
        args=["--ros-args", "--params-file", str(params)],
        context=context,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    cleanup.callback(rclpy.try_shutdown, context=context)
    executor_class = EventsExecutor if options.executor == "events" else SingleThreadedExecutor
    executor = executor_class(context=context)
    cleanup.callback(executor.shutdown)
    nodes: dict[str, Node] = {}
    cleanup.callback(lambda: [node.destroy_node() for node in nodes.values()])
    cleanup.callback(_shut_down, executor, nodes)
    _create_nodes(options, port, context, nodes)
    for node in nodes.values():
        executor.add_node(node)
    _spin_until_done(executor, nodes, options, stop)


def _create_nodes(options: UpOptions, port: str | None, context: Context, nodes: dict[str, Node]) -> None:
    """Create the selected nodes into ``nodes`` one by one, so a failure leaves the others to clean up."""
    if "recorder" in options.nodes:
        from osor_record.node import RecorderNode

        assert options.record is not None
        nodes["recorder"] = RecorderNode(
            context=context, parameter_overrides=[Parameter("path", value=str(options.record))]
        )
    if "driver" in options.nodes:
        from osor_driver.node import DriverNode

        nodes["driver"] = DriverNode(
            load_hand_kinematics(), context=context, parameter_overrides=[Parameter("port", value=port)]
        )
    if "gestures" in options.nodes:
        from osor_gestures.library import load_gesture_library
        from osor_gestures.node import GestureNode

        nodes["gestures"] = GestureNode(load_gesture_library(), load_hand_model(), context=context)
    if "demo" in options.nodes:
        from osor_gestures.demo import DemoNode

        nodes["demo"] = DemoNode(context=context)


def _spin_until_done(executor: Executor, nodes: dict[str, Node], options: UpOptions, stop: threading.Event) -> None:
    start = time.monotonic()
    demo = nodes.get("demo")
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.05)
        if options.duration_s is not None and time.monotonic() - start >= options.duration_s:
            break
        if options.demo and demo is not None and demo.finished:
            break


def _shut_down(executor: Executor, nodes: dict[str, Node]) -> None:
    """Stop commanding, vent (recording it), close the port, finalise the recording."""
    for name in ("demo", "gestures"):
        if name in nodes and nodes[name] in executor.get_nodes():
            executor.remove_node(nodes[name])
    driver = nodes.get("driver")
    if driver is not None:
        vent_done = threading.Event()
        venting = threading.Thread(target=lambda: (driver.shutdown(), vent_done.set()), daemon=True)
        venting.start()
        while not vent_done.is_set():
            executor.spin_once(timeout_sec=0.02)
    flush_until = time.monotonic() + FLUSH_S
    while time.monotonic() < flush_until:
        executor.spin_once(timeout_sec=0.02)
    recorder = nodes.get("recorder")
    if recorder is not None:
        recorder.close()

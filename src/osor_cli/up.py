"""``osor up``: the simulated hand (or a real port), the driver, and gestures, recorder and demo.

Processes. The simulated hand runs as its own process so it behaves like a device. The driver runs
in a process of its own whenever other nodes run too (``osor up --nodes driver`` as a child), so
nothing else shares its interpreter lock: in the driver benchmark the gesture node in the driver's
process lengthened its latency tail (docs/BENCHMARKS.md). The driver's process runs SCHED_FIFO at
``--realtime-priority`` where the system permits it, and alone on ``--driver-cpus`` if given. The
other nodes run in this process on one executor: rclpy's experimental EventsExecutor by default
(the cheapest measured), or the SingleThreadedExecutor with ``--executor single``; the driver's
process uses the same kind.

Shutdown is always the same, whatever ends the run (Ctrl-C, SIGTERM, ``--duration``, end of the
demo, the driver's process ending): stop commanding (demo, gestures), stop the driver, which vents
every chamber and waits until the pressures read near zero while the recorder still records, close
the port, finalise the MCAP file, shut ROS down and stop the simulator. The driver's and the
simulated hand's processes are in process groups of their own, so a Ctrl-C at the terminal reaches
only this process, which keeps that order; both stop by themselves (the driver venting) if this
process disappears.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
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

from .priority import DEFAULT_REALTIME_PRIORITY, enter_realtime, warn_if_partly_preemptible
from .sim import DEVICE_LINE_PREFIX

SIM_START_TIMEOUT_S = 15.0
FLUSH_S = 0.3
#: How long the driver's process may take to vent and exit before it is killed (the controller's
#: watchdog then vents the hand). Above the driver's own vent_timeout_s (config/nodes.yaml: 5 s).
DRIVER_STOP_TIMEOUT_S = 30.0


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
    realtime_priority: int = DEFAULT_REALTIME_PRIORITY  # SCHED_FIFO of the driver's process; 0: normal
    parent_pid: int | None = None  # stop (venting) when this process is gone: the driver's own process
    driver_cpus: frozenset[int] = frozenset()  # the driver alone on these; everything else on the others


def _place(pid: int, cpus: set[int] | frozenset[int]) -> None:
    """Move a child that is still starting Python (no other thread yet, so all it will run inherits
    this) to these CPUs; where a cpuset does not allow them, it stays on the inherited ones."""
    if cpus:
        with contextlib.suppress(OSError):
            os.sched_setaffinity(pid, cpus)


class SimulatorProcess:
    """``osor sim`` as a child process on ``cpus`` (or the inherited ones); the device path is read
    from its first line."""

    def __init__(self, link: Path | None, cpus: set[int]) -> None:
        command = [sys.executable, "-m", "osor_cli.main", "sim"] + (["--link", str(link)] if link else [])
        # A process group of its own, as a device has: a Ctrl-C at the terminal must not stop it
        # before the driver has vented through it (this process stops it after the port is closed).
        self.process = subprocess.Popen(command, stdout=subprocess.PIPE, text=True, process_group=0)
        _place(self.process.pid, cpus)
        self.device_path = self._read_device_path()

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


class DriverProcess:
    """``osor up --nodes driver`` as a child process, in a process group of its own."""

    def __init__(self, port: str, params: Path, options: UpOptions) -> None:
        command = [sys.executable, "-m", "osor_cli.main", "up", "--nodes", "driver", "--port", port]
        command += ["--params", str(params), "--executor", options.executor]
        command += ["--realtime-priority", str(options.realtime_priority), "--parent-pid", str(os.getpid())]
        self.process = subprocess.Popen(command, process_group=0)
        _place(self.process.pid, options.driver_cpus)

    def ended(self) -> bool:
        return self.process.poll() is not None

    def stop(self, wait: Callable[[], None]) -> None:
        """SIGTERM, then ``wait()`` until it has vented and exited (``wait`` keeps this process's
        nodes running, so the recorder records the vent); killed after DRIVER_STOP_TIMEOUT_S."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + DRIVER_STOP_TIMEOUT_S
        while self.process.poll() is None and time.monotonic() < deadline:
            wait()
        if self.process.poll() is None:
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
            return _run_graph(options, params, stop, cleanup)
    except (LinkError, ValueError) as error:
        print(f"osor up: {error}", file=sys.stderr)
        return 1


def _placement(driver_cpus: frozenset[int]) -> tuple[set[int], set[int]]:
    """(the CPUs of this process's own nodes, of the simulated hand).

    The simulated hand stands in for a device, so it does not share the driver's CPUs: a busy
    process on the driver's core is what lengthens its latency tail (docs/BENCHMARKS.md). With
    ``--driver-cpus`` everything but the driver goes to the other CPUs; a graph given only some
    CPUs (``taskset -c 0 osor up``) starts the simulated hand on the rest, if any."""
    allowed = os.sched_getaffinity(0)
    if driver_cpus:
        if not driver_cpus < allowed:
            raise ValueError(
                f"--driver-cpus {sorted(driver_cpus)} must be CPUs this process may use ({sorted(allowed)}), "
                "leaving at least one for the rest"
            )
        return allowed - driver_cpus, allowed - driver_cpus
    return allowed, set(range(os.cpu_count() or 1)) - allowed


def _run_graph(options: UpOptions, params: Path, stop: threading.Event, cleanup: contextlib.ExitStack) -> int:
    port, simulator = options.port, None
    own_cpus, simulator_cpus = _placement(options.driver_cpus)
    if "driver" in options.nodes and port is None:
        simulator = SimulatorProcess(options.sim_link, simulator_cpus)
        cleanup.callback(simulator.stop)  # registered first, so it stops last: after the vent
        port = simulator.device_path
        print(f"osor up: simulated hand on {port}", flush=True)
    driver_process = None
    if "driver" in options.nodes and len(options.nodes) > 1:
        assert port is not None
        driver_process = DriverProcess(port, params, options)
        cleanup.callback(driver_process.stop, lambda: time.sleep(0.02))  # if the orderly stop never ran
        options = replace(options, nodes=[name for name in options.nodes if name != "driver"])
    if "driver" in options.nodes:  # alone in this process; the simulator, started, inherits neither
        if options.driver_cpus:
            os.sched_setaffinity(0, options.driver_cpus)
        if enter_realtime(options.realtime_priority):
            warn_if_partly_preemptible()
    elif options.driver_cpus:
        os.sched_setaffinity(0, own_cpus)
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
    cleanup.callback(_shut_down, executor, nodes, driver_process, simulator)
    _create_nodes(options, port, context, nodes)
    for node in nodes.values():
        executor.add_node(node)
    _spin_until_done(executor, nodes, options, stop, driver_process)
    if driver_process is not None and driver_process.ended():
        print(f"osor up: the driver's process ended (exit status {driver_process.process.returncode})", file=sys.stderr)
        return 1
    return 0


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


def _spin_until_done(
    executor: Executor,
    nodes: dict[str, Node],
    options: UpOptions,
    stop: threading.Event,
    driver_process: DriverProcess | None,
) -> None:
    start = time.monotonic()
    demo = nodes.get("demo")
    while not stop.is_set():
        executor.spin_once(timeout_sec=0.05)
        if options.duration_s is not None and time.monotonic() - start >= options.duration_s:
            break
        if options.demo and demo is not None and demo.finished:
            break
        if driver_process is not None and driver_process.ended():
            break  # nothing works without it; its own output says why
        if options.parent_pid is not None and os.getppid() != options.parent_pid:
            print("osor up: the graph this driver served is gone; stopping", file=sys.stderr, flush=True)
            break


def _shut_down(
    executor: Executor,
    nodes: dict[str, Node],
    driver_process: DriverProcess | None,
    simulator: SimulatorProcess | None,
) -> None:
    """Stop commanding, vent (recording it), close the port and stop the simulated hand (which would
    otherwise stream into the closed port until its watchdog trips), finalise the recording."""
    for name in ("demo", "gestures"):
        if name in nodes and nodes[name] in executor.get_nodes():
            executor.remove_node(nodes[name])
    if driver_process is not None:
        driver_process.stop(lambda: executor.spin_once(timeout_sec=0.02))
    driver = nodes.get("driver")
    if driver is not None:
        vent_done = threading.Event()
        venting = threading.Thread(target=lambda: (driver.shutdown(), vent_done.set()), daemon=True)
        venting.start()
        while not vent_done.is_set():
            executor.spin_once(timeout_sec=0.02)
    if simulator is not None:
        simulator.stop()  # the port is closed
    recorder = nodes.get("recorder")
    if recorder is not None:
        flush_until = time.monotonic() + FLUSH_S  # what is still in flight: the vent's last samples
        while time.monotonic() < flush_until:
            executor.spin_once(timeout_sec=0.02)
        recorder.close()

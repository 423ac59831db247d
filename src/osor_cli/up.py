"""``osor up``: the simulated hand (or a real port), the driver, and gestures, recorder and demo.

Before anything starts, the whole configuration is checked (``configuration.py``) and this graph's
nodes are claimed under their namespace (``exclusive.py``): a second graph with the same name
refuses to start instead of sharing the first one's commands.

Processes. The simulated hand runs as its own process so it behaves like a device. The driver runs
in a process of its own whenever other nodes run too (``osor up --nodes driver`` as a child), so
nothing else shares its interpreter lock; it starts with the simulated hand and is handed the
port once the graph is claimed, so its start-up overlaps the simulator's. Both are forked before
ROS starts (``forked.py``), so neither imports again what this process has imported. The driver's
process runs SCHED_FIFO at ``--realtime-priority`` where the system permits it, and alone on
``--driver-cpus`` if given (``osor_driver.realtime``; docs/realtime.md). The other nodes run in
this process on one executor: rclpy's experimental EventsExecutor by default (the cheapest
measured), or the SingleThreadedExecutor with ``--executor single``; the driver's process uses the
same kind.

Shutdown is always the same, whatever ends the run (Ctrl-C, SIGTERM, ``--duration``, end of the
demo, the driver's process ending, an internal error of the driver): stop commanding (demo,
gestures), stop the driver, which vents every chamber and waits until the pressures read near zero
while the recorder still records, close the port, finalise the MCAP file, shut ROS down and stop
the simulator. The driver's and the simulated hand's processes are in process groups of their own,
so a Ctrl-C at the terminal reaches only this process, which keeps that order; both stop by
themselves (the driver venting) if this process disappears.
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
from rclpy.signals import SignalHandlerOptions

from osor_config.scenes import DEFAULT_SCENE, load_scene
from osor_driver.link import LinkError
from osor_driver.realtime import (
    DEFAULT_REALTIME_PRIORITY,
    PARTLY_PREEMPTIBLE,
    enter_realtime,
    kernel_preemption_model,
    place,
)
from osor_kinematics import load_hand_kinematics
from osor_msgs_py.names import DEFAULT_NAMESPACE, DEMO_NODE, DRIVER_NODE, GESTURES_NODE, RECORDER_NODE
from osor_ros.params import overrides
from osor_ros.spin import spin_for

from .configuration import GraphConfiguration, check_configuration, recording_metadata
from .exclusive import GraphInUseError, StartError, find_running, node_locks
from .forked import ForkedProcess
from .sim import DEVICE_LINE_PREFIX

SIM_START_TIMEOUT_S = 15.0
FLUSH_S = 0.3
#: How long the driver's process may take to vent and exit before it is killed (the controller's
#: watchdog then vents the hand). Above the driver's own vent_timeout_s (config/nodes.yaml: 5 s).
DRIVER_STOP_TIMEOUT_S = 30.0
#: ``--nodes`` names, in the order they start, and their ROS node names.
NODE_NAMES = {"recorder": RECORDER_NODE, "driver": DRIVER_NODE, "gestures": GESTURES_NODE, "demo": DEMO_NODE}
#: ``--port`` of the driver's own process: the port comes on stdin, once the graph is claimed.
PORT_ON_STDIN = "-"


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
    namespace: str = DEFAULT_NAMESPACE
    overwrite: bool = False  # the recording may replace an existing file
    scene: str = DEFAULT_SCENE  # the simulated hand's (the parameters file has the driver's applied)


class SimulatorProcess:
    """``osor sim`` in a child process on ``cpus`` (or the inherited ones); the device path is read
    from the first line it prints."""

    def __init__(self, link: Path | None, cpus: set[int], scene: str) -> None:
        arguments = ["sim", "--scene", scene] + (["--link", str(link)] if link else [])
        # A process group of its own, as a device has: a Ctrl-C at the terminal must not stop it
        # before the driver has vented through it (this process stops it after the port is closed).
        self.process = ForkedProcess(_osor(arguments), "osor-sim", stdout_pipe=True)
        place(self.process.pid, cpus)
        self._first_line: list[str] = []
        self._reader = threading.Thread(target=lambda: self._first_line.append(self.process.stdout.readline()))
        self._reader.daemon = True
        self._reader.start()

    def started(self) -> bool:
        """Whether the simulated hand has said where it is (or given up)."""
        return not self._reader.is_alive()

    def device_path(self) -> str:
        self._reader.join(SIM_START_TIMEOUT_S)
        line = self._first_line[0] if self._first_line else ""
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
    """``osor up --nodes driver`` in a child process, in a process group of its own.

    It starts before this graph's name is known to be free and prepares (configuration,
    real-time placement) while the simulated hand starts; it creates its node and opens the port
    only once ``connect(port)`` hands it the port on its stdin. Closed without a port, it exits
    having touched nothing."""

    def __init__(self, params: Path, options: UpOptions) -> None:
        arguments = ["up", "--nodes", "driver", "--port", PORT_ON_STDIN, "--params", str(params)]
        arguments += ["--executor", options.executor, "--namespace", options.namespace]
        arguments += ["--realtime-priority", str(options.realtime_priority), "--parent-pid", str(os.getpid())]
        self.process = ForkedProcess(_osor(arguments), "osor-driver", stdin_pipe=True)
        place(self.process.pid, options.driver_cpus)

    def connect(self, port: str) -> None:
        """Hand the driver its port: from now on it commands the hand."""
        assert self.process.stdin is not None
        with contextlib.suppress(BrokenPipeError):  # it has ended: ended() says so
            self.process.stdin.write(port + "\n")
        self._close_stdin()

    def ended(self) -> bool:
        return self.process.poll() is not None

    def stop(self, wait: Callable[[], None]) -> None:
        """SIGTERM, then ``wait()`` until it has vented and exited (``wait`` keeps this process's
        nodes running, so the recorder records the vent); killed after DRIVER_STOP_TIMEOUT_S."""
        self._close_stdin()  # a driver still waiting for its port exits at once
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + DRIVER_STOP_TIMEOUT_S
        while self.process.poll() is None and time.monotonic() < deadline:
            wait()
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()

    def _close_stdin(self) -> None:
        if self.process.stdin is not None and not self.process.stdin.closed:
            with contextlib.suppress(BrokenPipeError):
                self.process.stdin.close()


def _osor(arguments: list[str]) -> Callable[[], int]:
    """``osor ARGUMENTS`` as a forked child's target: what the command does in a process of its own."""

    def run() -> int:
        from .main import main  # main imports this module

        return main(arguments)

    return run


def run_up(options: UpOptions) -> int:
    """Check, claim, start, run, shut down; the exit status (2: configuration, 1: any other failure)."""
    configuration = check_configuration(
        options.params,
        options.nodes,
        options.port is None,
        options.record,
        options.overwrite,
        scene=load_scene(options.scene),
    )
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    # The driver's own process runs under its parent's claim.
    claimed = [] if options.parent_pid is not None else [NODE_NAMES[n] for n in options.nodes]
    nodes: dict[str, Node] = {}  # the recording's outcome is known only once the shutdown has closed it
    try:
        with node_locks(options.namespace, claimed), contextlib.ExitStack() as cleanup:
            status = _run_graph(options, configuration, stop, cleanup, nodes)
    except (LinkError, StartError) as error:
        print(f"osor up: {error}", file=sys.stderr)
        return 1
    recorder = nodes.get("recorder")
    if recorder is not None and recorder.recording.failed:
        print(f"osor up: {recorder.recording.failed}", file=sys.stderr)
        return 1
    return status


def _placement(driver_cpus: frozenset[int]) -> tuple[set[int], set[int]]:
    """(the CPUs of this process's own nodes, of the simulated hand).

    The simulated hand stands in for a device, so it does not share the driver's CPUs: a busy
    process on the driver's core is what lengthens its latency tail (docs/realtime.md). With
    ``--driver-cpus`` everything but the driver goes to the other CPUs; a graph given only some
    CPUs (``taskset -c 0 osor up``) starts the simulated hand on the rest, if any."""
    allowed = os.sched_getaffinity(0)
    if driver_cpus:
        if not driver_cpus < allowed:
            raise StartError(
                f"--driver-cpus {sorted(driver_cpus)} must be CPUs this process may use ({sorted(allowed)}), "
                "leaving at least one for the rest"
            )
        return allowed - driver_cpus, allowed - driver_cpus
    return allowed, set(range(os.cpu_count() or 1)) - allowed


def _run_graph(
    options: UpOptions,
    configuration: GraphConfiguration,
    stop: threading.Event,
    cleanup: contextlib.ExitStack,
    nodes: dict[str, Node],
) -> int:
    own_cpus, simulator_cpus = _placement(options.driver_cpus)
    simulator = None
    if "driver" in options.nodes and options.port is None:
        simulator = SimulatorProcess(options.sim_link, simulator_cpus, options.scene)
        cleanup.callback(simulator.stop)  # registered first, so it stops last: after the vent
    if "driver" in options.nodes and options.parent_pid is None:
        if options.driver_cpus:
            os.sched_setaffinity(0, own_cpus)
    elif "driver" in options.nodes:  # the driver's own process: alone on its CPUs, real-time if permitted
        if options.driver_cpus:
            os.sched_setaffinity(0, options.driver_cpus)
        if enter_realtime(options.realtime_priority):
            _warn_if_partly_preemptible()
        elif options.realtime_priority:
            print(
                f"osor up: real-time scheduling (SCHED_FIFO {options.realtime_priority}) is not permitted here; "
                "the driver runs at normal priority (docs/realtime.md)",
                file=sys.stderr,
                flush=True,
            )
    driver_process = None
    if "driver" in options.nodes and len(options.nodes) > 1:
        driver_process = DriverProcess(configuration.params_file, options)
        cleanup.callback(driver_process.stop, lambda: time.sleep(0.02))  # if the orderly stop never ran
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    cleanup.callback(rclpy.try_shutdown, context=context)
    if options.parent_pid is None:
        _refuse_if_running(options, context, simulator)
    port = options.port
    if port == PORT_ON_STDIN:
        port = sys.stdin.readline().strip()
        if not port:
            return 0  # the graph did not start: nothing was connected
    if simulator is not None:
        device = simulator.device_path()
        # The driver reconnects to what it was given: the stable link if there is one, not the pty
        # behind it, whose number another process may have taken after a port loss.
        port = str(options.sim_link) if options.sim_link is not None else device
        print(f"osor up: simulated hand on {port}", flush=True)
    if driver_process is not None:
        assert port is not None
        driver_process.connect(port)
        options = replace(options, nodes=[name for name in options.nodes if name != "driver"])
    executor_class = EventsExecutor if options.executor == "events" else SingleThreadedExecutor
    executor = executor_class(context=context)
    cleanup.callback(executor.shutdown)
    cleanup.callback(lambda: [node.destroy_node() for node in nodes.values()])
    cleanup.callback(_shut_down, executor, nodes, driver_process, simulator)
    _create_nodes(options, configuration, port, context, nodes)
    for node in nodes.values():
        executor.add_node(node)
    _spin_until_done(executor, nodes, options, stop, driver_process)
    driver = nodes.get("driver")
    if driver is not None and driver.failed is not None:
        return 1
    if driver_process is not None and driver_process.ended():
        print(f"osor up: the driver's process ended (exit status {driver_process.process.returncode})", file=sys.stderr)
        return 1
    return 0


def _refuse_if_running(options: UpOptions, context: Context, simulator: SimulatorProcess | None) -> None:
    """GraphInUseError if a node this graph would start is already in the ROS graph (another machine)."""
    probe = rclpy.create_node(f"osor_up_{os.getpid()}", context=context, start_parameter_services=False)
    try:
        running = find_running(
            probe,
            options.namespace,
            [NODE_NAMES[n] for n in options.nodes],
            wait=lambda: simulator is None or simulator.started(),
        )
    finally:
        probe.destroy_node()
    if running is not None:
        raise GraphInUseError(
            f"{running} is already running on this ROS domain; stop it, or run this graph under another "
            "--namespace (or ROS_DOMAIN_ID)"
        )


def _warn_if_partly_preemptible() -> None:
    model = kernel_preemption_model()
    if model in PARTLY_PREEMPTIBLE:
        print(
            f"osor up: this kernel preempts only partly (preempt={model}): the real-time driver can still wait "
            "for other tasks' system calls; boot with preempt=full or a PREEMPT_RT kernel for a hard latency tail",
            file=sys.stderr,
            flush=True,
        )


def _create_nodes(
    options: UpOptions, configuration: GraphConfiguration, port: str | None, context: Context, nodes: dict[str, Node]
) -> None:
    """Create the selected nodes into ``nodes`` one by one, so a failure leaves the others to clean up."""
    namespace = options.namespace

    def parameters(node: str, **values: object) -> list:
        return overrides({**configuration.overrides(node), **values})

    if "recorder" in options.nodes:
        from osor_record.node import RecorderNode

        assert options.record is not None
        nodes["recorder"] = RecorderNode(
            namespace=namespace,
            metadata=recording_metadata(namespace, configuration),
            context=context,
            parameter_overrides=parameters(
                RECORDER_NODE,
                path=str(options.record),
                overwrite=options.overwrite,
                attachments=configuration.files_to_attach(),
            ),
        )
    if "driver" in options.nodes:
        from osor_driver.node import DriverNode

        nodes["driver"] = DriverNode(
            load_hand_kinematics(),
            namespace=namespace,
            context=context,
            parameter_overrides=parameters(DRIVER_NODE, port=port),
        )
    if "gestures" in options.nodes:
        from osor_gestures.node import GestureNode

        assert configuration.gesture_library is not None  # check_configuration loaded it
        nodes["gestures"] = GestureNode(
            configuration.gesture_library,
            load_hand_kinematics(),
            namespace=namespace,
            context=context,
            parameter_overrides=parameters(GESTURES_NODE),
        )
    if "demo" in options.nodes:
        from osor_gestures.demo import DemoNode

        nodes["demo"] = DemoNode(namespace=namespace, context=context, parameter_overrides=parameters(DEMO_NODE))


def _spin_until_done(
    executor: Executor,
    nodes: dict[str, Node],
    options: UpOptions,
    stop: threading.Event,
    driver_process: DriverProcess | None,
) -> None:
    start = time.monotonic()
    demo, driver = nodes.get("demo"), nodes.get("driver")
    while not stop.is_set():
        spin_for(executor, 0.05)
        if options.duration_s is not None and time.monotonic() - start >= options.duration_s:
            break
        if options.demo and demo is not None and demo.finished:
            break
        if driver is not None and driver.failed is not None:
            break  # its log says why, with the traceback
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

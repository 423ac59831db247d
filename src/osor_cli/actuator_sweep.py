"""The live part of ``osor calibrate --actuators``: sweep a running graph's chambers and keep what
its driver measures.

The sweep talks to the driver like any client, on its command topic, so the same command
calibrates the simulated hand and a real one. It must be the only node commanding the hand (a
gesture node holding a gesture would fight it), so it refuses to start, and stops, while another
node publishes commands. Whatever ends the sweep (its end, Ctrl-C, another commander, the driver
refusing commands, the measurements stopping), the last command vents every chamber.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from osor_actuator.sweep import ActuatorSweep, SweepError
from osor_analysis.recorded import Series
from osor_msgs_py.convert import chamber_array_from_msg, chamber_array_msg, joint_positions_from_msg
from osor_msgs_py.layout import NUM_CHAMBERS
from osor_msgs_py.names import (
    CHAMBER_PRESSURES_TOPIC,
    DRIVER_STATE_TOPIC,
    JOINT_STATES_TOPIC,
    PRESSURE_COMMAND_TOPIC,
    qualified,
)
from osor_msgs_py.qos import COMMAND_QOS, LATCHED_QOS, SENSOR_CONSUMER_QOS

COMMAND_PERIOD_S = 0.02
#: How long the driver may take to show up, and its measurements may pause, before the sweep stops.
CONNECT_TIMEOUT_S = 10.0
STALE_AFTER_S = 1.0
#: After the sweep, wait this long at most for the chambers to read vented (within VENTED_PA).
VENT_WAIT_S = 5.0
VENTED_PA = 2e3
#: Messages of each stream the inbox keeps until taken in: STALE_AFTER_S of joint states (200 Hz),
#: so a sweep held up for that long loses none.
INBOX_DEPTH = 200
#: How long another commander's node name may take to follow its discovered publisher.
NAME_WAIT_S = 2.0
#: What the graph reports as the name of a node not yet discovered (rmw's placeholder).
UNKNOWN_NODE = "_NODE_NAME_UNKNOWN_"
UNNAMED = "a node not yet named"


@dataclass(frozen=True)
class SweepSamples:
    """One sample per command period: measured chamber pressures (Pa) and joint angles (rad; NaN
    where the driver reported a joint unmeasured), (n, 12) each, in time order.

    They are interpolated from every message the sweep received, at the times DDS received them,
    as a recording of the sweep is (``osor_analysis.recorded``): a sweep whose loop is held up by a
    busy machine measures the same hand as one that is not.
    """

    pressure_pa: np.ndarray
    angle_rad: np.ndarray


class _Received:
    """The messages of one topic as they arrive: DDS receive times (ns, system clock) and values."""

    def __init__(self) -> None:
        self.time_ns: list[int] = []
        self.values: list[np.ndarray] = []

    def add(self, info: dict[str, int], values: np.ndarray) -> None:
        self.time_ns.append(info["received_timestamp"])
        self.values.append(values)

    def series(self, start_ns: int) -> Series:
        """Everything received, in seconds from ``start_ns``."""
        time_ns = np.asarray(self.time_ns, dtype=np.int64)
        values = np.asarray(self.values, dtype=np.float64).reshape(-1, NUM_CHAMBERS)
        return Series((time_ns - start_ns) * 1e-9, values)


class _SweepNode(Node):
    """The sweep's commands and the driver's state, on an executor; the driver's streams on an
    inbox node that is never spun: ``take_waiting`` takes in what has arrived, all of it in one pass
    once a period, at a fraction of the cost of an executor's turn per message."""

    def __init__(self, namespace: str, context: Context) -> None:
        super().__init__("actuator_calibration", namespace=namespace, context=context)
        self.command = self.create_publisher(Float64MultiArray, PRESSURE_COMMAND_TOPIC, COMMAND_QOS)
        self.create_subscription(DiagnosticStatus, DRIVER_STATE_TOPIC, self._on_state, LATCHED_QOS)
        self._inbox = rclpy.create_node(
            "actuator_calibration_inbox",
            namespace=namespace,
            context=context,
            start_parameter_services=False,
            enable_rosout=False,
        )
        inbox_qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=INBOX_DEPTH,
            reliability=SENSOR_CONSUMER_QOS.reliability,
            durability=SENSOR_CONSUMER_QOS.durability,
        )
        self._streams = {
            what: (self._inbox.create_subscription(kind, topic, _taken_in_batches, inbox_qos), values_of)
            for what, kind, topic, values_of in (
                ("joints", JointState, JOINT_STATES_TOPIC, joint_positions_from_msg),
                ("pressures", Float64MultiArray, CHAMBER_PRESSURES_TOPIC, chamber_array_from_msg),
            )
        }
        self.latest: dict[str, np.ndarray | None] = {"joints": None, "pressures": None}
        self.received = {"joints": _Received(), "pressures": _Received()}
        self.heard_s = {"joints": -np.inf, "pressures": -np.inf}
        self.refusal: str | None = None  # None until the driver's state is known; "" while it accepts
        self.commanded = False

    def _on_state(self, state: DiagnosticStatus) -> None:
        accepting = any(value.key == "accepting" and value.value == "true" for value in state.values)
        self.refusal = "" if accepting else state.message

    def take_waiting(self) -> None:
        """Take in every message of the driver's streams that has arrived."""
        for what, (subscription, values_of) in self._streams.items():
            with subscription.handle:
                while (taken := subscription.handle.take_message(subscription.msg_type, False)) is not None:
                    values = values_of(taken[0])
                    self.latest[what] = values
                    self.received[what].add(taken[1], values)
                    self.heard_s[what] = time.monotonic()

    def stale(self) -> list[str]:
        """The streams that brought nothing for STALE_AFTER_S. Judged once every message already
        waiting has been taken in: when this process, not the driver, was held up (a busy
        machine), the streams' messages are waiting."""
        self.take_waiting()
        now = time.monotonic()
        return [what for what, heard in self.heard_s.items() if now - heard > STALE_AFTER_S]

    def destroy_node(self) -> None:
        self._inbox.destroy_node()
        super().destroy_node()

    def send(self, pressure_pa: np.ndarray) -> None:
        self.command.publish(chamber_array_msg(pressure_pa))
        self.commanded = True

    def other_commanders(self) -> list[str]:
        topic = qualified(PRESSURE_COMMAND_TOPIC, self.get_namespace())
        mine = (self.get_name(), self.get_namespace())
        return sorted(
            UNNAMED if info.node_name == UNKNOWN_NODE else f"{info.node_namespace.rstrip('/')}/{info.node_name}"
            for info in self.get_publishers_info_by_topic(topic)
            if (info.node_name, info.node_namespace) != mine
        )


def sweep_running_hand(
    namespace: str, sweep: ActuatorSweep, progress: Callable[[float], object] | None = None
) -> SweepSamples:
    """Run ``sweep`` on the graph under ``namespace``; ``progress(seconds swept)`` once a period."""
    context = Context()
    # No rclpy signal handler: Ctrl-C must reach the sweep as KeyboardInterrupt with ROS still up,
    # so that the venting command can still be sent.
    rclpy.init(context=context, args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = _SweepNode(namespace, context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        _wait_for_driver(node, executor, namespace)
        return _sweep(node, executor, sweep, progress)
    finally:
        _vent(node, executor)
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()


def _spin_until(executor: SingleThreadedExecutor, deadline_s: float) -> None:
    """Run callbacks until ``deadline_s`` (monotonic), and at least the ones ready now."""
    executor.spin_once(timeout_sec=0.0)
    while (left := deadline_s - time.monotonic()) > 0:
        executor.spin_once(timeout_sec=left)


def _wait_for_driver(node: _SweepNode, executor: SingleThreadedExecutor, namespace: str) -> None:
    """Until the driver is heard, and hears the sweep: a command sent before the driver has
    discovered the sweep's publisher is lost, and the sweep would start late on the hand."""
    deadline_s = time.monotonic() + CONNECT_TIMEOUT_S

    def waiting() -> bool:
        return node.refusal is None or bool(node.stale()) or node.command.get_subscription_count() == 0

    while time.monotonic() < deadline_s and waiting():
        executor.spin_once(timeout_sec=0.05)
    if waiting():
        raise SweepError(
            f"no driver under {namespace} answered within {CONNECT_TIMEOUT_S:.0f} s "
            "(start the graph first, e.g. `osor up --nodes driver`)"
        )
    _check_sole_commander(node, executor)
    if node.refusal:
        raise SweepError(f"the driver does not accept commands: {node.refusal}")


def _check_sole_commander(node: _SweepNode, executor: SingleThreadedExecutor) -> None:
    """Raise if another node publishes commands. Checked before and throughout the sweep: another
    process's publisher is discovered up to seconds after it starts, and one may start mid-sweep.
    A publisher can be discovered before its node's name: the name is waited for, a little."""
    others = node.other_commanders()
    deadline_s = time.monotonic() + NAME_WAIT_S
    while UNNAMED in others and time.monotonic() < deadline_s:
        executor.spin_once(timeout_sec=0.05)
        others = node.other_commanders()
    if others:
        raise SweepError(
            f"{', '.join(others)} also command the hand; a calibration must be the only one "
            "(start the graph with `osor up --nodes driver`)"
        )


def _sweep(
    node: _SweepNode,
    executor: SingleThreadedExecutor,
    sweep: ActuatorSweep,
    progress: Callable[[float], object] | None,
) -> SweepSamples:
    """Command the sweep at the time it is (a period the loop was held up for is skipped, not
    sent late), then resample what was received onto the command periods."""
    start_s, start_ns = time.monotonic(), time.time_ns()
    elapsed_s = 0.0
    while elapsed_s <= sweep.duration_s:
        node.send(sweep.pressures(elapsed_s))
        _spin_until(executor, start_s + (np.floor(elapsed_s / COMMAND_PERIOD_S) + 1) * COMMAND_PERIOD_S)
        if node.refusal:
            raise SweepError(f"the driver stopped accepting commands {elapsed_s:.1f} s into the sweep: {node.refusal}")
        _check_sole_commander(node, executor)
        if stale := node.stale():
            raise SweepError(f"no {' or '.join(stale)} from the driver for {STALE_AFTER_S:.0f} s; the sweep stopped")
        if progress is not None:
            progress(elapsed_s)
        elapsed_s = time.monotonic() - start_s
    pressure, angle = (node.received[what].series(start_ns) for what in ("pressures", "joints"))
    periods_s = np.arange(0.0, sweep.duration_s + COMMAND_PERIOD_S / 2, COMMAND_PERIOD_S)
    first_s, last_s = max(pressure.time_s[0], angle.time_s[0]), min(pressure.time_s[-1], angle.time_s[-1])
    periods_s = periods_s[(periods_s >= first_s) & (periods_s <= last_s)]
    return SweepSamples(pressure.at(periods_s), angle.at(periods_s))


def _vent(node: _SweepNode, executor: SingleThreadedExecutor) -> None:
    """Command 0 Pa until the chambers read vented (or VENT_WAIT_S has passed), if the sweep has
    commanded anything."""
    if not node.commanded:
        return
    deadline_s = time.monotonic() + VENT_WAIT_S
    while time.monotonic() < deadline_s:
        node.send(np.zeros(NUM_CHAMBERS))
        _spin_until(executor, time.monotonic() + COMMAND_PERIOD_S)
        node.take_waiting()
        pressure_pa = node.latest["pressures"]
        if pressure_pa is not None and np.all(np.abs(pressure_pa) < VENTED_PA):
            return


def _taken_in_batches(_message: object) -> None:
    """The inbox's subscriptions are never spun: ``_SweepNode.take_waiting`` takes their messages."""

"""ROS 2 shell of the gesture planner: one std_srvs/Trigger service per gesture and per sequence, a
list service, and a std_msgs/String command topic.

A call plans the gesture's pressures and ramps the pressure command there (minimum jerk, over
``transition_time_s``); then the closed loop trims the pressures from the measured joint angles
(osor_gestures.closed_loop) for as long as the gesture is held. The Trigger answer comes once the
move has settled or timed out (osor_gestures.motion): ``success`` says whether every targeted joint
reached its target, the message names the worst joint and its error; a sequence's answer comes
after its last step (osor_gestures.sequence). The command timer runs only
while a gesture is moving or held. The node follows the driver's state (a latched topic): a call
while the driver refuses commands (an e-stop, a fault, no controller, shutting down) or while no
driver is there at all is answered ``success: false`` with the driver's reason, and a move stops
the moment the driver starts refusing, rather than publishing into the void and reporting it done.

    osor-gestures [--ros-args -r __ns:=/left_hand]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from osor_actuator import load_hand_model
from osor_actuator.slopes import TabulatedInverse
from osor_kinematics import HandKinematics, load_hand_kinematics
from osor_kinematics.skeleton import hand_strips
from osor_msgs_py.cdr import ChamberArrayCdr
from osor_msgs_py.convert import (
    ContractError,
    chamber_array_from_msg,
    hand_marker_array,
    joint_state_to_arrays,
    ns_from_stamp,
    stamp_from_ns,
)
from osor_msgs_py.layout import DEFAULT_MAX_PRESSURE_PA, DEFAULT_MIN_PRESSURE_PA, NUM_CHAMBERS
from osor_msgs_py.names import (
    CHAMBER_PRESSURES_TOPIC,
    DEFAULT_NAMESPACE,
    DIAGNOSTICS_TOPIC,
    DRIVER_STATE_TOPIC,
    GESTURE_COMMAND_TOPIC,
    GESTURE_LIST_SERVICE,
    GESTURE_SERVICE_PREFIX,
    GESTURES_NODE,
    HAND_MARKERS_TOPIC,
    HARDWARE_ID,
    JOINT_STATES_TOPIC,
    PRESSURE_COMMAND_TOPIC,
    gesture_service,
)
from osor_msgs_py.qos import COMMAND_QOS, DIAGNOSTICS_QOS, LATCHED_QOS, SENSOR_CONSUMER_QOS
from osor_ros.deferred import PendingAnswer, create_deferred_service
from osor_ros.params import declare_parameters, file_overrides
from osor_ros.spin import spin_until_stopped

from .closed_loop import ClosedLoopSettings
from .library import GestureLibrary, load_gesture_library
from .motion import GestureMove, SettleSettings, move_status, refused
from .parameters import GESTURE_PARAMETERS, joint_indices
from .planner import PressurePlan, PressureRamp, plan_gesture, planning_model, with_joints_vented
from .sequence import SequenceRun

NO_DRIVER = "no driver is running (nothing publishes its state)"
#: A held gesture republishes its command only when it moved by more than this (or once a second).
REPUBLISH_ABOVE_PA = 50.0
LIMITS_PA = (DEFAULT_MIN_PRESSURE_PA, DEFAULT_MAX_PRESSURE_PA)
#: Measurements older than this are not used: the loop runs open until fresh ones arrive.
STALE_AFTER_S = 0.2
MARKER_PERIOD_S = 0.05


class GestureNode(Node):
    def __init__(
        self,
        library: GestureLibrary,
        kinematics: HandKinematics | None = None,
        *,
        namespace: str = DEFAULT_NAMESPACE,
        **node_kwargs: object,
    ) -> None:
        super().__init__(GESTURES_NODE, namespace=namespace, **node_kwargs)
        values = declare_parameters(self, GESTURE_PARAMETERS)
        self._transition_s = values["transition_time_s"]
        self._command_period_s = 1.0 / values["command_rate_hz"]
        self._closed_loop = ClosedLoopSettings() if values["closed_loop"] else None
        self._settle = SettleSettings(
            tolerance_rad=float(np.deg2rad(values["tolerance_deg"])), timeout_s=values["settle_timeout_s"]
        )
        self._library = library
        # The library stays the design's (validated against the nominal model); the plans and the
        # hysteresis are the calibrated print's, if there is a calibration.
        calibration_file = values["actuator_calibration_file"]
        model, self._hysteresis = planning_model(Path(calibration_file) if calibration_file else None)
        if calibration_file:
            self.get_logger().info(f"actuator calibration from {calibration_file}")
        inverse = TabulatedInverse(model)
        vented = joint_indices(values["inactive_joints"])
        self._plans: dict[str, PressurePlan] = {
            name: with_joints_vented(plan_gesture(g, inverse), vented) for name, g in library.gestures.items()
        }
        for plan in self._plans.values():
            if plan.unreachable:
                self.get_logger().warning(plan.summary())
        self._publisher = self.create_publisher(Float64MultiArray, PRESSURE_COMMAND_TOPIC, COMMAND_QOS)
        self._command_cdr = ChamberArrayCdr()  # bytes: a third of a message's cost, at 50 Hz
        self._commanded_pa = np.zeros(NUM_CHAMBERS)
        self._published_s = -np.inf
        self._move: GestureMove | None = None
        self._shown: GestureMove | None = None  # the move /diagnostics reports: the last one, while it holds
        self._outcome_told = False  # the current move's outcome has been logged (and answered)
        self._sequence: SequenceRun | None = None
        self._answer: PendingAnswer | None = None  # of the call under way: a gesture or a sequence
        self._angle_rad: np.ndarray | None = None
        self._velocity_rad_s: np.ndarray | None = None
        self._pressure_pa: np.ndarray | None = None
        self._angle_time_s = self._pressure_time_s = -np.inf
        self._refusal = NO_DRIVER  # why the driver refuses commands; empty while it accepts them
        self.create_subscription(DiagnosticStatus, DRIVER_STATE_TOPIC, self._on_driver_state, LATCHED_QOS)
        self.create_subscription(JointState, JOINT_STATES_TOPIC, self._on_joint_state, SENSOR_CONSUMER_QOS)
        self.create_subscription(Float64MultiArray, CHAMBER_PRESSURES_TOPIC, self._on_pressures, SENSOR_CONSUMER_QOS)
        self.create_subscription(String, GESTURE_COMMAND_TOPIC, self._on_command, COMMAND_QOS)
        self._kinematics = kinematics
        self._markers = None if kinematics is None else self.create_publisher(MarkerArray, HAND_MARKERS_TOPIC, 1)
        self._markers_s = -np.inf
        self._timer = self.create_timer(self._command_period_s, self._step)
        self._timer.cancel()
        for name in (*library.names, *library.sequences):
            create_deferred_service(self, Trigger, gesture_service(name), self._handler(name))
        self.create_service(Trigger, GESTURE_LIST_SERVICE, self._list)
        self._diagnostics = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(
            f"{len(library.names)} gestures and {len(library.sequences)} sequences under "
            f"{self.get_namespace()}/{GESTURE_SERVICE_PREFIX}: {', '.join((*library.names, *library.sequences))}"
        )

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_driver_state(self, state: DiagnosticStatus) -> None:
        accepting = any(value.key == "accepting" and value.value == "true" for value in state.values)
        refusal = "" if accepting else state.message
        if refusal and self._move is not None:
            stopped = f"{self._running_name()}: stopped: the driver refuses commands ({refusal})"
            self.get_logger().warning(stopped)
            self._stop(stopped)
        self._refusal = refusal
        if accepting:
            self._commanded_pa = np.zeros(NUM_CHAMBERS)  # a driver that just (re)started holds 0 Pa

    def _on_joint_state(self, message: JointState) -> None:
        try:
            self._angle_rad, self._velocity_rad_s = joint_state_to_arrays(message)
            self._angle_time_s = self._now_s()
        except ContractError as error:  # another publisher's message: not a measurement of this hand
            self._angle_rad = self._velocity_rad_s = None
            self.get_logger().error(f"{JOINT_STATES_TOPIC} ignored: {error}", throttle_duration_sec=5.0)
            return
        self._publish_markers(message)

    def _publish_markers(self, message: JointState) -> None:
        """The hand's strips at the measured angles, at most every MARKER_PERIOD_S, only if watched."""
        if self._markers is None or self._angle_time_s - self._markers_s < MARKER_PERIOD_S:
            return
        if self._markers.get_subscription_count() == 0:
            return
        self._markers_s = self._angle_time_s
        strips = [s for s in hand_strips(self._kinematics, self._angle_rad) if np.isfinite(s).all()]
        self._markers.publish(hand_marker_array(strips, ns_from_stamp(message.header.stamp)))

    def _on_pressures(self, message: Float64MultiArray) -> None:
        try:
            self._pressure_pa = chamber_array_from_msg(message)
            self._pressure_time_s = self._now_s()
            self._hysteresis.update(self._pressure_pa)  # the print's memory, for the next move's plan
        except ContractError as error:
            self._pressure_pa = None
            self.get_logger().error(f"{CHAMBER_PRESSURES_TOPIC} ignored: {error}", throttle_duration_sec=5.0)

    def accepting(self) -> bool:
        """Whether a call now would move the hand (a driver accepts commands and subscribes to them)."""
        return not self._refused()

    def _refused(self) -> str:
        if not self._refusal and self._publisher.get_subscription_count() == 0:
            return f"the driver does not subscribe to {PRESSURE_COMMAND_TOPIC} yet"
        return self._refusal

    def _handler(self, name: str):
        def handle(_request: Trigger.Request, answer: PendingAnswer) -> None:
            refusal = self._refused()
            if refusal:
                answer.send(Trigger.Response(success=False, message=refused(name, refusal)))
                return
            self.start(name, answer)

        return handle

    def _on_command(self, message: String) -> None:
        name = message.data.strip()
        if name not in self._plans and name not in self._library.sequences:
            known = ", ".join((*self._plans, *self._library.sequences))
            self.get_logger().error(f"{GESTURE_COMMAND_TOPIC}: unknown gesture {name!r}; known: {known}")
            return
        refusal = self._refused()
        if refusal:
            self.get_logger().error(refused(name, refusal))
            return
        self.start(name, None)

    def start(self, name: str, answer: PendingAnswer | None) -> None:
        """Move to gesture or sequence ``name``, answering ``answer`` once it has settled (a
        sequence: its last step). A call still unanswered is answered as superseded, once the new
        move's first command is out (answering and logging cost more than the command)."""
        superseded, superseded_name = self._answer, self._running_name()
        self._answer = answer
        self._sequence = None
        if name in self._library.sequences:
            self._sequence = SequenceRun(self._library.sequences[name])
            self._move_to(self._sequence.step.gesture, self._sequence.step.transition_s)
        else:
            self._move_to(name, None)
        if superseded is not None:
            message = f"{superseded_name}: superseded by {name} before it settled"
            superseded.send(Trigger.Response(success=False, message=message))

    def _running_name(self) -> str:
        if self._sequence is not None:
            return self._sequence.sequence.name
        return self._move.plan.gesture if self._move is not None else "the last call"

    def _move_to(self, gesture: str, transition_s: float | None) -> None:
        """Start a move to ``gesture``; the first command goes out at once.

        The ramp counts as started one command period ago, so the call's first command already
        moves the hand (a ramp evaluated at its start would repeat the current command). That
        command goes out before the move is built, from the plan's ramp: building the move
        compensates the plan's hysteresis, which costs more than the command, and changes the
        ramp's first step by its share of the way (4e-4 of it at the defaults), a few pascals.
        The move's own commands follow from the next period on."""
        plan = self._plans[gesture]
        now_s = self._now_s()
        start_s = now_s - self._command_period_s
        duration_s = self._transition_s if transition_s is None else transition_s
        start_pa = self._commanded_pa.copy()
        self._publish(PressureRamp(start_pa, plan.pressure_pa, start_s, duration_s).at(now_s), now_s)
        self._move = GestureMove(
            plan,
            start_pa,
            start_s,
            duration_s=duration_s,
            limits_pa=LIMITS_PA,
            closed_loop=self._closed_loop,
            settle=self._settle,
            hysteresis=self._hysteresis,
        )
        self._shown = self._move
        self._outcome_told = False
        self._timer.reset()
        self.get_logger().info(plan.summary())

    def _step(self) -> None:
        move = self._move
        if move is None:
            self._timer.cancel()
            return
        now_s = self._now_s()
        fresh_angles = now_s - self._angle_time_s <= STALE_AFTER_S
        fresh_pressures = now_s - self._pressure_time_s <= STALE_AFTER_S
        command = move.step(
            now_s,
            self._angle_rad if fresh_angles else None,
            self._velocity_rad_s if fresh_angles else None,
            self._pressure_pa if fresh_pressures else None,
        )
        if now_s < move.ramping_until_s or self._republish_due(command, now_s):
            self._publish(command, now_s)
        if move.outcome is not None and not self._outcome_told:
            self._outcome_told = True
            self.get_logger().info(move.outcome.summary())
            if self._sequence is None:
                self._reply(move.outcome.reached, move.outcome.summary())
            else:
                self._sequence.settled(move.outcome, now_s)
        if self._sequence is not None:
            self._advance_sequence(now_s)
        elif move.outcome is not None and self._closed_loop is None:
            self._move = None  # open loop: nothing changes while the gesture is held
            self._timer.cancel()

    def _advance_sequence(self, now_s: float) -> None:
        sequence = self._sequence
        step = sequence.next_due(now_s)
        if step is not None:
            self._move_to(step.gesture, step.transition_s)
        elif sequence.finished:
            reached, summary = sequence.summary()
            self.get_logger().info(summary)
            self._reply(reached, summary)
            self._sequence = None

    def _republish_due(self, command: np.ndarray, now_s: float) -> bool:
        return bool(np.abs(command - self._commanded_pa).max() > REPUBLISH_ABOVE_PA) or now_s - self._published_s >= 1.0

    def _publish(self, command: np.ndarray, now_s: float) -> None:
        self._commanded_pa = command
        self._published_s = now_s
        self._publisher.publish(self._command_cdr.encode(command))

    def _reply(self, success: bool, message: str) -> None:
        if self._answer is not None:
            self._answer.send(Trigger.Response(success=success, message=message))
            self._answer = None

    def _stop(self, message: str) -> None:
        self._reply(False, message)
        self._move = self._shown = None
        self._sequence = None
        self._timer.cancel()

    def _publish_diagnostics(self) -> None:
        """The current move on /diagnostics: what it is doing, whether it got there, what it holds."""
        status, shown = move_status(self._shown), self._shown
        msg = DiagnosticArray()
        msg.header.stamp = stamp_from_ns(self.get_clock().now().nanoseconds)
        msg.status = [
            DiagnosticStatus(
                level=DiagnosticStatus.OK if status.ok else DiagnosticStatus.WARN,
                name=f"{self.get_fully_qualified_name()}: gesture",
                message=status.message,
                hardware_id=HARDWARE_ID,
                values=[
                    KeyValue(key="gesture", value="" if shown is None else shown.plan.gesture),
                    KeyValue(key="state", value=status.state),
                    KeyValue(key="held_by_contact", value=", ".join(status.held)),
                ],
            )
        ]
        self._diagnostics.publish(msg)

    def _list(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success = True
        response.message = ", ".join((*self._library.names, *self._library.sequences))
        return response


def main(args: list[str] | None = None) -> int:
    """Run the gesture node alone, e.g. ``osor-gestures --ros-args -r __ns:=/left_hand``."""
    rclpy.init(args=args)
    node = None
    try:
        model, kinematics = load_hand_model(), load_hand_kinematics()
        node = GestureNode(
            load_gesture_library(model=model, kinematics=kinematics),
            kinematics,
            parameter_overrides=file_overrides(args, GESTURES_NODE, GESTURE_PARAMETERS),
        )
        spin_until_stopped(node)
    except ValueError as error:  # configuration and parameter errors
        print(f"osor-gestures: {error}", file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

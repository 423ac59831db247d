"""ROS 2 shell of the gesture planner: one std_srvs/Trigger service per gesture, plus a list service.

A call plans the gesture's pressures and ramps the pressure command there over
``transition_time_s``; the timer that publishes the ramp runs only while a ramp is in progress.
The node follows the driver's state (a latched topic): a call while the driver refuses commands
(an e-stop, a fault, no controller, shutting down) or while no driver is there at all is answered
``success: false`` with the driver's reason, and a ramp stops the moment the driver starts
refusing, rather than publishing into the void and reporting the move as done.

    osor-gestures [--ros-args -r __ns:=/left_hand]
"""

from __future__ import annotations

import sys

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from osor_actuator import HandModel, load_hand_model
from osor_msgs_py.cdr import ChamberArrayCdr
from osor_msgs_py.layout import NUM_CHAMBERS
from osor_msgs_py.names import (
    DEFAULT_NAMESPACE,
    DRIVER_STATE_TOPIC,
    GESTURE_LIST_SERVICE,
    GESTURE_SERVICE_PREFIX,
    GESTURES_NODE,
    PRESSURE_COMMAND_TOPIC,
    gesture_service,
)
from osor_msgs_py.qos import COMMAND_QOS, LATCHED_QOS
from osor_ros.params import declare_parameters, file_overrides
from osor_ros.spin import spin_until_stopped

from .library import GestureLibrary, load_gesture_library
from .parameters import GESTURE_PARAMETERS
from .planner import PressurePlan, PressureRamp, plan_gesture

NO_DRIVER = "no driver is running (nothing publishes its state)"


class GestureNode(Node):
    def __init__(
        self, library: GestureLibrary, model: HandModel, *, namespace: str = DEFAULT_NAMESPACE, **node_kwargs: object
    ) -> None:
        super().__init__(GESTURES_NODE, namespace=namespace, **node_kwargs)
        values = declare_parameters(self, GESTURE_PARAMETERS)
        self._transition_s = values["transition_time_s"]
        self._command_period_s = 1.0 / values["command_rate_hz"]
        self._library = library
        self._plans: dict[str, PressurePlan] = {name: plan_gesture(g, model) for name, g in library.gestures.items()}
        for plan in self._plans.values():
            if plan.unreachable:
                self.get_logger().warning(plan.summary())
        self._publisher = self.create_publisher(Float64MultiArray, PRESSURE_COMMAND_TOPIC, COMMAND_QOS)
        self._command_cdr = ChamberArrayCdr()  # bytes: a third of a message's cost, at 50 Hz
        self._commanded_pa = np.zeros(NUM_CHAMBERS)
        self._ramp: PressureRamp | None = None
        self._refusal = NO_DRIVER  # why the driver refuses commands; empty while it accepts them
        self.create_subscription(DiagnosticStatus, DRIVER_STATE_TOPIC, self._on_driver_state, LATCHED_QOS)
        self._timer = self.create_timer(self._command_period_s, self._step_ramp)
        self._timer.cancel()
        for name in library.names:
            self.create_service(Trigger, gesture_service(name), self._handler(name))
        self.create_service(Trigger, GESTURE_LIST_SERVICE, self._list)
        self.get_logger().info(
            f"{len(library.names)} gestures under {self.get_namespace()}/{GESTURE_SERVICE_PREFIX}: "
            f"{', '.join(library.names)}"
        )

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_driver_state(self, state: DiagnosticStatus) -> None:
        accepting = any(value.key == "accepting" and value.value == "true" for value in state.values)
        refusal = "" if accepting else state.message
        if refusal and self._ramp is not None:
            self.get_logger().warning(f"gesture stopped: the driver refuses commands ({refusal})")
            self._ramp = None
            self._timer.cancel()
        self._refusal = refusal
        if accepting:
            self._commanded_pa = np.zeros(NUM_CHAMBERS)  # a driver that just (re)started holds 0 Pa

    def _handler(self, name: str):
        def handle(_request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
            refusal = self._refusal
            if not refusal and self._publisher.get_subscription_count() == 0:
                refusal = f"the driver does not subscribe to {PRESSURE_COMMAND_TOPIC} yet"
            if refusal:
                response.success = False
                response.message = f"{name}: nothing moved: {refusal}"
                return response
            plan = self._plans[name]
            self.move_to(plan)
            response.success = True
            response.message = plan.summary()
            return response

        return handle

    def move_to(self, plan: PressurePlan) -> None:
        """Ramp from the current command to ``plan``'s pressures; the first step goes out at once.

        The ramp counts as started one command period ago, so the call's first command already
        moves the hand (a smoothstep evaluated at its start would repeat the current command)."""
        start_s = self._now_s() - self._command_period_s
        self._ramp = PressureRamp(self._commanded_pa.copy(), plan.pressure_pa, start_s, self._transition_s)
        self._step_ramp()
        self._timer.reset()

    def _step_ramp(self) -> None:
        ramp = self._ramp
        if ramp is None:
            self._timer.cancel()
            return
        now_s = self._now_s()
        self._commanded_pa = ramp.at(now_s)
        self._publisher.publish(self._command_cdr.encode(self._commanded_pa))
        if ramp.finished(now_s):
            self._ramp = None
            self._timer.cancel()

    def _list(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success = True
        response.message = ", ".join(self._library.names)
        return response


def main(args: list[str] | None = None) -> int:
    """Run the gesture node alone, e.g. ``osor-gestures --ros-args -r __ns:=/left_hand``."""
    rclpy.init(args=args)
    node = None
    try:
        node = GestureNode(
            load_gesture_library(),
            load_hand_model(),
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

"""ROS 2 shell of the gesture planner: one std_srvs/Trigger service per gesture, plus a list service.

A call plans the gesture's pressures and ramps the pressure command there over
``transition_time_s``; the timer that publishes the ramp runs only while a ramp is in progress.
A call while nothing subscribes to the command topic (no driver yet, or DDS has not matched it)
is refused with that reason rather than published into the void and reported as done.
"""

from __future__ import annotations

import numpy as np
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from osor_actuator import HandModel
from osor_msgs_py.cdr import ChamberArrayCdr
from osor_msgs_py.layout import NUM_CHAMBERS
from osor_msgs_py.names import GESTURE_LIST_SERVICE, GESTURES_NODE, PRESSURE_COMMAND_TOPIC, gesture_service
from osor_msgs_py.qos import COMMAND_QOS
from osor_ros.params import declare_float

from .library import GestureLibrary
from .planner import PressurePlan, PressureRamp, plan_gesture


class GestureNode(Node):
    def __init__(self, library: GestureLibrary, model: HandModel, **node_kwargs: object) -> None:
        super().__init__(GESTURES_NODE, **node_kwargs)
        self._transition_s = declare_float(
            self, "transition_time_s", 0.6, "time to ramp pressures to a new gesture", low=0.0, high=10.0
        )
        command_rate_hz = declare_float(
            self, "command_rate_hz", 50.0, "pressure command rate during a transition", low=1.0, high=500.0
        )
        self._command_period_s = 1.0 / command_rate_hz
        self._library = library
        self._plans: dict[str, PressurePlan] = {name: plan_gesture(g, model) for name, g in library.gestures.items()}
        for plan in self._plans.values():
            if plan.unreachable:
                self.get_logger().warning(plan.summary())
        self._publisher = self.create_publisher(Float64MultiArray, PRESSURE_COMMAND_TOPIC, COMMAND_QOS)
        self._command_cdr = ChamberArrayCdr()  # bytes: a third of a message's cost, at 50 Hz
        self._commanded_pa = np.zeros(NUM_CHAMBERS)
        self._ramp: PressureRamp | None = None
        self._timer = self.create_timer(self._command_period_s, self._step_ramp)
        self._timer.cancel()
        for name in library.names:
            self.create_service(Trigger, gesture_service(name), self._handler(name))
        self.create_service(Trigger, GESTURE_LIST_SERVICE, self._list)
        self.get_logger().info(f"{len(library.names)} gestures under {gesture_service('')}: {', '.join(library.names)}")

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _handler(self, name: str):
        def handle(_request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
            if self._publisher.get_subscription_count() == 0:
                response.success = False
                response.message = f"{name}: nothing moved, no driver subscribes to {PRESSURE_COMMAND_TOPIC} yet"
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

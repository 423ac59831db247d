"""The demo client against a gesture service over real DDS, in one process."""

from __future__ import annotations

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from osor_gestures.demo import DemoNode
from osor_msgs_py.names import DEFAULT_NAMESPACE, gesture_service
from osor_ros.deferred import PendingAnswer, create_deferred_service

from .rosutil import spin_until

pytestmark = pytest.mark.realtime(hand=False)


def test_a_call_whose_answer_is_lost_is_sent_again_and_the_demo_goes_on():
    """The first answer never comes (as when DDS drops it during discovery): after
    ``answer_timeout_s`` the demo calls again, shows the gesture and finishes without a failure."""
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    server = rclpy.create_node("fake_gestures", namespace=DEFAULT_NAMESPACE, context=context)
    calls: list[PendingAnswer] = []

    def answer_all_but_the_first(_request: Trigger.Request, answer: PendingAnswer) -> None:
        calls.append(answer)
        if len(calls) > 1:
            answer.send(Trigger.Response(success=True, message="number_0: reached in 0.4 s"))

    create_deferred_service(server, Trigger, gesture_service("number_0"), answer_all_but_the_first)
    demo = DemoNode(
        context=context,
        parameter_overrides=[
            Parameter("sequence", value=["number_0"]),
            Parameter("hold_time_s", value=0.0),
            Parameter("answer_timeout_s", value=1.0),
        ],
    )
    try:
        for node in (server, demo):
            executor.add_node(node)
        assert spin_until(executor, lambda: demo.finished, 15.0), demo.results
        assert len(calls) >= 2 and not calls[0].sent and calls[-1].sent  # more if the answer came late
        assert demo.results == [("number_0", "reached in 0.4 s")] and demo.failures == 0
    finally:
        executor.shutdown()
        for node in (server, demo):
            node.destroy_node()
        rclpy.try_shutdown(context=context)

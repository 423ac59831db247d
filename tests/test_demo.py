"""The demo client against a gesture service over real DDS, in one process."""

from __future__ import annotations

from collections.abc import Callable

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


def _run_demo(answer: Callable[[list[PendingAnswer]], None], answer_timeout_s: float) -> tuple[DemoNode, list]:
    """The demo showing number_0 against a fake service; ``answer(calls)`` runs on each call with
    the calls so far, and answers them or not. Returns the finished demo and the calls."""
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    server = rclpy.create_node("fake_gestures", namespace=DEFAULT_NAMESPACE, context=context)
    calls: list[PendingAnswer] = []

    def on_call(_request: Trigger.Request, pending: PendingAnswer) -> None:
        calls.append(pending)
        answer(calls)

    create_deferred_service(server, Trigger, gesture_service("number_0"), on_call)
    demo = DemoNode(
        context=context,
        parameter_overrides=[
            Parameter("sequence", value=["number_0"]),
            Parameter("hold_time_s", value=0.0),
            Parameter("answer_timeout_s", value=answer_timeout_s),
        ],
    )
    try:
        for node in (server, demo):
            executor.add_node(node)
        assert spin_until(executor, lambda: demo.finished, 30.0), demo.results
        return demo, calls
    finally:
        executor.shutdown()
        for node in (server, demo):
            node.destroy_node()
        rclpy.try_shutdown(context=context)


def test_a_call_whose_answer_is_lost_is_sent_again_and_the_demo_goes_on():
    """The first answer never comes (as when DDS drops it during discovery): after
    ``answer_timeout_s`` the demo calls once more, shows the gesture and finishes without a failure."""

    def all_but_the_first(calls: list[PendingAnswer]) -> None:
        if len(calls) > 1:
            calls[-1].send(Trigger.Response(success=True, message="number_0: reached in 0.4 s"))

    demo, calls = _run_demo(all_but_the_first, answer_timeout_s=3.0)
    assert len(calls) == 2 and not calls[0].sent and calls[1].sent
    assert demo.results == [("number_0", "reached in 0.4 s")] and demo.failures == 0


def test_a_gesture_that_never_answers_fails_after_one_more_call():
    demo, calls = _run_demo(lambda _calls: None, answer_timeout_s=1.0)
    assert len(calls) == 2
    assert demo.results == [("number_0", "failed: no answer within 1 s, twice")] and demo.failures == 1

"""Helpers for tests that run real ROS 2 nodes: spinning until a condition, never a fixed sleep."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node

from osor_msgs_py.convert import joint_positions_from_msg
from osor_msgs_py.names import DEFAULT_NAMESPACE

#: Open loop, the simulated hand (a print with manufacturing spread and hysteresis) ends within a
#: few degrees of a gesture's targets; closed-loop correction is not part of the graph yet.
GESTURE_TOLERANCE_RAD = np.deg2rad(8.0)


def spin_until(executor: Executor, condition: Callable[[], bool], timeout_s: float) -> bool:
    """Spin until ``condition()`` holds or ``timeout_s`` passes; returns whether it held."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        executor.spin_once(timeout_sec=0.02)
    return condition()


def call(executor: Executor, client, request, timeout_s: float = 5.0, resend_after_s: float = 2.0):
    """Call a service once it is discovered and return the response. A request unanswered after
    ``resend_after_s`` is sent again (until ``timeout_s``), as the demo does: Fast DDS drops the
    response to a client whose response reader the service has not discovered yet, which happens to
    the first call of a process that has just started on a loaded machine."""
    assert spin_until(executor, client.service_is_ready, timeout_s), f"service {client.srv_name} never appeared"
    deadline = time.monotonic() + timeout_s
    while True:
        future = client.call_async(request)
        wait_s = min(resend_after_s, deadline - time.monotonic())
        if spin_until(executor, future.done, wait_s):
            return future.result()
        client.remove_pending_request(future)
        assert time.monotonic() < deadline, f"service {client.srv_name} did not answer"


def moved(response) -> bool:
    """A gesture's answer says the hand moved (reached or not), rather than refusing the call."""
    return ": nothing moved: " not in response.message


def call_gesture(executor: Executor, node: Node, name: str, timeout_s: float = 15.0):
    """Call gesture ``name``, retrying while it is refused because no driver is matched yet (as the
    demo does); returns the first answer of a move (which comes once it has settled or timed out),
    or the last refusal."""
    from std_srvs.srv import Trigger

    from osor_msgs_py.names import gesture_service

    client = node.create_client(Trigger, gesture_service(name))
    deadline = time.monotonic() + timeout_s
    while True:
        # Answered once the move has settled: within a few seconds, so it is sent again only later.
        response = call(executor, client, Trigger.Request(), timeout_s, resend_after_s=10.0)
        if moved(response) or time.monotonic() > deadline:
            return response
        spin_until(executor, lambda: False, 0.1)


def reached(states: list, target: np.ndarray) -> bool:
    """The last JointState is within GESTURE_TOLERANCE_RAD of ``target`` on every joint and has
    covered at least 65 % of the way from the first one received."""
    if not states:
        return False
    first, last = (joint_positions_from_msg(states[i]) for i in (0, -1))
    remaining = np.abs(last - target).max()
    return remaining < GESTURE_TOLERANCE_RAD and remaining <= 0.35 * max(np.abs(first - target).max(), 1e-9)


@contextlib.contextmanager
def user_node(name: str, namespace: str = DEFAULT_NAMESPACE) -> Iterator[tuple[Executor, Node]]:
    """A plain rclpy node on its own context and executor, as a separate user process would have,
    in the graph's namespace (so the contract's relative names resolve as the graph's do)."""
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node(name, namespace=namespace, context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield executor, node
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)

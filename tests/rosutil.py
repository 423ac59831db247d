"""Helpers for tests that run real ROS 2 nodes: spinning until a condition, never a fixed sleep."""

from __future__ import annotations

import time
from collections.abc import Callable

from rclpy.executors import Executor


def spin_until(executor: Executor, condition: Callable[[], bool], timeout_s: float) -> bool:
    """Spin until ``condition()`` holds or ``timeout_s`` passes; returns whether it held."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        executor.spin_once(timeout_sec=0.02)
    return condition()


def call(executor: Executor, client, request, timeout_s: float = 5.0):
    """Call a service once it is discovered and return the response."""
    assert spin_until(executor, client.service_is_ready, timeout_s), f"service {client.srv_name} never appeared"
    future = client.call_async(request)
    assert spin_until(executor, future.done, timeout_s), f"service {client.srv_name} did not answer"
    return future.result()

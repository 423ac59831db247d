"""Running a node started on its own (its ``main``): spin until Ctrl-C, SIGTERM or a stop condition."""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node


def spin_until_stopped(node: Node, stopped: Callable[[], bool] = lambda: False) -> None:
    """Spin ``node`` on rclpy's EventsExecutor (the cheapest measured) until rclpy shuts down (Ctrl-C,
    SIGTERM) or ``stopped()`` holds; the caller then shuts the node down in order."""
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    try:
        while rclpy.ok(context=node.context) and not stopped():
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.remove_node(node)
        executor.shutdown()

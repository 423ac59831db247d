"""Running a node started on its own (its ``main``): spin until Ctrl-C, SIGTERM or a stop condition."""

from __future__ import annotations

from collections.abc import Callable

import rclpy
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.task import Future

#: Never done: spinning "until" it runs the executor's own loop for the whole timeout.
_NEVER = Future()


def spin_for(executor: Executor, timeout_s: float) -> None:
    """Run ``executor`` for ``timeout_s``, every event in its own loop: ``spin_once`` per event
    would add a pass through Python (and rclpy.ok) to each message, a third of a busy node's CPU."""
    executor.spin_until_future_complete(_NEVER, timeout_sec=timeout_s)


def spin_until_stopped(node: Node, stopped: Callable[[], bool] = lambda: False) -> None:
    """Spin ``node`` on rclpy's EventsExecutor (the cheapest measured) until rclpy shuts down (Ctrl-C,
    SIGTERM) or ``stopped()`` holds; the caller then shuts the node down in order."""
    executor = EventsExecutor(context=node.context)
    executor.add_node(node)
    try:
        while rclpy.ok(context=node.context) and not stopped():
            spin_for(executor, 0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.remove_node(node)
        executor.shutdown()

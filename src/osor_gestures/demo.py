"""The demo client: calls gesture services in sequence, like any user of the graph would.

It talks to the gesture node only through its ROS services (nothing in-process), waits for each
service by condition, holds each gesture for ``hold_time_s`` after its answer (which comes once the
move has settled) and ends with a table of what each gesture reached. A refused call (the driver is
not connected yet, or refuses commands: "nothing moved") is retried every ``RETRY_INTERVAL_S`` for
up to ``retry_time_s`` before the demo reports it as failed and moves on; a gesture that moved but
did not reach its targets is reported, not failed.

A call unanswered after ``answer_timeout_s`` is sent once more (a refusal of that call is retried
as any is); unanswered again, the gesture failed. Fast DDS drops a service's response when the
service has not yet discovered the client's response reader (it waits 100 ms for it), which
happens to the first call of a graph that is still starting on a loaded machine, and the demo
would otherwise wait for that answer for ever.
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.client import Client
from rclpy.node import Node
from std_srvs.srv import Trigger

from osor_msgs_py.names import DEFAULT_NAMESPACE, DEMO_NODE, gesture_service
from osor_ros.params import declare_parameters, file_overrides
from osor_ros.spin import spin_until_stopped

from .motion import NOTHING_MOVED
from .parameters import DEMO_PARAMETERS

RETRY_INTERVAL_S = 0.25


class DemoNode(Node):
    def __init__(self, *, namespace: str = DEFAULT_NAMESPACE, **node_kwargs: object) -> None:
        super().__init__(DEMO_NODE, namespace=namespace, **node_kwargs)
        values = declare_parameters(self, DEMO_PARAMETERS)
        self._sequence = list(values["sequence"])
        self._hold_s = values["hold_time_s"]
        self._retry_s = values["retry_time_s"]
        self._answer_timeout_s = values["answer_timeout_s"]
        self._gesture_clients: dict[str, Client] = {
            name: self.create_client(Trigger, gesture_service(name)) for name in self._sequence
        }
        self._index = 0
        self._next_call_s = 0.0
        self._first_attempt_s: float | None = None
        self._pending = None
        self._sent_s = 0.0
        self._resent = False  # the current gesture's call went unanswered once and was sent again
        self.failures = 0
        self.results: list[tuple[str, str]] = []  # (gesture, its answer)
        self.finished = not self._sequence
        self._timer = self.create_timer(0.02, self._step)

    def _now_s(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _step(self) -> None:
        if self._pending is not None:
            if self._now_s() - self._sent_s > self._answer_timeout_s:
                self._unanswered()
            return
        if self._now_s() < self._next_call_s:
            return
        if self._index == len(self._sequence):
            self.finished = True  # the last gesture has been held too
            self._timer.cancel()
            self.get_logger().info(results_table(self.results))
            return
        name = self._sequence[self._index]
        client = self._gesture_clients[name]
        if not client.service_is_ready():
            return  # discovery still in progress; try again on the next tick
        if self._first_attempt_s is None:
            self._first_attempt_s = self._now_s()
        self._sent_s = self._now_s()
        self._pending = client.call_async(Trigger.Request())
        self._pending.add_done_callback(lambda future, name=name: self._answered(name, future.result()))

    def _unanswered(self) -> None:
        """Give up on the pending call (its answer, should it still come, is dropped): send it once
        more, at once and with a fresh ``retry_time_s``; a second one unanswered fails the gesture."""
        name = self._sequence[self._index]
        self._gesture_clients[name].remove_pending_request(self._pending)
        self._pending = None
        message = f"{name}: no answer within {self._answer_timeout_s:g} s"
        if self._resent:
            self._failed(name, f"{message}, twice")
            return
        self.get_logger().warning(f"{message}; calling again")
        self._resent = True
        self._first_attempt_s = None
        self._next_call_s = self._now_s()

    def _answered(self, name: str, result: Trigger.Response | None) -> None:
        self._pending = None
        if result is None or NOTHING_MOVED in result.message:
            self._refused(name, getattr(result, "message", f"{name}: no response"))
            return
        shown = result.message.removeprefix(f"{name}: ")
        self.results.append((name, shown))
        if result.success:
            self.get_logger().info(f"showing {name}: {shown}")
        else:
            self.get_logger().warning(f"showing {name}: {shown}")
        self._next_gesture()

    def _refused(self, name: str, message: str) -> None:
        """Call ``name`` again shortly while ``retry_time_s`` lasts; after it, report it failed."""
        now_s = self._now_s()
        if now_s - self._first_attempt_s < self._retry_s:
            self._next_call_s = now_s + RETRY_INTERVAL_S
            return
        self._failed(name, message)

    def _failed(self, name: str, message: str) -> None:
        self.failures += 1
        self.results.append((name, f"failed: {message.removeprefix(f'{name}: ')}"))
        self.get_logger().error(f"gesture {name} failed: {message}")
        self._next_gesture()

    def _next_gesture(self) -> None:
        self._index += 1
        self._first_attempt_s = None
        self._resent = False
        self._next_call_s = self._now_s() + self._hold_s


def results_table(results: list[tuple[str, str]]) -> str:
    """The demo's closing table: each gesture and what its answer said."""
    width = max((len(name) for name, _ in results), default=7)
    lines = [f"{'gesture':<{width}}  result", *(f"{name:<{width}}  {text}" for name, text in results)]
    return "demo finished:\n" + "\n".join(lines)


def main(args: list[str] | None = None) -> int:
    """Run the demo against a running graph, e.g. ``osor-demo``; exits once the sequence is shown."""
    rclpy.init(args=args)
    node = None
    try:
        node = DemoNode(parameter_overrides=file_overrides(args, DEMO_NODE, DEMO_PARAMETERS))
        spin_until_stopped(node, stopped=lambda: node.finished)
    except ValueError as error:  # configuration and parameter errors
        print(f"osor-demo: {error}", file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 1 if node is None or node.failures else 0


if __name__ == "__main__":
    sys.exit(main())

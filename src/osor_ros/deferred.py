"""Services that answer later than their callback returns, on any rclpy executor.

A gesture's answer comes when the move has settled, a second or more after the call. rclpy's
EventsExecutor (the graph's default, the cheapest measured) cannot await a coroutine callback, and
blocking the callback would stop the executor that must run the move. So the callback returns a
:class:`PendingAnswer` instead of a response; both executors then hand it to the service's
``send_response`` with the request's header, which keeps the header in it, and
``PendingAnswer.send`` answers the client with it whenever the result is known.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.service import Service


class PendingAnswer:
    """The answer to one request, to be sent once (later, or at once with ``send``)."""

    def __init__(self, service: Service) -> None:
        self._service = service
        self._header: Any = None
        self._response: Any = None
        self.sent = False

    def send(self, response: Any) -> None:
        """Answer the client (at most once; a second call is ignored)."""
        if self.sent:
            return
        self._response = response
        if self._header is not None:
            self._deliver()

    def _hold(self, header: Any) -> None:
        self._header = header
        if self._response is not None:
            self._deliver()

    def _deliver(self) -> None:
        self.sent = True
        Service.send_response(self._service, self._response, self._header)


def create_deferred_service(
    node: Node, srv_type: Any, name: str, callback: Callable[[Any, PendingAnswer], None], **kwargs: Any
) -> Service:
    """A service whose ``callback(request, answer)`` answers through ``answer.send(response)``, now
    or later; the callback must not block."""
    holder: dict[str, Service] = {}

    def on_request(request: Any, _response: Any) -> PendingAnswer:
        answer = PendingAnswer(holder["service"])
        callback(request, answer)
        return answer

    service = node.create_service(srv_type, name, on_request, **kwargs)
    holder["service"] = service

    def send_response(response: Any, header: Any) -> None:
        if isinstance(response, PendingAnswer):
            response._hold(header)
        else:
            Service.send_response(service, response, header)

    service.send_response = send_response  # the executors call it with the request's header
    return service

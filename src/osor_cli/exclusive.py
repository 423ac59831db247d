"""One graph per name: two ``osor up`` must not run the same node under the same namespace, or one
gesture call would move two hands.

Two checks, because DDS itself offers no lock. On this machine, each node this process will run
takes an ``flock`` on a file named after the ROS domain, the namespace and the node: certain and
immediate, released by the kernel when the process ends however it ends. Across machines
(``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``), the graph is searched for a node of the same name while
the simulated hand starts; discovery may take longer than that, so this one is a best effort.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path

from rclpy.node import Node

DISCOVERY_WAIT_S = 1.0  # how long the graph is searched at least


class StartError(RuntimeError):
    """The graph cannot start as asked."""


class GraphInUseError(StartError):
    """A node of this graph already runs under the namespace."""


def _lock_dir() -> Path:
    return Path(os.environ.get("XDG_RUNTIME_DIR") or tempfile.gettempdir())


def lock_path(domain_id: str, namespace: str, node: str) -> Path:
    return _lock_dir() / f"osor-graph-d{domain_id}{namespace.replace('/', '.')}.{node}.lock"


@contextlib.contextmanager
def node_locks(namespace: str, nodes: list[str]) -> Iterator[None]:
    """Hold the lock of every node in ``nodes`` under ``namespace`` (ROS_DOMAIN_ID's domain) while
    the block runs; GraphInUseError naming the node and the process holding it if one is taken."""
    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    with contextlib.ExitStack() as held:
        for node in nodes:
            path = lock_path(domain, namespace, node)
            handle = held.enter_context(path.open("a+"))
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                handle.seek(0)
                owner = handle.read().strip() or "another process"
                raise GraphInUseError(
                    f"{namespace}/{node} already runs on this machine (ROS domain {domain}, {owner}); stop it, "
                    "or run this graph under another --namespace (or ROS_DOMAIN_ID)"
                ) from None
            handle.truncate(0)
            handle.write(f"pid {os.getpid()}")
            handle.flush()
        yield


def find_running(probe: Node, namespace: str, nodes: list[str], wait: Callable[[], bool]) -> str | None:
    """The first of ``nodes`` already in the ROS graph under ``namespace``, looked for until ``wait()``
    is done and at least DISCOVERY_WAIT_S have passed; None if none appeared."""
    deadline = time.monotonic() + DISCOVERY_WAIT_S
    wanted = set(nodes)
    while True:
        for name, node_namespace in probe.get_node_names_and_namespaces():
            if node_namespace == namespace and name in wanted:
                return f"{namespace}/{name}"
        if time.monotonic() >= deadline and wait():
            return None
        time.sleep(0.05)

"""The simulated hand in real time on a pty, served by a background thread of this process."""

from __future__ import annotations

import contextlib
import threading
from collections.abc import Iterator

from osor_sim.firmware import ControllerFirmware
from osor_sim.pty_server import PtyServer


@contextlib.contextmanager
def serving(firmware: ControllerFirmware) -> Iterator[PtyServer]:
    """``firmware`` behind a pty until the block ends; then the server stops and the pty closes."""
    server = PtyServer(firmware)
    stop = threading.Event()
    thread = threading.Thread(target=server.run, args=(stop,), daemon=True)
    thread.start()
    try:
        yield server
    finally:
        stop.set()
        thread.join(timeout=2.0)
        server.close()

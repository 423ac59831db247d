"""``osor sim``: the simulated hand on a pseudo-terminal, until SIGINT or SIGTERM."""

from __future__ import annotations

import dataclasses
import os
import signal
import sys
import threading
from pathlib import Path

from osor_config.scenes import DEFAULT_SCENE, load_scene
from osor_sim.firmware import build_firmware
from osor_sim.pty_server import PtyServer
from osor_sim.settings import load_sim_settings

#: The first line ``osor sim`` prints starts with this, followed by the device path.
DEVICE_LINE_PREFIX = "osor-sim device: "


def _stop_when_orphaned(stop: threading.Event) -> None:
    """A simulated hand whose parent died (e.g. a killed ``osor up``) must not live on unseen."""
    parent = os.getppid()
    while not stop.wait(0.5):
        if os.getppid() != parent:
            stop.set()


def run_sim(link: Path | None, seed: int | None, scene: str = DEFAULT_SCENE) -> int:
    settings = load_sim_settings(scene=load_scene(scene))
    if seed is not None:
        settings = dataclasses.replace(settings, seed=seed)
    server = PtyServer(
        build_firmware(settings), link, report=lambda line: print(f"osor-sim: {line}", file=sys.stderr, flush=True)
    )
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    threading.Thread(target=_stop_when_orphaned, args=(stop,), daemon=True).start()
    print(f"{DEVICE_LINE_PREFIX}{server.device_path}", flush=True)
    if link is not None:
        print(f"osor-sim link: {link} -> {server.device_path}", flush=True)
    try:
        server.run(stop)
    finally:
        server.close()
    fw = server.firmware
    print(
        f"osor-sim: stopped; watchdog trips {fw.watchdog_trips}, frames dropped {fw.tx_frames_dropped} "
        f"(not read by the host: it stalled or had closed the port), overruns {server.overruns} "
        "(fell behind real time)",
        file=sys.stderr,
    )
    return 0

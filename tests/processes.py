"""``osor`` as a subprocess, the way the end-to-end tests start it."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def osor(
    *args: str,
    domain: int,
    cwd: Path = REPO,
    env: dict[str, str] | None = None,
    file_size_limit_bytes: int | None = None,
) -> subprocess.Popen:
    """``osor`` in a process group of its own, as a shell starts a command (``os.killpg`` then
    signals what a Ctrl-C at the terminal would), its DDS on this machine. With
    ``file_size_limit_bytes``, every file it and its children write stops growing there (a write
    beyond fails as on a full disk)."""
    environment = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", **(env or {}))
    limit = [] if file_size_limit_bytes is None else ["prlimit", f"--fsize={file_size_limit_bytes}"]
    return subprocess.Popen(
        [*limit, sys.executable, "-m", "osor_cli.main", *args],
        cwd=cwd,
        env=environment,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        process_group=0,
    )

"""ROS domains for tests. Each pytest worker owns a block of domain ids, so tests running side by
side (xdist workers) never share a domain: DDS would mix the two graphs' topics and services."""

from __future__ import annotations

import os

#: Domain ids a worker may use: its block's offsets below this.
DOMAINS_PER_WORKER = 24
#: Fast DDS maps ids up to 232 to ports; blocks start at 1 (0 is everyone's default).
_BLOCKS = 232 // DOMAINS_PER_WORKER

#: Offsets in a worker's block: in-process tests, then each module that starts graphs of its own.
IN_PROCESS = 0
END_TO_END = 1  # up to +12
END_TO_END_SAFETY = 14  # up to +3
REPLAY = 18  # up to +1
CALIBRATION = 20


def worker_domain(offset: int) -> int:
    """The domain at ``offset`` in this worker's block. Blocks are distinct within one run (up to
    ``_BLOCKS`` workers); a run's first block is drawn from its id, so two runs side by side rarely
    meet."""
    assert 0 <= offset < DOMAINS_PER_WORKER
    worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw"))
    run = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    first = int(run[:8], 16) if run else os.getpid()
    return 1 + ((first + worker) % _BLOCKS) * DOMAINS_PER_WORKER + offset

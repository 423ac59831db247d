"""Shared fixtures. DDS stays on this machine, each test process gets its own domain, and the run
has a table cache of its own.

The suite runs on pytest-xdist's workers (pyproject.toml: ``-n auto --dist loadgroup``; auto is one
more than the CPUs, below). Every test marked ``realtime`` (a pty, DDS, ``osor up`` as a
subprocess) joins one group, which one worker runs in order: two of them never share the CPUs, nor
a ROS domain. Those that run no hand in real time (``realtime(hand=False)``: a refusal, a replay,
a node without its hand) run beside the group, on the other workers' ROS domains (domains.py).
They and the simulated-time tests spread over the workers at a lower priority (nice
``LOW_NICENESS``): they only take CPU time the group leaves, so a graph that needs the CPUs has
them, as it would alone, and the time it spends waiting is not lost."""

from __future__ import annotations

import atexit
import compileall
import contextlib
import importlib.util
import os
import shutil
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings

from .domains import IN_PROCESS, worker_domain
from .ptyhand import serving

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ["ROS_DOMAIN_ID"] = str(worker_domain(IN_PROCESS))  # set in the controller too: workers inherit it
if "OSOR_CACHE_DIR" not in os.environ:
    # The run's own table cache (osor_config.table_cache), shared by its workers and the processes
    # they start, so the user's cache is neither read nor filled, and the first users compute.
    os.environ["OSOR_CACHE_DIR"] = tempfile.mkdtemp(prefix="osor-test-cache-")
    atexit.register(shutil.rmtree, os.environ["OSOR_CACHE_DIR"], ignore_errors=True)
if sys.dont_write_bytecode and "PYTEST_XDIST_WORKER" not in os.environ:
    # Under PYTHONDONTWRITEBYTECODE no process writes the package's bytecode, so each of the many
    # the suite starts (osor up and its children, the CLI) would compile every module it imports
    # again, about 0.2 s each. Compiled once here, they read it (the variable stops only writing).
    for package in Path(importlib.util.find_spec("osor_config").origin).resolve().parents[1].glob("osor_*/"):
        compileall.compile_dir(package, quiet=1)

from osor_actuator import HandModel, load_hand_model
from osor_kinematics import HandKinematics, load_hand_kinematics
from osor_sim.firmware import ControllerFirmware, build_firmware
from osor_sim.pty_server import PtyServer
from osor_sim.settings import SimSettings, load_sim_settings

# Hypothesis's per-example deadline times wall-clock: a test at low priority waits
# for the CPUs whenever a graph needs them, so its examples take what they take.
settings.register_profile("suite", deadline=None)
settings.load_profile("suite")

#: The niceness of every test but those that run a hand in real time (0, as a user's graph).
LOW_NICENESS = 10


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    """``-n auto``: one worker more than CPUs, for the CPU time the real-time tests leave idle while
    they wait (for discovery, for the hand to move)."""
    return len(os.sched_getaffinity(0)) + 1


def _runs_a_hand(item: pytest.Item) -> bool:
    marker = item.get_closest_marker("realtime")
    return marker is not None and marker.kwargs.get("hand", True)


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    niceness = 0 if _runs_a_hand(item) else LOW_NICENESS
    with contextlib.suppress(PermissionError):  # raising a thread's priority again takes privileges
        os.setpriority(os.PRIO_PROCESS, 0, niceness)  # the calling thread, and those it starts


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if _runs_a_hand(item):
            item.add_marker(pytest.mark.xdist_group("realtime"))


@pytest.fixture(scope="session")
def sim_settings() -> SimSettings:
    return load_sim_settings()


@pytest.fixture(scope="session")
def kinematics() -> HandKinematics:
    return load_hand_kinematics()


@pytest.fixture(scope="session")
def hand_model() -> HandModel:
    """The nominal hand (the simulator's hand is a seeded print of it, with spread)."""
    return load_hand_model()


@pytest.fixture
def firmware(sim_settings: SimSettings) -> ControllerFirmware:
    return build_firmware(sim_settings)


@pytest.fixture
def sim_server(firmware: ControllerFirmware) -> Iterator[PtyServer]:
    """The simulated hand running in real time on a pty, in a background thread."""
    with serving(firmware) as server:
        yield server


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)

"""``osor up`` as a subprocess, used from a separate process with plain rclpy, then its MCAP read back.

Real-time smoke tests of the whole graph (marked ``realtime``): processes, DDS, signals, installs."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from osor_driver.realtime import PARTLY_PREEMPTIBLE, kernel_preemption_model
from osor_msgs_py.convert import joint_positions_from_msg, ns_from_stamp
from osor_msgs_py.names import (
    DIAGNOSTICS_TOPIC,
    GESTURE_LIST_SERVICE,
    JOINT_STATES_TOPIC,
    PRESSURE_COMMAND_TOPIC,
)
from osor_record.channels import read_log_times
from osor_record.summary import summarize

from .domains import END_TO_END, worker_domain
from .processes import REPO, osor
from .rosutil import call, call_gesture, moved, reached, spin_until, user_node

pytestmark = pytest.mark.realtime


@pytest.fixture
def domain() -> int:
    """A domain of its own, different from the in-process tests' one."""
    return worker_domain(END_TO_END)


def _statuses(node, suffix: str) -> list[DiagnosticStatus]:
    """The /diagnostics statuses whose name ends in ``suffix``, kept as they arrive."""
    kept: list[DiagnosticStatus] = []

    def keep(array: DiagnosticArray) -> None:
        kept.extend(status for status in array.status if status.name.endswith(suffix))

    node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, keep, 10)
    return kept


def _latest(statuses: list[DiagnosticStatus]) -> dict[str, str]:
    return {v.key: v.value for v in statuses[-1].values} if statuses else {}


def _wait_until_idle(executor, links: list[DiagnosticStatus]) -> None:
    """Until the controller says it streams at its idle rate (the hand is at rest): its own IDLE
    bit, not a measured rate, which frames a starved simulated hand never sent lower too."""
    assert spin_until(executor, lambda: _latest(links).get("controller_idle") == "True", 20.0), links[-1:]


def test_the_ball_scene_closes_a_finger_on_the_ball_and_reports_the_grasp(domain, monkeypatch):
    """Across processes: the scene's ball in the simulated hand, its vented joints in the gesture
    node's plans, the stall on the ball in the answer and on /diagnostics, and what the simulated
    hand says of the ball once the hand rests."""
    process = osor("up", "--scene", "ball", "--duration", "60", domain=domain)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    try:
        with user_node("e2e_grasp") as (executor, node):
            reports, links = _statuses(node, "gestures: gesture"), _statuses(node, ": link")
            reply = call_gesture(executor, node, "fist", 30.0)
            assert reply.success and reply.message.startswith("fist: grasped in "), reply.message
            assert "held by contact: middle_proximal" in reply.message

            def grasp_reported() -> bool:
                values = _latest(reports)
                return values.get("state") == "grasped" and "middle_proximal" in values.get("held_by_contact", "")

            assert spin_until(executor, grasp_reported, 5.0), reports[-1:]
            _wait_until_idle(executor, links)
    finally:
        os.killpg(process.pid, signal.SIGINT)
        output, _ = process.communicate(timeout=30)
    assert process.returncode == 0, output
    assert "clamped" not in output  # the gestures leave the scene's vented chambers alone
    # The simulated hand's own word: the finger rests on the ball, which nothing opposes it on;
    # checking that once the hand rested cost the controller no watchdog trip.
    assert "osor-sim: ball: not carried (middle_distal touching, pressing " in output, output
    assert "osor-sim: stopped; watchdog trips 0," in output, output


def test_a_hook_scene_carries_its_ball_with_one_sequence_call(domain, monkeypatch):
    """The scene's sequence as one call: the hand opens, the ball is put against the palm, the
    finger curls under it; the answer names what holds it, and the simulated hand, once at rest,
    says the finger carries it."""
    process = osor("up", "--scene", "hook_ball_middle", "--duration", "60", domain=domain)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    try:
        with user_node("e2e_carry") as (executor, node):
            links = _statuses(node, ": link")
            reply = call_gesture(executor, node, "carry_ball_middle", 30.0)
            assert reply.success, reply.message
            assert "hook_ball_middle: grasped, held by contact: middle_proximal" in reply.message, reply.message
            _wait_until_idle(executor, links)
    finally:
        os.killpg(process.pid, signal.SIGINT)
        output, _ = process.communicate(timeout=30)
    assert process.returncode == 0, output
    assert re.search(r"osor-sim: ball: carried \(palm_base, (middle_proximal, )?middle_distal touching", output), output


def test_a_separate_process_reads_joint_states_and_calls_gestures(tmp_path, domain, monkeypatch, hand_model):
    """... and a Ctrl-C vents the pressurised hand, recorded, before the recording is finalised."""
    recording = tmp_path / "up.mcap"
    process = osor("up", "--duration", "60", "--record", str(recording), domain=domain)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    try:
        with user_node("e2e_user") as (executor, node):
            states: list[JointState] = []
            node.create_subscription(JointState, JOINT_STATES_TOPIC, states.append, 10)
            assert spin_until(executor, lambda: len(states) > 10, 30.0), "no joint states from osor up"
            names = call(executor, node.create_client(Trigger, GESTURE_LIST_SERVICE), Trigger.Request(), 15.0).message
            assert {"number_5", "fist", "relax"} <= set(names.split(", "))
            start = len(states)
            assert moved(call_gesture(executor, node, "number_5"))
            # documented: 200 Hz while the hand moves (25 at rest), less when the simulated hand,
            # short of CPU, skips frames; by the controller's clock, the median interval between
            # the states that show motion.
            during = states[start:]
            moving = [np.abs(np.nan_to_num(m.velocity)).max() > 0.05 for m in during]
            stamps_ns = np.array([ns_from_stamp(m.header.stamp) for m in during])
            intervals_s = np.diff(stamps_ns)[np.array(moving[1:]) & np.array(moving[:-1])] * 1e-9
            assert intervals_s.size > 50
            assert 60.0 < 1.0 / np.median(intervals_s) < 250.0
            from osor_gestures.library import load_gesture_library

            target = load_gesture_library()["number_5"].resolved_targets(hand_model.rest_angle_rad)
            arrived = spin_until(executor, lambda: reached(states, target), 20.0)
            assert arrived, np.rad2deg(joint_positions_from_msg(states[-1]) - target)
    finally:
        os.killpg(process.pid, signal.SIGINT)  # Ctrl-C: every process of the terminal's group gets it
        output, _ = process.communicate(timeout=30)
    assert process.returncode == 0, output
    assert "[osor.driver]: chambers vented" in output, output

    rows = {row.topic: row for row in summarize(recording)}
    for topic in ("/osor/joint_states", "/osor/chamber_pressures", "/osor/imu/palm_base", "/osor/pressure_command"):
        assert rows[topic].message_count > 0, topic
    with AnyReader([recording]) as reader:
        pressures = [c for c in reader.connections if c.topic == "/osor/chamber_pressures"]
        last = None
        for connection, _, raw in reader.messages(connections=pressures):
            last = reader.deserialize(raw, connection.msgtype)
    assert np.abs(last.data).max() < 2.5e3  # the recording ends with the vented hand


@pytest.mark.realtime(hand=False)
def test_record_without_a_path_names_a_new_file_by_the_start_time_each_run(tmp_path, domain):
    """The README's run command ends in ``--record``: run twice, it writes two files."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain + 9), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    for _ in range(2):
        result = subprocess.run(
            [sys.executable, "-m", "osor_cli.main", "up", "--nodes", "recorder", "--record", "--duration", "1"],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )
        assert result.returncode == 0, result.stdout + result.stderr
    files = sorted((tmp_path / "recordings").glob("osor_*.mcap"))
    assert len(files) == 2, files
    assert all(summarize(f).from_summary_section for f in files)


@pytest.mark.realtime(hand=False)
def test_bad_configuration_fails_fast_with_the_key(tmp_path, domain):
    config = tmp_path / "config"
    config.mkdir()
    for name in ("actuators.yaml", "kinematics.yaml", "gestures.yaml", "nodes.yaml"):
        (config / name).write_text((REPO / "config" / name).read_text())
    (config / "sim.yaml").write_text(
        (REPO / "config" / "sim.yaml").read_text().replace("telemetry_rate_hz: 1000", "telemetry_rate_hz: 5")
    )
    process = osor("--config-dir", str(config), "sim", domain=domain + 2)
    output, _ = process.communicate(timeout=30)
    assert process.returncode == 2
    assert "telemetry_rate_hz: 5 is outside [50, 2000]" in output


@pytest.mark.realtime(hand=False)
def test_info_reports_a_corrupt_recording_clearly(tmp_path, domain):
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 40)
    process = osor("info", str(broken), domain=domain + 3)
    output, _ = process.communicate(timeout=30)
    assert process.returncode == 1
    assert "broken.mcap: not an MCAP file" in output


@pytest.mark.realtime(hand=False)
def test_an_unreachable_port_exits_cleanly_and_still_finalises_the_recording(tmp_path, domain):
    recording = tmp_path / "failed.mcap"
    process = osor("up", "--port", "/dev/does-not-exist", "--record", str(recording), domain=domain + 4)
    output, _ = process.communicate(timeout=60)
    assert process.returncode == 1, output
    assert "cannot open '/dev/does-not-exist'" in output
    summary = summarize(recording)  # a complete MCAP file, not a truncated one
    assert summary.from_summary_section
    assert {row.topic for row in summary} <= {"/diagnostics"}  # at most the recorder's own report: no hand data


def _joint_state_log_times_s(recording: Path) -> np.ndarray:
    """The log times of the joint states in ``recording`` (system clock, s), read with rosbags."""
    with AnyReader([recording]) as reader:
        joints = [c for c in reader.connections if c.topic == "/osor/joint_states"]
        return np.array([log_time for _, log_time, _ in reader.messages(connections=joints)]) * 1e-9


def _closed_span_s(recording: Path) -> float:
    """How many seconds of joint states a recording in progress holds in complete records."""
    if not recording.exists():
        return 0.0
    times_ns = read_log_times(recording).get("/osor/joint_states", np.zeros(0))
    return (times_ns[-1] - times_ns[0]) * 1e-9 if len(times_ns) else 0.0


def _recover(recording: Path, output: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "osor_cli.main", "recover", str(recording), "-o", str(output)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_recording_killed_with_the_graph_is_recovered_but_for_its_last_second(tmp_path, domain):
    """SIGKILL (a power cut, an OOM kill) during ``osor up --record``: chunks are closed by time,
    so ``osor recover`` gets back all but the last second, in a file rosbags reads."""
    recording = tmp_path / "killed.mcap"
    process = osor("up", "--record", str(recording), domain=domain + 7)
    try:
        while "[osor.driver]: connected to" not in (line := process.stdout.readline()):
            assert line, "osor up ended before the driver connected"
        # The session to lose: until 2.5 s of joint states are in the file's closed chunks.
        deadline_s = time.monotonic() + 30.0
        while _closed_span_s(recording) < 2.5:
            assert time.monotonic() < deadline_s, "the recording holds no 2.5 s of joint states after 30 s"
            time.sleep(0.2)
    finally:
        killed_s = time.time()
        os.killpg(process.pid, signal.SIGKILL)
        process.communicate(timeout=30)
    recovered = tmp_path / "recovered.mcap"
    _recover(recording, recovered)
    times_s = _joint_state_log_times_s(recovered)
    assert times_s[-1] - times_s[0] > 2.0
    assert killed_s - times_s[-1] < 1.0  # lost: at most the chunk in progress


def test_a_disk_that_fills_mid_run_stops_the_recording_not_the_hand(tmp_path, domain, monkeypatch):
    """Files limited to 300 KiB (``prlimit --fsize``: a write beyond it fails as on a full disk): the
    recorder reports it once, joint states go on, ``osor up`` exits 1, and what was written recovers."""
    recording = tmp_path / "full.mcap"
    log_folder = {"ROS_LOG_DIR": str(tmp_path / "log")}  # ROS's own log files start empty too
    # At the full telemetry rate, not the idle one, so the disk fills and joint states go on within seconds.
    nodes = tmp_path / "nodes.yaml"
    packaged, replaced = re.subn(
        r"idle_telemetry_rate_hz: \d+", "idle_telemetry_rate_hz: 0", (REPO / "config" / "nodes.yaml").read_text()
    )
    assert replaced == 1
    nodes.write_text(packaged)
    process = osor(
        "up",
        "--record",
        str(recording),
        "--params",
        str(nodes),
        domain=domain + 8,
        env=log_folder,
        file_size_limit_bytes=300 * 1024,
    )
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain + 8))
    try:
        with user_node("full_disk_user") as (executor, node):
            states: list[JointState] = []
            recorder_errors: list[str] = []
            node.create_subscription(JointState, JOINT_STATES_TOPIC, states.append, 10)
            node.create_subscription(
                DiagnosticArray,
                DIAGNOSTICS_TOPIC,
                lambda m: recorder_errors.extend(
                    s.message for s in m.status if "recorder" in s.name and s.level == DiagnosticStatus.ERROR
                ),
                10,
            )
            assert spin_until(executor, lambda: bool(recorder_errors), 60.0), (
                "the recorder never reported the full disk"
            )
            after = len(states)
            assert spin_until(executor, lambda: len(states) > after + 400, 30.0), (
                "joint states stopped with the recording"
            )
    finally:
        os.killpg(process.pid, signal.SIGINT)
        output, _ = process.communicate(timeout=60)
    assert process.returncode == 1, output
    assert output.count(f"[osor.recorder]: recording to {recording} stopped") == 1, output
    assert "[osor.driver]: chambers vented" in output, output
    recovered = tmp_path / "recovered.mcap"
    _recover(recording, recovered)
    times_s = _joint_state_log_times_s(recovered)
    assert times_s[-1] - times_s[0] > 1.0


def test_the_graph_can_be_split_across_processes(tmp_path, domain, monkeypatch, hand_model):
    """Driver and recorder on one side (the driver in a child process), gestures on the other: DDS
    connects them."""
    recording = tmp_path / "split.mcap"
    hand_side = osor("up", "--nodes", "driver,recorder", "--record", str(recording), domain=domain + 5)
    # The planner side on the SingleThreadedExecutor, the hand side on the default EventsExecutor.
    planner_side = osor("up", "--nodes", "gestures", "--executor", "single", domain=domain + 5)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain + 5))
    try:
        with user_node("split_user") as (executor, node):
            states: list[JointState] = []
            node.create_subscription(JointState, JOINT_STATES_TOPIC, states.append, 10)
            recorded: list[int] = []  # the recorder's message count, once a second

            def keep(array: DiagnosticArray) -> None:
                for status in array.status:
                    if status.name.endswith(": recording"):
                        recorded.append(int({v.key: v.value for v in status.values}["messages"]))

            node.create_subscription(DiagnosticArray, "/diagnostics", keep, 10)

            # The driver (a child process of the hand side) and the recorder discover the planner
            # each on its own, and the recorder the driver: wait until both have joined the command
            # topic and the recorder takes in the resting hand's streams (at the idle rate), which only
            # the driver's process publishes.
            def joined() -> bool:
                streaming = len(recorded) >= 2 and recorded[-1] - recorded[-2] >= 40
                return bool(states) and node.count_subscribers(PRESSURE_COMMAND_TOPIC) >= 2 and streaming

            assert spin_until(executor, joined, 30.0), recorded
            from osor_gestures.library import load_gesture_library

            library = load_gesture_library()
            for gesture in ("fist", "open"):
                reply = call_gesture(executor, node, gesture, 30.0)
                assert moved(reply), reply.message
                target = library[gesture].resolved_targets(hand_model.rest_angle_rad)
                assert spin_until(executor, lambda t=target: reached(states, t), 20.0)  # slower on a loaded machine
    finally:
        for process in (planner_side, hand_side):
            process.send_signal(signal.SIGTERM)
        outputs = [process.communicate(timeout=30)[0] for process in (planner_side, hand_side)]
    assert planner_side.returncode == 0 and hand_side.returncode == 0, outputs
    rows = {row.topic: row for row in summarize(recording)}
    # The recorder records the driver's child process. Not the planner's commands: they come in
    # 0.6-s bursts, and when the recorder matches the planner's publisher (its own discovery, seen
    # by no other process) is a matter of seconds on a loaded machine.
    assert rows["/osor/joint_states"].message_count > 100


def _cpus_allowed(pid: int) -> set[int]:
    """The CPUs a process may run on, from its Cpus_allowed_list ("0-1,3")."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("Cpus_allowed_list:"):
            cpus = set()
            for part in line.split(":", 1)[1].strip().split(","):
                first, _, last = part.partition("-")
                cpus.update(range(int(first), int(last or first) + 1))
            return cpus
    raise AssertionError(f"no Cpus_allowed_list for {pid}")


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                found.append(int(entry.name))
    return found


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs")
def test_a_graph_given_one_cpu_runs_the_simulated_hand_on_the_others(domain):
    """As under ``taskset -c 0 osor up``: the simulated hand, a stand-in for a device, does not
    compete with the driver for its core."""
    graph_cpu = min(os.sched_getaffinity(0))
    pinned = f"import os, sys; os.sched_setaffinity(0, {{{graph_cpu}}}); os.execv(sys.executable, sys.argv[1:])"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain + 6), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    command = [sys.executable, "-c", pinned, sys.executable, "-m", "osor_cli.main", "up", "--nodes", "driver"]
    process = subprocess.Popen(command, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert process.stdout.readline().startswith("osor up: simulated hand on"), "the simulated hand did not start"
        (simulator,) = _children(process.pid)
        assert _name(simulator) == "osor-sim"
        assert _cpus_allowed(process.pid) == {graph_cpu}
        simulator_cpus = _cpus_allowed(simulator)  # what a cpuset allows of the others
        assert simulator_cpus and graph_cpu not in simulator_cpus
    finally:
        process.send_signal(signal.SIGTERM)
        output = process.communicate(timeout=30)[0]
    assert process.returncode == 0, output


def _name(pid: int) -> str:
    return Path(f"/proc/{pid}/comm").read_text().strip()


def _connected_graph(process: subprocess.Popen) -> tuple[list[str], int, int]:
    """(the output so far, the driver's and the simulated hand's pids) of an ``osor up`` once its
    driver has connected."""
    lines: list[str] = []
    while not any("[osor.driver]: connected to" in line for line in lines[-1:]):
        lines.append(process.stdout.readline())
        assert lines[-1], "".join(lines)  # osor up ended before the driver connected
    children = _children(process.pid)
    (driver,) = [pid for pid in children if _name(pid) == "osor-driver"]
    (simulator,) = [pid for pid in children if _name(pid) == "osor-sim"]
    return lines, driver, simulator


def _gone(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"  # exited, not reaped
    except FileNotFoundError:
        return True


def test_the_driver_runs_in_a_process_of_its_own_and_stops_when_osor_up_is_killed(domain):
    """Nothing shares the driver's interpreter; it runs real-time where permitted; and a killed
    ``osor up`` (SIGKILL: no orderly shutdown) leaves neither the driver nor the simulator behind."""
    process = osor("up", "--duration", "60", domain=domain + 8)
    try:
        lines, driver, simulator = _connected_graph(process)
        assert os.getpgid(driver) != os.getpgid(process.pid)  # a Ctrl-C reaches only osor up, which orders the stop
        realtime = os.sched_getscheduler(driver) == os.SCHED_FIFO
    finally:
        process.kill()
    output = "".join(lines) + process.communicate(timeout=60)[0]  # the pipe closes as the children exit
    deadline = time.monotonic() + 10.0  # ... a moment before they are gone from /proc
    while not (_gone(driver) and _gone(simulator)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _gone(driver) and _gone(simulator), output
    assert realtime or "real-time scheduling (SCHED_FIFO 50) is not permitted here" in output, output
    partly = realtime and kernel_preemption_model() in PARTLY_PREEMPTIBLE
    assert ("this kernel preempts only partly" in output) == partly, output
    assert "osor up: the graph this driver served is gone; stopping" in output, output


_NOT_PERMITTED_PROBE = """
import os, resource
from osor_driver.realtime import enter_realtime
resource.setrlimit(resource.RLIMIT_RTPRIO, (0, 0))
if os.geteuid() == 0:  # root may always: drop to nobody, as an unprivileged user runs it
    os.setgid(65534)
    os.setuid(65534)
print(enter_realtime(50), os.sched_getscheduler(0) == os.SCHED_OTHER)
"""


@pytest.mark.realtime(hand=False)
def test_real_time_scheduling_that_is_not_permitted_is_reported_and_skipped():
    probe = subprocess.run(
        [sys.executable, "-c", _NOT_PERMITTED_PROBE], check=False, capture_output=True, text=True, cwd=REPO
    )
    assert probe.returncode == 0, probe.stderr
    assert probe.stdout.split() == ["False", "True"]


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs")
def test_driver_cpus_gives_the_driver_its_cpus_and_everything_else_the_others(domain):
    driver_cpu = max(os.sched_getaffinity(0))
    process = osor("up", "--duration", "60", "--driver-cpus", str(driver_cpu), domain=domain + 9)
    try:
        lines, driver, simulator = _connected_graph(process)
        assert _cpus_allowed(driver) == {driver_cpu}
        for other in (process.pid, simulator):
            assert _cpus_allowed(other) and driver_cpu not in _cpus_allowed(other)
    finally:
        process.send_signal(signal.SIGTERM)
    output = "".join(lines) + process.communicate(timeout=60)[0]
    assert process.returncode == 0, output


@pytest.mark.realtime(hand=False)
def test_driver_cpus_outside_the_allowed_ones_are_refused(domain):
    every_cpu = ",".join(str(cpu) for cpu in sorted(os.sched_getaffinity(0)))
    process = osor("up", "--driver-cpus", every_cpu, domain=domain + 10)
    output = process.communicate(timeout=60)[0]
    assert process.returncode == 1, output
    assert "leaving at least one for the rest" in output, output


@pytest.mark.realtime(hand=False)
def test_each_node_runs_on_its_own_from_its_entry_point(domain, monkeypatch):
    """``osor-driver`` given a port it cannot open says so and exits 1; ``osor-gestures`` serves its
    gestures until Ctrl-C, then exits 0."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain + 11), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    driver = subprocess.run(
        [sys.executable, "-m", "osor_driver.node", "--ros-args", "-p", "port:=/dev/does-not-exist"],
        env=env, capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert driver.returncode == 1 and "cannot open '/dev/does-not-exist'" in driver.stderr, driver.stderr
    gestures = subprocess.Popen(
        [sys.executable, "-m", "osor_gestures.node"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain + 11))
    try:
        with user_node("entry_point_user") as (executor, node):
            names = call(executor, node.create_client(Trigger, GESTURE_LIST_SERVICE), Trigger.Request(), 30.0).message
            assert "number_5" in names.split(", ")
    finally:
        gestures.send_signal(signal.SIGINT)
        output = gestures.communicate(timeout=30)[0]
    assert gestures.returncode == 0, output

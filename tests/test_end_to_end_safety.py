"""``osor up`` as a user meets it, as a subprocess with a separate rclpy process: the documented
maximum held without a fault, gestures refused while the driver refuses commands, the simulated
hand's stable link after a port loss, two hands on one network, the demo from a regular install in
another folder to a complete recording, and configuration mistakes found before anything starts."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from osor_msgs_py.convert import chamber_array_from_msg, chamber_array_msg, joint_positions_from_msg
from osor_msgs_py.names import (
    CHAMBER_PRESSURES_TOPIC,
    DIAGNOSTICS_TOPIC,
    DRIVER_STATE_TOPIC,
    ENABLE_SERVICE,
    ESTOP_SERVICE,
    JOINT_STATES_TOPIC,
    PRESSURE_COMMAND_TOPIC,
    PRESSURE_SETPOINTS_TOPIC,
    gesture_service,
)
from osor_msgs_py.qos import COMMAND_QOS, LATCHED_QOS
from osor_record.channels import read_log_times
from osor_record.summary import summarize

from .domains import END_TO_END_SAFETY, worker_domain
from .processes import REPO, osor
from .rosutil import call, call_gesture, moved, spin_until, user_node

pytestmark = pytest.mark.realtime


def _stop(process: subprocess.Popen) -> str:
    if process.poll() is None:
        os.killpg(process.pid, signal.SIGINT)
    return process.communicate(timeout=60)[0]


@pytest.fixture
def domain() -> int:
    return worker_domain(END_TO_END_SAFETY)


def test_the_maximum_holds_without_a_fault_and_gestures_are_refused_during_an_estop(domain, monkeypatch):
    """140 kPa on every chamber, the documented maximum, held for 5 s without tripping the
    overpressure guard (regulation ripple stays inside the controller's margin); then an e-stop: a
    gesture call answers success false with the driver's reason; enabled again, it moves the hand."""
    process = osor("up", "--duration", "90", domain=domain)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    try:
        with user_node("max_user") as (executor, node):
            pressures: list[np.ndarray] = []
            states: list[DiagnosticStatus] = []
            safety: list[str] = []
            node.create_subscription(
                Float64MultiArray, CHAMBER_PRESSURES_TOPIC, lambda m: pressures.append(chamber_array_from_msg(m)), 10
            )
            node.create_subscription(DiagnosticStatus, DRIVER_STATE_TOPIC, states.append, LATCHED_QOS)
            node.create_subscription(
                DiagnosticArray,
                DIAGNOSTICS_TOPIC,
                lambda m: safety.extend(s.message for s in m.status if s.name.endswith("safety")),
                10,
            )
            sent: list[np.ndarray] = []
            node.create_subscription(
                Float64MultiArray,
                PRESSURE_SETPOINTS_TOPIC,
                lambda m: sent.append(chamber_array_from_msg(m)),
                LATCHED_QOS,
            )
            command = node.create_publisher(Float64MultiArray, PRESSURE_COMMAND_TOPIC, COMMAND_QOS)
            accepting = lambda: bool(states) and states[-1].message == "accepting commands"  # noqa: E731
            assert spin_until(executor, lambda: accepting() and command.get_subscription_count() > 0, 30.0)
            # Published until the driver acts on it: the publisher may see the driver's subscription a
            # moment before the driver's side has matched the publisher, and drop what comes first.
            holding = lambda: bool(pressures) and pressures[-1].min() > 135e3  # noqa: E731
            for _ in range(20):
                command.publish(chamber_array_msg(np.full(12, 140e3)))
                if spin_until(executor, holding, 1.0):
                    break
            assert spin_until(executor, holding, 15.0), (
                len(pressures),
                pressures[-1:],
                sent[-1:],
                states[-1].message,
                safety[-3:],
            )
            spin_until(executor, lambda: False, 5.0)
            assert accepting() and safety and safety[-1] == "enabled", (states[-1].message, safety[-3:])
            assert np.abs(pressures[-1] - 140e3).max() < 3e3

            assert call(executor, node.create_client(Trigger, ESTOP_SERVICE), Trigger.Request()).success
            assert spin_until(executor, lambda: not accepting(), 5.0)
            refused = call(executor, node.create_client(Trigger, gesture_service("number_8")), Trigger.Request())
            assert not refused.success and "e-stop latched" in refused.message, refused.message
            assert call(executor, node.create_client(SetBool, ENABLE_SERVICE), SetBool.Request(data=True)).success
            assert spin_until(executor, accepting, 5.0)
            assert moved(call_gesture(executor, node, "number_8"))
    finally:
        output = _stop(process)
    assert process.returncode == 0, output
    assert "overpressure" not in output, output


def test_after_a_port_loss_the_driver_reconnects_to_the_link_it_was_given(domain, tmp_path):
    """``--sim-link``: the driver is given the stable link, not the pty behind it, and comes back
    through it when the device returns."""
    config = tmp_path / "config"
    assert (
        subprocess.run([sys.executable, "-m", "osor_cli.main", "config", "export", str(config)], check=False).returncode
        == 0
    )
    sim = config / "sim.yaml"
    sim.write_text(sim.read_text().replace("port_loss_at_s: null", "port_loss_at_s: 2.0"))
    link = tmp_path / "hand"
    process = osor("--config-dir", str(config), "up", "--nodes", "driver", "--sim-link", str(link), domain=domain + 1)
    lines: list[str] = []
    try:
        while not any("reconnected" in line for line in lines[-1:]):
            lines.append(process.stdout.readline())
            assert lines[-1], "".join(lines)
    finally:
        output = "".join(lines) + _stop(process)
    assert f"osor up: simulated hand on {link}" in output
    assert f"connected to {link}" in output and "serial link lost" in output, output
    assert process.returncode == 0, output


def test_a_second_graph_on_a_name_in_use_refuses_and_another_namespace_runs_beside_it(domain, monkeypatch, hand_model):
    """Two hands on one network: a second ``osor up`` under /osor refuses with a clear message; one
    under /right_hand starts, and a fist called on /osor moves only the /osor hand."""
    first = osor("up", "--duration", "90", domain=domain + 2)
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain + 2))
    second = right = None
    try:
        with user_node("two_hands") as (executor, node):
            left_states: list[JointState] = []
            right_states: list[JointState] = []
            node.create_subscription(JointState, JOINT_STATES_TOPIC, left_states.append, 10)
            node.create_subscription(JointState, f"/right_hand/{JOINT_STATES_TOPIC}", right_states.append, 10)
            assert spin_until(executor, lambda: bool(left_states), 30.0)
            assert np.isfinite(joint_positions_from_msg(left_states[0])).all()  # no unknown joint, from the first
            second = osor("up", "--duration", "30", domain=domain + 2)
            refused = second.communicate(timeout=60)[0]
            assert second.returncode == 1, refused
            assert "/osor/driver already runs" in refused and "--namespace" in refused, refused
            assert "simulated hand on" not in refused  # refused before starting anything
            assert "[osor.driver]" not in refused  # its driver's process, already started, never connected
            right = osor("up", "--namespace", "right_hand", "--duration", "90", domain=domain + 2)
            assert spin_until(executor, lambda: bool(right_states), 30.0)
            right_before = joint_positions_from_msg(right_states[-1])
            left_before = joint_positions_from_msg(left_states[-1])
            assert moved(call_gesture(executor, node, "fist", 30.0))
            # Waited for by condition: two graphs and their simulated hands share the CPUs here.
            closed = lambda: np.abs(joint_positions_from_msg(left_states[-1]) - left_before).max() > np.deg2rad(20)  # noqa: E731
            assert spin_until(executor, closed, 15.0), np.rad2deg(
                joint_positions_from_msg(left_states[-1]) - left_before
            )
            assert np.abs(joint_positions_from_msg(right_states[-1]) - right_before).max() < np.deg2rad(3)
    finally:
        outputs = [_stop(p) for p in (first, right) if p is not None]
    assert first.returncode == 0 and right.returncode == 0, outputs


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The project installed as a user installs it (``pip install .``, not editable), into a folder
    of its own, without its dependencies (the test environment has them). Built by the backend
    the test extras install, not in an isolated environment of its own, which pip would set up
    again for every run."""
    target = tmp_path_factory.mktemp("installed")
    install = [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation"]
    subprocess.run(
        [*install, "--target", str(target), str(REPO)],
        check=True,
        capture_output=True,
    )
    return target


def test_a_regular_install_runs_the_demo_from_another_folder_to_a_complete_recording(installed, tmp_path, domain):
    """No ./config there and no checkout behind it: the configuration comes with the package."""
    env = {"PYTHONPATH": str(installed)}
    where = subprocess.run(
        [sys.executable, "-c", "import osor_config.loader as l; print(l.default_config_dir())"],
        cwd=tmp_path,
        env=dict(os.environ, **env),
        capture_output=True,
        text=True,
        check=True,
    ).stdout.strip()
    assert where.startswith(str(installed)), where
    # The packaged parameters with gestures moved faster and not held: the same demo, sooner.
    nodes = (Path(where) / "nodes.yaml").read_text()
    for packaged, faster in (
        ("transition_time_s: 0.6", "transition_time_s: 0.3"),
        ("hold_time_s: 0.5", "hold_time_s: 0"),
    ):
        assert nodes.count(packaged) == 1, packaged
        nodes = nodes.replace(packaged, faster)
    (tmp_path / "nodes.yaml").write_text(nodes)
    process = osor(
        "up", "--demo", "--record", "demo.mcap", "--params", "nodes.yaml", domain=domain + 3, cwd=tmp_path, env=env
    )  # fmt: skip
    output = process.communicate(timeout=180)[0]
    assert process.returncode == 0, output
    assert output.count("[osor.demo]: showing number_") == 10, output
    # The demo's first gesture waits for the driver, and every gesture reaches the hand: nothing is
    # refused, no fault latched, nothing cut short.
    assert output.index("[osor.driver]: connected to") < output.index("[osor.demo]: showing number_0")
    assert "failed" not in output and "rejected" not in output, output
    assert "do not follow their setpoints" not in output, output
    _assert_complete(tmp_path / "demo.mcap", output)


def _assert_complete(recording: Path, output: str) -> None:
    """Every topic of the graph recorded, at the documented rates' ratios, without a hole."""
    rows = {row.topic: row for row in summarize(recording)}
    # The documented rates (200, 100 and 50 Hz) are decimations of the same telemetry frames, so they
    # stand 2 : 1 : 0.5 whatever the machine: a simulated hand short of CPU skips frames to keep real
    # time, which lowers every rate alike. A hand at rest (before the first gesture, after the last)
    # streams at the idle rate, and every topic publishes each idle frame: a little more of each.
    states = rows["/osor/joint_states"].message_count
    assert 0.49 * states < rows["/osor/chamber_pressures"].message_count < 0.6 * states
    assert 0.245 * states < rows["/osor/imu/palm_base"].message_count < 0.35 * states
    joint_times_s = read_log_times(recording)["/osor/joint_states"] * 1e-9
    # No hole a recorder could leave: one that stalled for longer than its queues hold (1000
    # messages, 5 s of joint states) would lose messages. A hole also opens when the stream
    # pauses: a simulated hand or a driver process short of CPU on a loaded machine, whose late
    # frames the driver then withholds as not fresh; that stays under 2.5 s.
    gaps_s = np.diff(joint_times_s)
    worst = int(np.argmax(gaps_s))
    # Which side stalled (the simulated hand's own count of overruns, the driver's warnings) is in
    # the graph's output.
    assert gaps_s[worst] < 2.5, (
        f"no joint_states for {gaps_s[worst]:.2f} s from {joint_times_s[worst] - joint_times_s[0]:.1f} s "
        f"into the recording\n{output}"
    )
    assert len([t for t in rows if t.startswith("/osor/imu/")]) == 13
    assert rows["/osor/pressure_command"].message_count > 10


@pytest.mark.realtime(hand=False)
def test_a_misspelled_parameter_stops_osor_up_before_anything_starts(tmp_path, domain):
    nodes = tmp_path / "nodes.yaml"
    nodes.write_text((REPO / "config" / "nodes.yaml").read_text().replace("max_pressure_kpa:", "max_presure_kpa:"))
    process = osor("up", "--params", str(nodes), domain=domain + 4)
    output = process.communicate(timeout=60)[0]
    assert process.returncode == 2, output
    assert "unknown parameter 'max_presure_kpa'; did you mean 'max_pressure_kpa'?" in output, output
    assert "simulated hand" not in output and "[osor." not in output, output

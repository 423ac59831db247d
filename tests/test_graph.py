"""The whole graph in one process over real DDS: driver on the simulated hand, gestures, recorder."""

from __future__ import annotations

import contextlib
import re

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from osor_driver.node import DriverNode
from osor_gestures.library import load_gesture_library
from osor_gestures.node import GestureNode
from osor_gestures.planner import plan_gesture
from osor_msgs_py.convert import chamber_array_from_msg, chamber_array_msg
from osor_msgs_py.names import (
    DEFAULT_NAMESPACE,
    DIAGNOSTICS_TOPIC,
    GESTURE_COMMAND_TOPIC,
    GESTURE_LIST_SERVICE,
    HAND_MARKERS_TOPIC,
    JOINT_STATES_TOPIC,
    PRESSURE_COMMAND_TOPIC,
    PRESSURE_SETPOINTS_TOPIC,
    SENSOR_TOPICS,
    TOPIC_TYPES,
    gesture_service,
    qualified,
)
from osor_msgs_py.qos import COMMAND_QOS, LATCHED_QOS, SENSOR_CONSUMER_QOS, STATE_QOS
from osor_record.node import RecorderNode
from osor_record.ros_types import message_class

from .ptyhand import serving
from .rosutil import call, call_gesture, moved, reached, spin_until

pytestmark = pytest.mark.realtime


@pytest.fixture
def graph(sim_server, kinematics, hand_model, tmp_path):
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    recording = tmp_path / "graph.mcap"
    recorder = RecorderNode(context=context, parameter_overrides=[Parameter("path", value=str(recording))])
    driver = DriverNode(
        kinematics, context=context, parameter_overrides=[Parameter("port", value=sim_server.device_path)]
    )
    gestures = GestureNode(
        load_gesture_library(),
        kinematics,
        context=context,
        parameter_overrides=[Parameter("transition_time_s", value=0.3)],
    )
    user = rclpy.create_node("test_user", namespace=DEFAULT_NAMESPACE, context=context)
    for node in (recorder, driver, gestures, user):
        executor.add_node(node)
    yield executor, driver, recorder, user, recording
    executor.remove_node(gestures)
    driver.shutdown()
    recorder.close()
    executor.shutdown()
    for node in (recorder, driver, gestures, user):
        node.destroy_node()
    rclpy.try_shutdown(context=context)


def test_gesture_call_moves_the_joints_and_everything_is_recorded(graph, hand_model):
    executor, driver, recorder, user, recording = graph
    states: list[JointState] = []
    setpoints: list[Float64MultiArray] = []
    user.create_subscription(JointState, JOINT_STATES_TOPIC, states.append, STATE_QOS)
    user.create_subscription(Float64MultiArray, PRESSURE_SETPOINTS_TOPIC, setpoints.append, LATCHED_QOS)
    assert spin_until(executor, lambda: len(states) > 20, 5.0)

    listing = call(executor, user.create_client(Trigger, GESTURE_LIST_SERVICE), Trigger.Request())
    assert "number_5" in listing.message.split(", ")
    reply = call_gesture(executor, user, "number_5")
    assert moved(reply), reply.message
    assert reply.message.startswith("number_5: "), reply.message

    target = load_gesture_library()["number_5"].resolved_targets(hand_model.rest_angle_rad)
    assert spin_until(executor, lambda: reached(states, target), 20.0)  # slower on a loaded machine

    # /diagnostics tells what the gesture node did, as its answer did.
    gesture_reports: list = []

    def keep_gesture_reports(array: DiagnosticArray) -> None:
        gesture_reports.extend(status for status in array.status if status.name.endswith("gestures: gesture"))

    user.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, keep_gesture_reports, 10)
    assert spin_until(executor, lambda: bool(gesture_reports), 3.0)
    values = {value.key: value.value for value in gesture_reports[-1].values}
    assert values["gesture"] == "number_5" and gesture_reports[-1].message == reply.message
    assert (values["state"] in ("reached", "grasped")) == reply.success

    # The closed loop keeps trimming the command; the latched setpoints follow what the driver sent.
    def in_force() -> bool:
        return bool(setpoints) and np.allclose(
            chamber_array_from_msg(setpoints[-1]), driver.core.last_command.pressure_pa
        )

    assert spin_until(executor, in_force, 2.0)

    # Bad commands are rejected with a reason and change nothing (relaxed: the closed loop trims nothing).
    assert call_gesture(executor, user, "relax").success
    assert spin_until(executor, lambda: not driver.core.last_command.pressure_pa.any(), 2.0)  # the ramp's last step
    publisher = user.create_publisher(Float64MultiArray, PRESSURE_COMMAND_TOPIC, COMMAND_QOS)
    before = driver.core.last_command.pressure_pa.copy()
    bad = Float64MultiArray(data=[1.0] * 5)
    nan = chamber_array_msg(np.full(12, np.nan))
    assert spin_until(executor, lambda: publisher.get_subscription_count() >= 2, 5.0)
    for msg in (bad, nan):
        publisher.publish(msg)
    spin_until(executor, lambda: False, 0.3)
    np.testing.assert_array_equal(driver.core.last_command.pressure_pa, before)

    # The hand's markers are drawn only while someone watches them.
    markers: list[MarkerArray] = []
    user.create_subscription(MarkerArray, HAND_MARKERS_TOPIC, markers.append, 1)
    assert spin_until(executor, lambda: len(markers) >= 3, 5.0)
    last = markers[-1].markers
    assert 1 <= len(last) <= 8 and all(m.header.frame_id == "palm_base" and len(m.points) >= 2 for m in last)

    # A gesture by name on the command topic moves the hand as its service would.
    commands = user.create_publisher(String, GESTURE_COMMAND_TOPIC, COMMAND_QOS)
    assert spin_until(executor, lambda: commands.get_subscription_count() >= 1, 5.0)
    commands.publish(String(data="number_8"))
    plan = plan_gesture(load_gesture_library()["number_8"], hand_model).pressure_pa
    # What the driver is told (the joints of this one-process graph go unmeasured for long stretches).
    sent = lambda: np.array_equal(np.sign(driver.core.last_command.pressure_pa.round(-3)), np.sign(plan.round(-3)))  # noqa: E731
    assert spin_until(executor, sent, 10.0)

    assert driver.shutdown()
    spin_until(executor, lambda: False, 0.2)
    recorder.close()
    with AnyReader([recording]) as reader:
        topics = {c.topic for c in reader.connections}
        assert {
            "/osor/joint_states",
            "/osor/pressure_command",
            "/osor/chamber_pressures",
            "/osor/imu/thumb_distal",
            "/osor/pressure_setpoints",
            "/osor/driver_state",
        } <= topics
        assert topics <= {qualified(topic) for topic in TOPIC_TYPES}
        count = 0
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            count += 1
    assert count == recorder.recording.messages > 100


def test_estop_latches_until_enabled_and_parameters_are_validated(graph):
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import SetBool

    from osor_msgs_py.names import DIAGNOSTICS_TOPIC, ENABLE_SERVICE, ESTOP_SERVICE

    executor, driver, _, user, _ = graph
    publisher = user.create_publisher(Float64MultiArray, PRESSURE_COMMAND_TOPIC, COMMAND_QOS)
    assert spin_until(executor, lambda: publisher.get_subscription_count() >= 2, 5.0)

    assert call(executor, user.create_client(Trigger, ESTOP_SERVICE), Trigger.Request()).success
    assert not driver.core.enabled
    publisher.publish(chamber_array_msg(np.full(12, 50e3)))
    spin_until(executor, lambda: False, 0.3)
    assert not driver.core.target_pa.any()  # refused while latched
    assert driver.core.counters.commands_rejected >= 1
    reply = call(executor, user.create_client(SetBool, ENABLE_SERVICE), SetBool.Request(data=True))
    assert reply.success and driver.core.enabled
    publisher.publish(chamber_array_msg(np.full(12, 50e3)))
    assert spin_until(executor, lambda: driver.core.target_pa.min() == 50e3, 2.0)

    setter = user.create_client(SetParameters, "/osor/driver/set_parameters")
    bad = Parameter("max_pressure_kpa", value=[150.0] * 12).to_parameter_msg()  # above the controller's 140
    result = call(executor, setter, SetParameters.Request(parameters=[bad])).results[0]
    assert not result.successful and "controller" in result.reason
    lower = Parameter("max_pressure_kpa", value=[40.0] * 12).to_parameter_msg()
    assert call(executor, setter, SetParameters.Request(parameters=[lower])).results[0].successful
    assert driver.core.target_pa.max() == 40e3  # the running target was clamped to the new limit
    # An integer where a float is expected, as `ros2 param set /osor/driver slew_kpa_per_s 500` sends it.
    integer = Parameter("slew_kpa_per_s", value=500).to_parameter_msg()
    assert call(executor, setter, SetParameters.Request(parameters=[integer])).results[0].successful
    assert driver.get_parameter("slew_kpa_per_s").value == 500.0 and driver.core.settings.slew_pa_per_s == 500e3

    reports: list[DiagnosticArray] = []
    user.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, reports.append, 10)
    driver_reports = lambda: [r for r in reports if r.status[0].name.startswith("/osor/driver")]  # noqa: E731
    assert spin_until(executor, lambda: bool(driver_reports()), 3.0)  # the recorder reports here too
    report = driver_reports()[-1]
    names = {status.name for status in report.status}
    assert names == {"/osor/driver: link", "/osor/driver: safety", "/osor/driver: chambers", "/osor/driver: imus"}
    link = next(s for s in report.status if s.name == "/osor/driver: link")
    values = {kv.key: kv.value for kv in link.values}
    # Plausible, not fast: here the driver shares one interpreter with the recorder, the gesture node
    # and this test (under osor up it has a process of its own); a slow phase of the machine has
    # measured 54 ms.
    assert 0 < float(values["latency_p99_ms"]) < 250
    assert values["low_latency_mode"] == "not available on this port"  # a pty refuses ASYNC_LOW_LATENCY


@pytest.mark.realtime(hand=False)
def test_a_gesture_without_a_driver_is_refused_with_the_reason(hand_model):
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    gestures = GestureNode(load_gesture_library(), context=context)
    user = rclpy.create_node("lonely_user", namespace=DEFAULT_NAMESPACE, context=context)
    for node in (gestures, user):
        executor.add_node(node)
    try:
        reply = call(executor, user.create_client(Trigger, gesture_service("fist")), Trigger.Request())
        assert not reply.success
        assert reply.message == "fist: nothing moved: no driver is running (nothing publishes its state)"
    finally:
        executor.shutdown()
        for node in (gestures, user):
            node.destroy_node()
        rclpy.try_shutdown(context=context)


@contextlib.contextmanager
def _driver_and_user(sim_server, kinematics, user_name: str, *overrides: Parameter):
    """A driver on the simulated hand and a user node, on one context and executor."""
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    port = Parameter("port", value=sim_server.device_path)
    driver = DriverNode(kinematics, context=context, parameter_overrides=[port, *overrides])
    user = rclpy.create_node(user_name, namespace=DEFAULT_NAMESPACE, context=context)
    for node in (driver, user):
        executor.add_node(node)
    try:
        yield executor, user
    finally:
        driver.shutdown()
        executor.shutdown()
        for node in (driver, user):
            node.destroy_node()
        rclpy.try_shutdown(context=context)


@pytest.fixture
def slow_sim_server(sim_settings):
    """The simulated hand at 250 Hz, in this process: it shares the interpreter with the driver and
    the executor here (not so under ``osor up``), and at 1 kHz on a busy machine the driver falls
    behind, so that its frames come late and, as they must, are not published as fresh."""
    import dataclasses

    from osor_sim.firmware import build_firmware

    with serving(build_firmware(dataclasses.replace(sim_settings, telemetry_rate_hz=250))) as server:
        yield server


def test_fused_orientations_are_published_when_asked(slow_sim_server, kinematics):
    from sensor_msgs.msg import Imu

    orientations = Parameter("publish_orientations", value=True)
    with _driver_and_user(slow_sim_server, kinematics, "orientation_user", orientations) as (executor, user):
        received: list[Imu] = []
        user.create_subscription(Imu, "imu/index_distal", received.append, STATE_QOS)
        assert spin_until(executor, lambda: len(received) > 5, 10.0)
        q = received[-1].orientation
        assert received[-1].orientation_covariance[0] != -1.0
        assert abs(np.linalg.norm([q.w, q.x, q.y, q.z]) - 1.0) < 1e-9


def test_sensor_streams_are_offered_reliable_and_reach_a_best_effort_consumer(sim_server, kinematics):
    """REP 2003: the driver offers its sensor streams reliable, so plain subscriptions match, and a
    consumer subscribing best effort (the cheaper one for the driver) receives every one of them."""
    from rclpy.qos import ReliabilityPolicy

    with _driver_and_user(sim_server, kinematics, "sensor_consumer") as (executor, user):
        received = dict.fromkeys(SENSOR_TOPICS, 0)
        for topic in SENSOR_TOPICS:
            user.create_subscription(
                message_class(TOPIC_TYPES[topic]),
                topic,
                lambda _cdr, t=topic: received.__setitem__(t, received[t] + 1),
                SENSOR_CONSUMER_QOS,
                raw=True,
            )
        assert spin_until(executor, lambda: min(received.values()) > 3, 10.0), received
        for topic in SENSOR_TOPICS:
            offered = [info.qos_profile.reliability for info in user.get_publishers_info_by_topic(topic)]
            assert offered == [ReliabilityPolicy.RELIABLE], (topic, offered)


def test_a_gesture_during_an_estop_is_refused_with_the_reason_and_logged_once(graph, capfd):
    """The driver publishes that it refuses commands; the gesture node answers with that reason, and
    the driver logs a refused stream of commands once, not once per message."""
    from std_srvs.srv import SetBool

    from osor_msgs_py.names import ENABLE_SERVICE, ESTOP_SERVICE

    executor, driver, _, user, _ = graph
    assert moved(call_gesture(executor, user, "number_5"))
    capfd.readouterr()
    assert call(executor, user.create_client(Trigger, ESTOP_SERVICE), Trigger.Request()).success
    refused = call(executor, user.create_client(Trigger, gesture_service("number_8")), Trigger.Request())
    assert not refused.success
    assert refused.message.startswith("number_8: nothing moved: e-stop latched")
    publisher = user.create_publisher(Float64MultiArray, PRESSURE_COMMAND_TOPIC, COMMAND_QOS)
    assert spin_until(executor, lambda: publisher.get_subscription_count() >= 2, 5.0)
    rejected = driver.core.counters.commands_rejected
    for _ in range(30):  # a refused ramp: 30 commands
        publisher.publish(chamber_array_msg(np.full(12, 50e3)))
        spin_until(executor, lambda: False, 0.01)
    assert spin_until(executor, lambda: driver.core.counters.commands_rejected >= rejected + 30, 2.0)
    assert call(executor, user.create_client(SetBool, ENABLE_SERVICE), SetBool.Request(data=True)).success
    assert moved(call_gesture(executor, user, "number_8"))
    assert spin_until(executor, lambda: bool(driver.core.target_pa.any()), 5.0)  # its first command, accepted
    log = capfd.readouterr().err  # from the e-stop on: the ramp's last commands in flight, then these 30
    assert log.count("pressure command rejected: command refused: e-stop latched") == 1, log
    assert re.search(r"(\d+) pressure commands rejected in all", log), log


def test_lowering_a_limit_at_run_time_while_holding_a_fist_slews_down_without_a_fault(graph):
    from rcl_interfaces.srv import SetParameters

    executor, driver, _, user, _ = graph
    assert moved(call_gesture(executor, user, "fist"))
    assert spin_until(executor, lambda: driver.core.last_sample.pressure_pa.max() > 100e3, 5.0)
    setter = user.create_client(SetParameters, "/osor/driver/set_parameters")
    lower = Parameter("max_pressure_kpa", value=[60.0] * 12).to_parameter_msg()
    assert call(executor, setter, SetParameters.Request(parameters=[lower])).results[0].successful
    assert spin_until(executor, lambda: driver.core.last_sample.pressure_pa.max() < 62e3, 5.0)
    assert driver.core.enabled and not driver.core.fault

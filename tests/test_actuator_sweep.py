"""The live sweep's view of the driver's streams, over real DDS in one process."""

from __future__ import annotations

import time

import numpy as np
import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from osor_cli.actuator_sweep import STALE_AFTER_S, _SweepNode
from osor_msgs_py.convert import chamber_array_msg, joint_state_msg
from osor_msgs_py.layout import NUM_CHAMBERS, NUM_JOINTS
from osor_msgs_py.names import CHAMBER_PRESSURES_TOPIC, DEFAULT_NAMESPACE, JOINT_STATES_TOPIC
from osor_msgs_py.qos import STATE_QOS

from .rosutil import spin_until

pytestmark = pytest.mark.realtime(hand=False)


def test_a_sweep_held_up_takes_in_what_waits_before_it_calls_the_driver_silent():
    """A sweep whose own process was held up for longer than STALE_AFTER_S finds the driver's
    messages queued: it takes them in, and only streams that really stopped are stale."""
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    driver = rclpy.create_node("fake_driver", namespace=DEFAULT_NAMESPACE, context=context)
    sweep = _SweepNode(DEFAULT_NAMESPACE, context)
    joints = driver.create_publisher(JointState, JOINT_STATES_TOPIC, STATE_QOS)
    pressures = driver.create_publisher(Float64MultiArray, CHAMBER_PRESSURES_TOPIC, STATE_QOS)
    try:
        for node in (driver, sweep):
            executor.add_node(node)
        matched = lambda: joints.get_subscription_count() and pressures.get_subscription_count()  # noqa: E731
        assert spin_until(executor, matched, 10.0)

        def publish(both: bool) -> None:
            joints.publish(joint_state_msg(time.time_ns(), np.zeros(NUM_JOINTS), np.zeros(NUM_JOINTS)))
            if both:
                pressures.publish(chamber_array_msg(np.zeros(NUM_CHAMBERS)))

        publish(both=True)
        assert spin_until(executor, lambda: sweep.stale() == [], 5.0)
        time.sleep(STALE_AFTER_S + 0.2)  # held up, while the driver goes on publishing
        for _ in range(5):
            publish(both=True)
        time.sleep(0.1)  # delivered to the sweep's readers, not yet taken in
        assert sweep.stale() == []

        time.sleep(STALE_AFTER_S + 0.2)  # now the pressures stop
        publish(both=False)
        time.sleep(0.1)
        assert sweep.stale() == ["pressures"]
        assert len(sweep.received["joints"].time_ns) == 7 and len(sweep.received["pressures"].time_ns) == 6
    finally:
        executor.shutdown()
        for node in (driver, sweep):
            node.destroy_node()
        rclpy.try_shutdown(context=context)

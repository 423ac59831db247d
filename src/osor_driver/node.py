"""ROS 2 shell of the driver: parameters, publishers, the command subscription, the e-stop and enable
services, and diagnostics, around a :class:`DriverRunner`.

Publishing happens on the runner's thread, as soon as a step returns a sample (decimated from the
telemetry rate to each topic's rate), as CDR bytes from templates (``osor_msgs_py.cdr``). Nothing
here computes anything the core does not.

    osor-driver --ros-args -p port:=/dev/ttyUSB0 [--params-file config/nodes.yaml]
"""

from __future__ import annotations

import dataclasses
import math
import sys
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from osor_config import ConfigError
from osor_estimator import JointFrames
from osor_estimator.frames_file import load_joint_frames
from osor_kinematics import HandKinematics, load_hand_kinematics
from osor_msgs_py.cdr import ChamberArrayCdr, ImuCdr, JointStateCdr
from osor_msgs_py.convert import ContractError, chamber_array_from_msg, stamp_from_ns
from osor_msgs_py.layout import CHAMBER_NAMES, IMU_NAMES
from osor_msgs_py.names import (
    CHAMBER_PRESSURES_TOPIC,
    DEFAULT_NAMESPACE,
    DIAGNOSTICS_TOPIC,
    DRIVER_NODE,
    DRIVER_STATE_TOPIC,
    ENABLE_SERVICE,
    ESTOP_SERVICE,
    HARDWARE_ID,
    JOINT_STATES_TOPIC,
    PRESSURE_COMMAND_TOPIC,
    PRESSURE_SETPOINTS_TOPIC,
    imu_topic,
)
from osor_msgs_py.qos import COMMAND_QOS, DIAGNOSTICS_QOS, LATCHED_QOS, STATE_QOS
from osor_protocol.messages import HelloAck
from osor_ros.params import checked_changes, declare_parameters, file_overrides
from osor_ros.spin import spin_until_stopped

from .commands import CommandError, RefusalLog
from .core import DriverCore, DriverSettings, LinkState, StepResult
from .decimation import RateGate
from .diagnostics import LatencyWindow, Report, chamber_report, imu_report, link_report, safety_report
from .link import LinkError, SerialLink
from .parameters import DRIVER_PARAMETERS, settings_from_parameters
from .realtime import keep_dds_event_threads_from_preempting
from .runner import DriverRunner, SystemClock


def _every(telemetry_rate_hz: int, rate_hz: float) -> int:
    """Publish every n-th sample to approximate ``rate_hz`` (0 disables)."""
    return 0 if rate_hz <= 0 else max(1, round(telemetry_rate_hz / rate_hz))


def _connected(port: str, hello: HelloAck, settings: DriverSettings) -> str:
    """The log line of a new session: the controller, the limits, and what the scene leaves out."""
    limits = settings.limits
    state = "enabled" if settings.start_enabled else "e-stop engaged until enabled"
    pinned = [CHAMBER_NAMES[c] for c in np.flatnonzero(limits.min_pa == limits.max_pa).tolist()]
    absent = [IMU_NAMES[i] for i in settings.absent_imus]
    return (
        f"connected to {port}: firmware {hello.firmware_version}, {hello.num_channels} channels, "
        f"{hello.num_imus} IMUs at {hello.telemetry_rate_hz} Hz; limits {limits.min_pa.min() / 1e3:.0f}.."
        f"{limits.max_pa.max() / 1e3:.0f} kPa; {state}"
        + (f"; held at their limit: {', '.join(pinned)}" if pinned else "")
        + (f"; absent IMUs: {', '.join(absent)}" if absent else "")
    )


class DriverNode(Node):
    """Connects to the controller at construction (raises LinkError if it cannot); call
    :meth:`shutdown` to vent and close."""

    def __init__(
        self, kinematics: HandKinematics, *, namespace: str = DEFAULT_NAMESPACE, **node_kwargs: object
    ) -> None:
        super().__init__(DRIVER_NODE, namespace=namespace, **node_kwargs)
        self._values = declare_parameters(self, DRIVER_PARAMETERS)
        port = self._values["port"]
        if not port:
            raise ConfigError(f"{self.get_fully_qualified_name()}: parameter 'port' is required")
        settings = settings_from_parameters(self._values)
        frames = JointFrames.from_kinematics(kinematics)
        if self._values["joint_frames_file"]:
            frames = load_joint_frames(Path(self._values["joint_frames_file"]), kinematics)
            self.get_logger().info(f"joint frames from {self._values['joint_frames_file']}")
        self._joint_pub = self.create_publisher(JointState, JOINT_STATES_TOPIC, STATE_QOS)
        self._pressure_pub = self.create_publisher(Float64MultiArray, CHAMBER_PRESSURES_TOPIC, STATE_QOS)
        self._setpoint_pub = self.create_publisher(Float64MultiArray, PRESSURE_SETPOINTS_TOPIC, LATCHED_QOS)
        self._state_pub = self.create_publisher(DiagnosticStatus, DRIVER_STATE_TOPIC, LATCHED_QOS)
        # The driver's state is announced only once its command subscription exists: "accepting
        # commands" during the handshake would let a client send commands nobody receives yet.
        self._state_lock = threading.Lock()
        self._state_announced = False
        self._refusal = ""  # the latest state, announced or not
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS)
        absent = settings.absent_imus
        self._imu_pubs = (
            {
                index: self.create_publisher(Imu, imu_topic(name), STATE_QOS)
                for index, name in enumerate(IMU_NAMES)
                if index not in absent
            }
            if self._values["imu_rate_hz"] > 0
            else {}
        )
        self._joint_cdr, self._chamber_cdr = JointStateCdr(), ChamberArrayCdr()
        self._imu_cdr = [ImuCdr(name) for name in IMU_NAMES]
        self._latency = LatencyWindow()
        self._rate_window: tuple[float, int] = (0.0, 0)
        self._refusals = RefusalLog()
        # nothing is published before connecting
        self._joint_gate = self._pressure_gate = self._imu_gate = RateGate(0.0, 0.0)
        self._vented_on_close = False
        self.core = DriverCore(frames, kinematics, settings)
        self.link = SerialLink(port, self._values["baudrate"])
        # Message stamps: the node's clock, which is the system clock unless use_sim_time (then read
        # straight from the OS, a tenth of rclpy's Clock.now() on every pass of the read thread).
        simulated_time = self.get_parameter("use_sim_time").value
        clock = SystemClock(stamp_ns=(lambda: self.get_clock().now().nanoseconds) if simulated_time else time.time_ns)
        self.runner = DriverRunner(self.core, self.link, self._publish, self.get_logger(), clock)
        hello = self.runner.connect()
        self.get_logger().info(_connected(port, hello, settings))
        self._set_decimation()
        moved = keep_dds_event_threads_from_preempting()
        self.get_logger().debug(f"{moved} DDS event thread(s) moved to SCHED_BATCH, off the read thread's core time")
        self._refusal = self.core.refusal()  # no other thread steps the core yet
        self.runner.start()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_subscription(Float64MultiArray, PRESSURE_COMMAND_TOPIC, self._on_command, COMMAND_QOS)
        self.create_service(Trigger, ESTOP_SERVICE, self._on_estop)
        self.create_service(SetBool, ENABLE_SERVICE, self._on_enable)
        self.create_timer(1.0 / self._values["diagnostics_rate_hz"], self._publish_diagnostics)
        with self._state_lock:
            self._state_announced = True
            self._state_pub.publish(self._driver_state(self._refusal))

    @property
    def failed(self) -> BaseException | None:
        """The internal error that stopped the driver, if one did."""
        return self.runner.failed

    def _set_decimation(self) -> None:
        """Each topic's decimation, and the core's: it hands over only the samples some topic needs."""
        assert self.core.hello is not None
        telemetry_hz = self.core.hello.telemetry_rate_hz
        frame_period_s = 1.0 / telemetry_hz
        joint_hz, pressure_hz = self._values["joint_state_rate_hz"], self._values["pressure_rate_hz"]
        imu_hz = self._values["imu_rate_hz"] if self._imu_pubs else 0.0
        self._joint_gate = RateGate(joint_hz, frame_period_s)
        self._pressure_gate = RateGate(pressure_hz, frame_period_s)
        self._imu_gate = RateGate(imu_hz, frame_period_s)
        every = (_every(telemetry_hz, rate_hz) for rate_hz in (joint_hz, pressure_hz, imu_hz))
        self.runner.set_output_every(math.gcd(*every))

    # -- runtime parameter changes --

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate every change first; apply all of them only if all are valid."""
        try:
            values = {**self._values, **checked_changes(self, DRIVER_PARAMETERS, parameters)}
            settings = settings_from_parameters(values)
        except ConfigError as error:
            return SetParametersResult(successful=False, reason=str(error))
        hello = self.core.hello
        limits = settings.limits
        if hello is not None and (
            limits.min_pa.min() < hello.min_pressure_pa or limits.max_pa.max() > hello.max_pressure_pa
        ):
            return SetParametersResult(
                successful=False,
                reason=(
                    f"limits must lie within the controller's {hello.min_pressure_pa / 1e3:.0f}.."
                    f"{hello.max_pressure_pa / 1e3:.0f} kPa"
                ),
            )
        self._values = values
        self.runner.reconfigure(
            dataclasses.replace(self.core.settings, limits=limits, slew_pa_per_s=settings.slew_pa_per_s)
        )
        self._set_decimation()
        return SetParametersResult(successful=True)

    # -- the runner's thread (and the commanding thread, for a command's first step) --

    def _publish(self, result: StepResult) -> None:
        """Publish what a step produced, as CDR bytes from templates."""
        for sample in result.samples:
            device_time_s = sample.device_time_s
            if self._joint_gate.passes(device_time_s):
                self._joint_pub.publish(
                    self._joint_cdr.encode(sample.stamp_ns, sample.angle_rad, sample.velocity_rad_s)
                )
                self._latency.add(time.monotonic() - sample.read_time_s)
            if self._pressure_gate.passes(device_time_s):
                self._pressure_pub.publish(self._chamber_cdr.encode(sample.pressure_pa))
            if self._imu_gate.passes(device_time_s):
                self._publish_imus(sample)
        if result.setpoints_pa is not None:
            self._setpoint_pub.publish(self._chamber_cdr.encode(result.setpoints_pa))
        if result.refusal is not None:
            with self._state_lock:
                self._refusal = result.refusal
                if self._state_announced:
                    self._state_pub.publish(self._driver_state(result.refusal))

    def _publish_imus(self, sample) -> None:
        """Every accepted IMU sample that someone subscribes to (a recorder counts); an orientation
        only where every joint above the IMU is known."""
        watched = [
            index
            for index in np.flatnonzero(sample.imu_valid).tolist()
            if index in self._imu_pubs and self._imu_pubs[index].get_subscription_count()
        ]
        if not watched:
            return
        orientations = None
        if self.core.attitude is not None and sample.palm_quaternion is not None:
            orientations = self.core.attitude.sensor_orientations(sample.angle_rad, sample.palm_quaternion)
        for index in watched:
            orientation = None if orientations is None else orientations[index]
            if orientation is not None and not np.isfinite(orientation).all():
                orientation = None
            self._imu_pubs[index].publish(
                self._imu_cdr[index].encode(
                    sample.stamp_ns, sample.accel_m_s2[index], sample.gyro_rad_s[index], orientation
                )
            )

    def _driver_state(self, refusal: str) -> DiagnosticStatus:
        core = self.core
        return DiagnosticStatus(
            level=DiagnosticStatus.ERROR if refusal else DiagnosticStatus.OK,
            name=f"{self.get_fully_qualified_name()}: commands",
            message=refusal or "accepting commands",
            hardware_id=HARDWARE_ID,
            values=[
                KeyValue(key="accepting", value="false" if refusal else "true"),
                KeyValue(key="link", value=core.state.value),
                KeyValue(key="enabled", value=str(core.enabled).lower()),
                KeyValue(key="fault", value=core.fault or "none"),
            ],
        )

    # -- executor --

    def _on_command(self, msg: Float64MultiArray) -> None:
        try:
            command = self.runner.command(chamber_array_from_msg(msg))
        except (ContractError, CommandError) as error:
            for line in self._refusals.refused(str(error)):
                self.get_logger().warning(line)
            return
        for line in self._refusals.accepted():
            self.get_logger().info(line)
        if command.clamped.any():
            self.get_logger().warning(f"pressure command {command.clamp_report()}")

    def _on_estop(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.runner.estop()
        vented = self.core.state is LinkState.CONNECTED
        self.get_logger().warning("e-stop: every chamber vented; commands refused until enabled")
        response.success = vented
        response.message = (
            "vented; commands refused until the enable service is called with true"
            if vented
            else f"e-stop latched, but no controller to vent ({self.core.refusal()}); its watchdog vents the hand"
        )
        return response

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        fault = self.core.fault
        self.runner.enable(request.data)
        if request.data:
            response.message = f"enabled (released the fault: {fault})" if fault else "enabled"
        else:
            response.message = "e-stop engaged: vented"
        self.get_logger().info(response.message)
        response.success = True
        return response

    def _publish_diagnostics(self) -> None:
        now_s = time.monotonic()
        with self.runner.lock:
            since_s, count = self._rate_window
            received = self.core.samples_received
            rate_hz = (received - count) / max(now_s - since_s, 1e-9) if since_s else 0.0
            self._rate_window = (now_s, received)
            reports = [
                link_report(self.core, self.link.url, self.link.low_latency, rate_hz, self._latency),
                safety_report(self.core),
                chamber_report(self.core),
                imu_report(self.core),
            ]
        msg = DiagnosticArray()
        msg.header.stamp = stamp_from_ns(self.get_clock().now().nanoseconds)
        msg.status = [self._status(report) for report in reports]
        self._diagnostics_pub.publish(msg)

    def _status(self, report: Report) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=bytes([int(report.level)]),
            name=f"{self.get_fully_qualified_name()}: {report.name}",
            message=report.message,
            hardware_id=HARDWARE_ID,
            values=[KeyValue(key=key, value=value) for key, value in report.values.items()],
        )

    def shutdown(self) -> bool:
        """Vent, wait for the chambers to empty, close the port. Returns whether venting was confirmed."""
        if self.core.state is not LinkState.CLOSED or self.link.is_open:
            self._vented_on_close = self.runner.close()
        return self._vented_on_close


def main(args: list[str] | None = None) -> int:
    """Run the driver node alone, e.g. ``osor-driver --ros-args -p port:=/dev/ttyUSB0``."""
    rclpy.init(args=args)
    node = None
    try:
        node = DriverNode(
            load_hand_kinematics(), parameter_overrides=file_overrides(args, DRIVER_NODE, DRIVER_PARAMETERS)
        )
        spin_until_stopped(node, stopped=lambda: node.failed is not None)
    except (LinkError, ValueError) as error:  # ConfigError and ParameterError are ValueErrors
        print(f"osor-driver: {error}", file=sys.stderr)
        return 1
    finally:
        if node is not None:
            node.shutdown()
            node.destroy_node()
        rclpy.try_shutdown()
    return 1 if node.failed is not None else 0


if __name__ == "__main__":
    sys.exit(main())

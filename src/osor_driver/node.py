"""ROS 2 shell of the driver: parameters, publishers, the command subscription, the e-stop and enable
services, and diagnostics.

Publishing happens on the driver's read thread (see driver.py for why), decimated from the
telemetry rate to each topic's configured rate. Nothing here computes anything the core does not.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from osor_estimator import EstimatorSettings, JointFrames
from osor_estimator.frames_file import load_joint_frames
from osor_kinematics import HandKinematics
from osor_msgs_py.cdr import ChamberArrayCdr, ImuCdr, JointStateCdr
from osor_msgs_py.convert import ContractError, chamber_array_from_msg, stamp_from_ns
from osor_msgs_py.layout import DEFAULT_MAX_PRESSURE_PA, DEFAULT_MIN_PRESSURE_PA, IMU_NAMES, NUM_CHAMBERS
from osor_msgs_py.names import (
    CHAMBER_PRESSURES_TOPIC,
    DIAGNOSTICS_TOPIC,
    DRIVER_NODE,
    ENABLE_SERVICE,
    ESTOP_SERVICE,
    JOINT_STATES_TOPIC,
    PRESSURE_COMMAND_TOPIC,
    PRESSURE_SETPOINTS_TOPIC,
    imu_topic,
)
from osor_msgs_py.qos import COMMAND_QOS, DIAGNOSTICS_QOS, LATCHED_QOS, STATE_QOS
from osor_ros.dds_threads import keep_dds_event_threads_from_preempting
from osor_ros.params import (
    declare_bool,
    declare_float,
    declare_float_list,
    declare_int,
    declare_string,
    float_list_problem,
)

from .commands import CommandError, PressureLimits
from .diagnostics import LatencyWindow, Report, chamber_report, imu_report, link_report, safety_report
from .driver import DriverSettings, HandDriver, HandSample, LinkState
from .link import ControllerLink

PRESSURE_RANGE_KPA = (-100.0, 300.0)


def _every(telemetry_rate_hz: int, rate_hz: float) -> int:
    """Publish every n-th sample to approximate ``rate_hz`` (0 disables)."""
    return 0 if rate_hz <= 0 else max(1, round(telemetry_rate_hz / rate_hz))


#: The estimator's settings as parameters: description and range (README: "Joint-angle estimator").
ESTIMATOR_PARAMETERS: dict[str, tuple[str, float, float]] = {
    "gyro_noise_rad_s": ("per-sample gyro noise, 1 sigma per axis (rad/s)", 1e-5, 1.0),
    "accel_noise_m_s2": ("per-sample accelerometer noise, 1 sigma per axis (m/s^2)", 1e-4, 10.0),
    "bias_drift_rad_s_per_sqrt_s": ("random walk allowed for each joint-rate bias (rad/s/sqrt(s))", 0.0, 0.1),
    "initial_bias_std_rad_s": ("prior on each joint-rate bias (rad/s); 0 = no bias estimation", 0.0, 1.0),
    "initial_angle_std_rad": ("prior on each angle before gravity has shown it (rad)", 0.01, 10.0),
    "dynamic_noise_gain": ("weight of the two IMUs' disagreement in the angle noise; 0 = off", 0.0, 100.0),
    "gate_sigma": ("angle measurements beyond this many sigma are rejected", 1.0, 100.0),
    "reacquire_after_s": ("this long rejecting every measurement resets a joint's angle prior (s)", 0.01, 60.0),
    "coast_time_s": ("while a gyro sample is missing, the last joint rate is kept, fading (s)", 1e-4, 10.0),
    "joint_accel_std_rad_s2": ("meanwhile its uncertainty grows at this joint acceleration (rad/s^2)", 0.0, 1e5),
    "max_joint_rate_rad_s": ("up to this joint rate (rad/s)", 0.0, 1000.0),
    "gravity_every": ("fuse the angle measurement on every n-th sample only", 1, 100),
}


class DriverNode(Node):
    """Connects to the controller at construction; call :meth:`shutdown` to vent and close."""

    def __init__(self, kinematics: HandKinematics, **node_kwargs: object) -> None:
        super().__init__(DRIVER_NODE, **node_kwargs)
        port = declare_string(
            self, "port", "", "pyserial URL of the valve controller (pty path, /dev/ttyUSB0, loop://)"
        )
        if not port:
            raise ValueError(f"{DRIVER_NODE}: parameter 'port' is required")
        baudrate = declare_int(
            self, "baudrate", 2_000_000, "UART baud rate (ignored by pty and USB CDC)", low=9600, high=12_000_000
        )
        settings = self._declare_settings()
        self._joint_state_rate_hz = declare_float(
            self,
            "joint_state_rate_hz",
            200.0,
            "JointState rate, decimated from telemetry",
            low=1.0,
            high=2000.0,
            read_only=False,
        )
        self._pressure_rate_hz = declare_float(
            self,
            "pressure_rate_hz",
            100.0,
            "chamber pressure rate, decimated from telemetry; 0 = none",
            low=0.0,
            high=2000.0,
            read_only=False,
        )
        self._imu_rate_hz = declare_float(
            self, "imu_rate_hz", 50.0, "per-IMU sensor_msgs/Imu rate; 0 publishes none", low=0.0, high=2000.0
        )
        diagnostics_rate_hz = declare_float(
            self, "diagnostics_rate_hz", 1.0, "rate of /diagnostics", low=0.1, high=10.0
        )
        self._joint_pub = self.create_publisher(JointState, JOINT_STATES_TOPIC, STATE_QOS)
        self._pressure_pub = self.create_publisher(Float64MultiArray, CHAMBER_PRESSURES_TOPIC, STATE_QOS)
        self._setpoint_pub = self.create_publisher(Float64MultiArray, PRESSURE_SETPOINTS_TOPIC, LATCHED_QOS)
        self._diagnostics_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, DIAGNOSTICS_QOS)
        self._imu_pubs = (
            [self.create_publisher(Imu, imu_topic(name), STATE_QOS) for name in IMU_NAMES]
            if self._imu_rate_hz > 0
            else []
        )
        self._joint_cdr, self._chamber_cdr = JointStateCdr(), ChamberArrayCdr()
        self._imu_cdr = [ImuCdr(name) for name in IMU_NAMES]
        frames_file = declare_string(
            self, "joint_frames_file", "", "joint frames fitted by osor calibrate (empty: from kinematics.yaml)"
        )
        frames = JointFrames.from_kinematics(kinematics)
        if frames_file:
            frames = load_joint_frames(Path(frames_file), frames)
            self.get_logger().info(f"joint frames from {frames_file}")
        self._vented_on_close = False
        self._latency = LatencyWindow()
        self._rate_window: tuple[float, int] = (0.0, 0)
        self.driver = HandDriver(
            ControllerLink(port, baudrate),
            kinematics,
            frames=frames,
            sink=self._publish_sample,
            clock_ns=lambda: self.get_clock().now().nanoseconds,
            settings=settings,
            on_error=lambda message: self.get_logger().error(message),
        )
        hello = self.driver.connect()
        self._telemetry_rate_hz = hello.telemetry_rate_hz
        self._set_decimation()
        self._imu_counts = (
            self.driver.counters.invalid_imu_samples.copy(),
            self.driver.counters.implausible_imu_samples.copy(),
        )
        moved = keep_dds_event_threads_from_preempting()
        self.get_logger().debug(f"{moved} DDS event thread(s) moved to SCHED_BATCH, off the read thread's core time")
        self.driver.start_reading()
        self._publish_setpoints()
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_subscription(Float64MultiArray, PRESSURE_COMMAND_TOPIC, self._on_command, COMMAND_QOS)
        self.create_service(Trigger, ESTOP_SERVICE, self._on_estop)
        self.create_service(SetBool, ENABLE_SERVICE, self._on_enable)
        self.create_timer(1.0 / diagnostics_rate_hz, self._publish_diagnostics)
        limits = settings.limits
        state = "enabled" if settings.start_enabled else "e-stop engaged until enabled"
        self.get_logger().info(
            f"connected to {port}: firmware {hello.firmware_version}, {hello.num_channels} channels, "
            f"{hello.num_imus} IMUs at {hello.telemetry_rate_hz} Hz; limits {limits.min_pa.min() / 1e3:.0f}.."
            f"{limits.max_pa.max() / 1e3:.0f} kPa; {state}"
        )

    def _declare_settings(self) -> DriverSettings:
        defaults = DriverSettings()
        low, high = PRESSURE_RANGE_KPA
        min_kpa = declare_float_list(
            self,
            "min_pressure_kpa",
            [DEFAULT_MIN_PRESSURE_PA / 1e3] * NUM_CHAMBERS,
            "lowest gauge pressure per chamber, chamber order",
            length=NUM_CHAMBERS,
            low=low,
            high=high,
        )
        max_kpa = declare_float_list(
            self,
            "max_pressure_kpa",
            [DEFAULT_MAX_PRESSURE_PA / 1e3] * NUM_CHAMBERS,
            "highest gauge pressure per chamber, chamber order",
            length=NUM_CHAMBERS,
            low=low,
            high=high,
        )
        try:
            limits = PressureLimits([v * 1e3 for v in min_kpa], [v * 1e3 for v in max_kpa])
        except CommandError as error:
            raise ValueError(f"{DRIVER_NODE}: min_pressure_kpa / max_pressure_kpa: {error}") from None
        return DriverSettings(
            heartbeat_period_s=declare_float(
                self,
                "heartbeat_period_s",
                defaults.heartbeat_period_s,
                "heartbeat period; at most half the controller watchdog timeout (checked at connect)",
                low=0.01,
                high=1.0,
            ),
            handshake_timeout_s=declare_float(
                self,
                "handshake_timeout_s",
                defaults.handshake_timeout_s,
                "time allowed for HELLO_ACK",
                low=0.1,
                high=30.0,
            ),
            vent_timeout_s=declare_float(
                self,
                "vent_timeout_s",
                defaults.vent_timeout_s,
                "time allowed for venting on shutdown",
                low=0.0,
                high=30.0,
            ),
            stale_after_s=declare_float(
                self,
                "stale_after_s",
                defaults.stale_after_s,
                "no telemetry for this long marks the outputs stale",
                low=0.005,
                high=10.0,
            ),
            link_timeout_s=declare_float(
                self,
                "link_timeout_s",
                defaults.link_timeout_s,
                "no telemetry for this long: reconnect",
                low=0.05,
                high=60.0,
            ),
            max_frame_lag_s=declare_float(
                self,
                "max_frame_lag_s",
                defaults.max_frame_lag_s,
                "frames this much older than the freshest are not published",
                low=0.001,
                high=10.0,
            ),
            slew_pa_per_s=declare_float(
                self,
                "slew_kpa_per_s",
                defaults.slew_pa_per_s / 1e3,
                "fastest setpoint change per chamber",
                low=1.0,
                high=1e5,
                read_only=False,
            )
            * 1e3,
            fuse_orientations=declare_bool(
                self,
                "publish_orientations",
                defaults.fuse_orientations,
                "fill each Imu message's orientation (palm attitude + estimated joint angles; relative heading)",
            ),
            start_enabled=declare_bool(
                self,
                "start_enabled",
                defaults.start_enabled,
                "accept commands from the start (false: only after the enable service)",
            ),
            tracking_fault_pa=declare_float(
                self,
                "tracking_fault_kpa",
                defaults.tracking_fault_pa / 1e3,
                "a chamber this far from a steady setpoint ...",
                low=1.0,
                high=300.0,
            )
            * 1e3,
            tracking_fault_s=declare_float(
                self,
                "tracking_fault_s",
                defaults.tracking_fault_s,
                "... for this long without getting closer is a hardware fault (vent, latch)",
                low=0.05,
                high=60.0,
            ),
            limits=limits,
            estimator=self._declare_estimator(),
        )

    def _declare_estimator(self) -> EstimatorSettings:
        """Every estimator setting as ``estimator.<name>``, described by ESTIMATOR_PARAMETERS."""
        defaults = EstimatorSettings()
        values: dict[str, float | int] = {}
        for name, (description, low, high) in ESTIMATOR_PARAMETERS.items():
            declare = declare_int if isinstance(getattr(defaults, name), int) else declare_float
            values[name] = declare(self, f"estimator.{name}", getattr(defaults, name), description, low=low, high=high)
        return EstimatorSettings(**values)

    def _set_decimation(self) -> None:
        """Each topic's decimation, and the driver's: it hands over only the samples some topic needs."""
        self._every_joint = _every(self._telemetry_rate_hz, self._joint_state_rate_hz)
        self._every_pressure = _every(self._telemetry_rate_hz, self._pressure_rate_hz)
        self._every_imu = _every(self._telemetry_rate_hz, self._imu_rate_hz)
        self.driver.set_output_every(math.gcd(self._every_joint, self._every_pressure, self._every_imu))

    # -- runtime parameter changes --

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate every change first; apply all of them only if all are valid."""
        by_name = {p.name: p.value for p in parameters}
        settings = self.driver.settings
        low, high = PRESSURE_RANGE_KPA
        min_kpa = by_name.get("min_pressure_kpa", list(settings.limits.min_pa / 1e3))
        max_kpa = by_name.get("max_pressure_kpa", list(settings.limits.max_pa / 1e3))
        for name, value in (("min_pressure_kpa", min_kpa), ("max_pressure_kpa", max_kpa)):
            problem = float_list_problem(value, NUM_CHAMBERS, low, high)
            if problem:
                return SetParametersResult(successful=False, reason=f"{name}: {problem}")
        try:
            limits = PressureLimits([v * 1e3 for v in min_kpa], [v * 1e3 for v in max_kpa])
        except CommandError as error:
            return SetParametersResult(successful=False, reason=str(error))
        hello = self.driver.hello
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
        slew = by_name.get("slew_kpa_per_s", settings.slew_pa_per_s / 1e3) * 1e3
        self.driver.reconfigure(dataclasses.replace(settings, limits=limits, slew_pa_per_s=slew))
        self._joint_state_rate_hz = by_name.get("joint_state_rate_hz", self._joint_state_rate_hz)
        self._pressure_rate_hz = by_name.get("pressure_rate_hz", self._pressure_rate_hz)
        self._set_decimation()
        return SetParametersResult(successful=True)

    # -- read thread --

    def _publish_sample(self, sample: HandSample) -> None:
        """Publish what is due at this sample, as CDR bytes from templates (osor_msgs_py.cdr)."""
        n = sample.index
        if n % self._every_joint == 0:
            joint_state = self._joint_cdr.encode(sample.receive_time_ns, sample.angle_rad, sample.velocity_rad_s)
            self._joint_pub.publish(joint_state)
            self._latency.add(time.monotonic() - sample.read_time_s)
        if self._every_pressure and n % self._every_pressure == 0:
            self._pressure_pub.publish(self._chamber_cdr.encode(sample.pressure_pa))
        if self._every_imu and n % self._every_imu == 0:
            orientations = self.driver.sensor_orientations(sample)
            for index in np.flatnonzero(sample.imu_valid).tolist():
                self._imu_pubs[index].publish(
                    self._imu_cdr[index].encode(
                        sample.receive_time_ns,
                        sample.accel_m_s2[index],
                        sample.gyro_rad_s[index],
                        None if orientations is None else orientations[index],
                    )
                )

    # -- executor --

    def _on_command(self, msg: Float64MultiArray) -> None:
        try:
            command = self.driver.command(chamber_array_from_msg(msg))
        except (ContractError, CommandError) as error:
            self.get_logger().warning(f"pressure command rejected: {error}")
            return
        if command.clamped.any():
            self.get_logger().warning(f"pressure command {command.clamp_report()}")
        self._publish_setpoints()

    def _on_estop(self, _request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.driver.estop()
        self._publish_setpoints()
        self.get_logger().warning("e-stop: every chamber vented; commands refused until enabled")
        response.success, response.message = True, "vented; commands refused until /osor/enable is called with true"
        return response

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        fault = self.driver.fault
        self.driver.enable(request.data)
        self._publish_setpoints()
        if request.data:
            response.message = f"enabled (released the fault: {fault})" if fault else "enabled"
        else:
            response.message = "e-stop engaged: vented"
        self.get_logger().info(response.message)
        response.success = True
        return response

    def _publish_setpoints(self) -> None:
        # As CDR bytes: building and serialising the message cost 3x more, on every 50-Hz command.
        self._setpoint_pub.publish(self._chamber_cdr.encode(self.driver.target_pa))

    def _publish_diagnostics(self) -> None:
        now_s = time.monotonic()
        since_s, count = self._rate_window
        received = self.driver.samples_received
        rate_hz = (received - count) / max(now_s - since_s, 1e-9) if since_s else 0.0
        self._rate_window = (now_s, received)
        reports = [
            link_report(self.driver, rate_hz, self._latency),
            safety_report(self.driver),
            chamber_report(self.driver),
            imu_report(self.driver, self._imu_counts),
        ]
        counters = self.driver.counters
        self._imu_counts = (counters.invalid_imu_samples.copy(), counters.implausible_imu_samples.copy())
        msg = DiagnosticArray()
        msg.header.stamp = stamp_from_ns(self.get_clock().now().nanoseconds)
        msg.status = [_status(report) for report in reports]
        self._diagnostics_pub.publish(msg)

    def shutdown(self) -> bool:
        """Vent, wait for the chambers to empty, close the port. Returns whether venting was confirmed."""
        if self.driver.state is LinkState.CLOSED:
            return self._vented_on_close
        self._vented_on_close = self.driver.vent_and_close()
        if self._vented_on_close:
            self.get_logger().info("chambers vented")
        else:
            self.get_logger().error("venting could not be confirmed")
        return self._vented_on_close


def _status(report: Report) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=bytes([int(report.level)]),
        name=report.name,
        message=report.message,
        hardware_id="osor_hand",
        values=[KeyValue(key=key, value=value) for key, value in report.values.items()],
    )

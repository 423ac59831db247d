"""ROS 2 shell of the driver: parameters, publishers, the command subscription and diagnostics.

Publishing happens on the driver's read thread (see driver.py for why), decimated from the
telemetry rate to each topic's configured rate. Nothing here computes anything the core does not.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Float64MultiArray

from osor_kinematics import HandKinematics
from osor_msgs_py.convert import (
    ContractError,
    chamber_array_from_msg,
    chamber_array_msg,
    imu_msg,
    joint_state_msg,
    stamp_from_ns,
)
from osor_msgs_py.layout import DEFAULT_MAX_PRESSURE_PA, DEFAULT_MIN_PRESSURE_PA, IMU_NAMES
from osor_msgs_py.names import (
    CHAMBER_PRESSURES_TOPIC,
    DIAGNOSTICS_TOPIC,
    DRIVER_NODE,
    JOINT_STATES_TOPIC,
    PRESSURE_COMMAND_TOPIC,
    PRESSURE_SETPOINTS_TOPIC,
    imu_topic,
)
from osor_msgs_py.qos import COMMAND_QOS, DIAGNOSTICS_QOS, LATCHED_QOS, STATE_QOS
from osor_protocol.messages import Nack
from osor_ros.params import declare_float, declare_int, declare_string

from .commands import CommandError, PressureLimits
from .driver import DriverSettings, HandDriver, HandSample, LinkState
from .estimator import EstimatorSettings
from .link import ControllerLink


def _every(telemetry_rate_hz: int, rate_hz: float) -> int:
    """Publish every n-th sample to approximate ``rate_hz`` (0 disables)."""
    return 0 if rate_hz <= 0 else max(1, round(telemetry_rate_hz / rate_hz))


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
        min_kpa = declare_float(
            self,
            "min_pressure_kpa",
            DEFAULT_MIN_PRESSURE_PA / 1e3,
            "lowest gauge pressure any chamber is commanded to",
            low=-100.0,
            high=0.0,
        )
        max_kpa = declare_float(
            self,
            "max_pressure_kpa",
            DEFAULT_MAX_PRESSURE_PA / 1e3,
            "highest gauge pressure any chamber is commanded to",
            low=0.0,
            high=300.0,
        )
        self._joint_state_rate_hz = declare_float(
            self, "joint_state_rate_hz", 200.0, "JointState rate, decimated from telemetry", low=1.0, high=2000.0
        )
        self._pressure_rate_hz = declare_float(
            self, "pressure_rate_hz", 100.0, "chamber pressure rate, decimated from telemetry", low=0.0, high=2000.0
        )
        self._imu_rate_hz = declare_float(
            self, "imu_rate_hz", 50.0, "per-IMU sensor_msgs/Imu rate; 0 publishes none", low=0.0, high=2000.0
        )
        diagnostics_rate_hz = declare_float(
            self, "diagnostics_rate_hz", 1.0, "rate of /diagnostics", low=0.1, high=10.0
        )
        defaults = EstimatorSettings()
        settings = DriverSettings(
            heartbeat_period_s=declare_float(
                self,
                "heartbeat_period_s",
                0.1,
                "heartbeat period; must be well below the controller watchdog",
                low=0.01,
                high=1.0,
            ),
            handshake_timeout_s=declare_float(
                self, "handshake_timeout_s", 2.0, "time allowed for HELLO_ACK", low=0.1, high=30.0
            ),
            vent_timeout_s=declare_float(
                self, "vent_timeout_s", 2.0, "time allowed for venting on shutdown", low=0.0, high=30.0
            ),
            limits=PressureLimits.uniform(min_kpa * 1e3, max_kpa * 1e3),
            estimator=EstimatorSettings(
                correction_gain_per_s=declare_float(
                    self,
                    "estimator.correction_gain_per_s",
                    defaults.correction_gain_per_s,
                    "how fast gravity corrects gyro drift (1/s)",
                    low=0.0,
                    high=100.0,
                ),
                accel_rejection_m_s2=declare_float(
                    self,
                    "estimator.accel_rejection_m_s2",
                    defaults.accel_rejection_m_s2,
                    "no gravity correction when | |a| - g | exceeds this",
                    low=0.0,
                    high=50.0,
                ),
                min_gravity_visibility=declare_float(
                    self,
                    "estimator.min_gravity_visibility",
                    defaults.min_gravity_visibility,
                    "fraction of g needed in the hinge plane",
                    low=0.0,
                    high=1.0,
                ),
            ),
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
        self._sample_count = 0
        self._vented_on_close = False
        self._rate_window: tuple[float, int] = (0.0, 0)
        self._measured_rate_hz = 0.0
        self.driver = HandDriver(
            ControllerLink(port, baudrate),
            kinematics,
            sink=self._publish_sample,
            clock_ns=lambda: self.get_clock().now().nanoseconds,
            settings=settings,
            on_error=lambda message: self.get_logger().error(message),
        )
        hello = self.driver.connect()
        rate = hello.telemetry_rate_hz
        self._every_joint = _every(rate, self._joint_state_rate_hz)
        self._every_pressure = _every(rate, self._pressure_rate_hz)
        self._every_imu = _every(rate, self._imu_rate_hz)
        self.driver.start_reading()
        self._publish_setpoints()
        self.create_subscription(Float64MultiArray, PRESSURE_COMMAND_TOPIC, self._on_command, COMMAND_QOS)
        self.create_timer(1.0 / diagnostics_rate_hz, self._publish_diagnostics)
        self.get_logger().info(
            f"connected to {port}: firmware {hello.firmware_version}, {hello.num_channels} channels, "
            f"{hello.num_imus} IMUs at {rate} Hz; limits {min_kpa:.0f}..{max_kpa:.0f} kPa"
        )

    # -- read thread --

    def _publish_sample(self, sample: HandSample) -> None:
        n = self._sample_count = self._sample_count + 1
        if n % self._every_joint == 0:
            self._joint_pub.publish(joint_state_msg(sample.receive_time_ns, sample.angle_rad, sample.velocity_rad_s))
        if self._every_pressure and n % self._every_pressure == 0:
            self._pressure_pub.publish(chamber_array_msg(sample.pressure_pa))
        if self._every_imu and n % self._every_imu == 0:
            for index, publisher in enumerate(self._imu_pubs):
                if sample.imu_valid[index]:
                    publisher.publish(
                        imu_msg(
                            sample.receive_time_ns, IMU_NAMES[index], sample.accel_m_s2[index], sample.gyro_rad_s[index]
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

    def _publish_setpoints(self) -> None:
        if self.driver.last_command is not None:
            self._setpoint_pub.publish(chamber_array_msg(self.driver.last_command.pressure_pa))

    def _publish_diagnostics(self) -> None:
        now_s = self.get_clock().now().nanoseconds * 1e-9
        since_s, count = self._rate_window
        received = self.driver.samples_received
        if since_s:
            self._measured_rate_hz = (received - count) / max(now_s - since_s, 1e-9)
        self._rate_window = (now_s, received)
        msg = DiagnosticArray()
        msg.header.stamp = stamp_from_ns(self.get_clock().now().nanoseconds)
        msg.status = [self._link_status(), self._chamber_status()]
        self._diagnostics_pub.publish(msg)

    def _link_status(self) -> DiagnosticStatus:
        driver = self.driver
        decoder, link = driver.link.decoder_stats, driver.link.stats
        sample, status = driver.last_sample, driver.last_status
        connected = driver.state is LinkState.CONNECTED
        flags = sample.status.name if sample is not None else "none"
        level = DiagnosticStatus.OK if connected else DiagnosticStatus.ERROR
        message = f"{driver.state.value}, {self._measured_rate_hz:.0f} Hz"
        if sample is not None and "WATCHDOG_VENTED" in str(flags):
            level, message = DiagnosticStatus.WARN, "controller watchdog vented the hand"
        values = {
            "port": driver.link.url,
            "state": driver.state.value,
            "telemetry_rate_hz": f"{self._measured_rate_hz:.1f}",
            "frames_ok": decoder.frames_ok,
            "crc_errors": decoder.crc_errors,
            "framing_errors": decoder.framing_errors + decoder.oversize_dropped,
            "frames_lost": link.frames_lost,
            "message_errors": link.message_errors,
            "nacks": link.nacks,
            "last_nack": _describe_nack(driver.link.last_nack),
            "controller_flags": flags,
            "watchdog_trips": status.watchdog_trips if status else "unknown",
            "controller_rx_crc_errors": status.rx_crc_errors if status else "unknown",
        }
        return _status(level, "osor_driver: link", message, values)

    def _chamber_status(self) -> DiagnosticStatus:
        sample, command = self.driver.last_sample, self.driver.last_command
        if sample is None or command is None:
            return _status(DiagnosticStatus.STALE, "osor_driver: chambers", "no telemetry yet", {})
        error_kpa = (sample.pressure_pa - command.pressure_pa) / 1e3
        values = {
            "max_tracking_error_kpa": f"{abs(error_kpa).max():.2f}",
            "pressures_kpa": " ".join(f"{p / 1e3:.1f}" for p in sample.pressure_pa),
            "setpoints_kpa": " ".join(f"{p / 1e3:.1f}" for p in command.pressure_pa),
            "imus_invalid": int((~sample.imu_valid).sum()),
        }
        return _status(DiagnosticStatus.OK, "osor_driver: chambers", "tracking", values)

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


def _describe_nack(nack: Nack | None) -> str:
    if nack is None:
        return "none"
    return f"{nack.reason.name} for message type 0x{nack.rejected_type:02x} (seq {nack.rejected_seq})"


def _status(level: bytes, name: str, message: str, values: dict[str, object]) -> DiagnosticStatus:
    return DiagnosticStatus(
        level=level,
        name=name,
        message=message,
        hardware_id="osor_hand",
        values=[KeyValue(key=key, value=str(value)) for key, value in values.items()],
    )

"""What the driver reports on /diagnostics, computed from the core's state (no ROS here).

One report per concern: the link (state, rates, error counters, latency), safety (e-stop, latched
faults, watchdog), the chambers (holding, moving, leaking, not following) and the IMUs (faulty
IMUs and the joints they leave unknown). The node turns each into a diagnostic_msgs/DiagnosticStatus.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from osor_msgs_py.layout import CHAMBER_NAMES, IMU_NAMES, JOINT_NAMES
from osor_protocol.messages import MsgType, Nack, StatusFlag

from .core import DriverCore, LinkState
from .guard import SETTLED_PA

LATENCY_WINDOW = 2000  # samples kept for the latency percentiles
#: A chamber off its setpoint without getting closer for this fraction of the fault time is named.
NOT_FOLLOWING_WARN_FRACTION = 0.3


class Level(IntEnum):
    """diagnostic_msgs/DiagnosticStatus levels."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclass(frozen=True)
class Report:
    level: Level
    name: str
    message: str
    values: dict[str, str]


class LatencyWindow:
    """Telemetry read -> publish returned, over the most recent samples."""

    def __init__(self, size: int = LATENCY_WINDOW) -> None:
        self._values: deque[float] = deque(maxlen=size)

    def add(self, latency_s: float) -> None:
        self._values.append(latency_s)

    def percentiles_ms(self) -> dict[str, str]:
        if not self._values:
            return {"latency_p50_ms": "n/a", "latency_p99_ms": "n/a", "latency_max_ms": "n/a"}
        p50, p99, top = np.percentile(np.fromiter(self._values, float), [50, 99, 100]) * 1e3
        return {"latency_p50_ms": f"{p50:.3f}", "latency_p99_ms": f"{p99:.3f}", "latency_max_ms": f"{top:.3f}"}


def _kpa(values: np.ndarray) -> str:
    return " ".join(f"{v / 1e3:.1f}" for v in values)


def _degrees(values_rad: np.ndarray) -> str:
    return " ".join(f"{v:.2f}" for v in np.rad2deg(values_rad))


def _names(names: tuple[str, ...], mask: np.ndarray) -> str:
    return ", ".join(names[i] for i in np.flatnonzero(mask))


def _nack_text(nack: Nack | None) -> str:
    """e.g. 'SETPOINTS #41: NO_SESSION'; 'none' before the controller has rejected anything."""
    if nack is None:
        return "none"
    try:
        kind = MsgType(nack.rejected_type).name
    except ValueError:
        kind = f"type 0x{nack.rejected_type:02x}"
    return f"{kind} #{nack.rejected_seq}: {nack.reason.name}"


def link_report(core: DriverCore, port: str, low_latency: bool, rate_hz: float, latency: LatencyWindow) -> Report:
    decoder, counters, status = core.decoder_stats, core.counters, core.last_status
    if core.state is not LinkState.CONNECTED:
        detail = f" ({core.last_error})" if core.last_error else ""
        level, message = Level.ERROR, f"link {core.state.value}{detail}: outputs stale"
    elif core.stale:
        level, message = Level.WARN, "connected, but telemetry is stale"
    else:
        level, message = Level.OK, f"connected, {rate_hz:.0f} Hz"
    values = {
        "port": port,
        "low_latency_mode": "accepted" if low_latency else "not available on this port",
        "state": core.state.value,
        "stale": str(core.stale),
        "telemetry_rate_hz": f"{rate_hz:.1f}",
        # The controller's own word that the hand is at rest and it streams at the idle rate (a
        # rate measured low may also be frames lost or a controller starved of CPU).
        "controller_idle": str(bool(core.last_sample.status & StatusFlag.IDLE)) if core.last_sample else "unknown",
        "bytes_received": str(decoder.bytes_received),
        "frames_ok": str(decoder.frames_ok),
        "frames_sent": str(counters.frames_sent),
        "crc_errors": str(decoder.crc_errors),
        "framing_errors": str(decoder.framing_errors + decoder.oversize_dropped),
        "frames_lost": str(counters.frames_lost),
        "late_frames_not_published": str(counters.late_frames),
        "clock_resyncs": str(counters.clock_resyncs),
        "message_errors": str(counters.message_errors),
        "nacks": str(counters.nacks),
        "last_nack": _nack_text(core.last_nack),
        "link_losses": str(counters.link_losses),
        "reconnects": str(counters.reconnects),
        "controller_rx_crc_errors": str(status.rx_crc_errors) if status else "unknown",
        "controller_tx_frames_dropped": str(status.tx_frames_dropped) if status else "unknown",
        **latency.percentiles_ms(),
    }
    return Report(level, "link", message, values)


def safety_report(core: DriverCore) -> Report:
    counters, status, sample = core.counters, core.last_status, core.last_sample
    watchdog_latched = sample is not None and StatusFlag.WATCHDOG_VENTED in sample.status
    if core.fault:
        level, message = Level.ERROR, f"fault latched: {core.fault}"
    elif not core.enabled:
        level, message = Level.WARN, "e-stop engaged: call the enable service"
    elif watchdog_latched:
        level, message = Level.WARN, "the controller's watchdog vented the hand; the next command clears it"
    else:
        level, message = Level.OK, "enabled"
    values = {
        "enabled": str(core.enabled),
        "fault": core.fault or "none",
        "accepting_commands": "yes" if not core.refusal() else f"no: {core.refusal()}",
        "estops": str(counters.estops),
        "overpressure_vents": str(counters.overpressure_vents),
        "tracking_faults": str(counters.tracking_faults),
        "commands_rejected": str(counters.commands_rejected),
        "watchdog_trips": str(status.watchdog_trips) if status else "unknown",
        "controller_flags": sample.status.name if sample is not None and sample.status else "none",
    }
    return Report(level, "safety", message, values)


def chamber_report(core: DriverCore) -> Report:
    """Holding (OK), moving toward the setpoints (OK), leaking (WARN), off their setpoints without
    getting closer (WARN, ERROR once that latched a fault): each with the chambers named."""
    sample = core.last_sample
    if sample is None:
        return Report(Level.STALE, "chambers", "no telemetry yet", {})
    watch = core.watch
    error = sample.pressure_pa - core.in_force_pa
    fault_s = core.settings.guard.tracking_fault_s
    not_following = watch.not_following(NOT_FOLLOWING_WARN_FRACTION * fault_s)
    leaking = watch.leaking()
    moving = np.abs(error) >= SETTLED_PA
    if not_following.any():
        worst = ", ".join(f"{CHAMBER_NAMES[i]} {error[i] / 1e3:+.1f} kPa" for i in np.flatnonzero(not_following))
        level = Level.ERROR if core.fault else Level.WARN
        message = f"not following their setpoints (stuck valve?): {worst}"
    elif leaking.any():
        level, message = Level.WARN, f"valves keep opening while holding (leak?): {_names(CHAMBER_NAMES, leaking)}"
    elif moving.any():
        level, message = Level.OK, f"moving toward their setpoints: {_names(CHAMBER_NAMES, moving)}"
    else:
        level, message = Level.OK, f"holding, within {np.abs(error).max() / 1e3:.1f} kPa"
    values = {
        "pressures_kpa": _kpa(sample.pressure_pa),
        "setpoints_kpa": _kpa(core.in_force_pa),
        "targets_kpa": _kpa(core.target_pa),
        "tracking_error_kpa": _kpa(error),
        "valve_activity_holding": " ".join(f"{a:.3f}" for a in watch.activity),
        "leaking": _names(CHAMBER_NAMES, leaking) or "none",
        "not_following": _names(CHAMBER_NAMES, not_following) or "none",
    }
    return Report(level, "chambers", message, values)


def imu_report(core: DriverCore) -> Report:
    """ERROR while any joint is published as unknown, naming the joints and the IMUs behind them."""
    sample, health = core.last_sample, core.imu_health
    if sample is None:
        return Report(Level.STALE, "imus", "no telemetry yet", {})
    unknown = ~sample.joint_valid
    causes = [
        f"{kind}: {_names(IMU_NAMES, mask)}"
        for kind, mask in (("stale", health.stale), ("implausible", health.implausible), ("frozen", health.frozen))
        if mask.any()
    ]
    if health.inconsistent.any():
        causes.append(f"hinge inconsistent: {_names(JOINT_NAMES, health.inconsistent)}")
    recovering = health.faulty & ~(health.stale | health.implausible | health.frozen)
    if recovering.any():
        causes.append(f"recovering: {_names(IMU_NAMES, recovering)}")
    if unknown.any():
        cause = f" ({'; '.join(causes)})" if causes else " (estimate not certain yet)"
        level, message = Level.ERROR, f"joints unknown, published as NaN: {_names(JOINT_NAMES, unknown)}{cause}"
    elif causes:
        level, message = Level.WARN, "; ".join(causes)
    else:
        level, message = Level.OK, f"{len(IMU_NAMES)} IMUs healthy, every joint measured"
    estimator = core.estimator
    values = {
        "unknown_joints": _names(JOINT_NAMES, unknown) or "none",
        "faulty_imus": _names(IMU_NAMES, health.faulty) or "none",
        "invalid_samples": " ".join(str(v) for v in health.invalid_samples),
        "implausible_samples": " ".join(str(v) for v in health.implausible_samples),
        "order": " ".join(IMU_NAMES),
        "angle_std_deg": _degrees(estimator.angle_std_rad),
        "reacquisitions": " ".join(str(v) for v in estimator.reacquisitions),
        "joint_order": " ".join(JOINT_NAMES),
    }
    if estimator.settings.mounting_std_rad > 0.0:  # the hinge-axis tilts learnt, the largest of each joint's
        values["hinge_tilt_deg"] = _degrees(np.abs(estimator.axis_tilt_rad).max(axis=1))
    return Report(level, "imus", message, values)

"""What the driver reports on /diagnostics, computed from its state (no ROS here).

One report per concern: the link (state, rates, error counters, latency), safety (e-stop, latched
faults, watchdog), the chambers (tracking, valve activity) and the IMUs (health). The node turns
each report into a diagnostic_msgs/DiagnosticStatus.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from enum import IntEnum

import numpy as np

from osor_msgs_py.layout import CHAMBER_NAMES, IMU_NAMES
from osor_protocol.messages import StatusFlag

from .driver import HandDriver, LinkState

LEAK_SUSPECT_ACTIVITY = 0.05  # valves open this fraction of the time while holding: a leak?
LATENCY_WINDOW = 2000  # samples kept for the latency percentiles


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


def link_report(driver: HandDriver, rate_hz: float, latency: LatencyWindow) -> Report:
    decoder, link, counters, status = driver.link.decoder_stats, driver.link.stats, driver.counters, driver.last_status
    if driver.state is not LinkState.CONNECTED:
        level, message = Level.ERROR, f"link {driver.state.value}: outputs stale, reconnecting"
    elif driver.stale:
        level, message = Level.WARN, "connected, but telemetry is stale"
    else:
        level, message = Level.OK, f"connected, {rate_hz:.0f} Hz"
    values = {
        "port": driver.link.url,
        "low_latency_mode": "accepted" if driver.link.low_latency else "not available on this port",
        "state": driver.state.value,
        "stale": str(driver.stale),
        "telemetry_rate_hz": f"{rate_hz:.1f}",
        "frames_ok": str(decoder.frames_ok),
        "crc_errors": str(decoder.crc_errors),
        "framing_errors": str(decoder.framing_errors + decoder.oversize_dropped),
        "frames_lost": str(link.frames_lost),
        "late_frames_not_published": str(counters.late_frames),
        "message_errors": str(link.message_errors),
        "nacks": str(link.nacks),
        "link_losses": str(counters.link_losses),
        "reconnects": str(counters.reconnects),
        "controller_rx_crc_errors": str(status.rx_crc_errors) if status else "unknown",
        "controller_tx_frames_dropped": str(status.tx_frames_dropped) if status else "unknown",
        **latency.percentiles_ms(),
    }
    return Report(level, "osor_driver: link", message, values)


def safety_report(driver: HandDriver) -> Report:
    counters, status, sample = driver.counters, driver.last_status, driver.last_sample
    watchdog_latched = sample is not None and StatusFlag.WATCHDOG_VENTED in sample.status
    if driver.fault:
        level, message = Level.ERROR, f"fault latched: {driver.fault}"
    elif not driver.enabled:
        level, message = Level.WARN, "e-stop engaged: call the enable service"
    elif watchdog_latched:
        level, message = Level.WARN, "the controller watchdog vented the hand"
    else:
        level, message = Level.OK, "enabled"
    values = {
        "enabled": str(driver.enabled),
        "fault": driver.fault or "none",
        "estops": str(counters.estops),
        "overpressure_vents": str(counters.overpressure_vents),
        "tracking_faults": str(counters.tracking_faults),
        "commands_rejected": str(counters.commands_rejected),
        "watchdog_trips": str(status.watchdog_trips) if status else "unknown",
        "controller_flags": sample.status.name if sample is not None and sample.status else "none",
    }
    return Report(level, "osor_driver: safety", message, values)


def chamber_report(driver: HandDriver) -> Report:
    sample = driver.last_sample
    if sample is None:
        return Report(Level.STALE, "osor_driver: chambers", "no telemetry yet", {})
    error = sample.pressure_pa - driver.setpoint_pa
    holding = np.array_equal(driver.setpoint_pa, driver.target_pa)
    suspects = np.flatnonzero(driver.valve_activity > LEAK_SUSPECT_ACTIVITY) if holding else np.array([], int)
    level, message = Level.OK, f"tracking within {np.abs(error).max() / 1e3:.1f} kPa"
    if suspects.size:
        names = ", ".join(CHAMBER_NAMES[i] for i in suspects)
        level, message = Level.WARN, f"valves busy while holding (leak?): {names}"
    values = {
        "pressures_kpa": _kpa(sample.pressure_pa),
        "setpoints_kpa": _kpa(driver.setpoint_pa),
        "targets_kpa": _kpa(driver.target_pa),
        "tracking_error_kpa": _kpa(error),
        "valve_activity": " ".join(f"{a:.3f}" for a in driver.valve_activity),
    }
    return Report(level, "osor_driver: chambers", message, values)


def imu_report(driver: HandDriver, previous: tuple[np.ndarray, np.ndarray]) -> Report:
    """IMU health; ``previous`` are the counters at the last report, to judge the recent window."""
    counters = driver.counters
    recent = (counters.invalid_imu_samples - previous[0]) + (counters.implausible_imu_samples - previous[1])
    unhealthy = np.flatnonzero(recent > 0)
    if unhealthy.size:
        level, message = Level.WARN, "unhealthy: " + ", ".join(IMU_NAMES[i] for i in unhealthy)
    else:
        level, message = Level.OK, f"{len(IMU_NAMES)} IMUs healthy"
    values = {
        "invalid_samples": " ".join(str(v) for v in counters.invalid_imu_samples),
        "implausible_samples": " ".join(str(v) for v in counters.implausible_imu_samples),
        "order": " ".join(IMU_NAMES),
    }
    return Report(level, "osor_driver: imus", message, values)

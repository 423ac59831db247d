"""The hardware guard and the chambers' health, as pure functions of what the telemetry shows.

A chamber is *off* while it is far from a steady setpoint (more than ``tracking_fault_pa``) or
beyond its configured limits by more than the controller's overpressure margin. Being off is a
hardware fault only once it has lasted ``tracking_fault_s`` without the chamber getting
``PROGRESS_PA`` closer to its setpoint. So a line that is merely slow never trips: a large volume
venting toward vacuum, or a chamber above a limit that was just lowered, keeps getting closer. A
stuck valve does not. A reading beyond the controller's own maximum by its margin, or the
controller's OVERPRESSURE flag, is a fault at once.

The setpoints compared against are the ones *in force* on the controller: what the driver last
sent, or 0 Pa after the controller vented by itself (its watchdog, a handshake).

Leaks show as valve activity while a chamber holds: the fraction of time its valves open while it
has sat within ``SETTLED_PA`` of a steady setpoint. A healthy chamber's valves stay shut once it
has settled, and a leaking one keeps topping up. Activity while a chamber moves or vents is not
evidence of anything, so it is not counted.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np

from osor_msgs_py.layout import CHAMBER_NAMES, NUM_CHAMBERS
from osor_protocol.messages import OVERPRESSURE_MARGIN_PA

from .commands import PressureLimits

PROGRESS_PA = 1_000.0  # a chamber this much closer to its setpoint than before is still following it
SETTLED_PA = 3_000.0  # within this of a steady setpoint, a chamber holds
ACTIVITY_TIME_CONSTANT_S = 1.0  # averaging of the valve-open fraction while holding
LEAK_ACTIVITY = 0.05  # valves open this fraction of the time while holding: a leak
LEAK_JUDGED_AFTER_S = 1.5  # ... judged once a chamber has held this long


@dataclass(frozen=True)
class GuardSettings:
    tracking_fault_pa: float = 15_000.0  # a chamber this far from a steady setpoint ...
    tracking_fault_s: float = 1.0  # ... this long, without getting closer, has a hardware fault


class FaultKind(StrEnum):
    OVERPRESSURE = "overpressure"
    NOT_FOLLOWING = "not following"


@dataclass(frozen=True)
class HardwareFault:
    kind: FaultKind
    channels: tuple[int, ...]
    message: str


@dataclass(frozen=True)
class ChamberWatch:
    """What the guard remembers between telemetry batches, per chamber."""

    setpoint_pa: np.ndarray  # the setpoints in force at the last check; a change restarts the clocks
    off_s: np.ndarray  # how long the chamber has been off without getting closer
    closest_pa: np.ndarray  # the closest it has come to its setpoint while off
    settled_s: np.ndarray  # how long it has held within SETTLED_PA of a steady setpoint
    activity: np.ndarray  # its valve-open fraction while holding (average over ~1 s)

    @classmethod
    def start(cls) -> ChamberWatch:
        zeros = np.zeros(NUM_CHAMBERS)
        return cls(zeros, zeros, np.full(NUM_CHAMBERS, np.inf), zeros, zeros)

    def leaking(self) -> np.ndarray:
        """Chambers whose valves keep opening while they hold: (12,) bool."""
        return (self.settled_s >= LEAK_JUDGED_AFTER_S) & (self.activity > LEAK_ACTIVITY)

    def not_following(self, after_s: float) -> np.ndarray:
        """Chambers that have been off, without getting closer, for at least ``after_s``: (12,) bool."""
        return self.off_s >= after_s


def watch_chambers(
    watch: ChamberWatch,
    pressure_pa: np.ndarray,
    valves_open: np.ndarray,
    *,
    setpoint_pa: np.ndarray,
    limits: PressureLimits,
    controller_max_pa: float,
    overpressure_flag: bool,
    dt_s: float,
    settings: GuardSettings = GuardSettings(),
) -> tuple[ChamberWatch, HardwareFault | None]:
    """The watch after a batch of ``n`` frames ``dt_s`` long, and the fault it shows, if any.

    ``pressure_pa`` (n, 12) as measured; ``valves_open`` (n, 12), either valve of a channel open;
    ``setpoint_pa`` (12,) in force; ``controller_max_pa`` the controller's own maximum (HELLO_ACK)."""
    hard = fault_beyond_controller(pressure_pa, controller_max_pa, overpressure_flag)
    latest = pressure_pa[-1]
    steady = setpoint_pa == watch.setpoint_pa
    error = np.abs(latest - setpoint_pa)
    beyond = (latest > limits.max_pa + OVERPRESSURE_MARGIN_PA) | (latest < limits.min_pa - OVERPRESSURE_MARGIN_PA)
    off = (steady & (error > settings.tracking_fault_pa)) | beyond
    closer = error < watch.closest_pa - PROGRESS_PA
    closest = np.where(off, np.where(closer, error, watch.closest_pa), np.inf)
    off_s = np.where(off & ~closer, watch.off_s + dt_s, 0.0)
    settled = steady & (error < SETTLED_PA)
    activity = np.where(
        settled,
        watch.activity + (valves_open.mean(axis=0) - watch.activity) * min(1.0, dt_s / ACTIVITY_TIME_CONSTANT_S),
        0.0,
    )
    settled_s = np.where(settled, watch.settled_s + dt_s, 0.0)
    watch = ChamberWatch(setpoint_pa.copy(), off_s, closest, settled_s, activity)
    if hard is not None:
        return watch, hard
    stuck = off_s > settings.tracking_fault_s
    if not stuck.any():
        return watch, None
    channels = tuple(np.flatnonzero(stuck).tolist())
    over = [i for i in channels if latest[i] > limits.max_pa[i] + OVERPRESSURE_MARGIN_PA]
    watch = replace(watch, off_s=np.zeros(NUM_CHAMBERS))
    if over:
        described = ", ".join(
            f"{CHAMBER_NAMES[i]} {latest[i] / 1e3:.1f} kPa (limit {limits.max_pa[i] / 1e3:.0f})" for i in over
        )
        return watch, HardwareFault(FaultKind.OVERPRESSURE, tuple(over), f"overpressure, not coming down: {described}")
    described = ", ".join(
        f"{CHAMBER_NAMES[i]} at {latest[i] / 1e3:.1f} kPa for {setpoint_pa[i] / 1e3:.1f}" for i in channels
    )
    return watch, HardwareFault(
        FaultKind.NOT_FOLLOWING, channels, f"chambers do not follow their setpoints (stuck valve?): {described}"
    )


def fault_beyond_controller(
    pressure_pa: np.ndarray, controller_max_pa: float, overpressure_flag: bool
) -> HardwareFault | None:
    """An overpressure beyond the controller's own maximum plus its margin in any frame of the batch
    (n, 12), or its OVERPRESSURE flag; naming the chambers (the highest one if none is beyond)."""
    peak = pressure_pa.max(axis=0)
    beyond = np.flatnonzero(peak > controller_max_pa + OVERPRESSURE_MARGIN_PA)
    if not beyond.size and not overpressure_flag:
        return None
    named = beyond if beyond.size else np.array([int(np.argmax(peak))])
    described = ", ".join(f"{CHAMBER_NAMES[i]} {peak[i] / 1e3:.1f} kPa" for i in named)
    source = "the controller reports OVERPRESSURE" if overpressure_flag else "overpressure"
    limit = f"{controller_max_pa / 1e3:.0f} kPa + {OVERPRESSURE_MARGIN_PA / 1e3:.0f} kPa margin"
    return HardwareFault(FaultKind.OVERPRESSURE, tuple(named.tolist()), f"{source}: {described} (limit {limit})")

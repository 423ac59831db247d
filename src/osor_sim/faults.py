"""Faults the simulated hand can inject, to test that the driver survives and reports each one.

All are off by default. Times are simulated seconds since the simulator started. Link faults act on
the bytes the controller sends (``ByteFaults``) or on the port itself (the pty server); hardware
faults act in the firmware (stuck valve, an IMU that stops, sends garbage or freezes, a controller
reset) or in the plant (leaking chamber).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from osor_config import ConfigNode
from osor_msgs_py.layout import NUM_CHAMBERS, NUM_IMUS

LITRE_PER_S_BAR = 1e-8  # m^3 / (s Pa)


@dataclass(frozen=True)
class FaultSettings:
    drop_byte_probability: float = 0.0  # each sent byte is lost with this probability
    corrupt_byte_probability: float = 0.0  # each sent byte gets one bit flipped with this probability
    latency_spike_probability: float = 0.0  # per tick, the output stalls for latency_spike_s
    latency_spike_s: float = 0.0
    stuck_valve_channel: int | None = None  # this channel's valve is stuck ...
    stuck_valve: str = "fill"  # ... "fill" or "exhaust" ...
    stuck_open: bool = True  # ... open (True) or closed (False)
    leak_channel: int | None = None  # this channel leaks to atmosphere ...
    leak_conductance: float = 0.0  # ... through this ISO 6358 conductance, m^3/(s Pa)
    imu_stop: int | None = None  # this IMU's samples are flagged invalid from imu_fault_at_s on
    imu_garbage: int | None = None  # this IMU sends random counts, flagged valid, from imu_fault_at_s on
    imu_frozen: int | None = None  # this IMU repeats its last sample, flagged valid, from imu_fault_at_s on
    imu_fault_at_s: float = 0.0
    controller_reset_at_s: float | None = None  # the controller reboots (session lost) at this time
    port_loss_at_s: float | None = None  # the serial device disappears at this time ...
    port_loss_s: float = 1.0  # ... for this long

    @property
    def any_byte_fault(self) -> bool:
        return self.drop_byte_probability > 0 or self.corrupt_byte_probability > 0


def _optional_index(node: ConfigNode, key: str, count: int) -> int | None:
    if key not in node or node.raw(key) is None:
        return None
    return node.integer(key, low=0, high=count - 1)


def _optional_time(node: ConfigNode, key: str) -> float | None:
    if key not in node or node.raw(key) is None:
        return None
    return node.number(key, low=0.0)


def load_faults(node: ConfigNode) -> FaultSettings:
    """Faults from the ``faults`` section of sim.yaml; null or absent keys are off."""
    valve = node.string("stuck_valve") if "stuck_valve" in node else "fill"
    if valve not in ("fill", "exhaust"):
        raise node.error("stuck_valve", f"{valve!r} is not 'fill' or 'exhaust'")
    return FaultSettings(
        drop_byte_probability=node.number("drop_byte_probability", low=0.0, high=1.0),
        corrupt_byte_probability=node.number("corrupt_byte_probability", low=0.0, high=1.0),
        latency_spike_probability=node.number("latency_spike_probability", low=0.0, high=1.0),
        latency_spike_s=node.number("latency_spike_s", low=0.0, high=60.0),
        stuck_valve_channel=_optional_index(node, "stuck_valve_channel", NUM_CHAMBERS),
        stuck_valve=valve,
        stuck_open=bool(node.raw("stuck_open")) if "stuck_open" in node else True,
        leak_channel=_optional_index(node, "leak_channel", NUM_CHAMBERS),
        leak_conductance=node.number("leak_conductance_l_per_s_bar", low=0.0, high=10.0) * LITRE_PER_S_BAR,
        imu_stop=_optional_index(node, "imu_stop", NUM_IMUS),
        imu_garbage=_optional_index(node, "imu_garbage", NUM_IMUS),
        imu_frozen=_optional_index(node, "imu_frozen", NUM_IMUS),
        imu_fault_at_s=node.number("imu_fault_at_s", low=0.0),
        controller_reset_at_s=_optional_time(node, "controller_reset_at_s"),
        port_loss_at_s=_optional_time(node, "port_loss_at_s"),
        port_loss_s=node.number("port_loss_s", low=0.0, high=600.0),
    )


class ByteFaults:
    """Drops and corrupts bytes on their way out, seeded."""

    def __init__(self, faults: FaultSettings, rng: np.random.Generator) -> None:
        self.faults = faults
        self.rng = rng
        self.dropped = 0
        self.corrupted = 0

    def apply(self, data: bytes) -> bytes:
        if not data or not self.faults.any_byte_fault:
            return data
        raw = np.frombuffer(data, dtype=np.uint8).copy()
        flip = self.rng.random(raw.size) < self.faults.corrupt_byte_probability
        raw[flip] ^= (1 << self.rng.integers(0, 8, int(flip.sum()))).astype(np.uint8)
        keep = self.rng.random(raw.size) >= self.faults.drop_byte_probability
        self.corrupted += int(flip.sum())
        self.dropped += int((~keep).sum())
        return raw[keep].tobytes()

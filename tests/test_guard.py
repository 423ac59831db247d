"""The hardware guard and chamber health as pure functions: what is a fault, what is not."""

from __future__ import annotations

import numpy as np

from osor_driver.commands import PressureLimits
from osor_driver.guard import ChamberWatch, FaultKind, GuardSettings, watch_chambers
from osor_protocol.messages import OVERPRESSURE_MARGIN_PA

LIMITS = PressureLimits.uniform(-50e3, 140e3)
CONTROLLER_MAX_PA = 140e3
DT = 0.005  # a batch of 5 frames at 1 kHz


def _run(pressures, setpoints, *, limits=LIMITS, valves=None, flag=False, watch=None, settings=None):
    """Feed batches (each (12,) pressures and setpoints) through the guard; the watch and every fault."""
    watch = ChamberWatch.start() if watch is None else watch
    faults = []
    for pressure, setpoint in zip(pressures, setpoints, strict=True):
        open_ = np.zeros((1, 12), bool) if valves is None else valves
        watch, fault = watch_chambers(
            watch,
            np.asarray(pressure, float)[None],
            open_,
            setpoint_pa=np.asarray(setpoint, float),
            limits=limits,
            controller_max_pa=CONTROLLER_MAX_PA,
            overpressure_flag=flag,
            dt_s=DT,
            settings=settings or GuardSettings(),
        )
        faults.append(fault)
    return watch, [f for f in faults if f is not None]


def test_holding_the_maximum_with_ripple_is_never_a_fault():
    rng = np.random.default_rng(1)
    steps = 2000  # 10 s
    pressures = 140e3 + rng.normal(0.0, 500.0, (steps, 12))  # ripple and noise above the limit too
    _, faults = _run(pressures, [np.full(12, 140e3)] * steps)
    assert faults == []


def test_a_reading_beyond_the_controllers_maximum_and_margin_is_a_fault_at_once_naming_the_chamber():
    pressure = np.full(12, 100e3)
    pressure[8] = CONTROLLER_MAX_PA + OVERPRESSURE_MARGIN_PA + 1e3
    _, faults = _run([pressure], [np.full(12, 100e3)])
    assert len(faults) == 1 and faults[0].kind is FaultKind.OVERPRESSURE and faults[0].channels == (8,)
    assert "index_distal 151.0 kPa" in faults[0].message


def test_the_controllers_overpressure_flag_names_the_highest_chamber():
    pressure = np.full(12, 100e3)
    pressure[3] = 139e3
    _, faults = _run([pressure], [np.full(12, 100e3)], flag=True)
    assert (
        faults[0].channels == (3,) and "the controller reports OVERPRESSURE: ring_distal 139.0 kPa" in faults[0].message
    )


def test_a_limit_lowered_below_a_held_pressure_is_not_a_fault_while_the_chamber_comes_down():
    """123 kPa held, the limit lowered to 60 kPa: the setpoint is 60 at once (as the core clamps it),
    the chamber vents at its own pace, so it keeps getting closer: no fault."""
    limits = PressureLimits.uniform(-50e3, 60e3)
    pressures = [np.full(12, 123e3 - 25e3 * t) for t in np.arange(0, 3, DT)]  # 25 kPa/s down to 60 kPa
    pressures = [np.maximum(p, 60e3) for p in pressures]
    _, faults = _run(pressures, [np.full(12, 60e3)] * len(pressures), limits=limits)
    assert faults == []


def test_a_chamber_stuck_above_its_limit_is_an_overpressure_after_the_fault_time():
    limits = PressureLimits.uniform(-50e3, 60e3)
    steps = int(1.5 / DT)
    _, faults = _run([np.full(12, 75e3)] * steps, [np.full(12, 60e3)] * steps, limits=limits)
    assert faults and faults[0].kind is FaultKind.OVERPRESSURE and len(faults[0].channels) == 12
    assert "not coming down" in faults[0].message


def test_a_chamber_that_does_not_follow_a_steady_setpoint_is_a_fault_but_a_slow_one_is_not():
    steps = int(1.5 / DT)
    stuck = np.full(12, 80e3)
    stuck[5] = 20e3  # stays far from its setpoint
    slow = [np.where(np.arange(12) == 5, 20e3 + 40e3 * k * DT, 80e3) for k in range(steps)]  # 40 kPa/s
    _, stuck_faults = _run([stuck] * steps, [np.full(12, 80e3)] * steps)
    _, slow_faults = _run(slow, [np.full(12, 80e3)] * steps)
    assert stuck_faults[0].kind is FaultKind.NOT_FOLLOWING and stuck_faults[0].channels == (5,)
    assert "middle_proximal at 20.0 kPa for 80.0" in stuck_faults[0].message
    assert slow_faults == []


def test_a_moving_setpoint_restarts_the_clock():
    steps = int(1.5 / DT)
    ramp = [np.full(12, 1e3 * k) for k in range(steps)]  # the setpoint moves every batch
    _, faults = _run([np.zeros(12)] * steps, ramp)
    assert faults == []


def test_valve_activity_counts_only_while_holding_and_names_a_leak():
    steps = int(3.0 / DT)
    leaking = np.zeros((1, 12), bool)
    leaking[0, 2] = True  # channel 2's valve open all the time while the chamber holds
    watch, _ = _run([np.full(12, 60e3)] * steps, [np.full(12, 60e3)] * steps, valves=leaking)
    assert np.flatnonzero(watch.leaking()).tolist() == [2]
    # The same valve activity while the chamber is far from its setpoint (venting) is no evidence.
    watch, _ = _run([np.full(12, 60e3)] * steps, [np.zeros(12)] * steps, valves=np.ones((1, 12), bool))
    assert not watch.leaking().any()

"""Run time against error of the AOB actuator model, all measured in one run.

References (same process): the exact forward solve with 64-point Gauss-Legendre quadrature for the
quadrature study; the configured exact model (16 points) for the fast-path tables. Inputs are 12
random chamber pressures per call over -50..140 kPa, a quarter of them with distal lines near the
closing kink at 0 Pa. Also: the closed-form inverse (exact, and from tabulated slopes), and what
one simulated second of the full hand costs at 1 kHz. Every table is computed, never read from the
table cache (its build time is measured). Prints Markdown for docs/BENCHMARKS.md.

    .venv/bin/python bench/bench_actuator.py [--samples N]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from osor_actuator import FastHand, load_hand_model
from osor_actuator.slopes import TabulatedInverse
from osor_config.table_cache import CACHE_DIR_ENV
from osor_msgs_py.layout import FINGERS, joint_index
from osor_sim.firmware import build_firmware
from osor_sim.settings import load_sim_settings
from timing import per_call_us

DT = 1e-3
DISTAL = [joint_index(f"{finger}_distal") for finger in FINGERS]


def pressures(samples: int, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    p = rng.uniform(-50e3, 140e3, (samples, 12))
    p[: samples // 4, DISTAL] = rng.uniform(-3e3, 3e3, (samples // 4, 5))
    return p


def quadrature_rows(p: np.ndarray) -> list[tuple]:
    reference = load_hand_model(quadrature_order=64).equilibrium(p).angle_rad
    rows = []
    for order in (4, 8, 16, 32, 64):
        model = load_hand_model(quadrature_order=order)
        error = np.rad2deg(np.abs(model.equilibrium(p).angle_rad - reference)).max()
        cost = per_call_us(lambda model=model: [model.equilibrium(row) for row in p[:10]], 6) / 10
        rows.append((f"exact, GL-{order}", cost, cost / 12, error))
    return rows


def table_rows(p: np.ndarray, exact_us: float) -> list[tuple]:
    model = load_hand_model()
    reference = model.equilibrium(p).angle_rad
    rows = []
    for kind in ("linear", "hermite"):
        for points in (101, 251, 1001, 4001):
            start = time.perf_counter()
            fast = FastHand(model, -80e3, 200e3, points, kind)
            build_s = time.perf_counter() - start
            error = np.rad2deg(np.abs(np.array([fast.angles(row)[0] for row in p]) - reference)).max()
            cost = per_call_us(lambda fast=fast: fast.angles(p[0]), 2000)
            rows.append((f"table, {kind}, {points} points (built in {build_s:.2f} s)", cost, exact_us / cost, error))
    return rows


def inverse_row(p: np.ndarray) -> tuple:
    """The exact inverse's cost and round-trip error; the tabulated one's (the planner's) cost and
    its largest difference from the exact one."""
    model = load_hand_model()
    angles = model.equilibrium(p).angle_rad
    recovered = model.pressures_for(angles)
    relative = np.max(np.abs(recovered - p) / np.maximum(np.abs(p), 1e3))
    cost = per_call_us(lambda: model.pressures_for(angles[0]), 500)
    tabulated = TabulatedInverse(model)
    tabulated_cost = per_call_us(lambda: tabulated.pressures_for(angles[0]), 500)
    difference_pa = np.max(np.abs(tabulated.pressures_for(angles) - recovered))
    return cost, relative, tabulated_cost, difference_pa


def held_moment_row(p: np.ndarray) -> tuple[float, float, float, float]:
    """The moments of joints held between rest and their free equilibrium (where contact holds
    them) at each pressure vector: (exact µs, table µs, largest error N m, largest moment N m),
    three poses per call as a slide's Newton step asks."""
    model = load_hand_model()
    fast = FastHand(model, -80e3, 200e3, 1001, "hermite")
    rng = np.random.default_rng(5)
    free = model.equilibrium(p).angle_rad
    held = model.rest_angle_rad + rng.uniform(0.0, 1.0, p.shape) * (free - model.rest_angle_rad)
    exact = np.stack([model.held_moments_nm(pressure, angle) for pressure, angle in zip(p, held, strict=True)])
    tabulated = np.stack([fast.held_moments_nm(pressure, angle) for pressure, angle in zip(p, held, strict=True)])
    poses = np.repeat(held[:1], 3, axis=0)
    exact_us = per_call_us(lambda: model.held_moments_nm(p[0], poses), 200)
    table_us = per_call_us(lambda: fast.held_moments_nm(p[0], poses), 2000)
    return exact_us, table_us, float(np.abs(tabulated - exact).max()), float(np.abs(exact).max())


def simulator_rows() -> list[tuple]:
    rows = []
    scenarios = (("continuous motion (new setpoints every 0.2 s)", 0.2), ("holding a gesture (settled)", None))
    for scenario, period_s in scenarios:
        firmware = build_firmware(load_sim_settings())
        firmware.session_active = True
        firmware._last_host_message_s = 1e12  # no watchdog in a benchmark
        rng = np.random.default_rng(3)
        firmware.setpoint_pa = rng.uniform(-50e3, 140e3, 12)
        for tick in range(500 if period_s else 4000):  # holding: after the joints have settled
            firmware.tick(tick * DT, DT)
        steps = 2000
        start = time.perf_counter()
        for tick in range(steps):
            if period_s and tick % round(period_s / DT) == 0:
                firmware.setpoint_pa = rng.uniform(-50e3, 140e3, 12)
            firmware.plant.step(DT, firmware.fill_open, firmware.exhaust_open)
            firmware._regulate()
        physics = (time.perf_counter() - start) / steps
        start = time.perf_counter()
        for tick in range(steps):
            if period_s and tick % round(period_s / DT) == 0:
                firmware.setpoint_pa = rng.uniform(-50e3, 140e3, 12)
            firmware.tick(1.0 + tick * DT, DT)
        full = (time.perf_counter() - start) / steps
        per_wake = load_sim_settings().ticks_per_wake
        start = time.perf_counter()
        for tick in range(0, steps, per_wake):
            if period_s and tick % round(period_s / DT) < per_wake:
                firmware.setpoint_pa = rng.uniform(-50e3, 140e3, 12)
            firmware.ticks(2.0 + (tick + np.arange(per_wake)) * DT, np.full(per_wake, DT))
        together = (time.perf_counter() - start) / steps
        rows.append((scenario, physics * 1e6, DT / physics, full * 1e6, DT / full, together * 1e6, DT / together))
    return rows


def pareto(rows: list[tuple]) -> set[int]:
    """Indices of rows no other row beats in both time and error."""
    return {
        i for i, (_, t, _, e) in enumerate(rows)
        if not any(t2 <= t and e2 <= e and (t2 < t or e2 < e) for _, t2, _, e2 in rows)
    }  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--samples", type=int, default=1000, help="random pressure vectors per accuracy check")
    p = pressures(parser.parse_args().samples)
    os.environ[CACHE_DIR_ENV] = ""  # every table computed: their build times are measured
    print(
        f"Measured {time.strftime('%Y-%m-%d')} on {platform.machine()}, Python {platform.python_version()}, "
        f"numpy {np.__version__}; {len(p)} random 12-chamber pressure vectors.\n"
    )

    quadrature = quadrature_rows(p)
    print("### Exact forward solve (Chandrupatla bracketed root, xtol 1e-12 rad)\n")
    print("| configuration | µs per 12-chamber call | µs per chamber | max error vs GL-64 (deg) |")
    print("|---|---:|---:|---:|")
    for name, cost, per_chamber, error in quadrature:
        print(f"| {name} | {cost:.0f} | {per_chamber:.1f} | {error:.1e} |")

    model = load_hand_model()
    start = time.perf_counter()
    model.equilibrium(p)
    batched = (time.perf_counter() - start) / p.size * 1e6
    print(f"\nBatched ({len(p)} vectors in one vectorised call, as tables are built): {batched:.1f} µs per chamber.")

    exact_us = quadrature[2][1]
    tables = table_rows(p, exact_us)
    best = pareto(tables)
    print("\n### Fast path against the exact model (GL-16)\n")
    print("| configuration | µs per 12-chamber call | speed-up vs exact | max error (deg) | Pareto |")
    print("|---|---:|---:|---:|:-:|")
    for i, (name, cost, speedup, error) in enumerate(tables):
        print(f"| {name} | {cost:.1f} | {speedup:.0f}× | {error:.1e} | {'★' if i in best else ''} |")

    cost, relative, tabulated_cost, difference_pa = inverse_row(p)
    print(
        f"\nClosed-form coupled inverse (12 joints -> 12 pressures): {cost:.0f} µs per call; "
        f"inverse(forward(p)) = p to {relative:.1e} relative (pressures floored at 1 kPa). "
        f"From tabulated slopes (the planner's): {tabulated_cost:.0f} µs per call ({cost / tabulated_cost:.0f}× "
        f"faster), at most {difference_pa:.2g} Pa from the exact one.\n"
    )

    exact_us, table_us, error_nm, largest_nm = held_moment_row(p)
    print(
        f"Moments of held joints (what contact presses with, three poses per call as a slide's Newton step "
        f"asks): exact {exact_us:.0f} µs, from the fast path's segment table {table_us:.0f} µs "
        f"({exact_us / table_us:.0f}× faster), at most {error_nm:.1e} N m from the exact ones (moments up to "
        f"{largest_nm:.2f} N m).\n"
    )

    print("### Simulated hand, per simulated millisecond (1 kHz)\n")
    per_wake = load_sim_settings().ticks_per_wake
    print(
        "| scenario | physics µs | × real time | full controller tick µs, one at a time | × real time "
        f"| the same, {per_wake} ticks at once µs per tick | × real time |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    for scenario, physics, physics_rt, full, full_rt, together, together_rt in simulator_rows():
        print(
            f"| {scenario} | {physics:.0f} | {physics_rt:.1f} | {full:.0f} | {full_rt:.1f} | {together:.0f} "
            f"| {together_rt:.1f} |"
        )
    print(
        "\nPhysics = pneumatics, hysteresis, AOB fast path, joint lag and the firmware's regulation; the full tick "
        "adds IMU synthesis for 13 IMUs, telemetry encoding and COBS framing. Ticks at once "
        f"(`ControllerFirmware.ticks`, as the pty server runs {per_wake} per wake-up, `ticks_per_wake`) sample the "
        "IMUs and encode the telemetry of all of them in one batch."
    )


if __name__ == "__main__":
    main()

"""Joint angles from 13 IMUs: the hinge filter against imufusion and ahrs on the same data, one run.

Scenario (osor_sim.scenario, seeded): 60 s of fast pneumatic joint motion between random targets
inside each joint's reach (AOB model), the wrist turning so that finger or palm hinges sometimes
point up, 0.5 deg/s (1 sigma per axis) gyro bias with slow drift, 0.02 g accelerometer noise,
2 mg accelerometer bias, lever-arm accelerations, 5 % timestamp jitter, int16 quantisation.

Anchors run per IMU, each given the true initial orientation and a 5-s rest-period gyro-bias
calibration (their best settings from a sweep on seed 1); joint angles from their orientations are
the relative rotation projected on the hinge axis (``osor_estimator.angles.hinge_angle``). The hinge
filter gets neither: it starts from the vented hand's rest angles and learns its biases online.
Errors exclude the first second (every method converging). Costs are per tick for 13 IMUs,
including angle extraction. Prints Markdown for docs/BENCHMARKS.md.

    .venv/bin/python bench/bench_estimator.py [--seconds 60] [--seeds 1 2 3]
        [--sections compare noise gyro targets biases pareto hour]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import platform
import time
import warnings
from collections.abc import Callable

import imufusion
import numpy as np
from ahrs.filters import EKF, Madgwick, Mahony

from osor_actuator import load_hand_model
from osor_estimator import EstimatorSettings, HingeFilter, JointFrames
from osor_estimator.angles import hinge_angle
from osor_estimator.axis_tilt import tilt_and_twist
from osor_kinematics import load_hand_kinematics
from osor_kinematics import quaternion as quat
from osor_kinematics.rotations import rot_y
from osor_msgs_py.layout import JOINT_CHILD_IMU, JOINT_PARENT_IMU, NUM_IMUS
from osor_sim.scenario import BENCHMARK_IMU, G, Scenario, ScenarioChunk, ScenarioSettings, hand_reach_rad

KINEMATICS = load_hand_kinematics()
MODEL = load_hand_model()
REACH = hand_reach_rad(MODEL)
REST_S = 5.0
SETTLE_S = 1.0
ELEVATION_BINS_DEG = (0.0, 30.0, 60.0, 90.01)
TIMING_TICKS = 2000


@dataclasses.dataclass
class Run:
    """One scenario: the motion chunk, the rest chunk before it, the true sensor orientations."""

    chunk: ScenarioChunk
    rest: ScenarioChunk
    mounting: np.ndarray
    start_sensor_quat: np.ndarray
    hinge_elevation_deg: np.ndarray  # (T, 12)
    rate_hz: float


def make_run(seed: int, rate_hz: float, seconds: float, accel_noise_g: float = 0.02, **imu_changes: float) -> Run:
    imu = dataclasses.replace(BENCHMARK_IMU, accel_noise_m_s2=accel_noise_g * G, **imu_changes)
    start = np.random.default_rng(seed + 1000).uniform(REACH[:, 0], REACH[:, 1])
    scenario = Scenario(ScenarioSettings(seed=seed, rate_hz=rate_hz, imu=imu), KINEMATICS, REACH, start)
    rest = scenario.rest_chunk(int(REST_S * rate_hz))
    chunk = scenario.chunk(int(seconds * rate_hz))
    world = KINEMATICS.segment_orientations(chunk.angle_rad, chunk.palm_base_in_world)
    hinge_axis_z = world[:, JOINT_CHILD_IMU, 2, 1]  # world z of each child's y (hinge) axis
    first = KINEMATICS.segment_orientations(chunk.angle_rad[0], chunk.palm_base_in_world[0]) @ scenario.imus.mounting
    return Run(
        chunk,
        rest,
        scenario.imus.mounting,
        quat.from_matrix(first),
        np.rad2deg(np.arcsin(np.clip(np.abs(hinge_axis_z), 0.0, 1.0))),
        rate_hz,
    )


def angles_from_orientations(sensor_quat: np.ndarray, mounting: np.ndarray) -> np.ndarray:
    """Joint angles (T, 12) from world-from-sensor quaternions (T, 13, 4), continuous in time."""
    segment = quat.to_matrix(sensor_quat) @ np.swapaxes(mounting, -1, -2)
    relative = np.swapaxes(KINEMATICS.attach, -1, -2) @ np.swapaxes(segment[:, JOINT_PARENT_IMU], -1, -2)
    return np.unwrap(hinge_angle(relative @ segment[:, JOINT_CHILD_IMU]), axis=0)


def errors(run: Run, estimate_rad: np.ndarray) -> dict[str, float]:
    settle = int(SETTLE_S * run.rate_hz)
    error = np.rad2deg(estimate_rad - run.chunk.angle_rad)
    # A library's angle may sit on another 2 pi branch than the truth; compare modulo 360 deg.
    error = (error + 180.0) % 360.0 - 180.0
    error, elevation = np.abs(error[settle:]), run.hinge_elevation_deg[settle:]
    out = {"rms": float(np.sqrt(np.mean(error**2))), "max": float(error.max())}
    for low, high in itertools.pairwise(ELEVATION_BINS_DEG):
        selected = error[(elevation >= low) & (elevation < high)]
        out[f"rms_{low:.0f}"] = float(np.sqrt(np.mean(selected**2))) if selected.size else float("nan")
    return out


def run_hinge(
    run: Run, settings: EstimatorSettings, ticks: int | None = None, frames: JointFrames | None = None
) -> tuple[np.ndarray, float]:
    """The hinge filter over the run, on the configured frames unless told ``frames``."""
    frames = JointFrames.from_kinematics(KINEMATICS) if frames is None else frames
    estimator = HingeFilter(frames, settings, MODEL.rest_angle_rad)
    c = run.chunk
    out = np.empty_like(c.angle_rad)
    start = time.perf_counter()
    for k in range(ticks or c.time_s.size):
        estimator.update(c.accel_m_s2[k], c.gyro_rad_s[k], c.valid[k], c.dt_s[k])
        out[k] = estimator.angle_rad
    return out, (time.perf_counter() - start) / (ticks or c.time_s.size) * 1e6


def rest_bias(run: Run) -> np.ndarray:
    return run.rest.gyro_rad_s.mean(axis=0)


def run_imufusion(run: Run, gain: float, ticks: int | None = None) -> tuple[np.ndarray, float]:
    settings = imufusion.AhrsSettings(
        sample_rate=run.rate_hz,
        convention=imufusion.CONVENTION_NWU,
        gain=gain,
        gyroscope_range=2000.0,
        acceleration_rejection=10.0,
        magnetic_rejection=0.0,
        rejection_timeout=int(5 * run.rate_hz),
    )
    filters = []
    for i in range(NUM_IMUS):
        ahrs = imufusion.Ahrs()
        ahrs.set_settings(settings)
        ahrs.skip_startup()
        ahrs.set_quaternion(run.start_sensor_quat[i])
        filters.append(ahrs)
    c = run.chunk
    gyro_dps, accel_g = np.rad2deg(c.gyro_rad_s - rest_bias(run)), c.accel_m_s2 / G
    out = np.empty((c.time_s.size, NUM_IMUS, 4))
    waited_s = np.zeros(NUM_IMUS)  # a dropped sample's interval goes to the next sample's update
    start = time.perf_counter()
    for k in range(ticks or c.time_s.size):
        for i, ahrs in enumerate(filters):
            waited_s[i] += c.dt_s[k]
            if c.valid[k, i]:
                ahrs.set_sample_period(waited_s[i])
                ahrs.update_no_magnetometer(gyro_dps[k, i], accel_g[k, i])
                waited_s[i] = 0.0
            out[k, i] = ahrs.get_quaternion()
    return out, (time.perf_counter() - start) / (ticks or c.time_s.size) * 1e6


def run_ahrs(run: Run, make: Callable[[], object], method: str, ticks: int | None = None) -> tuple[np.ndarray, float]:
    c = run.chunk
    gyro = c.gyro_rad_s - rest_bias(run)
    filters = [make() for _ in range(NUM_IMUS)]
    state = run.start_sensor_quat.copy()
    out = np.empty((c.time_s.size, NUM_IMUS, 4))
    start = time.perf_counter()
    for k in range(ticks or c.time_s.size):
        dt = c.dt_s[k]
        for i, ahrs_filter in enumerate(filters):
            state[i] = getattr(ahrs_filter, method)(state[i], gyro[k, i], c.accel_m_s2[k, i], dt=dt)
        out[k] = state
    return out, (time.perf_counter() - start) / (ticks or c.time_s.size) * 1e6


def library_runner(name: str, parameter: float | tuple) -> Callable[[Run], tuple[np.ndarray, float]]:
    if name == "imufusion":
        return lambda run, ticks=None: run_imufusion(run, parameter, ticks)
    if name == "Madgwick":
        return lambda run, ticks=None: run_ahrs(
            run, lambda: Madgwick(frequency=run.rate_hz, gain=parameter), "updateIMU", ticks
        )
    if name == "Mahony":
        k_p, k_i = parameter
        return lambda run, ticks=None: run_ahrs(
            run, lambda: Mahony(frequency=run.rate_hz, k_P=k_p, k_I=k_i), "updateIMU", ticks
        )
    return lambda run, ticks=None: run_ahrs(run, lambda: make_ekf(run.rate_hz, parameter), "update", ticks)


def make_ekf(rate_hz: float, accel_noise: float) -> EKF:
    noises = [BENCHMARK_IMU.gyro_noise_rad_s**2, accel_noise**2, 0.8**2]  # accel noise on the unit vector
    ekf = EKF(frequency=rate_hz, frame="ENU", noises=noises)
    ekf.P = np.eye(4) * 1e-4  # its initial orientation is given (the default P = I diverges here)
    return ekf


SWEEPS: dict[str, tuple] = {
    "imufusion": (0.05, 0.1, 0.2, 0.5, 1.0),
    "Madgwick": (0.003, 0.01, 0.033, 0.1),
    "Mahony": ((0.1, 0.001), (0.3, 0.01), (1.0, 0.1), (2.0, 0.3)),
    "EKF": (0.1, 0.5, 2.0),
}


def extraction_us(run: Run, sensor_quat: np.ndarray) -> float:
    start = time.perf_counter()
    angles_from_orientations(sensor_quat, run.mounting)
    return (time.perf_counter() - start) / sensor_quat.shape[0] * 1e6


def tick_cost_us(run_ticks: Callable[[int], tuple[np.ndarray, float]], ticks: int, repeats: int) -> float:
    """Fastest of ``repeats`` runs over the first ``ticks`` samples (the least-disturbed one)."""
    return min(run_ticks(ticks)[1] for _ in range(repeats))


def timing_ticks(run: Run, wanted: int) -> int:
    return min(wanted, run.chunk.time_s.size)


def evaluate_library(run: Run, name: str, parameter, timed: bool = False) -> tuple[dict[str, float], float]:
    runner = library_runner(name, parameter)
    sensor_quat, _ = runner(run)
    cost = float("nan")
    if timed:
        fast = name == "imufusion"
        ticks = timing_ticks(run, TIMING_TICKS if fast else TIMING_TICKS // 4)
        cost = tick_cost_us(lambda n: runner(run, n), ticks, 5 if fast else 2) + extraction_us(run, sensor_quat)
    return errors(run, angles_from_orientations(sensor_quat, run.mounting)), cost


def hinge_cost_us(run: Run, settings: EstimatorSettings) -> float:
    return tick_cost_us(lambda n: run_hinge(run, settings, n), timing_ticks(run, TIMING_TICKS), 5)


def hinge_settings(**changes: float) -> EstimatorSettings:
    """The filter told the scenario's sensor specification, as a user would take it from the data sheet."""
    told = EstimatorSettings(
        accel_noise_m_s2=BENCHMARK_IMU.accel_noise_m_s2, gyro_noise_rad_s=BENCHMARK_IMU.gyro_noise_rad_s
    )
    return dataclasses.replace(told, **changes)


def fmt(e: dict[str, float]) -> str:
    return f"{e['rms']:.2f} | {e['max']:.2f} | {e['rms_0']:.2f} | {e['rms_30']:.2f} | {e['rms_60']:.2f}"


def sweep_anchors(args: argparse.Namespace) -> dict[str, object]:
    """Best settings of each anchor: a sweep on seed 1 at 200 Hz."""
    sweep_run = make_run(1, 200.0, args.sweep_seconds or args.seconds)
    best: dict[str, object] = {}
    print("### Anchor settings sweep (seed 1, 200 Hz, rest calibration)\n")
    print("| library | setting | RMS deg | max deg |\n|---|---|---|---|")
    for name, values in SWEEPS.items():
        scores = []
        for value in values:
            e, _ = evaluate_library(sweep_run, name, value)
            scores.append((e["rms"], value))
            print(f"| {name} | {value} | {e['rms']:.2f} | {e['max']:.2f} |")
        best[name] = min(scores, key=lambda row: row[0])[1]
    print()
    return best


def compare(args: argparse.Namespace, best: dict[str, object]) -> None:
    print("### Joint-angle error and cost, all methods on the same data\n")
    print(
        "| rate | seed | method | RMS deg | max deg | RMS, hinge < 30 deg up | 30-60 | > 60 | us/tick | x imufusion |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for rate in (200.0, 1000.0):
        for seed in args.seeds:
            run = make_run(seed, rate, args.seconds)
            estimate, _ = run_hinge(run, hinge_settings())
            rows = [("hinge filter (no rest calibration)", errors(run, estimate), hinge_cost_us(run, hinge_settings()))]
            names = list(SWEEPS) if (rate == 200.0 or seed == args.seeds[0]) else ["imufusion"]
            for name in names:
                e, cost = evaluate_library(run, name, best[name], timed=True)
                rows.append((f"{name} ({best[name]}, rest calibration)", e, cost))
            fusion_us = next(cost for label, _, cost in rows if label.startswith("imufusion"))
            for label, e, cost in rows:
                print(f"| {rate:.0f} Hz | {seed} | {label} | {fmt(e)} | {cost:.1f} | {cost / fusion_us:.2f} |")
    print()


def noise_levels(args: argparse.Namespace, best: dict[str, object]) -> None:
    print("### Noise levels (200 Hz): hinge filter vs imufusion\n")
    print("| accel noise | seed | hinge RMS / max deg | imufusion RMS / max deg |\n|---|---|---|---|")
    for noise_g in (0.005, 0.02, 0.05):
        for seed in args.seeds:
            run = make_run(seed, 200.0, args.seconds, noise_g)
            ours = errors(run, run_hinge(run, hinge_settings(accel_noise_m_s2=noise_g * G))[0])
            theirs, _ = evaluate_library(run, "imufusion", best.get("imufusion", 0.5))
            print(
                f"| {noise_g} g | {seed} | {ours['rms']:.2f} / {ours['max']:.2f} | "
                f"{theirs['rms']:.2f} / {theirs['max']:.2f} |"
            )
    print()


def gyro_noise(args: argparse.Namespace, best: dict[str, object]) -> None:
    """A noise density, not a per-sample noise: at 1 kHz a sample carries sqrt(10) times the
    200-Hz one, and the lever-arm term differentiates it."""
    print("### Gyro noise density and dropped samples: hinge filter vs imufusion\n")
    print("| gyro noise | rate | dropped | seed | hinge RMS / max deg | imufusion RMS / max deg |")
    print("|---|---|---|---|---|---|")
    for density_deg in (0.005, 0.1):
        for rate, dropped in itertools.product((100.0, 200.0, 1000.0), (0.0, 0.1)):
            gyro_noise_rad_s = float(np.deg2rad(density_deg) * np.sqrt(rate))
            for seed in args.seeds:
                run = make_run(seed, rate, args.seconds, gyro_noise_rad_s=gyro_noise_rad_s, drop_probability=dropped)
                ours = errors(run, run_hinge(run, hinge_settings(gyro_noise_rad_s=gyro_noise_rad_s))[0])
                theirs, _ = evaluate_library(run, "imufusion", best.get("imufusion", 0.5))
                print(
                    f"| {density_deg} deg/s/sqrt(Hz) | {rate:.0f} Hz | {dropped:.0%} | {seed} | "
                    f"{ours['rms']:.2f} / {ours['max']:.2f} | {theirs['rms']:.2f} / {theirs['max']:.2f} |"
                )
    print()


TARGET_SEEDS = (4, 5, 6, 7, 8, 9)  # never used while the filter was tuned (seeds 1-3)


def noisy_mems(rate: float) -> dict[str, float]:
    """The IMU changes that make BENCHMARK_IMU a noisy MEMS part, as a user would buy it, at ``rate``:
    0.1 deg/s/sqrt(Hz) gyro noise density and 5 mg accelerometer bias (the 0.5 deg/s gyro bias and
    0.02 g accelerometer noise are BENCHMARK_IMU's)."""
    return {"gyro_noise_rad_s": float(np.deg2rad(0.1) * np.sqrt(rate)), "accel_bias_std_m_s2": 0.005 * G}


def target_run(
    seed: int, rate: float, seconds: float, dropped: float, mounting_deg: float = 0.0, **imu_changes: float
) -> tuple[Run, EstimatorSettings, np.ndarray]:
    """A run of a noisy MEMS hand with no rest calibration: 0.1 deg/s/sqrt(Hz) gyro noise density,
    0.5 deg/s gyro bias, 0.02 g accelerometer noise, 5 mg accelerometer bias (``imu_changes``:
    ``ImuSettings`` values instead), and the chips ``mounting_deg`` (1 sigma per axis) off the
    mountings both the filter and the anchor are told; the filter is told the gyros' noise and
    bias; also the chips' true mountings (13, 3, 3)."""
    imu = noisy_mems(rate) | imu_changes
    run = make_run(
        seed, rate, seconds, drop_probability=dropped, mounting_error_std_rad=float(np.deg2rad(mounting_deg)), **imu
    )
    told = dataclasses.replace(run, mounting=KINEMATICS.imu_mounting)  # what the anchor's angles are taken with
    settings = hinge_settings(gyro_noise_rad_s=imu["gyro_noise_rad_s"], initial_bias_std_rad_s=joint_rate_bias_std(imu))
    return told, settings, run.mounting


def joint_rate_bias_std(imu_changes: dict[str, float]) -> float:
    """The prior on a joint-rate bias from chips of BENCHMARK_IMU with ``imu_changes``, as a user
    would take it from the data sheet: a joint's bias is the difference of two chips' components,
    each with the constant and the drifting part of the bias."""
    imu = dataclasses.replace(BENCHMARK_IMU, **imu_changes)
    return float(np.sqrt(2.0 * (imu.gyro_bias_std_rad_s**2 + imu.gyro_bias_drift_std_rad_s**2)))


def true_tilts_frames(mounting: np.ndarray) -> JointFrames:
    """The frames of chips at ``mounting`` (13, 3, 3) as far as the gyros can show them: their
    true tilts, but the configured rotations about each hinge (``axis_tilt.tilt_and_twist``)."""
    configured, true = JointFrames.from_kinematics(KINEMATICS), JointFrames.from_kinematics(KINEMATICS, mounting)
    sides = {}
    for side in ("parent_from_sensor", "child_from_sensor"):
        actual = getattr(true, side)
        _, twist = tilt_and_twist(actual @ np.swapaxes(getattr(configured, side), 1, 2))
        sides[side] = rot_y(-twist) @ actual
    return dataclasses.replace(true, **sides)


def targets(args: argparse.Namespace, best: dict[str, object]) -> None:
    """The estimator's targets' conditions, row by row: each rate and share of dropped samples over
    six seeds, then mounting errors at 200 Hz; imufusion (rest calibration) on the same data."""
    gain, seconds = best.get("imufusion", 0.5), args.seconds
    columns = "hinge RMS deg | hinge max deg | imufusion RMS deg | imufusion max deg"
    print("### A noisy MEMS hand without rest calibration: rates and dropped samples (seeds 4-9)\n")
    print(f"| rate | dropped | {columns} |\n|---|---|---|---|---|---|")
    for rate, dropped in itertools.product((100.0, 200.0, 1000.0), (0.0, 0.1)):
        print(f"| {rate:.0f} Hz | {dropped:.0%} | {_target_spans(gain, rate, seconds, dropped)} |")
    print("\n### Mounting errors (200 Hz, seeds 4-9, the chips off the configured mountings)\n")
    print(f"| mounting error, 1 sigma per axis | hinge axes | {columns} |\n|---|---|---|---|---|---|")
    three_deg = float(np.deg2rad(3.0))
    rows = [(0.0, "learnt (`mounting_std_rad` 0.052)", {"mounting_std_rad": three_deg})]
    for mounting_deg in (0.3, 1.0, 3.0):
        prior = float(np.deg2rad(mounting_deg))
        rows += [
            (mounting_deg, "configured", {}),
            (mounting_deg, f"learnt (`mounting_std_rad` {prior:.3f})", {"mounting_std_rad": prior}),
            (mounting_deg, "told the true tilts (the floor)", {"true_tilts": True}),
        ]
    for mounting_deg, label, changes in rows:
        spans = _target_spans(gain, 200.0, seconds, 0.0, mounting_deg, **changes)
        print(f"| {mounting_deg} deg | {label} | {spans} |")
    print("\n### Accelerometer biases learnt (accel_bias_std_m_s2 0.05; the wrist turning, seeds 4-9)\n")
    print(f"| rate | dropped | {columns} |\n|---|---|---|---|---|---|")
    for rate in (100.0, 200.0, 1000.0):
        print(f"| {rate:.0f} Hz | 0% | {_target_spans(gain, rate, seconds, 0.0, accel_bias_std_m_s2=0.05)} |")
    print()


def biases(args: argparse.Namespace, best: dict[str, object]) -> None:
    """The noisy MEMS hand at 200 Hz with larger and smaller sensor biases than its own: gyro
    biases (the hinge filter learns them online from a prior told their size; imufusion is told
    them by its rest calibration), then accelerometer biases (which the filter learns only if
    asked)."""
    gain, seconds = best.get("imufusion", 0.5), args.seconds
    columns = "hinge RMS deg | hinge max deg | imufusion RMS deg | imufusion max deg"
    print("### Gyro biases (200 Hz, seeds 4-9, the noisy MEMS hand otherwise)\n")
    print(
        f"| gyro bias, constant part, 1 sigma per axis (0.1 deg/s drifting on top) | {columns} |\n|---|---|---|---|---|"
    )
    for bias_dps in (0.0, 0.5, 1.0, 2.0):
        spans = _target_spans(gain, 200.0, seconds, 0.0, imu={"gyro_bias_std_rad_s": float(np.deg2rad(bias_dps))})
        print(f"| {bias_dps} deg/s | {spans} |")
    print("\n### Accelerometer biases (200 Hz, seeds 4-9, the noisy MEMS hand otherwise)\n")
    print(f"| accelerometer bias, 1 sigma per axis | hinge filter | {columns} |\n|---|---|---|---|---|---|")
    for bias_mg in (0.0, 2.0, 5.0):
        imu = {"accel_bias_std_m_s2": bias_mg * 1e-3 * G}
        learnt = {"accel_bias_std_m_s2": 0.05}
        for label, changes in (("defaults", {}), ("biases learnt (`accel_bias_std_m_s2` 0.05)", learnt)):
            print(f"| {bias_mg:.0f} mg | {label} | {_target_spans(gain, 200.0, seconds, 0.0, imu=imu, **changes)} |")
    print()


def _target_spans(
    gain: float,
    rate: float,
    seconds: float,
    dropped: float,
    mounting_deg: float = 0.0,
    *,
    true_tilts: bool = False,
    imu: dict[str, float] | None = None,
    **changes: float,
) -> str:
    """Each error's range over the target seeds, hinge filter (its settings with ``changes``, on
    frames with the chips' true tilts if ``true_tilts``) then imufusion, as table cells; ``imu``:
    the IMUs' specification changed so (``target_run``)."""
    rows = []
    for seed in TARGET_SEEDS:
        run, settings, mounting = target_run(seed, rate, seconds, dropped, mounting_deg, **(imu or {}))
        settings = dataclasses.replace(settings, **changes)
        frames = true_tilts_frames(mounting) if true_tilts else None
        ours = errors(run, run_hinge(run, settings, frames=frames)[0])
        theirs = evaluate_library(run, "imufusion", gain)[0]
        rows.append((ours["rms"], ours["max"], theirs["rms"], theirs["max"]))
    return " | ".join(f"{min(column):.2f}–{max(column):.2f}" for column in zip(*rows, strict=True))


def pareto(args: argparse.Namespace) -> None:
    print("### Pareto: the hinge filter's own settings (seed 1, 1 kHz)\n")
    print("| settings | us/tick | RMS deg | max deg |\n|---|---|---|---|")
    run = make_run(args.seeds[0], 1000.0, args.seconds)
    variants = {
        "angle measurement on every sample": {"gravity_every": 1},
        "every 2nd sample (default)": {},
        "every 5th sample": {"gravity_every": 5},
        "every 20th sample": {"gravity_every": 20},
        "no online bias (a complementary filter)": {"initial_bias_std_rad_s": 0.0, "bias_drift_rad_s_per_sqrt_s": 0.0},
        "no disagreement-based noise inflation": {"dynamic_noise_gain": 0.0},
        "accel noise assumed 4x too low": {"accel_noise_m_s2": BENCHMARK_IMU.accel_noise_m_s2 / 4},
        "accelerometer biases learnt (accel_bias_std_m_s2 0.05)": {"accel_bias_std_m_s2": 0.05},
        "... in motion too (still_rate_rad_s inf)": {"accel_bias_std_m_s2": 0.05, "still_rate_rad_s": float("inf")},
        "hinge-axis tilts learnt (mounting_std_rad 0.052)": {"mounting_std_rad": float(np.deg2rad(3.0))},
    }
    for label, changes in variants.items():
        settings = hinge_settings(**changes)
        e, cost = errors(run, run_hinge(run, settings)[0]), hinge_cost_us(run, settings)
        print(f"| {label} | {cost:.1f} | {e['rms']:.2f} | {e['max']:.2f} |")
    print()


HOUR_RATE_HZ = 1000.0
HOUR_BATCH = 5  # frames per estimator call, as the driver fuses them between two published samples


def hour(args: argparse.Namespace) -> None:
    """One simulated hour at 1 kHz in the driver's batches, chunk by chunk: error per 10 minutes,
    and the filter's state."""
    print(
        "### Stability: one simulated hour (seed 1, 1 kHz in batches of 5, 0.1 deg/s/sqrt(Hz), 5 mg, "
        "drifting biases, turning wrist)\n"
    )
    print("| minutes | RMS deg | max deg | largest angle std deg | largest bias std deg/s | reacquisitions | NaN |")
    print("|---|---|---|---|---|---|---|")
    rate, noisy = HOUR_RATE_HZ, noisy_mems(HOUR_RATE_HZ)
    start = np.random.default_rng(1001).uniform(REACH[:, 0], REACH[:, 1])
    imu = dataclasses.replace(BENCHMARK_IMU, **noisy)
    scenario = Scenario(ScenarioSettings(seed=1, rate_hz=rate, imu=imu), KINEMATICS, REACH, start)
    settings = hinge_settings(gyro_noise_rad_s=noisy["gyro_noise_rad_s"])
    estimator = HingeFilter(JointFrames.from_kinematics(KINEMATICS), settings, MODEL.rest_angle_rad)
    for window in range(6):
        squared, count, worst, nan = 0.0, 0, 0.0, 0
        for minute in range(10):
            chunk = scenario.chunk(int(60 * rate))
            estimate = np.empty((chunk.time_s.size // HOUR_BATCH, chunk.angle_rad.shape[1]))
            for b, k in enumerate(range(0, chunk.time_s.size, HOUR_BATCH)):
                batch = slice(k, k + HOUR_BATCH)
                estimator.update_batch(
                    chunk.accel_m_s2[batch], chunk.gyro_rad_s[batch], chunk.valid[batch], chunk.dt_s[batch]
                )
                estimate[b] = estimator.angle_rad
            published = chunk.angle_rad[HOUR_BATCH - 1 :: HOUR_BATCH]  # the truth at each batch's last frame
            settle = int(SETTLE_S * rate / HOUR_BATCH) if window == minute == 0 else 0
            error = np.rad2deg(estimate - published)[settle:]
            nan += int(np.count_nonzero(~np.isfinite(error)))
            squared, count, worst = (
                squared + float(np.nansum(error**2)),
                count + error.size,
                max(worst, float(np.nanmax(np.abs(error)))),
            )
        print(
            f"| {10 * window}-{10 * window + 10} | {np.sqrt(squared / count):.2f} | {worst:.2f} | "
            f"{np.rad2deg(estimator.angle_std_rad.max()):.3f} | {np.rad2deg(estimator.bias_std_rad_s.max()):.3f} | "
            f"{int(estimator.reacquisitions.sum())} | {nan} |"
        )
    print()


SECTIONS = ("compare", "noise", "gyro", "targets", "biases", "pareto", "hour")


def main() -> None:
    warnings.simplefilter("ignore")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument(
        "--sweep-seconds", type=float, help="length of the anchors' settings sweep (default: --seconds)"
    )
    parser.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS))
    args = parser.parse_args()
    print(f"Machine: {platform.machine()}, Python {platform.python_version()}, numpy {np.__version__}\n")
    best = sweep_anchors(args) if {"compare", "noise", "gyro", "targets", "biases"} & set(args.sections) else {}
    if "compare" in args.sections:
        compare(args, best)
    if "noise" in args.sections:
        noise_levels(args, best)
    if "gyro" in args.sections:
        gyro_noise(args, best)
    if "targets" in args.sections:
        targets(args, best)
    if "biases" in args.sections:
        biases(args, best)
    if "pareto" in args.sections:
        pareto(args)
    if "hour" in args.sections:
        hour(args)


if __name__ == "__main__":
    main()

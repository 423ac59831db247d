"""PNG figures of an Analysis: a joint's pressure-angle loop in the manner of the paper's Fig. 7-8
(recorded loading and unloading branches, the model's beside them), pressures against setpoints,
and the offline estimate against the recorded angles."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from osor_msgs_py.layout import CHAMBER_NAMES, JOINT_NAMES

from .analysis import Analysis
from .curves import JointCurve
from .recorded import RecordedHand


def _curve(curve: JointCurve, path: Path) -> None:
    figure, axes = plt.subplots(figsize=(6.4, 4.6), constrained_layout=True)
    for branch, label, style in ((curve.loading, "loading", "-"), (curve.unloading, "unloading", "--")):
        if branch.pressure_pa.size == 0:
            continue
        kpa = branch.pressure_pa / 1e3
        angle = np.rad2deg(branch.angle_rad)
        spread = np.rad2deg(branch.angle_std_rad)
        (line,) = axes.plot(kpa, angle, style, marker="o", markersize=3, label=f"recorded, {label}")
        axes.fill_between(kpa, angle - spread, angle + spread, color=line.get_color(), alpha=0.15, linewidth=0)
        axes.plot(kpa, np.rad2deg(branch.model_angle_rad), style, color="0.35", linewidth=1, label=f"model, {label}")
    axes.set(
        title=f"{curve.joint}: hysteresis {np.rad2deg(curve.hysteresis_rad):.1f} deg, "
        f"recorded - model rms {np.rad2deg(curve.model_rms_rad):.1f} deg",
        xlabel="chamber pressure (kPa)",
        ylabel="joint angle (deg)",
    )
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8)
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _pressures(hand: RecordedHand, chambers: list[int], path: Path) -> None:
    rows = len(chambers)
    figure, axes = plt.subplots(
        rows, 1, figsize=(10, 1.6 * rows + 0.8), sharex=True, constrained_layout=True, squeeze=False
    )
    for ax, c in zip(axes[:, 0], chambers, strict=True):
        ax.plot(hand.pressure_pa.time_s, hand.pressure_pa.values[:, c] / 1e3, linewidth=1, label="pressure")
        if len(hand.setpoint_pa):
            ax.step(
                hand.setpoint_pa.time_s,
                hand.setpoint_pa.values[:, c] / 1e3,
                where="post",
                linewidth=1,
                label="setpoint",
            )
        ax.set_ylabel(f"{CHAMBER_NAMES[c]}\nkPa", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("time (s)")
    figure.savefig(path, dpi=100)
    plt.close(figure)


def _reestimation(analysis: Analysis, path: Path) -> None:
    r = analysis.reestimation
    assert r is not None
    rows = len(analysis.joints)
    figure, axes = plt.subplots(
        rows, 1, figsize=(10, 1.6 * rows + 0.8), sharex=True, constrained_layout=True, squeeze=False
    )
    for ax, j in zip(axes[:, 0], analysis.joints, strict=True):
        ax.plot(r.time_s, np.rad2deg(r.recorded_rad[:, j]), linewidth=1, label="recorded")
        ax.plot(r.time_s, np.rad2deg(r.angle_rad[:, j]), linewidth=1, label="offline")
        ax.set_ylabel(f"{JOINT_NAMES[j]}\ndeg", fontsize=8)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel("IMU frame time (s)")
    figure.savefig(path, dpi=100)
    plt.close(figure)


def write_plots(analysis: Analysis, folder: Path) -> list[Path]:
    """The figures the analysis has data for; returns the files written."""
    written, hand = [], analysis.hand
    for curve in analysis.curves:
        if curve.loading.pressure_pa.size or curve.unloading.pressure_pa.size:
            written.append(folder / f"curve_{curve.joint}.png")
            _curve(curve, written[-1])
    if hand is not None and len(hand.pressure_pa):
        written.append(folder / "pressures.png")
        _pressures(hand, analysis.joints, written[-1])
    if analysis.reestimation is not None:
        written.append(folder / "reestimation.png")
        _reestimation(analysis, written[-1])
    return written

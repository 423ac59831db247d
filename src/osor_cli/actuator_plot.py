"""PNG of an actuator calibration: each joint's measured angle against its chamber's pressure,
with the fitted and the nominal model along the same pressures."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from osor_actuator.fit import ActuatorFit
from osor_msgs_py.layout import JOINT_NAMES


def plot_actuator_fit(
    fit: ActuatorFit,
    path: Path,
    *,
    pressure_pa: np.ndarray,
    angle_rad: np.ndarray,
    nominal_rad: np.ndarray,
    fitted_rad: np.ndarray,
) -> None:
    """``pressure_pa``, ``angle_rad``: the compared samples (n, 12); ``nominal_rad``, ``fitted_rad``
    the two models' angles there."""
    figure, axes = plt.subplots(3, 4, figsize=(16, 10.5), constrained_layout=True)
    for j, (name, axis) in enumerate(zip(JOINT_NAMES, axes.flat, strict=True)):
        kpa = pressure_pa[:, j] / 1e3
        axis.plot(kpa, np.rad2deg(angle_rad[:, j]), ".", color="0.55", markersize=3, label="measured")
        axis.plot(kpa, np.rad2deg(fitted_rad[:, j]), "-", color="C0", linewidth=1.2, label="fitted model")
        axis.plot(kpa, np.rad2deg(nominal_rad[:, j]), "--", color="C3", linewidth=0.9, label="nominal model")
        axis.set_title(
            f"{name}: {np.rad2deg(fit.fitted_rms_rad[j]):.2f}° RMS (nominal {np.rad2deg(fit.nominal_rms_rad[j]):.2f}°)",
            fontsize=9,
        )
        axis.set_xlabel(f"{name} chamber pressure (kPa)", fontsize=8)
        axis.set_ylabel("joint angle (deg)", fontsize=8)
        axis.tick_params(labelsize=7)
        axis.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=7, loc="upper left")
    figure.suptitle("Actuator calibration: measured angles and the models along the swept pressures")
    figure.savefig(path, dpi=90)
    plt.close(figure)

"""PNG pressure-angle curves in the manner of the paper's Fig. 7(d)/(e) and Fig. 8(b)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from osor_actuator import HandModel
from osor_actuator.curves import loading_loop, sweep
from osor_actuator.hysteresis import PlayHysteresis
from osor_msgs_py.layout import FINGERS, joint_index

PRESSURES_PA = np.linspace(-50e3, 140e3, 96)


def _finger_angle(angles: np.ndarray, finger: str) -> np.ndarray:
    return np.rad2deg(angles[:, joint_index(f"{finger}_proximal")] + angles[:, joint_index(f"{finger}_distal")])


def plot_curves(model: HandModel, hysteresis: PlayHysteresis, path: Path) -> None:
    figure, (loops, modes, hand) = plt.subplots(1, 3, figsize=(15, 4.6), constrained_layout=True)
    distal, proximal = joint_index("index_distal"), joint_index("index_proximal")
    rest_tip = np.rad2deg(model.rest_angle_rad[proximal] + model.rest_angle_rad[distal])

    # (d) AOB-S (distal segment) and AOB-H (whole finger), loading and unloading to 100 kPa.
    s_loop = loading_loop(model, hysteresis, [distal], 100e3)
    h_loop = loading_loop(model, hysteresis, [proximal, distal], 100e3)
    loops.plot(
        s_loop.pressure_pa[:, distal] / 1e3,
        np.rad2deg(s_loop.angle_rad[:, distal] - model.rest_angle_rad[distal]),
        label="AOB-S",
    )
    loops.plot(
        h_loop.pressure_pa[:, distal] / 1e3,
        _finger_angle(h_loop.angle_rad, "index") - rest_tip,
        label="AOB-H (both chambers)",
    )
    loops.set(title="(d) loading and unloading", xlabel="pressure (kPa)", ylabel="bending angle change (deg)")

    # (e) AOB-H: proximal chamber only, distal chamber only.
    up = np.linspace(0, 100e3, 51)
    for label, chambers in (("proximal bending", [proximal]), ("distal bending", [distal])):
        result = sweep(model, up, chambers)
        modes.plot(up / 1e3, _finger_angle(result.angle_rad, "index") - rest_tip, label=label)
    modes.set(title="(e) AOB-H motion modes", xlabel="pressure (kPa)", ylabel="fingertip angle change (deg)")

    # 8(b) every digit (both chambers) and both palms over -50..140 kPa.
    result = sweep(model, PRESSURES_PA)
    for finger in FINGERS:
        hand.plot(PRESSURES_PA / 1e3, _finger_angle(result.angle_rad, finger), label=finger)
    for palm in ("left_palm", "right_palm"):
        hand.plot(
            PRESSURES_PA / 1e3, np.rad2deg(result.angle_rad[:, joint_index(palm)]), "--", label=palm.replace("_", " ")
        )
    hand.set(title="(8b) hand, both chambers per digit", xlabel="pressure (kPa)", ylabel="bending angle (deg)")
    for axes in (loops, modes, hand):
        axes.grid(alpha=0.3)
        axes.legend(fontsize=8)
    figure.savefig(path, dpi=110)
    plt.close(figure)

"""A PNG of every gesture as the hand's 3D pose from the kinematics (``osor gestures --gallery``)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from osor_gestures.library import GestureLibrary
from osor_kinematics import HandKinematics
from osor_kinematics.skeleton import hand_strips

COLUMNS = 7
#: Palm strips first, then one colour per finger (FINGERS order: pinky ... thumb).
COLOURS = ("0.35", "0.35", "0.35", "tab:purple", "tab:green", "tab:orange", "tab:blue", "tab:red")


def plot_gallery(library: GestureLibrary, kinematics: HandKinematics, rest_rad: np.ndarray, path: Path) -> None:
    """One 3D view per gesture, in library order: the palm from below, fingers toward the viewer's
    right, every view on the same scale (mm)."""
    names = library.names
    poses = {name: hand_strips(kinematics, library[name].resolved_targets(rest_rad)) for name in names}
    points = 1e3 * np.vstack([np.vstack(strips) for strips in poses.values()])
    low, high = points.min(axis=0), points.max(axis=0)
    rows = math.ceil(len(names) / COLUMNS)
    figure = plt.figure(figsize=(2.6 * COLUMNS, 2.6 * rows), constrained_layout=True)
    for position, name in enumerate(names):
        axes = figure.add_subplot(rows, COLUMNS, position + 1, projection="3d")
        for strip, colour in zip(poses[name], COLOURS, strict=True):
            axes.plot(*(1e3 * strip.T), color=colour, linewidth=2.0, marker="o", markersize=2)
        axes.set(xlim=(low[0], high[0]), ylim=(low[1], high[1]), zlim=(low[2], high[2]))
        axes.set_box_aspect(tuple(high - low))
        axes.view_init(elev=-35, azim=-115)
        axes.set_axis_off()
        axes.set_title(name, fontsize=9)
    figure.suptitle(
        "OSOR hand gestures (kinematics at the targets; palm from below): palm grey, pinky purple, ring green, "
        "middle orange, index blue, thumb red"
    )
    figure.savefig(path, dpi=80)
    plt.close(figure)

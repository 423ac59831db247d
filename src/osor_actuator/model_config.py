"""Building the hand's actuator model from ``config/actuators.yaml``.

Geometry is checked against the model's validity domain (geometry.UnitParameters.domain_errors)
and rejected with the key path, the value and the reason, before any chamber is built.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from osor_config import ConfigError, ConfigNode, load_config
from osor_msgs_py.layout import FINGERS, NUM_JOINTS, joint_index

from .calibration import ActuatorCalibration
from .chamber import ChamberBank
from .geometry import Bank, ModelDomainError, UnitParameters
from .hand import DISTAL, PALMS, PROXIMAL, FingerMechanics, HandModel
from .hysteresis import HysteresisError, PlayHysteresis

MM = 1e-3
_UNIT_KEYS = ("a1", "a2", "b1", "b2", "h", "t", "R", "m")
_LENGTH_KEYS = ("a1", "a2", "b1", "b2", "h", "t")


@dataclass(frozen=True)
class ManufacturingSpread:
    """Per-chamber random deviations of a printed hand from the nominal design (simulator only)."""

    modulus_relative_std: float = 0.0
    rest_angle_std_rad: float = 0.0


@dataclass(frozen=True)
class FastPathSettings:
    low_pa: float
    high_pa: float
    points: int
    interpolation: str


def _unit(node: ConfigNode, material: ConfigNode, z_walls: int, corners: int) -> UnitParameters:
    values = {key: node.number(key) for key in _UNIT_KEYS}
    unit = UnitParameters(
        **{key: values[key] * (MM if key in _LENGTH_KEYS else 1.0) for key in _UNIT_KEYS if key != "m"},
        m=int(node.integer("m", low=1, high=50)),
        E=material.number("effective_modulus_mpa", low=1e-3, high=1e5) * 1e6,
        n=material.number("ssf_coefficient", low=1e-3, high=10.0),
        z_walls=z_walls,
        corner_creases=corners,
    )
    problems = unit.domain_errors()
    if problems:
        key, value, reason = problems[0]
        shown = value / MM if key in _LENGTH_KEYS else value
        raise node.error(key, f"{shown:g} is outside the model's validity domain: {reason}")
    return unit


def load_hysteresis(directory: Path | None = None, calibration: ActuatorCalibration | None = None) -> PlayHysteresis:
    """The hysteresis operator of the 12 chambers (with ``calibration``: each chamber's weights
    scaled by its fitted factor)."""
    node = load_config("actuators.yaml", directory).node("hysteresis")
    thresholds = np.array(node.numbers("thresholds_kpa")) * 1e3
    weights = np.array(node.numbers("weights", length=len(thresholds)))
    fade_pa = node.number("fade_kpa", low=1e-6) * 1e3
    node.check_unknown_keys()
    if calibration is not None:
        weights = calibration.hysteresis_factor[:, None] * weights
    try:
        return PlayHysteresis(thresholds, weights, fade_pa, NUM_JOINTS)
    except HysteresisError as error:
        raise node.error("weights", str(error)) from None


def load_fast_path_settings(directory: Path | None = None) -> FastPathSettings:
    node = load_config("actuators.yaml", directory).node("fast_path")
    low, high = node.numbers("pressure_range_kpa", length=2)
    if not low < 0 < high:
        raise node.error("pressure_range_kpa", f"needs low < 0 < high, got {[low, high]}")
    kind = node.string("interpolation")
    if kind not in ("hermite", "linear"):
        raise node.error("interpolation", f"{kind!r} is not 'hermite' or 'linear'")
    points = node.integer("points", low=3, high=100_000)
    node.check_unknown_keys()
    return FastPathSettings(low * 1e3, high * 1e3, points, kind)


def _palm_bank(
    geometry: Bank, palm_nodes: list[ConfigNode], order: int, closing_factor: np.ndarray | None
) -> ChamberBank:
    """The two palms: their own closing factor (the configured one unless given), passive spring
    and travel stops."""
    configured = np.array(
        [n.number("closing_factor", low=0.05, high=20.0) if "closing_factor" in n else 1.0 for n in palm_nodes]
    )
    return ChamberBank(
        geometry,
        closing_factor=configured if closing_factor is None else closing_factor,
        passive_stiffness_nm_per_rad=np.array([n.number("passive_stiffness", low=0.0, high=100.0) for n in palm_nodes]),
        stop_low_rad=np.deg2rad(
            [n.number("stop_low_deg", low=-180.0, high=0.0) if "stop_low_deg" in n else -np.inf for n in palm_nodes]
        ),
        stop_high_rad=np.deg2rad(
            [n.number("stop_high_deg", low=0.0, high=180.0) if "stop_high_deg" in n else np.inf for n in palm_nodes]
        ),
        quadrature_order=order,
    )


def load_hand_model(
    directory: Path | None = None,
    *,
    spread: ManufacturingSpread | None = None,
    rng: np.random.Generator | None = None,
    quadrature_order: int | None = None,
    calibration: ActuatorCalibration | None = None,
) -> HandModel:
    """The nominal hand; with ``spread`` and ``rng``, one seeded printed instance of it; with
    ``calibration``, the print it was fitted to (its rest angles, moduli and closing factors)."""
    spread = spread or ManufacturingSpread()
    config = load_config("actuators.yaml", directory)
    material, units = config.node("material"), config.node("units")
    finger_unit, palm_unit = units.node("finger"), units.node("palm")
    configured_order = config.integer("quadrature_order", low=2, high=256)  # read (and checked) either way
    order = quadrature_order or configured_order
    digits, palms = config.node("digits"), config.node("palms")
    rest = np.zeros(NUM_JOINTS)
    closing = []
    for finger in FINGERS:
        digit = digits.node(finger)
        closing.append(digit.number("closing_factor", low=0.05, high=20.0))
        proximal_deg, distal_deg = digit.numbers("rest_angle_deg", length=2)
        rest[joint_index(f"{finger}_proximal")] = np.deg2rad(proximal_deg)
        rest[joint_index(f"{finger}_distal")] = np.deg2rad(distal_deg)
    palm_nodes = [palms.node(name) for name in ("left_palm", "right_palm")]
    for name, node in zip(("left_palm", "right_palm"), palm_nodes, strict=True):
        rest[joint_index(name)] = np.deg2rad(node.number("rest_angle_deg", low=-90.0, high=180.0))

    def bank(unit: UnitParameters, joints: np.ndarray) -> Bank:
        factors = np.ones(joints.size)
        if rng is not None and spread.modulus_relative_std > 0:
            factors = np.clip(rng.normal(1.0, spread.modulus_relative_std, joints.size), 0.5, 1.5)
        if calibration is not None:
            factors = calibration.stiffness_factor[joints]
        return Bank.of([replace(unit, E=unit.E * f) for f in factors])

    s_unit = _unit(finger_unit, material, z_walls=2, corners=4)
    d_unit = replace(s_unit, z_walls=3, corner_creases=6)
    p_unit = _unit(palm_unit, material, z_walls=2, corners=4)
    closing_proximal = closing_distal = np.array(closing)
    if calibration is not None:
        closing_proximal, closing_distal = calibration.closing_factor[PROXIMAL], calibration.closing_factor[DISTAL]
    try:
        proximal = ChamberBank(bank(d_unit, PROXIMAL), closing_factor=closing_proximal, quadrature_order=order)
        distal = ChamberBank(bank(s_unit, DISTAL), closing_factor=closing_distal, quadrature_order=order)
    except ModelDomainError as error:
        raise units.error("finger", str(error)) from None
    try:
        palm_closing = None if calibration is None else calibration.closing_factor[PALMS]
        palm = _palm_bank(bank(p_unit, PALMS), palm_nodes, order, palm_closing)
    except ModelDomainError as error:
        raise units.error("palm", str(error)) from None
    fingers = config.node("finger")
    links = fingers.numbers("link_lengths_mm", length=2)
    if min(links) <= 0:
        raise fingers.error("link_lengths_mm", f"must be positive, got {links}")
    mechanics = FingerMechanics(
        actuation_fraction=fingers.number("actuation_volume_fraction", low=0.01, high=0.99),
        coupling=fingers.number("proximal_to_distal_coupling", low=0.0, high=0.5),
        proximal_link_m=links[0] * MM,
        distal_link_m=links[1] * MM,
    )
    if rng is not None and spread.rest_angle_std_rad > 0:
        rest = rest + rng.normal(0.0, spread.rest_angle_std_rad, NUM_JOINTS)
    if calibration is not None:
        rest = calibration.rest_angle_rad.copy()
    lever = config.number("palm_contact_lever_mm", low=1.0, high=500.0) * MM
    config.check_unknown_keys(also_known=("fast_path", "hysteresis"))  # their own loaders check those
    return HandModel(proximal, distal, palm, finger=mechanics, rest_angle_rad=rest, palm_contact_lever_m=lever)


__all__ = [
    "ConfigError",
    "FastPathSettings",
    "ManufacturingSpread",
    "load_fast_path_settings",
    "load_hand_model",
    "load_hysteresis",
]

"""The design's base parameter set (aob_model.md section 11), for tests that need it unmodified."""

from __future__ import annotations

import dataclasses

from osor_actuator.chamber import ChamberBank
from osor_actuator.geometry import Bank, UnitParameters

MM = 1e-3
BASE_S = UnitParameters(
    a1=7 * MM, a2=12.3 * MM, b1=25 * MM, b2=20 * MM, h=7 * MM, t=0.8 * MM, R=0.32, m=3, E=12.8e6, n=0.23,
    z_walls=2, corner_creases=4,
)  # fmt: skip
BASE_D = dataclasses.replace(BASE_S, z_walls=3, corner_creases=6)


def bank(unit: UnitParameters = BASE_S, count: int = 1, **extras: object) -> ChamberBank:
    return ChamberBank(Bank.of([unit] * count), **extras)

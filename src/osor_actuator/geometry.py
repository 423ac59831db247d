"""AOB unit geometry: the paper's 7 parameters plus m, the derived lengths and angles, and the
model's validity domain (docs/model.md; ../shared/design/aob_model.md sections 2 and 11).

Everything is SI (m, rad, Pa). Arrays are banks of chambers: every field has shape (C,), one entry
per chamber, so all model functions vectorise over chambers along the last axis.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np


class ModelDomainError(ValueError):
    """A geometry or material value outside the model's validity domain."""


@dataclass(frozen=True)
class UnitParameters:
    """One chamber's unit geometry and material (SI). ``counts`` distinguish AOB-S from AOB-D."""

    a1: float  # end-plane X length (lever arm of the end-plane rotation)
    a2: float  # middle-plane Z width (long-side mountain crease length)
    b1: float  # middle-plane X length
    b2: float  # end-plane Z width (valley crease length, core width)
    h: float  # unit pitch
    t: float  # wall thickness
    R: float  # asymmetric ratio v / (b1 - a1), in [0, 0.5]
    m: int  # units per segment
    E: float  # effective (secant) modulus of the TPU, Pa
    n: float  # SSF bending-zone coefficient
    z_walls: int  # Nz: Z-type fold walls (2 for AOB-S, 3 for AOB-D)
    corner_creases: int  # Nc: long-side corner creases (4 for AOB-S, 6 for AOB-D)

    def domain_errors(self) -> list[tuple[str, float, str]]:
        """(key, value, reason) for every violated validity condition; empty when valid."""
        errors = []
        positive = ("a1", "a2", "b1", "b2", "h", "t", "E", "n")
        errors += [(k, getattr(self, k), "must be > 0") for k in positive if not getattr(self, k) > 0]
        if errors:
            return errors
        if not 0.0 <= self.R <= 0.5:
            errors.append(("R", self.R, "the asymmetric ratio lies in [0, 0.5] (paper Sec. III-A)"))
        if not self.b1 > self.a1:
            errors.append(("b1", self.b1, f"must exceed a1 = {self.a1} so the X walls bulge out"))
        if not self.b2 > self.a2:
            errors.append(("a2", self.a2, f"must be below b2 = {self.b2} so the Z walls fold in"))
        if not self.h > 2 * self.t:
            errors.append(("h", self.h, f"must exceed 2 t = {2 * self.t} (the closing contact gap)"))
        if self.m < 1:
            errors.append(("m", self.m, "needs at least one unit per segment"))
        if errors:
            return errors
        dz = (self.b2 - self.a2) / 2
        s = np.hypot(dz, self.h / 2)
        if not 0 < 2 * s - self.h < 2 * self.a1:
            errors.append(("a1", self.a1, f"needs 0 < 2 s - h < 2 a1 (2 s - h = {2 * s - self.h:.6g} m)"))
        return errors


@dataclass(frozen=True)
class Bank:
    """Geometry of C chambers as arrays of shape (C,), with the derived quantities."""

    a1: np.ndarray
    a2: np.ndarray
    b1: np.ndarray
    b2: np.ndarray
    h: np.ndarray
    t: np.ndarray
    R: np.ndarray
    m: np.ndarray
    E: np.ndarray
    n: np.ndarray
    z_walls: np.ndarray
    corner_creases: np.ndarray

    @classmethod
    def of(cls, units: list[UnitParameters]) -> Bank:
        for unit in units:
            problems = unit.domain_errors()
            if problems:
                key, value, reason = problems[0]
                raise ModelDomainError(f"{key} = {value!r}: {reason}")
        return cls(**{f.name: np.array([getattr(u, f.name) for u in units], dtype=np.float64) for f in fields(cls)})

    @classmethod
    def concatenate(cls, banks: list[Bank]) -> Bank:
        """One bank holding the chambers of ``banks`` in order."""
        return cls(**{f.name: np.concatenate([getattr(b, f.name) for b in banks]) for f in fields(cls)})

    @property
    def size(self) -> int:
        return len(self.a1)

    # Derived quantities (aob_model.md section 2), each (C,).
    @property
    def dx(self) -> np.ndarray:
        return self.b1 - self.a1

    @property
    def short_overhang(self) -> np.ndarray:
        return (0.5 - self.R) * self.dx

    @property
    def long_overhang(self) -> np.ndarray:
        return (0.5 + self.R) * self.dx

    @property
    def dz(self) -> np.ndarray:
        return (self.b2 - self.a2) / 2

    @property
    def slant(self) -> np.ndarray:
        return np.hypot(self.dz, self.h / 2)

    @property
    def facet_length(self) -> np.ndarray:
        """L0: rest profile length of a long-side X facet."""
        return np.hypot(self.long_overhang, self.h / 2)

    @property
    def corner_length(self) -> np.ndarray:
        """c1: length of a long-side corner crease."""
        return np.hypot(self.facet_length, self.dz)

    @property
    def gamma0(self) -> np.ndarray:
        return 2 * np.arctan2(self.h / 2, self.dz)

    @property
    def theta0(self) -> np.ndarray:
        return 2 * np.arctan2(self.h / 2, self.long_overhang)

    @property
    def crease_coefficient(self) -> np.ndarray:
        """k = E t^2 / (48 n), crease energy per length per rad^2 (SSF)."""
        return self.E * self.t**2 / (48 * self.n)

    @property
    def phi_flat(self) -> np.ndarray:
        """Half unit angle at which the long end of the Z wall is flat: the domain's upper end."""
        return np.arcsin((2 * self.slant - self.h) / (2 * self.a1))

    @property
    def phi_contact(self) -> np.ndarray:
        """Half unit angle at which the long-side valleys touch (gap 2 t)."""
        return np.arcsin(np.clip((2 * self.t - self.h) / (2 * self.a1), -1.0, 1.0))

    @property
    def phi_low(self) -> np.ndarray:
        """Lower bracket, deep inside the contact barrier."""
        return np.arcsin(np.clip((0.5 * self.t - self.h) / (2 * self.a1), -1.0, 1.0))

"""Quasi-static model of a bank of AOB chambers (AOB-S or AOB-D), vectorised over chambers.

Implements ../shared/design/aob_model.md sections 3-6 (see docs/model.md for the conventions and
where this deviates): volume V(beta) and dV/dbeta, strain energy U(beta) and dU/dbeta (SSF crease
folding, tension-only facet stretch, closing compliance, contact barrier, passive spring, travel
stops), the closed-form inverse p(beta; M), and a bracketed forward solve that flags saturation.

Shapes: a bank holds C chambers; every function takes ``beta`` of shape (..., C) (radians, segment
bending angle) and broadcasts over the leading axes. Quadrature over the Z-wall strips adds a
trailing axis internally.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from types import SimpleNamespace

import numpy as np

from osor_config.table_cache import cached_arrays

from .geometry import Bank, ModelDomainError
from .solve import bracketed_root

DEFAULT_QUADRATURE_ORDER = 16
STOP_MARGIN_RAD = np.deg2rad(15.0)  # bracket cap above a travel stop (aob_model.md section 6)
MONOTONICITY_GRID_POINTS = 2048  # samples of P(beta) over the bracket, checked at construction
_BISECTIONS = 48  # refining the bracket's ends between two grid points: to ~1e-17 of the range
STIFF_FACTOR = 50.0  # contact barrier and travel stops are 50x the rest stiffness
# Coarse table of beta(p) per chamber that starts every exact solve in a narrow bracket.
WARM_START_LOW_PA, WARM_START_HIGH_PA, WARM_START_POINTS = -100e3, 250e3, 71
WARM_START_WIDTH_RAD = np.deg2rad(0.3)
_FD_STEP = 1e-6  # rad, for second derivatives of analytic slopes


def gauss_legendre_unit(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights mapped to [0, 1]."""
    nodes, weights = np.polynomial.legendre.leggauss(order)
    return (nodes + 1) / 2, weights / 2


def _g(eps: np.ndarray) -> np.ndarray:
    """eps - log(1 + eps), with its series near 0 where the difference cancels."""
    series = eps**2 / 2 - eps**3 / 3 + eps**4 / 4
    return np.where(np.abs(eps) < 1e-4, series, eps - np.log1p(np.where(np.abs(eps) < 1e-4, 0.0, eps)))


def _fold_change(
    rise: np.ndarray, gap: np.ndarray, indent: np.ndarray, *, h: np.ndarray, dz: np.ndarray, s: np.ndarray
) -> np.ndarray:
    """gamma - gamma0 = 2 (asin(H / 2s) - asin(h / 2s)) for a strip of gap H = h + rise, cancellation free.

    asin(a) - asin(b) = asin(a sqrt(1 - b^2) - b sqrt(1 - a^2)) with sqrt(1 - a^2) = indent / s and
    sqrt(1 - b^2) = dz / s; and H dz - h indent = rise (dz + h (H + h) / (4 (indent + dz))).
    """
    numerator = rise * (dz + h * (gap + h) / (4 * (indent + dz)))
    return 2 * np.arcsin(np.clip(numerator / (2 * s**2), -1.0, 1.0))


@dataclass(frozen=True)
class ForwardSolution:
    """Equilibrium angles and whether the pressure lay beyond the bracket (angle pinned to its end)."""

    beta_rad: np.ndarray
    saturated_open: np.ndarray
    saturated_closed: np.ndarray


class ChamberBank:
    """C chambers of one geometry family each, with their segment-level extras."""

    def __init__(
        self,
        geometry: Bank,
        *,
        closing_factor: np.ndarray | float = 1.0,
        passive_stiffness_nm_per_rad: np.ndarray | float = 0.0,
        stop_low_rad: np.ndarray | float = -np.inf,
        stop_high_rad: np.ndarray | float = np.inf,
        quadrature_order: int = DEFAULT_QUADRATURE_ORDER,
    ) -> None:
        self.g = geometry
        size = geometry.size
        self.closing_factor = np.broadcast_to(np.asarray(closing_factor, float), (size,)).copy()
        self.passive_stiffness = np.broadcast_to(np.asarray(passive_stiffness_nm_per_rad, float), (size,)).copy()
        self.stop_low = np.broadcast_to(np.asarray(stop_low_rad, float), (size,)).copy()
        self.stop_high = np.broadcast_to(np.asarray(stop_high_rad, float), (size,)).copy()
        self._x, self._w = gauss_legendre_unit(quadrature_order)
        g = geometry
        # Hot-path constants as plain arrays, computed once (Bank derives them on every access).
        self._c = SimpleNamespace(
            **{name: getattr(g, name) for name in ("a1", "a2", "b2", "h", "m", "z_walls", "dz", "slant")},
            long_overhang=g.long_overhang,
            facet_length=g.facet_length,
            corners=g.corner_creases * g.corner_length,
        )
        self._k = g.crease_coefficient
        self._stretch = g.E * g.t * (g.a2 + g.b2)
        self._vs = g.short_overhang * g.h * (g.a2 / 2 + g.dz / 3)
        self._beta_u_contact = 2 * g.phi_contact
        self._contact_stiffness = STIFF_FACTOR * self._unit_elastic_curvature_at_rest() / 4.0
        # The stops' stiffness is 50 K0, and K0 is measured where the stops are not engaged.
        self._stop_stiffness = np.zeros(size)
        self._stop_stiffness = STIFF_FACTOR * self.rest_stiffness
        self._coarse: tuple[np.ndarray, np.ndarray] | None = None
        self.bracket  # noqa: B018 -- its monotonicity check runs now, not at the first solve

    def _warm_start(self, pressure: np.ndarray, moment: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(guess, half width) of a starting bracket: a coarse beta(p) table, moment added linearly.

        The table is built on first use by full-bracket solves; until then (and to build it) the
        guess is the rest angle with a bracket as wide as the full one.
        """
        if self._coarse is None:
            self._coarse = (np.zeros(self.size), np.zeros(self.size))  # guards the build's own solves
            grid = np.linspace(WARM_START_LOW_PA, WARM_START_HIGH_PA, WARM_START_POINTS)[:, None]
            beta = self.solve(np.broadcast_to(grid, (WARM_START_POINTS, self.size))).beta_rad
            self._coarse = (beta, np.gradient(beta, grid[:, 0], axis=0))
        table, slope = self._coarse
        if not table.any():
            return np.zeros(pressure.shape), np.full(pressure.shape, np.inf)
        step = (WARM_START_HIGH_PA - WARM_START_LOW_PA) / (WARM_START_POINTS - 1)
        u = np.clip((pressure - WARM_START_LOW_PA) / step, 0.0, WARM_START_POINTS - 1.0)
        index = np.minimum(u.astype(np.intp), WARM_START_POINTS - 2)
        columns = np.arange(self.size)
        s = u - index
        guess = table[index, columns] * (1 - s) + table[index + 1, columns] * s
        # A moment M acts like a pressure M / V': shift along the table's slope.
        shift = moment / self.volume_slope(np.zeros(self.size)) * slope[index, columns]
        return guess + shift, WARM_START_WIDTH_RAD + np.abs(shift)

    @property
    def size(self) -> int:
        return self.g.size

    @classmethod
    def concatenate(cls, banks: list[ChamberBank]) -> ChamberBank:
        """One bank of the chambers of ``banks``, so they are solved in one vectorised call."""
        orders = {len(b._x) for b in banks}
        if len(orders) != 1:
            raise ValueError(f"banks differ in quadrature order: {sorted(orders)}")
        return cls(
            Bank.concatenate([b.g for b in banks]),
            closing_factor=np.concatenate([b.closing_factor for b in banks]),
            passive_stiffness_nm_per_rad=np.concatenate([b.passive_stiffness for b in banks]),
            stop_low_rad=np.concatenate([b.stop_low for b in banks]),
            stop_high_rad=np.concatenate([b.stop_high for b in banks]),
            quadrature_order=orders.pop(),
        )

    # ---- unit level (phi = beta_u / 2) ------------------------------------------------------------

    def _kinematics(self, phi: np.ndarray) -> dict[str, np.ndarray]:
        """Section 3 kinematics at half unit angle phi.

        The angle and strain *changes* (d_theta, d_gamma, d_gamma_c, eps) are computed in closed
        forms that vanish exactly at phi = 0 and keep full relative precision near it: the naive
        differences theta - theta0 etc. cancel catastrophically for small phi.
        """
        g = self._c
        sin, cos = np.sin(phi), np.cos(phi)
        rise = g.a1 * sin  # Y - h/2
        run = 2 * g.a1 * np.sin(phi / 2) ** 2  # X - dL = a1 (1 - cos phi)
        x = g.long_overhang + run
        y = g.h / 2 + rise
        dx, dy = g.a1 * sin, g.a1 * cos
        r2 = x * x + y * y
        length = np.sqrt(r2)
        x0, y0, length0 = g.long_overhang, g.h / 2, g.facet_length
        # theta - theta0 = 2 (atan2(y, x) - atan2(y0, x0)), by the angle-difference identity.
        d_theta = 2 * np.arctan2(rise * x0 - run * y0, x * x0 + y * y0)  # y x0 - x y0, without cancelling
        eps = (run * (x + x0) + rise * (y + y0)) / (length0 * (length + length0))
        s, dz, h = g.slant, g.dz, g.h
        xi = g.a1[..., None] * self._x  # (..., C, J)
        strip_rise = 2 * xi * sin[..., None]  # H - h
        strip_gap = h[..., None] + strip_rise
        strip_gap_slope = 2 * xi * cos[..., None]
        strip_indent = np.sqrt(np.maximum(s[..., None] ** 2 - strip_gap**2 / 4, 0.0))
        long_rise = 2 * rise  # HC - h
        long_gap = h + long_rise
        long_gap_slope = 2 * g.a1 * cos
        long_indent = np.sqrt(np.maximum(s**2 - long_gap**2 / 4, 0.0))
        return {
            "sin": sin, "cos": cos, "x": x, "dx": dx, "length_slope": (x * dx + y * dy) / length,
            "d_theta": d_theta, "theta_slope": 2 * (x * dy - y * dx) / r2, "eps": eps,
            "strip_gap": strip_gap, "strip_gap_slope": strip_gap_slope, "strip_indent": strip_indent,
            "d_gamma": _fold_change(
                strip_rise, strip_gap, strip_indent, h=h[..., None], dz=dz[..., None], s=s[..., None]
            ),
            "gamma_slope": strip_gap_slope / strip_indent,
            "long_gap": long_gap, "long_gap_slope": long_gap_slope, "long_indent": long_indent,
            "d_gamma_c": _fold_change(long_rise, long_gap, long_indent, h=h, dz=dz, s=s),
            "gamma_c_slope": long_gap_slope / long_indent,
        }  # fmt: skip

    def _unit_volume(self, k: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """V_u and dV_u/dphi (section 4)."""
        g = self._c
        a1 = g.a1
        gap, gap_slope, indent = k["strip_gap"], k["strip_gap_slope"], k["strip_indent"]
        end_span = a1 * np.sum(self._w * gap * (g.b2[..., None] - indent), axis=-1)
        end_span_slope = a1 * np.sum(self._w * gap_slope * (g.b2[..., None] - indent + gap**2 / (4 * indent)), axis=-1)
        q = g.a2 / 2 + (2 * g.dz - k["long_indent"]) / 3
        long_indent_slope = -k["long_gap"] * k["long_gap_slope"] / (4 * k["long_indent"])
        volume = self._vs + k["cos"] * end_span + k["x"] * k["long_gap"] * q
        slope = (
            -k["sin"] * end_span
            + k["cos"] * end_span_slope
            + k["dx"] * k["long_gap"] * q
            + k["x"] * k["long_gap_slope"] * q
            - k["x"] * k["long_gap"] * long_indent_slope / 3
        )
        return volume, slope

    def _unit_elastic(
        self, phi: np.ndarray, k: dict[str, np.ndarray], *, with_energy: bool = True
    ) -> tuple[np.ndarray | None, np.ndarray]:
        """Elastic energy U1..U6 per unit and its phi-derivative, without closing factor (section 5).

        The energy is skipped (None) when only the slope is needed, as in every equilibrium solve.
        """
        g = self._c
        crease = self._k
        beta_u = 2 * phi
        d_theta, d_gamma, d_gamma_c = k["d_theta"], k["d_gamma"], k["d_gamma_c"]
        theta_slope, gamma_c_slope = k["theta_slope"], k["gamma_c_slope"]
        tension = np.maximum(k["eps"], 0.0)  # the facets store energy in tension only
        strips_slope = np.sum(self._w * d_gamma * k["gamma_slope"], axis=-1)
        slope = (
            crease
            * (
                4 * g.b2 * beta_u
                + 2 * g.a2 * d_theta * theta_slope
                + 2 * g.b2 * (beta_u + d_theta) * (2 + theta_slope)
                + g.corners * (d_theta * theta_slope / 2 + d_gamma_c * gamma_c_slope / 2)
                + g.z_walls * (4 * g.a1 * strips_slope + 2 * g.long_overhang * d_gamma_c * gamma_c_slope)
            )
            + self._stretch * tension / (1 + tension) * k["length_slope"]
        )
        if not with_energy:
            return None, slope
        strips = np.sum(self._w * d_gamma**2, axis=-1)
        energy = crease * (
            g.b2 * beta_u**2
            + g.a2 * d_theta**2
            + g.b2 * (beta_u + d_theta) ** 2
            + g.corners * ((d_theta / 2) ** 2 + (d_gamma_c / 2) ** 2)
            + g.z_walls * (2 * g.a1 * strips + g.long_overhang * d_gamma_c**2)
        ) + self._stretch * g.facet_length * _g(tension)
        return energy, slope

    def _unit_energy(
        self, phi: np.ndarray, k: dict[str, np.ndarray], *, with_energy: bool = True
    ) -> tuple[np.ndarray | None, np.ndarray]:
        """Total unit energy and phi-derivative: elastic (closing factor below 0) + contact barrier."""
        energy, slope = self._unit_elastic(phi, k, with_energy=with_energy)
        scale = np.where(phi < 0, self.closing_factor, 1.0)
        overlap = np.maximum(self._beta_u_contact - 2 * phi, 0.0)
        slope = scale * slope - 2 * self._contact_stiffness * overlap
        if energy is not None:
            energy = scale * energy + 0.5 * self._contact_stiffness * overlap**2
        return energy, slope

    def _unit_elastic_curvature_at_rest(self) -> np.ndarray:
        """d^2 U_el,u / dphi^2 at 0 (opening side), by central differences of the analytic slope;
        a degenerate geometry, whose creases cannot fold at rest, is refused here by name."""
        h = np.full(self.size, _FD_STEP)
        with np.errstate(invalid="ignore", divide="ignore"):
            up = self._unit_elastic(h, self._kinematics(h), with_energy=False)[1]
            down = self._unit_elastic(-h, self._kinematics(-h), with_energy=False)[1]
            curvature = (up - down) / (2 * _FD_STEP)
        broken = ~np.isfinite(curvature)
        if broken.any():
            raise self._not_finite(int(np.flatnonzero(broken)[0]))
        return curvature

    # ---- segment level --------------------------------------------------------------------------------

    def _phi(self, beta: np.ndarray) -> np.ndarray:
        return np.asarray(beta, dtype=np.float64) / (2 * self._c.m)

    def volume(self, beta: np.ndarray) -> np.ndarray:
        """Chamber volume V(beta), m^3."""
        return self._c.m * self._unit_volume(self._kinematics(self._phi(beta)))[0]

    def volume_slope(self, beta: np.ndarray) -> np.ndarray:
        """dV/dbeta, m^3/rad."""
        return 0.5 * self._unit_volume(self._kinematics(self._phi(beta)))[1]

    def _segment_extras(self, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        above, below = self._past_stops(beta)
        energy = 0.5 * self.passive_stiffness * beta**2 + 0.5 * self._stop_stiffness * (above**2 + below**2)
        return energy, self.passive_stiffness * beta + self._stop_stiffness * (above + below)

    def _past_stops(self, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.maximum(beta - self.stop_high, 0.0), np.minimum(beta - self.stop_low, 0.0)

    def stop_slope(self, beta: np.ndarray) -> np.ndarray:
        """The travel stops' part of dU/dbeta, N m: 0 between the stops (its kinks are at them)."""
        above, below = self._past_stops(beta)
        return self._stop_stiffness * (above + below)

    def energy(self, beta: np.ndarray) -> np.ndarray:
        """Strain energy U(beta) of the segment, J."""
        beta = np.asarray(beta, dtype=np.float64)
        phi = self._phi(beta)
        unit = self._unit_energy(phi, self._kinematics(phi))[0]
        return self._c.m * unit + self._segment_extras(beta)[0]

    def energy_slope(self, beta: np.ndarray) -> np.ndarray:
        """dU/dbeta, N m (= N m / rad)."""
        beta = np.asarray(beta, dtype=np.float64)
        phi = self._phi(beta)
        unit = self._unit_energy(phi, self._kinematics(phi), with_energy=False)[1]
        return 0.5 * unit + self._segment_extras(beta)[1]

    def slopes(self, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(dV/dbeta, dU/dbeta) in one pass over the kinematics."""
        beta = np.asarray(beta, dtype=np.float64)
        phi = self._phi(beta)
        k = self._kinematics(phi)
        energy_slope = self._unit_energy(phi, k, with_energy=False)[1]
        return 0.5 * self._unit_volume(k)[1], 0.5 * energy_slope + self._segment_extras(beta)[1]

    @cached_property
    def rest_stiffness(self) -> np.ndarray:
        """K0 = d^2U/dbeta^2 at beta = 0 (opening side, passive spring included), N m/rad."""
        h = np.full(self.size, _FD_STEP)
        return (self.energy_slope(h) - self.energy_slope(-h)) / (2 * _FD_STEP)

    # ---- equilibrium ------------------------------------------------------------------------------------

    def pressure(self, beta: np.ndarray, moment_nm: np.ndarray | float = 0.0) -> np.ndarray:
        """Closed-form inverse: the gauge pressure holding ``beta`` against an external moment, Pa.

        Defined on the bracket of the forward solve; beyond its ends no pressure holds the angle and
        the result is +inf (above, past the flat-wall limit) or -inf (below, inside the contact).
        """
        beta = np.asarray(beta, dtype=np.float64)
        low, high = self.bracket
        volume_slope, energy_slope = self.slopes(np.clip(beta, low, high))
        pressure = (energy_slope - moment_nm) / volume_slope
        return np.where(beta > high, np.inf, np.where(beta < low, -np.inf, pressure))

    def blocked_moment(self, pressure_pa: np.ndarray, beta: np.ndarray) -> np.ndarray:
        """Moment the segment exerts when held at ``beta`` under ``pressure_pa``, N m."""
        volume_slope, energy_slope = self.slopes(beta)
        return pressure_pa * volume_slope - energy_slope

    @cached_property
    def bracket(self) -> tuple[np.ndarray, np.ndarray]:
        """(beta_lo, beta_hi) of the forward solve, rad (section 6), on which P(beta) rises strictly.

        A geometry's P(beta) may peak near the flat-wall limit and fall again (a stiff stop, or a
        unit whose creases stiffen more slowly than its volume grows), or dip deep in the closing
        contact: there a pressure would have two equilibria, and the solve could return the far
        one. So the bracket ends at the first maximum of P above the rest angle and starts at the
        last minimum below it (sampled on a grid, refined by bisection on the sign of P'); beyond
        those pressures the chamber is flagged saturated, as at the geometric limits.

        Finding it is most of the cost of building a bank (about a tenth of a second for a hand, in
        every process that loads one), so it is kept on disk per geometry (osor_config.table_cache)."""
        inputs = (self.g, self.closing_factor, self.passive_stiffness, self.stop_low, self.stop_high, self._x)
        found = cached_arrays("chamber_bracket", inputs, self._find_bracket)
        return found["low"], found["high"]

    def _not_finite(self, chamber: int) -> ModelDomainError:
        return ModelDomainError(
            f"chamber {chamber}: the model is not finite over its angle range (a degenerate geometry, "
            f"e.g. Z walls that barely fold: (b2 - a2) / 2 = {self.g.dz[chamber] * 1e3:.4g} mm)"
        )

    def _find_bracket(self) -> dict[str, np.ndarray]:
        m = self.g.m
        low = 2 * m * self.g.phi_low
        high = np.minimum(2 * m * self.g.phi_flat * (1 - 1e-9), self.stop_high + STOP_MARGIN_RAD)
        fraction = np.linspace(0.0, 1.0, MONOTONICITY_GRID_POINTS)[:, None]
        beta = low + (high - low) * fraction
        pressure = self._unbounded_pressure(beta)
        broken = ~np.isfinite(pressure).all(axis=0)
        if broken.any():
            raise self._not_finite(int(np.flatnonzero(broken)[0]))
        falls = np.diff(pressure, axis=0) <= 0.0  # between grid points k and k + 1
        opening, closing = falls & (beta[:-1] >= 0.0), falls & (beta[1:] <= 0.0)
        columns, last = np.arange(self.size), MONOTONICITY_GRID_POINTS - 1
        if opening.any():
            first = np.argmax(opening, axis=0)  # P rises up to grid point ``first``, not to ``first + 1``
            peak = self._peak(beta[np.maximum(first - 1, 0), columns], beta[first + 1, columns])
            high = np.where(opening.any(axis=0), peak, high)
        if closing.any():
            final = last - 1 - np.argmax(closing[::-1], axis=0)  # P rises from grid point ``final + 1`` on
            trough = self._trough(beta[final, columns], beta[np.minimum(final + 2, last), columns])
            low = np.where(closing.any(axis=0), trough, low)
        return {"low": low, "high": high}

    def _rising(self, beta: np.ndarray) -> np.ndarray:
        return self._unbounded_pressure(beta + _FD_STEP) > self._unbounded_pressure(beta - _FD_STEP)

    def _peak(self, below: np.ndarray, above: np.ndarray) -> np.ndarray:
        """The end of the rise that starts at ``below``, before ``above``: a maximum of P, or a
        pole where V' changes sign (P rising to +inf, then coming back from -inf)."""
        start = self._unbounded_pressure(below)
        for _ in range(_BISECTIONS):
            middle = (below + above) / 2
            on_rise = self._rising(middle) & (self._unbounded_pressure(middle) > start)
            below, above = np.where(on_rise, middle, below), np.where(on_rise, above, middle)
        return below

    def _trough(self, below: np.ndarray, above: np.ndarray) -> np.ndarray:
        """The start of the rise that ends at ``above``, after ``below``: a minimum of P, or a pole."""
        end = self._unbounded_pressure(above)
        for _ in range(_BISECTIONS):
            middle = (below + above) / 2
            on_rise = self._rising(middle) & (self._unbounded_pressure(middle) < end)
            below, above = np.where(on_rise, below, middle), np.where(on_rise, middle, above)
        return above

    def _unbounded_pressure(self, beta: np.ndarray) -> np.ndarray:
        """P(beta) = U'(beta) / V'(beta) without the bracket (for finding the bracket): not finite
        where a degenerate geometry's creases cannot fold, which the search checks for itself."""
        with np.errstate(invalid="ignore", divide="ignore"):
            volume_slope, energy_slope = self.slopes(beta)
            return energy_slope / volume_slope

    def solve(
        self, pressure_pa: np.ndarray, moment_nm: np.ndarray | float = 0.0, xtol_rad: float = 1e-12
    ) -> ForwardSolution:
        """Equilibrium beta for gauge pressures of shape (..., C); saturation is flagged, never hidden."""
        pressure = np.asarray(pressure_pa, dtype=np.float64)
        moment = np.broadcast_to(np.asarray(moment_nm, dtype=np.float64), pressure.shape)
        low, high = (np.broadcast_to(b, pressure.shape) for b in self.bracket)

        def residual(beta: np.ndarray) -> np.ndarray:
            volume_slope, energy_slope = self.slopes(beta)
            return pressure * volume_slope - energy_slope + moment

        # Start from a narrow bracket around a warm-start guess: the coarse table's angle, moved by
        # the moment over the local stiffness. Fall back to the full bracket where it fails.
        guess, width = self._warm_start(pressure, moment)
        near_low, near_high = np.clip(guess - width, low, high), np.clip(guess + width, low, high)
        r_near_low, r_near_high = residual(near_low), residual(near_high)
        inside = (r_near_low >= 0) & (r_near_high <= 0)
        open_ = np.zeros(pressure.shape, dtype=bool)
        closed = np.zeros(pressure.shape, dtype=bool)
        if not inside.all():
            r_low, r_high = residual(low), residual(high)
            open_, closed = ~inside & (r_high > 0), ~inside & (r_low < 0)
            near_low, r_near_low = np.where(inside, near_low, low), np.where(inside, r_near_low, r_low)
            near_high, r_near_high = np.where(inside, near_high, high), np.where(inside, r_near_high, r_high)
        beta = bracketed_root(residual, near_low, near_high, r_near_low, r_near_high, xtol=xtol_rad)
        beta = np.where(open_, high, np.where(closed, low, beta))
        return ForwardSolution(beta, open_, closed)

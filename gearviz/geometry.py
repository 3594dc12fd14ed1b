"""Gear pair and involute tooth geometry (docs/model.md §1–§2, paper Table 1 and Fig. 3).

The user-facing description is :class:`GearPair`, a ``param.Parameterized`` with the paper's Table 1
defaults, bounds, units and docs. Physics code never reads it directly: :func:`derive` turns it into a
:class:`PairGeometry`, a small frozen (hashable) dataclass that the stiffness, dynamics and pipeline
layers take and cache on.

Conventions (docs/model.md §2):

* every radius is derived from Z, m and α0 (**Resolved (geometry)**): pitch ``R = mZ/2``, base
  ``Rb = R cos α0``, root ``Rr = m(Z − 2.5)/2``, tip ``Ra = R + m``;
* ``α2 = π/(2Z) + inv α0`` is the half tooth angle on the base circle; the involute section at the
  integration angle α has half thickness ``h(α) = Rb[sin α + (α2 − α) cos α]`` and lies at
  ``X(α) = Rb[cos α − (α2 − α) sin α]`` from the gear centre;
* the height ``x`` on the tooth (and a pit's ``u``) is measured along the centre line from the root
  section ``X = Rr cos α3``, ``α3 = arcsin(Rb sin α2 / Rr)``;
* contact runs along the line of action from ``s_start`` (pinion root meets gear tip) to ``s_end``
  (pinion tip), abscissa ``s`` measured from the pinion's base-circle tangency point.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .params import COMMON, Integer, Number, Schema, check_param

__all__ = ["GearPair", "ToothGeometry", "PairGeometry", "derive", "involute"]


def involute(alpha: float) -> float:
    """Involute function ``inv α = tan α − α`` (docs/model.md §2)."""
    return math.tan(alpha) - alpha


class GearPair(Schema):
    """A spur-gear pair: pinion (driving, index 1) and gear (driven, index 2). Defaults: paper Table 1."""

    Z1 = Integer(19, bounds=(8, 200), label="Teeth on the pinion Z1", precedence=COMMON, doc="Pinion number of teeth [-]")
    Z2 = Integer(31, bounds=(8, 400), label="Teeth on the gear Z2", precedence=COMMON, doc="Gear number of teeth [-]")
    module_mm = Number(3.2, bounds=(0.5, 20.0), unit="mm", label="Module m [mm]", precedence=COMMON,
                       doc="Module m [mm]")
    pressure_angle_deg = Number(20.0, bounds=(14.5, 30.0), unit="deg", label="Pressure angle α0 [deg]",
                                precedence=COMMON, doc="Pressure angle α0 [deg]")
    face_width_mm = Number(38.1, bounds=(1.0, 500.0), unit="mm", label="Face width L [mm]", precedence=COMMON,
                           doc="Face width L, both gears [mm]")
    youngs_modulus_gpa = Number(206.8, bounds=(1.0, 1000.0), unit="GPa", label="Young's modulus E [GPa]",
                                doc="Young's modulus E [GPa]")
    poisson = Number(0.3, bounds=(0.0, 0.49), label="Poisson's ratio ν", doc="Poisson's ratio ν [-]")

    def geometry(self) -> PairGeometry:
        """Derived geometry of this pair; raises :class:`InputError` for an impossible pair."""
        return derive(
            Z1=self.Z1, Z2=self.Z2, module_mm=self.module_mm, pressure_angle_deg=self.pressure_angle_deg,
            face_width_mm=self.face_width_mm, youngs_modulus_gpa=self.youngs_modulus_gpa,
            poisson=self.poisson,
        )


@dataclass(frozen=True)
class ToothGeometry:
    """Involute tooth of one gear, all lengths in m and angles in rad (docs/model.md §2)."""

    Z: int
    m: float
    alpha0: float
    R: float
    Rb: float
    Rr: float
    Ra: float
    alpha2: float
    alpha3: float

    @property
    def x_root(self) -> float:
        """Distance of the root section from the gear centre, ``Rr cos α3`` [m]; origin of x."""
        return self.Rr * math.cos(self.alpha3)

    def X(self, alpha: np.ndarray | float) -> np.ndarray | float:
        """Section position along the tooth centre line from the gear centre, ``X(α)`` [m]."""
        a2 = self.alpha2
        return self.Rb * (np.cos(alpha) - (a2 - alpha) * np.sin(alpha))

    def h(self, alpha: np.ndarray | float) -> np.ndarray | float:
        """Half thickness of the involute section at α, ``h(α)`` [m]."""
        a2 = self.alpha2
        return self.Rb * (np.sin(alpha) + (a2 - alpha) * np.cos(alpha))

    def x_of_alpha(self, alpha: np.ndarray | float) -> np.ndarray | float:
        """Height above the root section of the section at α, ``x = X(α) − Rr cos α3`` [m]."""
        return self.X(alpha) - self.x_root

    def alpha_of_x(self, x: np.ndarray | float) -> np.ndarray:
        """Inverse of :meth:`x_of_alpha` on the involute part (α ≤ α2), by safeguarded Newton steps.

        ``X(α)`` decreases strictly for α < α2 (dX/dα = −Rb(α2 − α) cos α), so the inverse is unique.
        Heights below the base section map to α2.
        """
        x = np.asarray(x, dtype=float)
        target = x + self.x_root
        base = self.Rb * math.cos(self.alpha2)
        a2 = self.alpha2
        # start from the tip-side bound and iterate Newton (monotone, convex enough on this range)
        lo = np.full_like(target, -1.5)
        hi = np.full_like(target, a2)
        a = np.where(target <= base, a2, 0.5 * (lo + hi))
        for _ in range(60):
            f = self.Rb * (np.cos(a) - (a2 - a) * np.sin(a)) - target
            lo = np.where(f > 0, a, lo)  # X too large -> alpha must increase
            hi = np.where(f <= 0, a, hi)
            d = -self.Rb * (a2 - a) * np.cos(a)
            with np.errstate(divide="ignore", invalid="ignore"):
                step = np.where(d != 0, a - f / d, 0.5 * (lo + hi))
            bad = (step <= lo) | (step >= hi) | ~np.isfinite(step)
            a_new = np.where(bad, 0.5 * (lo + hi), step)
            if np.all(np.abs(a_new - a) < 1e-15):
                a = a_new
                break
            a = a_new
        return np.where(target <= base, a2, a)

    def alpha1_at_roll(self, roll: np.ndarray | float) -> np.ndarray | float:
        """Contact angle α1 for a contact whose involute roll angle is ``roll = tan φ`` (docs/model.md §2)."""
        return np.asarray(roll) - self.alpha2

    @property
    def base_height(self) -> float:
        """Height x of the base-circle section (lower end of the involute flank) [m]."""
        return float(self.x_of_alpha(self.alpha2))

    @property
    def tip_height(self) -> float:
        """Height x of the tip (α1 at the tip circle) [m]."""
        a1 = math.tan(math.acos(self.Rb / self.Ra)) - self.alpha2
        return float(self.x_of_alpha(-a1))

    @property
    def pitch_height(self) -> float:
        """Height x of the pitch line (contact with pressure angle α0) [m]."""
        a1 = math.tan(self.alpha0) - self.alpha2
        return float(self.x_of_alpha(-a1))

    def half_thickness_at(self, x: np.ndarray | float) -> np.ndarray:
        """Half thickness of the involute section at height x [m]."""
        return np.asarray(self.h(self.alpha_of_x(x)))


@dataclass(frozen=True)
class PairGeometry:
    """Derived, hashable geometry of a gear pair (docs/model.md §1–§2). Lengths m, angles rad, E in Pa."""

    pinion: ToothGeometry
    gear: ToothGeometry
    L: float
    E: float
    nu: float
    N: float
    s_start: float
    s_end: float

    @property
    def base_pitch(self) -> float:
        """Base pitch along the line of action, ``2π Rb1 / Z1`` [m]."""
        return 2 * math.pi * self.pinion.Rb / self.pinion.Z

    @property
    def contact_ratio(self) -> float:
        """ε = (s_end − s_start) / base pitch (docs/model.md §2)."""
        return (self.s_end - self.s_start) / self.base_pitch

    @property
    def mesh_angle(self) -> float:
        """One mesh period in pinion angle, ``2π / Z1`` [rad]."""
        return 2 * math.pi / self.pinion.Z

    @property
    def contact_angle(self) -> float:
        """Pinion rotation during which one tooth stays in contact, ``ε · 2π/Z1`` [rad]."""
        return (self.s_end - self.s_start) / self.pinion.Rb

    @property
    def double_pair_angle(self) -> float:
        """Length of the double-pair part of a mesh period, ``(ε − 1)·2π/Z1`` [rad]."""
        return self.contact_angle - self.mesh_angle

    def pinion_alpha1(self, s: np.ndarray | float) -> np.ndarray:
        """Pinion tooth α1 at line-of-action abscissa s: ``s/Rb1 − α2,1`` (docs/model.md §2)."""
        return np.asarray(s) / self.pinion.Rb - self.pinion.alpha2

    def gear_alpha1(self, s: np.ndarray | float) -> np.ndarray:
        """Gear tooth α1 at abscissa s: ``(N − s)/Rb2 − α2,2`` (docs/model.md §2)."""
        return (self.N - np.asarray(s)) / self.gear.Rb - self.gear.alpha2

    def pinion_contact_height(self, s: np.ndarray | float) -> np.ndarray:
        """Height x on the pinion tooth of the contact at abscissa s [m]."""
        return np.asarray(self.pinion.x_of_alpha(-self.pinion_alpha1(s)))


def _tooth(Z: int, m: float, alpha0: float, name: str) -> ToothGeometry:
    R = m * Z / 2
    Rb = R * math.cos(alpha0)
    Rr = m * (Z - 2.5) / 2
    Ra = R + m
    if Rr >= Rb:
        zmax = 2.5 / (1 - math.cos(alpha0))
        raise InputError(
            name,
            f"{Z} teeth put the root circle ({Rr * 1e3:.2f} mm) above the base circle ({Rb * 1e3:.2f} mm), "
            f"which the potential-energy model does not cover; at this pressure angle use at most "
            f"{math.ceil(zmax) - 1} teeth (or a larger pressure angle lowers that limit)",
        )
    alpha2 = math.pi / (2 * Z) + involute(alpha0)
    alpha3 = math.asin(Rb * math.sin(alpha2) / Rr)
    return ToothGeometry(Z=Z, m=m, alpha0=alpha0, R=R, Rb=Rb, Rr=Rr, Ra=Ra, alpha2=alpha2, alpha3=alpha3)


def derive(*, Z1: int = 19, Z2: int = 31, module_mm: float = 3.2, pressure_angle_deg: float = 20.0,
           face_width_mm: float = 38.1, youngs_modulus_gpa: float = 206.8, poisson: float = 0.3) -> PairGeometry:
    """Derive the pair geometry of docs/model.md §1–§2, or raise :class:`InputError` naming the field at fault.

    Checks: every value against :class:`GearPair`'s bounds (type and range), root circle below base circle (the model's
    cantilever starts at the base circle), no interference (contact starts above the pinion's and
    the gear's base circles), and contact ratio ε in (1, 2) as Eq. 9 assumes (one or two pairs).
    """
    Z1 = check_param(GearPair, "Z1", Z1)
    Z2 = check_param(GearPair, "Z2", Z2)
    module_mm = check_param(GearPair, "module_mm", module_mm)
    pressure_angle_deg = check_param(GearPair, "pressure_angle_deg", pressure_angle_deg)
    face_width_mm = check_param(GearPair, "face_width_mm", face_width_mm)
    youngs_modulus_gpa = check_param(GearPair, "youngs_modulus_gpa", youngs_modulus_gpa)
    poisson = check_param(GearPair, "poisson", poisson)
    m = module_mm * 1e-3
    a0 = math.radians(pressure_angle_deg)
    g1 = _tooth(int(Z1), m, a0, "Z1")
    g2 = _tooth(int(Z2), m, a0, "Z2")
    N = (g1.Rb + g2.Rb) * math.tan(a0)
    s_start = N - g2.Rb * math.tan(math.acos(g2.Rb / g2.Ra))
    s_end = g1.Rb * math.tan(math.acos(g1.Rb / g1.Ra))
    if s_start <= 0:
        raise InputError("Z1", f"interference: the gear tip cuts below the pinion's base circle with "
                               f"Z1={Z1}, Z2={Z2}; use more pinion teeth or a larger pressure angle")
    if N - s_end <= 0:
        raise InputError("Z2", f"interference: the pinion tip cuts below the gear's base circle with "
                               f"Z1={Z1}, Z2={Z2}; use more gear teeth or a larger pressure angle")
    geo = PairGeometry(pinion=g1, gear=g2, L=face_width_mm * 1e-3, E=youngs_modulus_gpa * 1e9, nu=poisson,
                       N=N, s_start=s_start, s_end=s_end)
    eps = geo.contact_ratio
    if not 1.0 < eps < 2.0:
        raise InputError("contact_ratio", f"contact ratio ε = {eps:.3f} must lie in (1, 2) for the one/two-pair "
                                          f"mesh model (Eq. 9); change Z1, Z2 or the pressure angle")
    return geo

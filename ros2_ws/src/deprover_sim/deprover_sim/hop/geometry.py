"""Rover geometry and mass properties (paper section 4.2, Table 2; prototype Table 3).

Two rigid rectangles in the world X-Z plane. Body B (main body, height h_B) below, Body A
(deployment part, height h_A) on top when closed; both of width r. The hinge P1 is on the top
+X edge of B (the bottom +X edge of A). Body-frame offsets of P1 from each centre of mass:
    s_B = (+r/2, +h_B/2),   s_A = (+r/2, -h_A/2).
The hinge (deployment) angle theta_AB = phi_B - phi_A: 0 closed, pi fully open (A lies beside B
on the +X side, upside down, its former top face level with B's top face).

SI units throughout.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from deprover_control.rover import RoverDescription, hinge_offsets
from deprover_control.units import STANDARD_GRAVITY_MPS2  # noqa: F401  (one definition, re-exported)
from deprover_sim.errors import ParameterError



def check_positive(name: str, value: float, unit: str) -> float:
    """`value` if finite and > 0, else ParameterError naming `name` and the range."""
    if not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0.0:
        raise ParameterError(f'{name} = {value!r} {unit} is outside the allowed range (0, inf)')
    return float(value)


def check_range(name: str, value: float, lo: float, hi: float, unit: str = '',
                lo_open: bool = True, hi_open: bool = True) -> float:
    """`value` if finite and inside the interval, else ParameterError naming it."""
    ok = isinstance(value, (int, float)) and math.isfinite(value)
    if ok:
        ok = (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)
    if not ok:
        lb, rb = ('(' if lo_open else '['), (')' if hi_open else ']')
        raise ParameterError(f'{name} = {value!r}{" " + unit if unit else ""} is outside the allowed '
                             f'range {lb}{lo:g}, {hi:g}{rb}')
    return float(value)


@dataclass(frozen=True)
class RoverGeometry:
    """Dimensions and mass properties of the two bodies [m, kg, kg m^2]."""

    width_m: float          # r: width of both bodies along X (square footprint r x r)
    height_a_m: float       # h_A: height of the deployment part
    height_b_m: float       # h_B: height of the main body
    mass_a_kg: float
    mass_b_kg: float
    inertia_a_kgm2: float   # J_A about A's centre of mass, axis Y
    inertia_b_kgm2: float   # J_B about B's centre of mass, axis Y

    def __post_init__(self) -> None:
        for name, unit in (('width_m', 'm'), ('height_a_m', 'm'), ('height_b_m', 'm'),
                           ('mass_a_kg', 'kg'), ('mass_b_kg', 'kg'),
                           ('inertia_a_kgm2', 'kg m^2'), ('inertia_b_kgm2', 'kg m^2')):
            check_positive(name, getattr(self, name), unit)

    @property
    def total_mass_kg(self) -> float:
        return self.mass_a_kg + self.mass_b_kg

    @property
    def hinge_in_a(self) -> tuple[float, float]:
        """s_A: hinge P1 in A's body frame, from A's centre of mass [m]."""
        return hinge_offsets(self.width_m, self.height_a_m, self.height_b_m)[0]

    @property
    def hinge_in_b(self) -> tuple[float, float]:
        """s_B: hinge P1 in B's body frame, from B's centre of mass [m]."""
        return hinge_offsets(self.width_m, self.height_a_m, self.height_b_m)[1]

    def corners_a(self) -> tuple[tuple[float, float], ...]:
        """A's corners in its body frame: bottom-left, bottom-right, top-right, top-left [m]."""
        return _corners(self.width_m, self.height_a_m)

    def corners_b(self) -> tuple[tuple[float, float], ...]:
        """B's corners in its body frame: bottom-left, bottom-right, top-right, top-left [m]."""
        return _corners(self.width_m, self.height_b_m)


def _corners(w: float, h: float) -> tuple[tuple[float, float], ...]:
    return ((-w / 2, -h / 2), (w / 2, -h / 2), (w / 2, h / 2), (-w / 2, h / 2))


_TABLE2 = RoverDescription()       # Table 2 (one definition)


def uniform_rover(mass_kg: float = _TABLE2.mass_kg, width_m: float = _TABLE2.width_m,
                  height_m: float = _TABLE2.height_m, ratio_h: float = _TABLE2.ratio_h) -> RoverGeometry:
    """Uniform-density rover of Table 2: total mass, width r, total height h, ratio_h = h_A / h."""
    check_positive('mass', mass_kg, 'kg')
    check_positive('width', width_m, 'm')
    check_positive('height', height_m, 'm')
    check_range('ratio_h', ratio_h, 0.0, 1.0)
    h_a, h_b = ratio_h * height_m, (1.0 - ratio_h) * height_m
    m_a, m_b = ratio_h * mass_kg, (1.0 - ratio_h) * mass_kg
    return RoverGeometry(width_m=width_m, height_a_m=h_a, height_b_m=h_b, mass_a_kg=m_a, mass_b_kg=m_b,
                         inertia_a_kgm2=m_a * (width_m ** 2 + h_a ** 2) / 12.0,
                         inertia_b_kgm2=m_b * (width_m ** 2 + h_b ** 2) / 12.0)


def rover_with_aspect(aspect: float, mass_kg: float = _TABLE2.mass_kg, width_m: float = _TABLE2.width_m,
                      height_m: float = _TABLE2.height_m, ratio_h: float = _TABLE2.ratio_h) -> RoverGeometry:
    """Uniform rover of aspect ratio h/r at the mass and density (volume r^2 h) of (width, height)."""
    check_positive('aspect', aspect, '(h/r)')
    check_positive('width', width_m, 'm')
    check_positive('height', height_m, 'm')
    volume = width_m ** 2 * height_m            # footprint is r x r seen from above
    r = (volume / aspect) ** (1.0 / 3.0)
    return uniform_rover(mass_kg=mass_kg, width_m=r, height_m=aspect * r, ratio_h=ratio_h)


def prototype_rover() -> RoverGeometry:
    """The drop-tower prototype of Table 3 (given masses and inertias, not uniform density)."""
    return RoverGeometry(width_m=0.120, height_a_m=0.003, height_b_m=0.070, mass_a_kg=0.140,
                         mass_b_kg=0.660, inertia_a_kgm2=2.1e-4, inertia_b_kgm2=9.6e-4)

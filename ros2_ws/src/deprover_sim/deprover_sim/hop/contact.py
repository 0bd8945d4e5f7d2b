"""Penalty ground contact with stick/slip friction (paper eq. 3-5) at the corners of the bodies.

Ground: the plane z = 0. For a corner at height z with velocity (v_x, v_z):
  normal   F_z = max(0, k_g * d - c_g * v_z),  d = -z > 0 the penetration (eq. 3; never pulling)
  stick    F_x = -(k_g * s + c_g * v_x)        (eq. 4), s = x - x_anchor, x_anchor where it touched
  slip     F_x = -dir * mu' * F_z              (eq. 5), dir = sign of the sliding velocity

The tangential spring deflection s is a continuous state (ds/dt = v_x while in contact and
sticking, 0 otherwise), so the anchor is exactly the touchdown point. The stick/slip mode is a
discrete state with this switching rule, applied by the integrator at located events:
  * free -> stick        when the corner touches (d > 0); s starts at 0 (anchor = touchdown point)
  * stick -> slip        when |k s + c v_x| exceeds mu * F_z; dir = sign(k s + c v_x)
                         (the corner moves the way the spring is being stretched)
  * slip -> stick        when the sliding velocity reverses (v_x * dir <= 0); the anchor is
                         re-placed so that the spring force equals the slip force at that instant
                         (no jump in F_x)
  * any -> free          when the corner leaves the ground; s resets to 0
Hysteresis mu' < mu keeps the rule free of chattering.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from deprover_sim.hop.geometry import check_positive, check_range


class ContactMode(IntEnum):
    """Discrete contact state of one corner."""

    FREE = 0        # off the ground
    STICK = 1       # on the ground, anchored: tangential spring (eq. 4)
    SLIP = 2        # on the ground, sliding: kinetic friction (eq. 5)


@dataclass(frozen=True)
class GroundContact:
    """Ground parameters of Table 2."""

    stiffness_n_per_m: float = 1.0e4     # k_g
    damping_ns_per_m: float = 100.0      # c_g
    mu_static: float = 0.5               # mu
    mu_dynamic: float = 0.4              # mu'

    def __post_init__(self) -> None:
        check_positive('stiffness_n_per_m', self.stiffness_n_per_m, 'N/m')
        check_range('damping_ns_per_m', self.damping_ns_per_m, 0.0, math.inf, 'N s/m', lo_open=False)
        check_range('mu_static', self.mu_static, 0.0, 10.0, lo_open=False)
        check_range('mu_dynamic', self.mu_dynamic, 0.0, self.mu_static, lo_open=False, hi_open=False)


def corner_force(contact: GroundContact, z: float, vx: float, vz: float, s: float,
                 mode: ContactMode, slip_dir: float) -> tuple[float, float, float]:
    """(F_x, F_z, ds/dt) on one corner [N, N, m/s] for the current discrete mode."""
    if z >= 0.0:
        return 0.0, 0.0, 0.0
    k, c = contact.stiffness_n_per_m, contact.damping_ns_per_m
    fz = k * (-z) - c * vz
    if fz < 0.0:
        fz = 0.0
    if mode == ContactMode.SLIP:
        return -slip_dir * contact.mu_dynamic * fz, fz, 0.0
    return -(k * s + c * vx), fz, vx

"""Touchdown prediction from the rover's geometry (pure; the estimator's time to landing).

After lift-off the centre of mass flies a parabola, z_c(t) = z_0 + v_z t - g t^2 / 2, with t the
time since lift-off and z_0 the height of the centre of mass above the lowest corner at
lift-off (that corner was on the ground). The closed rover, spinning at omega, touches down when
its lowest corner reaches the ground: z_c(t) = reach(phi_B(t)), reach(phi) the depth of the
closed rover's lowest corner below its centre of mass at pitch phi, phi_B(t) = phi_now +
omega (t - t_now). reach lies between the closed rover's inscribed and circumscribed radii
(about its centre of mass), so the touchdown lies between the times the parabola comes down to
those two heights; the root is found in that bracket.

While the lid is open the spin changes as soon as it closes, so the prediction is the earliest
touchdown any attitude allows: the parabola down to the larger of the closed rover's
circumscribed radius and the open shape's (the lid reaching out farther). Closing before it is
closing in time.
"""
from __future__ import annotations

import functools
import math

from deprover_control.rover import RoverDescription, rotate

BRACKET_SAMPLES = 64         # sub-intervals scanned for the first crossing, then bisection
BISECTIONS = 40


def _body_corners(w: float, h: float) -> list[tuple[float, float]]:
    return [(-0.5 * w, -0.5 * h), (0.5 * w, -0.5 * h), (0.5 * w, 0.5 * h), (-0.5 * w, 0.5 * h)]


def corners_about_com(rover: RoverDescription, phi_b: float, theta: float) -> list[tuple[float, float]]:
    """World-frame offsets of the eight corners (A0..A3, B0..B3) from the system centre of mass,
    B at pitch phi_b and the hinge at theta (phi_A = phi_B - theta) [m]."""
    phi_a = phi_b - theta
    sa, sb = rover.hinge_in_a, rover.hinge_in_b
    hinge_b = rotate(phi_b, sb)
    hinge_a = rotate(phi_a, sa)
    p_a = (hinge_b[0] - hinge_a[0], hinge_b[1] - hinge_a[1])        # A's centre relative to B's
    frac = rover.mass_a_kg / rover.mass_kg
    com = (frac * p_a[0], frac * p_a[1])
    out = []
    for centre, phi, h in ((p_a, phi_a, rover.height_a_m), ((0.0, 0.0), phi_b, rover.height_b_m)):
        for c in _body_corners(rover.width_m, h):
            r = rotate(phi, c)
            out.append((centre[0] + r[0] - com[0], centre[1] + r[1] - com[1]))
    return out


@functools.lru_cache(maxsize=64)
def _corners_in_b(rover: RoverDescription, theta: float) -> tuple[tuple[float, float], ...]:
    """The corner offsets from the centre of mass with B level: at pitch phi_b the whole set
    turns rigidly by phi_b (A's pitch is phi_b - theta) [m]."""
    return tuple(corners_about_com(rover, 0.0, theta))


def reach_m(rover: RoverDescription, phi_b: float, theta: float = 0.0) -> float:
    """Depth of the lowest corner below the centre of mass [m]."""
    c, s = math.cos(phi_b), math.sin(phi_b)
    return -min([s * x + c * z for x, z in _corners_in_b(rover, theta)])


@functools.lru_cache(maxsize=16)
def closed_radii_m(rover: RoverDescription) -> tuple[float, float]:
    """(smallest, largest) depth of the closed rover's lowest corner over all pitches [m]: the
    distance from the centre of mass to the nearest face and to the farthest corner."""
    corners = corners_about_com(rover, 0.0, 0.0)
    farthest = max(math.hypot(x, z) for x, z in corners)
    xs, zs = [x for x, _ in corners], [z for _, z in corners]
    nearest = min(max(xs), -min(xs), max(zs), -min(zs))
    return nearest, farthest


def _parabola_down_to(height: float, z0: float, vz: float, g: float) -> float:
    """Time since lift-off at which z_0 + v_z t - g t^2/2 comes down to `height` [s] (NaN: never
    that high, or it starts below and rises no more)."""
    disc = vz * vz + 2.0 * g * (z0 - height)
    return (vz + math.sqrt(disc)) / g if disc >= 0.0 else math.nan


def predict_touchdown_s(rover: RoverDescription, z0: float, vz: float, since_s: float, phi_now: float,
                        omega: float, closed: bool, theta: float = 0.0) -> float:
    """Time since lift-off of the touchdown [s]: the closed rover spinning at omega from phi_now
    now (`closed`), or the earliest one any attitude allows with the lid at theta or closed (not
    `closed`). z0, vz may be any point of the flight taken as time 0 (a descent too). NaN when
    the inputs give no flight (the parabola's top does not clear the inscribed radius, or g <= 0)."""
    g = rover.gravity_mps2
    if not (math.isfinite(z0) and math.isfinite(vz)) or g <= 0.0:
        return math.nan
    near, far = closed_radii_m(rover)
    if z0 + (0.5 * vz * vz / g if vz > 0.0 else 0.0) <= near:
        return math.nan
    if not closed and math.isfinite(theta):
        far = max(far, max(math.hypot(x, z) for x, z in corners_about_com(rover, 0.0, theta)))
    t_early = _parabola_down_to(far, z0, vz, g)
    t_late = _parabola_down_to(near, z0, vz, g)
    if not math.isfinite(t_late):
        return math.nan
    if not math.isfinite(t_early):
        t_early = since_s
    if not closed or not (math.isfinite(phi_now) and math.isfinite(omega)):
        return t_early

    # gap(t) = z_c(t) - reach(phi(t)), written out for the closed rover's eight corners (the same
    # products and minimum as `reach_m`; up to ~100 evaluations a prediction, one a tick in flight)
    (x0, q0), (x1, q1), (x2, q2), (x3, q3), (x4, q4), (x5, q5), (x6, q6), (x7, q7) = _corners_in_b(rover, 0.0)
    cos, sin = math.cos, math.sin

    def gap(t: float) -> float:
        z_c = z0 + vz * t - 0.5 * g * t * t
        phi = phi_now + omega * (t - since_s)
        c, s = cos(phi), sin(phi)
        return z_c - -min(s * x0 + c * q0, s * x1 + c * q1, s * x2 + c * q2, s * x3 + c * q3,
                           s * x4 + c * q4, s * x5 + c * q5, s * x6 + c * q6, s * x7 + c * q7)

    lo = max(t_early, since_s)
    if gap(lo) <= 0.0:
        return lo
    step = (t_late - lo) / BRACKET_SAMPLES
    for k in range(1, BRACKET_SAMPLES + 1):
        hi = lo + step
        if gap(hi) <= 0.0:
            for _ in range(BISECTIONS):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if gap(mid) <= 0.0 else (mid, hi)
            return hi
        lo = hi
    return t_late

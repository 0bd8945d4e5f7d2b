"""Which face the closed rover rests on, from the accelerometer and the contact switches only.

At rest the accelerometer at B's centre of mass measures the ground's reaction, the specific
force f = (0, +g) in the world; in B's frame f_B = (g sin phi_B, g cos phi_B), so
phi_B = atan2(f_x, f_z). A closed rover lying on a face has phi_B near 0 (B's bottom down),
pi (A's top down), -pi/2 (the +X face, along the hinge edge, down) or +pi/2 (the -X face down),
and the contact switches of that face's corners are closed.

Each class c gets a likelihood from each sensor: the accelerometer, Gaussian in the angle
error with the std of the mean of n samples plus the ground's tilt allowance; the switches,
CONTACT_MATCH if every closed switch belongs to c's face, CONTACT_MISMATCH if not. A fifth
hypothesis, "something else" (the sensors disagree, or it rests on an edge), has the constant
likelihood OTHER. The confidence is the posterior of the best class (uniform prior); below
MIN_CONFIDENCE the answer is UNKNOWN.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from deprover_control.enums import RestingAttitude
from deprover_control.rover import RoverDescription, wrap_pi

CONTACT_MATCH = 0.95        # P(the closed switches all lie on the face | resting on that face)
CONTACT_MISMATCH = 0.01     # P(some closed switch lies off the face | resting on that face)
OTHER = 0.01                # likelihood of "something else" (disagreeing sensors, an edge)
MIN_CONFIDENCE = 0.5
GRAVITY_TOLERANCE = 0.3     # |f| within this fraction of g, or it is not resting

NOMINAL_PITCH_RAD = {RestingAttitude.UPRIGHT: 0.0, RestingAttitude.UPSIDE_DOWN: math.pi,
                     RestingAttitude.HINGE_SIDE: -0.5 * math.pi, RestingAttitude.FAR_SIDE: 0.5 * math.pi}
"""phi_B of the closed rover resting on each face [rad]."""


def closed_corners_in_b(rover: RoverDescription) -> list[tuple[float, float]]:
    """The eight contact-switch corners (ContactSwitches.msg order A0..A3, B0..B3: bottom-left,
    bottom-right, top-right, top-left of each body) of the closed rover in B's frame [m]."""
    w, ha, hb = rover.width_m, rover.height_a_m, rover.height_b_m
    za = 0.5 * (hb + ha)                 # A's centre above B's, lid closed
    box = [(-0.5 * w, -0.5), (0.5 * w, -0.5), (0.5 * w, 0.5), (-0.5 * w, 0.5)]
    return [(x, za + f * ha) for x, f in box] + [(x, f * hb) for x, f in box]


def face_corners(rover: RoverDescription) -> dict[RestingAttitude, frozenset[int]]:
    """Switch indices of the corners on the ground for each resting class (the lowest corners
    of the closed rover turned to that class's pitch)."""
    corners = closed_corners_in_b(rover)
    out = {}
    for cls, phi in NOMINAL_PITCH_RAD.items():
        s, c = math.sin(phi), math.cos(phi)
        z = [s * x + c * zb for x, zb in corners]
        low = min(z)
        out[cls] = frozenset(i for i, zi in enumerate(z) if zi - low < 1e-9 * rover.height_m)
    return out


@dataclass(frozen=True)
class RestingEstimate:
    attitude: RestingAttitude
    confidence: float            # posterior of `attitude` (UNKNOWN: of the best class) [-]
    pitch_rad: float             # phi_B from the mean specific force [rad]


UNKNOWN_REST = RestingEstimate(RestingAttitude.UNKNOWN, 0.0, math.nan)

MANOEUVRE_BY_FACE = {RestingAttitude.UNKNOWN: 'unknown', RestingAttitude.UPRIGHT: 'deploy_A',
                     RestingAttitude.UPSIDE_DOWN: 'deploy_B', RestingAttitude.HINGE_SIDE: 'side_swing',
                     RestingAttitude.FAR_SIDE: 'side_swing'}
"""What an opening hinge torque does from each face: the lid swings (deploy A), the main body
swings (deploy B, A on the ground), or the rover is tipped or thrown off its side."""


def nearest_face(pitch_rad: float) -> RestingAttitude:
    """The face whose resting pitch is nearest to phi_B (for truth-side checks) [rad]."""
    def err(c: RestingAttitude) -> float:
        return abs(wrap_pi(pitch_rad - NOMINAL_PITCH_RAD[c]))
    return min(NOMINAL_PITCH_RAD, key=err)


def classify(mean_accel_b: tuple[float, float], samples: int, accel_std_mps2: float, tilt_std_rad: float,
             gravity_mps2: float, contacts: list[bool], faces: dict[RestingAttitude, frozenset[int]]
             ) -> RestingEstimate:
    """The resting class from the mean specific force of `samples` still samples [m/s^2] and the
    latched contact switches."""
    fx, fz = mean_accel_b
    closed = frozenset(i for i, c in enumerate(contacts) if c)
    magnitude = math.hypot(fx, fz)
    if samples < 1 or not closed or not math.isfinite(magnitude) or \
            abs(magnitude - gravity_mps2) > GRAVITY_TOLERANCE * gravity_mps2:
        return UNKNOWN_REST
    pitch = math.atan2(fx, fz)
    sigma = math.hypot(accel_std_mps2 / (gravity_mps2 * math.sqrt(samples)), tilt_std_rad)
    like = {}
    for cls, phi in NOMINAL_PITCH_RAD.items():
        accel = math.exp(-0.5 * (wrap_pi(pitch - phi) / sigma) ** 2)
        contact = CONTACT_MATCH if closed <= faces[cls] else CONTACT_MISMATCH
        like[cls] = accel * contact
    total = sum(like.values()) + OTHER
    best = max(like, key=like.get)
    confidence = like[best] / total
    if confidence < MIN_CONFIDENCE:
        return RestingEstimate(RestingAttitude.UNKNOWN, confidence, pitch)
    return RestingEstimate(best, confidence, pitch)

"""Resting attitude from the accelerometer and the contact switches (deprover_control.resting)."""
from __future__ import annotations

import math
import random

import pytest

from deprover_control.enums import RestingAttitude as R
from deprover_control.resting import NOMINAL_PITCH_RAD, classify, face_corners
from deprover_control.rover import RoverDescription

ROVER = RoverDescription()
G = ROVER.gravity_mps2
FACES = face_corners(ROVER)
STD = 2e-5          # the plant's accelerometer noise [m/s^2]
TILT = math.radians(5.0)


def _switches(indices) -> list[bool]:
    return [i in indices for i in range(8)]


def _accel(phi: float) -> tuple[float, float]:
    return (G * math.sin(phi), G * math.cos(phi))


def test_each_face_has_the_corners_of_the_closed_rover_on_that_face():
    # ContactSwitches order A0..A3, B0..B3 (bottom-left, bottom-right, top-right, top-left)
    assert FACES[R.UPRIGHT] == {4, 5}                 # B's bottom
    assert FACES[R.UPSIDE_DOWN] == {2, 3}             # A's top
    assert FACES[R.HINGE_SIDE] == {1, 2, 5, 6}        # the +X face: the hinge edge A1 = B2 on it
    assert FACES[R.FAR_SIDE] == {0, 3, 4, 7}


@pytest.mark.parametrize('cls', list(NOMINAL_PITCH_RAD))
def test_every_pose_is_classified_with_high_confidence_from_clean_data(cls):
    est = classify(_accel(NOMINAL_PITCH_RAD[cls]), 10, STD, TILT, G, _switches(FACES[cls]), FACES)
    assert est.attitude == cls and est.confidence > 0.98
    assert est.pitch_rad == pytest.approx(math.atan2(math.sin(NOMINAL_PITCH_RAD[cls]),
                                                     math.cos(NOMINAL_PITCH_RAD[cls])), abs=1e-9)


@pytest.mark.parametrize('cls', list(NOMINAL_PITCH_RAD))
def test_one_noisy_sample_on_a_tilted_ground_with_only_the_outer_corners_closed(cls):
    rng = random.Random(int(cls))
    for _ in range(200):
        phi = NOMINAL_PITCH_RAD[cls] + math.radians(rng.uniform(-8.0, 8.0))
        ax, az = _accel(phi)
        sample = (ax + rng.gauss(0, STD), az + rng.gauss(0, STD))
        some = sorted(FACES[cls])[:: max(1, len(FACES[cls]) - 1)]      # the two outer corners
        est = classify(sample, 1, STD, TILT, G, _switches(some), FACES)
        assert est.attitude == cls, (phi, est)


def test_disagreeing_sensors_give_unknown_or_low_confidence():
    # the accelerometer says upright, the switches say upside down
    est = classify(_accel(0.0), 10, STD, TILT, G, _switches(FACES[R.UPSIDE_DOWN]), FACES)
    assert est.attitude == R.UNKNOWN or est.confidence <= 0.5
    # half-way between two faces (resting on an edge): no class
    est = classify(_accel(math.radians(45.0)), 10, STD, TILT, G, _switches({5}), FACES)
    assert est.attitude == R.UNKNOWN


def test_no_contact_or_no_gravity_reaction_is_not_resting():
    assert classify(_accel(0.0), 10, STD, TILT, G, _switches(()), FACES).attitude == R.UNKNOWN
    assert classify((0.0, 0.1 * G), 10, STD, TILT, G, _switches(FACES[R.UPRIGHT]), FACES).attitude == R.UNKNOWN
    assert classify((math.nan, G), 10, STD, TILT, G, _switches(FACES[R.UPRIGHT]), FACES).attitude == R.UNKNOWN
    assert classify(_accel(0.0), 0, STD, TILT, G, _switches(FACES[R.UPRIGHT]), FACES).attitude == R.UNKNOWN

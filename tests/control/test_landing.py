"""Touchdown prediction from the geometry of the closed rover (deprover_control.landing)."""
from __future__ import annotations

import math

import pytest

from deprover_control.landing import closed_radii_m, corners_about_com, predict_touchdown_s, reach_m
from deprover_control.rover import RoverDescription

ROVER = RoverDescription()
G = ROVER.gravity_mps2
HALF = 0.5 * ROVER.width_m            # the closed Table 2 rover is a 0.12 m square, centre of mass at its centre


def test_the_closed_rover_is_a_square_about_its_centre_of_mass():
    corners = corners_about_com(ROVER, 0.0, 0.0)
    assert sorted(round(abs(x), 12) for x, _ in corners) == [HALF] * 8
    assert min(z for _, z in corners) == pytest.approx(-HALF, abs=1e-12)
    assert max(z for _, z in corners) == pytest.approx(HALF, abs=1e-12)
    near, far = closed_radii_m(ROVER)
    assert near == pytest.approx(HALF, abs=1e-12) and far == pytest.approx(HALF * math.sqrt(2), abs=1e-12)
    assert reach_m(ROVER, math.radians(45.0)) == pytest.approx(far, abs=1e-12)       # on a corner
    assert reach_m(ROVER, math.pi / 2) == pytest.approx(near, abs=1e-12)             # on a side


def test_the_open_lid_moves_the_centre_of_mass_and_the_lowest_corner():
    # lid at 180 deg: A lies beside B on the hinge side, its top face down at B's top level
    corners = corners_about_com(ROVER, 0.0, math.pi)
    frac = ROVER.mass_a_kg / ROVER.mass_kg
    # A's centre: hinge (r/2, h_B/2) plus (r/2, +h_A/2) turned by pi about it -> (r, h_B/2 + h_A/2)?
    # A turned by pi: its hinge offset s_A = (r/2, -h_A/2) becomes (-r/2, +h_A/2), so its centre is
    # at hinge - (-r/2, h_A/2) = (r, h_B/2 - h_A/2) from B's centre
    com_x = frac * ROVER.width_m
    com_z = frac * (0.5 * ROVER.height_b_m - 0.5 * ROVER.height_a_m)
    assert min(z for _, z in corners) == pytest.approx(-0.5 * ROVER.height_b_m - com_z, abs=1e-12)
    assert min(x for x, _ in corners) == pytest.approx(-HALF - com_x, abs=1e-12)


def test_no_spin_and_upright_lands_back_at_the_liftoff_height():
    vz = 0.02
    t = predict_touchdown_s(ROVER, HALF, vz, 1.0, 0.0, 0.0, closed=True)
    assert t == pytest.approx(2 * vz / G, rel=1e-9)


def test_landing_on_a_corner_comes_earlier_by_the_geometry():
    # spun so it arrives at 45 deg: the corner reaches down sqrt(2) r/2 instead of r/2
    vz = 0.02
    _, far = closed_radii_m(ROVER)
    t_corner = (vz + math.sqrt(vz * vz + 2 * G * (HALF - far))) / G       # parabola down to the corner depth
    omega = math.radians(45.0) / t_corner
    t = predict_touchdown_s(ROVER, HALF, vz, 0.0, 0.0, omega, closed=True)
    assert t == pytest.approx(t_corner, abs=1e-6)
    assert 2 * vz / G - t == pytest.approx(1.283, abs=0.001), '1.28 s before the return to the lift-off height'


@pytest.mark.parametrize('omega', [0.0, 0.05, 0.3, -0.7, 2.0])
def test_the_open_lid_prediction_is_never_later_than_any_closed_landing(omega):
    vz = 0.03
    open_t = predict_touchdown_s(ROVER, HALF, vz, 0.0, 0.0, omega, closed=False)
    closed_t = predict_touchdown_s(ROVER, HALF, vz, 0.0, 0.0, omega, closed=True)
    assert open_t <= closed_t + 1e-9
    _, far = closed_radii_m(ROVER)
    assert open_t == pytest.approx((vz + math.sqrt(vz * vz + 2 * G * (HALF - far))) / G, rel=1e-12)


def test_the_prediction_is_consistent_as_the_flight_goes_on():
    # evaluated later in the same flight, with the attitude advanced by the same spin: the same time
    vz, omega = 0.025, 0.4
    t0 = predict_touchdown_s(ROVER, HALF, vz, 0.0, 0.3, omega, closed=True)
    for since in (5.0, 20.0, 0.9 * t0):
        t = predict_touchdown_s(ROVER, HALF, vz, since, 0.3 + omega * since, omega, closed=True)
        assert t == pytest.approx(t0, abs=1e-6)


@pytest.mark.parametrize('vz, z0', [(0.0, HALF), (-0.01, HALF), (math.nan, HALF), (0.02, math.nan)])
def test_no_upward_flight_no_prediction(vz, z0):
    assert math.isnan(predict_touchdown_s(ROVER, z0, vz, 0.0, 0.0, 0.0, closed=True))


def test_an_open_lid_reaching_out_farther_makes_the_earliest_touchdown_earlier():
    vz = 0.02
    closed_early = predict_touchdown_s(ROVER, HALF, vz, 0.0, 0.0, 0.0, closed=False, theta=0.0)
    open_early = predict_touchdown_s(ROVER, HALF, vz, 0.0, 0.0, 0.0, closed=False, theta=math.pi)
    reach_open = max(math.hypot(x, z) for x, z in corners_about_com(ROVER, 0.0, math.pi))
    assert reach_open > closed_radii_m(ROVER)[1]
    assert open_early == pytest.approx((vz + math.sqrt(vz * vz + 2 * G * (HALF - reach_open))) / G, rel=1e-12)
    assert open_early < closed_early


def test_a_flight_too_low_to_clear_the_open_lid_may_touch_down_at_once():
    # 2 mm/s: the centre of mass rises 2 mm, less than the open lid reaches beyond the closed radius
    assert predict_touchdown_s(ROVER, HALF, 0.002, 0.3, 0.0, 0.0, closed=False, theta=math.pi) == 0.3

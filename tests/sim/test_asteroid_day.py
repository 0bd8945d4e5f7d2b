"""The asteroid day (beyond the paper): the sun and the surface follow local time."""
from __future__ import annotations

import math

import numpy as np
import pytest

from deprover_control.rover import RoverDescription
from deprover_sim.thermal.day import SurfaceDay
from deprover_sim.thermal.model import ThermalParams, absorbed_heat_w, heat_terms_w
from deprover_control.units import kelvin

RYUGU_S = 7.63 * 3600.0


def _day(lat_deg=0.0, start_h=6.0):
    return RoverDescription(rotation_period_s=RYUGU_S, site_latitude_rad=math.radians(lat_deg), local_time_start_h=start_h)


@pytest.mark.parametrize('lat_deg', [0.0, 30.0, -45.0])
def test_the_sun_rises_culminates_at_90_minus_latitude_and_sets_on_time(lat_deg):
    r = _day(lat_deg)
    hour = RYUGU_S / 24.0
    el = lambda local_h: math.degrees(r.sun_at((local_h - 6.0) * hour)[0])
    assert el(6.0) == pytest.approx(0.0, abs=1e-9) and el(18.0) == pytest.approx(0.0, abs=1e-9)
    assert el(12.0) == pytest.approx(90.0 - abs(lat_deg), abs=1e-9)
    assert el(24.0) == pytest.approx(-(90.0 - abs(lat_deg)), abs=1e-9)
    assert el(9.0) > 0.0 > el(21.0)
    assert r.sun_at(0.0) == pytest.approx(r.sun_at(RYUGU_S), abs=1e-9), 'one rotation is one day'


def test_without_a_rotation_the_sun_is_the_papers():
    r = RoverDescription()
    assert not r.rotating and r.sun_at(12345.0) == (r.sun_elevation_rad, r.sun_azimuth_rad)
    assert r.sun_angle_world_at(0.0) == r.sun_angle_world_rad


def test_the_surface_follows_the_sun_down_to_its_night_floor():
    day = SurfaceDay(_day(), kelvin(140.0), kelvin(-70.0))
    assert day.surface_temp_k(math.pi / 2) == pytest.approx(kelvin(140.0))
    assert day.surface_temp_k(0.0) == day.surface_temp_k(-1.0) == pytest.approx(kelvin(-70.0))
    # the 1/4 power of the insolation: at 30 deg elevation (sin = 1/2) 0.84 of the way up
    assert day.surface_temp_k(math.radians(30.0)) == pytest.approx(kelvin(-70.0) + 210.0 * 0.5 ** 0.25)
    noon = day.hottest(ThermalParams())
    assert math.degrees(noon.sun_elevation_rad) == pytest.approx(90.0) and noon.ground_temp_k == pytest.approx(kelvin(140.0))


def test_at_night_the_radiator_gets_no_sun_and_no_albedo_only_the_surface_infrared():
    night = ThermalParams(sun_elevation_rad=math.radians(-30.0), ground_temp_k=kelvin(-70.0))
    terms = heat_terms_w(night, np.linspace(0.0, 2 * math.pi, 73))
    assert np.all(terms['sun_w'] == 0.0) and np.all(terms['albedo_w'] == 0.0)
    facing_down = float(absorbed_heat_w(night, math.pi))
    assert facing_down == pytest.approx(float(terms['surface_ir_w'][36]), rel=1e-12)


def test_the_plant_follows_the_day_and_its_sun_sensor_is_blind_at_night():
    from deprover_control.motor_control import MotorModel
    from deprover_sim.plant_core import PlantCore, PlantParams
    rover = _day()
    core = PlantCore(PlantParams().plant_config(rover, MotorModel()))
    hour_ns = int(RYUGU_S / 24.0 * 1e9)
    tick_ns = hour_ns // 200                          # 5.7 s ticks, as at rest (the rest path carries them)

    def advance(hours: int) -> None:
        for _ in range(hours * 200):
            core.step(0.0, False, tick_ns)
    advance(4)                                        # local 10 h
    angle, irradiance, visible = core.sun_sensor()
    assert visible and irradiance > 1000.0
    env = core.environment(core.t_s)
    assert math.degrees(env.sun_elevation_rad) == pytest.approx(60.0, abs=1e-6)
    assert core.path_counts['rest'] > 700, 'at rest the day costs no dynamics'
    advance(12)                                       # local 22 h
    assert core.sun_sensor()[1:] == (0.0, False)
    assert core.environment(core.t_s).ground_temp_k == pytest.approx(kelvin(-70.0))

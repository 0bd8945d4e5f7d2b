"""Parameters declared once (params.py) and the rover description they share (rover.py)."""
from __future__ import annotations

import dataclasses
import math

import pytest

from deprover_control.controller import ControllerConfig
from deprover_control.estimator import EstimatorConfig
from deprover_control.motor_control import DriverConfig, MotorModel
from deprover_control.params import (DEG, DEGC, DELTA_DEGC, GEES, ConfigError, edge_value, from_values,
                                     parameter_names, specs)
from deprover_control.rover import RoverDescription
from deprover_control.units import STANDARD_GRAVITY_MPS2, kelvin

CONFIGS = [ControllerConfig, EstimatorConfig, DriverConfig, MotorModel, RoverDescription]
IDS = [c.__name__ for c in CONFIGS]


def ros_names(cls) -> dict[str, str]:
    return dict((field, s.name) for field, s in specs(cls))


# ---------------------------------------------------------------------- ROS names
NAMES = [
    (ControllerConfig, 'theta_th1_rad', 'theta_th1_deg'),
    (ControllerConfig, 'theta_th2_rad', 'theta_th2_deg'),
    (ControllerConfig, 'hysteresis_rad', 'hysteresis_deg'),
    (ControllerConfig, 'closed_tolerance_rad', 'closed_tolerance_deg'),
    (ControllerConfig, 'temp_max_k', 'temp_max_c'),
    (ControllerConfig, 'safe_temp_min_k', 'safe_temp_min_c'),
    (ControllerConfig, 'sensor_temp_max_k', 'sensor_temp_max_c'),
    (ControllerConfig, 'cold_guard_margin_k', 'cold_guard_margin_c'),
    (ControllerConfig, 'attitude_stale_s', 'attitude_stale_s'),          # no edge unit: the field name
    (ControllerConfig, 'passive', 'passive'),
    (EstimatorConfig, 'sun_noise_std_rad', 'sun_noise_std_deg'),
    (EstimatorConfig, 'initial_attitude_std_rad', 'initial_attitude_std_rad'),   # rad at the edge too
    (RoverDescription, 'gravity_mps2', 'gravity_g'),
    (RoverDescription, 'sun_elevation_rad', 'sun_elevation_deg'),
    (RoverDescription, 'sun_azimuth_rad', 'sun_azimuth_deg'),
    (DriverConfig, 'stall_error_rad', 'stall_error_rad'),
    (MotorModel, 'drive', 'drive'),
]


@pytest.mark.parametrize('cls, field, name', NAMES, ids=[f'{c.__name__}.{f}' for c, f, _ in NAMES])
def test_the_ros_name_carries_the_edge_unit(cls, field, name):
    assert ros_names(cls)[field] == name


def test_fields_without_a_spec_are_not_parameters():
    assert 'open_rad' not in ros_names(ControllerConfig) and 'rover' not in ros_names(ControllerConfig)
    assert 'motor' not in ros_names(DriverConfig) and 'supply_voltage_v' not in ros_names(MotorModel)


@pytest.mark.parametrize('a, b', [(ControllerConfig, RoverDescription), (EstimatorConfig, RoverDescription),
                                  (DriverConfig, MotorModel)], ids=['controller+rover', 'estimator+rover',
                                                                    'driver+motor'])
def test_a_node_declares_no_name_twice(a, b):
    # a node declares its own config and the shared description under one namespace
    assert parameter_names(a) & parameter_names(b) == set()


# ---------------------------------------------------------------------- from_values
def test_the_spec_defaults_by_ros_name_give_the_default_config():
    for cls in CONFIGS:
        assert from_values(cls, {s.name: s.default for _, s in specs(cls)}) == cls(), cls.__name__


FROM_VALUES = [
    # id, class, ROS values, field, SI value
    ('deg', ControllerConfig, {'theta_th1_deg': 70.5}, 'theta_th1_rad', math.radians(70.5)),
    ('an int for a float', ControllerConfig, {'theta_th1_deg': 70}, 'theta_th1_rad', math.radians(70.0)),
    ('degC', ControllerConfig, {'temp_max_c': 50.0}, 'temp_max_k', kelvin(50.0)),
    ('a temperature difference', ControllerConfig, {'cold_guard_margin_c': 4.0}, 'cold_guard_margin_k', 4.0),
    ('G', RoverDescription, {'gravity_g': 2e-4}, 'gravity_mps2', 2e-4 * STANDARD_GRAVITY_MPS2),
    ('an int for a float, no edge', DriverConfig, {'stall_time_s': 3}, 'stall_time_s', 3.0),
    ('bool', ControllerConfig, {'passive': True}, 'passive', True),
    ('int', EstimatorConfig, {'debounce_ticks': 5}, 'debounce_ticks', 5),
    ('choice', MotorModel, {'drive': 'voltage'}, 'drive', 'voltage'),
]


@pytest.mark.parametrize('cls, values, field, si', [c[1:] for c in FROM_VALUES], ids=[c[0] for c in FROM_VALUES])
def test_from_values_converts_edge_units_to_si(cls, values, field, si):
    got = getattr(from_values(cls, values), field)
    assert got == si                               # the same conversion function: exact
    assert type(got) is type(si)                   # an int given for a float is stored as a float


def test_from_values_keeps_fixed_fields():
    rover = RoverDescription(deploy='B')
    assert from_values(ControllerConfig, {}, rover=rover).rover is rover


REJECTED = [
    # id, class, ROS values, the whole message
    ('bool for a number', ControllerConfig, {'theta_th1_deg': True}, 'parameter theta_th1_deg = True must be a number'),
    ('str for a number', DriverConfig, {'stall_time_s': '2'}, "parameter stall_time_s = '2' must be a number"),
    ('bool for an int', EstimatorConfig, {'debounce_ticks': False},
     'parameter debounce_ticks = False must be an integer'),
    ('float for an int', EstimatorConfig, {'debounce_ticks': 2.0}, 'parameter debounce_ticks = 2.0 must be an integer'),
    ('int for a bool', ControllerConfig, {'passive': 1}, 'parameter passive = 1 must be true or false'),
    ('nan', ControllerConfig, {'settle_s': math.nan}, 'parameter settle_s = nan must be finite'),
    ('inf', ControllerConfig, {'max_push_s': math.inf}, 'parameter max_push_s = inf must be finite'),
    ('open bound', ControllerConfig, {'theta_th1_deg': 180.0},
     'parameter theta_th1_deg = 180.0 is outside the allowed range (0, 180) deg'),
    ('closed bound', ControllerConfig, {'hysteresis_deg': -0.5},
     'parameter hysteresis_deg = -0.5 is outside the allowed range [0, 89] deg'),
    ('half-open', MotorModel, {'gear_efficiency': 1.5}, 'parameter gear_efficiency = 1.5 is outside the allowed range '
                                                         '(0, 1]'),
    ('unbounded above', DriverConfig, {'stall_time_s': 0.0},
     'parameter stall_time_s = 0.0 is outside the allowed range (0, inf) s'),
    ('choice', MotorModel, {'drive': 'pwm'}, "parameter drive = 'pwm' is not one of 'current', 'voltage'"),
]


@pytest.mark.parametrize('cls, values, message', [c[1:] for c in REJECTED], ids=[c[0] for c in REJECTED])
def test_from_values_names_the_parameter_and_the_range(cls, values, message):
    with pytest.raises(ConfigError) as e:
        from_values(cls, values)
    assert str(e.value) == message
    assert isinstance(e.value, ValueError)


UP = math.inf
BOUNDS = [
    # class, ROS name, value, allowed
    (ControllerConfig, 'theta_th1_deg', 0.0, False),
    (ControllerConfig, 'theta_th1_deg', 1e-9, True),
    (ControllerConfig, 'theta_th1_deg', math.nextafter(180.0, 0.0), True),
    (ControllerConfig, 'theta_th2_deg', 180.0, False),
    (ControllerConfig, 'theta_th2_deg', math.nextafter(180.0, UP), True),
    (ControllerConfig, 'theta_th2_deg', 360.0, False),
    (ControllerConfig, 'hysteresis_deg', 0.0, True),
    (ControllerConfig, 'hysteresis_deg', 89.0, True),
    (ControllerConfig, 'hysteresis_deg', math.nextafter(89.0, UP), False),
    (ControllerConfig, 'closed_tolerance_deg', 0.0, False),
    (ControllerConfig, 'closed_tolerance_deg', 90.0, True),
    (ControllerConfig, 'cold_release_margin_c', 100.0, True),
    (ControllerConfig, 'attitude_stale_s', 0.0, False),
    (ControllerConfig, 'attitude_stale_s', 1e-9, True),
    (EstimatorConfig, 'debounce_ticks', 0, False),
    (EstimatorConfig, 'debounce_ticks', 1, True),
    (EstimatorConfig, 'debounce_ticks', 100, True),
    (EstimatorConfig, 'debounce_ticks', 101, False),
    (EstimatorConfig, 'gyro_bias_walk', 0.0, True),
    (EstimatorConfig, 'gyro_bias_walk', -1e-12, False),
    (MotorModel, 'gear_efficiency', 1.0, True),
    (MotorModel, 'gear_efficiency', 0.0, False),
    (RoverDescription, 'ratio_h', 0.0, False),
    (RoverDescription, 'ratio_h', 1.0, False),
    (RoverDescription, 'ratio_h', 0.5, True),
    (RoverDescription, 'sun_elevation_deg', -90.0, True),
    (RoverDescription, 'sun_elevation_deg', 90.0, True),
    (RoverDescription, 'sun_elevation_deg', math.nextafter(90.0, UP), False),
    (RoverDescription, 'sun_azimuth_deg', -1e6, True),
    (RoverDescription, 'sun_rate_hz', 1000.0, True),
    (RoverDescription, 'sun_rate_hz', 0.0, False),
    (RoverDescription, 'deploy', 'B', True),
    (RoverDescription, 'deploy', 'b', False),
]


@pytest.mark.parametrize('cls, name, value, allowed', BOUNDS,
                         ids=[f'{c.__name__}.{n}={v!r}' for c, n, v, _ in BOUNDS])
def test_range_bounds_are_open_or_closed_exactly(cls, name, value, allowed):
    # the thresholds' widened band must fit in one turn (a cross-field rule tested below): at a
    # threshold's own bound the hysteresis is 0, at the hysteresis bound the band is narrow
    companions = {'theta_th1_deg': {'hysteresis_deg': 0.0}, 'theta_th2_deg': {'hysteresis_deg': 0.0},
                  'hysteresis_deg': {'theta_th1_deg': 100.0, 'theta_th2_deg': 260.0}}.get(name, {}) \
        if cls is ControllerConfig else {}
    if allowed:
        from_values(cls, {**companions, name: value})
    else:
        with pytest.raises(ConfigError, match=f'^parameter {name} = '):
            from_values(cls, {**companions, name: value})


CROSS = [
    # id, class, SI fields, message part
    ('temp_min not above safe_temp_min', ControllerConfig, dict(temp_min_k=kelvin(-35.0)), 'safe_temp_min < temp_min'),
    ('temp_max not below safe_temp_max', ControllerConfig, dict(safe_temp_max_k=kelvin(60.0)),
     'temp_max < safe_temp_max'),
    ('sensor range inverted', ControllerConfig, dict(sensor_temp_min_k=kelvin(300.0)), 'sensor_temp_min_c'),
    ('cold guard above release', ControllerConfig, dict(cold_guard_margin_k=16.0), 'cold_guard_margin_c'),
    ('closed band wraps the circle', ControllerConfig,
     dict(theta_th1_rad=math.radians(10.0), theta_th2_rad=math.radians(350.0), hysteresis_rad=math.radians(15.0)),
     'must not wrap the circle'),
    ('supply voltage 0', MotorModel, dict(supply_voltage_v=0.0), 'supply_voltage_v'),
    ('supply voltage nan', MotorModel, dict(supply_voltage_v=math.nan), 'supply_voltage_v'),
]


@pytest.mark.parametrize('cls, fields, part', [c[1:] for c in CROSS], ids=[c[0] for c in CROSS])
def test_inconsistent_parameters_are_a_config_error(cls, fields, part):
    with pytest.raises(ConfigError, match=part):
        cls(**fields)


def test_direct_construction_checks_the_si_field_in_edge_units():
    with pytest.raises(ConfigError) as e:
        ControllerConfig(theta_th1_rad=math.pi)
    assert str(e.value) == 'parameter theta_th1_deg = 180.0 is outside the allowed range (0, 180) deg'


# ---------------------------------------------------------------------- edges
EDGE_VALUES = [
    # edge, edge value, SI value (1e-12: one multiply or add of O(300) values rounds at ~6e-14)
    (DEG, 180.0, math.pi), (DEG, -90.0, -math.pi / 2), (DEG, 45.0, math.pi / 4),
    (DEGC, 0.0, 273.15), (DEGC, -30.0, 243.15), (DEGC, -273.15, 0.0),
    (DELTA_DEGC, 10.0, 10.0),
    (GEES, 1.0, 9.80665), (GEES, 1e-4, 9.80665e-4),
]


@pytest.mark.parametrize('edge, value, si', EDGE_VALUES, ids=[f'{e.unit}-{v}' for e, v, _ in EDGE_VALUES])
def test_edge_conversions_and_their_round_trip(edge, value, si):
    assert edge.to_si(value) == pytest.approx(si, abs=1e-12)
    assert edge.from_si(edge.to_si(value)) == pytest.approx(value, abs=1e-12)


@pytest.mark.parametrize('cls', CONFIGS, ids=IDS)
def test_every_default_passes_its_own_range_check(cls):
    obj = cls()                                      # __post_init__ ran check_fields
    for field, s in specs(cls):
        assert s.problem(s.default) is None, s.name
        si = getattr(obj, field)
        assert si == (s.edge.to_si(s.default) if s.edge else s.default), s.name
        if isinstance(si, float):                    # and the SI field shown back in edge units
            assert s.problem(edge_value(s, si)) is None, s.name


@pytest.mark.parametrize('cls', CONFIGS, ids=IDS)
def test_the_range_check_is_not_vacuous(cls):
    # every bounded numeric parameter refuses a value beyond each bound it has
    for _, s in specs(cls):
        for bound, beyond in ((s.lo, -1.0), (s.hi, 1.0)):
            if bound is not None and s.choices is None:
                assert s.problem(type(s.default)(bound + beyond)) is not None, s.name


def test_the_nested_defaults_are_the_shared_descriptions():
    assert ControllerConfig().rover == RoverDescription() == EstimatorConfig().rover
    assert DriverConfig().motor == MotorModel()
    assert dataclasses.is_dataclass(ControllerConfig().rover)


# ---------------------------------------------------------------------- RoverDescription
R = RoverDescription()
DERIVED = [
    # property, value (Table 2: M 1.2 kg, r = h = 0.12 m, ratio_h 0.2); 1e-12: a product or two
    ('mass_a_kg', 0.2 * 1.2), ('mass_b_kg', 0.8 * 1.2), ('height_a_m', 0.024), ('height_b_m', 0.096),
    ('hinge_in_a', (0.06, -0.012)), ('hinge_in_b', (0.06, 0.048)), ('initial_attitude_rad', 0.0),
    ('sun_period_ns', 100_000_000),
]


@pytest.mark.parametrize('prop, value', DERIVED, ids=[d[0] for d in DERIVED])
def test_rover_derived_values(prop, value):
    assert getattr(R, prop) == pytest.approx(value, abs=1e-12)


def test_the_masses_add_up_to_the_total():
    assert R.mass_a_kg + R.mass_b_kg == pytest.approx(R.mass_kg, rel=1e-15)
    assert R.mass_a_kg == R.ratio_h * R.mass_kg


def test_the_escape_velocity_at_1e_4_g_and_50_m():
    # sqrt(2 g R) = 0.31316 m/s; 5e-5: the spec quotes it to 4 digits, 0.3132
    assert R.escape_velocity_mps == pytest.approx(0.3132, abs=5e-5)
    assert R.escape_velocity_mps == pytest.approx(math.sqrt(2 * 1e-4 * 9.80665 * 50.0), rel=1e-15)
    assert ControllerConfig().escape_velocity_mps == R.escape_velocity_mps


def test_the_sun_angle_is_the_sun_projected_on_the_x_z_plane():
    # elevation 60, azimuth 85 deg: atan2(sin 60, cos 60 cos 85) = 87.1193 deg
    assert math.degrees(R.sun_angle_world_rad) == pytest.approx(87.1193409, abs=1e-6)
    assert math.hypot(*R.sun_vector) == pytest.approx(1.0, rel=1e-15)
    # sun straight overhead along +Z: pi / 2 whatever the azimuth
    assert RoverDescription(sun_elevation_rad=math.pi / 2).sun_angle_world_rad == pytest.approx(math.pi / 2,
                                                                                                  abs=1e-15)


@pytest.mark.parametrize('deploy, attitude', [('A', 0.0), ('B', math.pi)])
def test_the_initial_attitude_follows_the_deploy_configuration(deploy, attitude):
    assert RoverDescription(deploy=deploy).initial_attitude_rad == attitude


@pytest.mark.parametrize('hz, ns', [(10.0, 100_000_000), (3.0, 333_333_333), (1000.0, 1_000_000), (0.5, 2 * 10**9)])
def test_the_sun_period_is_integer_ns(hz, ns):
    assert RoverDescription(sun_rate_hz=hz).sun_period_ns == ns

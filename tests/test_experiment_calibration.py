"""The `calibrated` drop-tower drive (issue 11, item 5): supply voltage and servo saturation angle
fitted to experiments 2 and 3 (deploy B), experiment 1 predicted, all models side by side.

Measured on this code (angle weight 1): 6.537 V, 37.22 deg; speed residuals +0.12 % (exp 2),
-0.02 % (exp 3); exp 3 / exp 2 speed ratio 2.018 against the measured 2.021; experiment 1
predicted at 32.7 mm/s against 45.2 mm/s (-27.7 %) and 0.0 deg against 11.6 deg. The
tolerances below are about twice those residuals.
"""
from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest

from deprover_sim.hop.studies import (EXPERIMENTS, SATURATION_BOUNDS_RAD, VOLTAGE_BOUNDS_V, Calibration,
                                      calibrate, measured_speed_mps, servo_saturating_at)

REPO = Path(__file__).resolve().parents[1]
SPEED_RESIDUAL_TOL = 0.003       # relative; measured 0.0012 and 0.0002
RATIO_TOL = 0.003                # relative to 2.021; measured 0.0013
MEASURED_RATIO_3_OVER_2 = 2.021  # |v_h| from Table 5: 277.8 / 137.4 mm/s


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(REPO / 'scripts/deprover'), *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope='module')
def fit() -> Calibration:
    """The fit, in this process and serially (the command line uses a process pool)."""
    return calibrate(workers=1)


@pytest.fixture(scope='module')
def study() -> dict:
    """`experiment --json` for all three experiments (one more fit, in a pool)."""
    out = _cli('experiment', '--json')
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_servo_saturation_angle_is_the_error_of_full_duty():
    servo = servo_saturating_at(math.radians(40.0))
    assert servo.duty(math.radians(40.0), 0.0, 0.0) == pytest.approx(1.0, rel=1e-12)
    assert servo.duty(math.radians(20.0), 0.0, 0.0) == pytest.approx(0.5, rel=1e-12)
    assert servo.duty(math.radians(80.0), 0.0, 0.0) == 1.0


def test_fit_reproduces_the_speeds_of_experiments_2_and_3(study):
    cal = study['calibration']
    assert cal['fitted_to'] == [2, 3] and cal['predicts'] == 1
    assert set(cal['residuals']) == {'2', '3'}
    for n, residual in cal['residuals'].items():
        assert abs(residual) < SPEED_RESIDUAL_TOL, f'experiment {n}: {residual:+.2%}'
        sim = study['experiments'][int(n) - 1]['models']['calibrated']['simulated']['speed_mps']
        assert sim / measured_speed_mps(EXPERIMENTS[int(n) - 1]) - 1.0 == pytest.approx(residual, abs=1e-12)


def test_fitted_values_are_physically_plausible(fit):
    # Supply: above the 2.94 V nominal of the data sheet (k_e x no-load speed: the measured speeds
    # need more) and at most 9 V: the usual small-robot supplies run from 4 AA cells (4.8-6 V) to a
    # 2-cell Li pack (7.4-8.4 V), and 9 V is the top of the mbed board's VIN range.
    assert 4.0 <= fit.supply_voltage_v <= 9.0
    # Saturation: above the 20 deg command of experiment 2 (else experiments 2 and 3 start at the
    # same full duty, and "a large angle command gives high torque" would not hold at the start) and
    # at most 90 deg (the uncalibrated default kp = 2/pi: full duty only at a right angle).
    assert math.radians(20.0) < fit.servo_saturation_rad <= math.radians(90.0)
    # inside the fit's bounds, not pinned to one of them
    assert VOLTAGE_BOUNDS_V[0] < fit.supply_voltage_v < VOLTAGE_BOUNDS_V[1]
    assert SATURATION_BOUNDS_RAD[0] < fit.servo_saturation_rad < SATURATION_BOUNDS_RAD[1]
    # the values found (an independent estimate said 6-7 V and about 40 deg)
    assert fit.supply_voltage_v == pytest.approx(6.54, abs=0.1)
    assert math.degrees(fit.servo_saturation_rad) == pytest.approx(37.2, abs=1.0)
    assert all(math.isfinite(s) and 0.0 < s < 0.2 for s in fit.sigma_ln), 'both unknowns are determined'


def test_fit_is_deterministic_and_independent_of_the_workers(fit, study):
    cal = study['calibration']
    assert cal['supply_voltage_v'] == fit.supply_voltage_v
    assert cal['servo_saturation_deg'] == math.degrees(fit.servo_saturation_rad)
    assert cal['cost'] == fit.cost


def test_calibrated_speed_ratio_matches_the_measured_one(study):
    ratio = study['calibration']['speed_ratio_3_over_2']
    assert ratio['measured'] == pytest.approx(MEASURED_RATIO_3_OVER_2, abs=5e-4)
    assert ratio['calibrated'] == pytest.approx(ratio['measured'], rel=RATIO_TOL)


def test_calibrated_prediction_of_experiment_1(study):
    cal = study['calibration']
    assert cal['measured_speed_mps']['1'] == pytest.approx(45.2e-3, abs=0.1e-3)
    assert cal['predicted_speed_mps'] == pytest.approx(32.7e-3, abs=1.5e-3)
    assert cal['prediction_error'] == pytest.approx(-0.277, abs=0.03)
    # what no model explains: experiment 1's hop angle (measured 11.6 deg)
    assert abs(cal['predicted_hop_angle_deg']) < 1.0
    assert cal['grid_hop_angle_range_deg']['1'][1] < 5.0
    assert "11.6 deg hop angle" in cal['unexplained']


def test_json_has_the_calibrated_model_beside_the_others(study):
    assert {'dc', 'dc-lossy', 'torque', 'calibrated'} <= set(study['motor_models'])
    assert [e['experiment'] for e in study['experiments']] == [1, 2, 3]
    for e in study['experiments']:
        models = e['models']
        assert {'dc', 'dc-lossy', 'torque', 'calibrated'} <= set(models)
        dc, cal = models['dc'], models['calibrated']
        assert set(cal) == set(dc)
        for key in ('simulated', 'ratio_sim_over_experiment'):
            assert set(cal[key]) == set(dc[key])
        assert len(cal['travel_t_s']) == len(cal['travel_distance_m']) > 10
        assert cal['simulated']['hopped'] is True
    for key in ('supply_voltage_v', 'servo_saturation_deg', 'fitted_to', 'residuals', 'predicts',
                'prediction_error', 'method', 'cost'):
        assert key in study['calibration']


def test_speed_only_fit_leaves_no_speed_residual():
    cal = calibrate(angle_weight=0.0)
    assert cal.cost < 1e-6           # two speeds, two unknowns: exact
    assert cal.supply_voltage_v == pytest.approx(6.54, abs=0.1)
    assert math.degrees(cal.servo_saturation_rad) == pytest.approx(37.3, abs=1.0)


@pytest.mark.parametrize('value, message', [
    ('-1', 'angle_weight = -1.0 is outside the allowed range [0, 10]'),
    ('11', 'angle_weight = 11.0 is outside the allowed range [0, 10]'),
    ('nan', 'angle_weight = nan is outside the allowed range [0, 10]'),
])
def test_experiment_command_rejects_bad_angle_weight(value, message):
    out = _cli('experiment', '2', '--angle-weight', value)
    assert out.returncode == 2
    assert message in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert 'Traceback' not in out.stderr

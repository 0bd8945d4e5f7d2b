"""Thermal model (paper section 3, Table 1): the heat terms in closed form from the Table 1
numbers, and pinned reference values of the temperature histories, with tolerances from a
step-size study (dt = 2 s, the default, against 1 s and 0.5 s)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from deprover_control.controller import ControllerConfig
from deprover_sim.thermal.history import SWEEP_LE_M, law_config_for, run_history
from deprover_sim.thermal.model import (STEFAN_BOLTZMANN, ThermalParams, absorbed_heat_fn, absorbed_heat_w,
                                        equilibrium_temp_k, ground_view_factor, heat_terms_w, step_temperature,
                                        temperature_rate_kps, thresholds)

P = ThermalParams()
TOL_FACTOR = 4.0

# Table 1, written out again (not read from the module under test)
AREA = 0.2 ** 2
SOLAR, ALBEDO, E_GROUND, A_OSR, E_OSR = 1515.0, 0.1, 0.9, 0.1, 0.8
T_GROUND = 140.0 + 273.15
EL, AZ = math.radians(60.0), math.radians(85.0)
SUN_X, SUN_Z = math.cos(EL) * math.cos(AZ), math.sin(EL)
GROUND_IR = E_OSR * E_GROUND * STEFAN_BOLTZMANN * T_GROUND ** 4 * AREA      # 47.58 W at F_g = 1
GROUND_ALBEDO = A_OSR * ALBEDO * SOLAR * math.sin(EL) * AREA                # 0.525 W at F_g = 1


def _closed_form_absorbed(theta_deg: float) -> float:
    th = math.radians(theta_deg)
    cos_inc = -math.sin(th) * SUN_X + math.cos(th) * SUN_Z          # n = (-sin, cos) . s
    fg = (1.0 - math.cos(th)) / 2.0
    return A_OSR * SOLAR * AREA * max(0.0, cos_inc) + fg * (GROUND_ALBEDO + GROUND_IR)


@pytest.mark.parametrize('theta_deg, fg', [(0.0, 0.0), (60.0, 0.25), (90.0, 0.5), (180.0, 1.0), (270.0, 0.5)])
def test_ground_view_factor_of_the_tilted_plate(theta_deg, fg):
    assert float(ground_view_factor(math.radians(theta_deg))) == pytest.approx(fg, abs=1e-15)


@pytest.mark.parametrize('theta_deg', [0.0, 45.0, 90.0, 135.0, 180.0, 250.0, 270.0, 330.0])
def test_absorbed_heat_is_sun_plus_albedo_plus_surface_infrared(theta_deg):
    # facing space (0 deg): only the sun, 0.1 * 1515 * 0.04 * sin 60 = 5.248 W; facing the
    # surface (180 deg): albedo 0.525 W + infrared 47.58 W, no sun
    expected = _closed_form_absorbed(theta_deg)
    th = math.radians(theta_deg)
    assert float(absorbed_heat_w(P, th)) == pytest.approx(expected, rel=1e-12)
    assert float(absorbed_heat_fn(P)(th)) == pytest.approx(expected, rel=1e-12), 'the fast path of the histories'
    terms = heat_terms_w(P, th)
    assert float(sum(terms.values())) == pytest.approx(expected, rel=1e-12)
    assert float(terms['surface_ir_w']) == pytest.approx(GROUND_IR * (1 - math.cos(th)) / 2, rel=1e-12, abs=1e-15)


def test_absorbed_heat_reference_values():
    assert _closed_form_absorbed(0.0) == pytest.approx(5.2481139469, rel=1e-9)
    assert _closed_form_absorbed(180.0) == pytest.approx(48.105996274, rel=1e-9)


def test_emission_and_equilibrium_temperature():
    assert float(P.emission_w_per_k4) == pytest.approx(E_OSR * STEFAN_BOLTZMANN * AREA, rel=1e-15)
    for theta_deg, t_ref in ((0.0, 267.19163917), (90.0, 352.61793028), (180.0, 411.65320144)):
        t_eq = ((_closed_form_absorbed(theta_deg) + 4.0) / (E_OSR * STEFAN_BOLTZMANN * AREA)) ** 0.25
        assert t_eq == pytest.approx(t_ref, abs=1e-6)
        assert float(equilibrium_temp_k(P, math.radians(theta_deg))) == pytest.approx(t_eq, rel=1e-12)
        # and it is an equilibrium of the rate equation
        assert float(temperature_rate_kps(P, t_eq, math.radians(theta_deg), 1.0)) == pytest.approx(0.0, abs=1e-12)


def test_rate_equation_open_partly_open_and_closed():
    th, temp = math.radians(120.0), 320.0
    net = _closed_form_absorbed(120.0) - E_OSR * STEFAN_BOLTZMANN * AREA * temp ** 4
    for x in (0.0, 0.3, 1.0):
        assert float(temperature_rate_kps(P, temp, th, x)) == pytest.approx((x * net + 4.0) / 1000.0, rel=1e-12)


def test_rk4_step_conserves_energy_and_closed_step_heats_at_q_over_c():
    t1, emitted = step_temperature(P, 300.0, 30.0, 1.0, 2.0)
    assert 1000.0 * (t1 - 300.0) == pytest.approx((30.0 + 4.0) * 2.0 - emitted, rel=1e-12)
    assert emitted == pytest.approx(E_OSR * STEFAN_BOLTZMANN * AREA * 300.0 ** 4 * 2.0, rel=1e-2)
    t1, emitted = step_temperature(P, 300.0, 30.0, 0.0, 2.0)
    assert emitted == 0.0 and t1 == pytest.approx(300.0 + 4.0 * 2.0 / 1000.0, rel=1e-15)


def test_thresholds_reference_and_controller_defaults():
    # bisection to ~pi 2^-60 rad: pinned to 1e-9 deg; the thermal controller's defaults
    # (ControllerConfig, 3 decimals) must be these
    th1, th2 = thresholds(P)
    assert math.degrees(th1) == pytest.approx(73.159270931, abs=1e-8)
    assert math.degrees(th2) == pytest.approx(288.449862488, abs=1e-8)
    cfg = ControllerConfig()
    assert math.degrees(cfg.theta_th1_rad) == pytest.approx(math.degrees(th1), abs=5e-4)
    assert math.degrees(cfg.theta_th2_rad) == pytest.approx(math.degrees(th2), abs=5e-4)
    law = law_config_for(P)
    assert (law.cold_guard_k, law.cold_release_k) == pytest.approx((P.temp_min_k + 10.0, P.temp_min_k + 15.0))


def test_the_thermostats_radiator_defaults_are_the_thermal_modules():
    # the controller's radiator_* defaults (6 significant digits) are Table 1's radiator model
    from deprover_sim.thermal.model import radiator_model
    m, cfg = radiator_model(P), ControllerConfig()
    for got, want in ((cfg.radiator_sun_w, m.sun_w), (cfg.radiator_sun_x, m.sun_x), (cfg.radiator_sun_z, m.sun_z),
                      (cfg.radiator_ground_w, m.ground_w), (cfg.radiator_emission_w_per_k4, m.emission_w_per_k4)):
        assert got == pytest.approx(float(want), rel=1e-5)


# (value at dt = 2 s, 1 s, 0.5 s); tolerance TOL_FACTOR x the largest change
HISTORY_REF = {
    ('passive', 't_final_c'): (82.700841992, 82.700849659, 82.700846996),
    ('passive', 'time_above_max_s'): (7988.0, 7987.0, 7986.5),
    ('deployment', 't_final_c'): (42.683838102, 42.683862105, 42.683877973),
    ('deployment', 't_max_c'): (42.694695341, 42.694719919, 42.694735933),
    ('deployment', 'open_fraction'): (0.39363724567511, 0.39363724567520, 0.39363724567531),
}


@pytest.fixture(scope='module')
def nominal_figures():
    return {m: run_history(P, m).figures(P) for m in ('passive', 'deployment')}


@pytest.mark.parametrize('model, key', list(HISTORY_REF))
def test_history_reference_values_of_the_nominal_design(nominal_figures, model, key):
    # L_E = 0.2 m, Q_R = 4 W, 3 h tumbling at 30 deg/s from 30 degC
    v2, v1, v05 = HISTORY_REF[(model, key)]
    tol = TOL_FACTOR * max(abs(v2 - v1), abs(v1 - v05), 1e-9 * abs(v2))
    got = float(nominal_figures[model][key])
    assert abs(got - v2) <= tol, (f'{model}.{key} = {got!r}, reference {v2!r} +- {tol:.3g} '
                                  f'(dt 2/1/0.5 s: {v2}, {v1}, {v05})')
    assert nominal_figures['deployment']['time_above_max_s'] == 0.0
    assert nominal_figures['deployment']['time_below_min_s'] == 0.0


def test_history_reference_values_of_the_radiator_sweep():
    # Fig. 6(a), deployment law: final temperature per L_E = 0.1 .. 0.5 m; the grid's step is
    # set by its narrowest arc. Largest change dt 2 -> 1 -> 0.5 s: 1.3e-4 K; tolerance 5e-4 K.
    run = run_history(P.with_(radiator_side_m=SWEEP_LE_M), 'deployment')
    fig = run.figures(P)
    ref = [69.278077595, 42.683862726, 26.974735003, 18.509471143, 14.320112931]
    assert np.abs(fig['t_final_c'] - ref).max() < 5e-4, fig['t_final_c']
    frac = [0.10137333731, 0.39363724568, 0.43245033419, 0.44579684769, 0.45194554154]
    assert np.abs(fig['open_fraction'] - frac).max() < 1e-9, fig['open_fraction']

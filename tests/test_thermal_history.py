"""The tumbling-rover history integrator (deprover_sim.thermal.history) against a brute-force
reference: the same ODE stepped at 0.05 s (1.5 deg of tumble) with the law decided at every
step by `deprover_control.thermal_law` itself, no switch attitudes, no arc integrals."""
from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from deprover_control.thermal_law import LawConfig, decide, initial_decision, thermostat_decide
from deprover_sim.errors import ParameterError
from deprover_sim.thermal.history import (MAP_LE_M, MAP_QR_W, MAX_STEPS, MODELS, law_config_for, run_histories,
                                          run_history, thermostat_config_for)
from deprover_sim.thermal.model import ThermalParams, absorbed_heat_fn, step_temperature

REPO = Path(__file__).resolve().parents[1]
P = ThermalParams()
LAW = law_config_for(P)
# a cold world: the guard closes the lid and releases it again within the half hour
COLD = P.with_(radiator_side_m=0.5, internal_heat_w=2.0, heat_capacity_j_per_k=200.0, ground_temp_k=300.0,
               temp_max_k=263.0)


def brute_force(p: ThermalParams, model: str, duration_s: float, theta0_rad: float, law: LawConfig | None = None,
                dt_s: float = 0.05, every: int = 40):
    """(temperatures every `every` steps [K], open fraction) of the fine-step reference."""
    absorbed = absorbed_heat_fn(p)
    omega = float(p.tumble_rate_radps)
    temp = float(p.initial_temp_k)
    if model == 'deployment':
        law = law or law_config_for(p)
        is_open, cold = initial_decision(law, theta0_rad, temp)
    else:
        stat = thermostat_config_for(p)
        is_open, cold = True, False
    temps, opened = [temp], 0.0
    n = int(round(duration_s / dt_s))
    for i in range(n):
        theta = theta0_rad + omega * i * dt_s
        mid = theta + 0.5 * omega * dt_s
        if model == 'deployment':
            is_open, cold = decide(law, is_open, cold, theta, temp)
        else:
            is_open, cold = thermostat_decide(stat, is_open, cold, mid, temp)
        x = 1.0 if is_open else 0.0
        opened += x
        temp, _ = step_temperature(p, temp, float(absorbed(mid)), x, dt_s)
        if (i + 1) % every == 0:
            temps.append(temp)
    return np.array(temps), opened / n


CASES = {
    'nominal': (P, 0.0, None),
    'narrow open arc (L_E 0.1 m)': (P.with_(radiator_side_m=0.1), 0.0, None),
    'starts inside the hysteresis (transient)': (P, LAW.theta_th2_rad + 0.5 * LAW.hysteresis_rad, None),
    'turning backward': (P.with_(tumble_rate_radps=-math.radians(30.0)), LAW.theta_th1_rad - 0.5 * LAW.hysteresis_rad,
                         None),
    'wider band the whole turn': (P, 0.0, LawConfig(math.radians(1.0), math.radians(359.0), math.radians(3.0))),
}


@pytest.mark.parametrize('case', list(CASES))
def test_the_deployment_history_matches_the_brute_force_reference(case):
    # 2-s steps holding any number of switches vs 0.05-s steps deciding at every step: the
    # difference is the reference's own 1.5-deg decision lag (measured: <= 6.4 mK, 0.2 %)
    p, theta0, law = CASES[case]
    ref, ref_open = brute_force(p, 'deployment', 1800.0, theta0, law)
    run = run_history(p, 'deployment', duration_s=1800.0, dt_s=2.0, law=law, theta0_rad=theta0)
    assert np.abs(run.temp_k - ref).max() < 0.015
    assert abs(run.open_fraction.mean() - ref_open) < 3e-3


def test_the_wider_band_the_whole_turn_keeps_a_closed_lid_closed():
    _, theta0, law = CASES['wider band the whole turn']
    run = run_history(P, 'deployment', duration_s=600.0, dt_s=2.0, law=law, theta0_rad=theta0)
    # open only from 0 to Th1 = 1 deg (1/30 s of the first 2-s step), then closed for good
    assert run.open_fraction[0] == pytest.approx(1.0 / 60.0, rel=1e-9)
    assert run.open_fraction[1:].max() == 0.0


@pytest.mark.parametrize('case', ['nominal', 'narrow open arc (L_E 0.1 m)', 'turning backward'])
def test_the_thermostat_history_matches_the_brute_force_reference(case):
    p, theta0, _ = CASES[case]
    ref, ref_open = brute_force(p, 'thermostat', 1800.0, theta0)
    run = run_history(p, 'thermostat', duration_s=1800.0, dt_s=2.0, theta0_rad=theta0)
    assert np.abs(run.temp_k - ref).max() < 0.005
    assert abs(run.open_fraction.mean() - ref_open) < 1e-3


def test_the_cold_guard_converges_to_the_reference_as_the_step_shrinks():
    # the guard is decided once a step (at its start): first order in dt. C = 200 J/K cools
    # ~0.2 K/s here, so 2-s steps lag the guard by up to ~0.4 K; 0.25-s steps by < 0.1 K
    ref, _ = brute_force(COLD, 'deployment', 1800.0, 0.0)
    errors = {}
    for dt in (2.0, 0.25):
        run = run_history(COLD, 'deployment', duration_s=1800.0, dt_s=dt)
        stride = int(round(2.0 / dt))
        errors[dt] = float(np.abs(run.temp_k[::stride] - ref).max())
        guard = law_config_for(COLD).cold_guard_k
        assert run.temp_k.min() > guard - 0.5, 'the guard holds'
        assert (run.open_fraction == 0.0).sum() * dt > 300.0, 'and it did act: the lid was held shut'
    assert errors[2.0] < 0.5 and errors[0.25] < 0.1 and errors[0.25] < errors[2.0], errors


def test_side_by_side_models_are_the_separate_runs_exactly():
    grid = P.with_(radiator_side_m=MAP_LE_M[:, None], internal_heat_w=MAP_QR_W[None, :])
    together = run_histories(grid, MODELS, duration_s=1800.0)
    for model in MODELS:
        alone = run_history(grid, model, duration_s=1800.0)
        assert np.array_equal(together[model].temp_k, alone.temp_k), model
        assert np.array_equal(together[model].open_fraction, alone.open_fraction), model


def test_the_thermostat_on_a_grid_of_unlike_radiators_is_each_design_alone():
    # a surface temperature per design: the absorbed heat per unit emission differs between
    # designs, so the grid takes the per-design path; each design alone takes the shared one
    surfaces = np.array([353.15, 413.15])
    grid = run_history(P.with_(ground_temp_k=surfaces), 'thermostat', duration_s=3600.0)
    for i, tg in enumerate(surfaces):
        alone = run_history(P.with_(ground_temp_k=float(tg)), 'thermostat', duration_s=3600.0)
        assert np.abs(grid.temp_k[:, i] - alone.temp_k).max() < 1e-9


def test_many_switches_in_one_step_keep_the_exact_open_fraction():
    # 20-s steps turn 600 deg: several switches per step; the open fraction of the run is the
    # periodic schedule's (a turn open outside (Th1, Th2 + h)) to rounding
    run = run_history(P.with_(initial_temp_k=330.0), 'deployment', duration_s=3600.0, dt_s=20.0)
    band = LAW.theta_th2_rad - LAW.theta_th1_rad + LAW.hysteresis_rad
    assert run.open_fraction.mean() == pytest.approx(1.0 - band / (2 * math.pi), abs=1e-12)
    fine = run_history(P.with_(initial_temp_k=330.0), 'deployment', duration_s=3600.0, dt_s=0.5)
    assert run.temp_k[-1] == pytest.approx(fine.temp_k[-1], abs=0.02)


def test_too_many_steps_are_refused_by_name():
    with pytest.raises(ParameterError, match=r'dt = 0.001 s gives 10800000 steps .* at most 2000000'):
        run_history(P, 'passive', dt_s=0.001)
    assert MAX_STEPS == 2_000_000
    with pytest.raises(ParameterError, match='models'):
        run_histories(P, ('passive', 'passive'))
    out = subprocess.run([str(REPO / 'scripts' / 'deprover'), 'thermal-map', '--dt', '0.001'],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and out.stderr.count('\n') == 1 and '--dt' in out.stderr, out.stderr


def test_a_lid_released_inside_the_hysteresis_stays_closed_until_th2_plus_h():
    # released by the cold guard at Th1 - 0.8 h (outside the hot band, inside the wider one):
    # the law remembers it was closed, so it stays closed until Th2 + h, ~2,200 s away at
    # 0.1 deg/s; the lid held shut heats at exactly Q_R / C
    slow = P.with_(tumble_rate_radps=math.radians(0.1), internal_heat_w=10.0, heat_capacity_j_per_k=200.0,
                   initial_temp_k=280.0)
    base = law_config_for(slow)
    law = LawConfig(base.theta_th1_rad, base.theta_th2_rad, base.hysteresis_rad, cold_guard_k=280.1,
                    cold_release_k=280.2)
    theta0 = base.theta_th1_rad - 0.8 * base.hysteresis_rad
    run = run_history(slow, 'deployment', duration_s=900.0, dt_s=2.0, law=law, theta0_rad=theta0)
    assert run.temp_k.max() > law.cold_release_k + 40.0, 'released early on'
    assert run.open_fraction.max() == 0.0
    expected = slow.initial_temp_k + slow.internal_heat_w / slow.heat_capacity_j_per_k * run.t_s
    assert np.abs(run.temp_k - expected).max() < 1e-9
    ref, ref_open = brute_force(slow, 'deployment', 900.0, theta0, law)
    assert ref_open == 0.0 and np.abs(run.temp_k - ref).max() < 1e-9


def test_the_thermostat_opens_only_past_its_temperature_margin():
    # still at 60 deg, from 5 K below T_g (where opening starts to cool, T_g^4 = Q_abs / e sigma A,
    # ~27 degC here): closed it heats at Q_R / C; it opens once T - 0.3 K is past T_g, not at T_g
    still, attitude = P.with_(tumble_rate_radps=0.0), math.radians(60.0)
    stat = thermostat_config_for(still)
    t_g = float(stat.model.absorbed_w(attitude) / stat.model.emission_w_per_k4) ** 0.25
    assert stat.cold_release_k < t_g - 5.0
    run = run_history(still.with_(initial_temp_k=t_g - 5.0), 'thermostat', duration_s=3600.0, dt_s=2.0,
                      theta0_rad=attitude)
    first = int(np.argmax(run.open_fraction > 0.0))
    assert first > 0 and run.open_fraction[:first].max() == 0.0
    heating = still.internal_heat_w / still.heat_capacity_j_per_k * 2.0
    assert t_g + stat.hysteresis_k < run.temp_k[first] <= t_g + stat.hysteresis_k + heating
    assert run.open_fraction[first:].min() == 1.0, 'then it stays open (T settles above T_g)'


def _sampled_open_fractions(law: LawConfig, theta0: float, omega: float, dt: float, steps: int,
                            samples: int = 1000) -> np.ndarray:
    """Each step's open fraction from the law itself, stepped at `samples` attitudes a step (the
    temperature held warm: no cold guard)."""
    is_open, cold = initial_decision(law, theta0, 300.0)
    out = np.empty(steps)
    for i in range(steps):
        opened = 0
        for k in range(samples):
            is_open, cold = decide(law, is_open, cold, theta0 + omega * dt * (i + (k + 0.5) / samples), 300.0)
            opened += is_open
        out[i] = opened / samples
    return out


WARM = P.with_(heat_capacity_j_per_k=1e12)          # the temperature does not move: the law alone
STEP_CASES = {
    '600 deg a step': (WARM, 0.0, None, 20.0),
    'start inside the hysteresis': (WARM, LAW.theta_th2_rad + 0.5 * LAW.hysteresis_rad, None, 2.0),
    'backward, inside the hysteresis': (WARM.with_(tumble_rate_radps=-math.radians(30.0)),
                                        LAW.theta_th1_rad - 0.5 * LAW.hysteresis_rad, None, 7.0),
    'empty band': (WARM, 1.0, LawConfig(math.pi, math.pi), 5.0),
    'full band': (WARM, 1.0, LawConfig(0.0, 2 * math.pi), 5.0),
    'wider band the whole turn': (WARM, 0.0, LawConfig(math.radians(1.0), math.radians(359.0)), 0.5),
}


@pytest.mark.parametrize('case', list(STEP_CASES))
def test_every_steps_open_fraction_is_the_laws(case):
    p, theta0, law, dt = STEP_CASES[case]
    law_used = law or law_config_for(p)
    run = run_history(p, 'deployment', duration_s=30 * dt, dt_s=dt, law=law, theta0_rad=theta0)
    ref = _sampled_open_fractions(law_used, theta0, float(p.tumble_rate_radps), dt, 30)
    # 1000 samples a step: each switch inside a step is placed to within one sample
    switches = 1 + math.ceil(abs(float(p.tumble_rate_radps)) * dt / math.pi)
    assert np.abs(run.open_fraction - ref).max() <= switches / 1000.0, (run.open_fraction, ref)


def test_a_tumble_far_below_the_attitude_rounding_is_still_exact():
    # 1e-12 rad/s at 0.5 rad (facing space, open): 2e-12 rad a step, below the attitude's own
    # rounding (1e-16 x 0.5 rad is 1e-17); the step's arc is measured in its own frame
    p = P.with_(tumble_rate_radps=1e-12)
    run = run_history(p, 'deployment', duration_s=100.0, dt_s=2.0, theta0_rad=0.5)
    assert run.open_fraction.min() == 1.0
    passive = run_history(p, 'passive', duration_s=100.0, dt_s=2.0, theta0_rad=0.5)
    assert passive.energy['absorbed_j'] == pytest.approx(float(absorbed_heat_fn(p)(0.5)) * 100.0, rel=1e-9)


def test_after_a_release_inside_a_wide_hysteresis_the_lid_reopens_at_th2_plus_h_mid_step():
    # h = 20 deg at 3 deg/s: the guard releases the lid at ~Th1 - 1 deg (inside the wider band),
    # so it stays closed through the hot band and reopens at Th2 + h inside a step, open for the
    # rest of it: per-step open fractions as the law stepped every 0.05 s, within one sample
    p = P.with_(tumble_rate_radps=math.radians(3.0), internal_heat_w=10.0, heat_capacity_j_per_k=200.0,
                initial_temp_k=280.0)
    base = law_config_for(p)
    law = LawConfig(base.theta_th1_rad, base.theta_th2_rad, math.radians(20.0), cold_guard_k=280.1,
                    cold_release_k=280.23)
    theta0 = base.theta_th1_rad - math.radians(19.0)
    run = run_history(p, 'deployment', duration_s=120.0, dt_s=2.0, law=law, theta0_rad=theta0)
    reopen_s = (base.theta_th2_rad + law.hysteresis_rad - theta0) / float(p.tumble_rate_radps)
    k = int(reopen_s // 2.0)
    assert 0.05 < run.open_fraction[k] < 0.95, 'the reopening falls inside a step'
    assert run.open_fraction[:k].max() == 0.0 and run.open_fraction[k + 1:k + 5].min() == 1.0
    assert run.open_fraction[k] == pytest.approx(1.0 - (reopen_s - 2.0 * k) / 2.0, abs=1e-9)
    ref, _ = brute_force(p, 'deployment', 120.0, theta0, law)
    assert np.abs(run.temp_k - ref).max() < 0.02

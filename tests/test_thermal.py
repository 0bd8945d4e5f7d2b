"""Thermal model and deployment law (paper section 3): closed forms, balances, the paper's claims."""
from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from deprover_control.thermal_law import LawConfig, decide, initial_decision, switch_distance
from deprover_sim.thermal.history import SWEEP_LE_M, SWEEP_QR_W, law_config_for, run_history
from deprover_sim.thermal.model import (ThermalParams, absorbed_heat_antiderivative_fn, absorbed_heat_w,
                                        equilibrium_temp_k, exposure_from_hinge, thresholds)

REPO = Path(__file__).resolve().parents[1]
P = ThermalParams()
T_MAX = P.temp_max_k


@pytest.mark.parametrize('attitude_deg', [0.0, 60.0, 120.0, 200.0])
def test_constant_attitude_converges_to_the_closed_form_equilibrium(attitude_deg):
    # passive, no tumble: 30 h is ~20 time constants at L_E = 0.4 m
    p = P.with_(tumble_rate_radps=0.0, radiator_side_m=0.4)
    run = run_history(p, 'passive', duration_s=30 * 3600.0, dt_s=10.0, theta0_rad=math.radians(attitude_deg))
    assert run.temp_k[-1] == pytest.approx(float(equilibrium_temp_k(p, math.radians(attitude_deg))), abs=0.1)


def test_closed_lid_heats_at_exactly_q_over_c():
    # facing the surface without tumbling, the law keeps the lid closed: dT/dt = Q_R / C
    p = P.with_(tumble_rate_radps=0.0)
    run = run_history(p, 'deployment', duration_s=3600.0, dt_s=2.0, theta0_rad=math.pi)
    assert run.open_fraction.max() == 0.0
    expected = p.initial_temp_k + p.internal_heat_w / p.heat_capacity_j_per_k * run.t_s
    assert np.max(np.abs(run.temp_k - expected)) < 1e-9


@pytest.mark.parametrize('model', ['passive', 'deployment'])
def test_energy_balance_of_a_run_closes(model):
    run = run_history(P, model)
    e = run.energy
    stored = P.heat_capacity_j_per_k * (run.temp_k[-1] - run.temp_k[0])
    assert abs(stored - (e['absorbed_j'] + e['internal_j'] - e['emitted_j'])) < 1e-6 * e['absorbed_j']
    assert run.energy['closure_rel_error'] < 1e-6


def test_step_size_convergence_of_the_history():
    coarse = run_history(P, 'deployment', dt_s=2.0)
    fine = run_history(P, 'deployment', dt_s=0.25)
    assert coarse.temp_k[-1] == pytest.approx(fine.temp_k[-1], abs=0.01)


def test_mean_absorbed_heat_is_exact_across_the_sun_terminator():
    F = absorbed_heat_antiderivative_fn(P)
    for a, b in [(0.0, 1.0), (1.3, 1.9), (-4.0, 9.0)]:
        ref = quad(lambda x: float(absorbed_heat_w(P, x)), a, b, limit=400, epsabs=1e-10)[0]
        assert F(b) - F(a) == pytest.approx(ref, rel=1e-8)


def test_thresholds_are_where_the_equilibrium_crosses_the_maximum():
    th1, th2 = thresholds(P)
    d = math.radians(0.1)
    # within 0.1 deg: the curve is below the limit on the space side and above on the surface side
    assert equilibrium_temp_k(P, th1 - d) < T_MAX < equilibrium_temp_k(P, th1 + d)
    assert equilibrium_temp_k(P, th2 + d) < T_MAX < equilibrium_temp_k(P, th2 - d)
    assert float(equilibrium_temp_k(P, th1)) == pytest.approx(T_MAX, abs=1e-6)
    assert 0 < th1 < math.pi < th2 < 2 * math.pi


def test_thresholds_follow_the_hot_surface():
    cooler = thresholds(P.with_(ground_temp_k=273.15 + 60.0))
    hotter = thresholds(P)
    assert cooler[0] > hotter[0], 'a cooler surface lets the radiator open closer to it'


def test_passive_rover_exceeds_60c_everywhere_on_both_sweeps():
    le = run_history(P.with_(radiator_side_m=SWEEP_LE_M), 'passive').figures(P)
    qr = run_history(P.with_(internal_heat_w=SWEEP_QR_W), 'passive').figures(P)
    assert np.all(le['t_max_c'] > 60.0) and np.all(qr['t_max_c'] > 60.0)


def test_deployment_rover_stays_in_range_for_a_non_empty_set_of_designs():
    le = run_history(P.with_(radiator_side_m=SWEEP_LE_M), 'deployment').figures(P)
    qr = run_history(P.with_(internal_heat_w=SWEEP_QR_W), 'deployment').figures(P)
    ok_le = (le['t_max_c'] <= 60.0) & (le['t_min_c'] >= -30.0)
    ok_qr = (qr['t_max_c'] <= 60.0) & (qr['t_min_c'] >= -30.0)
    assert ok_le.any() and ok_qr.any()
    assert not ok_le.all(), 'a too small radiator (L_E = 0.1 m) overheats even with the law'
    assert ok_le[1] and ok_qr[2], 'the nominal design L_E = 0.2 m, Q_R = 4 W is in range'


def test_cold_protection_never_lets_the_law_freeze_the_rover():
    # Flying steadily with the radiator facing space (no tumble), a large radiator with little
    # internal heat settles at -41 degC open. The guard closes the lid first and holds the heat.
    p = P.with_(radiator_side_m=0.5, internal_heat_w=0.5, tumble_rate_radps=0.0)
    law = law_config_for(p)
    assert float(equilibrium_temp_k(p, 0.0)) < p.temp_min_k - 5.0
    run = run_history(p, 'deployment', duration_s=24 * 3600.0, theta0_rad=0.0)
    assert run.temp_k.min() > law.cold_guard_k - 0.5
    assert run.open_fraction.min() == 0.0 and run.open_fraction.max() == 1.0, 'it cycles: open, guard, reopen'
    unguarded = run_history(p, 'deployment', duration_s=24 * 3600.0, theta0_rad=0.0,
                            law=LawConfig(law.theta_th1_rad, law.theta_th2_rad, cold_guard_k=1.0, cold_release_k=1.0))
    assert unguarded.temp_k.min() < p.temp_min_k, 'without the guard it would freeze'


def test_law_closes_at_threshold_and_reopens_past_the_hysteresis():
    cfg = LawConfig(math.radians(70), math.radians(290), hysteresis_rad=math.radians(3))
    hot = 300.0
    state = initial_decision(cfg, math.radians(10), hot)
    assert state == (True, False)
    assert decide(cfg, True, False, math.radians(70.5), hot)[0] is False      # enters the band: close
    assert decide(cfg, False, False, math.radians(291), hot)[0] is False      # not yet past Th2 + h
    assert decide(cfg, False, False, math.radians(293.5), hot)[0] is True     # past Th2 + h: open
    assert decide(cfg, False, False, math.radians(68), hot)[0] is False       # not yet below Th1 - h
    # noise of +-1 deg around Th1 does not make it chatter once closed
    rng = np.random.default_rng(0)
    is_open, cold = False, False
    for noise in rng.uniform(-1, 1, 200):
        is_open, cold = decide(cfg, is_open, cold, math.radians(70 + noise), hot)
        assert not is_open


def test_law_cold_guard_holds_closed_until_release():
    cfg = LawConfig(math.radians(70), math.radians(290), cold_guard_k=250.0, cold_release_k=255.0)
    facing_space = 0.0
    assert decide(cfg, True, False, facing_space, 249.0) == (False, True)
    assert decide(cfg, False, True, facing_space, 252.0) == (False, True)    # between guard and release
    assert decide(cfg, False, True, facing_space, 256.0) == (True, False)


def test_partial_opening_exposure():
    assert exposure_from_hinge(0.0) == 0.0 and exposure_from_hinge(math.pi) == pytest.approx(1.0)
    assert exposure_from_hinge(math.pi / 2) == pytest.approx(0.5)
    assert exposure_from_hinge(-0.2) == 0.0 and exposure_from_hinge(4.0) == pytest.approx(1.0)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(REPO / 'scripts/deprover'), *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize('args, message', [
    (['--le', '0'], '--le = 0.0 m is outside the allowed range (0, inf)'),
    (['--osr-emissivity', '1.5'], '--osr-emissivity = 1.5 is outside the allowed range (0, 1]'),
    (['--osr-emissivity', '0'], '--osr-emissivity = 0.0 is outside the allowed range (0, 1]'),
    (['--surface-temp-c', '-300'], '--surface-temp-c = -300.0 degC is outside the allowed range (-273.15, 726.85)'),
    (['--initial-temp-c', '-280'], '--initial-temp-c = -280.0 degC is outside the allowed range (-273.15, inf)'),
    (['--qr', 'nan'], '--qr = nan W is not a finite number'),
    (['--sun-elev-deg', '200'], '--sun-elev-deg = 200.0 deg is outside the allowed range [-90, 90]'),
    (['--surface-temp-c', '1e6'], '--surface-temp-c = 1000000.0 degC is outside the allowed range (-273.15, 726.85)'),
    (['--tumble-rate-deg', '1e6'], '--tumble-rate-deg = 1000000.0 deg/s is outside the allowed range [-360, 360]'),
    (['--t-min-c', '70'], '--t-min-c = 70.0 degC is outside the allowed range (-273.15, 60) (below the allowable'),
    (['--heat-capacity', '1e-6'], '--heat-capacity = 1e-06 J/K is outside the allowed range [0.405048, inf) '
                                  '(at --dt 2 s'),
    (['--dt', '0.001'], '--dt = 0.001 s gives 10800000 steps'),
])
def test_thermal_command_rejects_bad_input(args, message):
    out = _cli('thermal', *args)
    assert out.returncode == 2
    assert message in out.stderr and 'Traceback' not in out.stderr and out.stderr.count('\n') == 1, out.stderr


def test_a_small_heat_capacity_at_its_limit_is_integrated_stably():
    # C = 1 J/K (time constant ~5 s open, against a 12-s turn) at dt = 2 s: inside the range
    # and finite; the held inputs then cost accuracy (0.54 K at the end against 0.1-s steps),
    # which halves at least with each halving of dt
    p = P.with_(heat_capacity_j_per_k=1.0)
    final = {dt: run_history(p, 'deployment', duration_s=600.0, dt_s=dt).temp_k[-1] for dt in (2.0, 1.0, 0.1)}
    assert np.isfinite(list(final.values())).all()
    err2, err1 = abs(final[2.0] - final[0.1]), abs(final[1.0] - final[0.1])
    assert err2 < 1.0 and err1 < 0.5 * err2, final


def test_thermal_command_json_and_plot(tmp_path):
    png = tmp_path / 't.png'
    out = _cli('thermal', '--model', 'passive', '--json', '--plot', str(png))
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    for key in ('t_max_c', 't_min_c', 't_final_c', 'time_above_max_s', 'time_below_min_s', 'open_fraction'):
        assert isinstance(data[key], float)
    assert data['t_max_c'] > 60.0 and data['open_fraction'] == 1.0
    assert png.stat().st_size > 10_000


def test_thermal_map_reports_the_in_range_region():
    out = _cli('thermal-map', '--json')
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert {'le_m': 0.2, 'qr_w': 4.0} in data['deployment_in_range_points']
    assert len(data['deployment_in_range_points']) > len(data['passive_in_range_points'])


def test_thresholds_command_matches_the_module():
    out = _cli('thresholds', '--json')
    data = json.loads(out.stdout)
    th1, th2 = thresholds(P)
    assert data['theta_th1_deg'] == pytest.approx(math.degrees(th1), abs=1e-9)
    assert data['theta_th2_deg'] == pytest.approx(math.degrees(th2), abs=1e-9)


# ---------------------------------------------------------------- one meaning at the boundary
def _coolest_k(p: ThermalParams) -> float:
    from deprover_sim.thermal.model import equilibrium_temp_k
    return float(np.min(equilibrium_temp_k(p, np.linspace(0.0, 2 * math.pi, 7201))))


def _q_r_at_the_boundary(le_m: float) -> float:
    """Q_R [W] at which the open face facing its coolest attitude is exactly at temp_max."""
    lo, hi = 0.0, 50.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _coolest_k(P.with_(radiator_side_m=le_m, internal_heat_w=mid)) < P.temp_max_k else (lo, mid)
    return 0.5 * (lo + hi)


def test_too_hot_even_facing_space_means_closed_everywhere_and_never_hot_open_everywhere():
    from deprover_sim.thermal.model import thresholds
    q_star = _q_r_at_the_boundary(0.15)
    assert 9.0 < q_star < 10.0                      # L_E 0.15 m: between the map's 9 and 10 W cells
    attitudes = np.linspace(0.0, 2 * math.pi, 361)
    hot = P.with_(radiator_side_m=0.15, internal_heat_w=q_star + 0.05)
    th = thresholds(hot)
    assert th == (0.0, 2 * math.pi)
    law = law_config_for(hot)
    assert bool(law.closed_band_full) and not bool(law.closed_band_empty)
    opened, _ = decide(law, np.ones_like(attitudes, dtype=bool), np.zeros_like(attitudes, dtype=bool), attitudes,
                       np.full_like(attitudes, P.temp_max_k))
    assert not opened.any(), 'closed everywhere: no attitude opens the lid'
    # just inside the boundary the law opens only on a narrow arc around the coolest attitude
    cool = P.with_(radiator_side_m=0.15, internal_heat_w=q_star - 0.05)
    th1, th2 = thresholds(cool)
    assert 0.0 < th1 < 0.35 and 2 * math.pi - 0.35 < th2 < 2 * math.pi
    opened, _ = decide(law_config_for(cool), np.ones_like(attitudes, dtype=bool), np.zeros_like(attitudes, dtype=bool),
                       attitudes, np.full_like(attitudes, P.temp_max_k))
    assert 0 < opened.sum() < 40
    # never too hot: open everywhere
    cold = P.with_(ground_temp_k=100.0)
    assert thresholds(cold) == (math.pi, math.pi)
    assert bool(law_config_for(cold).closed_band_empty) and not bool(law_config_for(cold).closed_band_full)


def test_the_paper_law_tmax_is_monotonic_in_q_r():
    # before the fix (0, 0) meant "closed" to thresholds() and "open everywhere" to the law: at
    # L_E 0.15 m T_max fell from 114.1 to 111.7 degC from 9 to 10 W
    q = np.linspace(0.0, 10.0, 21)
    p = P.with_(radiator_side_m=np.full_like(q, 0.15), internal_heat_w=q)
    t_max = run_history(p, 'deployment', dt_s=10.0).figures(p)['t_max_c']
    assert np.all(np.diff(t_max) >= 0.0), t_max
    # at 10 W the open face is too hot even facing space: closed all 3 h, Q_R t / C = 108 K
    assert t_max[-1] == pytest.approx(30.0 + 10.0 * 3 * 3600 / P.heat_capacity_j_per_k, abs=1e-6)


# ---------------------------------------------------------------- the thermostat (beyond the paper)
def test_the_thermostat_is_never_hotter_than_passive_or_paper_and_keeps_more_designs_in_range():
    from deprover_sim.thermal.history import MAP_LE_M, MAP_QR_W
    grid = P.with_(radiator_side_m=MAP_LE_M[:, None], internal_heat_w=MAP_QR_W[None, :])
    figs = {m: run_history(grid, m).figures(grid) for m in ('passive', 'deployment', 'thermostat')}
    t_max = {m: np.asarray(f['t_max_c']) for m, f in figs.items()}
    assert np.max(t_max['thermostat'] - t_max['passive']) <= 0.5
    assert np.max(t_max['thermostat'] - t_max['deployment']) <= 0.5
    in_range = {m: int(((f['t_max_c'] <= 60.0) & (f['t_min_c'] >= -30.0)).sum()) for m, f in figs.items()}
    assert in_range['thermostat'] > in_range['deployment'] > in_range['passive'], in_range
    # where every attitude is too hot for the paper law (closed everywhere: 138 degC at L_E 0.1 m,
    # 10 W) the thermostat still opens wherever the face sheds heat
    assert t_max['deployment'][0, -1] == pytest.approx(138.0, abs=1e-6)
    assert t_max['thermostat'][0, -1] < 120.0


def test_a_small_radiator_for_a_day_the_thermostat_beats_the_paper_law_and_the_passive_rover():
    # the case: L_E 0.1 m, Q_R 4 W, 24 h: the paper law holds the lid closed while the
    # rover cooks (238 degC), the passive rover 116 degC
    p = P.with_(radiator_side_m=0.1)
    t = {m: run_history(p, m, duration_s=24 * 3600.0, dt_s=4.0).figures(p)['t_max_c'] for m in
         ('passive', 'deployment', 'thermostat')}
    assert t['deployment'] > 230.0 and 110.0 < t['passive'] < 120.0
    assert t['thermostat'] <= t['passive'] + 0.5


def test_the_thermostat_opens_only_where_opening_cools():
    from deprover_control.thermal_law import thermostat_decide
    from deprover_sim.thermal.history import thermostat_config_for
    from deprover_sim.thermal.model import STEFAN_BOLTZMANN
    cfg = thermostat_config_for(P)
    theta = np.linspace(0.0, 2 * math.pi, 721)
    for temp_c in (-10.0, 20.0, 50.0, 90.0):
        temp = temp_c + 273.15
        opened, _ = thermostat_decide(cfg, np.ones_like(theta, dtype=bool), np.zeros_like(theta, dtype=bool), theta,
                                      np.full_like(theta, temp))
        net = absorbed_heat_w(P, theta) - P.osr_emissivity * STEFAN_BOLTZMANN * P.area_m2 * temp ** 4
        assert np.array_equal(opened, net < 0.0), temp_c
    cold, hold = thermostat_decide(cfg, True, False, 0.0, P.temp_min_k + 9.0)
    assert (cold, hold) == (False, True), 'the cold guard closes it'


@pytest.mark.parametrize('direction', [1.0, -1.0])
@pytest.mark.parametrize('is_open', [True, False])
def test_switch_distance_is_where_stepping_the_law_first_changes(direction, is_open):
    # closed turning forward it reopens at Th2 + h, back at Th1 - h; open it closes at Th1 / Th2
    cfg = LawConfig(math.radians(70), math.radians(290), hysteresis_rad=math.radians(3))
    start = math.radians(180.0 if not is_open else 0.0)
    d = switch_distance(cfg, is_open, start, direction)
    step = math.radians(0.01)
    state, cold, k = is_open, False, 0
    while state == is_open:
        k += 1
        state, cold = decide(cfg, state, cold, start + direction * k * step, 300.0)
    assert (k - 1) * step <= d < k * step + 1e-12
    want = {(True, 1.0): 70.0, (True, -1.0): 70.0, (False, 1.0): 113.0, (False, -1.0): 113.0}[(is_open, direction)]
    assert math.degrees(d) == pytest.approx(want, abs=1e-9)


def test_a_band_whose_hysteresis_covers_the_turn_never_reopens():
    # Th1 = 1 deg, Th2 = 359 deg, h = 3 deg: the wider band (-2, 362) deg is the whole turn
    cfg = LawConfig(math.radians(1), math.radians(359), hysteresis_rad=math.radians(3))
    for deg in (0.0, 0.5, 90.0, 180.0, 358.0, 359.5):
        assert decide(cfg, False, False, math.radians(deg), 300.0)[0] is False, deg
    assert switch_distance(cfg, False, 0.0, 1.0) == math.inf
    assert decide(cfg, True, False, math.radians(0.5), 300.0)[0] is True, 'open stays open outside the band'

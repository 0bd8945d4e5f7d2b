"""Hop dynamics (paper section 4-5): conservation laws, closed-form limits, cross-checks, trends."""
from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pytest

from deprover_sim.hop.contact import GroundContact
from deprover_sim.hop.geometry import STANDARD_GRAVITY_MPS2, prototype_rover, rover_with_aspect, uniform_rover
from deprover_sim.hop.integrator import Tolerances, integrate
from deprover_sim.hop.motor import DCMotor
from deprover_sim.hop.multibody import ContactModes, TwoBodyModel
from deprover_sim.hop.dynamics import ContactDynamics
from deprover_sim.hop.simulation import initial_state, nominal_config, rigid_flight, simulate_hop
from deprover_sim.hop.studies import EXPERIMENTS, MOTOR_MODELS, experiment_config

REPO = Path(__file__).resolve().parents[1]
G0 = STANDARD_GRAVITY_MPS2


@pytest.fixture(scope='module')
def nominal():
    """The Table 2 hop (deploy A, T = 1e-3 N m), to the first touchdown, DAE and reduced."""
    geo = uniform_rover()
    return {f: simulate_hop(nominal_config(geo, 1e-3, to_rest=False, formulation=f)) for f in ('dae', 'reduced')}


def _free_flight(model: TwoBodyModel, law, t_end: float, y0: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
    modes = ContactModes.initial()
    states = []
    tol = Tolerances(rtol=1e-11, atol=1e-13, h_max_s=0.01)
    res = integrate(lambda t, y: model.dae_rhs(t, y, modes, law), 0.0, y0, t_end, tol,
                    on_step=lambda t, y: states.append(y.copy()))
    return res.y, states


def _lifted_rover(model: TwoBodyModel) -> np.ndarray:
    y = initial_state(model, 'A')
    y[1] += 10.0  # far above the ground: no contact
    y[4] += 10.0
    y[6:12] = [0.01, -0.02, 0.3, 0.01, -0.02, 0.3]  # a rigid motion (hinge rate 0)
    # make the velocities consistent with the hinge (rigid rotation about the origin of B)
    w = 0.3
    for k in (0, 3):
        y[6 + k] = 0.01 - w * (y[k + 1] - y[4])
        y[6 + k + 1] = -0.02 + w * (y[k] - y[3])
    return y


def test_free_flight_conserves_momentum_under_the_internal_motor_torque():
    # No gravity, no contact; a time-varying hinge torque is internal, so p and L stay constant.
    model = TwoBodyModel(uniform_rover(), GroundContact(), gravity_mps2=0.0)
    y0 = _lifted_rover(model)
    law = lambda t, th, thd: 2e-3 * math.sin(3.0 * t) + 1e-3  # noqa: E731
    y1, states = _free_flight(model, law, 5.0, y0)
    p0, p1 = np.array(model.momentum(y0)), np.array(model.momentum(y1))
    # tolerance: integration at rtol 1e-11 over 5 s; momenta are ~1e-2 SI
    assert np.allclose(p1, p0, rtol=0, atol=1e-12 + 1e-9 * np.abs(p0).max())
    assert abs(math.degrees(model.hinge(y1)[0])) > 10.0, 'the torque really moved the hinge'
    drift = max(math.hypot(*model.constraint(s[:6])) for s in states)
    assert drift < 1e-9, f'hinge constraint drift {drift:.3g} m'


def test_free_flight_energy_change_equals_motor_work():
    model = TwoBodyModel(uniform_rover(), GroundContact(), gravity_mps2=0.0)
    y = _lifted_rover(model)
    law = lambda t, th, thd: 1e-3  # noqa: E731  constant torque: work = T * delta theta
    th0 = model.hinge(y)[0]
    y1, _ = _free_flight(model, law, 2.0, y)
    work = 1e-3 * (model.hinge(y1)[0] - th0)
    de = model.kinetic_energy(y1) - model.kinetic_energy(y)
    assert de == pytest.approx(work, rel=1e-7)


def test_augmented_eq6_solve_equals_the_schur_complement():
    model = TwoBodyModel(uniform_rover(), GroundContact(), 1e-3, reflected_inertia_kgm2=3e-4)
    rng = np.random.default_rng(1)
    q = [0.01, 0.1, -0.4, 0.0, 0.05, 0.2]
    v = list(rng.normal(size=6) * 0.1)
    f = list(rng.normal(size=6) * 1e-3)
    a1, l1 = model.dae_accelerations(q, v, f)
    a2, l2 = model.dae_accelerations(q, v, f, augmented=True)
    assert np.allclose(a1, a2, rtol=1e-10, atol=1e-14) and np.allclose(l1, l2, rtol=1e-10, atol=1e-16)


def test_forces_and_rates_are_ground_forces_and_dae_rhs_from_one_evaluation():
    # the plant's truth takes both from one force evaluation: the same numbers, to the bit
    from deprover_sim.hop.multibody import ContactMode
    model = TwoBodyModel(uniform_rover(), GroundContact(), 1e-3, reflected_inertia_kgm2=3e-4)
    rng = np.random.default_rng(2)
    for k in range(50):
        y = np.concatenate([[0.0, 0.002, 0.1, 0.02, 0.03, 0.3], rng.normal(size=6) * 0.01, rng.normal(size=8) * 1e-5])
        y[1] -= 0.06 * (k % 3)                    # some corners below the ground
        modes = ContactModes([ContactMode((k + i) % 3) for i in range(8)], [(-1.0) ** i for i in range(8)])
        law = lambda t, th, thd: 1e-3 - 1e-4 * thd
        forces, tau, dy = model.forces_and_rates(0.5, y, modes, law)
        assert (forces, tau) == model.ground_forces(0.5, y, modes, law)
        assert np.array_equal(np.array(dy), model.dae_rhs(0.5, y, modes, law))
        assert any(f != (0.0, 0.0) for f in forces) or k % 3 == 0


@pytest.mark.parametrize('deploy', ['A', 'B'])
def test_resting_rover_sinks_by_weight_over_stiffness_times_corners(deploy):
    # 1 G so the sink (0.59 mm) dwarfs the integration tolerance; two corners carry the weight in 2D.
    geo = uniform_rover()
    contact = GroundContact()
    model = TwoBodyModel(geo, contact, gravity_mps2=G0)
    y = initial_state(model, deploy)
    lift = (geo.total_mass_kg * 1e-4) / (2 * contact.stiffness_n_per_m)  # start above the static sink
    y[[1, 4]] += lift + 2e-4
    dyn = ContactDynamics(model, lambda t, th, thd: 0.0)
    res = dyn.integrate(0.0, y, 3.0)
    sinks = [-z for z in model.corner_heights(res.y) if z < 0]
    assert len(sinks) == 2
    # the mean over the corners in contact is exact by force balance, even where (deploy B)
    # the body on top tilts a little on the hinge stop and loads one corner more
    expected = geo.total_mass_kg * G0 / (contact.stiffness_n_per_m * len(sinks))
    assert np.mean(sinks) == pytest.approx(expected, rel=1e-4)


def test_dae_and_reduced_formulations_agree_on_the_nominal_hop(nominal):
    dae, red = nominal['dae'], nominal['reduced']
    assert dae.hopped and red.hopped
    assert red.speed_mps == pytest.approx(dae.speed_mps, rel=0.01)
    assert abs(red.hop_angle_deg - dae.hop_angle_deg) < 0.5


@pytest.mark.parametrize('rtol', [5e-7, 2.5e-7])
def test_changing_the_tolerance_changes_the_hop_by_less_than_one_percent(nominal, rtol):
    ref = nominal['dae']  # default rtol 1e-6; halved and quartered here
    r = simulate_hop(nominal_config(uniform_rover(), 1e-3, to_rest=False, rtol=rtol))
    assert r.speed_mps == pytest.approx(ref.speed_mps, rel=0.01)
    assert r.hop_angle_deg == pytest.approx(ref.hop_angle_deg, rel=0.01)
    assert r.flight_time_s == pytest.approx(ref.flight_time_s, rel=0.01)


def test_nominal_hop_has_the_papers_shape(nominal):
    r = nominal['dae']
    # upward and toward the hinge, lifting off mid-swing; flight of tens of seconds at 1e-4 G
    assert r.vz_mps > 0 and r.vx_mps > 0
    assert 1.0 < r.liftoff_time_s < 5.0
    assert 60.0 < r.hinge_at_liftoff_deg < 180.0
    # ballistic: flight time ~ 2 vz / g within the corner geometry (a few cm of height)
    g = 1e-4 * G0
    assert r.flight_time_s == pytest.approx(2 * r.vz_mps / g, rel=0.15)
    assert r.distance_m == pytest.approx(r.vx_mps * r.flight_time_s, rel=1e-6)


def test_closed_form_flight_matches_numerical_flight():
    model = TwoBodyModel(uniform_rover(), GroundContact(), 1e-4 * G0)
    y = _lifted_rover(model)
    y[[1, 4]] -= 9.9  # 10 cm up, spinning, hinge rigid
    t_cf, y_cf = rigid_flight(model, 0.0, y)
    held = lambda t, th, thd: -(th - model.hinge(y)[0]) * 10.0 - thd * 1.0  # noqa: E731
    dyn = ContactDynamics(model, held)
    res = dyn.integrate(0.0, y, 1e4, h0=1e-3, extra_guards=lambda t, yy, pen, zmin: np.array([zmin]),
                        on_extra_event=lambda t, yy, trig: 'touchdown')
    assert res.reason == 'touchdown'
    assert res.t == pytest.approx(t_cf, rel=1e-5)
    assert model.com(res.y)[0] == pytest.approx(model.com(y_cf)[0], abs=1e-7)


def test_no_hop_when_the_torque_cannot_lift_the_lid():
    # Below m_A g r / 2 the lid stays on the body (the closed stop holds it): no motion, no hop.
    geo = uniform_rover()
    g = 1e-4 * G0
    lid_lift = geo.mass_a_kg * g * geo.width_m / 2
    r = simulate_hop(nominal_config(geo, 0.7 * lid_lift, to_rest=False))
    assert not r.hopped and not r.lifted_off


def test_hop_speed_rises_close_to_sqrt_torque_in_the_mid_range():
    geo = uniform_rover()
    speeds = [simulate_hop(nominal_config(geo, t, to_rest=False)).speed_mps for t in (1e-3, 1e-2)]
    exponent = math.log(speeds[1] / speeds[0]) / math.log(10.0)
    assert 0.45 < exponent < 0.6


def test_hop_angle_settles_to_a_nearly_constant_value_at_large_torque():
    geo = uniform_rover()
    angles = [simulate_hop(nominal_config(geo, t, to_rest=False)).hop_angle_deg for t in (3e-3, 1e-2, 3e-2, 1e-1)]
    assert max(angles) - min(angles) < 0.6
    low = simulate_hop(nominal_config(geo, 1e-4, to_rest=False)).hop_angle_deg
    assert low > max(angles) + 5.0, 'at small torque the hop is steeper'


def test_flat_rover_hops_faster_than_tall_rover():
    flat = simulate_hop(nominal_config(rover_with_aspect(0.5), 1e-3, to_rest=False))
    tall = simulate_hop(nominal_config(rover_with_aspect(2.0), 1e-3, to_rest=False))
    assert flat.speed_mps > 1.2 * tall.speed_mps


def test_larger_deployment_ratio_hops_faster():
    small = simulate_hop(nominal_config(uniform_rover(ratio_h=0.2), 1e-3, to_rest=False))
    large = simulate_hop(nominal_config(uniform_rover(ratio_h=0.6), 1e-3, to_rest=False))
    assert large.speed_mps > 1.2 * small.speed_mps


@pytest.fixture(scope='module')
def experiments():
    return {e.number: simulate_hop(experiment_config(e, MOTOR_MODELS['dc'][0])) for e in EXPERIMENTS}


def test_experiment_deploying_b_gives_larger_speed_and_angle_than_deploying_a(experiments):
    a, b = experiments[1], experiments[2]
    assert b.speed_mps > 2.0 * a.speed_mps
    assert b.hop_angle_deg > a.hop_angle_deg + 5.0


def test_experiment_60_deg_command_gives_larger_speed_than_20_deg(experiments):
    assert experiments[3].speed_mps > 1.5 * experiments[2].speed_mps


def test_motor_models_bracket_the_measured_speeds():
    # torque-only (no speed limit) above, DC with back-EMF below, for every experiment
    for e in EXPERIMENTS:
        meas = math.hypot(e.vhx_mps, e.vhz_mps)
        upper = simulate_hop(experiment_config(e, MOTOR_MODELS['torque'][0])).speed_mps
        lower = simulate_hop(experiment_config(e, MOTOR_MODELS['dc-lossy'][0])).speed_mps
        assert lower < meas < upper


def test_dc_motor_hits_data_sheet_stall_and_no_load_points():
    m = DCMotor()
    assert m.hinge_torque(1.0, 0.0) == pytest.approx(4.86e-3 * 275, rel=1e-12)
    w0 = 6300 * 2 * math.pi / 60 / 275
    assert m.hinge_torque(1.0, w0) == pytest.approx(0.0, abs=1e-12)
    assert m.hinge_torque(0.5, 0.0) == pytest.approx(0.5 * 4.86e-3 * 275, rel=1e-12)
    assert m.hinge_torque(2.0, 0.0) == m.hinge_torque(1.0, 0.0), 'duty saturates at 1'


def test_prototype_matches_table3():
    p = prototype_rover()
    assert (p.mass_a_kg, p.mass_b_kg, p.inertia_a_kgm2, p.inertia_b_kgm2) == (0.140, 0.660, 2.1e-4, 9.6e-4)


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(REPO / 'scripts/deprover'), *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize('args, message', [
    (['--mass', '-1'], 'mass = -1.0 kg is outside the allowed range [0.001, 10000]'),
    (['--mass', '1e30'], 'mass = 1e+30 kg is outside the allowed range [0.001, 10000]'),
    (['--torque', '-0.1'], 'torque = -0.1 N m is outside the allowed range [0, 100)'),
    (['--ratio-h', '1.2'], 'ratio_h = 1.2 is outside the allowed range [0.005, 0.98]'),
    (['--ratio-h', '0.999'], 'ratio_h = 0.999 is outside the allowed range [0.005, 0.98]'),
    (['--ratio-h', '1e-9'], 'ratio_h = 1e-09 is outside the allowed range [0.005, 0.98]'),
    (['--ratio-h', 'nan'], 'ratio_h = nan is outside the allowed range [0.005, 0.98]'),
    (['--gravity-g', '0'], 'gravity_g = 0.0 g0 is outside the allowed range [1e-08, 100]'),
    (['--gravity-g', '1e-12'], 'gravity_g = 1e-12 g0 is outside the allowed range [1e-08, 100]'),
])
def test_hop_command_rejects_non_physical_parameters(args, message):
    out = _cli('hop', *args)
    assert out.returncode == 2
    assert message in out.stderr
    assert 'Traceback' not in out.stderr


def test_hop_command_prints_the_json_keys(tmp_path):
    import json
    png = tmp_path / 'hop.png'
    out = _cli('hop', '--json', '--first-touchdown', '--plot', str(png))
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    for key in ('liftoff_time_s', 'vx_mps', 'vz_mps', 'speed_mps', 'hop_angle_deg', 'flight_time_s', 'distance_m'):
        assert isinstance(data[key], float)
    assert data['speed_mps'] == pytest.approx(math.hypot(data['vx_mps'], data['vz_mps']), rel=1e-12)
    assert png.stat().st_size > 10_000


def test_sweep_ratio_h_command_writes_table_and_plot(tmp_path):
    import json
    png = tmp_path / 'ratio.png'
    out = _cli('sweep', 'ratio-h', '--points', '3', '--json', '--plot', str(png))
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    ratios = [p['ratio_h'] for p in data['points']]
    assert ratios == pytest.approx([0.1, 0.5, 0.9])
    speeds = [p['speed_mps'] for p in data['points']]
    assert speeds[0] < speeds[1] < speeds[2], 'a larger deployment ratio hops faster (Fig. 15)'
    assert png.stat().st_size > 10_000


def test_experiment_command_reports_measured_simulated_and_ratio():
    import json
    out = _cli('experiment', '2', '--json')
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    (e,) = data['experiments']
    assert e['measured'] == {'hop_angle_deg': 17.6, 'vhx_mps': 41.6e-3, 'vhz_mps': 131e-3}
    for model in e['models'].values():
        sim, ratio = model['simulated'], model['ratio_sim_over_experiment']
        assert ratio['vhz_mps'] == pytest.approx(sim['vhz_mps'] / 131e-3, rel=1e-9)
    assert set(e['models']) == {'dc', 'dc-lossy', 'torque', 'calibrated'}


def test_bench_json_reports_the_hop_figures():
    import json
    out = _cli('bench', '--only', 'hop', '--repeat', '1', '--json')
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data['hop_wall_s'] > 0 and data['torque_sweep_wall_s'] > 0 and data['hop_rhs_evals'] > 100


@pytest.mark.parametrize('args, message', [
    (['hop', '--torque', '-1e-3'], 'torque = -0.001 N m is outside the allowed range [0, 100)'),
    (['sweep', 'torque', '--workers', '0'], 'workers = 0 is outside the allowed range [1, 64]'),
    (['experiment', '--workers=-1'], 'workers = -1 is outside the allowed range [1, 64]'),
    (['manoeuvres', '--workers', '100'], 'workers = 100 is outside the allowed range [1, 64]'),
    (['sweep', 'aspect', '--body-radius', '-1'], 'body_radius = -1.0 m is outside the allowed range (0, inf)'),
    (['bench', '--repeat', '0'], 'repeat = 0 is outside the allowed range [1, 100]'),
    (['thermal', '--model', 'foo'], "argument --model: invalid choice: 'foo' (choose from 'passive', 'deployment', "),
    (['hop', '--torque'], 'argument --torque: expected one argument'),
])
def test_commands_refuse_out_of_range_options_in_one_line(args, message):
    # a negative number in exponent form is a value, not an option (`--torque -1e-3`)
    out = _cli(*args)
    assert out.returncode == 2, out.stderr
    assert message in out.stderr and out.stderr.count('\n') == 1, out.stderr



@pytest.mark.parametrize('args', [['--ratio-h', '0.005'], ['--ratio-h', '0.98'], ['--mass', '1e4'],
                                  ['--gravity-g', '100'], ['--width', '1e-4']])
def test_the_ends_of_the_stated_hop_ranges_give_an_answer(args):
    # measured: 0.7-5 s each (the slowest in-range ends, 1 g and 1e-8 g0, take 11 and 3.4 s)
    out = _cli('hop', '--json', *args)
    assert out.returncode == 0, out.stderr
    import json
    assert isinstance(json.loads(out.stdout)['hopped'], bool)

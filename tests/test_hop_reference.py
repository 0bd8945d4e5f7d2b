"""Hop dynamics: pinned reference values of the code path that runs, and closed-form checks of
the parts a reference value alone would not pin down (fast-path algebra, constraint drift,
kinetic and static friction, the integrator's error control and event location).

Reference values and their tolerances come from a convergence study (this file's REF table):
every case was run at rtol = 1e-6 (the default, what every study and node uses), 1e-7 and
1e-8. The reference is the 1e-6 value; the tolerance is TOL_FACTOR times the largest change
seen when tightening 1e-6 -> 1e-7 -> 1e-8 (the integration error of the default), so a
refactor that only reorders floating-point work passes and a change of the physics or of the
numerics does not. Each run has a right-hand-side budget, so a broken error control or event
location fails in seconds with a message instead of crawling into a timeout.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from deprover_sim.hop.contact import ContactMode, GroundContact, corner_force
from deprover_sim.hop.dynamics import ContactDynamics
from deprover_sim.hop.geometry import STANDARD_GRAVITY_MPS2, uniform_rover
from deprover_sim.hop.integrator import Stats, Tolerances, integrate
from deprover_sim.hop.multibody import ContactModes, TwoBodyModel
from deprover_sim.hop.simulation import HopSimulation, initial_state, nominal_config
from deprover_sim.hop.studies import EXPERIMENTS, MOTOR_MODELS, experiment_config

G0 = STANDARD_GRAVITY_MPS2
TOL_FACTOR = 4.0
RHS_BUDGET_FACTOR = 4.0     # a run may use this many times the rhs evaluations it needs at rtol 1e-6

# ------------------------------------------------------------------------------ reference table
# (value at rtol 1e-6, 1e-7, 1e-8) per quantity [SI: m/s, deg, s, rad/s, m], measured on this
# code (Dormand-Prince 5(4), h0 1e-4 s, atol 1e-3 rtol on positions and 1e-2 rtol on rates).
REF = {
    # Table 2 rover, T = 1e-3 N m, deploy A, 1e-4 G, to rest: the nominal hop (docs/hop.md)
    'nominal': dict(
        speed_mps=(0.02288158117, 0.022882290804, 0.022882352814),              # 22.88 mm/s, change 7.1e-7
        hop_angle_deg=(3.8426797363, 3.8422021414, 3.8421881886),              # change 4.8e-4 deg
        liftoff_time_s=(2.0416570091, 2.0412476985, 2.0412055266),             # change 4.1e-4 s
        vx_mps=(0.00153345827, 0.0015333155187, 0.0015333141141),
        vz_mps=(0.022830139346, 0.022830860167, 0.022830922411),
        spin_radps=(0.55875770259, 0.55820558899, 0.55814886548),              # change 5.5e-4 rad/s
        hinge_at_liftoff_deg=(113.39928997, 113.33799027, 113.33168249),       # change 0.061 deg
        flight_time_s=(44.025286388, 44.025842237, 44.025882186),              # change 5.6e-4 s
        distance_m=(0.067510939503, 0.067505507126, 0.067505506541),           # change 5.4e-6 m
    ),
    # torque sweep points (Fig. 11-12), first touchdown only
    'torque_1e-4': dict(
        speed_mps=(0.0051997319847, 0.0052002713041, 0.0052007173723),         # 5.20 mm/s, change 5.4e-7
        hop_angle_deg=(14.971221737, 14.969857016, 14.968508680),              # change 1.3e-3 deg
        liftoff_time_s=(7.1098079360, 7.1091810779, 7.1087152042),
        flight_time_s=(6.7253177716, 6.7262526111, 6.7266815384),
        distance_m=(0.0090338960226, 0.0090352840260, 0.0090358399478),
    ),
    'torque_1e-2': dict(
        speed_mps=(0.074534518047, 0.074533468791, 0.074533854494),            # 74.53 mm/s, change 1.0e-6
        hop_angle_deg=(3.0167966272, 3.0171242874, 3.0169885265),              # change 3.3e-4 deg
        liftoff_time_s=(0.64465672696, 0.64469484975, 0.64468278806),
        flight_time_s=(151.68544843, 151.68523741, 151.68532496),
        distance_m=(0.59500974893, 0.59506510944, 0.59504178085),
    ),
    # ratio_h sweep point (Fig. 15-16)
    'ratio_h_0.5': dict(
        speed_mps=(0.030589671095, 0.03058989554, 0.030590076156),             # 30.59 mm/s, change 2.2e-7
        hop_angle_deg=(14.9717609, 14.971618972, 14.971483985),
        liftoff_time_s=(3.2461548773, 3.2459468058, 3.2458143065),
        flight_time_s=(60.858525386, 60.858689541, 60.858739975),
        distance_m=(0.48094214298, 0.48094251406, 0.48094151514),
    ),
    # the reversed deployment: A on the ground, B swings (docs/hop.md: 35.0 mm/s at 22.4 deg)
    'deploy_B': dict(
        speed_mps=(0.035033991365, 0.035034191233, 0.035034247947),            # change 2.0e-7
        hop_angle_deg=(22.372151007, 22.372026322, 22.371979588),
        liftoff_time_s=(4.3851255704, 4.3848986777, 4.3848465395),
        spin_radps=(-1.0341238279, -1.0339114048, -1.0338623192),
        flight_time_s=(67.666192169, 67.666461872, 67.666488218),
        distance_m=(0.90230641465, 0.90231038808, 0.90231041199),
    ),
    # drop-tower experiment 1 (Table 4: deploy A, servo to 20 deg, 1e-3 G, 2.5 s), DC motor model
    'experiment_1_dc': dict(
        speed_mps=(0.0063522019401, 0.0063522344369, 0.0063522330452),         # 6.35 mm/s, change 3.2e-8
        hop_angle_deg=(-0.089555620295, -0.089389092284, -0.089321981354),     # change 1.7e-4 deg
        liftoff_time_s=(0.025807566647, 0.025808695368, 0.025808958421),       # change 1.1e-6 s
        vz_mps=(0.0063521941806, 0.0063522267062, 0.0063522253261),
        hinge_at_liftoff_deg=(0.73542425834, 0.73545744623, 0.7354651911),
        flight_time_s=(0.17751188841, 0.17749329665, 0.17748836714),
        end_hinge_deg=(19.557936768, 19.557936762, 19.557936762),              # servo end point at 2.5 s
        end_com_x_m=(0.00036411278487, 0.00036411618873, 0.00036411809958),   # touchdown slip resolved
    ),
}
# rhs evaluations at rtol 1e-6 (the budget is RHS_BUDGET_FACTOR times this)
RHS_EVALS = {'nominal': 13784, 'torque_1e-4': 7878, 'torque_1e-2': 2403, 'ratio_h_0.5': 4581,
             'deploy_B': 10413, 'experiment_1_dc': 7201}


def _config(name: str, rtol: float = 1e-6):
    geo = uniform_rover()
    if name == 'nominal':
        return nominal_config(geo, 1e-3, rtol=rtol, to_rest=True)
    if name == 'torque_1e-4':
        return nominal_config(geo, 1e-4, rtol=rtol, to_rest=False)
    if name == 'torque_1e-2':
        return nominal_config(geo, 1e-2, rtol=rtol, to_rest=False)
    if name == 'ratio_h_0.5':
        return nominal_config(uniform_rover(ratio_h=0.5), 1e-3, rtol=rtol, to_rest=False)
    if name == 'deploy_B':
        return nominal_config(geo, 1e-3, rtol=rtol, to_rest=False, deploy='B')
    if name == 'experiment_1_dc':
        return dataclasses.replace(experiment_config(EXPERIMENTS[0], MOTOR_MODELS['dc'][0]), rtol=rtol)
    raise KeyError(name)


class RhsBudgetExceeded(AssertionError):
    pass


class ProbedHop(HopSimulation):
    """The hop simulation as the studies run it, plus: a budget on right-hand-side evaluations
    (fail fast instead of crawling), the largest hinge-constraint violation |C(q)| over the
    accepted steps, and the last state."""

    def __init__(self, cfg, budget: int) -> None:
        super().__init__(cfg)
        self.max_drift_m = 0.0
        self.last: tuple[float, np.ndarray] | None = None
        rhs, calls = self.dyn.rhs, [0]

        def counted(t, y):
            calls[0] += 1
            if calls[0] > budget:
                raise RhsBudgetExceeded(
                    f'{cfg.deploy}-deploy hop needed more than {budget} right-hand-side evaluations by t = {t:.6g} s '
                    f'(budget {RHS_BUDGET_FACTOR:g} x the reference run): it takes another course than the '
                    f'reference (physics changed) or the error control / event location is broken')
            return rhs(t, y)
        self.dyn.rhs = counted

    def on_step(self, t, y):
        yf = self.dyn.full(y)
        self.max_drift_m = max(self.max_drift_m, math.hypot(*self.model.constraint(yf[:6].tolist())))
        self.last = (t, yf.copy())
        return super().on_step(t, y)


def probed_run(name: str, rtol: float = 1e-6, budget_factor: float = RHS_BUDGET_FACTOR):
    sim = ProbedHop(_config(name, rtol), int(budget_factor * RHS_EVALS[name] * (1e-6 / rtol) ** 0.2))
    res = sim.run()
    return sim, res


def _quantity(sim: ProbedHop, res, key: str) -> float:
    if key == 'end_hinge_deg':
        return math.degrees(float(sim.model.hinge(sim.last[1])[0]))
    if key == 'end_com_x_m':
        return sim.side * sim.model.com(sim.last[1])[0]
    return float(getattr(res, key))


class _Runs(dict):
    """REF case -> (simulation, result) at the default rtol, each run once when first asked
    for; a run that fails (budget, SimulationError) fails the tests of that case only."""

    def __missing__(self, name):
        try:
            value = probed_run(name)
        except Exception as exc:  # noqa: BLE001  (re-raised for every test of the case)
            value = exc
        self[name] = value
        return value

    def __getitem__(self, name):
        value = super().__getitem__(name)
        if isinstance(value, Exception):
            raise value
        return value


@pytest.fixture(scope='module')
def runs():
    """Every REF case once at the default rtol (about 2 s in all)."""
    return _Runs()


@pytest.mark.parametrize('case, key', [(c, k) for c, q in REF.items() for k in q])
def test_reference_value_at_the_default_tolerance(runs, case, key):
    sim, res = runs[case]
    assert res.hopped, f'{case}: no hop'
    v6, v7, v8 = REF[case][key]
    tol = TOL_FACTOR * max(abs(v6 - v7), abs(v7 - v8), 1e-9 * abs(v6))
    got = _quantity(sim, res, key)
    assert abs(got - v6) <= tol, (f'{case}.{key} = {got!r}, reference {v6!r} +- {tol:.3g} '
                                  f'({TOL_FACTOR:g} x the change rtol 1e-6 -> 1e-7 -> 1e-8: {v6!r}, {v7!r}, {v8!r})')


def test_nominal_hop_comes_to_rest_within_its_bounce_band(runs):
    # After the first touchdown (46.07 s) the rover bounces; whether a nearly grazing corner
    # impact ends in a slip or not is decided at the microsecond level, so the bounce sequence
    # branches and which branch a run takes does not converge with rtol (an ill-conditioned
    # outcome, not an integration error). Measured (scripts/hop_reference_table.py):
    #   rtol   2e-6  1e-6  5e-7  2e-7  1e-7  5e-8  2e-8  1e-8  1e-9  1e-10  3e-11
    #   bounce 5     6     7     6     7     5     5     7     5     5      7
    #   rest   69.49 67.61 78.65 69.17 78.60 69.57 69.59 78.60 69.53 69.53  78.64 mm
    #   at     74.38 74.88 73.63 74.47 73.63 74.35 74.35 73.63 74.36 74.36  73.68 s
    # The run must land on one of these measured branches, (bounces, rest x [mm], rest time [s]),
    # to 0.3 mm and 0.1 s. Static friction in the slip branch of the contact law (mu instead of
    # mu') puts the rest at 52 mm; a rover that never sticks again (the slip -> stick rule
    # broken) never comes to rest.
    branches = [(5, 69.53, 74.36), (6, 67.61, 74.88), (6, 69.17, 74.47), (7, 78.62, 73.64)]
    sim, res = runs['nominal']
    assert math.isfinite(res.rest_time_s), 'the nominal hop comes to rest'
    got = (res.bounces, res.rest_x_m * 1e3, res.rest_time_s)
    assert any(got[0] == b and abs(got[1] - x) <= 0.3 and abs(got[2] - t) <= 0.1 for b, x, t in branches), \
        f'{got[0]} bounces, rest at {got[1]:.2f} mm, {got[2]:.2f} s: none of the measured branches {branches}'


def test_converged_nominal_hop_at_rtol_1e_9():
    # The tolerance-converged lift-off, pinned much tighter than at the default rtol. Values at
    # rtol 1e-9 / 1e-10 / 3e-11: speed 0.0228823507867 / 0.0228823504737 / 0.0228823504505 m/s,
    # angle 3.84218878 / 3.84218908 / 3.84218911 deg, lift-off 2.0412067 / 2.04120686 /
    # 2.04120687 s; tolerances 4x the largest change, at least 1.5e-9 m/s, 1.5e-6 deg, 1e-6 s.
    sim, res = probed_run('nominal', rtol=1e-9)
    assert res.speed_mps == pytest.approx(0.0228823507867, abs=1.5e-9)
    assert res.hop_angle_deg == pytest.approx(3.84218878, abs=1.5e-6)
    assert res.liftoff_time_s == pytest.approx(2.0412067, abs=1e-6)
    assert 5 <= res.bounces <= 7


# ------------------------------------------------------------------------------ fast path = eq. (6)
def test_integrated_fast_path_equals_the_augmented_eq6_solve_off_the_constraint():
    # The integrated path is dae_rhs -> _fast_accelerations; compare it with the 8x8 solve of
    # eq. (6) at states that violate the hinge constraint and its rate, so the Baumgarte terms
    # -2 alpha Cd - beta^2 C are large (C ~ 1 mm: beta^2 C = 0.4 m/s^2 >> the 1e-3 m/s^2 of
    # gravity and contact forces): dropping either term moves them by >> the 1e-10 relative bound.
    model = TwoBodyModel(uniform_rover(), GroundContact(), 1e-4 * G0, reflected_inertia_kgm2=3e-4)
    no_baumgarte = TwoBodyModel(uniform_rover(), GroundContact(), 1e-4 * G0, reflected_inertia_kgm2=3e-4,
                                alpha=0.0, beta=0.0)
    rng = np.random.default_rng(7)
    for _ in range(50):
        q = [rng.normal(0, 0.01), rng.uniform(0.05, 0.2), rng.uniform(-math.pi, math.pi),
             rng.normal(0, 0.01), rng.uniform(0.05, 0.2), rng.uniform(-math.pi, math.pi)]
        v = list(rng.normal(0, 0.3, size=6))
        f = list(rng.normal(0, 1e-2, size=6))
        c, cd = model.constraint(q), model.constraint_rate(q, v)
        assert math.hypot(*c) > 1e-3 and math.hypot(*cd) > 1e-3, 'the state must violate the hinge'
        fast = np.array(model._fast_accelerations(q, v, f))
        ref = np.array(model.dae_accelerations(q, v, f, augmented=True)[0])
        scale = np.abs(ref).max()
        assert np.abs(fast - ref).max() <= 1e-10 * scale, f'fast path differs from eq. (6): {fast} vs {ref}'
        # the test has teeth: without Baumgarte the answer is far off
        free = np.array(no_baumgarte.dae_accelerations(q, v, f, augmented=True)[0])
        assert np.abs(free - ref).max() > 1e-4 * scale
        # and the full rhs integrates exactly this
        y = np.concatenate([q, v, np.zeros(8)])
        y[1] += 1.0
        y[4] += 1.0   # lift it clear of the ground: no contact forces, f = gravity + hinge torque
        rhs = model.dae_rhs(0.0, y, ContactModes.initial(), lambda t, th, thd: 2e-3)
        aug = model.dae_rhs(0.0, y, ContactModes.initial(), lambda t, th, thd: 2e-3, augmented=True)
        assert np.abs(rhs - aug).max() <= 1e-10 * np.abs(aug).max()


def test_hinge_constraint_drift_of_the_integrated_nominal_hop_stays_below_6e_9_m(runs):
    # Default tolerance, the path the studies integrate (HopSimulation -> ContactDynamics ->
    # dae_rhs -> _fast_accelerations), push + flight + 7 bounces. Measured max |C(q)|:
    # 2.1e-9 m (it scales with rtol: 1.0e-9 at 5e-7, 4.3e-9 at 2e-6); bound 6e-9 m (3x).
    # Measured on mutated copies of multibody.py: all Baumgarte terms dropped 1.36e-7 m (65x),
    # the x terms (al2 cd0 + be2 c0) dropped 1.1e-8 m; the z position term alone 5.0e-9 m is
    # left to the exact fast-path test above.
    sim, _ = runs['nominal']
    assert sim.max_drift_m < 6e-9, f'hinge constraint drift {sim.max_drift_m:.3g} m (reference 2.1e-9 m)'
    assert sim.max_drift_m > 0.0


# ------------------------------------------------------------------------------ friction
def _resting_rover(g_mps2: float = 1e-4 * G0):
    model = TwoBodyModel(uniform_rover(), GroundContact(), g_mps2)
    return model, initial_state(model, 'A')


@pytest.mark.parametrize('v0', [1e-3, -1e-3])
def test_sliding_rover_decelerates_at_kinetic_friction_times_gravity(v0):
    # The closed rover sliding on its two bottom corners (no torque): the ground pushes back
    # with mu' F_z per corner and sum F_z = M g, so v(t) = v0 - sign(v0) mu' g t and
    # x(t) = x0 + v0 t - sign(v0) mu' g t^2 / 2 until it stops at t_s = |v0| / (mu' g).
    # Measured: |v - closed form| <= 2.9e-5 |v0| (the rocking transient of the penalty contact
    # in the first ~50 ms; 3e-8 |v0| after it) and |x - closed form| <= 2.3e-7 of the stopping
    # distance; bounds 1e-4. Static friction (mu = 0.5 instead of mu' = 0.4) decelerates 25 %
    # faster: 0.24 |v0| off at 0.95 t_stop.
    g = 1e-4 * G0
    model, y = _resting_rover(g)
    mud = model.contact.mu_dynamic
    y[[6, 9]] = v0                      # both bodies, so the hinge carries no impulse
    dyn = ContactDynamics(model, lambda t, th, thd: 0.0)
    dyn.set_modes_from_heights(y)
    bottom = [i for i, m in enumerate(dyn.modes.mode) if m == ContactMode.STICK]
    assert len(bottom) == 2
    for i in bottom:                    # already sliding: c |v0| = 0.1 N >> mu F_z
        dyn.modes.mode[i] = ContactMode.SLIP
        dyn.modes.slip_dir[i] = math.copysign(1.0, v0)
    t_stop = abs(v0) / (mud * g)
    x0 = model.com(y)[0]
    samples = []
    dyn.integrate(0.0, y, 0.95 * t_stop, on_step=lambda t, yy: samples.append((t, *model.com(yy)[::2])))
    t, x, vx = np.array(samples).T
    sign = math.copysign(1.0, v0)
    v_closed = v0 - sign * mud * g * t
    x_closed = x0 + v0 * t - sign * 0.5 * mud * g * t * t
    assert np.abs(vx - v_closed).max() <= 1e-4 * abs(v0), 'deceleration is not mu_dynamic * g'
    assert np.abs(x - x_closed).max() <= 1e-4 * v0 * v0 / (mud * g)
    assert all(dyn.modes.mode[i] == ContactMode.SLIP for i in bottom), 'still sliding at 0.95 t_stop'


def test_rover_that_slid_to_a_stop_stays_at_rest():
    g = 1e-4 * G0
    model, y = _resting_rover(g)
    v0 = 1e-3
    y[[6, 9]] = v0
    dyn = ContactDynamics(model, lambda t, th, thd: 0.0)
    dyn.set_modes_from_heights(y)
    for i, m in enumerate(dyn.modes.mode):
        if m == ContactMode.STICK:
            dyn.modes.mode[i], dyn.modes.slip_dir[i] = ContactMode.SLIP, 1.0
    # Kinetic friction opposes the sliding velocity, so a slipping corner sticks again the moment
    # its velocity reverses (ContactDynamics.corner_guards); with a reversal threshold (1e-5 m/s
    # once) the two bottom corners ended slipping opposite ways, their kinetic forces cancelled
    # and the rover glided on at 3.6e-6 m/s for ever. Measured: every contact corner STICK and
    # |v| < 1e-11 m/s from 1.5 t_stop to 1.5 t_stop + 30 s; bounds 1e-9 m/s, 0.1 um.
    t_stop = v0 / (model.contact.mu_dynamic * g)
    res = dyn.integrate(0.0, y, 1.5 * t_stop)
    assert abs(model.com(res.y)[2]) < 1e-9, f'still moving at {model.com(res.y)[2]:.3g} m/s'
    in_contact = [m for m in dyn.modes.mode if m != ContactMode.FREE]
    assert in_contact and all(m == ContactMode.STICK for m in in_contact), f'modes {list(dyn.modes.mode)}'
    x_stop = model.com(res.y)[0]
    later = dyn.integrate(res.t, res.y, res.t + 30.0)
    assert abs(model.com(later.y)[0] - x_stop) < 1e-7, 'the rover creeps on after stopping'
    assert abs(model.com(later.y)[2]) < 1e-9


def test_corners_slipping_opposite_ways_stop_instead_of_gliding():
    # Seen in a 3-hour mission: upright on B's two bottom corners, one slipping +x and one -x
    # (a stick -> slip switch had set a direction against the corner's motion, so no reversal
    # could be located), their kinetic forces cancelled and the rover glided at 1.31 um/s for
    # 600 s. A slip moving against its direction for REVERSED_SLIP_S sticks.
    from deprover_sim.hop.dynamics import REVERSED_SLIP_S
    g = 1e-4 * G0
    model, y = _resting_rover(g)
    v0 = 1.31e-6
    y[[6, 9]] = v0
    dyn = ContactDynamics(model, lambda t, th, thd: 0.0)
    dyn.set_modes_from_heights(y)
    bottom = [i for i, m in enumerate(dyn.modes.mode) if m == ContactMode.STICK]
    assert len(bottom) == 2
    for i, d in zip(bottom, (1.0, -1.0)):
        dyn.modes.mode[i], dyn.modes.slip_dir[i] = ContactMode.SLIP, d
    res = dyn.integrate(0.0, y, 5.0)
    assert abs(model.com(res.y)[2]) < 1e-9, f'still moving at {model.com(res.y)[2]:.3g} m/s'
    assert all(dyn.modes.mode[i] == ContactMode.STICK for i in bottom), f'modes {list(dyn.modes.mode)}'
    # it stopped within about REVERSED_SLIP_S of sliding: 13 nm, not 5 s x 1.31 um/s
    assert abs(model.com(res.y)[0] - model.com(y)[0]) < 10 * REVERSED_SLIP_S * v0


def test_slip_force_is_kinetic_friction_times_normal_force():
    contact = GroundContact()
    z, vx, vz = -2e-6, 3e-3, -1e-3
    fz_expected = contact.stiffness_n_per_m * 2e-6 + contact.damping_ns_per_m * 1e-3
    for d in (1.0, -1.0):
        fx, fz, ds = corner_force(contact, z, vx, vz, 0.0, ContactMode.SLIP, d)
        assert fz == pytest.approx(fz_expected, rel=1e-12)
        assert fx == pytest.approx(-d * contact.mu_dynamic * fz_expected, rel=1e-12)
        assert ds == 0.0, 'a slipping corner keeps its spring deflection'
    fx, fz, ds = corner_force(contact, z, vx, vz, 1e-7, ContactMode.STICK, 0.0)
    assert fx == pytest.approx(-(contact.stiffness_n_per_m * 1e-7 + contact.damping_ns_per_m * vx), rel=1e-12)
    assert ds == vx, 'a sticking corner stretches its spring at the sliding velocity'
    assert corner_force(contact, -1e-9, 0.0, 1.0, 0.0, ContactMode.STICK, 0.0)[1] == 0.0, 'never pulls'


def _one_corner_in_contact(model: TwoBodyModel, dyn: ContactDynamics, tangential_n: float):
    """The resting rover (its corner B0 pressing into the ground with F_z = k d, at rest) with
    a tangential spring load k s = tangential_n on B0; returns (y, F_z, index of B0)."""
    y = initial_state(model, 'A')
    kin = model.corner_kinematics(y)
    i = 4                       # B0, bottom-left corner of B
    d = -kin[i][1]
    fz = model.contact.stiffness_n_per_m * d
    y[12 + i] = tangential_n / model.contact.stiffness_n_per_m
    dyn.set_modes_from_heights(y)
    return y, fz, i


@pytest.mark.parametrize('fraction, slips', [(0.85, False), (0.999, False), (1.001, True), (1.2, True)])
def test_corner_sticks_below_static_friction_and_slips_above(fraction, slips):
    # The stick -> slip guard is mu F_z - |k s + c v_x|: a corner loaded to 0.85 mu F_z (above
    # mu' F_z = 0.8 mu F_z) still sticks; past mu F_z it slips.
    model, _ = _resting_rover()
    dyn = ContactDynamics(model, lambda t, th, thd: 0.0)
    y, fz, i = _one_corner_in_contact(model, dyn, 0.0)
    y[12 + i] = fraction * model.contact.mu_static * fz / model.contact.stiffness_n_per_m
    g, _, _ = dyn.corner_guards(y)
    assert bool(g[i] < 0.0) is slips, f'guard {g[i]:.3g} at {fraction} mu F_z'


@pytest.mark.parametrize('ratio, slips', [(0.45, False), (0.48, False), (0.52, True), (0.6, True)])
def test_corner_touching_down_slips_at_once_iff_outside_the_static_friction_cone(ratio, slips):
    # The closed rover dropped flat onto its two bottom corners with v = (ratio |v_z|, v_z). At
    # the instant of touchdown (d = 0, s = 0) F_z = c |v_z| and the stick force is c |v_x|, so
    # the corners must slip at once iff |v_x| / |v_z| > mu = 0.5, and stick for ratios between
    # mu' = 0.4 and mu. Measured: touchdown at 0.10 ms; slip 0.01 ms later at 0.52 and 0.6;
    # at 0.48 and 0.45 the first slip comes only in the rebound, 5.4 and 6.3 ms after touchdown.
    g = 1e-4 * G0
    model, y = _resting_rover(g)
    y[[1, 4]] += -min(model.corner_heights(y)) + 1e-7     # 0.1 um above the ground
    vz = -1e-3
    y[[7, 10]] = vz
    y[[6, 9]] = ratio * abs(vz)
    dyn = ContactDynamics(model, lambda t, th, thd: 0.0)
    dyn.set_modes_from_heights(y)
    first = {}

    def on_step(t, yy):
        for mode in (ContactMode.STICK, ContactMode.SLIP):
            if mode in dyn.modes.mode[4:6]:
                first.setdefault(mode, t)
    dyn.integrate(0.0, y, 0.01, on_step=on_step)
    assert ContactMode.STICK in first, 'touched down'
    t_slip = first.get(ContactMode.SLIP, math.inf) - first[ContactMode.STICK]
    assert (t_slip < 1e-4) is slips, f'first slip {t_slip * 1e3:.3g} ms after touchdown at |v_x|/|v_z| = {ratio}'


def test_stick_slip_switches_keep_the_friction_force_continuous_and_slide_the_stretched_way():
    model, _ = _resting_rover()
    contact = model.contact
    for vx_sign in (1.0, -1.0):
        dyn = ContactDynamics(model, lambda t, th, thd: 0.0)
        y, fz, i = _one_corner_in_contact(model, dyn, 0.0)
        y[[6, 9]] = vx_sign * 1e-2           # s = 0: the stretch is all damping, c v_x
        dyn.switch_modes(y, np.eye(10, dtype=bool)[i])
        assert dyn.modes.mode[i] == ContactMode.SLIP
        assert dyn.modes.slip_dir[i] == vx_sign, 'slips the way k s + c v_x points'
        # slip -> stick: the anchor is re-placed so that F_x does not jump
        forces_before, _ = model.ground_forces(0.0, y, dyn.modes, dyn.law)
        dyn.switch_modes(y, np.eye(10, dtype=bool)[i])
        assert dyn.modes.mode[i] == ContactMode.STICK
        forces_after, _ = model.ground_forces(0.0, y, dyn.modes, dyn.law)
        assert forces_after[i][0] == pytest.approx(forces_before[i][0], rel=1e-9, abs=1e-15)
        assert forces_before[i][0] == pytest.approx(-vx_sign * contact.mu_dynamic * forces_before[i][1], rel=1e-12)


# ------------------------------------------------------------------------------ integrator
W_OSC = np.linspace(0.5, 1.4, 10)      # rad/s: ten uncoupled oscillators, a 20-component state


def _oscillators_with_budget(budget: int, w: np.ndarray = W_OSC):
    """y_i'' = -w_i^2 y_i, raising once evaluated `budget` times (fail fast, not hang)."""
    calls = [0]

    def rhs(t, y):
        calls[0] += 1
        if calls[0] > budget:
            raise RhsBudgetExceeded(f'more than {budget} rhs evaluations by t = {t:.6g}: the step control is broken')
        n = w.size
        return np.concatenate([y[n:], -w * w * y[:n]])
    return rhs


def test_integrator_global_error_and_step_count_follow_the_tolerance():
    # Ten oscillators (w = 0.5 .. 1.4 rad/s, 20 components like the hop's DAE state) over
    # 20 pi s at rtol 1e-6 / 1e-8 (atol 1e-3 rtol): measured global errors 20.5 / 16.6 rtol in
    # 369 / 993 steps. Pinned: error within [5, 40] rtol and the step count within 15 %, so a
    # broken error norm or step controller moves one of them (the norm divided by n instead of
    # sqrt(n): 98 rtol in 266 steps).
    t_end = 20 * math.pi
    exact = np.concatenate([np.cos(W_OSC * t_end), -W_OSC * np.sin(W_OSC * t_end)])
    y0 = np.concatenate([np.ones(10), np.zeros(10)])
    for rtol, steps in ((1e-6, 369), (1e-8, 993)):
        stats = Stats()
        tol = Tolerances(rtol=rtol, atol=1e-3 * rtol, h_max_s=1.0)
        res = integrate(_oscillators_with_budget(20 * steps * 7), 0.0, y0, t_end, tol, stats=stats)
        err = float(np.abs(res.y - exact).max())
        assert 5 * rtol < err < 40 * rtol, f'global error {err / rtol:.3g} rtol at rtol {rtol:g} (reference ~20 rtol)'
        assert abs(stats.steps - steps) <= 0.15 * steps, f'{stats.steps} steps at rtol {rtol:g} (reference {steps})'


def test_integrator_locates_the_first_of_two_events_in_one_step():
    # y' = 1 (exact for Runge-Kutta, so the steps grow 5x each up to h_max = 2 s: the step from
    # 0.39 s to 1.95 s spans both crossings) with guards 1 - y and 1.1 - y: the integrator must
    # stop at the first crossing, t = 1 s, within event_tol_s = 1e-7 s (measured 5e-8 s past
    # it: the aim is half the tolerance beyond), with only that guard triggered. Then cos t = 0
    # (a curved guard) at pi/2: measured 8e-10 s off.
    tol = Tolerances(rtol=1e-6, atol=1e-9, h_max_s=2.0)
    seen = []

    def on_event(t, y, triggered):
        seen.append((t, triggered.copy()))
        return 'stop', y
    stats = Stats()
    res = integrate(lambda t, y: np.ones(1), 0.0, np.zeros(1), 5.0, tol,
                    lambda t, y: np.array([1.0 - y[0], 1.1 - y[0]]), on_event, stats=stats)
    assert res.reason == 'stop'
    assert abs(res.t - 1.0) < tol.event_tol_s, f'stopped at {res.t!r} s, the first crossing is at 1 s'
    assert list(seen[0][1]) == [True, False], f'triggered {seen[0][1]}'
    # the guards are linear in t, so the secant estimate is exact: one retry lands just past
    # the crossing (aiming short of it costs 3 retries and 2 extra steps)
    assert stats.event_retries == 1, f'{stats.event_retries} retries to locate a linear crossing'
    assert stats.rhs_evals < 500

    tol = Tolerances(rtol=1e-6, atol=1e-9, h_max_s=1.0)
    res = integrate(_oscillators_with_budget(2000, np.ones(1)), 0.0, np.array([1.0, 0.0]), 10.0, tol,
                    lambda t, y: np.array([y[0]]), lambda t, y, trig: ('stop', y))
    assert res.reason == 'stop'
    assert abs(res.t - math.pi / 2) < tol.event_tol_s, f'event at {res.t!r}, crossing at {math.pi / 2!r}'


def test_integrator_lands_on_the_end_time_and_proposes_the_next_step():
    # The plant starts each tick with the step the error control proposed at the end of the
    # last one (StepResult.h_next_s). A first step 3e-14 s short of the tick end used to leave a
    # sliver below h_min ("step size collapsed", a plant crash in a mission); the step lands on
    # t_end exactly instead. And the proposal is the unclipped step, not the clipped last one.
    tol = Tolerances(rtol=1e-6, atol=1e-9, h_max_s=0.05)
    t0, t1 = 85.12, 85.14
    res = integrate(lambda t, y: -y, t0, np.ones(1), t1, tol, h0=(t1 - t0) - 2.84e-14)
    assert res.t == t1 and res.reason == 'end'
    assert res.y[0] == pytest.approx(math.exp(-(t1 - t0)), rel=1e-9)
    res = integrate(lambda t, y: np.zeros(1), 0.0, np.zeros(1), 0.0101, tol, h0=0.01)
    assert res.t == 0.0101
    assert res.h_next_s == pytest.approx(0.05), 'y\' = 0: the step grows to h_max, not to the 0.1 ms sliver'

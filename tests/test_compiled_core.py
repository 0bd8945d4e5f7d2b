"""The compiled hop core (hop/compiled.py, numba) against the plain-Python one it replaces: the
same right-hand side and guards on random states and contact modes, every torque law, and the
same hops (speed and angle within 1e-6 relative; measured 1e-8)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from deprover_sim.hop import compiled
from deprover_sim.hop import dynamics as dynamics_module
from deprover_sim.hop.contact import ContactMode, GroundContact
from deprover_sim.hop.dynamics import ContactDynamics
from deprover_sim.hop.motor import AngleServo, DCMotor, constant_torque, pd_to_angle, servo_motor_law
from deprover_sim.hop.multibody import TwoBodyModel
from deprover_sim.hop.simulation import initial_state
from deprover_sim.hop.studies import RoverParams, run_point

LAWS = {'constant': constant_torque(1e-3), 'pd': pd_to_angle(math.pi, 2e-3, 1e-3, 1e-3),
        'servo-motor': servo_motor_law(DCMotor(supply_voltage_v=6.0), AngleServo(), math.radians(40.0)),
        'servo-motor no emf': servo_motor_law(DCMotor(back_emf=False), AngleServo(kd_s_per_rad=0.1), 1.0)}


def _random_states(model: TwoBodyModel, n: int, rng: np.random.Generator):
    """States around the resting rover (corners in and out of the ground), with random modes."""
    base = initial_state(model, 'A')
    for k in range(n):
        y = base.copy()
        y[0:6] += rng.normal(0.0, [3e-3, 3e-3, 0.3, 3e-3, 3e-3, 0.3])
        y[6:12] = rng.normal(0.0, 0.05, 6)
        if k % 4 == 0:       # the lid just inside its closed stop, opening: the stop's damping would pull
            y[5], y[11] = y[2] - rng.uniform(0.0, 1e-4), y[8] + rng.uniform(0.0, 1.0)
        y[12:20] = rng.normal(0.0, 1e-4, 8)
        modes = [ContactMode(int(m)) for m in rng.integers(0, 3, 8)]
        dirs = [float(d) for d in rng.choice([-1.0, 1.0], 8)]
        yield y, modes, dirs


@pytest.mark.parametrize('law', list(LAWS), ids=list(LAWS))
@pytest.mark.parametrize('slope_deg', [0.0, 12.0])
def test_the_compiled_rhs_and_guards_are_the_python_ones(law, slope_deg):
    model = TwoBodyModel(RoverParams().geometry(), GroundContact(), 9.80665e-4, slope_rad=math.radians(slope_deg))
    fast, plain = ContactDynamics(model, LAWS[law]), ContactDynamics(model, LAWS[law])
    plain.compiled = None
    for y, modes, dirs in _random_states(model, 200, np.random.default_rng(3)):
        for dyn in (fast, plain):
            dyn.modes.mode[:], dyn.modes.slip_dir[:] = modes, dirs
        a, b = fast.rhs(0.0, y), plain.rhs(0.0, y)
        assert np.allclose(a, b, rtol=1e-12, atol=1e-14 * np.abs(b).max()), law
        (ga, pa, za), (gb, pb, zb) = fast.corner_guards(y), plain.corner_guards(y)
        assert np.allclose(ga, gb, rtol=1e-12, atol=1e-15) and (pa, za) == pytest.approx((pb, zb), rel=1e-14)


@pytest.mark.parametrize('params', [RoverParams(), RoverParams(deploy='B'), RoverParams(torque_nm=5e-3),
                                    RoverParams(gravity_g=1e-3, ratio_h=0.3)], ids=['nominal', 'deploy B', '5e-3 N m',
                                                                                   '1e-3 g, ratio 0.3'])
def test_a_hop_through_the_compiled_core_is_the_python_hop(params, monkeypatch):
    # to the first touchdown: the bounces after it are chaotic (a 1e-9 difference at lift-off
    # can leave the rover on another face), so only a run on one core is reproducible to rest
    fast = run_point(params, to_rest=False)
    monkeypatch.setattr(dynamics_module, 'PYTHON_CORE', True)
    plain = run_point(params, to_rest=False)
    assert fast.hopped and plain.hopped
    for key in ('speed_mps', 'hop_angle_deg', 'liftoff_time_s', 'flight_time_s', 'distance_m'):
        assert getattr(fast, key) == pytest.approx(getattr(plain, key), rel=1e-6), key
    assert fast.rhs_evals == pytest.approx(plain.rhs_evals, rel=0.01)     # a step rejected more or less


def _plant_laws():
    """The plant's per-tick laws (each from its own plant: a law reads the plant's duty, enable
    and jam, which hold for the tick): current and voltage drive, disabled, jammed."""
    from deprover_control.motor_control import MotorModel
    from deprover_control.rover import RoverDescription
    from deprover_sim.plant_core import PlantCore, PlantParams

    def law(drive: str, enable: bool = True, jam: float | None = None):
        core = PlantCore(PlantParams().plant_config(RoverDescription(), MotorModel(drive=drive)))
        core.duty, core.enable, core.jam_rad = 0.37, enable, jam
        return core._law()
    return {'plant current': law('current'), 'plant voltage': law('voltage'), 'plant off': law('voltage', False),
            'plant jammed': law('current', jam=0.2)}


@pytest.mark.parametrize('name, law', list({**LAWS, **_plant_laws()}.items()), ids=lambda v: v if isinstance(v, str) else '')
def test_every_law_spec_gives_the_python_law(name, law):
    rng = np.random.default_rng(5)
    for _ in range(100):
        t, theta, thd = rng.uniform(0, 100), rng.uniform(-1, 4), rng.normal(0, 2)
        got = compiled.law_torque(law.spec.kind, np.array(law.spec.params), theta, thd)
        assert got == pytest.approx(law(t, theta, thd), rel=1e-13, abs=1e-18), name


def test_a_law_spec_with_the_wrong_parameter_count_is_refused():
    from deprover_sim.hop.motor import LAW_PD, LawSpec
    with pytest.raises(ValueError, match='expected 4 parameters'):
        LawSpec(LAW_PD, (1.0, 2.0))


@pytest.mark.skipif(dynamics_module.PYTHON_CORE, reason='DEPROVER_PYTHON_CORE=1: no compiled core')
def test_the_compiled_core_runs_only_where_the_law_has_a_spec():
    model = TwoBodyModel(RoverParams().geometry(), GroundContact(), 9.80665e-4)
    assert ContactDynamics(model, LAWS['pd'])._stages() is not None
    assert ContactDynamics(model, lambda t, th, thd: 0.0)._stages() is None      # a law without a spec: Python
    assert ContactDynamics(model, LAWS['pd'], formulation='reduced').compiled is None
    assert compiled.law_torque(compiled.JAM, np.array([2.0, 0.5, 0.1]), 0.3, 1.0) == pytest.approx(-0.9)

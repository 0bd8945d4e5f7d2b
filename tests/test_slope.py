"""The ground slope (gravity rotated against the ground normal) checked against the closed forms
of a block on an incline with the paper's friction coefficients (mu = 0.5, mu' = 0.4).

The closed rover resting on B's two bottom corners is the block. Rigid-body statics with the
tangential load shared equally by the two corners (equal spring deflection) give the uphill
corner the normal load N_1 = (M g / 2)(cos a - (2 z_c / r) sin a) (z_c: height of the centre of
mass, r: the width), so every corner sticks while tan a < mu / (1 + 2 mu z_c / r) (18.4 deg for
the Table 2 rover, z_c = r / 2). Beyond tan a = mu both corners slide and the block accelerates
downhill at a = g (sin a - mu' cos a). In between the result depends on how the load moves
between the corners (the penalty springs ring): no closed form is claimed there.
"""
from __future__ import annotations

import math

import pytest

from deprover_sim.errors import ParameterError
from deprover_sim.hop.contact import ContactMode, GroundContact
from deprover_sim.hop.dynamics import ContactDynamics
from deprover_sim.hop.motor import constant_torque
from deprover_sim.hop.multibody import TwoBodyModel
from deprover_sim.hop.simulation import MAX_SLOPE_RAD, initial_state
from deprover_sim.hop.studies import RoverParams

G_EARTH = 9.80665          # 1 g0: the contact settles fast, and the closed forms hold at any g
MU, MU_KINETIC = GroundContact().mu_static, GroundContact().mu_dynamic
T_S = 2.0


def _rest_on_slope(slope_deg: float, t_s: float = T_S):
    """The closed rover (deploy A) released at rest on the slope: (model, dynamics, x0, final state)."""
    model = TwoBodyModel(RoverParams().geometry(), GroundContact(), G_EARTH, slope_rad=math.radians(slope_deg))
    dyn = ContactDynamics(model, constant_torque(0.0), 'dae', 1e-6)
    y = initial_state(model, 'A')
    dyn.set_modes_from_heights(y)
    x0 = model.com(y)[0]
    res = dyn.integrate(0.0, dyn.own(y), t_s, h0=1e-4)
    return model, dyn, x0, dyn.full(res.y)


@pytest.mark.parametrize('slope_deg', [10.0, 15.0])
def test_the_corners_share_the_load_as_the_rigid_block_statics_say(slope_deg):
    model, dyn, _, y = _rest_on_slope(slope_deg)
    forces, _ = model.ground_forces(T_S, y, dyn.modes, constant_torque(0.0))
    a, m = math.radians(slope_deg), RoverParams().mass_kg
    z_c, r = model.com(y)[1], RoverParams().width_m
    (fx1, fz1), (fx2, fz2) = forces[4], forces[5]           # B's bottom corners: -x (uphill) and +x
    # to 1 %: on its springs the rover pitches about 0.2 deg downhill, moving load to the downhill corner
    assert fz1 == pytest.approx(m * G_EARTH / 2 * (math.cos(a) - 2 * z_c / r * math.sin(a)), rel=1e-2)
    assert fz1 + fz2 == pytest.approx(m * G_EARTH * math.cos(a), rel=1e-6)
    assert fx1 + fx2 == pytest.approx(-m * G_EARTH * math.sin(a), rel=1e-6)
    # the Table 2 rover (z_c = r / 2): every corner sticks up to atan(mu / (1 + mu)) = 18.4 deg
    assert z_c == pytest.approx(r / 2, rel=1e-2)
    assert math.degrees(math.atan(MU / (1.0 + MU))) == pytest.approx(18.43, abs=0.01)


@pytest.mark.parametrize('slope_deg', [15.0, -15.0])
def test_the_resting_start_on_a_slope_is_an_equilibrium(slope_deg):
    # the tangential springs are preloaded to hold the weight's downhill share: no acceleration
    model = TwoBodyModel(RoverParams().geometry(), GroundContact(), G_EARTH, slope_rad=math.radians(slope_deg))
    dyn = ContactDynamics(model, constant_torque(0.0), 'dae', 1e-6)
    y = initial_state(model, 'A')
    dyn.set_modes_from_heights(y)
    a = model.dae_rhs(0.0, y, dyn.modes, constant_torque(0.0))
    m_a, m_b = model.ma, model.mb
    a_com_x = (m_a * a[6] + m_b * a[9]) / (m_a + m_b)
    assert abs(a_com_x) < 1e-6 * G_EARTH
    assert y[16] == pytest.approx(RoverParams().mass_kg * model.g_x / (2 * GroundContact().stiffness_n_per_m),
                                  rel=1e-12) and (y[16] > 0) == (slope_deg > 0)


@pytest.mark.parametrize('slope_deg', [0.0, 10.0, 15.0, -15.0])
def test_below_the_stick_limit_the_rover_stays_put(slope_deg):
    model, dyn, x0, y = _rest_on_slope(slope_deg)
    _, _, vx, vz = model.com(y)
    # held by the tangential springs: the static deflection M g sin a / k (below 0.5 mm), no creep
    k = GroundContact().stiffness_n_per_m
    static = RoverParams().mass_kg * G_EARTH * math.sin(math.radians(abs(slope_deg))) / k
    assert abs(model.com(y)[0] - x0) <= static + 1e-5
    assert math.hypot(vx, vz) < 1e-6
    assert [dyn.modes.mode[i] for i in (4, 5)] == [ContactMode.STICK] * 2


@pytest.mark.parametrize('slope_deg', [30.0, 40.0, -30.0])
def test_beyond_the_static_friction_angle_it_slides_at_g_sin_minus_mu_kinetic_cos(slope_deg):
    model, dyn, x0, y = _rest_on_slope(slope_deg)
    a = math.radians(slope_deg)
    accel = G_EARTH * (math.sin(a) - math.copysign(MU_KINETIC * math.cos(a), a))
    _, _, vx, vz = model.com(y)
    # within 0.2 % of a T (the first milliseconds the corners stick, then slide)
    assert vx == pytest.approx(accel * T_S, rel=2e-3)
    assert model.com(y)[0] - x0 == pytest.approx(0.5 * accel * T_S ** 2, rel=5e-3)
    assert abs(vz) < 1e-6
    assert [dyn.modes.mode[i] for i in (4, 5)] == [ContactMode.SLIP] * 2


def test_on_level_ground_the_slope_changes_nothing():
    geo = RoverParams().geometry()
    level = TwoBodyModel(geo, GroundContact(), G_EARTH)
    zero = TwoBodyModel(geo, GroundContact(), G_EARTH, slope_rad=0.0)
    assert (level.g_x, level.g_z) == (0.0, G_EARTH) == (zero.g_x, zero.g_z)


@pytest.mark.parametrize('slope_deg', [46.0, -46.0, math.nan])
def test_a_slope_beyond_45_degrees_is_refused(slope_deg):
    with pytest.raises(ParameterError, match='slope'):
        RoverParams().config(slope_rad=math.radians(slope_deg))
    assert math.degrees(MAX_SLOPE_RAD) == 45.0

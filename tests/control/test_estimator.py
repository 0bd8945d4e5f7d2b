"""AttitudeEstimatorCore: phase detection, sample rejection, gyro propagation, sun update and
the ballistic time to landing, at integer-ns time."""
from __future__ import annotations

import math

import numpy as np
import pytest

from deprover_control.enums import EventCode, Phase, Severity
from deprover_control.estimator import AttitudeEstimatorCore, EstimatorConfig, wrap_pi
from deprover_control.rover import RoverDescription
from deprover_control.units import NS_PER_S

TICK_NS = 20_000_000
CFG = EstimatorConfig()
G = CFG.gravity_mps2                      # 1e-4 G
ALPHA = CFG.sun_angle_world_rad
TWO_PI = 2 * math.pi
REST = (0.0, G)                           # specific force of Body B at rest, radiator up
ON, OFF = (True,), (False,)


class Rig:
    """Feeds one tick every 20 ms (the first at t = 0)."""

    def __init__(self, cfg: EstimatorConfig = CFG) -> None:
        self.core = AttitudeEstimatorCore(cfg)
        self.t = -TICK_NS

    def step(self, gyro=0.0, accel=REST, contacts=ON, hinge=(0.0, 0.0), sun=None, dt_ns=TICK_NS):
        self.t += dt_ns
        return self.core.step(self.t, gyro, accel, None if contacts is None else list(contacts), hinge, sun)


def codes(est) -> list[EventCode]:
    return [e.code for e in est.events]


# ---------------------------------------------------------------------- phase
G_, F_ = Phase.ON_GROUND, Phase.IN_FLIGHT
PHASES = [
    # id, debounce ticks, contacts per tick, phase per tick, index of the first open tick of the lift-off
    ('lift-off after 2 open ticks', 2, [ON, OFF, OFF, OFF], [G_, G_, F_, F_], 1),
    ('a one-tick bounce does not lift off', 2, [ON, OFF, ON, OFF, ON], [G_] * 5, None),
    ('debounce 1', 1, [ON, OFF, OFF], [G_, F_, F_], 1),
    ('debounce 3', 3, [ON, OFF, OFF, OFF], [G_, G_, G_, F_], 1),
    ('debounce 3, interrupted', 3, [ON, OFF, OFF, ON, OFF, OFF, OFF], [G_] * 6 + [F_], 4),
    ('any closed switch is contact', 2, [(False, True), (False, True, False), (False, False), (False, False)],
     [G_, G_, G_, F_], 2),
    ('a tick without contacts counts nothing', 2, [ON, OFF, None, OFF], [G_, G_, G_, F_], 1),
]


@pytest.mark.parametrize('debounce, contacts, phases, first_open', [c[1:] for c in PHASES], ids=[c[0] for c in PHASES])
def test_liftoff_after_debounce_ticks_of_open_switches(debounce, contacts, phases, first_open):
    rig = Rig(EstimatorConfig(debounce_ticks=debounce))
    ests = [rig.step(contacts=c) for c in contacts]
    assert [e.phase for e in ests] == phases
    liftoffs = [k for k, e in enumerate(ests) if e.liftoff_event]
    assert liftoffs == ([] if first_open is None else [phases.index(F_)])
    assert [k for k, e in enumerate(ests) if EventCode.LIFTOFF in codes(e)] == liftoffs
    if first_open is not None:
        # lift-off time = the first open tick's stamp (an exact integer-ns difference)
        k = liftoffs[0]
        assert ests[k].time_since_liftoff_s == (k - first_open) * TICK_NS / NS_PER_S
        assert rig.core.liftoff_ns == first_open * TICK_NS


def test_touchdown_at_the_first_closed_tick():
    rig = Rig()
    for c in (ON, OFF, OFF, OFF):
        rig.step(contacts=c)
    est = rig.step(contacts=(False, True))
    assert (est.phase, est.touchdown_event, est.liftoff_event) == (Phase.ON_GROUND, True, False)
    (ev,) = est.events
    assert (ev.code, ev.severity) == (EventCode.TOUCHDOWN, Severity.ACTIVITY_HI)
    assert math.isnan(est.time_since_liftoff_s) and math.isnan(est.time_to_landing_s)
    assert not rig.step(contacts=ON).touchdown_event          # once


def test_a_second_liftoff_needs_the_debounce_again():
    rig = Rig()
    for c in (ON, OFF, OFF, ON):
        rig.step(contacts=c)
    assert rig.step(contacts=OFF).phase == Phase.ON_GROUND
    assert rig.step(contacts=OFF).liftoff_event
    assert rig.core.liftoff_ns == 4 * TICK_NS


# ---------------------------------------------------------------------- rejection
RATE = 0.1        # rad/s: the true constant rate of the rejection runs
BAD = [
    # id, the bad tick's samples, rejected
    ('gyro nan', dict(gyro=math.nan), 1),
    ('gyro inf', dict(gyro=-math.inf), 1),
    ('gyro beyond max', dict(gyro=CFG.max_gyro_radps * 1.01), 1),
    ('accel x beyond max', dict(accel=(CFG.max_accel_mps2 * 1.01, G)), 1),
    ('accel z beyond max', dict(accel=(0.0, -CFG.max_accel_mps2 * 1.01)), 1),
    ('accel nan', dict(accel=(math.nan, G)), 1),
    ('hinge angle nan', dict(hinge=(math.nan, 0.0)), 1),
    ('hinge rate inf', dict(hinge=(0.0, math.inf)), 1),
    ('sun angle nan', dict(sun=(math.nan, True)), 1),
    ('gyro and hinge nan', dict(gyro=math.nan, hinge=(math.nan, 0.0)), 2),
]


def _run(bad: dict | None, at: int = 5, n: int = 10):
    rig = Rig()
    ests = [rig.step(**({'gyro': RATE, **bad} if k == at and bad is not None else {'gyro': RATE}))
            for k in range(n)]
    return rig, ests


@pytest.mark.parametrize('bad, count', [c[1:] for c in BAD], ids=[c[0] for c in BAD])
def test_a_rejected_sample_is_counted_reported_and_never_fused(bad, count):
    rig, ests = _run(bad)
    _, clean = _run(None)
    assert [e.rejected_samples for e in ests] == [0] * 5 + [count] * 5
    (ev,) = ests[5].events
    assert (ev.code, ev.severity) == (EventCode.SAMPLE_REJECTED, Severity.WARNING_LO)
    assert ev.value('rejected_samples') == count
    assert all(e.events == [] for k, e in enumerate(ests) if k != 5)
    # not fused: the rejected tick propagates with the last good rate, which is the true one, so
    # the run equals the clean one; 1e-15 rad: the same float operations, at most reordered
    for e, c in zip(ests, clean):
        assert math.isfinite(e.attitude_rad)
        assert e.attitude_rad == pytest.approx(c.attitude_rad, abs=1e-15)
        assert np.allclose(e.covariance, c.covariance, rtol=1e-12, atol=0.0)
    assert [e.rate_radps for e in ests[1:]] == [RATE] * 9     # the first tick (dt = 0) has no rate yet


@pytest.mark.parametrize('good', [dict(gyro=CFG.max_gyro_radps), dict(gyro=-CFG.max_gyro_radps),
                                  dict(accel=(CFG.max_accel_mps2, -CFG.max_accel_mps2))],
                         ids=['gyro at +max', 'gyro at -max', 'accel at max'])
def test_a_sample_at_the_sensor_limit_is_used(good):
    rig = Rig()
    rig.step()
    est = rig.step(**good)
    assert est.rejected_samples == 0 and est.events == []
    if 'gyro' in good:   # fused: the attitude moved by max * dt (1e-12: one product and a wrap)
        assert wrap_pi(est.attitude_rad) == pytest.approx(good['gyro'] * TICK_NS / NS_PER_S, abs=1e-12)


@pytest.mark.parametrize('sun', [(math.nan, False), (0.3, False), (math.inf, False)],
                         ids=['nan', 'finite', 'inf'])
def test_an_invisible_sun_sample_is_ignored_not_counted(sun):
    rig, ests = _run({'sun': sun})
    _, clean = _run(None)
    assert [e.rejected_samples for e in ests] == [0] * 10
    assert all(e.events == [] for e in ests)
    assert [e.attitude_rad for e in ests] == [c.attitude_rad for c in clean]


# ---------------------------------------------------------------------- gyro propagation and the sun
@pytest.mark.parametrize('rate', [0.05, -0.05, 0.5, 0.0, 3.0])
def test_gyro_propagation_integrates_a_constant_rate(rate):
    rig = Rig()
    for _ in range(101):                             # t = 0 .. 2 s
        est = rig.step(gyro=rate)
    # no sun: the bias stays 0 and theta = rate t (wrapped to [0, 2 pi)); 1e-12 rad covers 100
    # additions of ~1e-16 rounding each and the wrap
    assert rig.t == 2 * NS_PER_S
    expected = (rate * 2.0) % TWO_PI
    assert wrap_pi(est.attitude_rad - expected) == pytest.approx(0.0, abs=1e-12)
    assert 0.0 <= est.attitude_rad < TWO_PI
    assert est.rate_radps == rate


def test_the_initial_attitude_is_the_deploy_configuration():
    assert Rig().step().attitude_rad == 0.0
    b = EstimatorConfig(rover=RoverDescription(deploy='B'))
    assert Rig(b).step().attitude_rad == math.pi


# first tick: no prediction, so P00 is the prior 0.1^2 and the gain K = P00 / (P00 + r^2)
K0 = CFG.initial_attitude_std_rad ** 2 / (CFG.initial_attitude_std_rad ** 2 + math.radians(0.5) ** 2)


@pytest.mark.parametrize('measured, expected', [(0.05, K0 * 0.05), (TWO_PI - 0.05, TWO_PI - K0 * 0.05),
                                                (-0.05, TWO_PI - K0 * 0.05), (0.0, 0.0)],
                         ids=['ahead', 'behind (wrapped innovation)', 'behind (negative)', 'agrees'])
def test_a_sun_sample_pulls_the_attitude_toward_alpha_sun_minus_beta(measured, expected):
    # beta is the sun's direction in B's frame: theta_R = alpha_sun - beta
    est = Rig().step(sun=(ALPHA - measured, True))
    # 1e-12 rad: alpha - (alpha - x) recovers x to ~1e-16, times a gain < 1
    assert wrap_pi(est.attitude_rad - expected) == pytest.approx(0.0, abs=1e-12)
    assert est.rejected_samples == 0


def test_repeated_sun_samples_converge_on_the_sun_attitude():
    rig = Rig()
    for _ in range(50):
        est = rig.step(sun=(ALPHA - 0.3, True))
    # the prior's weight after 50 updates is ~r^2 / (50 P0) ~ 2e-4 of its 0.3 rad error: 1e-4 rad
    assert est.attitude_rad == pytest.approx(0.3, abs=1e-4)
    assert est.covariance[0] < math.radians(0.5) ** 2           # better than one sun sample


# ---------------------------------------------------------------------- lift-off velocity, time to landing
PUSH_MPS2 = 0.05        # a 0.2 s push at 0.05 m/s^2: 10 mm/s upward


def _hop(rig: Rig):
    rig.step(accel=REST)                              # t = 0
    for _ in range(10):                               # 10 ticks of 20 ms: v_z = 0.05 * 0.2 s
        rig.step(accel=(0.0, G + PUSH_MPS2), hinge=None)
    rig.step(contacts=OFF, hinge=None)                # first open tick
    return rig.step(contacts=OFF, hinge=None, accel=(0.0, 0.0))  # lift-off (debounce 2)


def test_the_liftoff_velocity_is_the_integrated_push():
    est = _hop(Rig())
    assert est.liftoff_event
    # 10 float additions of 1e-3 m/s: 1e-12 relative
    assert (est.liftoff_vx_mps, est.liftoff_vz_mps) == (pytest.approx(0.0, abs=1e-15), pytest.approx(0.01, rel=1e-12))
    lift = [e for e in est.events if e.code == EventCode.LIFTOFF][0]
    assert lift.value('vz_mps') == est.liftoff_vz_mps
    assert lift.value('time_to_landing_s') == est.time_to_landing_s


def test_time_to_landing_is_ballistic_after_liftoff():
    rig = Rig()
    est = _hop(rig)
    t_liftoff = rig.core.liftoff_ns                  # the first open tick
    vz = est.liftoff_vz_mps
    flight_s = 2 * vz / G                            # 20.39 s back to the lift-off height
    for _ in range(50):
        since = (rig.t - t_liftoff) / NS_PER_S
        # the module evaluates the same expression: 1e-12 s of rounding on a 20 s flight
        assert est.time_since_liftoff_s == pytest.approx(since, abs=1e-12)
        assert est.time_to_landing_s == pytest.approx(flight_s - since, abs=1e-12)
        est = rig.step(contacts=OFF, hinge=None, accel=(0.0, 0.0))
    assert est.time_to_landing_s == pytest.approx(flight_s - 51 * TICK_NS / NS_PER_S, abs=1e-12)


def test_time_to_landing_is_zero_once_overdue():
    rig = Rig()
    _hop(rig)
    est = rig.step(contacts=OFF, hinge=None, accel=(0.0, 0.0), dt_ns=30 * NS_PER_S)
    assert est.time_to_landing_s == 0.0


def test_time_to_landing_is_unknown_without_an_upward_liftoff():
    rig = Rig()
    rig.step()
    rig.step(contacts=OFF)
    est = rig.step(contacts=OFF)                      # lifted off at rest: v_z = 0
    assert est.liftoff_event
    assert math.isnan(est.time_to_landing_s)


@pytest.mark.parametrize('angle, wrapped', [(0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi),
                                            (1.5 * math.pi, -0.5 * math.pi), (TWO_PI, 0.0), (-0.1, -0.1),
                                            (TWO_PI + 0.1, 0.1)])
def test_wrap_pi_maps_into_minus_pi_pi(angle, wrapped):
    assert wrap_pi(angle) == pytest.approx(wrapped, abs=1e-15)      # one fmod


# ---------------------------------------------------------------------- alignment and the still test
def test_a_first_sun_sample_far_from_the_prior_aligns_and_later_ones_are_fused():
    rig = Rig()                                   # prior: 0 rad (upright), std 0.1 rad
    est = rig.step(sun=(ALPHA - math.pi, True))   # the rover is upside down
    assert wrap_pi(est.attitude_rad - math.pi) == pytest.approx(0.0, abs=1e-12)
    assert est.covariance[0] == pytest.approx(CFG.sun_noise_std_rad ** 2)
    assert est.covariance[1] == 0.0, 'the gyro bias is not pulled by the alignment'
    est = rig.step(sun=(ALPHA - math.pi - 0.1, True))   # 0.1 rad off: fused, not re-aligned
    assert 0.0 < wrap_pi(est.attitude_rad - math.pi) < 0.1


def _still_after(rig: Rig, accel, n: int = 60, sun: bool = True):
    for _ in range(n):                           # 1.2 s, not rotating
        rig.step(accel=accel, sun=(ALPHA, True) if sun else None)
    return rig.core


def test_a_rover_at_rest_is_still_and_a_sliding_one_is_not():
    from deprover_control.estimator import STILL_RESET_S
    assert _still_after(Rig(), REST).still_s > STILL_RESET_S
    # sliding without rotating: friction decelerates it at mu' g (0.4), tilting the force by 22 deg
    sliding = _still_after(Rig(), (-0.4 * G, G))
    assert sliding.still_s == 0.0 and sliding.v_b[0] < -0.4 * G * 1.0, 'the slide is integrated'
    # a rover pushed up by a sinking contact: the force's size is off by 15 %
    assert _still_after(Rig(), (0.0, 1.15 * G)).still_s == 0.0


def test_without_the_sun_a_resting_rover_is_still_whatever_the_attitude_prior():
    # resting on its far side (B's -X face down: the ground's reaction along B's +x) with the
    # prior saying upright and no sun to correct it: the size of the force decides
    core = _still_after(Rig(), (G, 0.0), sun=False)
    from deprover_control.estimator import STILL_RESET_S
    assert core.still_s > STILL_RESET_S and not core.aligned
    assert core.v_b == [0.0, 0.0], 'still: the velocity is zeroed, no misrotated gravity integrated'

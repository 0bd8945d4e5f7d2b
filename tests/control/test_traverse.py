"""The traverse planner (deprover_control.traverse) and the controller's MODE_TRAVERSE goals."""
from __future__ import annotations

import math

import pytest

from deprover_control.controller import ControllerConfig, Inputs, ThermalControllerCore
from deprover_control.enums import ControllerStateId as S
from deprover_control.enums import EventCode, HopMode, HopStart, Phase, RestingAttitude as R
from deprover_control.traverse import (FACE_DIRECTION, RangeCalibration, SwingCalibration, TraverseConfig, hop_range_m,
                                       plan_hop)
from deprover_control.units import kelvin

CFG = TraverseConfig()
G = ControllerConfig().rover.gravity_mps2
SAFE = 1.0                      # no escape limit in these cases [N m]
PER_NM_A = hop_range_m(CFG.deploy_a_speed_per_sqrt_torque, CFG.deploy_a_angle_rad, 1.0, G)
PER_NM_B = hop_range_m(CFG.deploy_b_speed_per_sqrt_torque, CFG.deploy_b_angle_rad, 1.0, G)
GAIN_A, GAIN_B = CFG.deploy_a_range_gain, CFG.deploy_b_range_gain      # the priors (no hop flown)


def test_the_speed_laws_give_the_paper_ranges_at_1e_3_n_m():
    # deploy A: 22.9 mm/s at 3.84 deg -> 71.7 mm; deploy B: 35.0 mm/s at 22.4 deg -> 0.88 m (docs/hop.md)
    assert PER_NM_A * 1e-3 == pytest.approx(0.0717, rel=0.01)
    assert PER_NM_B * 1e-3 == pytest.approx(0.881, rel=0.01)


def test_at_the_target_there_is_no_hop():
    p = plan_hop(CFG, R.UPSIDE_DOWN, -0.95, -1.0, G, SAFE)
    assert p.torque_nm == 0.0 and p.manoeuvre == 'at_target'


@pytest.mark.parametrize('face, target, manoeuvre, per_nm', [(R.UPRIGHT, 0.3, 'deploy_A', PER_NM_A * GAIN_A),
                                                             (R.UPSIDE_DOWN, -1.0, 'deploy_B', PER_NM_B * GAIN_B)])
def test_a_face_that_moves_toward_the_target_aims_at_its_fraction_of_the_distance(face, target, manoeuvre, per_nm):
    p = plan_hop(CFG, face, 0.0, target, G, SAFE)
    assert p.manoeuvre == manoeuvre
    assert p.torque_nm == pytest.approx(CFG.aim_fraction * abs(target) / per_nm, rel=1e-12)
    assert p.expected_dx_m == pytest.approx(CFG.aim_fraction * target, rel=1e-12)
    assert p.law_dx_m * getattr(CFG, f'deploy_{manoeuvre[-1].lower()}_range_gain') == \
        pytest.approx(p.expected_dx_m, rel=1e-12)
    assert math.copysign(1.0, p.expected_dx_m) == FACE_DIRECTION[face]


@pytest.mark.parametrize('face, target', [(R.UPRIGHT, -1.0), (R.UPSIDE_DOWN, 1.0), (R.UNKNOWN, 1.0)])
def test_a_face_that_moves_away_repositions_at_the_small_torque(face, target):
    p = plan_hop(CFG, face, 0.0, target, G, SAFE)
    assert p.manoeuvre == 'reposition' and p.torque_nm == CFG.reposition_torque_nm


@pytest.mark.parametrize('face', [R.HINGE_SIDE, R.FAR_SIDE])
def test_a_side_swings_at_the_small_torque_either_way(face):
    for target in (-1.0, 1.0):
        p = plan_hop(CFG, face, 0.0, target, G, SAFE)
        assert p.manoeuvre == 'side_swing' and p.torque_nm == CFG.reposition_torque_nm
        assert ('toward' in p.reason) == (target < 0)


def test_the_torque_stays_within_its_limits_and_the_escape_guard():
    far = plan_hop(CFG, R.UPSIDE_DOWN, 0.0, -1e3, G, SAFE)
    assert far.torque_nm == CFG.max_torque_nm
    guarded = plan_hop(CFG, R.UPSIDE_DOWN, 0.0, -1e3, G, 1e-3)
    assert guarded.torque_nm == 1e-3
    near = plan_hop(CFG, R.UPRIGHT, 0.0, 0.101, G, SAFE)
    assert near.torque_nm == pytest.approx(max(CFG.min_torque_nm, CFG.aim_fraction * 0.101 / (PER_NM_A * GAIN_A)))


def test_the_controller_escape_guard_uses_the_faster_law():
    core = ThermalControllerCore(ControllerConfig())
    v_esc = ControllerConfig().escape_velocity_mps
    assert CFG.deploy_b_speed_per_sqrt_torque * math.sqrt(core.traverse_safe_torque_nm()) == pytest.approx(0.9 * v_esc)


# ---------------------------------------------------------------------- the controller
def _core():
    core = ThermalControllerCore(ControllerConfig())
    core.temperature(0, kelvin(30.0))
    return core


def _ground(core, t_ns, face, **kw):
    fields = dict(attitude_rad=0.0, rate_radps=0.0, phase=Phase.ON_GROUND, hinge_rad=0.0, resting=face,
                  resting_confidence=0.99)
    return core.tick(Inputs(t_ns, **{**fields, **kw}))


@pytest.mark.parametrize('target', [math.nan, math.inf, 2e4])
def test_a_traverse_goal_needs_a_finite_target_in_range(target):
    ok, why = _core().request_hop(HopMode.TRAVERSE, 0.0, 0.0, int(HopStart.WHEN_SETTLED), target_x_m=target)
    assert not ok and 'target_x_m' in why


def test_a_traverse_goal_hops_with_the_planned_torque():
    core = _core()
    _ground(core, 20_000_000, R.UPSIDE_DOWN)
    ok, why = core.request_hop(HopMode.TRAVERSE, 0.0, 0.0, int(HopStart.WHEN_SETTLED), target_x_m=-1.0)
    assert ok, why
    out = _ground(core, 40_000_000, R.UPSIDE_DOWN)
    assert out.state == S.HOP
    assert core.hop_torque == pytest.approx(CFG.aim_fraction * 1.0 / (PER_NM_B * GAIN_B))
    started = [e for e in out.events if e.code == EventCode.HOP_STARTED][0]
    assert 'deploy_B' in started.text and started.value('estimated_x_m') == 0.0


def test_a_traverse_goal_at_the_target_ends_without_a_hop():
    core = _core()
    _ground(core, 20_000_000, R.UPRIGHT)
    ok, _ = core.request_hop(HopMode.TRAVERSE, 0.0, 0.0, int(HopStart.WHEN_SETTLED), key='g1', target_x_m=0.05)
    assert ok
    out = _ground(core, 40_000_000, R.UPRIGHT)
    assert out.state == S.CLOSED and out.hop_done is not None and out.hop_done.success
    assert 'at the target' in out.hop_done.reason and out.hop_finished == 'g1'
    assert not core.queue and core.active is None


def test_goals_that_end_at_the_target_in_one_tick_each_get_their_outcome():
    # tick() looks for a due goal twice; two goals ending in one tick used to share one output,
    # the first outcome lost (a traverse's orchestrator then waited for it for ever)
    core = _core()
    _ground(core, 20_000_000, R.UPRIGHT)
    for key in ('g1', 'g2', 'g3'):
        assert core.request_hop(HopMode.TRAVERSE, 0.0, 0.0, int(HopStart.WHEN_SETTLED), key=key, target_x_m=0.0)[0]
    finished = []
    for k in range(2, 8):
        out = _ground(core, k * 20_000_000, R.UPRIGHT)
        if out.hop_finished is not None:
            finished.append(out.hop_finished)
    assert finished == ['g1', 'g2', 'g3']


def test_a_swing_that_left_the_face_unchanged_is_repeated_harder():
    cfg = TraverseConfig()
    first = plan_hop(cfg, R.HINGE_SIDE, -1.2, -1.0, G, 1.0)
    again = plan_hop(cfg, R.HINGE_SIDE, -1.2, -1.0, G, 1.0, retries=1)
    third = plan_hop(cfg, R.HINGE_SIDE, -1.2, -1.0, G, 1.0, retries=2)
    assert first.torque_nm == pytest.approx(cfg.reposition_torque_nm)
    assert again.torque_nm == pytest.approx(cfg.retry_gain * cfg.reposition_torque_nm)
    assert third.torque_nm == pytest.approx(min(cfg.max_reposition_torque_nm, cfg.retry_gain ** 2 * cfg.reposition_torque_nm))
    # never above the limit, nor the escape guard
    assert plan_hop(cfg, R.UPSIDE_DOWN, -1.2, -1.0, G, 1.0, retries=50).torque_nm == cfg.max_reposition_torque_nm
    assert plan_hop(cfg, R.FAR_SIDE, -1.2, -1.0, G, 1e-4, retries=50).torque_nm == 1e-4


def test_the_controller_swings_harder_off_a_side_it_stayed_on_and_resets_on_a_new_face():
    core = _core()
    c = ControllerConfig()
    _ground(core, 20_000_000, R.HINGE_SIDE)
    for key in ("g1", "g2", "g3"):       # the rover does not move: no progress
        assert core.request_hop(HopMode.TRAVERSE, 0.0, 0.0, int(HopStart.WHEN_SETTLED), key=key, target_x_m=1.0)[0]
    torques, t, face = [], 40_000_000, R.HINGE_SIDE
    for k in range(3):
        out = _ground(core, t, face)
        assert out.state == S.HOP
        torques.append(core.hop_torque)
        t += 20_000_000
        # the swing does not lift the rover: the hinge reaches its travel, the hop ends, CLOSED
        out = _ground(core, t, face, hinge_rad=c.open_rad)
        assert out.state == S.CLOSED
        t += 20_000_000
        face = R.HINGE_SIDE if k == 0 else R.FAR_SIDE      # the third plan is from a new face
    r = CFG.reposition_torque_nm
    assert torques == pytest.approx([r, CFG.retry_gain * r, r])


def test_the_goal_queue_is_bounded():
    from deprover_control.controller import MAX_HOP_GOALS
    core = _core()
    _ground(core, 20_000_000, R.UPRIGHT)
    for _ in range(MAX_HOP_GOALS):
        assert core.request_hop(HopMode.TORQUE, 1e-3, 0.0, int(HopStart.WHEN_SETTLED))[0]
    ok, why = core.request_hop(HopMode.TORQUE, 1e-3, 0.0, int(HopStart.WHEN_SETTLED))
    assert not ok and 'queue is full' in why


def test_the_range_gain_is_learnt_from_the_hops_flown():
    cal = RangeCalibration(CFG)
    assert cal.gain('deploy_B') == pytest.approx(GAIN_B)
    for _ in range(3):                          # three hops went 3x their law's flight range
        cal.update('deploy_B', -0.5, -1.5)
    w = CFG.range_gain_weight
    assert cal.gain('deploy_B') == pytest.approx(math.exp((w * math.log(GAIN_B) + 3 * math.log(3.0)) / (w + 3)))
    assert cal.gain('deploy_A') == pytest.approx(GAIN_A), 'each deployment has its own'
    cal.update('deploy_B', -0.5, +0.5)          # went the wrong way: clipped to the lowest ratio
    assert cal.logs['deploy_B'][-1] == pytest.approx(math.log(RangeCalibration.RATIO_LIMITS[0]))
    cal.update('side_swing', math.nan, -0.1)    # a swing has no law: ignored
    planned = plan_hop(CFG, R.UPSIDE_DOWN, 0.0, -1.0, G, SAFE, gains=cal)
    assert planned.torque_nm == pytest.approx(CFG.aim_fraction / (PER_NM_B * cal.gain('deploy_B')))


def test_a_swing_that_made_progress_is_not_escalated():
    core = _core()
    c = ControllerConfig()
    _ground(core, 20_000_000, R.HINGE_SIDE, position_x_m=-0.5)
    for key in ('g1', 'g2'):
        assert core.request_hop(HopMode.TRAVERSE, 0.0, 0.0, int(HopStart.WHEN_SETTLED), key=key, target_x_m=-1.0)[0]
    torques, t = [], 40_000_000
    for x_after in (-0.5 - 2 * max(CFG.min_progress_m, CFG.min_progress_fraction * 0.5), None):
        out = _ground(core, t, R.HINGE_SIDE, position_x_m=-0.5)
        assert out.state == S.HOP
        torques.append(core.hop_torque)
        out = _ground(core, t + 20_000_000, R.HINGE_SIDE, hinge_rad=c.open_rad, position_x_m=x_after or -0.5)
        t += 40_000_000
        if x_after is not None:
            _ground(core, t - 10_000_000, R.HINGE_SIDE, position_x_m=x_after)
    assert torques == pytest.approx([CFG.reposition_torque_nm] * 2)


@pytest.mark.parametrize('face', [R.UPSIDE_DOWN, R.HINGE_SIDE, R.FAR_SIDE])
def test_past_the_target_on_a_face_that_only_moves_away_it_holds(face):
    # started at 0 toward -1, now at -1.2: only the upright rover moves +X; from these faces any
    # swing throws it further -X, so it holds instead of running away
    p = plan_hop(CFG, face, -1.2, -1.0, G, SAFE, start_x_m=0.0)
    assert p.manoeuvre == 'hold' and p.torque_nm == 0.0
    # upright it comes back with deploy A; short of the target it goes on; start unknown: no hold
    assert plan_hop(CFG, R.UPRIGHT, -1.2, -1.0, G, SAFE, start_x_m=0.0).manoeuvre == 'deploy_A'
    assert plan_hop(CFG, face, -0.7, -1.0, G, SAFE, start_x_m=0.0).manoeuvre != 'hold'
    assert plan_hop(CFG, face, -1.2, -1.0, G, SAFE).manoeuvre != 'hold'
    # a +X traverse that has not reached its target yet keeps trying to change the face
    assert plan_hop(CFG, face, 0.5, 1.0, G, SAFE, start_x_m=0.0).torque_nm > 0.0


def test_the_controller_holds_past_the_target_and_ends_the_goal():
    core = _core()
    _ground(core, 20_000_000, R.UPSIDE_DOWN, position_x_m=0.0)
    for key in ('g1', 'g2'):
        assert core.request_hop(HopMode.TRAVERSE, 0.0, 0.0, int(HopStart.WHEN_SETTLED), key=key, target_x_m=-1.0)[0]
    out = _ground(core, 40_000_000, R.UPSIDE_DOWN, position_x_m=0.0)
    assert out.state == S.HOP                      # deploy B from the start
    _ground(core, 60_000_000, R.UPSIDE_DOWN, hinge_rad=ControllerConfig().open_rad, position_x_m=-1.3)
    finished = [_ground(core, t, R.UPSIDE_DOWN, position_x_m=-1.3) for t in (80_000_000, 100_000_000)]
    done = [o.hop_done for o in finished if o.hop_done is not None]
    assert done and done[-1].success and done[-1].reason.startswith('hold: past the target')
    assert core.state == S.CLOSED and not core.queue


def test_a_hop_ends_only_once_the_rover_has_stopped_sliding():
    # on the ground, not rotating, but the estimator sees a slide (no resting face): the hop
    # goes on; once it is still (a face known), it ends
    c = ControllerConfig()
    core = _core()
    _ground(core, 20_000_000, R.UPRIGHT)
    assert core.request_hop(HopMode.TORQUE, 1e-3, 0.0, int(HopStart.NOW))[0]
    t = 40_000_000
    core.tick(Inputs(t, attitude_rad=0.0, rate_radps=0.0, phase=Phase.IN_FLIGHT, hinge_rad=0.0,
                     time_to_landing_s=100.0, time_since_liftoff_s=0.0, resting=R.UNKNOWN))
    core.tick(Inputs(t + 20_000_000, attitude_rad=0.0, rate_radps=0.0, phase=Phase.IN_FLIGHT, hinge_rad=0.0,
                     time_to_landing_s=1.0, time_since_liftoff_s=0.02, resting=R.UNKNOWN))
    t += 40_000_000
    end = t + int((c.settle_s + 0.5 * c.resting_wait_s) * 1e9)
    while t < end:
        core.temperature(t, kelvin(30.0))
        assert _ground(core, t, R.UNKNOWN).state == S.CLOSE_BEFORE_LANDING
        t += 20_000_000
    core.temperature(t, kelvin(30.0))
    assert _ground(core, t, R.UPRIGHT).state == S.CLOSED


def test_a_deployment_whose_smallest_hop_would_overshoot_further_holds():
    smallest = CFG.min_torque_nm * PER_NM_B * GAIN_B         # about 0.25 m
    p = plan_hop(CFG, R.UPSIDE_DOWN, -0.89, -0.89 - 0.45 * smallest, G, SAFE, start_x_m=0.0)
    assert p.manoeuvre == 'hold' and p.torque_nm == 0.0
    p = plan_hop(CFG, R.UPSIDE_DOWN, -0.89, -0.89 - 0.6 * smallest, G, SAFE, start_x_m=0.0)
    assert p.manoeuvre == 'deploy_B' and p.torque_nm == CFG.min_torque_nm


def test_a_side_swing_that_would_end_past_the_window_is_made_gentler():
    # a far-side swing at 3e-4 N m moved 0.228-0.234 m in the -1 m traverses (the prior, 0.23 m):
    # 0.11 m short of the target it would end 0.12 m past it, outside the 0.1 m window (seed 6
    # did: -0.889 -> -1.117 m), so the torque is cut in proportion to the 0.11 m it has to go
    t = CFG.reposition_torque_nm
    assert SwingCalibration(CFG).reach_m(R.FAR_SIDE, t) == pytest.approx(0.23)
    p = plan_hop(CFG, R.FAR_SIDE, -0.89, -1.0, G, SAFE, start_x_m=0.0)
    assert p.manoeuvre == 'side_swing'
    assert p.torque_nm == pytest.approx(t * 0.11 / 0.23, rel=1e-9) and p.expected_dx_m == pytest.approx(-0.11)
    # 0.3 m short the full swing does not reach the target, 0.15 m short it ends 0.08 m past,
    # inside the window: the torque its reach was measured at stays
    for x in (-0.7, -0.85):
        p = plan_hop(CFG, R.FAR_SIDE, x, -1.0, G, SAFE, start_x_m=0.0)
        assert p.torque_nm == t and p.expected_dx_m == pytest.approx(-0.23)
    # never below the gentlest swing; a swing moving away (a +X traverse) is a face change: not cut
    assert plan_hop(CFG, R.FAR_SIDE, -0.8, -0.91, G, SAFE, start_x_m=0.0).torque_nm == pytest.approx(
        max(CFG.min_swing_torque_nm, t * 0.11 / 0.23))
    assert plan_hop(CFG, R.FAR_SIDE, 0.89, 1.0, G, SAFE, start_x_m=0.0).torque_nm == t


def test_a_side_swing_whose_gentlest_reach_would_end_further_from_the_target_holds():
    # learnt: four far-side swings went 0.9 m at 3e-4 N m -> the reach at 3e-4 N m is
    # 0.23^(2/6) 0.9^(4/6) = 0.571 m, at the gentlest 1.2e-4 N m 0.229 m: from 0.11 m short that
    # would end 0.119 m past, further than now
    cal = SwingCalibration(CFG)
    for _ in range(4):
        cal.update(R.FAR_SIDE, 'side_swing', CFG.reposition_torque_nm, -0.9)
    assert cal.reach_m(R.FAR_SIDE, CFG.min_swing_torque_nm) == pytest.approx(0.2285, abs=5e-4)
    p = plan_hop(CFG, R.FAR_SIDE, -0.89, -1.0, G, SAFE, start_x_m=0.0, swings=cal)
    assert p.manoeuvre == 'hold' and p.torque_nm == 0.0 and 'side swing' in p.reason
    # 0.2 m short the gentlest swing (0.2 / 0.571 x 3e-4 = 1.05e-4 N m is below it) ends 0.03 m
    # past, within the tolerance: it swings at that
    p = plan_hop(CFG, R.FAR_SIDE, -0.8, -1.0, G, SAFE, start_x_m=0.0, swings=cal)
    assert p.manoeuvre == 'side_swing' and p.torque_nm == CFG.min_swing_torque_nm


def test_a_side_swings_reach_is_learnt_from_the_swings_flown_off_that_face():
    cal = SwingCalibration(CFG)
    t = CFG.reposition_torque_nm
    for _ in range(2):                           # two far-side swings went 0.1 m at 3e-4 N m
        cal.update(R.FAR_SIDE, 'side_swing', t, -0.1)
    w = CFG.range_gain_weight
    assert cal.reach_m(R.FAR_SIDE, t) == pytest.approx(math.exp((w * math.log(0.23) + 2 * math.log(0.1)) / (w + 2)))
    assert cal.reach_m(R.FAR_SIDE, 3 * t) == pytest.approx(3 * cal.reach_m(R.FAR_SIDE, t)), 'proportional to T'
    assert cal.reach_m(R.HINGE_SIDE, t) == pytest.approx(CFG.hinge_side_swing_reach_m), 'each face its own'
    cal.update(R.HINGE_SIDE, 'side_swing', 3 * t, +0.059)    # tipped +X onto another face: not a reach
    cal.update(R.FAR_SIDE, 'deploy_B', t, -0.5)              # not a swing
    assert cal.logs[R.HINGE_SIDE] == [] and len(cal.logs[R.FAR_SIDE]) == 2
    # learnt (weight 2 + 2 swings): sqrt(0.23 x 0.1) = 0.152 m; 0.12 m short the full swing now
    # ends 0.03 m past, inside the window (with the prior's 0.23 m: 0.11 m past, made gentler)
    assert cal.reach_m(R.FAR_SIDE, t) == pytest.approx(math.sqrt(0.23 * 0.1), rel=1e-12)
    assert plan_hop(CFG, R.FAR_SIDE, -0.88, -1.0, G, SAFE, start_x_m=0.0, swings=cal).torque_nm == t
    assert plan_hop(CFG, R.FAR_SIDE, -0.88, -1.0, G, SAFE, start_x_m=0.0).torque_nm < t
    assert plan_hop(CFG, R.FAR_SIDE, -0.93, -1.0, G, SAFE, start_x_m=0.0, swings=cal).manoeuvre == 'at_target'


def test_the_controller_learns_a_side_swings_reach_from_the_dead_reckoning():
    core = _core()
    c = ControllerConfig()
    _ground(core, 20_000_000, R.FAR_SIDE, position_x_m=-0.3)
    assert core.request_hop(HopMode.TRAVERSE, 0.0, 0.0, int(HopStart.WHEN_SETTLED), key='g1', target_x_m=-1.0)[0]
    out = _ground(core, 40_000_000, R.FAR_SIDE, position_x_m=-0.3)
    assert out.state == S.HOP and core.hop_torque == pytest.approx(CFG.reposition_torque_nm)
    t = 60_000_000
    core.tick(Inputs(t, attitude_rad=0.0, rate_radps=0.0, phase=Phase.IN_FLIGHT, hinge_rad=0.0,
                     time_to_landing_s=100.0, time_since_liftoff_s=0.0, resting=R.UNKNOWN, position_x_m=-0.3))
    t += 20_000_000
    end = t + int((c.settle_s + c.resting_wait_s) * 1e9) + 200_000_000
    while t < end and core.state != S.CLOSED:
        core.temperature(t, kelvin(30.0))
        _ground(core, t, R.FAR_SIDE, position_x_m=-0.45)
        t += 20_000_000
    assert core.state == S.CLOSED
    assert core.swing_reach.logs[R.FAR_SIDE] == [pytest.approx(math.log(0.15 / CFG.reposition_torque_nm))]

"""ThermalControllerCore, the paper's Fig. 2 state machine, fed tick by tick at integer-ns time.

Every test drives the core through a `Rover` that feeds `Inputs` every 20 ms with a temperature
sample, so the tests read like the spec: "on the ground, hop, lift off facing space: OPEN".
"""
from __future__ import annotations

import math

import pytest

from deprover_control.params import ConfigError
from deprover_control.controller import (HINGE_STALL_LOAD_FACTOR, LANDED_STILL_S, LID_APPROACH_RAD, ControllerConfig, Inputs,
                                         PhaseEdges, ThermalControllerCore)
from deprover_control.enums import ControllerStateId as S
from deprover_control.enums import EventCode, HopMode, HopStart, MotorMode, Opcode, Phase, Severity, Status
from deprover_control.units import NS_PER_S, kelvin, seconds_to_ns

TICK_NS = 20_000_000                  # the 50 Hz control tick
CFG = ControllerConfig(multirate=False)   # every tick at 50 Hz (the period tests use their own)
TH1, TH2, H = CFG.theta_th1_rad, CFG.theta_th2_rad, CFG.hysteresis_rad
WARM_K = kelvin(20.0)                 # well inside every temperature limit and above the cold guard
FACING_SPACE = 0.0                    # theta_R = 0: radiator up, outside (th1 - h, th2 + h)
FACING_SURFACE = math.pi              # theta_R = pi: radiator down, inside (th1, th2)
FAR_LANDING_S = 100.0                 # predicted landing far beyond close_margin_s
HOP_TORQUE_NM = 0.05
# An angle step well above the ~1e-15 rad rounding of the band arithmetic (wrap, th - h) and far
# below every band width (h = 0.052 rad), so +-EPS_RAD lands on a definite side of a threshold.
EPS_RAD = 1e-6
# A temperature step well above the ~1e-13 K rounding of the K sums (243.15 + 10) and far below
# any margin between limits (>= 5 K).
EPS_K = 0.01
_KEEP = object()


class Rover:
    """Feeds the core like the node does: a temperature sample, then the assembled tick."""

    def __init__(self, cfg: ControllerConfig = CFG) -> None:
        self.cfg = cfg
        self.core = ThermalControllerCore(cfg)
        self.t = 0
        self.temp_k: float | None = WARM_K
        self.events = []
        self.hops = []

    def _collect(self, out):
        self.events.extend(out.events)
        if out.hop_done is not None:
            self.hops.append(out.hop_done)
        return out

    def tick(self, dt_ns: int = TICK_NS, temp_k=_KEEP, **fields):
        self.t += dt_ns
        temp = self.temp_k if temp_k is _KEEP else temp_k
        if temp is not None:
            self.core.temperature(self.t, temp)
        return self._collect(self.core.tick(Inputs(self.t, **fields)))

    def ground(self, dt_ns: int = TICK_NS, temp_k=_KEEP, **fields):
        base = dict(attitude_rad=FACING_SPACE, rate_radps=0.0, phase=Phase.ON_GROUND, hinge_rad=0.0)
        return self.tick(dt_ns, temp_k, **{**base, **fields})

    def flight(self, attitude_rad: float, dt_ns: int = TICK_NS, temp_k=_KEEP, **fields):
        base = dict(attitude_rad=attitude_rad, rate_radps=0.0, phase=Phase.IN_FLIGHT, hinge_rad=0.0,
                    time_to_landing_s=FAR_LANDING_S, time_since_liftoff_s=0.0)
        return self.tick(dt_ns, temp_k, **{**base, **fields})

    def check(self, at_ns: int):
        self.t = at_ns
        return self._collect(self.core.check(at_ns))

    def hop(self, torque_nm: float = HOP_TORQUE_NM) -> None:
        ok, why = self.core.request_hop(HopMode.TORQUE, torque_nm, 0.0)
        assert ok, why

    def into(self, state: S) -> 'Rover':
        """Drive a fresh rover into `state` the way the spec gets there."""
        self.ground()
        if state == S.SAFE:
            assert self.core.service(Opcode.SAFE, [])[0] == Status.OK
            self.check(self.t)
        elif state != S.CLOSED:
            self.hop()
            if state == S.HOP:
                self.ground()                        # one tick of push: flushes the CLOSED -> HOP event
            elif state == S.FLIGHT_CLOSED:
                self.flight(FACING_SURFACE)
            elif state in (S.OPEN, S.CLOSE_BEFORE_LANDING):
                self.flight(FACING_SPACE)
            if state == S.CLOSE_BEFORE_LANDING:
                self.flight(FACING_SPACE, time_to_landing_s=1.0)
        assert self.core.state == state, self.core.reason
        self.events.clear()
        return self


def transitions(events) -> list[tuple[S, S]]:
    return [(S(int(e.value('from_state'))), S(int(e.value('to_state'))))
            for e in events if e.code == EventCode.STATE_TRANSITION]


def the_transition(events):
    found = [e for e in events if e.code == EventCode.STATE_TRANSITION]
    assert len(found) == 1, found
    return found[0]


# ---------------------------------------------------------------------- the nominal path
def test_a_nominal_hop_walks_fig_2():
    r = Rover()
    r.ground()
    r.hop()
    r.ground()                                       # still pushing
    r.flight(FACING_SPACE)                           # lift-off facing space
    r.flight(FACING_SURFACE)                         # tumbles: radiator faces the surface
    r.flight(FACING_SPACE)
    r.flight(FACING_SPACE, time_to_landing_s=CFG.close_margin_s)
    r.ground(hinge_rad=0.0)                          # touchdown
    for _ in range(seconds_to_ns(CFG.settle_s) // TICK_NS):
        r.ground()
    assert transitions(r.events) == [(S.CLOSED, S.HOP), (S.HOP, S.OPEN), (S.OPEN, S.FLIGHT_CLOSED),
                                     (S.FLIGHT_CLOSED, S.OPEN), (S.OPEN, S.CLOSE_BEFORE_LANDING),
                                     (S.CLOSE_BEFORE_LANDING, S.CLOSED)]
    assert [h.success for h in r.hops] == [True]


COMMANDS = [
    # state, mode, target, max torque, max rate (HOP: the goal torque, its own limit)
    (S.CLOSED, MotorMode.OFF, 0.0, CFG.lid_torque_nm, CFG.lid_rate_radps),     # at rest, lid on its stop
    (S.HOP, MotorMode.TORQUE, HOP_TORQUE_NM, HOP_TORQUE_NM, 100.0),
    (S.OPEN, MotorMode.POSITION, math.pi, CFG.lid_torque_nm, CFG.lid_rate_radps),
    # lid settled closed in flight: pressed onto its stop, no angle loop
    (S.FLIGHT_CLOSED, MotorMode.TORQUE, -CFG.flight_hold_torque_nm, CFG.flight_hold_torque_nm, CFG.lid_rate_radps),
    (S.CLOSE_BEFORE_LANDING, MotorMode.TORQUE, -CFG.flight_hold_torque_nm, CFG.flight_hold_torque_nm,
     CFG.lid_rate_radps),
    (S.SAFE, MotorMode.OFF, 0.0, CFG.lid_torque_nm, CFG.lid_rate_radps),    # at rest, lid on its stop
]


@pytest.mark.parametrize('state, mode, target, max_torque, max_rate', COMMANDS, ids=[c[0].name for c in COMMANDS])
def test_each_state_commands_its_deployment(state, mode, target, max_torque, max_rate):
    cmd = Rover().into(state).core.command()
    # exact: the command copies configuration values, no arithmetic
    assert (cmd.mode, cmd.target, cmd.max_torque_nm, cmd.max_rate_radps) == (mode, target, max_torque, max_rate)


def test_closed_with_the_lid_off_its_stop_drives_it_closed():
    r = Rover().into(S.CLOSED)
    out = r.ground(hinge_rad=CFG.lid_settled_rad + EPS_RAD)
    assert (out.command.mode, out.command.target) == (MotorMode.POSITION, 0.0)
    out = r.ground(hinge_rad=0.0, hinge_rate_radps=2 * CFG.still_rate_radps)   # still moving
    assert out.command.mode == MotorMode.POSITION
    out = r.ground(hinge_rad=0.0, hinge_rate_radps=0.0)
    assert out.command.mode == MotorMode.OFF


# ---------------------------------------------------------------------- CLOSED -> HOP
def test_an_accepted_hop_goal_enters_hop_at_once():
    r = Rover().into(S.CLOSED)
    assert r.core.request_hop(HopMode.TORQUE, HOP_TORQUE_NM, 0.0) == (True, 'accepted')
    assert r.core.state == S.HOP
    assert transitions(r.ground().events) == [(S.CLOSED, S.HOP)]


def test_a_speed_goal_becomes_the_torque_of_the_speed_model():
    r = Rover().into(S.CLOSED)
    assert r.core.request_hop(HopMode.SPEED, 0.0, 0.2)[0]
    # v = c sqrt(T): T = (v / c)^2; 1e-15 relative: one rounding of the division and square
    assert r.core.command().target == pytest.approx((0.2 / CFG.speed_per_sqrt_torque) ** 2, rel=1e-15)


# ---------------------------------------------------------------------- HOP -> OPEN / FLIGHT_CLOSED
LIFTOFF = [
    ('facing space', FACING_SPACE, S.OPEN),
    ('facing the surface', FACING_SURFACE, S.FLIGHT_CLOSED),
    ('just outside the wide band below th1', TH1 - H - EPS_RAD, S.OPEN),
    ('just outside the wide band above th2', TH2 + H + EPS_RAD, S.OPEN),
    # the lid is still closed at lift-off, so it opens only outside (th1 - h, th2 + h)
    ('inside the hysteresis band below th1', TH1 - H / 2, S.FLIGHT_CLOSED),
    ('inside the hysteresis band above th2', TH2 + H / 2, S.FLIGHT_CLOSED),
    ('just inside (th1, th2)', TH1 + EPS_RAD, S.FLIGHT_CLOSED),
]


@pytest.mark.parametrize('attitude, state', [c[1:] for c in LIFTOFF], ids=[c[0] for c in LIFTOFF])
def test_liftoff_opens_only_when_the_radiator_faces_space(attitude, state):
    r = Rover().into(S.HOP)
    out = r.flight(attitude)
    assert out.state == state
    assert transitions(out.events) == [(S.HOP, state)]


def test_hop_stays_hop_while_pushing_on_the_ground():
    r = Rover().into(S.HOP)
    for _ in range(10):
        assert r.ground(hinge_rad=1.0).state == S.HOP


# ---------------------------------------------------------------------- OPEN <-> FLIGHT_CLOSED
HYSTERESIS = [
    # from, attitude, to
    (S.OPEN, TH1 + EPS_RAD, S.FLIGHT_CLOSED),          # open -> closed as soon as it enters (th1, th2)
    (S.OPEN, TH2 - EPS_RAD, S.FLIGHT_CLOSED),
    (S.OPEN, FACING_SURFACE, S.FLIGHT_CLOSED),
    (S.OPEN, TH1, S.OPEN),                             # the band is open: th1 itself is outside
    (S.OPEN, TH1 - EPS_RAD, S.OPEN),                   # in the hysteresis band: stays open
    (S.OPEN, TH2 + EPS_RAD, S.OPEN),
    (S.FLIGHT_CLOSED, TH1 - EPS_RAD, S.FLIGHT_CLOSED), # closed -> open only outside (th1 - h, th2 + h)
    (S.FLIGHT_CLOSED, TH1 - H + EPS_RAD, S.FLIGHT_CLOSED),
    (S.FLIGHT_CLOSED, TH1 - H - EPS_RAD, S.OPEN),
    (S.FLIGHT_CLOSED, TH2 + EPS_RAD, S.FLIGHT_CLOSED),
    (S.FLIGHT_CLOSED, TH2 + H - EPS_RAD, S.FLIGHT_CLOSED),
    (S.FLIGHT_CLOSED, TH2 + H + EPS_RAD, S.OPEN),
    (S.FLIGHT_CLOSED, -0.1, S.OPEN),                   # angles are wrapped: -0.1 is 2 pi - 0.1
    (S.FLIGHT_CLOSED, 3 * math.pi, S.FLIGHT_CLOSED),   # 3 pi is pi
]


@pytest.mark.parametrize('start, attitude, end', HYSTERESIS,
                         ids=[f'{a.name}-{x:.6f}-{b.name}' for a, x, b in HYSTERESIS])
def test_the_law_switches_with_hysteresis(start, attitude, end):
    r = Rover().into(start)
    out = r.flight(attitude)
    assert out.state == end
    assert transitions(out.events) == ([] if end == start else [(start, end)])


def test_the_lid_does_not_chatter_at_a_threshold():
    # estimator noise of +-h/2 around th1: open -> closed once, then it stays closed
    r = Rover().into(S.OPEN)
    for k in range(20):
        r.flight(TH1 + (H / 2 if k % 2 else -H / 2) + EPS_RAD)
    assert transitions(r.events) == [(S.OPEN, S.FLIGHT_CLOSED)]


@pytest.mark.parametrize('start', [S.FLIGHT_CLOSED, S.HOP], ids=lambda s: s.name)
def test_a_non_finite_attitude_never_opens_the_lid(start):
    r = Rover().into(start)
    out = r.flight(math.nan)
    assert out.state != S.OPEN
    assert out.command.target != CFG.open_rad


def test_thresholds_whose_hysteresis_band_wraps_the_circle_are_refused():
    # each value is in its own range (th1 in (0, 180), th2 in (180, 360), h in [0, 89]), but the
    # band (th1 - h, th2 + h) where a closed lid stays closed would wrap the circle: the law
    # would then judge a closed lid "not hot" facing the surface and chatter
    with pytest.raises(ConfigError, match='must not wrap the circle'):
        ControllerConfig(theta_th1_rad=math.radians(10.0), theta_th2_rad=math.radians(350.0),
                         hysteresis_rad=math.radians(15.0))


def test_set_thresholds_whose_band_wraps_the_circle_is_a_validation_error_and_changes_nothing():
    r = Rover().into(S.CLOSED)
    before = (r.core.law.theta_th1_rad, r.core.law.theta_th2_rad)
    status, message = r.core.service(Opcode.SET_THRESHOLDS, [0.01, 2 * math.pi - 0.01])
    assert status == Status.VALIDATION_ERROR and 'must not wrap the circle' in message
    assert (r.core.law.theta_th1_rad, r.core.law.theta_th2_rad) == before


# ---------------------------------------------------------------------- -> CLOSE_BEFORE_LANDING
MARGIN = [
    (CFG.close_margin_s, True),                                  # == margin closes
    (math.nextafter(CFG.close_margin_s, math.inf), False),       # one ulp later does not
    (0.0, True),
    (math.nan, False),                                           # no prediction: keep flying the law
]


@pytest.mark.parametrize('start', [S.OPEN, S.FLIGHT_CLOSED], ids=lambda s: s.name)
@pytest.mark.parametrize('ttl, closes', MARGIN, ids=['at margin', 'margin + ulp', 'zero', 'nan'])
def test_predicted_landing_within_the_margin_closes_before_landing(start, ttl, closes):
    r = Rover().into(start)
    out = r.flight(FACING_SPACE if start == S.OPEN else FACING_SURFACE, time_to_landing_s=ttl)
    assert out.state == (S.CLOSE_BEFORE_LANDING if closes else start)
    if closes:
        assert transitions(out.events) == [(start, S.CLOSE_BEFORE_LANDING)]
        # the lid (on its stop here) pressed closed
        assert (out.command.mode, out.command.target) == (MotorMode.TORQUE, -CFG.flight_hold_torque_nm)


@pytest.mark.parametrize('start', [S.OPEN, S.FLIGHT_CLOSED], ids=lambda s: s.name)
def test_an_early_touchdown_closes_before_landing(start):
    r = Rover().into(start)
    out = r.ground(rate_radps=1.0)                   # landed, still tumbling
    assert out.state == S.CLOSE_BEFORE_LANDING
    ev = the_transition(out.events)
    assert ev.severity == Severity.WARNING_LO
    assert 'touchdown before the predicted landing' in out.reason


# ---------------------------------------------------------------------- CLOSE_BEFORE_LANDING -> CLOSED
SETTLE_NS = seconds_to_ns(CFG.settle_s)


@pytest.mark.parametrize('offset_ns, state', [(-TICK_NS, S.CLOSE_BEFORE_LANDING), (-1, S.CLOSE_BEFORE_LANDING),
                                               (0, S.CLOSED)], ids=['settle - 1 tick', 'settle - 1 ns', 'settle'])
def test_close_before_landing_settles_exactly_settle_s_after_a_steady_touchdown(offset_ns, state):
    r = Rover().into(S.CLOSE_BEFORE_LANDING)
    r.ground()                                       # touchdown, steady from this tick on
    t_steady = r.t
    end = t_steady + SETTLE_NS + offset_ns
    while r.t + TICK_NS < end:
        assert r.ground().state == S.CLOSE_BEFORE_LANDING
    assert r.ground(dt_ns=end - r.t).state == state
    assert r.core.hops_completed == (1 if state == S.CLOSED else 0)


def test_a_tumbling_rover_on_the_ground_restarts_the_settle_time():
    r = Rover().into(S.CLOSE_BEFORE_LANDING)
    r.ground()
    for _ in range(SETTLE_NS // TICK_NS - 1):
        r.ground()
    r.ground(rate_radps=0.05)                        # |rate| >= 0.05 rad/s: not steady
    t_steady = r.t + TICK_NS
    while r.t + TICK_NS < t_steady + SETTLE_NS:
        assert r.ground().state == S.CLOSE_BEFORE_LANDING
    assert r.ground().state == S.CLOSED


TOL = CFG.closed_tolerance_rad
OUTCOME = [(0.0, True), (TOL - EPS_RAD, True), (TOL, True), (-TOL, True), (TOL + EPS_RAD, False),
           (-(TOL + EPS_RAD), False), (math.pi / 2, False)]


@pytest.mark.parametrize('hinge, success', OUTCOME, ids=[f'{h:.6f}' for h, _ in OUTCOME])
def test_the_hop_succeeds_iff_the_hinge_was_closed_at_touchdown(hinge, success):
    r = Rover().into(S.HOP)
    r.flight(FACING_SPACE, liftoff_v=(0.03, 0.04))
    t_liftoff = r.t
    r.flight(FACING_SPACE, time_to_landing_s=1.0)
    r.ground(hinge_rad=hinge)                        # touchdown: the hinge angle that counts
    t_touchdown = r.t
    for _ in range(SETTLE_NS // TICK_NS):
        r.ground(hinge_rad=0.0, position_x_m=0.123)  # closing later does not change the outcome
    assert r.core.state == S.CLOSED
    (outcome,) = r.hops
    assert outcome.success is success
    assert r.core.hops_completed == 1
    # exact integer-ns difference divided once; 1e-12 relative covers the float products
    flight_s = (t_touchdown - t_liftoff) / NS_PER_S
    assert outcome.flight_time_s == pytest.approx(flight_s, rel=1e-12)
    assert outcome.liftoff_speed_mps == pytest.approx(0.05, rel=1e-12)
    assert outcome.landing_x_m == 0.123                # the estimator's dead-reckoned x when it settled


def test_hops_completed_counts_each_settled_hop():
    r = Rover().into(S.CLOSED)
    for n in (1, 2):
        r.hop()
        r.flight(FACING_SPACE)
        r.flight(FACING_SPACE, time_to_landing_s=0.0)
        for _ in range(SETTLE_NS // TICK_NS + 1):
            r.ground()
        assert (r.core.state, r.core.hops_completed) == (S.CLOSED, n)


# ---------------------------------------------------------------------- HOP -> CLOSED (aborted)
SLOW_PUSH_RADPS = 2.0 * CFG.hop_stall_angle_rad / CFG.hop_stall_s   # moves, never near the end of travel in max_push_s


def test_hop_aborts_just_after_max_push_s_without_liftoff():
    r = Rover().into(S.CLOSED)
    r.hop()
    t_hop = r.t + TICK_NS                 # the push begins with the first tick after the goal
    end = t_hop + seconds_to_ns(CFG.max_push_s)
    while r.t < end:
        hinge = SLOW_PUSH_RADPS * (r.t - t_hop) / NS_PER_S
        assert r.ground(hinge_rad=hinge).state == S.HOP      # up to and including max_push_s exactly
    assert r.t == end
    out = r.ground(dt_ns=1, hinge_rad=SLOW_PUSH_RADPS * CFG.max_push_s)
    assert out.state == S.CLOSED
    assert the_transition(out.events).severity == Severity.WARNING_LO
    assert out.hop_done is not None and out.hop_done.success is False
    assert r.core.hops_completed == 0


# ---------------------------------------------------------------------- HOP -> SAFE (hinge stalled)
STALL_NS = seconds_to_ns(CFG.hop_stall_s)
LOAD_NM = CFG.rover.hinge_gravity_torque_nm
PUSH_NS = seconds_to_ns(CFG.max_push_s)


def _push(r: Rover, hinge_of_t, until_ns: int, **fields):
    """Ground ticks of a push, the hinge at hinge_of_t(s since the push began), while in HOP up
    to until_ns after the push began; the last output."""
    t_hop, out = r.t, None
    while r.t - t_hop < until_ns and r.core.state == S.HOP:
        out = r.ground(hinge_rad=hinge_of_t((r.t + TICK_NS - t_hop) / NS_PER_S), **fields)
    return out


def test_a_hinge_that_does_not_move_under_the_push_is_a_stall_at_hop_stall_s():
    r = Rover().into(S.CLOSED)
    r.hop()
    t_hop = r.t
    # the hinge at the push's first tick (0), then half the stall angle from it: too little
    out = _push(r, lambda t: 0.5 * CFG.hop_stall_angle_rad if t > TICK_NS / NS_PER_S else 0.0, PUSH_NS)
    assert out.state == S.SAFE and out.reason.startswith('hinge stalled')
    # the push began with the first tick after the goal (its command the first with the torque);
    # the stall at the first tick at or after hop_stall_s from there
    assert r.t - t_hop == TICK_NS + STALL_NS
    stall = [e for e in out.events if e.code == EventCode.HINGE_STALL]
    assert len(stall) == 1 and stall[0].severity == Severity.WARNING_HI
    assert stall[0].value('torque_nm') == HOP_TORQUE_NM
    assert stall[0].value('hinge_moved_rad') == pytest.approx(0.5 * CFG.hop_stall_angle_rad, rel=1e-12)
    assert stall[0].value('push_s') == CFG.hop_stall_s
    assert out.hop_done.success is False and 'hinge stalled' in out.hop_done.reason
    assert out.command.mode != MotorMode.TORQUE


def test_a_goal_sent_during_a_long_rest_tick_is_no_stall():
    """A NOW goal between ticks while the rover rests (the last command: motor off for a 5 s
    tick): the push begins at the next tick, not when the goal came."""
    r = Rover().into(S.CLOSED)
    r.ground()
    r.hop()
    out = r.ground(dt_ns=seconds_to_ns(CFG.rest_period_s))      # the rest tick the plant had already begun
    assert out.state == S.HOP and out.command.mode == MotorMode.TORQUE
    assert not [e for e in r.events if e.code == EventCode.HINGE_STALL]
    t0 = r.t
    out = _push(r, lambda t: 0.0, STALL_NS)                         # still, from that tick on: a stall
    assert out.state == S.SAFE and r.t - t0 == STALL_NS


def test_a_hinge_that_moved_and_then_stopped_is_no_stall_the_push_times_out():
    # later in a swing the ground can block the hinge (a body reaching it): not judged
    r = Rover().into(S.CLOSED)
    r.hop()
    out = _push(r, lambda t: 0.2 * min(t, 1.0), PUSH_NS + 2 * TICK_NS)   # the push from the first tick after the goal
    assert out.state == S.CLOSED and 'no lift-off' in out.hop_done.reason
    assert not [e for e in r.events if e.code == EventCode.HINGE_STALL]


@pytest.mark.parametrize('torque_nm, state', [
    (HINGE_STALL_LOAD_FACTOR * LOAD_NM, S.CLOSED),               # the weight may hold it: the push times out
    (HINGE_STALL_LOAD_FACTOR * LOAD_NM * (1 + 1e-9), S.SAFE)])   # above: a stall
def test_a_still_push_the_weight_could_hold_is_not_called_a_stall(torque_nm, state):
    r = Rover().into(S.CLOSED)
    r.hop(torque_nm)
    out = _push(r, lambda t: 0.0, PUSH_NS + 2 * TICK_NS)          # the push from the first tick after the goal
    assert out.state == state
    assert bool([e for e in r.events if e.code == EventCode.HINGE_STALL]) == (state == S.SAFE)


def test_without_fresh_encoder_samples_the_push_is_not_judged():
    r = Rover().into(S.CLOSED)
    r.hop()
    out = _push(r, lambda t: math.nan, STALL_NS + 10 * TICK_NS)
    assert out.state == S.HOP


def test_the_gravity_load_on_the_hinge_is_the_heavier_lever():
    # the default rover: B (0.96 kg, 0.12 x 0.096 m, the hinge at its corner) is the heavier lever
    assert LOAD_NM == pytest.approx(1e-4 * 9.80665 * 0.96 * math.hypot(0.06, 0.048), rel=1e-9)


END_OF_TRAVEL = CFG.open_rad - 0.05


# 1e-9 rad: above the rounding of pi - 0.05, so the hinge is on a definite side of the limit
@pytest.mark.parametrize('hinge, state', [(END_OF_TRAVEL - 1e-9, S.HOP), (END_OF_TRAVEL + 1e-9, S.CLOSED),
                                          (math.pi, S.CLOSED), (math.nan, S.HOP)],
                         ids=['before end', 'past end', 'fully open', 'nan ignored'])
def test_hop_aborts_when_the_hinge_nears_its_end_of_travel_on_the_ground(hinge, state):
    r = Rover().into(S.HOP)
    out = r.ground(hinge_rad=hinge)
    assert out.state == state
    if state == S.CLOSED:
        assert out.hop_done.success is False
        assert 'no lift-off' in out.hop_done.reason


# ---------------------------------------------------------------------- passive, cold guard
def test_a_passive_rover_keeps_the_lid_closed_in_flight():
    r = Rover(ControllerConfig(passive=True)).into(S.HOP)
    assert r.flight(FACING_SPACE).state == S.FLIGHT_CLOSED
    assert 'passive' in r.core.reason
    for attitude in (FACING_SPACE, TH1 - H - 0.1, TH2 + H + 0.1):
        assert r.flight(attitude).state == S.FLIGHT_CLOSED
    assert r.flight(FACING_SPACE, time_to_landing_s=0.0).state == S.CLOSE_BEFORE_LANDING


GUARD_K = CFG.temp_min_k + CFG.cold_guard_margin_k
RELEASE_K = CFG.temp_min_k + CFG.cold_release_margin_k


def test_the_cold_guard_thresholds_are_temp_min_plus_the_margins():
    # -30 degC + 10 K and + 15 K; 1e-9 K: K sums round at 1e-13
    assert (CFG.law.cold_guard_k, CFG.law.cold_release_k) == (pytest.approx(kelvin(-20.0), abs=1e-9),
                                                              pytest.approx(kelvin(-15.0), abs=1e-9))


@pytest.mark.parametrize('temp_k, state', [(GUARD_K - EPS_K, S.FLIGHT_CLOSED), (GUARD_K + EPS_K, S.OPEN)],
                         ids=['below guard', 'above guard'])
def test_the_cold_guard_holds_the_lid_closed_at_liftoff(temp_k, state):
    r = Rover().into(S.HOP)
    out = r.flight(FACING_SPACE, temp_k=temp_k)
    assert out.state == state
    if state == S.FLIGHT_CLOSED:
        assert 'cold guard' in out.reason


def test_the_cold_guard_releases_only_above_temp_min_plus_the_release_margin():
    r = Rover().into(S.HOP)
    r.temp_k = GUARD_K - EPS_K
    assert r.flight(FACING_SPACE).state == S.FLIGHT_CLOSED
    for temp_k in (GUARD_K + EPS_K, (GUARD_K + RELEASE_K) / 2, RELEASE_K - EPS_K):
        r.temp_k = temp_k
        assert r.flight(FACING_SPACE).state == S.FLIGHT_CLOSED, temp_k
    r.temp_k = RELEASE_K + EPS_K
    assert r.flight(FACING_SPACE).state == S.OPEN


def test_the_cold_guard_closes_an_open_lid():
    r = Rover().into(S.OPEN)
    assert r.flight(FACING_SPACE, temp_k=GUARD_K + EPS_K).state == S.OPEN
    out = r.flight(FACING_SPACE, temp_k=GUARD_K - EPS_K)
    assert out.state == S.FLIGHT_CLOSED
    assert 'cold guard' in out.reason


# ---------------------------------------------------------------------- -> SAFE
ATT_STALE_NS = seconds_to_ns(CFG.attitude_stale_s)
TEMP_STALE_NS = seconds_to_ns(CFG.temperature_stale_s)


def _safe_command(r):
    assert r.core.service(Opcode.SAFE, []) == (Status.OK, 'SAFE: closed and holding')
    return r.check(r.t)


SAFE_CAUSES = [
    ('attitude stale', lambda r: r.check(r.t + ATT_STALE_NS + 1), 'attitude estimate stale'),
    ('attitude NaN is not fresh', lambda r: r.ground(dt_ns=ATT_STALE_NS + 1, attitude_rad=math.nan),
     'attitude estimate stale'),
    ('temperature stale', lambda r: r.ground(dt_ns=TEMP_STALE_NS + 1, temp_k=None), 'temperature stale'),
    ('temperature NaN', lambda r: r.ground(temp_k=math.nan), 'temperature sensor out of range'),
    ('temperature inf', lambda r: r.ground(temp_k=math.inf), 'temperature sensor out of range'),
    ('below sensor range', lambda r: r.ground(temp_k=CFG.sensor_temp_min_k - EPS_K), 'temperature sensor out of range'),
    ('above sensor range', lambda r: r.ground(temp_k=CFG.sensor_temp_max_k + EPS_K), 'temperature sensor out of range'),
    # the sensor range is closed: its ends are readings, judged against the SAFE limits
    ('at sensor min', lambda r: r.ground(temp_k=CFG.sensor_temp_min_k), 'under-temperature'),
    ('at sensor max', lambda r: r.ground(temp_k=CFG.sensor_temp_max_k), 'over-temperature'),
    ('over-temperature', lambda r: r.ground(temp_k=CFG.safe_temp_max_k + EPS_K), 'over-temperature'),
    ('under-temperature', lambda r: r.ground(temp_k=CFG.safe_temp_min_k - EPS_K), 'under-temperature'),
    ('SAFE command', _safe_command, 'SAFE commanded'),
]


@pytest.mark.parametrize('cause, reason', [(c[1], c[2]) for c in SAFE_CAUSES], ids=[c[0] for c in SAFE_CAUSES])
def test_each_fault_enters_safe_with_a_warning_hi_transition_event(cause, reason):
    r = Rover().into(S.CLOSED)
    out = cause(r)
    assert out.state == S.SAFE
    assert reason in out.reason
    ev = the_transition(out.events)
    assert ev.severity == Severity.WARNING_HI
    assert (ev.value('from_state'), ev.value('to_state')) == (float(S.CLOSED), float(S.SAFE))
    # at rest with the lid on its stop the stop holds it (motor off), as in CLOSED
    assert out.command.mode == MotorMode.OFF and out.command.target == 0.0


def test_safe_drives_an_open_lid_closed_and_holds_it_off_only_at_rest():
    r = Rover().into(S.SAFE)
    out = r.ground(hinge_rad=1.0)
    assert (out.state, out.command.mode, out.command.target) == (S.SAFE, MotorMode.POSITION, 0.0)
    out = r.flight(FACING_SPACE)
    assert (out.command.mode, out.command.target) == (MotorMode.POSITION, 0.0)
    out = r.ground(hinge_rad=0.0, hinge_rate_radps=0.0)
    assert (out.state, out.command.mode) == (S.SAFE, MotorMode.OFF)


NOT_YET = [
    ('attitude exactly attitude_stale_s old', lambda r: r.check(r.t + ATT_STALE_NS)),
    ('temperature exactly temperature_stale_s old', lambda r: r.ground(dt_ns=TEMP_STALE_NS, temp_k=None)),
    ('temperature at safe max', lambda r: r.ground(temp_k=CFG.safe_temp_max_k)),
    ('temperature at safe min', lambda r: r.ground(temp_k=CFG.safe_temp_min_k)),
]


@pytest.mark.parametrize('at_limit', [c[1] for c in NOT_YET], ids=[c[0] for c in NOT_YET])
def test_a_limit_reached_exactly_is_not_a_fault(at_limit):
    r = Rover().into(S.CLOSED)
    out = at_limit(r)
    assert out.state == S.CLOSED, out.reason
    assert out.events == []


def test_an_attitude_never_received_is_stale_attitude_stale_s_after_the_first_tick():
    r = Rover()
    t0 = 7 * TICK_NS                                 # the first tick, not t = 0, starts the clock
    r.core.temperature(t0, WARM_K)
    assert r.check(t0).state == S.CLOSED
    assert r.check(t0 + ATT_STALE_NS).state == S.CLOSED
    out = r.check(t0 + ATT_STALE_NS + 1)
    assert out.state == S.SAFE
    assert 'never received' in out.reason


@pytest.mark.parametrize('start', [S.HOP, S.OPEN, S.FLIGHT_CLOSED, S.CLOSE_BEFORE_LANDING], ids=lambda s: s.name)
def test_safe_command_while_hopping_reports_a_failed_hop(start):
    r = Rover().into(start)
    out = _safe_command(r)
    assert out.state == S.SAFE
    assert (ev := the_transition(out.events)).severity == Severity.WARNING_HI
    assert ev.value('from_state') == float(start)
    assert out.hop_done is not None
    assert (out.hop_done.success, out.hop_done.reason) == (False, 'SAFE commanded')


def test_a_fault_in_flight_reports_a_failed_hop():
    r = Rover().into(S.OPEN)
    out = r.flight(FACING_SPACE, temp_k=CFG.safe_temp_max_k + EPS_K)
    assert out.state == S.SAFE
    assert out.hop_done.success is False
    assert out.hop_done.reason.startswith('SAFE: over-temperature')


def test_safe_holds_whatever_the_inputs():
    r = Rover().into(S.SAFE)
    for _ in range(10):
        assert r.flight(FACING_SPACE).state == S.SAFE
    assert r.events == []


# ---------------------------------------------------------------------- RESET
@pytest.mark.parametrize('state, status, message', [
    (S.CLOSED, Status.OK, 'not in SAFE'),
    (S.HOP, Status.BUSY, 'hopping (state HOP)'),
    (S.OPEN, Status.BUSY, 'hopping (state OPEN)'),
    (S.FLIGHT_CLOSED, Status.BUSY, 'hopping (state FLIGHT_CLOSED)'),
    (S.CLOSE_BEFORE_LANDING, Status.BUSY, 'hopping (state CLOSE_BEFORE_LANDING)'),
])
def test_reset_outside_safe_changes_nothing(state, status, message):
    r = Rover().into(state)
    assert r.core.service(Opcode.RESET, []) == (status, message)
    assert r.core.state == state


RESET_FAULTS = [
    ('over-temperature', lambda r: r.ground(temp_k=CFG.safe_temp_max_k + EPS_K), 'over-temperature'),
    ('attitude stale', lambda r: r.check(r.t + ATT_STALE_NS + 1), 'attitude estimate stale'),
    ('temperature NaN', lambda r: r.ground(temp_k=math.nan), 'sensor out of range'),
]


@pytest.mark.parametrize('fault, why', [c[1:] for c in RESET_FAULTS], ids=[c[0] for c in RESET_FAULTS])
def test_reset_in_safe_with_the_fault_still_present_fails(fault, why):
    r = Rover().into(S.CLOSED)
    assert fault(r).state == S.SAFE
    status, message = r.core.service(Opcode.RESET, [])
    assert status == Status.EXECUTION_ERROR
    assert message.startswith('cannot leave SAFE') and why in message
    assert r.core.state == S.SAFE


@pytest.mark.parametrize('fault', [c[1] for c in RESET_FAULTS] + [_safe_command],
                         ids=[c[0] for c in RESET_FAULTS] + ['SAFE command'])
def test_reset_in_safe_with_fresh_inputs_in_limits_closes(fault):
    r = Rover().into(S.CLOSED)
    assert fault(r).state == S.SAFE
    r.events.clear()
    r.ground()                                       # fresh attitude and temperature, in limits
    assert r.core.service(Opcode.RESET, []) == (Status.OK, 'CLOSED')
    assert r.core.state == S.CLOSED
    assert transitions(r.ground().events) == [(S.SAFE, S.CLOSED)]
    r.hop()                                          # and it can hop again


# ---------------------------------------------------------------------- SET_THRESHOLDS and other opcodes
BAD_THRESHOLDS = [
    ('no args', []), ('one arg', [1.0]), ('three args', [1.0, 4.0, 5.0]),
    ('nan', [math.nan, 4.0]), ('inf', [1.0, math.inf]), ('-inf', [-math.inf, 4.0]),
    ('th1 = 0', [0.0, 4.0]), ('th1 < 0', [-0.1, 4.0]), ('th1 = pi', [math.pi, 4.0]), ('th1 > pi', [3.5, 4.0]),
    ('th2 = pi', [1.0, math.pi]), ('th2 < pi', [1.0, 3.0]), ('th2 = 2 pi', [1.0, 2 * math.pi]),
    ('th2 > 2 pi', [1.0, 7.0]),
]


@pytest.mark.parametrize('args', [c[1] for c in BAD_THRESHOLDS], ids=[c[0] for c in BAD_THRESHOLDS])
def test_set_thresholds_rejects_invalid_args_and_changes_nothing(args):
    r = Rover().into(S.CLOSED)
    status, _ = r.core.service(Opcode.SET_THRESHOLDS, args)
    assert status == Status.VALIDATION_ERROR
    assert r.core.law == CFG.law
    assert r.ground().events == []


def test_set_thresholds_sets_the_law_and_reports_it():
    r = Rover().into(S.CLOSED)
    assert r.core.service(Opcode.SET_THRESHOLDS, [1.0, 5.0]) == (Status.OK, 'thresholds set')
    law = r.core.law
    assert (law.theta_th1_rad, law.theta_th2_rad) == (1.0, 5.0)
    assert (law.hysteresis_rad, law.cold_guard_k, law.cold_release_k) == (CFG.law.hysteresis_rad, CFG.law.cold_guard_k,
                                                                          CFG.law.cold_release_k)
    (ev,) = r.ground().events
    assert (ev.code, ev.severity) == (EventCode.THRESHOLDS_SET, Severity.ACTIVITY_HI)
    assert dict(ev.values) == {'theta_th1_rad': 1.0, 'theta_th2_rad': 5.0}


def test_new_thresholds_govern_the_next_flight():
    # 1.2 rad (68.8 deg) is outside the default wide band (70.2 deg ..) but inside the new (1, 5) rad
    assert Rover().into(S.HOP).flight(1.2).state == S.OPEN
    r = Rover().into(S.CLOSED)
    r.core.service(Opcode.SET_THRESHOLDS, [1.0, 5.0])
    r.hop()
    assert r.flight(1.2).state == S.FLIGHT_CLOSED


@pytest.mark.parametrize('opcode', [4, 99, -1])
def test_an_unknown_opcode_is_a_validation_error(opcode):
    r = Rover().into(S.CLOSED)
    status, message = r.core.service(opcode, [])
    assert status == Status.VALIDATION_ERROR
    assert f'opcode = {opcode}' in message
    assert r.core.state == S.CLOSED


def test_noop_is_ok_and_does_nothing():
    r = Rover().into(S.OPEN)
    assert r.core.service(Opcode.NOOP, []) == (Status.OK, 'noop')
    assert r.core.state == S.OPEN


# ---------------------------------------------------------------------- hop goal validation
ESCAPE_CFG = ControllerConfig(max_hop_torque_nm=1.0)     # the escape check, not the torque limit, binds
V_ESC = ESCAPE_CFG.escape_velocity_mps
C = ESCAPE_CFG.speed_per_sqrt_torque
T_ESC = (V_ESC / C) ** 2


def _below_escape(t: float) -> float:
    while C * math.sqrt(t) >= V_ESC:
        t = math.nextafter(t, 0.0)
    return t


def test_the_escape_torque_predicts_exactly_the_escape_velocity():
    # the premise of the boundary rows below: c sqrt(T_ESC) rounds to v_esc itself
    assert C * math.sqrt(T_ESC) == V_ESC
    assert C * math.sqrt(_below_escape(T_ESC)) < V_ESC


MAX_T = CFG.max_hop_torque_nm
BAD_GOALS = [
    # id, config, mode, torque, speed, reason
    ('torque 0', CFG, HopMode.TORQUE, 0.0, 0.0, 'torque_nm'),
    ('torque < 0', CFG, HopMode.TORQUE, -0.01, 0.0, 'torque_nm'),
    ('torque nan', CFG, HopMode.TORQUE, math.nan, 0.0, 'torque_nm'),
    ('torque inf', CFG, HopMode.TORQUE, math.inf, 0.0, 'torque_nm'),
    ('torque above max', CFG, HopMode.TORQUE, math.nextafter(MAX_T, 1.0), 0.0, 'torque_nm'),
    ('speed 0', CFG, HopMode.SPEED, 0.0, 0.0, 'target_speed_mps'),
    ('speed < 0', CFG, HopMode.SPEED, 0.0, -0.1, 'target_speed_mps'),
    ('speed nan', CFG, HopMode.SPEED, 0.0, math.nan, 'target_speed_mps'),
    ('speed needs too much torque', CFG, HopMode.SPEED, 0.0,
     CFG.speed_per_sqrt_torque * math.sqrt(MAX_T) * 1.001, 'above the limit'),
    ('unknown mode 3', CFG, 3, 0.05, 0.1, 'mode = 3'),
    ('unknown mode -1', CFG, -1, 0.05, 0.1, 'mode = -1'),
    ('speed at escape', ESCAPE_CFG, HopMode.TORQUE, T_ESC, 0.0, 'escape velocity'),
    ('speed above escape', ESCAPE_CFG, HopMode.TORQUE, math.nextafter(T_ESC, 1.0), 0.0, 'escape velocity'),
    ('speed goal at escape', ESCAPE_CFG, HopMode.SPEED, 0.0, V_ESC * 1.001, 'escape velocity'),
]


@pytest.mark.parametrize('cfg, mode, torque, speed, why', [c[1:] for c in BAD_GOALS], ids=[c[0] for c in BAD_GOALS])
def test_an_invalid_hop_goal_is_rejected(cfg, mode, torque, speed, why):
    r = Rover(cfg).into(S.CLOSED)
    ok, reason = r.core.request_hop(mode, torque, speed)
    assert not ok
    assert why in reason
    assert r.core.state == S.CLOSED
    assert r.ground().events == []


GOOD_GOALS = [
    ('torque at max', CFG, HopMode.TORQUE, MAX_T, 0.0),
    ('tiny torque', CFG, HopMode.TORQUE, 1e-9, 0.0),
    ('speed', CFG, HopMode.SPEED, 0.0, 0.2),
    ('just below escape', ESCAPE_CFG, HopMode.TORQUE, _below_escape(T_ESC), 0.0),
]


@pytest.mark.parametrize('cfg, mode, torque, speed', [c[1:] for c in GOOD_GOALS], ids=[c[0] for c in GOOD_GOALS])
def test_a_valid_hop_goal_is_accepted(cfg, mode, torque, speed):
    r = Rover(cfg).into(S.CLOSED)
    assert r.core.request_hop(mode, torque, speed) == (True, 'accepted')
    assert r.core.state == S.HOP


@pytest.mark.parametrize('state', [S.HOP, S.OPEN, S.FLIGHT_CLOSED, S.CLOSE_BEFORE_LANDING], ids=lambda s: s.name)
def test_a_hop_goal_while_hopping_is_rejected(state):
    r = Rover().into(state)
    ok, reason = r.core.request_hop(HopMode.TORQUE, HOP_TORQUE_NM, 0.0)
    assert (ok, reason) == (False, f'already hopping (state {state.name})')
    assert r.core.state == state


def test_a_hop_goal_outside_closed_is_rejected():
    r = Rover().into(S.SAFE)
    ok, reason = r.core.request_hop(HopMode.TORQUE, HOP_TORQUE_NM, 0.0)
    assert not ok and reason.startswith('not ready: state SAFE')


def test_a_hop_goal_off_the_ground_is_rejected():
    r = Rover().into(S.CLOSED)
    r.flight(FACING_SPACE)                           # a bounce lifted the closed rover
    assert r.core.state == S.CLOSED
    assert r.core.request_hop(HopMode.TORQUE, HOP_TORQUE_NM, 0.0) == (False, 'not on the ground')


# ---------------------------------------------------------------------- PhaseEdges
G, F = Phase.ON_GROUND, Phase.IN_FLIGHT
EDGES = [
    # id, phases fed, (lift-off, touchdown) at each, phase after each
    ('stays on the ground', [G, G], [(False, False)] * 2, [G, G]),
    ('lift-off', [G, F], [(False, False), (True, False)], [G, F]),
    ('lift-off from the start', [F], [(True, False)], [F]),
    ('in flight is no new edge', [F, F], [(True, False), (False, False)], [F, F]),
    ('touchdown', [F, G], [(True, False), (False, True)], [F, G]),
    ('None changes nothing', [F, None, G], [(True, False), (False, False), (False, True)], [F, F, G]),
    ('None on the ground', [None, F], [(False, False), (True, False)], [G, F]),
    ('an int phase', [1, 0], [(True, False), (False, True)], [F, G]),
]


@pytest.mark.parametrize('phases, edges, after', [c[1:] for c in EDGES], ids=[c[0] for c in EDGES])
def test_phase_edges(phases, edges, after):
    pe = PhaseEdges()
    got_edges, got_after = [], []
    for p in phases:
        got_edges.append(pe.update(p))
        got_after.append(pe.phase)
    assert (got_edges, got_after) == (edges, after)


def test_a_tick_without_phase_keeps_a_flying_rover_in_flight():
    r = Rover().into(S.OPEN)
    out = r.tick(attitude_rad=FACING_SPACE, phase=None)
    assert out.state == S.OPEN
    assert r.core.phase == Phase.IN_FLIGHT


# ---------------------------------------------------------------------- scheduled goals (queue)
MULTI = ControllerConfig()                 # the multi-rate schedule (the default)


def _queue(r: Rover, start: HopStart, at_s: float = 0.0, key: str = 'g') -> None:
    ok, why = r.core.request_hop(HopMode.TORQUE, HOP_TORQUE_NM, 0.0, start, at_s, key)
    assert ok, why


def test_a_goal_at_a_sim_time_starts_at_the_first_tick_at_or_after_it():
    r = Rover().into(S.CLOSED)
    _queue(r, HopStart.AT_TIME, at_s=0.1)
    states = []
    while r.t < seconds_to_ns(0.12):
        states.append((r.t + TICK_NS, r.ground().state))
    started = [t for t, st in states if st == S.HOP]
    assert started[0] == seconds_to_ns(0.1)


def test_goals_when_settled_start_one_after_the_other_in_order():
    r = Rover().into(S.CLOSED)
    _queue(r, HopStart.WHEN_SETTLED, key='first')
    _queue(r, HopStart.WHEN_SETTLED, key='second')
    out = r.ground()
    assert out.state == S.HOP and out.hop_started == 'first' and [g.key for g in r.core.queue] == ['second']


def test_a_goal_now_is_refused_while_goals_are_queued_and_a_passed_time_is_refused():
    r = Rover().into(S.CLOSED)
    r.ground()
    _queue(r, HopStart.AT_TIME, at_s=100.0)
    ok, why = r.core.request_hop(HopMode.TORQUE, HOP_TORQUE_NM, 0.0, HopStart.NOW)
    assert not ok and 'queued goal(s) come first' in why
    ok, why = r.core.request_hop(HopMode.TORQUE, HOP_TORQUE_NM, 0.0, HopStart.AT_TIME, 0.0)
    assert not ok and 'has passed' in why


def test_safe_aborts_the_queued_goals():
    r = Rover().into(S.CLOSED)
    _queue(r, HopStart.AT_TIME, at_s=100.0, key='a')
    _queue(r, HopStart.AT_TIME, at_s=200.0, key='b')
    r.core.service(Opcode.SAFE, [])
    out = r.ground()
    assert out.aborted == ['a', 'b'] and r.core.queue == []
    assert EventCode.GOALS_ABORTED in [e.code for e in out.events]


def test_a_lost_input_enters_safe_at_once_naming_it():
    r = Rover().into(S.OPEN)
    r.core.input_lost('attitude estimate stale', '/attitude')
    out = r.flight(FACING_SPACE)
    assert out.state == S.SAFE and out.reason == 'attitude estimate stale (/attitude lost: lockstep timeout)'
    assert r.hops and not r.hops[-1].success


# ---------------------------------------------------------------------- the control period
def test_the_period_is_fast_while_hopping_and_long_at_rest():
    r = Rover(MULTI).into(S.CLOSED)
    assert r.ground().period_ns == seconds_to_ns(MULTI.rest_period_s)
    r.hop()
    assert r.ground().period_ns == seconds_to_ns(MULTI.fast_period_s)


def test_at_rest_the_period_ends_at_the_next_scheduled_goal():
    r = Rover(MULTI).into(S.CLOSED)
    _queue(r, HopStart.AT_TIME, at_s=1.0)
    out = r.ground()
    assert r.t + out.period_ns == seconds_to_ns(1.0)


def test_in_flight_the_period_ends_at_the_close_margin_and_the_next_switch():
    r = Rover(MULTI).into(S.FLIGHT_CLOSED)                  # closed, settled: the flight period
    out = r.flight(FACING_SURFACE, hinge_rad=0.0, hinge_rate_radps=0.0, time_to_landing_s=100.0)
    assert out.period_ns == seconds_to_ns(MULTI.flight_period_s)
    out = r.flight(FACING_SURFACE, hinge_rad=0.0, hinge_rate_radps=0.0, time_to_landing_s=MULTI.close_margin_s + 0.1)
    assert out.period_ns == seconds_to_ns(0.1)
    r = Rover(MULTI).into(S.OPEN)                           # open, held by the loop: the lid period
    out = r.flight(FACING_SPACE, hinge_rad=math.pi, hinge_rate_radps=0.0, time_to_landing_s=100.0)
    assert out.period_ns == seconds_to_ns(MULTI.flight_lid_period_s)
    # turning toward th1 at 0.2 rad/s from 0.01 rad before it: the next tick at the switch
    out = r.flight(TH1 - 0.01, hinge_rad=math.pi, hinge_rate_radps=0.0, rate_radps=0.2)
    assert out.period_ns == seconds_to_ns(0.01 / 0.2)


def test_a_slew_in_flight_ticks_at_the_flight_lid_period_its_last_degrees_onto_the_stop_and_on_the_ground_fast():
    slow = seconds_to_ns(MULTI.flight_lid_period_s)
    r = Rover(MULTI).into(S.OPEN)                                   # opening: the lid period all the way
    assert r.flight(FACING_SPACE, hinge_rad=math.pi / 2, hinge_rate_radps=0.5).period_ns == slow
    assert r.flight(FACING_SPACE, hinge_rad=math.pi - 1e-3, hinge_rate_radps=0.05).period_ns == slow
    # a slew never steps over the close margin
    out = r.flight(FACING_SPACE, hinge_rad=2.0, hinge_rate_radps=0.5, time_to_landing_s=MULTI.close_margin_s + 0.07)
    assert out.period_ns == seconds_to_ns(0.07)
    r = Rover(MULTI).into(S.FLIGHT_CLOSED)                          # closing
    assert r.flight(FACING_SURFACE, hinge_rad=2.0, hinge_rate_radps=-0.5).period_ns == slow
    # 0.05 rad before its last LID_APPROACH_RAD at 0.5 rad/s: the next tick where that begins
    out = r.flight(FACING_SURFACE, hinge_rad=LID_APPROACH_RAD + 0.05, hinge_rate_radps=-0.5)
    assert out.period_ns == seconds_to_ns(0.05 / 0.5)
    out = r.flight(FACING_SURFACE, hinge_rad=LID_APPROACH_RAD - 1e-3, hinge_rate_radps=-0.05)
    assert out.period_ns == seconds_to_ns(MULTI.fast_period_s)
    # moving away from the stop (thrown by the spin): the slow period, no shortening
    assert r.flight(FACING_SURFACE, hinge_rad=0.5, hinge_rate_radps=0.3).period_ns == slow
    r = Rover(MULTI).into(S.CLOSE_BEFORE_LANDING)                   # closing before landing: the same
    assert r.flight(FACING_SURFACE, hinge_rad=2.0, hinge_rate_radps=-0.5, time_to_landing_s=5.0).period_ns == slow
    assert r.flight(FACING_SURFACE, hinge_rad=0.04, hinge_rate_radps=-0.05).period_ns == seconds_to_ns(0.02)
    # the lid moving on the ground: fast
    assert r.ground(hinge_rad=0.3, hinge_rate_radps=-0.3, rate_radps=0.3).period_ns == seconds_to_ns(0.02)
    r50 = Rover().into(S.CLOSED)
    assert r50.ground().period_ns == seconds_to_ns(CFG.fast_period_s)


def test_closed_before_landing_the_flights_coast_to_the_predicted_touchdown_and_the_landing_is_fast():
    r = Rover(MULTI).into(S.CLOSE_BEFORE_LANDING)
    out = r.flight(FACING_SURFACE, hinge_rad=0.0, hinge_rate_radps=0.0)      # the landing far off
    assert out.period_ns == seconds_to_ns(MULTI.flight_period_s)
    out = r.flight(FACING_SURFACE, hinge_rad=0.0, hinge_rate_radps=0.0, time_to_landing_s=0.3)
    assert out.period_ns == seconds_to_ns(0.3)                               # a tick at the predicted touchdown
    out = r.flight(FACING_SURFACE, hinge_rad=0.0, hinge_rate_radps=0.0, time_to_landing_s=0.0)
    assert out.period_ns == seconds_to_ns(MULTI.fast_period_s)               # the landing to come
    out = r.flight(FACING_SURFACE, hinge_rad=0.02, hinge_rate_radps=0.1, time_to_landing_s=3.0)
    assert out.period_ns == seconds_to_ns(MULTI.fast_period_s)               # the lid off its stop: the loop
    assert out.command.mode == MotorMode.POSITION
    r.ground(hinge_rad=0.0, rate_radps=0.3)                                   # touchdown
    out = r.flight(FACING_SURFACE, hinge_rad=0.0, hinge_rate_radps=0.0)      # a bounce flight
    assert out.state == S.CLOSE_BEFORE_LANDING and out.period_ns == seconds_to_ns(MULTI.flight_period_s)
    assert r.ground(hinge_rad=0.0, rate_radps=0.3).period_ns == seconds_to_ns(MULTI.fast_period_s)


def test_landed_and_still_for_landed_still_s_the_motor_is_off_at_any_rate_and_the_period_is_the_settle_period():
    still = int(LANDED_STILL_S * 50)                                              # ticks of LANDED_STILL_S
    for cfg in (CFG, MULTI):
        r = Rover(cfg).into(S.CLOSE_BEFORE_LANDING)
        r.ground(hinge_rad=0.0, rate_radps=0.3)                                   # touchdown, rocking
        assert r.ground(hinge_rad=0.0, rate_radps=0.3).command.mode == MotorMode.POSITION
        ticks = [r.ground(hinge_rad=0.0, hinge_rate_radps=0.0) for _ in range(still + 1)]   # not rotating: sliding
        assert [o.command.mode for o in ticks] == [MotorMode.POSITION] * still + [MotorMode.OFF]
        assert [o.period_ns for o in ticks[:-1]] == [seconds_to_ns(cfg.fast_period_s)] * still
        settle = cfg.settle_period_s if cfg.multirate else cfg.fast_period_s
        assert ticks[-1].state == S.CLOSE_BEFORE_LANDING and ticks[-1].period_ns == seconds_to_ns(settle)
        out = r.ground(hinge_rad=0.01, hinge_rate_radps=0.01)                     # the lid knocked off its stop
        assert out.command.mode == MotorMode.POSITION and out.period_ns == seconds_to_ns(cfg.fast_period_s)
        out = r.ground(hinge_rad=0.0, hinge_rate_radps=0.0)                       # still again: from the start
        assert out.command.mode == MotorMode.POSITION


def test_in_flight_the_closed_lid_is_pressed_on_its_stop_only_while_settled_and_the_open_lid_is_always_held():
    r = Rover().into(S.OPEN)
    for hinge, rate in ((math.pi / 2, 0.5), (math.pi, 0.0)):     # slewing, and on pi: the angle loop
        out = r.flight(FACING_SPACE, hinge_rad=hinge, hinge_rate_radps=rate)
        assert (out.command.mode, out.command.target) == (MotorMode.POSITION, math.pi)
    r = Rover().into(S.FLIGHT_CLOSED)
    out = r.flight(FACING_SURFACE, hinge_rad=0.0, hinge_rate_radps=0.0)
    assert (out.command.mode, out.command.target) == (MotorMode.TORQUE, -CFG.flight_hold_torque_nm)
    out = r.flight(FACING_SURFACE, hinge_rad=2 * CFG.lid_settled_rad, hinge_rate_radps=0.0)
    assert (out.command.mode, out.command.target) == (MotorMode.POSITION, 0.0)       # thrown off: drive back
    free = ControllerConfig(flight_hold_torque_nm=0.0)
    out = Rover(free).into(S.FLIGHT_CLOSED).flight(FACING_SURFACE, hinge_rad=0.0, hinge_rate_radps=0.0)
    assert out.command.mode == MotorMode.OFF                                         # no hold: the motor off


# ---------------------------------------------------------------------- the resting attitude gates a hop
def _queue_when_settled(r: Rover) -> None:
    ok, why = r.core.request_hop(HopMode.TORQUE, HOP_TORQUE_NM, 0.0, int(HopStart.WHEN_SETTLED))
    assert ok, why


def test_a_due_hop_waits_for_the_resting_attitude_then_starts_with_it():
    from deprover_control.enums import RestingAttitude
    r = Rover()
    r.ground(resting=RestingAttitude.UNKNOWN)
    _queue_when_settled(r)
    for _ in range(10):
        assert r.ground(resting=RestingAttitude.UNKNOWN).state == S.CLOSED, 'no manoeuvre without knowing the face'
    out = r.ground(resting=RestingAttitude.UPSIDE_DOWN, resting_confidence=0.97)
    assert out.state == S.HOP
    started = [e for e in r.events if e.code == EventCode.HOP_STARTED]
    assert started and started[0].value('resting_attitude') == RestingAttitude.UPSIDE_DOWN
    assert started[0].value('resting_confidence') == pytest.approx(0.97)
    assert 'deploy_B' in started[0].text


def test_a_face_that_stays_unknown_starts_the_hop_after_resting_wait_s():
    from deprover_control.enums import RestingAttitude
    r = Rover()
    r.ground(resting=RestingAttitude.UNKNOWN)
    _queue_when_settled(r)
    wait_ticks = seconds_to_ns(CFG.resting_wait_s) // TICK_NS
    states = [r.ground(resting=RestingAttitude.UNKNOWN).state for _ in range(wait_ticks)]
    # ready since the first ground tick (before the goal came): the wait counts from there
    assert states[-2] == S.CLOSED and states[-1] == S.HOP, 'starts at the tick resting_wait_s after it was ready'


def test_without_a_resting_estimate_a_due_hop_starts_at_once():
    r = Rover()
    r.ground()
    _queue_when_settled(r)
    assert r.ground().state == S.HOP


@pytest.mark.parametrize('start', [HopStart.NOW, HopStart.AT_TIME])
def test_now_and_at_time_goals_do_not_wait_for_the_face(start):
    from deprover_control.enums import RestingAttitude
    r = Rover()
    r.ground(resting=RestingAttitude.UNKNOWN)
    ok, why = r.core.request_hop(HopMode.TORQUE, HOP_TORQUE_NM, 0.0, int(start), 0.04)
    assert ok, why
    states = [r.ground(resting=RestingAttitude.UNKNOWN).state for _ in range(3)]
    assert S.HOP in states[:2], states


def test_the_flight_hold_torque_may_not_exceed_the_lid_loops_torque_limit():
    from deprover_control.params import ConfigError
    ControllerConfig(flight_hold_torque_nm=ControllerConfig().lid_torque_nm)          # at the limit: fine
    with pytest.raises(ConfigError, match='flight_hold_torque_nm = 0.006 is outside the allowed range'):
        ControllerConfig(flight_hold_torque_nm=6e-3)

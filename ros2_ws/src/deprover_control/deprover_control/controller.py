"""Thermal-controller state machine (pure core of the thermal_controller node): the paper's Fig. 2.

    CLOSED --hop goal--> HOP --lift-off--> OPEN <--law--> FLIGHT_CLOSED
                                              \\            /
                         predicted landing within margin: CLOSE_BEFORE_LANDING
                                              |
                          landed and settled: CLOSED (hop result)
    any state --stale input / sensor out of range / over- or under-temperature / SAFE cmd--> SAFE
    SAFE --RESET (inputs fresh, temperature in limits)--> CLOSED
    CLOSED --upright at rest, hotter than rest_open_above--> REST_OPEN --cool, or a goal due--> CLOSED
    REST_OPEN --off the ground > settle_s, or the lid not back in time--> SAFE (closes at the slow limits)

Beyond the paper, two ways to shed heat on the surface (`docs/thermal_mission.md`): rest cooling
(REST_OPEN: upright, the lid swung open slowly, at a torque B's weight holds down, until it lies
on the ground beside B with the radiator to space; swung back the same way) and thermal hops
(resting on another face, a hop of its own when the temperature trend reaches temp_max within
thermal_hop_margin_s: the flight sheds heat, and the landing may leave it upright).

Outputs per tick: a deployment command (CLOSED, FLIGHT_CLOSED, CLOSE_BEFORE_LANDING, SAFE:
position 0, CLOSED and SAFE off at rest with the lid on its stop; OPEN: position pi; HOP: torque; REST_OPEN: position pi or 0 at the slow limits, off
once over the top), the state, and events for every transition.
Lift-off and touchdown are the edges of the estimated phase between ticks. Times are integer
nanoseconds at the interface.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from deprover_control.enums import ControllerStateId as S
from deprover_control.enums import EventCode, HopMode, HopStart, MotorMode, Opcode, Phase, RestingAttitude, Severity, Status
from deprover_control.events import CoreEvent
from deprover_control.params import DEG, DEGC, DELTA_DEGC, ConfigError, check_fields, spec
from deprover_control.resting import MANOEUVRE_BY_FACE
from deprover_control.traverse import (CHANGES_FACE, MANOEUVRES, RangeCalibration, SwingCalibration, TraverseConfig,
                                       plan_hop)
from deprover_control.rover import RoverDescription
from deprover_control.thermal_law import (POLICIES, LawConfig, RadiatorModel, ThermostatConfig, decide,
                                          switch_distance, thermostat_decide, thermostat_switch_distance)
from deprover_control.thermal_trend import TemperatureTrend
from deprover_control.units import NS_PER_S, celsius, seconds_to_ns

HOPPING = (S.HOP, S.OPEN, S.FLIGHT_CLOSED, S.CLOSE_BEFORE_LANDING)
NEAR_END_OF_TRAVEL_RAD = 0.05      # HOP gives up when the hinge is this close to fully open
STEADY_RATE_RADPS = 0.05           # settled on the ground: |attitude rate| below this
MAX_HOP_GOALS = 1000               # queued Hop goals at most (the action's result queue holds this many)
REST_ABOVE_GROUND_RAD = math.radians(2.0)   # rest cooling: the swing stops this short of the ground, then motor off
REST_REACHED_RAD = math.radians(0.5)        # ... within this of that target: reached
REST_CLOSED_RAD = 0.01             # rest cooling: swung back within this of the stop (and still): closed
REST_APPROACH_RAD = math.radians(3.0)   # rest cooling: the swing's last this much (to the release or the stop) ticks fast
LID_APPROACH_RAD = REST_APPROACH_RAD    # in flight: a slew's last this much (to its target) ticks fast
COMMANDED_SAFE_REASON = 'SAFE commanded'   # the reason of a SAFE entered on the SAFE command
REST_BLOCKED_S = 3600.0            # rest cooling: after a swing open that stalled, none for this long
LANDED_STILL_S = 0.5               # landed, the rover and the lid still this long (at the fast rate): motor off, settle_period_s
# a HOP push over this many times the largest gravity load on the hinge moves it (on every face
# the real dynamics move it 1 deg within 1.7 s at this factor: tests/sim/test_hinge_jam.py)
HINGE_STALL_LOAD_FACTOR = 2.0


@dataclass(frozen=True)
class ControllerConfig:
    """Parameters of the thermal controller (SI fields; ROS names and edge units in the specs)."""

    theta_th1_rad: float = spec(73.159, 'lower attitude threshold theta_Th1 of eq. (1) (thermal module, '
                                        'L_E 0.2 m, Q_R 4 W: scripts/deprover thresholds)',
                                edge=DEG, lo=0.0, hi=180.0, lo_open=True, hi_open=True)
    theta_th2_rad: float = spec(288.450, 'upper attitude threshold theta_Th2 of eq. (1)',
                                edge=DEG, lo=180.0, hi=360.0, lo_open=True, hi_open=True)
    hysteresis_rad: float = spec(3.0, 'hysteresis band around the thresholds', edge=DEG, lo=0.0, hi=89.0)
    policy: str = spec('paper', 'flight law: paper (eq. 1-2, attitude thresholds) or thermostat (beyond the paper: '
                                'open where opening cools at the present attitude and temperature)',
                       choices=POLICIES)
    # the open radiator as the thermostat knows it (computed from the plant's thermal model by the
    # orchestrator; these defaults are Table 1's, held to the model by a test)
    radiator_sun_w: float = spec(6.06, 'thermostat: a_s S A, the sun on the open radiator facing it', 'W', lo=0.0)
    radiator_sun_x: float = spec(0.0435779, 'thermostat: sun direction, X component', lo=-1.0, hi=1.0)
    radiator_sun_z: float = spec(0.8660254, 'thermostat: sun direction, Z component', lo=-1.0, hi=1.0)
    radiator_ground_w: float = spec(24.053, 'thermostat: surface IR and albedo on the radiator facing the surface, '
                                            'half of it', 'W', lo=0.0)
    radiator_emission_w_per_k4: float = spec(1.81452e-9, 'thermostat: e sigma A of the radiator', 'W/K^4',
                                             lo=0.0, lo_open=True)
    thermostat_hysteresis_k: float = spec(0.3, 'thermostat: opens once opening cools by this much more',
                                          edge=DELTA_DEGC, lo=0.0, hi=20.0)
    temp_max_k: float = spec(60.0, 'allowable maximum temperature', edge=DEGC, lo=-273.15, lo_open=True)
    temp_min_k: float = spec(-30.0, 'allowable minimum temperature', edge=DEGC, lo=-273.15, lo_open=True)
    cold_guard_margin_k: float = spec(10.0, 'cold guard: lid held closed below temp_min + this', edge=DELTA_DEGC,
                                      lo=0.0, hi=100.0)
    cold_release_margin_k: float = spec(15.0, 'cold guard released above temp_min + this', edge=DELTA_DEGC,
                                        lo=0.0, hi=100.0)
    safe_temp_max_k: float = spec(75.0, 'over-temperature: SAFE', edge=DEGC, lo=-273.15, lo_open=True)
    safe_temp_min_k: float = spec(-35.0, 'under-temperature: SAFE', edge=DEGC, lo=-273.15, lo_open=True)
    sensor_temp_min_k: float = spec(-100.0, 'lowest plausible thermometer reading (below: sensor fault, SAFE)',
                                    edge=DEGC, lo=-273.15, lo_open=True)
    sensor_temp_max_k: float = spec(200.0, 'highest plausible thermometer reading (above: sensor fault, SAFE)',
                                    edge=DEGC, lo=-273.15, lo_open=True)
    attitude_stale_s: float = spec(0.5, 'attitude estimate older than this: SAFE', 's', lo=0.0, lo_open=True)
    temperature_stale_s: float = spec(5.0, 'temperature older than this: SAFE', 's', lo=0.0, lo_open=True)
    max_hop_torque_nm: float = spec(0.1, 'largest hop torque a goal may ask for', 'N m', lo=0.0, lo_open=True)
    resting_wait_s: float = spec(30.0, 'a due WHEN_SETTLED hop waits this long on the ground for the resting '
                                       'attitude to be known, then starts anyway; a landed hop not yet still by '
                                       'the estimator ends this long after settle_s', 's', lo=0.0, hi=3600.0)
    speed_per_sqrt_torque: float = spec(0.724, 'hop speed model v = c sqrt(T) (scripts/deprover sweep torque)',
                                        'm/s/sqrt(N m)', lo=0.0, lo_open=True)
    close_margin_s: float = spec(8.0, 'close the lid this long before the predicted landing', 's',
                                 lo=0.0, lo_open=True)
    settle_s: float = spec(3.0, 'on the ground, not rotating this long and still by the estimator (a resting '
                                'face known): the hop is over', 's', lo=0.0, lo_open=True)
    max_push_s: float = spec(30.0, 'HOP without lift-off this long: aborted', 's', lo=0.0, lo_open=True)
    hop_stall_s: float = spec(5.0, 'HOP: a push (torque above HINGE_STALL_LOAD_FACTOR x the hinge\'s gravity load) '
                                   'that has not moved the hinge hop_stall_angle from where it began, this long '
                                   'after it began, on the ground all along: hinge stalled, SAFE', 's',
                              lo=0.0, lo_open=True)
    hop_stall_angle_rad: float = spec(1.0, 'HOP: hinge travel from the push\'s start that shows it moves the hinge',
                                      edge=DEG, lo=0.0, hi=90.0, lo_open=True)
    lid_torque_nm: float = spec(5e-3, 'torque limit of the lid angle loop', 'N m', lo=0.0, lo_open=True)
    lid_rate_radps: float = spec(1.0, 'rate limit of the lid angle loop', 'rad/s', lo=0.0, lo_open=True)
    flight_hold_torque_nm: float = spec(2e-3, 'in flight with the lid closed and settled: the torque that presses it '
                                              'onto its stop (the spin\'s opening torque on the closed lid is '
                                              'about 6.9e-4 N m s^2 x spin^2: this holds it up to 1.7 rad/s; 0: '
                                              'motor off, the lid free; at most lid_torque_nm)', 'N m', lo=0.0)
    closed_tolerance_rad: float = spec(5.0, 'hinge within this of 0 at touchdown: landed closed', edge=DEG,
                                       lo=0.0, hi=90.0, lo_open=True)
    passive: bool = spec(False, 'a passive rover: no deployment law, lid held closed in flight')
    multirate: bool = spec(True, 'choose the control period by mode (else every tick at fast_period_s)')
    fast_period_s: float = spec(0.02, 'control period while the hinge moves or the rover is in contact '
                                      'dynamics', 's', lo=1e-3, hi=1.0)
    flight_period_s: float = spec(0.5, 'control period in ballistic flight with the lid settled', 's',
                                  lo=1e-3, hi=10.0)
    flight_lid_period_s: float = spec(0.2, 'control period of the lid angle loop in flight: open (slewing and '
                                           'holding at pi), and a slew closed but its last 3 deg onto the stop at '
                                           'fast_period_s (the driver scales its rate loop to the hold)', 's',
                                      lo=1e-3, hi=0.5)
    rest_period_s: float = spec(5.0, 'control period at rest on the ground with the lid closed and still', 's',
                                lo=1e-3, hi=60.0)
    settle_period_s: float = spec(0.25, 'control period after a landing once the rover has not rotated and the lid '
                                        'has been closed and still for 0.5 s (then motor off): while it slides to '
                                        'a stop and the estimator sees it still (the hop ends up to two of these '
                                        'later)', 's', lo=1e-3, hi=1.0)
    lid_settled_rad: float = spec(1.0, 'lid within this of its target (and slower than still_rate) is settled',
                                  edge=DEG, lo=0.0, hi=45.0, lo_open=True)
    still_rate_radps: float = spec(2e-3, 'attitude and hinge rates below this: still', 'rad/s', lo=0.0, lo_open=True)
    rest_cooling: bool = spec(True, 'beyond the paper: upright at rest and hotter than rest_open_above, swing the '
                                    'lid slowly open onto the ground (radiator to space), back when cool')
    rest_open_above_k: float = spec(45.0, 'rest cooling: open above this temperature', edge=DEGC,
                                    lo=-273.15, lo_open=True)
    rest_close_below_k: float = spec(15.0, 'rest cooling: close below this temperature', edge=DEGC,
                                     lo=-273.15, lo_open=True)
    rest_lid_torque_nm: float = spec(3e-5, 'torque limit of the slow lid swing at rest (B stays on the ground: '
                                           'docs/thermal_mission.md)', 'N m', lo=0.0, lo_open=True)
    rest_lid_rate_radps: float = spec(0.05, 'rate limit of the slow lid swing at rest', 'rad/s', lo=0.0, lo_open=True)
    rest_lid_period_s: float = spec(0.2, 'control period while the slow lid swing at rest travels, its last 3 deg '
                                         'at fast_period_s (the driver scales its rate loop to the hold: the swing '
                                         'then errs from its rate limit by the lid\'s weight torque / k_eff, 14 % at '
                                         '0.2 s, 35 % at 0.5 s)', 's', lo=1e-3, hi=0.5)
    thermal_hops: bool = spec(True, 'hop when resting closed (rest cooling not possible) and the temperature '
                                    'trend reaches temp_max within thermal_hop_margin_s')
    thermal_hop_margin_s: float = spec(1200.0, 'thermal hop: predicted time to temp_max below this', 's',
                                       lo=0.0, lo_open=True)
    thermal_hop_torque_nm: float = spec(1e-3, 'hinge torque of a thermal hop (the manoeuvre follows from the face)',
                                        'N m', lo=0.0, lo_open=True)
    thermal_trend_s: float = spec(600.0, 'window of the temperature trend at rest (a thermal hop needs half of it)',
                                  's', lo=1.0, hi=86400.0)
    open_rad: float = math.pi                  # fully open: the radiator sees the whole hemisphere
    rover: RoverDescription = field(default_factory=RoverDescription)
    traverse: TraverseConfig = field(default_factory=TraverseConfig)

    def __post_init__(self) -> None:
        check_fields(self)
        if not self.safe_temp_min_k < self.temp_min_k < self.temp_max_k < self.safe_temp_max_k:
            raise ConfigError('temperatures must satisfy safe_temp_min < temp_min < temp_max < safe_temp_max')
        if not (self.theta_th1_rad - self.hysteresis_rad > 0.0
                and self.theta_th2_rad + self.hysteresis_rad < 2.0 * math.pi):
            raise ConfigError(band_problem(self.theta_th1_rad, self.theta_th2_rad, self.hysteresis_rad))
        if not self.sensor_temp_min_k < self.sensor_temp_max_k:
            raise ConfigError('sensor_temp_min_c must be below sensor_temp_max_c')
        if self.flight_hold_torque_nm > self.lid_torque_nm:
            raise ConfigError(f'flight_hold_torque_nm = {self.flight_hold_torque_nm:g} is outside the allowed range '
                              f'[0, lid_torque_nm = {self.lid_torque_nm:g}] N m')
        if self.cold_guard_margin_k > self.cold_release_margin_k:
            raise ConfigError('cold_guard_margin_c must not exceed cold_release_margin_c')
        if not self.temp_min_k < self.rest_close_below_k < self.rest_open_above_k < self.temp_max_k:
            raise ConfigError(f'rest cooling temperatures must satisfy temp_min_c < rest_close_below_c < '
                              f'rest_open_above_c < temp_max_c (got {celsius(self.temp_min_k):g} < '
                              f'{celsius(self.rest_close_below_k):g} < {celsius(self.rest_open_above_k):g} < '
                              f'{celsius(self.temp_max_k):g} degC)')
        lift = 1.2 * self.rover.mass_a_kg * self.rover.gravity_mps2 * 0.5 * self.rover.width_m
        if self.rest_lid_torque_nm < lift:
            raise ConfigError(f'rest_lid_torque_nm = {self.rest_lid_torque_nm:g} N m is outside the allowed range '
                              f'[{lift:.3g}, inf) N m (1.2 x the lid\'s weight torque m_A g r/2: it could not lift it)')
        sample_s = max(self.rest_period_s, 1.0 / self.rover.temperature_rate_hz)
        if self.thermal_trend_s < 4.0 * sample_s:
            raise ConfigError(f'thermal_trend_s = {self.thermal_trend_s:g} s is outside the allowed range '
                              f'[{4.0 * sample_s:g}, 86400] s (the trend needs samples over half of it, one per '
                              f'max(rest_period_s, thermometer period) = {sample_s:g} s)')
        if self.thermal_hop_torque_nm > self.max_hop_torque_nm:
            raise ConfigError(f'thermal_hop_torque_nm = {self.thermal_hop_torque_nm:g} N m exceeds '
                              f'max_hop_torque_nm = {self.max_hop_torque_nm:g} N m')

    @property
    def law(self) -> LawConfig:
        """The switching law of eq. (1)-(2) with its hysteresis and cold guard."""
        return LawConfig(self.theta_th1_rad, self.theta_th2_rad, self.hysteresis_rad,
                         cold_guard_k=self.temp_min_k + self.cold_guard_margin_k,
                         cold_release_k=self.temp_min_k + self.cold_release_margin_k)

    @property
    def thermostat(self) -> ThermostatConfig:
        """The thermostat policy with the radiator model and the law's cold guard."""
        model = RadiatorModel(self.radiator_sun_w, self.radiator_sun_x, self.radiator_sun_z, self.radiator_ground_w,
                              self.radiator_emission_w_per_k4)
        return ThermostatConfig(model, self.thermostat_hysteresis_k, self.law.cold_guard_k, self.law.cold_release_k)

    @property
    def escape_velocity_mps(self) -> float:
        """sqrt(2 g R) of the body the rover sits on [m/s]."""
        return self.rover.escape_velocity_mps


def band_problem(th1_rad: float, th2_rad: float, hysteresis_rad: float) -> str:
    """Why the widened closed band (th1 - h, th2 + h) does not fit in one turn."""
    return (f'thresholds ({math.degrees(th1_rad):.4g}, {math.degrees(th2_rad):.4g}) deg with hysteresis '
            f'{math.degrees(hysteresis_rad):.4g} deg: theta_th1 - h must be > 0 and theta_th2 + h < 360 deg '
            f'(the band where the lid stays closed must not wrap the circle)')


@dataclass
class Inputs:
    """One tick's view of the world (all from onboard sensors and the estimator)."""

    stamp_ns: int
    attitude_rad: float | None = None
    rate_radps: float | None = None
    phase: Phase | None = None
    time_to_landing_s: float = math.nan
    time_since_liftoff_s: float = math.nan
    liftoff_v: tuple[float, float] = (math.nan, math.nan)
    hinge_rad: float | None = None
    hinge_rate_radps: float | None = None
    resting: RestingAttitude | None = None      # None: no resting estimate (a hop does not wait for one)
    resting_confidence: float = 0.0
    position_x_m: float = math.nan              # the estimator's dead-reckoned centre-of-mass x [m]


@dataclass
class DeployCmd:
    mode: MotorMode
    target: float
    max_torque_nm: float
    max_rate_radps: float


@dataclass(frozen=True)
class HopGoal:
    """An accepted hop goal waiting in the queue."""

    key: object                 # the node's handle for it (the action goal id)
    torque_nm: float
    start: HopStart = HopStart.NOW
    start_ns: int = 0           # AT_TIME: the earliest tick stamp [ns]
    target_x_m: float = math.nan    # TRAVERSE: the x to reach; the torque is planned when it starts


@dataclass
class HopOutcome:
    success: bool
    flight_time_s: float
    liftoff_speed_mps: float
    landing_x_m: float
    reason: str


@dataclass
class Output:
    command: DeployCmd
    state: S
    reason: str
    events: list[CoreEvent] = field(default_factory=list)
    hop_done: HopOutcome | None = None
    period_ns: int = 0                           # control period to the next tick [ns]
    hop_started: object | None = None            # key of the goal that started at this tick
    hop_finished: object | None = None           # key of the goal hop_done belongs to
    aborted: list = field(default_factory=list)  # keys of queued goals dropped at this tick


class PhaseEdges:
    """Lift-off and touchdown: the ON_GROUND -> IN_FLIGHT and IN_FLIGHT -> ON_GROUND edges of the
    estimated phase between consecutive ticks that carry one."""

    def __init__(self) -> None:
        self.phase = Phase.ON_GROUND

    def update(self, phase: Phase | None) -> tuple[bool, bool]:
        """(lift-off, touchdown) at this tick; a tick without a phase changes nothing."""
        if phase is None:
            return False, False
        liftoff = self.phase == Phase.ON_GROUND and phase == Phase.IN_FLIGHT
        touchdown = self.phase == Phase.IN_FLIGHT and phase == Phase.ON_GROUND
        self.phase = Phase(phase)
        return liftoff, touchdown


class ThermalControllerCore:
    """Feed `tick()` with each assembled tick, `temperature()` with each sample, `check()` on a
    timer (it finds stale inputs when ticks stop coming)."""

    def __init__(self, cfg: ControllerConfig) -> None:
        self.cfg = cfg
        self.law = cfg.law
        self.thermostat = cfg.thermostat
        self.state = S.CLOSED
        self.reason = 'start: on the surface, closed'
        self.law_open = False
        self.cold_hold = False
        self.temp_k: float | None = None
        self.temp_ns: int | None = None
        self.attitude_ns: int | None = None
        self.first_ns: int | None = None
        self.now_ns = 0
        self.hop_torque = 0.0
        self.hop_start_ns = 0
        self.hop_hinge0 = 0.0                    # HOP: the hinge angle when the push began [rad]
        self._push_pending = False               # HOP started between ticks: the push begins at the next
        self.hinge_ns: int | None = None         # stamp of the last finite encoder sample [ns]
        self.liftoff_ns: int | None = None
        self.touchdown_ns: int | None = None
        self.ground_since_ns: int | None = None
        self.landed_still_since_ns: int | None = None   # CLOSE_BEFORE_LANDING: resting closed since
        self.position_x = 0.0                    # the estimator's last dead-reckoned x [m]
        self.hinge_at_touchdown = math.nan
        self.hops_completed = 0
        self.liftoff_v = (math.nan, math.nan)
        self.edges = PhaseEdges()
        self.last_hinge = 0.0
        self.last_hinge_rate = 0.0
        self.last_rate = 0.0
        self._attitude = 0.0
        self.last_ttl_s = math.nan
        self.period_ns = seconds_to_ns(cfg.fast_period_s)
        self._pending_events: list[CoreEvent] = []
        self._pending_hop: HopOutcome | None = None
        self.queue: list[HopGoal] = []           # accepted goals not started yet, in order
        self.resting: RestingAttitude | None = None
        self.resting_confidence = 0.0
        self.ready_since_ns: int | None = None    # CLOSED on the ground since: the resting wait
        self.active: object | None = None       # key of the goal being flown
        self._started: object | None = None
        self._finished: object | None = None
        self._aborted: list = []
        self._last_plan: tuple[RestingAttitude, str, float] | None = None   # last traverse plan: face, manoeuvre, x
        self._retries = 0                       # swings in a row that left the face and x as they were
        self.range_gains = RangeCalibration(cfg.traverse)   # deployments' range over their law's, learnt
        self.swing_reach = SwingCalibration(cfg.traverse)   # side swings' displacement per N m, learnt
        self._traverse_start: tuple[float, float] | None = None   # (x where the traverse began, its target)
        # (manoeuvre, law dx, x at its start, face, torque) of the traverse hop being flown
        self._flying_plan: tuple[str, float, float, RestingAttitude, float] | None = None
        self.trend = TemperatureTrend(cfg.thermal_trend_s)    # resting closed: the thermal-hop trigger
        self.thermal_hops_started = 0
        self._thermal_key: object | None = None  # key of the thermal hop being flown
        self.rest_lid_open = False               # REST_OPEN: swinging open (True) or back (False)
        self.rest_released = False               # REST_OPEN: over the top, motor off, the lid on the ground
        self._thermal_why = ''
        self.rest_airborne_ns: int | None = None  # REST_OPEN: off the ground since
        self.rest_swing = False                  # the lid is out of its stop since REST_OPEN began
        self.rest_swing_since_ns = 0             # the present swing (open or back) began
        self.rest_blocked_until_ns = -1          # no rest cooling before this (a swing that failed)

    @property
    def phase(self) -> Phase:
        """The last estimated phase."""
        return self.edges.phase

    # ------------------------------------------------------------------ helpers
    def _event(self, severity: Severity, code: EventCode, text: str, **values: float) -> None:
        self._pending_events.append(CoreEvent.of(severity, code, text, **values))

    def _go(self, state: S, reason: str, severity: Severity = Severity.ACTIVITY_HI) -> None:
        if state != self.state:
            self._event(severity, EventCode.STATE_TRANSITION, f'{self.state.name} -> {state.name}: {reason}',
                        from_state=self.state, to_state=state)
        self.state = state
        self.reason = reason

    def _end_hop(self, success: bool, reason: str) -> None:
        flight = ((self.touchdown_ns - self.liftoff_ns) / NS_PER_S
                  if self.touchdown_ns is not None and self.liftoff_ns is not None else math.nan)
        speed = math.hypot(*self.liftoff_v) if all(map(math.isfinite, self.liftoff_v)) else math.nan
        self._pending_hop = HopOutcome(success, flight, speed, self.position_x, reason)
        if self._flying_plan is not None and self.touchdown_ns is not None:     # it flew and landed
            manoeuvre, law_dx, x0, face, torque = self._flying_plan
            self.range_gains.update(manoeuvre, law_dx, self.position_x - x0)
            self.swing_reach.update(face, manoeuvre, torque, self.position_x - x0)
        self._flying_plan = None
        self._finished, self.active = self.active, None
        self._event(Severity.ACTIVITY_HI, EventCode.HOP_FINISHED, f'hop finished: {reason}', success=float(success),
                    flight_time_s=flight, liftoff_speed_mps=speed)

    def hopping(self) -> bool:
        return self.state in HOPPING

    def command(self) -> DeployCmd:
        c = self.cfg
        if self.state == S.HOP:
            return DeployCmd(MotorMode.TORQUE, self.hop_torque, max(self.hop_torque, 1e-9), 100.0)
        if self.state == S.REST_OPEN:
            target = self.rest_open_target_rad() if self.rest_lid_open else 0.0
            if self.rest_released:
                return DeployCmd(MotorMode.OFF, target, c.rest_lid_torque_nm, c.rest_lid_rate_radps)
            return DeployCmd(MotorMode.POSITION, target, c.rest_lid_torque_nm, c.rest_lid_rate_radps)
        if self._coasting() and c.flight_hold_torque_nm > 0.0:
            # closed in flight: pressed onto its stop (the spin would throw a free lid off it)
            return DeployCmd(MotorMode.TORQUE, -c.flight_hold_torque_nm, c.flight_hold_torque_nm, c.lid_rate_radps)
        if self._resting_closed() or self._landed_still() or self._coasting():
            return DeployCmd(MotorMode.OFF, self._lid_target(), c.lid_torque_nm, c.lid_rate_radps)
        if self.rest_swing and self.phase == Phase.ON_GROUND and self.state in (S.CLOSED, S.SAFE):
            # left REST_OPEN with the lid still out (a fault, a RESET): back at the slow limits,
            # not at the flight loop's (which would throw the rover)
            return DeployCmd(MotorMode.POSITION, 0.0, c.rest_lid_torque_nm, c.rest_lid_rate_radps)
        target = c.open_rad if self.state == S.OPEN else 0.0
        return DeployCmd(MotorMode.POSITION, target, c.lid_torque_nm, c.lid_rate_radps)

    def _closed_and_still(self) -> bool:
        """On the ground, not rotating, the lid on its stop and still."""
        c = self.cfg
        return (self.phase == Phase.ON_GROUND and abs(self.last_hinge) <= c.lid_settled_rad
                and abs(self.last_hinge_rate) < c.still_rate_radps and abs(self.last_rate) < c.still_rate_radps)

    def _resting_closed(self) -> bool:
        """CLOSED (or SAFE) closed and still on the ground: the stop holds the lid, motor off."""
        return self.state in (S.CLOSED, S.SAFE) and self._closed_and_still()

    def _landed_still(self) -> bool:
        """CLOSE_BEFORE_LANDING closed and still on the ground for LANDED_STILL_S (seen at the fast
        rate, so at any rate): it slides to a stop, the stop holds the lid, motor off."""
        since = self.landed_still_since_ns
        return (self.state == S.CLOSE_BEFORE_LANDING and since is not None
                and self.now_ns - since >= seconds_to_ns(LANDED_STILL_S))

    def _output(self) -> Output:
        out = Output(self.command(), self.state, self.reason, self._pending_events, self._pending_hop,
                     self.period_ns, self._started, self._finished, self._aborted)
        self._pending_events, self._pending_hop = [], None
        self._started, self._finished, self._aborted = None, None, []
        return out

    # ------------------------------------------------------------------ inputs
    def temperature(self, stamp_ns: int, temp_k: float) -> None:
        self.temp_ns = stamp_ns
        self.temp_k = temp_k

    def traverse_safe_torque_nm(self) -> float:
        """The largest traverse torque whose faster speed law (deploy A or B) stays below 90 %
        of the escape speed [N m]."""
        t = self.cfg.traverse
        c = max(t.deploy_a_speed_per_sqrt_torque, t.deploy_b_speed_per_sqrt_torque)
        return (0.9 * self.cfg.escape_velocity_mps / c) ** 2

    def check_hop(self, mode: int, torque_nm: float, speed_mps: float, start: int = HopStart.NOW,
                  start_time_s: float = 0.0, target_x_m: float = math.nan) -> tuple[float | None, str]:
        """Validate a Hop goal: (hop torque [N m], 'ok') or (None, why not). A goal to start NOW
        needs the rover ready (CLOSED on the ground, not hopping); queued ones only valid values."""
        c = self.cfg
        if mode == HopMode.TORQUE:
            if not (isinstance(torque_nm, float) and math.isfinite(torque_nm)) or not 0 < torque_nm <= c.max_hop_torque_nm:
                return None, f'torque_nm = {torque_nm!r} is outside the allowed range (0, {c.max_hop_torque_nm:g}] N m'
            torque = torque_nm
        elif mode == HopMode.SPEED:
            if not (isinstance(speed_mps, float) and math.isfinite(speed_mps)) or speed_mps <= 0:
                return None, f'target_speed_mps = {speed_mps!r} is outside the allowed range (0, inf) m/s'
            torque = (speed_mps / c.speed_per_sqrt_torque) ** 2
            if torque > c.max_hop_torque_nm:
                return None, (f'target_speed_mps = {speed_mps:g} needs {torque:.3g} N m, above the limit '
                              f'{c.max_hop_torque_nm:g} N m')
        elif mode == HopMode.TRAVERSE:
            if not (isinstance(target_x_m, float) and math.isfinite(target_x_m)) or abs(target_x_m) > 1e4:
                return None, f'target_x_m = {target_x_m!r} is outside the allowed range [-1e4, 1e4] m'
            torque = min(c.traverse.max_torque_nm, self.traverse_safe_torque_nm())   # the most it may plan
        else:
            return None, (f'mode = {mode!r} is not MODE_TORQUE ({HopMode.TORQUE:d}), MODE_SPEED ({HopMode.SPEED:d}) '
                          f'or MODE_TRAVERSE ({HopMode.TRAVERSE:d})')
        predicted = c.speed_per_sqrt_torque * math.sqrt(torque)
        if predicted >= c.escape_velocity_mps:
            return None, (f'predicted hop speed {predicted:.3g} m/s would exceed the escape velocity '
                          f'{c.escape_velocity_mps:.3g} m/s')
        if start not in tuple(HopStart):
            return None, f'start = {start!r} is not one of ' + ', '.join(f'START_{s.name} ({s.value})' for s in HopStart)
        if start == HopStart.AT_TIME:
            if not (isinstance(start_time_s, float) and math.isfinite(start_time_s)) or start_time_s < 0:
                return None, f'start_time_s = {start_time_s!r} is outside the allowed range [0, inf) s'
            if seconds_to_ns(start_time_s) < self.now_ns:
                return None, (f'start_time_s = {start_time_s:g} s has passed (sim time is '
                              f'{self.now_ns / NS_PER_S:g} s)')
        if self.state == S.SAFE:
            return None, f'not ready: state SAFE ({self.reason})'
        if len(self.queue) >= MAX_HOP_GOALS:
            return None, f'the queue is full ({MAX_HOP_GOALS} goals)'
        if start == HopStart.NOW:
            if self.hopping():
                return None, f'already hopping (state {self.state.name})'
            if self.state not in (S.CLOSED, S.REST_OPEN):   # REST_OPEN: closes first, then flies
                return None, f'not ready: state {self.state.name} ({self.reason})'
            if self.phase != Phase.ON_GROUND:
                return None, 'not on the ground'
            if self.queue:
                return None, f'{len(self.queue)} queued goal(s) come first'
        return torque, 'ok'

    def enqueue_hop(self, goal: HopGoal) -> None:
        """Queue a validated goal; a NOW goal (or any due goal) starts at once if ready. Started
        between ticks, its push begins at the next tick (the first whose command carries the
        torque: the last one sent holds until then, maybe a long rest tick with the motor off)."""
        self.queue.append(goal)
        if goal.start == HopStart.NOW:
            self._start_due_goal()
            if self.state == S.HOP and self.active == goal.key:
                self._push_pending = True

    def request_hop(self, mode: int, torque_nm: float, speed_mps: float, start: int = HopStart.NOW,
                    start_time_s: float = 0.0, key: object = None, target_x_m: float = math.nan) -> tuple[bool, str]:
        """Validate and queue a Hop goal; (accepted, reason). A NOW goal starts HOP at once."""
        torque, why = self.check_hop(mode, torque_nm, speed_mps, start, start_time_s, target_x_m)
        if torque is None:
            return False, why
        self.enqueue_hop(HopGoal(key, torque, HopStart(start), seconds_to_ns(start_time_s),
                                 target_x_m if mode == HopMode.TRAVERSE else math.nan))
        return True, 'accepted'

    def _ready(self, settled: bool = False) -> bool:
        """CLOSED on the ground; for a WHEN_SETTLED goal also the resting face known (the
        manoeuvre depends on it), or waited for resting_wait_s. NOW and AT_TIME goals do not wait."""
        if self.state != S.CLOSED or self.phase != Phase.ON_GROUND:
            return False
        if not settled or self.resting is None or self.resting != RestingAttitude.UNKNOWN:
            return True
        since = self.ready_since_ns if self.ready_since_ns is not None else self.now_ns
        return self.now_ns - since >= seconds_to_ns(self.cfg.resting_wait_s)

    def _start_due_goal(self) -> None:
        """Start the head of the queue if it is due and the rover is ready."""
        if not self.queue or self._finished is not None:
            return                   # (an outcome not yet output: one goal ends per output)
        head = self.queue[0]
        if not self._ready(settled=head.start == HopStart.WHEN_SETTLED):
            return
        if head.start == HopStart.AT_TIME and self.now_ns < head.start_ns:
            return
        self.queue.pop(0)
        self.active = head.key
        self._started = head.key
        face = self.resting if self.resting is not None else RestingAttitude.UNKNOWN
        torque, plan_why, manoeuvre = head.torque_nm, '', MANOEUVRE_BY_FACE[face]
        if math.isfinite(head.target_x_m):
            if self._traverse_start is None or self._traverse_start[1] != head.target_x_m:
                # a new traverse (a new target): its start, no retries or plan carried over
                self._traverse_start = (self.position_x, head.target_x_m)
                self._last_plan, self._retries = None, 0
            self._retries = self._retries + 1 if self._stuck(face, head.target_x_m) else 0
            plan = plan_hop(self.cfg.traverse, face, self.position_x, head.target_x_m, self.cfg.rover.gravity_mps2,
                            self.traverse_safe_torque_nm(), self._retries, self.range_gains, self._traverse_start[0],
                            self.swing_reach)
            self._last_plan = (face, plan.manoeuvre, self.position_x)
            self._flying_plan = (plan.manoeuvre, plan.law_dx_m, self.position_x, face, plan.torque_nm)
            if plan.torque_nm <= 0.0:              # arrived (or holding): the goal ends without a hop
                self._flying_plan = None
                self._pending_hop = HopOutcome(True, 0.0, 0.0, self.position_x, plan.reason)
                self._finished, self.active = self.active, None
                self._event(Severity.ACTIVITY_HI, EventCode.HOP_FINISHED, f'hop finished: {plan.reason}',
                            success=1.0, flight_time_s=0.0, liftoff_speed_mps=0.0)
                return
            torque, plan_why, manoeuvre = plan.torque_nm, f'; traverse: {plan.reason}', plan.manoeuvre
        thermal = head.key is not None and head.key == self._thermal_key
        if thermal:
            plan_why = f'; {self._thermal_why}'
        self.hop_torque = torque
        self.hop_start_ns = self.now_ns
        self.hop_hinge0 = self.last_hinge
        self.liftoff_ns = self.touchdown_ns = None
        self.liftoff_v = (math.nan, math.nan)
        self._event(Severity.ACTIVITY_HI, EventCode.HOP_STARTED,
                    f'{"thermal " if thermal else ""}hop started: {torque:.4g} N m, resting {face.name} '
                    f'({self.resting_confidence:.2f}): {manoeuvre}{plan_why}',
                    queue_position=0, torque_nm=torque, resting_attitude=int(face),
                    resting_confidence=self.resting_confidence, estimated_x_m=self.position_x,
                    manoeuvre_code=MANOEUVRES.index(manoeuvre), thermal=float(thermal))
        self._go(S.HOP, self._thermal_why if thermal else f'hop goal accepted: {torque:.4g} N m')

    def _hinge_stall_why(self) -> str | None:
        """Why the push is a stalled hinge, or None. HOP on the ground since the push began
        (never lifted off), hop_stall_s after it began, with a fresh encoder sample: the hinge
        is still within hop_stall_angle of where it began, though the torque is over
        HINGE_STALL_LOAD_FACTOR times the largest gravity load on the hinge (one body's weight
        about it), so the weight cannot be what holds it. Only the push's start is judged: later
        in a swing the ground itself can block the hinge (a body reaching it), which ends as a
        hop without lift-off after max_push_s."""
        c = self.cfg
        push_ns = self.now_ns - self.hop_start_ns
        moved = abs(self.last_hinge - self.hop_hinge0)
        load = c.rover.hinge_gravity_torque_nm
        if (self.liftoff_ns is not None or self.hinge_ns != self.now_ns or push_ns < seconds_to_ns(c.hop_stall_s)
                or moved >= c.hop_stall_angle_rad or self.hop_torque <= HINGE_STALL_LOAD_FACTOR * load):
            return None
        return (f'hinge stalled: {math.degrees(moved):.2f} deg in {push_ns / NS_PER_S:.1f} s of a '
                f'{self.hop_torque:.3g} N m push (gravity holds at most {load:.2g} N m)')

    def _stuck(self, face: RestingAttitude, target_x_m: float) -> bool:
        """The last traverse hop was a swing from this face that left the rover on it without
        gaining min_progress_m (or min_progress_fraction of the way) toward the target."""
        if self._last_plan is None:
            return False
        last_face, manoeuvre, x0 = self._last_plan
        t = self.cfg.traverse
        gained = abs(x0 - target_x_m) - abs(self.position_x - target_x_m)
        enough = max(t.min_progress_m, t.min_progress_fraction * abs(x0 - target_x_m))
        return last_face == face and manoeuvre in CHANGES_FACE and gained < enough

    def _abort_queue(self, why: str) -> None:
        if self.queue:
            self._aborted = [g.key for g in self.queue]
            self._event(Severity.WARNING_HI, EventCode.GOALS_ABORTED, f'{len(self.queue)} queued hop goal(s) '
                        f'aborted: {why}', count=len(self.queue))
            self.queue = []

    def service(self, opcode: int, args: list[float]) -> tuple[Status, str]:
        """The command service: (status, message)."""
        if opcode == Opcode.NOOP:
            return Status.OK, 'noop'
        if opcode == Opcode.SAFE:
            if self.hopping():
                self._end_hop(False, 'SAFE commanded')
            self._abort_queue('SAFE commanded')
            self._go(S.SAFE, COMMANDED_SAFE_REASON, Severity.WARNING_HI)
            return Status.OK, 'SAFE: closed and holding'
        if opcode == Opcode.RESET:
            if self.state != S.SAFE:
                return ((Status.BUSY, f'hopping (state {self.state.name})') if self.hopping()
                        else (Status.OK, 'not in SAFE'))
            why = self._fault(self.now_ns)
            if why:
                return Status.EXECUTION_ERROR, f'cannot leave SAFE: {why}'
            self._go(S.CLOSED, 'RESET commanded: faults cleared')
            return Status.OK, 'CLOSED'
        if opcode == Opcode.SET_THRESHOLDS:
            if len(args) != 2 or not all(math.isfinite(a) for a in args):
                return (Status.VALIDATION_ERROR,
                        f'SET_THRESHOLDS needs 2 finite args [theta_th1_rad, theta_th2_rad], got {list(args)}')
            th1, th2 = args
            if not 0.0 < th1 < math.pi < th2 < 2 * math.pi:
                return Status.VALIDATION_ERROR, (f'thresholds ({th1:.4g}, {th2:.4g}) rad must satisfy 0 < theta_th1 '
                                                 f'< pi < theta_th2 < 2 pi')
            if not (th1 - self.law.hysteresis_rad > 0.0 and th2 + self.law.hysteresis_rad < 2 * math.pi):
                return Status.VALIDATION_ERROR, band_problem(th1, th2, self.law.hysteresis_rad)
            self.law = LawConfig(th1, th2, self.law.hysteresis_rad, self.law.cold_guard_k, self.law.cold_release_k)
            self._event(Severity.ACTIVITY_HI, EventCode.THRESHOLDS_SET,
                        f'thresholds set to {math.degrees(th1):.2f}, {math.degrees(th2):.2f} deg',
                        theta_th1_rad=th1, theta_th2_rad=th2)
            return Status.OK, 'thresholds set'
        names = ', '.join(f'{o.name} {o.value}' for o in Opcode)
        return Status.VALIDATION_ERROR, f'opcode = {opcode} is not one of {names}'

    # ------------------------------------------------------------------ faults
    def _fault(self, now_ns: int) -> str | None:
        c = self.cfg
        if self.first_ns is None:
            self.first_ns = now_ns
        # an input never received counts as stale once its limit has passed since start
        att_ns = self.first_ns if self.attitude_ns is None else self.attitude_ns
        # a tick longer than the fast period is expected: inputs may be that much older
        allowance = max(0, self.period_ns - seconds_to_ns(c.fast_period_s))
        if now_ns - att_ns > seconds_to_ns(c.attitude_stale_s) + allowance:
            age = 'never received' if self.attitude_ns is None else f'{(now_ns - att_ns) / NS_PER_S:.2f} s old'
            return f'attitude estimate stale ({age}, limit {c.attitude_stale_s} s)'
        temp_ns = self.first_ns if self.temp_ns is None else self.temp_ns
        if now_ns - temp_ns > seconds_to_ns(c.temperature_stale_s) + allowance:
            return f'temperature stale (limit {c.temperature_stale_s} s)'
        t = self.temp_k
        if t is None:
            return None
        lo, hi = c.sensor_temp_min_k, c.sensor_temp_max_k
        if not math.isfinite(t) or not lo <= t <= hi:
            return f'temperature sensor out of range ({t!r} K, valid {lo:g}..{hi:g} K)'
        if t > c.safe_temp_max_k:
            return f'over-temperature {celsius(t):.1f} degC > {celsius(c.safe_temp_max_k):.1f} degC'
        if t < c.safe_temp_min_k:
            return f'under-temperature {celsius(t):.1f} degC < {celsius(c.safe_temp_min_k):.1f} degC'
        return None

    def _enter_safe(self, why: str) -> None:
        """SAFE: a hop in progress fails, queued goals are aborted."""
        if self.hopping():
            self._end_hop(False, f'SAFE: {why}')
        self._abort_queue(f'SAFE: {why}')
        self._go(S.SAFE, why, Severity.WARNING_HI)

    def input_lost(self, what: str, topic: str) -> None:
        """A tick's input never came (lockstep timeout): a fault, SAFE at once. `what` says what
        is now stale (e.g. 'attitude estimate stale'), `topic` where it should have come from."""
        if self.state != S.SAFE:
            reason = f'{what} ({topic} lost: lockstep timeout)'
            if self.hopping():
                self._end_hop(False, f'SAFE: {reason}')
            self._abort_queue(f'SAFE: {reason}')
            self._go(S.SAFE, reason, Severity.WARNING_HI)

    def check(self, now_ns: int) -> Output:
        """Periodic check (timer): stale inputs and limits; enters SAFE on a fault."""
        self._check(now_ns)
        return self._output()

    def _check(self, now_ns: int) -> None:
        self.now_ns = max(self.now_ns, now_ns)
        if self.state != S.SAFE:
            why = self._fault(self.now_ns)
            if why:
                if self.hopping():
                    self._end_hop(False, f'SAFE: {why}')
                self._abort_queue(f'SAFE: {why}')
                self._go(S.SAFE, why, Severity.WARNING_HI)

    # ------------------------------------------------------------------ the tick
    def tick(self, x: Inputs) -> Output:
        self.now_ns = max(self.now_ns, x.stamp_ns)
        if x.attitude_rad is not None and math.isfinite(x.attitude_rad):
            self.attitude_ns = x.stamp_ns
            self._attitude = x.attitude_rad
        if x.hinge_rad is not None and math.isfinite(x.hinge_rad):
            self.last_hinge = x.hinge_rad
            self.hinge_ns = x.stamp_ns
        if x.hinge_rate_radps is not None and math.isfinite(x.hinge_rate_radps):
            self.last_hinge_rate = x.hinge_rate_radps
        if x.rate_radps is not None and math.isfinite(x.rate_radps):
            self.last_rate = x.rate_radps
        self.last_ttl_s = x.time_to_landing_s
        if x.resting is not None:
            self.resting, self.resting_confidence = x.resting, x.resting_confidence
        if math.isfinite(x.position_x_m):
            self.position_x = x.position_x_m
        if (self.rest_swing and self.state != S.REST_OPEN and abs(self.last_hinge) <= REST_CLOSED_RAD
                and abs(self.last_hinge_rate) < self.cfg.still_rate_radps):
            self.rest_swing = False
        on_ground_closed = self.state == S.CLOSED and x.phase == Phase.ON_GROUND
        if not on_ground_closed:
            self.ready_since_ns = None
        elif self.ready_since_ns is None:
            self.ready_since_ns = x.stamp_ns
        liftoff, touchdown = self.edges.update(x.phase)
        c = self.cfg
        self._check(self.now_ns)
        if self.state == S.SAFE:
            self.period_ns = self._period_ns()
            return self._output()
        self._start_due_goal()
        if self._push_pending and self.state == S.HOP:
            # the push of a goal started between ticks begins with this tick's command
            self.hop_start_ns, self.hop_hinge0 = self.now_ns, self.last_hinge
        self._push_pending = False
        if liftoff and self.state == S.HOP:
            since = x.time_since_liftoff_s if math.isfinite(x.time_since_liftoff_s) else 0.0
            self.liftoff_ns = self.now_ns - seconds_to_ns(since)
            self.liftoff_v = x.liftoff_v
        if touchdown and self.touchdown_ns is None and self.liftoff_ns is not None:
            self.touchdown_ns = self.now_ns
            self.hinge_at_touchdown = self.last_hinge
        if self.state == S.HOP:
            if self.phase == Phase.IN_FLIGHT:
                self._flight_law(x, 'lift-off')
            elif (why := self._hinge_stall_why()) is not None:
                self._event(Severity.WARNING_HI, EventCode.HINGE_STALL, why,
                            hinge_moved_rad=abs(self.last_hinge - self.hop_hinge0), torque_nm=self.hop_torque,
                            push_s=(self.now_ns - self.hop_start_ns) / NS_PER_S)
                self._enter_safe(why)
            elif (self.now_ns - self.hop_start_ns > seconds_to_ns(c.max_push_s)
                  or self.last_hinge > c.open_rad - NEAR_END_OF_TRAVEL_RAD):
                self._end_hop(False, 'no lift-off: hinge travel or push time used up')
                self._go(S.CLOSED, 'hop aborted: no lift-off', Severity.WARNING_LO)
        elif self.state in (S.OPEN, S.FLIGHT_CLOSED):
            if self.phase == Phase.ON_GROUND:
                self._go(S.CLOSE_BEFORE_LANDING, 'touchdown before the predicted landing', Severity.WARNING_LO)
            elif math.isfinite(x.time_to_landing_s) and x.time_to_landing_s <= c.close_margin_s:
                self._go(S.CLOSE_BEFORE_LANDING, f'predicted landing in {x.time_to_landing_s:.1f} s '
                                                 f'(margin {c.close_margin_s:g} s)')
            else:
                self._flight_law(x, 'law')
        if self.state == S.CLOSE_BEFORE_LANDING:
            self._settle(x)
        self._rest_thermal()
        self._start_due_goal()          # a goal due at this tick starts now, even just after landing
        self.period_ns = self._period_ns()
        return self._output()

    # ------------------------------------------------------------------ heat on the surface
    def _head_due(self) -> bool:
        """The queue's head would start now if the rover were ready."""
        if not self.queue:
            return False
        head = self.queue[0]
        return head.start != HopStart.AT_TIME or self.now_ns >= head.start_ns

    def _rest_thermal(self) -> None:
        """Rest cooling (upright) or a thermal hop (any other face) when resting closed and hot;
        REST_OPEN's swing open, release onto the ground and swing back."""
        c = self.cfg
        if self.state == S.REST_OPEN:
            self._rest_open_step()
            return
        if c.passive or self.state != S.CLOSED or not self._resting_closed():
            self.trend.reset()
            return
        if self.temp_k is None or self.temp_ns is None:
            return
        self.trend.add(self.temp_ns, self.temp_k)
        if self._head_due():
            return                                   # a goal comes first
        upright = self.resting == RestingAttitude.UPRIGHT
        if c.rest_cooling and upright:
            if self.temp_k > c.rest_open_above_k and self.now_ns >= self.rest_blocked_until_ns:
                self.rest_lid_open, self.rest_released = True, False
                self.rest_swing, self.rest_swing_since_ns = True, self.now_ns
                self.trend.reset()
                self._go(S.REST_OPEN, f'rest cooling: upright at {celsius(self.temp_k):.1f} degC > '
                                      f'{celsius(c.rest_open_above_k):.1f} degC: lid swinging open slowly')
            return
        if not c.thermal_hops:
            return
        ttl = self.trend.time_to_s(c.temp_max_k)
        if ttl < c.thermal_hop_margin_s:
            face = self.resting.name if self.resting is not None else 'UNKNOWN'
            self._thermal_key = ('thermal', self.thermal_hops_started)
            self.thermal_hops_started += 1
            self.queue.insert(0, HopGoal(self._thermal_key, c.thermal_hop_torque_nm, HopStart.NOW))
            self.trend.reset()
            self._thermal_why = (f'thermal hop: {celsius(self.temp_k):.1f} degC, {celsius(c.temp_max_k):.0f} degC '
                                 f'predicted in {ttl:.0f} s (< {c.thermal_hop_margin_s:g} s), resting {face}')
            self._start_due_goal()

    def _rest_swing_limit_ns(self) -> int:
        """A slow swing (open or back) that has not arrived by then has failed: twice the
        rate-limited travel plus a minute [ns]."""
        c = self.cfg
        return seconds_to_ns(2.0 * self.rest_open_target_rad() / c.rest_lid_rate_radps + 60.0)

    def rest_open_target_rad(self) -> float:
        """Where the slow swing open stops: just short of the lid reaching the ground [rad]."""
        return self.cfg.rover.lid_on_ground_rad - REST_ABOVE_GROUND_RAD

    def _rest_open_step(self) -> None:
        c = self.cfg
        if self.phase != Phase.ON_GROUND:
            # a lid settling onto the ground may bounce the rover a little; thrown off for longer
            # than settle_s it is not resting any more
            if self.rest_airborne_ns is None:
                self.rest_airborne_ns = self.now_ns
            if self.now_ns - self.rest_airborne_ns > seconds_to_ns(c.settle_s):
                self._enter_safe('rest cooling: the rover left the ground')
            return
        self.rest_airborne_ns = None
        why_close = None
        if self.temp_k is not None and self.temp_k < c.rest_close_below_k:
            why_close = f'cooled to {celsius(self.temp_k):.1f} degC < {celsius(c.rest_close_below_k):.1f} degC'
        elif self._head_due():
            why_close = 'a hop goal is due'
        swing_ns = self.now_ns - self.rest_swing_since_ns
        if not self.rest_released and swing_ns > self._rest_swing_limit_ns():
            limit = self._rest_swing_limit_ns() / NS_PER_S
            if not self.rest_lid_open:
                self._enter_safe(f'rest cooling: the lid did not close within {limit:.0f} s '
                                 f'(hinge at {math.degrees(self.last_hinge):.1f} deg)')
                return
            # the swing open stalled: back, and no rest cooling for an hour
            self._event(Severity.WARNING_HI, EventCode.NONE,
                        f'rest cooling: the lid did not reach the ground within {limit:.0f} s '
                        f'(hinge at {math.degrees(self.last_hinge):.1f} deg): swinging back, no rest '
                        f'cooling for {REST_BLOCKED_S:g} s')
            self.rest_blocked_until_ns = self.now_ns + seconds_to_ns(REST_BLOCKED_S)
            why_close = why_close or 'the swing open stalled'
        if self.rest_lid_open and why_close:
            self.rest_lid_open, self.rest_released = False, False
            self.rest_swing_since_ns = self.now_ns
            self.reason = f'rest cooling: {why_close}: lid swinging back slowly'
        if (self.rest_lid_open and not self.rest_released
                and self.last_hinge >= self.rest_open_target_rad() - REST_REACHED_RAD):
            self.rest_released = True
            self.reason = 'rest cooling: lid just above the ground, motor off: it comes to rest there'
        if (not self.rest_lid_open and abs(self.last_hinge) <= REST_CLOSED_RAD
                and abs(self.last_hinge_rate) < c.still_rate_radps):
            self.rest_swing = False
            self._go(S.CLOSED, 'rest cooling over: lid closed')

    # ------------------------------------------------------------------ the control period
    def _lid_target(self) -> float:
        return self.cfg.open_rad if self.state == S.OPEN else 0.0

    def _coasting(self) -> bool:
        """Ballistic flight with the lid settled closed: no angle loop (at any rate, so the
        50 Hz reference flies the same physics), a constant torque presses the lid onto its stop
        (`flight_hold_torque_nm`; 0: the motor off), and the next tick can be far away. The lid
        off its stop turns the loop back on. (Open, the spin pulls a free lid off pi: the angle
        loop holds it there at flight_lid_period_s.)"""
        return (self._lid_settled() and self.phase == Phase.IN_FLIGHT
                and self.state in (S.FLIGHT_CLOSED, S.CLOSE_BEFORE_LANDING))

    def _lid_settled(self) -> bool:
        target = self._lid_target()
        return (abs(self.last_hinge - target) <= self.cfg.lid_settled_rad
                and abs(self.last_hinge_rate) < self.cfg.still_rate_radps)

    def _period_ns(self) -> int:
        """The period to the next tick, chosen by the mode: fast while the hinge moves or the
        rover is in contact dynamics; the flight period in ballistic flight with the lid settled,
        shortened to tick at the next law switch and at the close-before-landing margin (closed
        and bouncing after the landing: the flight period while off the ground, shortened to tick
        at the predicted touchdown; landed and still, the settle period); the slow rest-cooling
        swing at rest_lid_period_s, its end fast (`_rest_swing_period_ns`); the rest period at
        rest, shortened to tick at the next scheduled goal [ns]."""
        c = self.cfg
        fast = seconds_to_ns(c.fast_period_s)
        if c.multirate and self.state == S.REST_OPEN:
            if not self.rest_released:
                return self._rest_swing_period_ns()
            if abs(self.last_hinge_rate) >= c.still_rate_radps or abs(self.last_rate) >= c.still_rate_radps:
                return fast                                              # the lid dropping onto the ground
            return self._rest_period_ns()
        if not c.multirate or self.state in (S.HOP, S.REST_OPEN):
            return fast
        if not self._lid_settled() or self.state == S.OPEN:
            if self.phase != Phase.IN_FLIGHT or self.state not in (S.OPEN, S.FLIGHT_CLOSED, S.CLOSE_BEFORE_LANDING):
                return fast
            # the angle loop in flight at flight_lid_period_s (a slew to the closed stop: its
            # last LID_APPROACH_RAD fast, as at 50 Hz), ticking at the law's next switch and at
            # the close margin / predicted touchdown
            period = (c.flight_lid_period_s if self.state == S.OPEN else
                      self._slew_period_s(0.0, LID_APPROACH_RAD, c.flight_lid_period_s))
            return max(fast, seconds_to_ns(min(period, self._flight_event_s())))
        if self.state == S.CLOSE_BEFORE_LANDING:
            # closed: the landing itself at the fast rate; the flight to it and the bounce
            # flights after it are ballistic, coasting (the contact dynamics between them are
            # not), up to the predicted touchdown (the IMU's delta-velocity and delta-angle hold
            # an impact inside a long sample exactly: dead reckoning).
            # Landed and still (motor off): it slides to a stop on the ground, settle_period_s
            if self._landed_still():
                return max(fast, seconds_to_ns(c.settle_period_s))
            if not self._coasting():
                return fast
            return max(fast, seconds_to_ns(min(c.flight_period_s, self._flight_event_s())))
        if self.state == S.FLIGHT_CLOSED:
            return max(fast, seconds_to_ns(min(c.flight_period_s, self._flight_event_s())))
        # CLOSED or SAFE (on the ground: at rest, SAFE ticks as slowly as CLOSED)
        if self.phase != Phase.ON_GROUND or abs(self.last_rate) >= c.still_rate_radps:
            return fast
        return self._rest_period_ns()

    def _flight_event_s(self) -> float:
        """Time to the next thing a flight tick must not step over [s]: closing before landing,
        the predicted touchdown; flying the attitude law, the close margin and the law's next
        switch at the present spin (inf: none known)."""
        c = self.cfg
        ttl = self.last_ttl_s if math.isfinite(self.last_ttl_s) else math.inf
        if self.state == S.CLOSE_BEFORE_LANDING:
            return ttl
        period = ttl - c.close_margin_s
        if not c.passive and abs(self.last_rate) > 0.0 and self.attitude_ns is not None:
            direction = math.copysign(1.0, self.last_rate)
            if c.policy == 'thermostat' and self.temp_k is not None:
                turn = thermostat_switch_distance(self.thermostat, self.state == S.OPEN, self._attitude,
                                                  direction, self.temp_k)
            else:
                turn = switch_distance(self.law, self.state == S.OPEN, self._attitude, direction)
            period = min(period, float(turn) / abs(self.last_rate))
        return period

    def _slew_period_s(self, target_rad: float, approach_rad: float, slow_s: float) -> float:
        """A lid slew: `slow_s` while it travels, shortened to tick where the hinge (at its
        present rate) comes within approach_rad of its target; the fast period from there, so the
        slew ends (on the target, the stop, the release) as at 50 Hz [s]."""
        c = self.cfg
        to_go = abs(target_rad - self.last_hinge) - approach_rad
        if to_go <= 0.0:
            return c.fast_period_s
        period = slow_s
        if (target_rad - self.last_hinge) * self.last_hinge_rate > 0.0:
            period = min(period, to_go / abs(self.last_hinge_rate))
        return period

    def _rest_swing_period_ns(self) -> int:
        """The slow swing at rest: rest_lid_period_s, its last REST_APPROACH_RAD fast [ns]."""
        c = self.cfg
        target = self.rest_open_target_rad() if self.rest_lid_open else 0.0
        period = self._slew_period_s(target, REST_APPROACH_RAD, c.rest_lid_period_s)
        return max(seconds_to_ns(c.fast_period_s), seconds_to_ns(period))

    def _rest_period_ns(self) -> int:
        """The rest period, shortened to tick at the next scheduled goal [ns]."""
        fast = seconds_to_ns(self.cfg.fast_period_s)
        period = seconds_to_ns(self.cfg.rest_period_s)
        if self.queue:
            head = self.queue[0]
            period = min(period, head.start_ns - self.now_ns) if head.start == HopStart.AT_TIME else fast
        return max(fast, period)

    def _flight_law(self, x: Inputs, why: str) -> None:
        if self.cfg.passive:
            if self.state != S.FLIGHT_CLOSED:
                self._go(S.FLIGHT_CLOSED, f'{why}: passive configuration, lid held closed')
            return
        if x.attitude_rad is None or not math.isfinite(x.attitude_rad):
            # no attitude, no law: the radiator might face the surface, so the lid stays closed
            if self.state != S.FLIGHT_CLOSED:
                self._go(S.FLIGHT_CLOSED, f'{why}: attitude unknown, lid held closed', Severity.WARNING_LO)
            return
        if self.temp_k is None:
            return
        was_open = self.law_open if self.state == S.OPEN else False
        if self.cfg.policy == 'thermostat':
            self.law_open, self.cold_hold = thermostat_decide(self.thermostat, was_open, self.cold_hold,
                                                              x.attitude_rad, self.temp_k)
        else:
            self.law_open, self.cold_hold = decide(self.law, was_open, self.cold_hold, x.attitude_rad, self.temp_k)
        thermostat = self.cfg.policy == 'thermostat'
        if self.law_open:
            if self.state != S.OPEN:
                at = f'theta_R = {math.degrees(x.attitude_rad):.1f} deg'
                self._go(S.OPEN, f'{why}: ' + (f'opening cools ({at}, {celsius(self.temp_k):.1f} degC)' if thermostat
                                               else f'radiator faces space ({at})'))
        elif self.state != S.FLIGHT_CLOSED:
            at = f'theta_R = {math.degrees(x.attitude_rad):.1f} deg'
            reason = ('cold guard' if self.cold_hold else
                      f'opening would not cool ({at})' if thermostat else f'radiator faces the surface ({at})')
            self._go(S.FLIGHT_CLOSED, f'{why}: {reason}')

    def _settle(self, x: Inputs) -> None:
        c = self.cfg
        if not self._closed_and_still():
            self.landed_still_since_ns = None
        elif self.landed_still_since_ns is None:
            self.landed_still_since_ns = self.now_ns
        steady = self.phase == Phase.ON_GROUND and (x.rate_radps is None or abs(x.rate_radps) < STEADY_RATE_RADPS)
        if not steady:
            self.ground_since_ns = None
            return
        if self.ground_since_ns is None:
            self.ground_since_ns = self.now_ns
        # not rotating for settle_s, and still by the estimator (no slide: its resting face is
        # known), or not rotating for resting_wait_s more (a pose it cannot classify)
        steady_ns = self.now_ns - self.ground_since_ns
        still = self.resting is None or self.resting != RestingAttitude.UNKNOWN
        if steady_ns >= seconds_to_ns(c.settle_s) and (still or steady_ns >= seconds_to_ns(c.settle_s + c.resting_wait_s)):
            closed = abs(self.hinge_at_touchdown) <= c.closed_tolerance_rad
            self.hops_completed += 1
            self._end_hop(closed, 'landed closed' if closed else
                          f'landed with the hinge at {math.degrees(self.hinge_at_touchdown):.1f} deg')
            self._go(S.CLOSED, 'landed and settled')
            self.ground_since_ns = None

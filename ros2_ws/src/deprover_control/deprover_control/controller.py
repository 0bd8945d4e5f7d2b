"""Thermal-controller state machine (pure core of the thermal_controller node): the paper's Fig. 2.

    CLOSED --hop goal--> HOP --lift-off--> OPEN <--law--> FLIGHT_CLOSED
                                              \\            /
                         predicted landing within margin: CLOSE_BEFORE_LANDING
                                              |
                          landed and settled: CLOSED (hop result)
    any state --stale input / sensor out of range / over- or under-temperature / SAFE cmd--> SAFE
    SAFE --RESET (inputs fresh, temperature in limits)--> CLOSED

Outputs per tick: a deployment command (CLOSED, FLIGHT_CLOSED, CLOSE_BEFORE_LANDING, SAFE:
position 0; OPEN: position pi; HOP: torque), the state, and events for every transition.
Times are integer nanoseconds at the interface.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from deprover_control.motor_control import MODE_POSITION, MODE_TORQUE
from deprover_control.thermal_law import LawConfig, decide

CLOSED, HOP, OPEN, CLOSE_BEFORE_LANDING, SAFE, FLIGHT_CLOSED = 0, 1, 2, 3, 4, 5
STATE_NAMES = {CLOSED: 'CLOSED', HOP: 'HOP', OPEN: 'OPEN', CLOSE_BEFORE_LANDING: 'CLOSE_BEFORE_LANDING',
               SAFE: 'SAFE', FLIGHT_CLOSED: 'FLIGHT_CLOSED'}
ON_GROUND, IN_FLIGHT = 0, 1
ACTIVITY_HI, WARNING_LO, WARNING_HI = 2, 3, 4
OK, VALIDATION_ERROR, EXECUTION_ERROR, BUSY = 0, 1, 2, 3
NOOP, CMD_SAFE, RESET, SET_THRESHOLDS = 0, 1, 2, 3
MODE_HOP_TORQUE, MODE_HOP_SPEED = 0, 1
NS = 1_000_000_000


@dataclass(frozen=True)
class ControllerConfig:
    law: LawConfig
    temp_max_k: float = 333.15
    temp_min_k: float = 243.15
    safe_temp_max_k: float = 348.15            # over-temperature: SAFE
    safe_temp_min_k: float = 238.15            # under-temperature: SAFE
    sensor_temp_range_k: tuple[float, float] = (173.15, 473.15)
    attitude_stale_s: float = 0.5
    temperature_stale_s: float = 5.0
    max_hop_torque_nm: float = 0.1
    speed_per_sqrt_torque: float = 0.724       # hop speed model v = c sqrt(T) [m/s / sqrt(N m)]
    escape_velocity_mps: float = 0.313
    close_margin_s: float = 8.0
    settle_s: float = 3.0
    max_push_s: float = 30.0
    open_rad: float = math.pi
    lid_torque_nm: float = 5e-3
    lid_rate_radps: float = 1.0
    closed_tolerance_rad: float = math.radians(5.0)
    passive: bool = False                      # a passive rover: no deployment law, lid held closed

    def __post_init__(self) -> None:
        for name in ('temp_max_k', 'temp_min_k', 'safe_temp_max_k', 'safe_temp_min_k', 'attitude_stale_s',
                     'temperature_stale_s', 'max_hop_torque_nm', 'speed_per_sqrt_torque', 'escape_velocity_mps',
                     'close_margin_s', 'settle_s', 'max_push_s', 'lid_torque_nm', 'lid_rate_radps'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f'{name} = {v!r} is outside the allowed range (0, inf)')
        if not self.safe_temp_min_k < self.temp_min_k < self.temp_max_k < self.safe_temp_max_k:
            raise ValueError('temperatures must satisfy safe_temp_min < temp_min < temp_max < safe_temp_max')


@dataclass
class Inputs:
    """One tick's view of the world (all from onboard sensors and the estimator)."""

    stamp_ns: int
    attitude_rad: float | None = None
    rate_radps: float | None = None
    phase: int | None = None
    time_to_landing_s: float = math.nan
    time_since_liftoff_s: float = math.nan
    liftoff_v: tuple[float, float] = (math.nan, math.nan)
    hinge_rad: float | None = None
    liftoff_event: bool = False
    touchdown_event: bool = False


@dataclass
class DeployCmd:
    mode: int
    target: float
    max_torque_nm: float
    max_rate_radps: float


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
    state: int
    reason: str
    events: list[tuple[int, str]] = field(default_factory=list)
    hop_done: HopOutcome | None = None


class ThermalControllerCore:
    """Feed `tick()` with each assembled tick, `temperature()` with each sample, `check()` on a
    timer (it finds stale inputs when ticks stop coming)."""

    def __init__(self, cfg: ControllerConfig) -> None:
        self.cfg = cfg
        self.law = cfg.law
        self.state = CLOSED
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
        self.liftoff_ns: int | None = None
        self.touchdown_ns: int | None = None
        self.ground_since_ns: int | None = None
        self.landing_x = 0.0
        self.hinge_at_touchdown = math.nan
        self.hops_completed = 0
        self.liftoff_v = (math.nan, math.nan)
        self.last_phase = ON_GROUND
        self.last_hinge = 0.0
        self._pending_events: list[tuple[int, str]] = []
        self._pending_hop: HopOutcome | None = None

    # ------------------------------------------------------------------ helpers
    def _go(self, state: int, reason: str, severity: int = ACTIVITY_HI) -> None:
        if state != self.state:
            self._pending_events.append((severity, f'{STATE_NAMES[self.state]} -> {STATE_NAMES[state]}: {reason}'))
        self.state = state
        self.reason = reason

    def _end_hop(self, success: bool, reason: str) -> None:
        flight = ((self.touchdown_ns - self.liftoff_ns) * 1e-9
                  if self.touchdown_ns is not None and self.liftoff_ns is not None else math.nan)
        speed = math.hypot(*self.liftoff_v) if all(map(math.isfinite, self.liftoff_v)) else math.nan
        self._pending_hop = HopOutcome(success, flight, speed, self.landing_x, reason)

    def hopping(self) -> bool:
        return self.state in (HOP, OPEN, FLIGHT_CLOSED, CLOSE_BEFORE_LANDING)

    def command(self) -> DeployCmd:
        c = self.cfg
        if self.state == HOP:
            return DeployCmd(MODE_TORQUE, self.hop_torque, max(self.hop_torque, 1e-9), 100.0)
        target = c.open_rad if self.state == OPEN else 0.0
        return DeployCmd(MODE_POSITION, target, c.lid_torque_nm, c.lid_rate_radps)

    def _output(self) -> Output:
        out = Output(self.command(), self.state, self.reason, self._pending_events, self._pending_hop)
        self._pending_events, self._pending_hop = [], None
        return out

    # ------------------------------------------------------------------ inputs
    def temperature(self, stamp_ns: int, temp_k: float) -> None:
        self.temp_ns = stamp_ns
        self.temp_k = temp_k

    def request_hop(self, mode: int, torque_nm: float, speed_mps: float, phase: int | None) -> tuple[bool, str]:
        """Validate a Hop goal; (accepted, reason)."""
        c = self.cfg
        if mode == MODE_HOP_TORQUE:
            if not (isinstance(torque_nm, float) and math.isfinite(torque_nm)) or not 0 < torque_nm <= c.max_hop_torque_nm:
                return False, f'torque_nm = {torque_nm!r} is outside the allowed range (0, {c.max_hop_torque_nm:g}] N m'
            torque = torque_nm
        elif mode == MODE_HOP_SPEED:
            if not (isinstance(speed_mps, float) and math.isfinite(speed_mps)) or speed_mps <= 0:
                return False, f'target_speed_mps = {speed_mps!r} is outside the allowed range (0, inf) m/s'
            torque = (speed_mps / c.speed_per_sqrt_torque) ** 2
            if torque > c.max_hop_torque_nm:
                return False, (f'target_speed_mps = {speed_mps:g} needs {torque:.3g} N m, above the limit '
                               f'{c.max_hop_torque_nm:g} N m')
        else:
            return False, f'mode = {mode!r} is not MODE_TORQUE (0) or MODE_SPEED (1)'
        predicted = c.speed_per_sqrt_torque * math.sqrt(torque)
        if predicted >= c.escape_velocity_mps:
            return False, (f'predicted hop speed {predicted:.3g} m/s would exceed the escape velocity '
                           f'{c.escape_velocity_mps:g} m/s')
        if self.hopping():
            return False, f'already hopping (state {STATE_NAMES[self.state]})'
        if self.state != CLOSED:
            return False, f'not ready: state {STATE_NAMES[self.state]} ({self.reason})'
        if phase != ON_GROUND:
            return False, 'not on the ground'
        self.hop_torque = torque
        self.hop_start_ns = self.now_ns
        self.liftoff_ns = self.touchdown_ns = None
        self.liftoff_v = (math.nan, math.nan)
        self._go(HOP, f'hop goal accepted: {torque:.4g} N m')
        return True, 'accepted'

    def service(self, opcode: int, args: list[float]) -> tuple[int, str]:
        """The command service: (status, message)."""
        if opcode == NOOP:
            return OK, 'noop'
        if opcode == CMD_SAFE:
            if self.hopping():
                self._end_hop(False, 'SAFE commanded')
            self._go(SAFE, 'SAFE commanded', WARNING_HI)
            return OK, 'SAFE: closed and holding'
        if opcode == RESET:
            if self.state != SAFE:
                return (BUSY, f'hopping (state {STATE_NAMES[self.state]})') if self.hopping() else (OK, 'not in SAFE')
            why = self._fault(self.now_ns)
            if why:
                return EXECUTION_ERROR, f'cannot leave SAFE: {why}'
            self._go(CLOSED, 'RESET commanded: faults cleared')
            return OK, 'CLOSED'
        if opcode == SET_THRESHOLDS:
            if len(args) != 2 or not all(math.isfinite(a) for a in args):
                return VALIDATION_ERROR, f'SET_THRESHOLDS needs 2 finite args [theta_th1_rad, theta_th2_rad], got {list(args)}'
            th1, th2 = args
            if not 0.0 < th1 < math.pi < th2 < 2 * math.pi:
                return VALIDATION_ERROR, (f'thresholds ({th1:.4g}, {th2:.4g}) rad must satisfy 0 < theta_th1 < pi '
                                          f'< theta_th2 < 2 pi')
            self.law = LawConfig(th1, th2, self.law.hysteresis_rad, self.law.cold_guard_k, self.law.cold_release_k)
            self._pending_events.append((ACTIVITY_HI, f'thresholds set to {math.degrees(th1):.2f}, '
                                                      f'{math.degrees(th2):.2f} deg'))
            return OK, 'thresholds set'
        return VALIDATION_ERROR, f'opcode = {opcode} is not one of NOOP 0, SAFE 1, RESET 2, SET_THRESHOLDS 3'

    # ------------------------------------------------------------------ faults
    def _fault(self, now_ns: int) -> str | None:
        c = self.cfg
        if self.first_ns is None:
            self.first_ns = now_ns
        # an input never received counts as stale once its limit has passed since start
        att_ns = self.first_ns if self.attitude_ns is None else self.attitude_ns
        if (now_ns - att_ns) * 1e-9 > c.attitude_stale_s:
            age = 'never received' if self.attitude_ns is None else f'{(now_ns - att_ns) * 1e-9:.2f} s old'
            return f'attitude estimate stale ({age}, limit {c.attitude_stale_s} s)'
        temp_ns = self.first_ns if self.temp_ns is None else self.temp_ns
        if (now_ns - temp_ns) * 1e-9 > c.temperature_stale_s:
            return f'temperature stale (limit {c.temperature_stale_s} s)'
        t = self.temp_k
        if t is None:
            return None
        lo, hi = c.sensor_temp_range_k
        if t is None or not math.isfinite(t) or not lo <= t <= hi:
            return f'temperature sensor out of range ({t!r} K, valid {lo:g}..{hi:g} K)'
        if t > c.safe_temp_max_k:
            return f'over-temperature {t - 273.15:.1f} degC > {c.safe_temp_max_k - 273.15:.1f} degC'
        if t < c.safe_temp_min_k:
            return f'under-temperature {t - 273.15:.1f} degC < {c.safe_temp_min_k - 273.15:.1f} degC'
        return None

    def check(self, now_ns: int) -> Output:
        """Periodic check (timer): stale inputs and limits; enters SAFE on a fault."""
        self._check(now_ns)
        return self._output()

    def _check(self, now_ns: int) -> None:
        self.now_ns = max(self.now_ns, now_ns)
        if self.state != SAFE:
            why = self._fault(self.now_ns)
            if why:
                if self.hopping():
                    self._end_hop(False, f'SAFE: {why}')
                self._go(SAFE, why, WARNING_HI)

    # ------------------------------------------------------------------ the tick
    def tick(self, x: Inputs) -> Output:
        self.now_ns = max(self.now_ns, x.stamp_ns)
        if x.attitude_rad is not None and math.isfinite(x.attitude_rad):
            self.attitude_ns = x.stamp_ns
        if x.hinge_rad is not None and math.isfinite(x.hinge_rad):
            self.last_hinge = x.hinge_rad
        if x.phase is not None:
            self.last_phase = x.phase
        c = self.cfg
        self._check(self.now_ns)
        if self.state == SAFE:
            return self._output()
        if x.liftoff_event and self.state == HOP:
            self.liftoff_ns = self.now_ns - int(round((x.time_since_liftoff_s if math.isfinite(x.time_since_liftoff_s)
                                                       else 0.0) * NS))
            self.liftoff_v = x.liftoff_v
        if x.touchdown_event and self.touchdown_ns is None and self.liftoff_ns is not None:
            self.touchdown_ns = self.now_ns
            self.hinge_at_touchdown = self.last_hinge
            if all(map(math.isfinite, self.liftoff_v)):
                self.landing_x += self.liftoff_v[0] * (self.touchdown_ns - self.liftoff_ns) * 1e-9
        if self.state == HOP:
            if self.last_phase == IN_FLIGHT:
                self._flight_law(x, 'lift-off')
            elif (self.now_ns - self.hop_start_ns) * 1e-9 > c.max_push_s or self.last_hinge > c.open_rad - 0.05:
                self._end_hop(False, 'no lift-off: hinge travel or push time used up')
                self._go(CLOSED, 'hop aborted: no lift-off', WARNING_LO)
        elif self.state in (OPEN, FLIGHT_CLOSED):
            if self.last_phase == ON_GROUND:
                self._go(CLOSE_BEFORE_LANDING, 'touchdown before the predicted landing', WARNING_LO)
            elif math.isfinite(x.time_to_landing_s) and x.time_to_landing_s <= c.close_margin_s:
                self._go(CLOSE_BEFORE_LANDING, f'predicted landing in {x.time_to_landing_s:.1f} s '
                                               f'(margin {c.close_margin_s:g} s)')
            else:
                self._flight_law(x, 'law')
        if self.state == CLOSE_BEFORE_LANDING:
            self._settle(x)
        return self._output()

    def _flight_law(self, x: Inputs, why: str) -> None:
        if self.cfg.passive:
            if self.state != FLIGHT_CLOSED:
                self._go(FLIGHT_CLOSED, f'{why}: passive configuration, lid held closed')
            return
        if x.attitude_rad is None or self.temp_k is None:
            return
        self.law_open, self.cold_hold = decide(self.law, self.law_open if self.state == OPEN else False,
                                               self.cold_hold, x.attitude_rad, self.temp_k)
        if self.law_open:
            if self.state != OPEN:
                self._go(OPEN, f'{why}: radiator faces space (theta_R = {math.degrees(x.attitude_rad):.1f} deg)')
        else:
            reason = ('cold guard' if self.cold_hold else
                      f'radiator faces the surface (theta_R = {math.degrees(x.attitude_rad):.1f} deg)')
            if self.state != FLIGHT_CLOSED:
                self._go(FLIGHT_CLOSED, f'{why}: {reason}')

    def _settle(self, x: Inputs) -> None:
        c = self.cfg
        steady = self.last_phase == ON_GROUND and (x.rate_radps is None or abs(x.rate_radps) < 0.05)
        if not steady:
            self.ground_since_ns = None
            return
        if self.ground_since_ns is None:
            self.ground_since_ns = self.now_ns
        if (self.now_ns - self.ground_since_ns) * 1e-9 >= c.settle_s:
            closed = abs(self.hinge_at_touchdown) <= c.closed_tolerance_rad
            self.hops_completed += 1
            self._end_hop(closed, 'landed closed' if closed else
                          f'landed with the hinge at {math.degrees(self.hinge_at_touchdown):.1f} deg')
            self._go(CLOSED, 'landed and settled')
            self.ground_since_ns = None

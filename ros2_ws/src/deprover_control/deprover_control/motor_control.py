"""Motor driver logic (pure core of the motor_driver node): deployment command -> PWM duty.

Position mode: a cascaded angle loop on the encoder. Rate demand r* = clip(k_pos (target -
theta), +-max_rate), torque demand tau = clip(k_eff (r* - thetad), +-max_torque). The plant holds
the duty for the command's period T (`Command.period_ns`, 0: the default fast period), so the
discrete rate loop removes k_eff T / I of the rate error per hold (I: the hinge's inertia):
k_eff = k_rate up to T = rate_loop_period_s, k_rate rate_loop_period_s / T beyond, so a long
hold (the slow rest-cooling swing) keeps the pole tuned at 50 Hz instead of ringing. Torque
mode: tau = clip(target, +-max_torque). The torque becomes a duty through the motor model:
  drive 'current': duty = tau / tau_stall_out          (current-regulated H-bridge)
  drive 'voltage': duty = (tau R / (eta N k_t) + k_e N thetad) / V   (back-EMF compensated)
clipped to [-1, 1].

Stall detection: in position mode, the torque at its limit, the hinge slower than `stall_rate`
and the angle error above `stall_error` for `stall_time_s`: duty 0, an event, latched until a
new command (a higher sequence number) arrives.
Command watchdog: the last command older than `command_timeout_s` (sim time): duty 0, enable
false, an event; cleared by the next fresh command.
Off mode (MODE_OFF): duty 0, enable false. The controller commands it when the rover rests
closed on the ground (the stop holds the lid), so the plant can treat the rover as at rest.

`MotorModel` is the motor's data sheet and drive: the plant (the real motor) and the driver
(what it commands) declare the same parameters from it, so they cannot disagree.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from deprover_control.enums import EventCode, MotorMode, Severity
from deprover_control.events import CoreEvent
from deprover_control.params import ConfigError, check_fields, spec
from deprover_control.units import NS_PER_S, seconds_to_ns

RPM_TO_RADPS = 2.0 * math.pi / 60.0
TORQUE_AT_LIMIT = 0.999          # |tau| >= this fraction of the limit counts as saturated

MOTOR_MODES = frozenset(MotorMode)       # the valid command modes


@dataclass(frozen=True)
class MotorModel:
    """The DC gear motor of Table 3 and its H-bridge drive."""

    stall_torque_nm: float = spec(4.86e-3, 'stall torque at the motor shaft (Table 3)', 'N m', lo=0.0, lo_open=True)
    no_load_speed_rpm: float = spec(6300.0, 'no-load speed at the motor shaft (Table 3)', 'rpm', lo=0.0, lo_open=True)
    torque_constant_nm_per_a: float = spec(4.46e-3, 'torque constant k_t (Table 3)', 'N m/A', lo=0.0, lo_open=True)
    gear_ratio: float = spec(275.0, 'gear ratio N (Table 3)', lo=0.0, lo_open=True)
    gear_efficiency: float = spec(1.0, 'gear efficiency eta', lo=0.0, hi=1.0, lo_open=True)
    drive: str = spec('current', 'H-bridge drive: current (duty = fraction of the stall current, a torque '
                                 'source) or voltage (duty = fraction of the supply voltage, back-EMF acts)',
                      choices=('current', 'voltage'))
    supply_voltage_v: float | None = None      # None: the nominal voltage k_e * omega_noload

    def __post_init__(self) -> None:
        check_fields(self)
        if self.supply_voltage_v is not None and not (math.isfinite(self.supply_voltage_v)
                                                      and self.supply_voltage_v > 0):
            raise ConfigError(f'supply_voltage_v = {self.supply_voltage_v!r} is outside the allowed range (0, inf)')

    @property
    def nominal_voltage_v(self) -> float:
        """k_e omega_noload (k_e = k_t in SI) [V]."""
        return self.torque_constant_nm_per_a * self.no_load_speed_rpm * RPM_TO_RADPS

    @property
    def voltage_v(self) -> float:
        return self.nominal_voltage_v if self.supply_voltage_v is None else self.supply_voltage_v

    @property
    def resistance_ohm(self) -> float:
        """R = k_t V_nom / tau_stall [ohm]."""
        return self.torque_constant_nm_per_a * self.nominal_voltage_v / self.stall_torque_nm

    @property
    def output_stall_torque_nm(self) -> float:
        """Hinge torque at full duty and zero speed [N m]."""
        return (self.gear_efficiency * self.gear_ratio * self.torque_constant_nm_per_a * self.voltage_v
                / self.resistance_ohm)

    def duty_for(self, torque_nm: float, hinge_rate_radps: float) -> float:
        """PWM duty that makes the hinge torque (at this hinge rate), clipped to [-1, 1]."""
        if self.drive == 'current':
            duty = torque_nm / self.output_stall_torque_nm
        else:
            kt, n = self.torque_constant_nm_per_a, self.gear_ratio
            duty = (torque_nm * self.resistance_ohm / (self.gear_efficiency * n * kt) + kt * n * hinge_rate_radps) / self.voltage_v
        return max(-1.0, min(1.0, duty))


@dataclass(frozen=True)
class DriverConfig:
    """Parameters of the motor driver."""

    k_pos_per_s: float = spec(2.0, 'angle loop gain: rate demand per rad of error', '1/s', lo=0.0, lo_open=True)
    k_rate_nms_per_rad: float = spec(0.02, 'rate loop gain: torque per rad/s of rate error, for holds of '
                                           'rate_loop_period_s (a longer hold scales it down)', 'N m s/rad',
                                     lo=0.0, lo_open=True)
    rate_loop_period_s: float = spec(0.02, 'the hold k_rate is tuned for: a command held longer (its period) gets '
                                           'k_rate x this / the period, so k T / I stays as tuned', 's',
                                     lo=1e-3, hi=1.0)
    command_timeout_s: float = spec(0.5, 'watchdog: last command older than this (sim time): duty 0', 's',
                                    lo=0.0, lo_open=True)
    stall_time_s: float = spec(2.0, 'stall: torque at its limit, hinge still, error large this long', 's',
                               lo=0.0, lo_open=True)
    stall_rate_radps: float = spec(0.01, 'stall: hinge slower than this', 'rad/s', lo=0.0, lo_open=True)
    stall_error_rad: float = spec(0.05, 'stall: angle error larger than this', 'rad', lo=0.0, lo_open=True)
    motor: MotorModel = field(default_factory=MotorModel)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class Command:
    mode: int
    target: float
    max_torque_nm: float
    max_rate_radps: float
    sequence: int
    stamp_ns: int
    period_ns: int = 0          # control period to the next tick (passed on to the plant) [ns]


def validate_command(cmd: Command) -> str | None:
    """None if the command is usable, else why not."""
    if cmd.mode not in MOTOR_MODES:
        return f'mode = {cmd.mode} is not one of ' + ', '.join(f'MODE_{m.name} ({m.value})' for m in MotorMode)
    for name in ('target', 'max_torque_nm', 'max_rate_radps'):
        v = getattr(cmd, name)
        if not math.isfinite(v):
            return f'{name} = {v!r} is not finite'
    if cmd.max_torque_nm <= 0 or cmd.max_rate_radps <= 0:
        return f'max_torque_nm = {cmd.max_torque_nm!r}, max_rate_radps = {cmd.max_rate_radps!r} must be > 0'
    return None


@dataclass
class DriverOutput:
    duty: float
    enable: bool
    torque_nm: float
    events: list[CoreEvent]


class MotorDriverCore:
    """One `step` per encoder sample."""

    def __init__(self, cfg: DriverConfig) -> None:
        self.cfg = cfg
        self.cmd: Command | None = None
        self.stale = False
        self.stalled_seq: int | None = None
        self.stall_ns = 0                  # time at the torque limit with the hinge still [ns]
        self.stall_armed = False           # the stall condition held at the last sample (under this command)
        self.last_ns: int | None = None
        self.rejected = 0

    def command(self, cmd: Command) -> str | None:
        """Take a new command; returns the rejection reason if it is invalid (then ignored)."""
        why = validate_command(cmd)
        if why is not None:
            self.rejected += 1
            return why
        if self.cmd is None or cmd.sequence != self.cmd.sequence or cmd.mode != self.cmd.mode:
            self.stall_ns = 0
            self.stall_armed = False
        self.cmd = cmd
        return None

    def rate_gain(self, period_ns: int) -> float:
        """The rate loop's gain for a duty held `period_ns` (0: the default fast period): k_rate
        up to rate_loop_period_s, k_rate rate_loop_period_s / T beyond, so the discrete loop's
        pole k T / I (the fraction of the rate error one hold removes) stays as tuned [N m s/rad]."""
        k, tuned_ns = self.cfg.k_rate_nms_per_rad, seconds_to_ns(self.cfg.rate_loop_period_s)
        return k if period_ns <= tuned_ns else k * tuned_ns / period_ns

    def step(self, stamp_ns: int, theta_rad: float, theta_dot_radps: float,
             command_for_tick: bool = True) -> DriverOutput:
        """The duty for the encoder sample of this tick. `command_for_tick` False: the tick's
        command never came (lockstep timeout): duty 0, the watchdog still counting."""
        events: list[CoreEvent] = []
        dt_ns = 0 if self.last_ns is None else max(0, stamp_ns - self.last_ns)
        self.last_ns = stamp_ns
        cmd = self.cmd
        timeout_s = self.cfg.command_timeout_s
        if cmd is None or stamp_ns - cmd.stamp_ns > seconds_to_ns(timeout_s):
            if not self.stale:
                age_s = math.nan if cmd is None else (stamp_ns - cmd.stamp_ns) / NS_PER_S
                age = 'no command yet' if cmd is None else f'last command {age_s:.2f} s old'
                events.append(CoreEvent.of(Severity.WARNING_HI, EventCode.WATCHDOG,
                                           f'command watchdog: {age} (timeout {timeout_s} s): duty 0',
                                           age_s=age_s, timeout_s=timeout_s))
            self.stale = True
            return DriverOutput(0.0, False, 0.0, events)
        if not command_for_tick:
            return DriverOutput(0.0, False, 0.0, events)
        if self.stale:
            events.append(CoreEvent.of(Severity.WARNING_LO, EventCode.WATCHDOG_CLEARED,
                                       'command watchdog cleared: fresh command'))
            self.stale = False
        if not (math.isfinite(theta_rad) and math.isfinite(theta_dot_radps)):
            events.append(CoreEvent.of(Severity.WARNING_HI, EventCode.ENCODER_INVALID,
                                       'encoder sample not finite: duty 0'))
            return DriverOutput(0.0, False, 0.0, events)
        if self.stalled_seq is not None and self.stalled_seq == cmd.sequence:
            return DriverOutput(0.0, False, 0.0, events)
        self.stalled_seq = None
        if cmd.mode == MotorMode.OFF:
            self.stall_ns, self.stall_armed = 0, False
            return DriverOutput(0.0, False, 0.0, events)
        if cmd.mode == MotorMode.TORQUE:
            tau = max(-cmd.max_torque_nm, min(cmd.max_torque_nm, cmd.target))
        else:
            err = cmd.target - theta_rad
            rate_star = max(-cmd.max_rate_radps, min(cmd.max_rate_radps, self.cfg.k_pos_per_s * err))
            tau = max(-cmd.max_torque_nm, min(cmd.max_torque_nm, self.rate_gain(cmd.period_ns) * (rate_star - theta_dot_radps)))
            at_limit = abs(tau) >= TORQUE_AT_LIMIT * cmd.max_torque_nm
            if at_limit and abs(theta_dot_radps) < self.cfg.stall_rate_radps and abs(err) > self.cfg.stall_error_rad:
                # the interval since the last sample counts once the stall held at its start
                # (under this command): a long rest tick before a new command is not stall time
                if self.stall_armed:
                    self.stall_ns += dt_ns
                self.stall_armed = True
                if self.stall_ns >= seconds_to_ns(self.cfg.stall_time_s):
                    self.stalled_seq = cmd.sequence
                    self.stall_ns = 0
                    events.append(CoreEvent.of(
                        Severity.WARNING_HI, EventCode.STALL,
                        f'stall: hinge at {math.degrees(theta_rad):.1f} deg, target {math.degrees(cmd.target):.1f} deg, '
                        f'torque at its limit {cmd.max_torque_nm:g} N m for {self.cfg.stall_time_s} s: duty 0',
                        hinge_rad=theta_rad, target_rad=cmd.target, max_torque_nm=cmd.max_torque_nm,
                        stall_time_s=self.cfg.stall_time_s))
                    return DriverOutput(0.0, False, 0.0, events)
            else:
                self.stall_ns, self.stall_armed = 0, False
        return DriverOutput(self.cfg.motor.duty_for(tau, theta_dot_radps), True, tau, events)


class CommandMatcher:
    """Strict lockstep pairing of encoder samples with the deployment command of the same stamp.

    An encoder sample of stamp t is answered once the command stamped t has arrived, with that
    command. If it has not arrived within `wait_s` of the node's wait clock (`expire`), the sample
    is answered without one (`has_command` False: the driver outputs duty 0 and the node reports
    a lockstep timeout): never with an older command. After such a timeout the commands are
    lost: samples are answered at once, without one, until a command arrives again. Samples are
    answered in stamp order, each once. Pure: the node supplies the wait clock's readings.
    """

    def __init__(self, wait_s: float) -> None:
        self.wait_s = wait_s
        self.waiting: dict[int, tuple[float, float, float]] = {}   # stamp -> (theta, rate, arrival)
        self.cmd_stamps: set[int] = set()
        self.last_answered_ns = -1
        self.dropped_late = 0               # samples older than one already answered
        self.lost = False                   # a wait timed out and no command has come since

    def _release(self, upto_ns: int) -> list[tuple[int, float, float, bool]]:
        """Every waiting sample with stamp <= upto, oldest first, with whether its command came."""
        out = [(s, *self.waiting.pop(s)[:2], s in self.cmd_stamps)
               for s in sorted(s for s in self.waiting if s <= upto_ns)]
        self.cmd_stamps = {s for s in self.cmd_stamps if s > upto_ns}
        if out:
            self.last_answered_ns = out[-1][0]
        return out

    def on_command(self, stamp_ns: int) -> list[tuple[int, float, float, bool]]:
        """A valid command of this stamp arrived: the samples now to answer."""
        self.lost = False
        self.cmd_stamps.add(stamp_ns)
        return self._release(stamp_ns) if stamp_ns in self.waiting else []

    def on_sample(self, stamp_ns: int, theta: float, rate: float, now: float) -> list[tuple[int, float, float, bool]]:
        """An encoder sample arrived at wait-clock time `now`: the samples now to answer."""
        if stamp_ns <= self.last_answered_ns:
            self.dropped_late += 1
            return []
        self.waiting[stamp_ns] = (theta, rate, now)
        if stamp_ns in self.cmd_stamps or self.lost:
            return self._release(stamp_ns)
        return []

    def expire(self, now: float) -> list[tuple[int, float, float, bool]]:
        """Samples whose wait has run out at wait-clock time `now` (with all older ones)."""
        late = [s for s, (_, _, arrived) in self.waiting.items() if now - arrived > self.wait_s]
        if not late:
            return []
        self.lost = True
        return self._release(max(late))

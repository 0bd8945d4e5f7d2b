"""Motor driver logic (pure core of the motor_driver node): deployment command -> PWM duty.

Position mode: a cascaded angle loop on the encoder. Rate demand r* = clip(k_pos (target -
theta), +-max_rate), torque demand tau = clip(k_rate (r* - thetad), +-max_torque). Torque mode:
tau = clip(target, +-max_torque). The torque becomes a duty through the motor model:
  drive 'current': duty = tau / tau_stall_out          (current-regulated H-bridge)
  drive 'voltage': duty = (tau R / (eta N k_t) + k_e N thetad) / V   (back-EMF compensated)
clipped to [-1, 1].

Stall detection: in position mode, the torque at its limit, the hinge slower than `stall_rate`
and the angle error above `stall_error` for `stall_time_s`: duty 0, an event, latched until a
new command (a higher sequence number) arrives.
Command watchdog: the last command older than `command_timeout_s` (sim time): duty 0, enable
false, an event; cleared by the next fresh command.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

MODE_POSITION, MODE_TORQUE = 0, 1


@dataclass(frozen=True)
class MotorModel:
    """What the driver knows of the motor (Table 3 by default)."""

    stall_torque_nm: float = 4.86e-3
    no_load_speed_rpm: float = 6300.0
    torque_constant_nm_per_a: float = 4.46e-3
    gear_ratio: float = 275.0
    gear_efficiency: float = 1.0
    supply_voltage_v: float | None = None
    drive: str = 'current'

    def __post_init__(self) -> None:
        for name in ('stall_torque_nm', 'no_load_speed_rpm', 'torque_constant_nm_per_a', 'gear_ratio'):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f'{name} = {v!r} is outside the allowed range (0, inf)')
        if not 0 < self.gear_efficiency <= 1:
            raise ValueError(f'gear_efficiency = {self.gear_efficiency!r} is outside the allowed range (0, 1]')
        if self.drive not in ('current', 'voltage'):
            raise ValueError(f"drive = {self.drive!r} is not one of 'current', 'voltage'")

    @property
    def nominal_voltage_v(self) -> float:
        return self.torque_constant_nm_per_a * self.no_load_speed_rpm * 2 * math.pi / 60

    @property
    def voltage_v(self) -> float:
        return self.supply_voltage_v or self.nominal_voltage_v

    @property
    def resistance_ohm(self) -> float:
        return self.torque_constant_nm_per_a * self.nominal_voltage_v / self.stall_torque_nm

    @property
    def output_stall_torque_nm(self) -> float:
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
    motor: MotorModel = MotorModel()
    k_pos_per_s: float = 2.0
    k_rate_nms_per_rad: float = 0.02
    command_timeout_s: float = 0.5
    stall_time_s: float = 2.0
    stall_rate_radps: float = 0.01
    stall_error_rad: float = 0.05

    def __post_init__(self) -> None:
        for name in ('k_pos_per_s', 'k_rate_nms_per_rad', 'command_timeout_s', 'stall_time_s',
                     'stall_rate_radps', 'stall_error_rad'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f'{name} = {v!r} is outside the allowed range (0, inf)')


@dataclass(frozen=True)
class Command:
    mode: int
    target: float
    max_torque_nm: float
    max_rate_radps: float
    sequence: int
    stamp_ns: int


def validate_command(cmd: Command) -> str | None:
    """None if the command is usable, else why not."""
    if cmd.mode not in (MODE_POSITION, MODE_TORQUE):
        return f'mode = {cmd.mode} is not MODE_POSITION (0) or MODE_TORQUE (1)'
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
    events: list[tuple[int, str]]       # (severity, text)


WARNING_LO, WARNING_HI = 3, 4


class MotorDriverCore:
    """One `step` per encoder sample."""

    def __init__(self, cfg: DriverConfig) -> None:
        self.cfg = cfg
        self.cmd: Command | None = None
        self.stale = False
        self.stalled_seq: int | None = None
        self.stall_s = 0.0
        self.last_ns: int | None = None
        self.rejected = 0

    def command(self, cmd: Command) -> str | None:
        """Take a new command; returns the rejection reason if it is invalid (then ignored)."""
        why = validate_command(cmd)
        if why is not None:
            self.rejected += 1
            return why
        if self.cmd is None or cmd.sequence != self.cmd.sequence or cmd.mode != self.cmd.mode:
            self.stall_s = 0.0
        self.cmd = cmd
        return None

    def step(self, stamp_ns: int, theta_rad: float, theta_dot_radps: float) -> DriverOutput:
        events: list[tuple[int, str]] = []
        dt = 0.0 if self.last_ns is None else max(0.0, (stamp_ns - self.last_ns) * 1e-9)
        self.last_ns = stamp_ns
        cmd = self.cmd
        if cmd is None or (stamp_ns - cmd.stamp_ns) * 1e-9 > self.cfg.command_timeout_s:
            if not self.stale:
                age = 'no command yet' if cmd is None else f'last command {(stamp_ns - cmd.stamp_ns) * 1e-9:.2f} s old'
                events.append((WARNING_HI, f'command watchdog: {age} (timeout {self.cfg.command_timeout_s} s): duty 0'))
            self.stale = True
            return DriverOutput(0.0, False, 0.0, events)
        if self.stale:
            events.append((WARNING_LO, 'command watchdog cleared: fresh command'))
            self.stale = False
        if not (math.isfinite(theta_rad) and math.isfinite(theta_dot_radps)):
            events.append((WARNING_HI, 'encoder sample not finite: duty 0'))
            return DriverOutput(0.0, False, 0.0, events)
        if self.stalled_seq is not None and self.stalled_seq == cmd.sequence:
            return DriverOutput(0.0, False, 0.0, events)
        self.stalled_seq = None
        if cmd.mode == MODE_TORQUE:
            tau = max(-cmd.max_torque_nm, min(cmd.max_torque_nm, cmd.target))
        else:
            err = cmd.target - theta_rad
            rate_star = max(-cmd.max_rate_radps, min(cmd.max_rate_radps, self.cfg.k_pos_per_s * err))
            tau = max(-cmd.max_torque_nm, min(cmd.max_torque_nm, self.cfg.k_rate_nms_per_rad * (rate_star - theta_dot_radps)))
            at_limit = abs(tau) >= 0.999 * cmd.max_torque_nm
            if at_limit and abs(theta_dot_radps) < self.cfg.stall_rate_radps and abs(err) > self.cfg.stall_error_rad:
                self.stall_s += dt
                if self.stall_s >= self.cfg.stall_time_s:
                    self.stalled_seq = cmd.sequence
                    self.stall_s = 0.0
                    events.append((WARNING_HI, f'stall: hinge at {math.degrees(theta_rad):.1f} deg, target '
                                               f'{math.degrees(cmd.target):.1f} deg, torque at its limit '
                                               f'{cmd.max_torque_nm:g} N m for {self.cfg.stall_time_s} s: duty 0'))
                    return DriverOutput(0.0, False, 0.0, events)
            else:
                self.stall_s = 0.0
        return DriverOutput(self.cfg.motor.duty_for(tau, theta_dot_radps), True, tau, events)

"""Hinge actuation: the DC gear motor of Table 3, and the torque laws of section 4.2.

Positive torque opens the hinge (increases theta_AB = phi_B - phi_A): it acts as -tau on A and
+tau on B. SI units: N m, rad, rad/s, V, A, ohm.

DC motor (armature inductance neglected: its time constant is far below the hop's):
    omega_m = N * theta_dot                         motor shaft speed
    i       = (duty * V_s - k_e * omega_m) / R      armature current
    tau     = eta * N * k_t * i                     output torque at the hinge
with k_e = k_t (SI), R = k_t * V_nom / tau_stall and V_nom = k_e * omega_noload, from the
stall torque, no-load speed and torque constant of the data sheet (Table 3). The reflected rotor
inertia N^2 J_rotor is added to the hinge by the multibody model (`reflected_inertia_kgm2`).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from deprover_control.motor_control import RPM_TO_RADPS, MotorModel
from deprover_sim.hop.geometry import check_positive, check_range

TorqueLaw = Callable[[float, float, float], float]
"""tau = law(t_s, theta_rad, theta_dot_radps) [N m]. A law the compiled core can evaluate too
carries a `spec` attribute (LawSpec)."""


@dataclass(frozen=True)
class LawSpec:
    """A torque law as data for the compiled core (`compiled.law_torque`): kind and parameters.
    A law with a spec does not depend on t (the compiled core does not pass it)."""

    kind: int
    params: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.params) != LAW_PARAMS.get(self.kind, -1):
            raise ValueError(f'LawSpec kind {self.kind}: expected {LAW_PARAMS.get(self.kind)} parameters, '
                             f'got {len(self.params)}')


def _with_spec(law: TorqueLaw, kind: int, *params: float) -> TorqueLaw:
    law.spec = LawSpec(kind, tuple(float(v) for v in params))
    return law

# torque law kinds of LawSpec (the compiled core's `law_torque` reads the same numbers)
LAW_CONST, LAW_PD, LAW_SERVO_MOTOR, LAW_DC_DUTY, LAW_JAM = range(5)
LAW_PARAMS = {LAW_CONST: 1, LAW_PD: 4, LAW_SERVO_MOTOR: 9, LAW_DC_DUTY: 7, LAW_JAM: 3}   # parameters per kind
_DATA_SHEET = MotorModel()         # Table 3, as the motor driver knows it (one definition)


@dataclass(frozen=True)
class DCMotor:
    """Brushed DC gear motor with H-bridge PWM drive."""

    stall_torque_nm: float = _DATA_SHEET.stall_torque_nm        # at the motor shaft, nominal voltage
    no_load_speed_rpm: float = _DATA_SHEET.no_load_speed_rpm    # at the motor shaft, nominal voltage
    torque_constant_nm_per_a: float = _DATA_SHEET.torque_constant_nm_per_a
    gear_ratio: float = _DATA_SHEET.gear_ratio
    supply_voltage_v: float | None = None   # None: the nominal voltage k_e * omega_noload
    gear_efficiency: float = _DATA_SHEET.gear_efficiency       # eta in (0, 1]
    back_emf: bool = True                   # False: torque-only model (no no-load speed limit)
    rotor_inertia_kgm2: float = 0.0         # J_rotor at the motor shaft

    def __post_init__(self) -> None:
        check_positive('stall_torque_nm', self.stall_torque_nm, 'N m')
        check_positive('no_load_speed_rpm', self.no_load_speed_rpm, 'rpm')
        check_positive('torque_constant_nm_per_a', self.torque_constant_nm_per_a, 'N m/A')
        check_positive('gear_ratio', self.gear_ratio, '')
        if self.supply_voltage_v is not None:
            check_positive('supply_voltage_v', self.supply_voltage_v, 'V')
        check_range('gear_efficiency', self.gear_efficiency, 0.0, 1.0, hi_open=False)
        check_range('rotor_inertia_kgm2', self.rotor_inertia_kgm2, 0.0, math.inf, 'kg m^2', lo_open=False)

    @property
    def nominal_voltage_v(self) -> float:
        return self.torque_constant_nm_per_a * self.no_load_speed_rpm * RPM_TO_RADPS

    @property
    def voltage_v(self) -> float:
        return self.nominal_voltage_v if self.supply_voltage_v is None else self.supply_voltage_v

    @property
    def resistance_ohm(self) -> float:
        return self.torque_constant_nm_per_a * self.nominal_voltage_v / self.stall_torque_nm

    @property
    def reflected_inertia_kgm2(self) -> float:
        """Rotor inertia seen at the hinge, N^2 J_rotor [kg m^2]."""
        return self.gear_ratio ** 2 * self.rotor_inertia_kgm2

    @property
    def output_stall_torque_nm(self) -> float:
        """Hinge torque at full duty and zero speed [N m]."""
        return self.gear_efficiency * self.gear_ratio * self.torque_constant_nm_per_a * self.voltage_v / self.resistance_ohm

    def dc_params(self) -> tuple[float, ...]:
        """k_t, N, V, R, eta, back_emf (1/0): the motor as the compiled core's laws take it."""
        return (self.torque_constant_nm_per_a, self.gear_ratio, self.voltage_v, self.resistance_ohm,
                self.gear_efficiency, 1.0 if self.back_emf else 0.0)

    def hinge_torque(self, duty: float, hinge_rate_radps: float) -> float:
        """Output torque for PWM duty in [-1, 1] at the given hinge rate [N m]."""
        duty = min(1.0, max(-1.0, duty))
        emf = self.torque_constant_nm_per_a * self.gear_ratio * hinge_rate_radps if self.back_emf else 0.0
        current = (duty * self.voltage_v - emf) / self.resistance_ohm
        return self.gear_efficiency * self.gear_ratio * self.torque_constant_nm_per_a * current


@dataclass(frozen=True)
class AngleServo:
    """The prototype's angle control: duty = clip(kp * (theta_cmd - theta) - kd * theta_dot, -1, 1).

    kp = 2/pi per rad (full duty at a 90 deg error) makes "a large angle command give high
    torque", as the paper says of its PWM angle control; kd = 0 (the paper names no damping).
    """

    kp_per_rad: float = 2.0 / math.pi
    kd_s_per_rad: float = 0.0

    def duty(self, target_rad: float, theta_rad: float, theta_dot_radps: float) -> float:
        raw = self.kp_per_rad * (target_rad - theta_rad) - self.kd_s_per_rad * theta_dot_radps
        return min(1.0, max(-1.0, raw))


def constant_torque(torque_nm: float) -> TorqueLaw:
    """Section 4.2 push-off: a constant hinge torque."""
    return _with_spec(lambda t, theta, theta_dot: torque_nm, LAW_CONST, torque_nm)


def pd_to_angle(target_rad: float, kp_nm_per_rad: float, kd_nms_per_rad: float, limit_nm: float) -> TorqueLaw:
    """Section 4.2 flight law: PD control of theta_AB to the target, saturated at +-limit [N m]."""
    def law(t: float, theta: float, theta_dot: float) -> float:
        tau = kp_nm_per_rad * (target_rad - theta) - kd_nms_per_rad * theta_dot
        return min(limit_nm, max(-limit_nm, tau))
    return _with_spec(law, LAW_PD, target_rad, kp_nm_per_rad, kd_nms_per_rad, limit_nm)


def servo_motor_law(motor: DCMotor, servo: AngleServo, target_rad: float) -> TorqueLaw:
    """The prototype: angle servo -> PWM duty -> DC motor torque."""
    def law(t: float, theta: float, theta_dot: float) -> float:
        return motor.hinge_torque(servo.duty(target_rad, theta, theta_dot), theta_dot)
    return _with_spec(law, LAW_SERVO_MOTOR, target_rad, servo.kp_per_rad, servo.kd_s_per_rad, *motor.dc_params())

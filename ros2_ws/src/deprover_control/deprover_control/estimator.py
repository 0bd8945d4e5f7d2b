"""Attitude and flight-phase estimator (pure core of the attitude_estimator node).

Filter: a two-state Kalman filter on x = [theta_R, b_g] (attitude of Body B in the X-Z plane and
the gyro bias). Prediction with the gyro: theta += (omega_meas - b_g) dt, process noise from the
gyro's white noise and a bias random walk; update with the sun sensor, which measures the sun's
direction in B's frame: theta_R = alpha_sun - beta_meas (alpha_sun, the sun's direction
projected on the X-Z plane, is known from the ephemeris / configuration). Innovations are
wrapped to (-pi, pi].

Phase: ON_GROUND while any contact switch is closed, IN_FLIGHT once none has been closed for
`debounce_ticks` consecutive ticks (lift-off time = the first open tick), and back ON_GROUND at
the first closed tick (the switches latch any contact during a tick, so a 30 ms bounce between
two samples is still seen). At touchdown the velocity integrator restarts from the ballistic
velocity.

Lift-off velocity: on the ground the accelerometer (specific force at B's centre of mass) is
rotated to the world with the estimated attitude and integrated with gravity added back:
v_B += (R(theta) f + g) dt, reset to zero while the rover is still. At lift-off the system
centre-of-mass velocity follows from the hinge kinematics (encoder):
v_com = v_B + m_A / M (v_A - v_B), v_A - v_B = omega_B perp(u_B) - omega_A perp(u_A).
Time to landing: ballistic, back to the lift-off height: 2 v_z / g - t_since_liftoff.

Samples with NaN or outside the sensors' ranges are rejected and counted, never fused.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi
ON_GROUND, IN_FLIGHT = 0, 1


def wrap_pi(a: float) -> float:
    """Angle wrapped to (-pi, pi] [rad]."""
    return -((-a + math.pi) % TWO_PI - math.pi)


@dataclass(frozen=True)
class EstimatorConfig:
    gravity_mps2: float
    sun_angle_world_rad: float
    mass_a_kg: float
    mass_b_kg: float
    hinge_in_a: tuple[float, float]
    hinge_in_b: tuple[float, float]
    initial_attitude_rad: float = 0.0
    initial_attitude_std_rad: float = 0.1
    gyro_noise_std: float = 1e-4          # rad/s per sample
    gyro_bias_walk: float = 1e-6          # rad/s/sqrt(s)
    sun_noise_std: float = math.radians(0.5)
    debounce_ticks: int = 2
    still_rate_radps: float = 2e-3        # below this (gyro and hinge) the rover is still
    max_gyro_radps: float = 30.0
    max_accel_mps2: float = 50.0

    def __post_init__(self) -> None:
        for name in ('gravity_mps2', 'mass_a_kg', 'mass_b_kg', 'gyro_noise_std', 'sun_noise_std'):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f'{name} = {v!r} is outside the allowed range (0, inf)')
        if not (isinstance(self.debounce_ticks, int) and 1 <= self.debounce_ticks <= 100):
            raise ValueError(f'debounce_ticks = {self.debounce_ticks!r} is outside the allowed range [1, 100]')


@dataclass
class Estimate:
    stamp_ns: int
    attitude_rad: float
    rate_radps: float
    covariance: tuple[float, float, float, float]
    phase: int
    time_since_liftoff_s: float
    liftoff_vx_mps: float
    liftoff_vz_mps: float
    time_to_landing_s: float
    rejected_samples: int
    liftoff_event: bool = False
    touchdown_event: bool = False


def _finite(*vals: float) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals)


class AttitudeEstimatorCore:
    """step() once per control tick; sun() whenever a sun-sensor sample arrives."""

    def __init__(self, cfg: EstimatorConfig) -> None:
        self.cfg = cfg
        self.x = np.array([cfg.initial_attitude_rad, 0.0])
        self.p = np.diag([cfg.initial_attitude_std_rad ** 2, (5e-3) ** 2])
        self.last_ns: int | None = None
        self.rate = 0.0
        self.phase = ON_GROUND
        self.open_count = 0
        self.closed_count = 0
        self.rejected = 0
        self.v_b = np.zeros(2)
        self.still_s = 0.0
        self.liftoff_ns: int | None = None
        self.liftoff_v = (math.nan, math.nan)
        self._first_open_ns: int | None = None
        self._pending_sun: list[tuple[int, float]] = []

    # ------------------------------------------------------------------ inputs
    def sun(self, stamp_ns: int, angle_rad: float, visible: bool) -> bool:
        """Queue a sun sample (fused at the next tick after its stamp); False if rejected."""
        if not visible:
            return True
        if not _finite(angle_rad):
            self.rejected += 1
            return False
        self._pending_sun.append((stamp_ns, angle_rad))
        return True

    def step(self, stamp_ns: int, gyro_radps: float, accel_b: tuple[float, float], contacts: list[bool] | None,
             hinge: tuple[float, float] | None, sun: tuple[float, bool] | None = None) -> Estimate:
        """Propagate to this tick with the IMU, fuse this tick's sun sample (and any queued
        earlier ones), update the phase."""
        dt = 0.0 if self.last_ns is None else (stamp_ns - self.last_ns) * 1e-9
        self.last_ns = stamp_ns
        imu_ok = (_finite(gyro_radps, *accel_b) and abs(gyro_radps) <= self.cfg.max_gyro_radps
                  and max(abs(accel_b[0]), abs(accel_b[1])) <= self.cfg.max_accel_mps2)
        if not imu_ok:
            self.rejected += 1
        if hinge is not None and not _finite(*hinge):
            self.rejected += 1
            hinge = None
        if dt > 0:
            rate = (gyro_radps - self.x[1]) if imu_ok else self.rate
            self._predict(dt, rate)
            self.rate = rate
        if sun is not None:
            self.sun(stamp_ns - 1, *sun)
        for s_ns, angle in [s for s in self._pending_sun if s[0] < stamp_ns]:
            self._update_sun(angle)
        self._pending_sun = [s for s in self._pending_sun if s[0] >= stamp_ns]
        liftoff, touchdown = self._phase(stamp_ns, contacts)
        if imu_ok and dt > 0:
            self._integrate_velocity(dt, accel_b, gyro_radps, hinge)
        if liftoff:
            self.liftoff_v = self._com_velocity(hinge)
        return self._estimate(stamp_ns, liftoff, touchdown)

    # ------------------------------------------------------------------ filter
    def _predict(self, dt: float, rate: float) -> None:
        f = np.array([[1.0, -dt], [0.0, 1.0]])
        q = np.diag([(self.cfg.gyro_noise_std * dt) ** 2 + 1e-14, self.cfg.gyro_bias_walk ** 2 * dt])
        self.x[0] = (self.x[0] + rate * dt) % TWO_PI
        self.p = f @ self.p @ f.T + q

    def _update_sun(self, beta_rad: float) -> None:
        z = (self.cfg.sun_angle_world_rad - beta_rad) % TWO_PI
        innov = wrap_pi(z - self.x[0])
        s = self.p[0, 0] + self.cfg.sun_noise_std ** 2
        k = self.p[:, 0] / s
        self.x = self.x + k * innov
        self.x[0] %= TWO_PI
        self.p = self.p - np.outer(k, self.p[0, :])

    # ------------------------------------------------------------------ phase and velocity
    def _phase(self, stamp_ns: int, contacts: list[bool] | None) -> tuple[bool, bool]:
        if contacts is None:
            return False, False
        touching = any(contacts)
        if touching:
            self.closed_count += 1
            self.open_count = 0
            self._first_open_ns = None
        else:
            if self.open_count == 0:
                self._first_open_ns = stamp_ns
            self.open_count += 1
            self.closed_count = 0
        if self.phase == ON_GROUND and self.open_count >= self.cfg.debounce_ticks:
            self.phase = IN_FLIGHT
            self.liftoff_ns = self._first_open_ns
            return True, False
        if self.phase == IN_FLIGHT and self.closed_count >= 1:
            # the switches latch any contact within the tick: one closed tick is a touchdown
            self.phase = ON_GROUND
            if self.liftoff_ns is not None and all(map(math.isfinite, self.liftoff_v)):
                t_f = (stamp_ns - self.liftoff_ns) * 1e-9
                self.v_b = np.array([self.liftoff_v[0], self.liftoff_v[1] - self.cfg.gravity_mps2 * t_f])
            return False, True
        return False, False

    def _integrate_velocity(self, dt: float, accel_b: tuple[float, float], gyro: float,
                            hinge: tuple[float, float] | None) -> None:
        if self.phase != ON_GROUND:
            return
        th = self.x[0]
        c, s = math.cos(th), math.sin(th)
        fx = c * accel_b[0] - s * accel_b[1]
        fz = s * accel_b[0] + c * accel_b[1]
        self.v_b += np.array([fx, fz - self.cfg.gravity_mps2]) * dt
        hinge_rate = abs(hinge[1]) if hinge is not None else 0.0
        if abs(gyro - self.x[1]) < self.cfg.still_rate_radps and hinge_rate < self.cfg.still_rate_radps:
            self.still_s += dt
            if self.still_s > 0.5:
                self.v_b[:] = 0.0
        else:
            self.still_s = 0.0

    def _com_velocity(self, hinge: tuple[float, float] | None) -> tuple[float, float]:
        """System centre-of-mass velocity from B's velocity and the hinge kinematics [m/s]."""
        cfg = self.cfg
        if hinge is None:
            return float(self.v_b[0]), float(self.v_b[1])
        phi_b, w_b = self.x[0], self.rate
        theta, thd = hinge
        phi_a, w_a = phi_b - theta, w_b - thd
        ub = (math.cos(phi_b) * cfg.hinge_in_b[0] - math.sin(phi_b) * cfg.hinge_in_b[1],
              math.sin(phi_b) * cfg.hinge_in_b[0] + math.cos(phi_b) * cfg.hinge_in_b[1])
        ua = (math.cos(phi_a) * cfg.hinge_in_a[0] - math.sin(phi_a) * cfg.hinge_in_a[1],
              math.sin(phi_a) * cfg.hinge_in_a[0] + math.cos(phi_a) * cfg.hinge_in_a[1])
        dvx = -w_b * ub[1] + w_a * ua[1]
        dvz = w_b * ub[0] - w_a * ua[0]
        frac = cfg.mass_a_kg / (cfg.mass_a_kg + cfg.mass_b_kg)
        return float(self.v_b[0] + frac * dvx), float(self.v_b[1] + frac * dvz)

    def _estimate(self, stamp_ns: int, liftoff: bool, touchdown: bool) -> Estimate:
        p = self.p
        cov = (float(p[0, 0]), float(-p[0, 1]), float(-p[0, 1]), float(p[1, 1] + self.cfg.gyro_noise_std ** 2))
        if self.phase == IN_FLIGHT and self.liftoff_ns is not None:
            since = (stamp_ns - self.liftoff_ns) * 1e-9
            vz = self.liftoff_v[1]
            ttl = max(0.0, 2.0 * vz / self.cfg.gravity_mps2 - since) if math.isfinite(vz) and vz > 0 else math.nan
        else:
            since, ttl = math.nan, math.nan
        return Estimate(stamp_ns=stamp_ns, attitude_rad=float(self.x[0] % TWO_PI), rate_radps=float(self.rate),
                        covariance=cov, phase=self.phase, time_since_liftoff_s=since,
                        liftoff_vx_mps=self.liftoff_v[0], liftoff_vz_mps=self.liftoff_v[1], time_to_landing_s=ttl,
                        rejected_samples=self.rejected, liftoff_event=liftoff, touchdown_event=touchdown)

"""Attitude and flight-phase estimator (pure core of the attitude_estimator node).

Filter: a two-state Kalman filter on x = [theta_R, b_g] (attitude of Body B in the X-Z plane and
the gyro bias). Prediction with the gyro: theta += (omega_meas - b_g) dt, process noise from the
gyro's white noise and a bias random walk; update with the sun sensor, which measures the sun's
direction in B's frame: theta_R = alpha_sun - beta_meas (alpha_sun, the sun's direction
projected on the X-Z plane, is known from the ephemeris / configuration). Innovations are
wrapped to (-pi, pi]. A first sun sample beyond 3 sigma of the prior replaces the prior
attitude (initial alignment).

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
The IMU is a strapdown one (docs/ICD.md): the gyro gives its rate at the sample and its
integrated angle (the attitude propagates with the change of that angle, the mean rate over the
sample), the accelerometer the mean specific force over the interval, given in B's frame at the
sample's stamp; so the velocity change across an impact anywhere inside a tick is exact, rotated
with the attitude at the stamp (the position through that tick is still a trapezoid). The hinge
kinematics use the rate at the sample, as the encoder's rate is.

Position (`position_x_m`, the system centre of mass's x from the start point): dead reckoning
through everything -- in flight the ballistic x = x_liftoff + v_x t; on the ground (bounces,
rolling, sliding) the centre-of-mass velocity above, integrated (trapezoid); nothing while still.
At touchdown B's velocity restarts from the ballistic centre-of-mass velocity at the start of the
touchdown sample less the spin's share (the inverse of the hinge kinematics).
Time to landing (`landing.predict_touchdown_s`): from the lift-off velocity, the centre of mass's
height above the lowest corner at lift-off and the geometry of the closed rover: with the lid
closed (|theta| < CLOSED_HINGE_RAD), when its lowest corner, spinning at the estimated rate, meets
the ground; with the lid open, the earliest touchdown any attitude allows.

Resting attitude (`resting.classify`): once still on the ground for STILL_RESET_S, the face it
lies on, from the mean specific force of the still samples and the contact switches.

Samples with NaN or outside the sensors' ranges are rejected and counted, never fused.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from deprover_control.enums import EventCode, Phase, Severity
from deprover_control.events import CoreEvent
from deprover_control.landing import predict_touchdown_s, reach_m
from deprover_control.params import DEG, check_fields, spec
from deprover_control.resting import UNKNOWN_REST, RestingEstimate, classify, face_corners
from deprover_control.rover import RoverDescription, rotate, wrap_pi
from deprover_control.units import NS_PER_S

TWO_PI = 2.0 * math.pi
INITIAL_BIAS_STD_RADPS = 5e-3      # prior std of the gyro bias
STILL_RESET_S = 0.5                # still this long: the velocity integrator is reset to zero
CLOSED_HINGE_RAD = math.radians(3.0)   # the lid this near its stop: the rover spins as one body


@dataclass(frozen=True)
class EstimatorConfig:
    """Filter and phase-detector parameters; the rover itself comes from `rover`."""

    initial_attitude_std_rad: float = spec(0.1, 'prior std of the attitude', 'rad', lo=0.0, lo_open=True)
    gyro_noise_std: float = spec(1e-4, 'gyro white noise per sample (filter model)', 'rad/s', lo=0.0, lo_open=True)
    gyro_bias_walk: float = spec(1e-6, 'gyro bias random walk (filter model)', 'rad/s/sqrt(s)', lo=0.0)
    sun_noise_std_rad: float = spec(0.5, 'sun-sensor noise (filter model)', edge=DEG, lo=0.0, lo_open=True)
    debounce_ticks: int = spec(2, 'ticks with every contact switch open before IN_FLIGHT', lo=1, hi=100)
    still_rate_radps: float = spec(2e-3, 'below this (gyro and hinge) the rover is still', 'rad/s',
                                   lo=0.0, lo_open=True)
    still_accel_fraction: float = spec(0.1, 'and the specific force within this fraction of g of the ground\'s '
                                       'reaction (a sliding rover decelerates at mu\' g)', lo=0.0, hi=1.0, lo_open=True)
    accel_noise_std: float = spec(2e-5, 'accelerometer white noise (filter model)', 'm/s^2', lo=0.0)
    rest_tilt_std_rad: float = spec(5.0, 'allowance for the ground tilting a resting face', edge=DEG,
                                    lo=0.0, hi=45.0, lo_open=True)
    max_gyro_radps: float = spec(30.0, 'gyro samples beyond this are rejected', 'rad/s', lo=0.0, lo_open=True)
    max_accel_mps2: float = spec(50.0, 'accelerometer samples beyond this are rejected', 'm/s^2',
                                 lo=0.0, lo_open=True)
    rover: RoverDescription = field(default_factory=RoverDescription)

    def __post_init__(self) -> None:
        check_fields(self)

    @property
    def gravity_mps2(self) -> float:
        return self.rover.gravity_mps2

    @property
    def sun_angle_world_rad(self) -> float:
        return self.rover.sun_angle_world_rad

    @property
    def mass_fraction_a(self) -> float:
        """m_A / M."""
        return self.rover.mass_a_kg / self.rover.mass_kg


@dataclass
class Estimate:
    stamp_ns: int
    attitude_rad: float
    rate_radps: float
    covariance: tuple[float, float, float, float]
    phase: Phase
    time_since_liftoff_s: float
    liftoff_vx_mps: float
    liftoff_vz_mps: float
    time_to_landing_s: float
    rejected_samples: int
    resting: RestingEstimate = UNKNOWN_REST
    liftoff_event: bool = False
    touchdown_event: bool = False
    position_x_m: float = 0.0        # dead-reckoned centre-of-mass x from the start [m]
    events: list[CoreEvent] = field(default_factory=list)


def _finite(*vals: float) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in vals)


class AttitudeEstimatorCore:
    """step() once per control tick, with that tick's samples."""

    def __init__(self, cfg: EstimatorConfig) -> None:
        self.cfg = cfg
        # the filter in floats (two states: numpy's per-call cost would be most of a tick)
        self.x = [float(cfg.rover.initial_attitude_rad), 0.0]            # [theta_R rad, b_g rad/s]
        self.p = [cfg.initial_attitude_std_rad ** 2, 0.0, 0.0, INITIAL_BIAS_STD_RADPS ** 2]   # P00, P01, P10, P11
        self.last_ns: int | None = None
        self.rate = 0.0
        self.phase = Phase.ON_GROUND
        self.open_count = 0
        self.closed_count = 0
        self.rejected = 0
        self.v_b = [0.0, 0.0]                  # B's velocity integrated on the ground [m/s]
        self.still_s = 0.0
        self.liftoff_ns: int | None = None
        self.liftoff_v = (math.nan, math.nan)
        self._first_open_ns: int | None = None
        self.faces = face_corners(cfg.rover)
        self.still_accel = [0.0, 0.0, 0]          # sum of f_x, f_z and the count while still
        self.contacts: list[bool] = []
        self.hinge: tuple[float, float] | None = None
        self.liftoff_height_m = math.nan       # centre of mass above the lowest corner at lift-off
        self.aligned = False                   # a sun sample has been fused
        self.x_com = 0.0                       # dead-reckoned centre-of-mass x from the start [m]
        self.vx_com = 0.0                      # its velocity at the last sample [m/s]
        self._open_v = (math.nan, math.nan)    # centre-of-mass velocity at the first open sample [m/s]
        self._share = (0.0, 0.0)               # v_com - v_B at the last sample [m/s]
        self._last_gyro_angle: float | None = None   # the gyro's integrated angle at the last sample [rad]

    def step(self, stamp_ns: int, gyro_radps: float, accel_b: tuple[float, float], contacts: list[bool] | None,
             hinge: tuple[float, float] | None, sun: tuple[float, bool] | None = None,
             gyro_angle_rad: float | None = None) -> Estimate:
        """Propagate to this tick with the IMU, fuse this tick's sun sample (angle in B's frame
        [rad], visible), update the phase. gyro_angle_rad: the gyro's integrated angle (None:
        propagate with the rate at the sample). NaN or out-of-range samples are rejected and counted."""
        rejected_before = self.rejected
        dt = 0.0 if self.last_ns is None else (stamp_ns - self.last_ns) / NS_PER_S
        self.last_ns = stamp_ns
        imu_ok = (_finite(gyro_radps, *accel_b) and abs(gyro_radps) <= self.cfg.max_gyro_radps
                  and max(abs(accel_b[0]), abs(accel_b[1])) <= self.cfg.max_accel_mps2)
        if not imu_ok:
            self.rejected += 1
        if hinge is not None and not _finite(*hinge):
            self.rejected += 1
            hinge = None
        turned = self._turned(gyro_angle_rad, gyro_radps, dt)
        if dt > 0:
            rate = (gyro_radps - self.x[1]) if imu_ok else self.rate
            # the mean rate over the sample from the gyro's delta-angle (exact across an impact
            # inside it); the rate at the sample for the kinematics below
            self._predict(dt, rate if turned is None or not imu_ok else turned / dt - self.x[1])
            self.rate = rate
        if sun is not None and sun[1]:
            if _finite(sun[0]):
                self._update_sun(sun[0], stamp_ns / NS_PER_S)
            else:
                self.rejected += 1
        if hinge is not None:
            self.hinge = hinge
        liftoff, touchdown = self._phase(stamp_ns, contacts, dt)
        if imu_ok and dt > 0:
            self._integrate_velocity(dt, accel_b, gyro_radps, hinge)
        if self.open_count == 1:
            self._open_v = self._com_velocity(self.hinge)   # at the first open sample: the lift-off velocity
        if liftoff:
            self.liftoff_v = self._open_v
            theta = self.hinge[0] if self.hinge is not None else 0.0
            self.liftoff_height_m = reach_m(self.cfg.rover, float(self.x[0]), theta)
        self._dead_reckon(dt, self.hinge)
        self._share = self._spin_share(self.hinge)
        est = self._estimate(stamp_ns, liftoff, touchdown)
        if self.rejected > rejected_before:
            est.events.append(CoreEvent.of(
                Severity.WARNING_LO, EventCode.SAMPLE_REJECTED,
                f'sensor sample rejected at t = {stamp_ns / NS_PER_S:.3f} s (NaN or out of range); '
                f'{self.rejected} rejected so far', rejected_samples=self.rejected))
        if liftoff:
            est.events.append(CoreEvent.of(
                Severity.ACTIVITY_HI, EventCode.LIFTOFF,
                f'lift-off detected: v = ({est.liftoff_vx_mps * 1e3:.2f}, {est.liftoff_vz_mps * 1e3:.2f}) mm/s, '
                f'landing predicted in {est.time_to_landing_s:.1f} s', vx_mps=est.liftoff_vx_mps,
                vz_mps=est.liftoff_vz_mps, time_to_landing_s=est.time_to_landing_s))
        if touchdown:
            est.events.append(CoreEvent.of(Severity.ACTIVITY_HI, EventCode.TOUCHDOWN, 'touchdown detected'))
        return est

    def _turned(self, angle_rad: float | None, gyro_radps: float, dt: float) -> float | None:
        """The gyro's delta-angle since the last sample (its integrated angle's change, taken
        within pi of the rate times dt), or None without two angles [rad]."""
        last = self._last_gyro_angle
        self._last_gyro_angle = angle_rad if angle_rad is not None and _finite(angle_rad) else None
        if self._last_gyro_angle is None or last is None or dt <= 0.0:
            return None
        guess = gyro_radps * dt if _finite(gyro_radps) else 0.0
        return guess + wrap_pi(self._last_gyro_angle - last - guess)

    # ------------------------------------------------------------------ filter
    def _predict(self, dt: float, rate: float) -> None:
        # P = F P F^T + Q with F = [[1, -dt], [0, 1]], Q = diag(q0, q1)
        q0 = (self.cfg.gyro_noise_std * dt) ** 2 + 1e-14
        q1 = self.cfg.gyro_bias_walk ** 2 * dt
        p00, p01, p10, p11 = self.p
        a01 = p01 - dt * p11
        self.x[0] = (self.x[0] + rate * dt) % TWO_PI
        self.p = [(p00 - dt * p10) - dt * a01 + q0, a01, p10 - dt * p11, p11 + q1]

    def _update_sun(self, beta_rad: float, t_s: float) -> None:
        z = (self.cfg.rover.sun_angle_world_at(t_s) - beta_rad) % TWO_PI
        innov = wrap_pi(z - self.x[0])
        p00, p01, p10, p11 = self.p
        s = p00 + self.cfg.sun_noise_std_rad ** 2
        if not self.aligned and innov * innov > 9.0 * s:
            # the first sun sample contradicts the prior: take the attitude from it (initial
            # alignment) rather than let one huge innovation pull the gyro bias
            self.x[0] = z
            self.p = [self.cfg.sun_noise_std_rad ** 2, 0.0, 0.0, p11]
            self.aligned = True
            return
        self.aligned = True
        # K = P[:, 0] / s; x += K innov; P -= K P[0, :]
        k0, k1 = p00 / s, p10 / s
        self.x = [(self.x[0] + k0 * innov) % TWO_PI, self.x[1] + k1 * innov]
        self.p = [p00 - k0 * p00, p01 - k0 * p01, p10 - k1 * p00, p11 - k1 * p01]

    # ------------------------------------------------------------------ phase and velocity
    def _phase(self, stamp_ns: int, contacts: list[bool] | None, dt: float) -> tuple[bool, bool]:
        if contacts is None:
            return False, False
        self.contacts = list(contacts)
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
        if self.phase == Phase.ON_GROUND and self.open_count >= self.cfg.debounce_ticks:
            self.phase = Phase.IN_FLIGHT
            self.liftoff_ns = self._first_open_ns
            self.still_s, self.still_accel = 0.0, [0.0, 0.0, 0]
            return True, False
        if self.phase == Phase.IN_FLIGHT and self.closed_count >= 1:
            # the switches latch any contact within the tick: one closed tick is a touchdown
            self.phase = Phase.ON_GROUND
            if self.liftoff_ns is not None and all(map(math.isfinite, self.liftoff_v)):
                # ballistic up to the start of this sample, which holds the impact
                t_f = max(0.0, (stamp_ns - self.liftoff_ns) / NS_PER_S - dt)
                dvx, dvz = self._share          # the spin's share before the impact (last sample)
                self.v_b = [self.liftoff_v[0] - dvx, self.liftoff_v[1] - self.cfg.gravity_mps2 * t_f - dvz]
                self.vx_com = self.liftoff_v[0]
            return False, True
        return False, False

    def _integrate_velocity(self, dt: float, accel_b: tuple[float, float], gyro: float,
                            hinge: tuple[float, float] | None) -> None:
        if self.phase != Phase.ON_GROUND and self.open_count != 1:
            return          # in flight, but the first open sample (it holds the lift-off) is integrated
        # a delta-velocity IMU: the sample's specific force is given in B's frame at its stamp
        # (the attitude just propagated with the sample's delta-angle)
        fx, fz = rotate(self.x[0], accel_b)
        self.v_b = [self.v_b[0] + fx * dt, self.v_b[1] + (fz - self.cfg.gravity_mps2) * dt]
        hinge_rate = abs(hinge[1]) if hinge is not None else 0.0
        # the specific force is the ground's reaction alone: its size g (needs no attitude) and,
        # once the sun has aligned the attitude, its direction up (a sliding rover's friction
        # tilts it by atan(mu') but changes its size by only 8 %); the direction test allows
        # for the attitude's uncertainty (3 sigma)
        g = self.cfg.gravity_mps2
        frac = self.cfg.still_accel_fraction
        unloaded = abs(math.hypot(*accel_b) - g) < frac * g and (
            not self.aligned or math.hypot(fx, fz - g) < g * (frac + 3.0 * math.sqrt(self.p[0])))
        if (abs(gyro - self.x[1]) < self.cfg.still_rate_radps and hinge_rate < self.cfg.still_rate_radps
                and unloaded):
            self.still_s += dt
            if self.still_s > STILL_RESET_S:
                self.v_b = [0.0, 0.0]
                self.still_accel[0] += accel_b[0]
                self.still_accel[1] += accel_b[1]
                self.still_accel[2] += 1
        else:
            self.still_s = 0.0
            self.still_accel = [0.0, 0.0, 0]

    def _resting(self) -> RestingEstimate:
        """The resting class once still on the ground (UNKNOWN otherwise)."""
        sx, sz, n = self.still_accel
        if self.phase != Phase.ON_GROUND or n == 0:
            return UNKNOWN_REST
        return classify((sx / n, sz / n), n, self.cfg.accel_noise_std, self.cfg.rest_tilt_std_rad,
                        self.cfg.gravity_mps2, self.contacts, self.faces)

    def _spin_share(self, hinge: tuple[float, float] | None) -> tuple[float, float]:
        """v_com - v_B from the hinge kinematics: m_A / M (v_A - v_B) [m/s] (0 without an encoder sample)."""
        if hinge is None:
            return 0.0, 0.0
        rover = self.cfg.rover
        phi_b, w_b = self.x[0], self.rate
        theta, thd = hinge
        phi_a, w_a = phi_b - theta, w_b - thd
        ub = rotate(phi_b, rover.hinge_in_b)
        ua = rotate(phi_a, rover.hinge_in_a)
        frac = self.cfg.mass_fraction_a
        return frac * (-w_b * ub[1] + w_a * ua[1]), frac * (w_b * ub[0] - w_a * ua[0])

    def _com_velocity(self, hinge: tuple[float, float] | None) -> tuple[float, float]:
        """System centre-of-mass velocity from B's velocity and the hinge kinematics [m/s]."""
        dvx, dvz = self._spin_share(hinge)
        return self.v_b[0] + dvx, self.v_b[1] + dvz

    def _dead_reckon(self, dt: float, hinge: tuple[float, float] | None) -> None:
        """Advance the centre of mass's x over this sample (ballistic in flight, integrated on the ground)."""
        if dt <= 0.0:
            return
        if self.phase == Phase.IN_FLIGHT:
            vx = self.liftoff_v[0] if math.isfinite(self.liftoff_v[0]) else self.vx_com
        elif self.still_s > STILL_RESET_S:
            vx = 0.0
        else:
            vx = self._com_velocity(hinge)[0]
        self.x_com += 0.5 * (self.vx_com + vx) * dt
        self.vx_com = vx

    def _estimate(self, stamp_ns: int, liftoff: bool, touchdown: bool) -> Estimate:
        p00, p01, _, p11 = self.p
        cov = (p00, -p01, -p01, p11 + self.cfg.gyro_noise_std ** 2)
        if self.phase == Phase.IN_FLIGHT and self.liftoff_ns is not None:
            since = (stamp_ns - self.liftoff_ns) / NS_PER_S
            closed = self.hinge is not None and abs(self.hinge[0]) < CLOSED_HINGE_RAD
            theta = self.hinge[0] if self.hinge is not None else 0.0
            t_td = predict_touchdown_s(self.cfg.rover, self.liftoff_height_m, self.liftoff_v[1], since,
                                       float(self.x[0]), float(self.rate), closed, theta)
            ttl = max(0.0, t_td - since) if math.isfinite(t_td) else math.nan
        else:
            since, ttl = math.nan, math.nan
        return Estimate(stamp_ns=stamp_ns, attitude_rad=float(self.x[0] % TWO_PI), rate_radps=float(self.rate),
                        covariance=cov, phase=self.phase, time_since_liftoff_s=since,
                        liftoff_vx_mps=self.liftoff_v[0], liftoff_vz_mps=self.liftoff_v[1], time_to_landing_s=ttl,
                        rejected_samples=self.rejected, resting=self._resting(), liftoff_event=liftoff,
                        touchdown_event=touchdown, position_x_m=float(self.x_com))

"""The world of the node system, without ROS: hop dynamics + DC motor + thermal model + sensors.

`PlantCore.step(duty, enable, dt)` advances the two-body rover on the ground (the same DAE
model, contact and integrator as `scripts/deprover hop`) with the hinge torque of the DC motor
driven by the held PWM duty, and the lumped thermal model with the attitude and exposure of the
simulated bodies (theta_R = angle of Body B; exposure from the real hinge angle, or always 1
for the passive rover). `imu()`, `sun_sensor()`, `encoder()`, `thermometer()` and
`contact_switches()` sample the onboard sensors with their noise and bias.

The IMU is a strapdown one (its own high-rate integration, as flight IMUs do): the gyro reports
B's rate at the sample and its integrated angle (`imu_angle_rad`: the delta-angles summed), the
accelerometer the mean specific force over the interval since its previous sample, integrated
in an inertial frame and given in B's frame at the sample (the exact delta-velocity, expressed
at its end): f = R(phi_B(t1))^T (1/dt) integral of (a_B - g) dt, summed over the integrator's
steps from each step's world-frame velocity change. A 30 ms corner impact between two 20 ms samples is thus measured in full (an
instantaneous sample would alias it away), and an impact inside a 0.5 s sample needs no
attitude from within it.

Motor drive (`drive`): 'current' -- the H-bridge regulates current, so the duty is a fraction
of the stall current and the torque follows it (a torque source; the default for the Table 2
rover, as in section 4.2); 'voltage' -- the duty sets the armature voltage and back-EMF acts
(the prototype's drive, section 5).

Time is integer nanoseconds at the interface; seconds inside.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from deprover_control.motor_control import MotorModel
from deprover_control.params import DEG, DEGC, check_fields, spec
from deprover_control.rover import RoverDescription
from deprover_control.units import NS_PER_S, celsius
from deprover_sim.errors import ParameterError
from deprover_sim.hop.contact import ContactMode, GroundContact
from deprover_sim.hop.geometry import RoverGeometry, uniform_rover
from deprover_sim.hop.motor import LAW_CONST, LAW_DC_DUTY, LAW_JAM, DCMotor, LawSpec
from deprover_sim.hop.dynamics import ContactDynamics
from deprover_sim.hop.multibody import N_CORNERS, TwoBodyModel
from deprover_sim.hop.simulation import (REST_SPEED_MPS, REST_SPIN_RADPS, SETTLED_RADPS, initial_state, rigid_touchdown_dt,
                                         rigid_state)
from deprover_sim.thermal.day import SurfaceDay
from deprover_sim.thermal.model import (ThermalParams, absorbed_heat_scalar, exposure_scalar,
                                      step_temperature)

CONTACT_SWITCH_M = 1e-6   # a corner closes its switch within 1 um of the ground
MIN_STEP_S, MAX_FIRST_STEP_S = 1e-6, 1e-3   # first trial step of each tick (the integrator adapts)
THERMAL_SUBSTEP_S = 1.0            # RK4 sub-step of the thermal model at a fixed attitude (error < 1e-9 K)
THERMAL_SAMPLE_S = 0.02            # the thermal model samples attitude and exposure about this far apart (as a 50 Hz tick)
SETTLED_HORIZON_S = 1.0            # rigid flight: the hinge's acceleration would not reach SETTLED_RADPS within this
REST_HORIZON_S = 1.0               # at rest: the accelerations would not reach the rest limits within this


@dataclass(frozen=True)
class SensorNoise:
    """White noise (std) and constant bias of one sensor channel [channel units]."""

    std: float = 0.0
    bias: float = 0.0


@dataclass(frozen=True)
class PlantConfig:
    """Everything the world needs (SI); `PlantParams.plant_config` builds it from parameters."""

    geometry: RoverGeometry
    gravity_mps2: float
    deploy: str
    motor: DCMotor
    drive: str
    thermal: ThermalParams
    passive: bool
    seed: int
    gyro: SensorNoise           # rad/s
    accel: SensorNoise          # m/s^2
    sun: SensorNoise            # rad
    encoder: SensorNoise        # rad; rate noise std 0.1 std / dt [rad/s]
    thermometer: SensorNoise    # K
    rtol: float = 1e-6
    day: 'SurfaceDay | None' = None     # a rotating body: the sun and the surface follow local time

    def __post_init__(self) -> None:
        if self.drive not in ('current', 'voltage'):
            raise ParameterError(f"drive = {self.drive!r} is not one of 'current', 'voltage'")
        if not (math.isfinite(self.gravity_mps2) and self.gravity_mps2 > 0):
            raise ParameterError(f'gravity = {self.gravity_mps2!r} m/s^2 is outside the allowed range (0, inf)')


_TABLE1 = ThermalParams()


@dataclass(frozen=True)
class PlantParams:
    """The world's own parameters (the rover and motor come from RoverDescription and MotorModel):
    the thermal design and environment (Table 1 defaults from `ThermalParams`), the sensors'
    noise, the seed."""

    radiator_side_m: float = spec(_TABLE1.radiator_side_m, 'side L_E of the radiator face B1', 'm',
                                  lo=0.0, lo_open=True, name='le_m')
    internal_heat_w: float = spec(_TABLE1.internal_heat_w, 'internal heat Q_R', 'W', lo=0.0, name='qr_w')
    heat_capacity_j_per_k: float = spec(_TABLE1.heat_capacity_j_per_k, 'heat capacity C of the rover', 'J/K',
                                        lo=0.0, lo_open=True)
    ground_temp_k: float = spec(celsius(_TABLE1.ground_temp_k), 'temperature of the asteroid surface (asteroid day: under the overhead sun)', edge=DEGC,
                                lo=-273.15, lo_open=True, name='surface_temp_c')
    initial_temp_k: float = spec(celsius(_TABLE1.initial_temp_k), 'initial temperature of the rover', edge=DEGC,
                                 lo=-273.15, lo_open=True, name='initial_temp_c')
    passive: bool = spec(False, 'the passive rover: radiator always exposed (no lid)')
    surface_night_k: float = spec(-70.0, 'asteroid day: surface temperature at night (the day curve\'s floor; its '
                                         'peak under the overhead sun is ground_temp)', edge=DEGC, lo=-273.15,
                                  lo_open=True)
    seed: int = spec(1, 'seed of the sensor noise', lo=0)
    gyro_noise_std: float = spec(1e-4, 'gyro white noise', 'rad/s', lo=0.0)
    gyro_bias: float = spec(2e-4, 'gyro constant bias', 'rad/s')
    accel_noise_std: float = spec(2e-5, 'accelerometer white noise', 'm/s^2', lo=0.0)
    accel_bias: float = spec(0.0, 'accelerometer constant bias', 'm/s^2')
    sun_noise_std_rad: float = spec(0.5, 'sun-sensor white noise', edge=DEG, lo=0.0)
    encoder_noise_std: float = spec(1e-4, 'hinge encoder white noise (rate: 0.1 std / dt)', 'rad', lo=0.0)
    temperature_noise_std: float = spec(0.05, 'thermometer white noise', 'K', lo=0.0)

    def __post_init__(self) -> None:
        check_fields(self)

    def plant_config(self, rover: RoverDescription, motor: MotorModel) -> PlantConfig:
        """The world of this rover, motor and environment."""
        thermal = _TABLE1.with_(radiator_side_m=self.radiator_side_m, internal_heat_w=self.internal_heat_w,
                                heat_capacity_j_per_k=self.heat_capacity_j_per_k, ground_temp_k=self.ground_temp_k,
                                initial_temp_k=self.initial_temp_k, sun_elevation_rad=rover.sun_elevation_rad,
                                sun_azimuth_rad=rover.sun_azimuth_rad)
        return PlantConfig(
            geometry=uniform_rover(rover.mass_kg, rover.width_m, rover.height_m, rover.ratio_h),
            gravity_mps2=rover.gravity_mps2, deploy=rover.deploy, motor=dc_motor(motor), drive=motor.drive,
            thermal=thermal, passive=self.passive, seed=self.seed,
            gyro=SensorNoise(self.gyro_noise_std, self.gyro_bias),
            accel=SensorNoise(self.accel_noise_std, self.accel_bias), sun=SensorNoise(self.sun_noise_std_rad),
            encoder=SensorNoise(self.encoder_noise_std), thermometer=SensorNoise(self.temperature_noise_std),
            day=SurfaceDay(rover, self.ground_temp_k, self.surface_night_k) if rover.rotating else None)


def dc_motor(m: MotorModel) -> DCMotor:
    """The simulated DC motor of the data sheet the driver knows."""
    return DCMotor(stall_torque_nm=m.stall_torque_nm, no_load_speed_rpm=m.no_load_speed_rpm,
                   torque_constant_nm_per_a=m.torque_constant_nm_per_a, gear_ratio=m.gear_ratio,
                   supply_voltage_v=m.supply_voltage_v, gear_efficiency=m.gear_efficiency)


@dataclass
class Truth:
    """The true state after a step (SI, world X-Z)."""

    t_ns: int
    body_a: tuple[float, float, float, float, float, float]
    body_b: tuple[float, float, float, float, float, float]
    hinge_rad: float
    hinge_rate_radps: float
    torque_nm: float
    com: tuple[float, float, float, float]
    contact_fx_n: list[float]
    contact_fz_n: list[float]
    in_contact: bool
    attitude_rad: float
    exposure: float
    temperature_k: float
    hops_completed: int
    accel_b_world: tuple[float, float]


class PlantCore:
    """The simulated rover and its sensors."""

    def __init__(self, cfg: PlantConfig) -> None:
        self.cfg = cfg
        self.duty = 0.0
        self.enable = False
        self.model = TwoBodyModel(cfg.geometry, GroundContact(), cfg.gravity_mps2,
                                  cfg.motor.reflected_inertia_kgm2 if cfg.drive == 'voltage' else 0.0)
        self.dyn = ContactDynamics(self.model, self._torque, 'dae', cfg.rtol)
        self.y = initial_state(self.model, cfg.deploy)
        self.dyn.set_modes_from_heights(self.y)
        self.t_s = 0.0
        self.t_ns = 0
        self.temp_k = float(cfg.thermal.initial_temp_k)
        self.rng = np.random.default_rng(cfg.seed)
        self.hops_completed = 0
        self.jam_rad: float | None = None    # a jammed hinge's angle (fault injection), None: free [rad]
        self._flew = False
        self.touched = [bool(z < CONTACT_SWITCH_M) for z in self.model.corner_heights(self.y)]
        self._h = 1e-4
        self._tick_s = 0.0
        self.path_counts = {'rest': 0, 'ballistic': 0, 'dae': 0}   # steps taken by each path
        # the paper's fixed environment and its absorbed heat of the attitude (None: an asteroid day)
        self._heat = None if cfg.day is not None else (cfg.thermal, absorbed_heat_scalar(cfg.thermal))
        self._thermal_mark(0.0, self.y)
        self._dv_w = [0.0, 0.0]           # integral of B's specific force in the world frame since the last IMU sample [m/s]
        self._dv_t = 0.0                  # the time it covers [s]
        self._gyro_phi = float(self.y[5])   # B's attitude at the last IMU sample [rad]
        self.imu_angle_rad = 0.0            # the gyro's integrated angle (its delta-angles, with their errors) [rad]
        self._imu_mark(0.0, self.y)
        sx, _, sz = cfg.thermal.sun_vector
        self.sun_angle_world = math.atan2(sz, sx)         # sun direction projected on X-Z
        self.sun_irradiance = cfg.thermal.solar_flux_w_m2 * math.hypot(sx, sz)
        self.truth = self._truth(self._exposure(self.y))

    def warm_up(self) -> None:
        """Load (or compile, on a cold cache: seconds) the compiled core by integrating a
        throwaway copy of the state for 0.1 ms: done before the first tick, so no tick (and no
        heartbeat) waits for the compiler. The plant's own state is untouched."""
        scratch = ContactDynamics(self.model, self._law(), 'dae', self.cfg.rtol)
        scratch.set_modes_from_heights(self.y)
        scratch.integrate(0.0, np.array(self.y, dtype=float), 1e-4, h0=1e-5)

    # ---------------------------------------------------------------- motor
    def jam_hinge(self) -> None:
        """From now the hinge is jammed at its present angle (a seized gear train): it holds
        like the closed stop, with the same penalty material on both sides, and no motor torque
        reaches it."""
        self.jam_rad = float(self.y[5] - self.y[2])

    def _law(self):
        """The hinge torque for this tick (duty, enable and jam held) with its spec, so the
        compiled core evaluates it too (`hop.compiled.law_torque`: the same numbers)."""
        def law(t: float, theta: float, theta_dot: float) -> float:
            return self._torque(t, theta, theta_dot)
        m = self.cfg.motor
        if self.jam_rad is not None:
            law.spec = LawSpec(LAW_JAM, (self.model.k_stop, self.model.c_stop, self.jam_rad))
        elif not self.enable:
            law.spec = LawSpec(LAW_CONST, (0.0,))
        elif self.cfg.drive == 'current':
            law.spec = LawSpec(LAW_CONST, (max(-1.0, min(1.0, self.duty)) * m.output_stall_torque_nm,))
        else:
            law.spec = LawSpec(LAW_DC_DUTY, (self.duty,) + m.dc_params())
        return law

    def _torque(self, t: float, theta: float, theta_dot: float) -> float:
        if self.jam_rad is not None:
            return -self.model.k_stop * (theta - self.jam_rad) - self.model.c_stop * theta_dot
        if not self.enable:
            return 0.0
        m = self.cfg.motor
        if self.cfg.drive == 'current':
            return max(-1.0, min(1.0, self.duty)) * m.output_stall_torque_nm
        return m.hinge_torque(self.duty, theta_dot)

    # ---------------------------------------------------------------- stepping
    def step(self, duty: float, enable: bool, dt_ns: int) -> Truth:
        """Advance by dt_ns with the PWM held; NaN duty is treated as 0 (and not applied).

        Three paths, each exact for what it covers: at rest on the ground with no hinge torque
        (or the hinge jammed)
        the mechanical state is an equilibrium and only the thermal model advances; in free
        flight with the hinge still and held (no torque, or the lid pressed onto its stop:
        `_rigid_in_flight`) the rover is one rigid body (closed-form ballistic motion up to a
        touchdown inside the step); otherwise the contact DAE is integrated. The thermal model
        follows the integrator's steps (midpoint attitude and exposure, at the first step at
        least THERMAL_SAMPLE_S after the last sample, and at the tick's end), so a long tick and
        many short ones agree."""
        self.duty = duty if math.isfinite(duty) else 0.0
        self.enable = bool(enable) and math.isfinite(duty)
        t0, t1 = self.t_s, (self.t_ns + dt_ns) / NS_PER_S
        self._tick_s = t1 - t0
        # (a jammed hinge is rigid: the rest and ballistic paths hold whatever the duty)
        no_torque = not self.enable or self.duty == 0.0 or self.jam_rad is not None
        self.dyn.use_law(self._law())
        touched = [z < CONTACT_SWITCH_M for z in self.model.corner_heights(self.y)]
        self._thermal_mark(t0, self.y)
        self._imu_mark(t0, self.y)
        if self._dv_t == 0.0:
            self._gyro_phi = float(self.y[5])      # (the state may have been set since the last sample)
        if no_torque and self._at_rest():
            self.path_counts['rest'] += 1
            self._thermal_to(t1, self.y)
            self._imu_to(t1, self.y)
        else:
            y, t = self.y, t0
            if self._rigid_in_flight():
                self.path_counts['ballistic'] += 1
                dt_td = rigid_touchdown_dt(self.model, y, horizon_s=t1 - t0)
                t_td = t0 + dt_td
                if t_td >= t1:
                    y, t = rigid_state(self.model, y, t1 - t0), t1
                    self._thermal_rigid(t0, self.y, t1)
                else:
                    self._thermal_rigid(t0, self.y, t_td)
                    y, t = rigid_state(self.model, y, dt_td), t_td
                    self._thermal_mark(t, y)
                    self._imu_mark(t, y)
            else:
                self.path_counts['dae'] += 1
            if t < t1:
                def on_step(t_step: float, y_step: np.ndarray) -> None:
                    for i, z in enumerate(self.model.corner_heights(y_step)):
                        if z < CONTACT_SWITCH_M:
                            touched[i] = True
                    if t_step - self._th_t >= THERMAL_SAMPLE_S:    # (the contact DAE's steps are ~1 ms)
                        self._thermal_to(t_step, y_step)
                    self._imu_to(t_step, y_step)

                res = self.dyn.integrate(t, y, t1, h0=self._h, on_step=on_step)
                y = res.y
                self._thermal_to(t1, y)
                # the next tick starts with the step the error control proposed (the duty may
                # change at the boundary: a too-long first step is rejected and retried)
                self._h = max(MIN_STEP_S, res.h_next_s) if math.isfinite(res.h_next_s) else MAX_FIRST_STEP_S
            self.y = y
        self.touched = [bool(v) for v in touched]
        self.t_ns += dt_ns
        self.t_s = t1
        self.truth = self._truth(self._exposure(self.y))
        if not any(self.touched):
            self._flew = True
        elif self._flew:
            self.hops_completed += 1     # a landing (first touchdown after a flight)
            self._flew = False
        return self.truth

    # ---------------------------------------------------------------- fast paths
    def _at_rest(self) -> bool:
        """In static equilibrium on the ground: every touching corner sticks, no motion above the
        rest limits, and no acceleration that would start any within a second (a state held still
        by the fast path must be one the dynamics would hold still)."""
        y = self.y
        _, _, vx, vz = self.model.com(y)
        if math.hypot(vx, vz) >= REST_SPEED_MPS or abs(y[8]) >= REST_SPIN_RADPS or abs(y[11]) >= REST_SPIN_RADPS:
            return False
        heights = self.model.corner_heights(y)
        touching = [i for i, z in enumerate(heights) if z < 0.0]
        if not touching or any(self.dyn.modes.mode[i] != ContactMode.STICK for i in touching):
            return False
        # the net external load: the centre of mass's acceleration and the inertia-weighted spin
        # acceleration (internal hinge and stop forces, stiff and jittering at 1e-9 rad, cancel)
        a = self.model.dae_rhs(self.t_s, y, self.dyn.modes, self._torque)[6:12]
        m = self.model
        a_com = ((m.ma * a[0] + m.mb * a[3]) / (m.ma + m.mb), (m.ma * a[1] + m.mb * a[4]) / (m.ma + m.mb))
        spin = (m.ja * a[2] + m.jb * a[5]) / (m.ja + m.jb)
        return math.hypot(*a_com) < REST_SPEED_MPS / REST_HORIZON_S and abs(spin) < REST_SPIN_RADPS / REST_HORIZON_S

    def _rigid_in_flight(self) -> bool:
        """No corner near the ground, the hinge still, and the lid either pressed onto its
        closed stop (the hinge torque and the spin together would close it: the stop carries
        the difference, constant in rigid flight) or off it in equilibrium (its acceleration
        would not reach SETTLED_RADPS within SETTLED_HORIZON_S); or the hinge jammed: one rigid
        body. (The spin pulls a free lid off its stop: still there, but not held.)"""
        theta, thd = self.model.hinge(self.y)
        if abs(thd) >= SETTLED_RADPS or min(self.model.corner_heights(self.y)) <= CONTACT_SWITCH_M:
            return False
        if self.jam_rad is not None:
            return True
        limit = SETTLED_RADPS / max(SETTLED_HORIZON_S, self._tick_s)   # not reached within the tick either
        free = self._hinge_acceleration_without_stop()
        return free < -limit if theta < 0.0 else abs(free) < limit

    def _hinge_acceleration_without_stop(self) -> float:
        """The hinge's acceleration under its torque and the motion, the closed stop's force
        left out (the stiff stop's own jitter, ~1e-9 rad, would hide the sign) [rad/s^2]."""
        m = self.model

        def law(t: float, theta: float, theta_dot: float) -> float:
            return self._torque(t, theta, theta_dot) - m.closed_stop_torque(theta, theta_dot)

        a = m.dae_rhs(self.t_s, self.y, self.dyn.modes, law)
        return a[11] - a[8]

    # ---------------------------------------------------------------- thermal
    def _exposure(self, y: np.ndarray) -> float:
        return 1.0 if self.cfg.passive else exposure_scalar(float(y[5] - y[2]))

    def _thermal_mark(self, t: float, y: np.ndarray) -> None:
        self._th_t, self._th_phi, self._th_hinge = t, float(y[5]), float(y[5] - y[2])

    def _thermal_to(self, t: float, y: np.ndarray) -> None:
        """Advance the temperature from the last mark to t with the midpoint attitude and
        exposure of the bodies (sub-steps of at most THERMAL_SUBSTEP_S)."""
        dt = t - self._th_t
        if dt <= 0.0:
            return
        p, absorbed_at = self._heat_at(0.5 * (self._th_t + t))
        phi_mid = 0.5 * (self._th_phi + float(y[5]))
        hinge_mid = 0.5 * (self._th_hinge + float(y[5] - y[2]))
        exposure = 1.0 if self.cfg.passive else exposure_scalar(hinge_mid)
        absorbed = absorbed_at(phi_mid)
        n = max(1, math.ceil(dt / THERMAL_SUBSTEP_S))
        for _ in range(n):
            self.temp_k = float(step_temperature(p, self.temp_k, absorbed, exposure, dt / n)[0])
        self._thermal_mark(t, y)

    def _heat_at(self, t_s: float):
        """The thermal environment at sim time t and its absorbed heat as a function of the
        attitude (computed once for the paper's fixed environment)."""
        if self._heat is not None:
            return self._heat
        p = self.environment(t_s)
        return p, absorbed_heat_scalar(p)

    def _thermal_rigid(self, t0: float, y0: np.ndarray, t1: float) -> None:
        """Temperature over a rigid ballistic stretch: the attitude turns at the constant spin."""
        n = max(1, math.ceil((t1 - t0) / THERMAL_SAMPLE_S))
        for k in range(1, n + 1):
            y = rigid_state(self.model, y0, (t1 - t0) * k / n)
            self._thermal_to(t0 + (t1 - t0) * k / n, y)
            self._imu_to(t0 + (t1 - t0) * k / n, y)

    # ---------------------------------------------------------------- accelerometer integral
    def _imu_mark(self, t: float, y: np.ndarray) -> None:
        self._imu_t, self._imu_v = t, (float(y[9]), float(y[10]))

    def _imu_to(self, t: float, y: np.ndarray) -> None:
        """Add the specific force integral from the last mark to t: B's world velocity change
        less gravity's (rotated into B's frame when sampled: `imu`)."""
        dt = t - self._imu_t
        if dt <= 0.0:
            return
        self._dv_w[0] += float(y[9]) - self._imu_v[0]
        self._dv_w[1] += float(y[10]) - self._imu_v[1] + self.cfg.gravity_mps2 * dt
        self._dv_t += dt
        self._imu_mark(t, y)

    def _truth(self, exposure: float) -> Truth:
        y = self.y
        forces, tau, dy = self.model.forces_and_rates(self.t_s, y, self.dyn.modes, self._torque)
        heights = self.model.corner_heights(y)
        return Truth(
            t_ns=self.t_ns, body_a=tuple(float(v) for v in (y[0], y[1], y[2], y[6], y[7], y[8])),
            body_b=tuple(float(v) for v in (y[3], y[4], y[5], y[9], y[10], y[11])),
            hinge_rad=float(y[5] - y[2]), hinge_rate_radps=float(y[11] - y[8]), torque_nm=float(tau),
            com=tuple(float(v) for v in self.model.com(y)),
            contact_fx_n=[float(f[0]) for f in forces], contact_fz_n=[float(f[1]) for f in forces],
            in_contact=any(z < 0.0 for z in heights), attitude_rad=float(y[5] % (2 * math.pi)),
            exposure=exposure, temperature_k=self.temp_k, hops_completed=self.hops_completed,
            accel_b_world=(float(dy[9]), float(dy[10])))

    # ---------------------------------------------------------------- sensors
    def _noisy(self, value: float, noise: SensorNoise) -> float:
        return value + noise.bias + (noise.std * float(self.rng.standard_normal()) if noise.std > 0 else 0.0)

    def imu(self) -> tuple[float, tuple[float, float]]:
        """A strapdown IMU's sample since the previous call: the gyro's rate about +Y at the
        sample [rad/s], and the mean specific force over the interval, integrated in an inertial
        frame and given in B's frame at the sample (the exact delta-velocity over the interval,
        expressed at its end) [m/s^2]; before any step, the instantaneous values. The gyro's
        integrated angle (its delta-angles summed, with the same sample error as the rate) is
        `imu_angle_rad`. So an impact inside a long sample needs no attitude from within it."""
        tr = self.truth
        phi = float(self.y[5])
        c, s = math.cos(phi), math.sin(phi)
        if self._dv_t > 0.0:
            fx, fz = self._dv_w[0] / self._dv_t, self._dv_w[1] / self._dv_t
            mean_rate = (phi - self._gyro_phi) / self._dv_t
        else:
            fx, fz = tr.accel_b_world[0], tr.accel_b_world[1] + self.cfg.gravity_mps2   # f = a - g
            mean_rate = tr.body_b[5]
        bx, bz = c * fx + s * fz, -s * fx + c * fz
        gyro_error = self._noisy(0.0, self.cfg.gyro)
        self.imu_angle_rad += (mean_rate + gyro_error) * self._dv_t
        self._dv_w, self._dv_t, self._gyro_phi = [0.0, 0.0], 0.0, phi
        return (tr.body_b[5] + gyro_error,
                (self._noisy(bx, self.cfg.accel), self._noisy(bz, self.cfg.accel)))

    def environment(self, t_s: float) -> ThermalParams:
        """The thermal environment at sim time t: fixed (the paper), or the asteroid day's."""
        return self.cfg.thermal if self.cfg.day is None else self.cfg.day.thermal_at(self.cfg.thermal, t_s)

    def sun_sensor(self) -> tuple[float, float, bool]:
        """Sun angle in B's frame (X-Z) [rad], irradiance [W/m^2], visible."""
        if self.cfg.day is None:
            visible, world, irradiance = self.cfg.thermal.sun_elevation_rad > 0, self.sun_angle_world, self.sun_irradiance
        else:
            p = self.environment(self.t_s)
            sx, _, sz = p.sun_vector
            visible, world, irradiance = p.sun_elevation_rad > 0, math.atan2(sz, sx), p.solar_flux_w_m2 * math.hypot(sx, sz)
        angle = (world - self.truth.body_b[2]) % (2 * math.pi)
        return (self._noisy(angle, self.cfg.sun) % (2 * math.pi), irradiance if visible else 0.0, visible)

    def encoder(self, dt_s: float) -> tuple[float, float, float]:
        """Hinge angle [rad], rate [rad/s], hinge torque [N m] (the motor's; a jammed hinge's reaction)."""
        tr = self.truth
        return (self._noisy(tr.hinge_rad, self.cfg.encoder),
                tr.hinge_rate_radps + (self.cfg.encoder.std / dt_s) * float(self.rng.standard_normal()) * 0.1,
                tr.torque_nm)

    def thermometer(self) -> float:
        """Measured temperature [K]."""
        return self._noisy(self.temp_k, self.cfg.thermometer)

    def contact_switches(self) -> list[bool]:
        """Per corner: touched the ground at any time during the last step (latched switch)."""
        return list(self.touched[:N_CORNERS])

"""plant node: the world. Integrates `deprover_sim.plant_core.PlantCore` and publishes /clock,
the simulated sensors and the truth state; takes the PWM duty from /motor/pwm.

Clock modes:
* lockstep (deterministic): for each control tick n it publishes /clock t_n and the sensors
  stamped t_n, then waits for the /motor/pwm carrying stamp t_n; if none comes within
  `lockstep_timeout_s` of wall time it counts a missed tick and steps with the last duty.
* realtime: steps on a wall-clock timer at the control rate with the latest duty (for
  hardware in the loop).
"""
from __future__ import annotations

import math
import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import Imu, JointState, Temperature

from deprover_control.nodes.common import (COMMAND_QOS, STATE_QOS, Health, ParameterError, param, run_node,
                                           sensor_qos, to_ns, to_stamp)
from deprover_msgs.msg import BodyState2D, ContactSwitches, MotorPwm, RoverState, SunSensor
from deprover_sim.errors import UsageError
from deprover_sim.hop.geometry import STANDARD_GRAVITY_MPS2, uniform_rover
from deprover_sim.hop.motor import DCMotor
from deprover_sim.plant_core import PlantConfig, PlantCore, SensorNoise
from deprover_sim.thermal.model import ThermalParams

NS = 1_000_000_000


def _body(b) -> BodyState2D:
    return BodyState2D(x_m=b[0], z_m=b[1], pitch_rad=b[2], vx_mps=b[3], vz_mps=b[4], omega_radps=b[5])


class PlantNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('plant', **kwargs)
        rate = param(self, 'control_rate_hz', 50.0, 1.0, 1000.0)
        self.dt_ns = int(round(NS / rate))
        self.mode = param(self, 'clock_mode', 'lockstep', choices=('lockstep', 'realtime'))
        self.timeout_s = param(self, 'lockstep_timeout_s', 1.0, 0.001, 60.0)
        self.max_sim_s = param(self, 'max_sim_time_s', 0.0, 0.0, None)
        self.sun_every = max(1, round(rate / param(self, 'sun_rate_hz', 10.0, 0.01, 1000.0)))
        self.temp_every = max(1, round(rate / param(self, 'temperature_rate_hz', 1.0, 0.01, 1000.0)))
        self.truth_every = max(1, round(rate / param(self, 'truth_rate_hz', 50.0, 0.01, 1000.0)))
        self.nan_imu_tick = param(self, 'inject_nan_imu_tick', -1, -1, None)
        self.clock_every = param(self, 'clock_every_ticks', 1, 1, 1000)
        try:
            geometry = uniform_rover(param(self, 'mass_kg', 1.2, 0, None, lo_open=True),
                                     param(self, 'width_m', 0.12, 0, None, lo_open=True),
                                     param(self, 'height_m', 0.12, 0, None, lo_open=True),
                                     param(self, 'ratio_h', 0.2, 0, 1, lo_open=True, hi_open=True))
            thermal = ThermalParams(
                radiator_side_m=param(self, 'le_m', 0.2, 0, None, lo_open=True),
                internal_heat_w=param(self, 'qr_w', 4.0, 0, None),
                heat_capacity_j_per_k=param(self, 'heat_capacity_j_per_k', 1000.0, 0, None, lo_open=True),
                ground_temp_k=param(self, 'surface_temp_c', 140.0, -273.15, None, lo_open=True) + 273.15,
                initial_temp_k=param(self, 'initial_temp_c', 30.0, -273.15, None, lo_open=True) + 273.15,
                sun_elevation_rad=math.radians(param(self, 'sun_elevation_deg', 60.0, -90.0, 90.0)),
                sun_azimuth_rad=math.radians(param(self, 'sun_azimuth_deg', 85.0)))
            cfg = PlantConfig(
                geometry=geometry, gravity_mps2=param(self, 'gravity_g', 1e-4, 0, None, lo_open=True) * STANDARD_GRAVITY_MPS2,
                deploy=param(self, 'deploy', 'A', choices=('A', 'B')),
                motor=DCMotor(gear_efficiency=param(self, 'gear_efficiency', 1.0, 0, 1, lo_open=True)),
                drive=param(self, 'drive', 'current', choices=('current', 'voltage')),
                thermal=thermal, passive=param(self, 'passive', False), seed=param(self, 'seed', 1, 0, None),
                gyro=SensorNoise(param(self, 'gyro_noise_std', 1e-4, 0, None), param(self, 'gyro_bias', 2e-4)),
                accel=SensorNoise(param(self, 'accel_noise_std', 2e-5, 0, None), param(self, 'accel_bias', 0.0)),
                sun=SensorNoise(math.radians(param(self, 'sun_noise_std_deg', 0.5, 0, None))),
                encoder=SensorNoise(param(self, 'encoder_noise_std', 1e-4, 0, None)),
                thermometer=SensorNoise(param(self, 'temperature_noise_std', 0.05, 0, None)))
            self.core = PlantCore(cfg)
        except (UsageError, ValueError) as err:
            raise ParameterError(str(err)) from err
        reliable = param(self, 'reliable_sensors', True)
        sq = sensor_qos(reliable)
        self.clock_pub = self.create_publisher(ClockMsg, '/clock', COMMAND_QOS)
        self.imu_pub = self.create_publisher(Imu, '/imu', sq)
        self.sun_pub = self.create_publisher(SunSensor, '/sun_sensor', sq)
        self.joint_pub = self.create_publisher(JointState, '/joint_states', sq)
        self.temp_pub = self.create_publisher(Temperature, '/temperature', sq)
        self.contact_pub = self.create_publisher(ContactSwitches, '/contact_switches', sq)
        self.truth_pub = self.create_publisher(RoverState, '/truth/rover_state', STATE_QOS)
        self.pwm_sub = self.create_subscription(MotorPwm, '/motor/pwm', self.on_pwm, COMMAND_QOS)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.health = Health(self)
        self.health.stamp_fn = lambda: self.core.t_ns
        self.duty, self.enable = 0.0, False
        self.tick = 0
        self.missed = 0
        self.awaiting: int | None = None
        self.wait_start = 0.0
        self.finished = False
        self.started = False
        self.start_delay_s = param(self, 'start_delay_s', 0.0, 0.0, 3600.0)
        self.wait_for_peers = param(self, 'wait_for_peers', False)
        self.extra_subscribers = param(self, 'extra_subscribers', 0, 0, 100)
        self.created = time.monotonic()
        if self.mode == 'lockstep':
            self.create_timer(0.005, self.on_wall_lockstep, clock=self.wall)
        else:
            self.create_timer(self.dt_ns / NS, self.on_wall_realtime, clock=self.wall)

    # ---------------------------------------------------------------- clock modes
    def on_wall_lockstep(self) -> None:
        if self.finished:
            return
        if not self.started:
            x = self.extra_subscribers
            peers = (not self.wait_for_peers or (
                self.pwm_sub.get_publisher_count() >= 1
                and self.imu_pub.get_subscription_count() >= 1 + x
                and self.joint_pub.get_subscription_count() >= 3 + x
                and self.contact_pub.get_subscription_count() >= 1 + x
                and self.sun_pub.get_subscription_count() >= 1 + x
                and self.temp_pub.get_subscription_count() >= 1 + x
                and self.truth_pub.get_subscription_count() >= x))
            if peers and time.monotonic() - self.created >= self.start_delay_s:
                self.started = True
                self.publish_tick()
            return
        if self.awaiting is not None and time.monotonic() - self.wait_start > self.timeout_s:
            self.missed += 1
            if self.missed <= 5 or self.missed % 100 == 0:
                self.health.event(3, f'lockstep: no /motor/pwm for t = {self.awaiting / NS:.3f} s within '
                                     f'{self.timeout_s} s; stepping with the last duty ({self.missed} missed)')
            self.advance()

    def on_wall_realtime(self) -> None:
        if not self.finished:
            self.advance()

    def on_pwm(self, msg: MotorPwm) -> None:
        duty = msg.duty if math.isfinite(msg.duty) else 0.0
        self.duty, self.enable = max(-1.0, min(1.0, duty)), bool(msg.enable) and math.isfinite(msg.duty)
        if self.mode == 'lockstep' and self.awaiting is not None and to_ns(msg.header.stamp) == self.awaiting:
            self.advance()

    def advance(self) -> None:
        self.awaiting = None
        self.core.step(self.duty, self.enable, self.dt_ns / NS)
        self.tick += 1
        if self.max_sim_s > 0 and self.core.t_ns >= self.max_sim_s * NS:
            self.finished = True
            self.publish_tick(final=True)
            self.health.event(2, f'simulation ended at t = {self.core.t_ns / NS:.2f} s ({self.missed} missed ticks)')
            return
        self.publish_tick()

    # ---------------------------------------------------------------- publishing
    def publish_tick(self, final: bool = False) -> None:
        c, t_ns = self.core, self.core.t_ns
        stamp = to_stamp(t_ns)
        if self.tick % self.clock_every == 0 or final:
            self.clock_pub.publish(ClockMsg(clock=stamp))
        gyro, (ax, az) = c.imu()
        if self.tick == self.nan_imu_tick:
            gyro = math.nan
        imu = Imu()
        imu.header.stamp, imu.header.frame_id = stamp, 'body_b'
        imu.angular_velocity.y = gyro
        imu.linear_acceleration.x, imu.linear_acceleration.z = ax, az
        imu.orientation_covariance[0] = -1.0
        self.imu_pub.publish(imu)
        theta, rate, torque = c.encoder(self.dt_ns / NS)
        js = JointState(name=['hinge'], position=[theta], velocity=[rate], effort=[torque])
        js.header.stamp = stamp
        self.joint_pub.publish(js)
        cs = ContactSwitches(closed=c.contact_switches())
        cs.header.stamp = stamp
        self.contact_pub.publish(cs)
        if self.tick % self.sun_every == 0:
            angle, irr, visible = c.sun_sensor()
            sun = SunSensor(sun_angle_rad=angle, irradiance_w_m2=irr, sun_visible=visible)
            sun.header.stamp = stamp
            self.sun_pub.publish(sun)
        if self.tick % self.temp_every == 0:
            temp = Temperature(temperature=c.thermometer() - 273.15, variance=c.cfg.thermometer.std ** 2)
            temp.header.stamp = stamp
            self.temp_pub.publish(temp)
        if self.tick % self.truth_every == 0 or final:
            self.truth_pub.publish(self.truth_msg())
        self.health.values = {'sim_time_s': f'{t_ns / NS:.2f}', 'missed_ticks': str(self.missed)}
        if self.mode == 'lockstep' and not final:
            self.awaiting = t_ns
            self.wait_start = time.monotonic()

    def truth_msg(self) -> RoverState:
        tr = self.core.truth
        msg = RoverState(body_a=_body(tr.body_a), body_b=_body(tr.body_b), hinge_angle_rad=tr.hinge_rad,
                         hinge_rate_radps=tr.hinge_rate_radps, motor_torque_nm=tr.torque_nm,
                         com_x_m=tr.com[0], com_z_m=tr.com[1], com_vx_mps=tr.com[2], com_vz_mps=tr.com[3],
                         contact_fx_n=tr.contact_fx_n, contact_fz_n=tr.contact_fz_n,
                         ground_fx_n=sum(tr.contact_fx_n), ground_fz_n=sum(tr.contact_fz_n),
                         phase=RoverState.PHASE_ON_GROUND if tr.in_contact else RoverState.PHASE_IN_FLIGHT,
                         attitude_rad=tr.attitude_rad, radiator_exposure=tr.exposure,
                         temperature_k=tr.temperature_k, hops_completed=tr.hops_completed)
        msg.header.stamp = to_stamp(tr.t_ns)
        msg.header.frame_id = 'world'
        return msg


def main(args=None) -> int:
    return run_node(PlantNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

"""attitude_estimator node: /imu, /sun_sensor, /contact_switches, /joint_states -> /attitude.

One estimate per control tick, once that tick's imu, contact switches and encoder samples have
all arrived (matched by stamp, so the order of arrival does not matter). The filter and phase
logic are `deprover_control.estimator`. Never subscribes to truth.
"""
from __future__ import annotations

import math

from rclpy.node import Node
from sensor_msgs.msg import Imu, JointState

from deprover_control.estimator import AttitudeEstimatorCore, EstimatorConfig
from deprover_control.nodes.common import Health, ParameterError, STATE_QOS, param, run_node, sensor_qos, to_ns, to_stamp
from deprover_control.ticks import TickAssembler
from deprover_msgs.msg import AttitudeEstimate, ContactSwitches, SunSensor


class AttitudeEstimatorNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('attitude_estimator', **kwargs)
        g = param(self, 'gravity_g', 1e-4, 0.0, None, lo_open=True) * 9.80665
        el = math.radians(param(self, 'sun_elevation_deg', 60.0, -90.0, 90.0))
        az = math.radians(param(self, 'sun_azimuth_deg', 85.0))
        width = param(self, 'width_m', 0.12, 0.0, None, lo_open=True)
        h_a = param(self, 'height_a_m', 0.024, 0.0, None, lo_open=True)
        h_b = param(self, 'height_b_m', 0.096, 0.0, None, lo_open=True)
        try:
            cfg = EstimatorConfig(
                gravity_mps2=g, sun_angle_world_rad=math.atan2(math.sin(el), math.cos(el) * math.cos(az)),
                mass_a_kg=param(self, 'mass_a_kg', 0.24, 0.0, None, lo_open=True),
                mass_b_kg=param(self, 'mass_b_kg', 0.96, 0.0, None, lo_open=True),
                hinge_in_a=(width / 2, -h_a / 2), hinge_in_b=(width / 2, h_b / 2),
                initial_attitude_rad=math.radians(param(self, 'initial_attitude_deg', 0.0, -360.0, 360.0)),
                gyro_noise_std=param(self, 'gyro_noise_std', 1e-4, 0.0, None, lo_open=True),
                sun_noise_std=math.radians(param(self, 'sun_noise_std_deg', 0.5, 0.0, None, lo_open=True)),
                debounce_ticks=param(self, 'debounce_ticks', 2, 1, 100))
        except ValueError as err:
            raise ParameterError(str(err)) from err
        self.core = AttitudeEstimatorCore(cfg)
        reliable = param(self, 'reliable_sensors', True)
        self.health = Health(self)
        self.pub = self.create_publisher(AttitudeEstimate, '/attitude', STATE_QOS)
        qos = sensor_qos(reliable)
        self.create_subscription(Imu, '/imu', self.on_imu, qos)
        self.create_subscription(ContactSwitches, '/contact_switches', self.on_contact, qos)
        self.create_subscription(JointState, '/joint_states', self.on_joint, qos)
        self.create_subscription(SunSensor, '/sun_sensor', self.on_sun, qos)
        # the sun sensor is part of every tick whose stamp is a multiple of its period, so it is
        # fused in the same tick whatever the order of arrival
        sun_period_ns = int(round(1e9 / param(self, 'sun_rate_hz', 10.0, 0.0, 1000.0, lo_open=True)))
        self.ticks = TickAssembler(('imu', 'contact', 'joint'),
                                   extra_required=lambda s: ('sun',) if s % sun_period_ns == 0 else ())
        self.published = 0

    def on_sun(self, msg: SunSensor) -> None:
        self._add('sun', msg)

    def on_imu(self, msg: Imu) -> None:
        self._add('imu', msg)

    def on_contact(self, msg: ContactSwitches) -> None:
        self._add('contact', msg)

    def on_joint(self, msg: JointState) -> None:
        self._add('joint', msg)

    def _add(self, channel: str, msg) -> None:
        for tick in self.ticks.add(channel, to_ns(msg.header.stamp), msg):
            self._process(tick)

    def _process(self, tick) -> None:
        imu, contact, joint = (tick.inputs.get(k) for k in ('imu', 'contact', 'joint'))
        gyro = imu.angular_velocity.y if imu is not None else math.nan
        accel = (imu.linear_acceleration.x, imu.linear_acceleration.z) if imu is not None else (math.nan, math.nan)
        contacts = list(contact.closed) if contact is not None else None
        hinge = (joint.position[0], joint.velocity[0]) if joint is not None and len(joint.position) and len(joint.velocity) else None
        sun_msg = tick.inputs.get('sun')
        sun = (sun_msg.sun_angle_rad, sun_msg.sun_visible) if sun_msg is not None else None
        before = self.core.rejected
        est = self.core.step(tick.stamp_ns, gyro, accel, contacts, hinge, sun)
        if self.core.rejected > before:
            self.health.event(3, f'sensor sample rejected at t = {tick.stamp_ns * 1e-9:.3f} s (NaN or out of range); '
                                 f'{self.core.rejected} rejected so far')
        if est.liftoff_event:
            self.health.event(2, f'lift-off detected: v = ({est.liftoff_vx_mps * 1e3:.2f}, '
                                 f'{est.liftoff_vz_mps * 1e3:.2f}) mm/s, landing predicted in {est.time_to_landing_s:.1f} s')
        if est.touchdown_event:
            self.health.event(2, 'touchdown detected')
        out = AttitudeEstimate(attitude_rad=est.attitude_rad, rate_radps=est.rate_radps, covariance=list(est.covariance),
                               phase=est.phase, time_since_liftoff_s=est.time_since_liftoff_s,
                               liftoff_vx_mps=est.liftoff_vx_mps, liftoff_vz_mps=est.liftoff_vz_mps,
                               time_to_landing_s=est.time_to_landing_s, rejected_samples=est.rejected_samples)
        out.header.stamp = to_stamp(tick.stamp_ns)
        self.pub.publish(out)
        self.published += 1
        self.health.values = {'rejected_samples': str(est.rejected_samples), 'phase': str(est.phase)}


def main(args=None) -> int:
    return run_node(AttitudeEstimatorNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

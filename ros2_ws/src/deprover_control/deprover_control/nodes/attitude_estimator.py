"""attitude_estimator node: /imu, /sun_sensor, /contact_switches, /joint_states -> /attitude.

One estimate per control tick, once that tick's imu, contact switches and encoder samples (and,
at the ticks that have one, its sun sample: `ticks.sample_due`) have all arrived, matched by
stamp, so the order of arrival does not matter. A tick incomplete after `lockstep_timeout_s` of
wall time is a fault: a LOCKSTEP_TIMEOUT event naming the missing topic, then the tick runs
without it (a missing sample counts as rejected). Events are stamped with the tick. The filter and phase logic are
`deprover_control.estimator`. Never subscribes to truth.
Parameters: `EstimatorConfig`, `RoverDescription` and `EstimatorNodeSettings`.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import Imu, JointState

from deprover_control.estimator import AttitudeEstimatorCore, EstimatorConfig
from deprover_control.events import lockstep_timeout
from deprover_control.nodes.common import (STATE_QOS, Health, declare, publisher_qos, reject_unknown_parameters,
                                           run_node, sensor_qos, set_stamp, to_ns)
from deprover_control.nodes.intra import DeproverNode
from deprover_control.params import spec
from deprover_control.rover import RoverDescription
from deprover_control.ticks import Tick, TickAssembler, sample_due
from deprover_msgs.msg import AttitudeEstimate, ContactSwitches, SunSensor


DEADLINE_POLL_S = 0.02             # wall-clock period of the lockstep-timeout check
CHANNEL_TOPICS = {'imu': '/imu', 'contact': '/contact_switches', 'joint': '/joint_states', 'sun': '/sun_sensor'}


@dataclass(frozen=True)
class EstimatorNodeSettings:
    reliable_sensors: bool = spec(True, 'sensor topics reliable (lockstep: every tick must arrive)')
    lockstep_timeout_s: float = spec(2.0, "wall time to wait for a tick's inputs before it is a fault", 's',
                                     lo=0.01, hi=600.0)


class AttitudeEstimatorNode(DeproverNode):
    # the config classes whose parameters it declares (also listed by --help)
    PARAMETERS = (EstimatorConfig, RoverDescription, EstimatorNodeSettings)

    def __init__(self, **kwargs) -> None:
        super().__init__('attitude_estimator', **kwargs)
        reject_unknown_parameters(self, *self.PARAMETERS)
        rover = declare(self, RoverDescription)
        self.core = AttitudeEstimatorCore(declare(self, EstimatorConfig, rover=rover))
        settings = declare(self, EstimatorNodeSettings)
        self.health = Health(self)
        self.last = None                                  # the last estimate (for the heartbeat)
        self.health.values_fn = lambda: ({} if self.last is None else {
            'rejected_samples': str(self.last.rejected_samples), 'phase': self.last.phase.name})
        self.last_ns: int | None = None          # stamp of the last tick processed
        self.health.stamp_fn = lambda: self.last_ns or 0
        self.pub = self.create_publisher(AttitudeEstimate, '/attitude', publisher_qos(STATE_QOS))
        self._out = AttitudeEstimate()
        qos = sensor_qos(settings.reliable_sensors)
        self.create_subscription(Imu, '/imu', self.on_imu, qos)
        self.create_subscription(ContactSwitches, '/contact_switches', self.on_contact, qos)
        self.create_subscription(JointState, '/joint_states', self.on_joint, qos)
        self.create_subscription(SunSensor, '/sun_sensor', self.on_sun, qos)
        sun_period_ns = rover.sun_period_ns
        self.ticks = TickAssembler(('imu', 'contact', 'joint'), extra_required=lambda s: (
            ('sun',) if sample_due(self.last_ns, s, sun_period_ns) else ()))
        self.timeout_s = settings.lockstep_timeout_s
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(DEADLINE_POLL_S, self.on_deadline, clock=self.wall)

    def on_sun(self, msg: SunSensor) -> None:
        self._add('sun', msg)

    def on_imu(self, msg: Imu) -> None:
        self._add('imu', msg)

    def on_contact(self, msg: ContactSwitches) -> None:
        self._add('contact', msg)

    def on_joint(self, msg: JointState) -> None:
        self._add('joint', msg)

    def _add(self, channel: str, msg) -> None:
        for tick in self.ticks.add(channel, to_ns(msg.header.stamp), msg, time.monotonic()):
            self._process(tick)

    def on_deadline(self) -> None:
        for tick in self.ticks.expire(time.monotonic(), self.timeout_s):
            for channel in tick.missing:
                self.health.event(lockstep_timeout(CHANNEL_TOPICS[channel], tick.stamp_ns, self.timeout_s))
            self._process(tick)

    def _process(self, tick: Tick) -> None:
        self.last_ns = tick.stamp_ns
        imu, contact, joint = (tick.inputs.get(k) for k in ('imu', 'contact', 'joint'))
        gyro = imu.angular_velocity.y if imu is not None else math.nan
        # the gyro's integrated angle about +Y (orientation; element 0 of its covariance -1: none)
        angle = (2.0 * math.atan2(imu.orientation.y, imu.orientation.w)
                 if imu is not None and imu.orientation_covariance[0] >= 0.0 else None)
        accel = (imu.linear_acceleration.x, imu.linear_acceleration.z) if imu is not None else (math.nan, math.nan)
        contacts = list(contact.closed) if contact is not None else None
        hinge = (joint.position[0], joint.velocity[0]) if joint is not None and len(joint.position) and len(joint.velocity) else None
        sun_msg = tick.inputs.get('sun')
        sun = (sun_msg.sun_angle_rad, sun_msg.sun_visible) if sun_msg is not None else None
        est = self.core.step(tick.stamp_ns, gyro, accel, contacts, hinge, sun, gyro_angle_rad=angle)
        for ev in est.events:
            self.health.event(ev)
        out = self.outgoing(self._out)   # refilled each tick, or new when composed
        out.attitude_rad, out.rate_radps, out.covariance = est.attitude_rad, est.rate_radps, list(est.covariance)
        out.phase, out.time_since_liftoff_s = int(est.phase), est.time_since_liftoff_s
        out.liftoff_vx_mps, out.liftoff_vz_mps = est.liftoff_vx_mps, est.liftoff_vz_mps
        out.time_to_landing_s, out.rejected_samples = est.time_to_landing_s, est.rejected_samples
        out.resting_attitude, out.resting_confidence = int(est.resting.attitude), est.resting.confidence
        out.position_x_m = est.position_x_m
        set_stamp(out.header.stamp, tick.stamp_ns)
        self.pub.publish(out)
        self.last = est


def main(args=None) -> int:
    return run_node(AttitudeEstimatorNode, args, usage=__doc__, parameters=AttitudeEstimatorNode.PARAMETERS)


if __name__ == '__main__':
    raise SystemExit(main())

"""motor_driver node: /deployment_cmd + /joint_states (encoder) -> /motor/pwm.

Answers every encoder sample with exactly one PWM message carrying the sample's stamp and the
control period of its tick's command. It waits for the deployment command of the same stamp,
so the duty of tick n uses command n (`motor_control.CommandMatcher`); a command not there
within `command_wait_s` of wall time is a fault: a LOCKSTEP_TIMEOUT event, and the tick is
answered with duty 0 (never with an older command). The control logic is
`motor_control.MotorDriverCore`.
Parameters: `DriverConfig`, `MotorModel` and `DriverNodeSettings`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import JointState

from deprover_control.enums import EventCode, Severity
from deprover_control.events import CoreEvent, lockstep_timeout
from deprover_control.motor_control import Command, CommandMatcher, DriverConfig, MotorDriverCore, MotorModel
from deprover_control.nodes.common import (COMMAND_QOS, Health, declare, publisher_qos, reject_unknown_parameters,
                                           run_node, sensor_qos, set_stamp, to_ns)
from deprover_control.nodes.intra import DeproverNode
from deprover_control.params import spec
from deprover_msgs.msg import DeploymentCommand, MotorPwm

FLUSH_PERIOD_S = 0.005             # wall-clock period of the expired-wait check


@dataclass(frozen=True)
class DriverNodeSettings:
    reliable_sensors: bool = spec(True, 'sensor topics reliable (lockstep: every tick must arrive)')
    command_wait_s: float = spec(6.0, "lockstep: wall time to wait for the tick's command before it is a fault",
                                 's', lo=0.01, hi=600.0)


class MotorDriverNode(DeproverNode):
    # the config classes whose parameters it declares (also listed by --help)
    PARAMETERS = (DriverConfig, MotorModel, DriverNodeSettings)

    def __init__(self, **kwargs) -> None:
        super().__init__('motor_driver', **kwargs)
        reject_unknown_parameters(self, *self.PARAMETERS)
        motor = declare(self, MotorModel)
        self.core = MotorDriverCore(declare(self, DriverConfig, motor=motor))
        settings = declare(self, DriverNodeSettings)
        self.matcher = CommandMatcher(settings.command_wait_s)
        self.health = Health(self)
        self.last_duty = 0.0
        self.health.values_fn = lambda: {'duty': f'{self.last_duty:.5f}',
                                         'watchdog': 'stale' if self.core.stale else 'ok'}
        self.pub = self.create_publisher(MotorPwm, '/motor/pwm', publisher_qos(COMMAND_QOS))
        self._pwm = MotorPwm()
        self.create_subscription(DeploymentCommand, '/deployment_cmd', self.on_command, COMMAND_QOS)
        self.create_subscription(JointState, '/joint_states', self.on_joint, sensor_qos(settings.reliable_sensors))
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(FLUSH_PERIOD_S, self.flush_waiting, clock=self.wall)
        self.ticks = 0
        self.reported_lost = False          # the lost commands were reported (once per outage)

    def on_command(self, msg: DeploymentCommand) -> None:
        stamp = to_ns(msg.header.stamp)
        why = self.core.command(Command(msg.mode, msg.target, msg.max_torque_nm, msg.max_rate_radps, msg.sequence, stamp,
                                        msg.control_period_ns))
        if why:
            self.health.event(CoreEvent.of(Severity.WARNING_LO, EventCode.COMMAND_REJECTED,
                                           f'deployment command rejected: {why}'))
            return
        self._answer(self.matcher.on_command(stamp))

    def on_joint(self, msg: JointState) -> None:
        if not msg.position:
            return
        rate = msg.velocity[0] if msg.velocity else 0.0
        self._answer(self.matcher.on_sample(to_ns(msg.header.stamp), msg.position[0], rate, time.monotonic()))

    def flush_waiting(self) -> None:
        self._answer(self.matcher.expire(time.monotonic()))

    def _answer(self, samples: list[tuple[int, float, float, bool]]) -> None:
        for stamp, theta, rate, has_command in samples:
            self.health.stamp_fn = lambda stamp=stamp: stamp
            if not has_command and not self.reported_lost:
                self.health.event(lockstep_timeout('/deployment_cmd', stamp, self.matcher.wait_s))
            self.reported_lost = not has_command
            out = self.core.step(stamp, theta, rate, command_for_tick=has_command)
            for ev in out.events:
                self.health.event(ev)
            self.ticks += 1
            period = self.core.cmd.period_ns if has_command and self.core.cmd is not None else 0
            pwm = self._pwm                 # one message, refilled (publish serialises at once)
            pwm.duty, pwm.enable, pwm.tick, pwm.control_period_ns = out.duty, out.enable, self.ticks, int(period)
            set_stamp(pwm.header.stamp, stamp)
            self.pub.publish(pwm)
            self.last_duty = out.duty


def main(args=None) -> int:
    return run_node(MotorDriverNode, args, usage=__doc__, parameters=MotorDriverNode.PARAMETERS)


if __name__ == '__main__':
    raise SystemExit(main())

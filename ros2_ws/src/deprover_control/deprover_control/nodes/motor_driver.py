"""motor_driver node: /deployment_cmd + /joint_states (encoder) -> /motor/pwm.

Answers every encoder sample with exactly one PWM message carrying the sample's stamp. In
lockstep it first waits (up to `command_wait_s` of wall time) for the deployment command of
the same stamp, so the duty of tick n always uses command n (deterministic); then it uses the
latest command. The pure logic is `deprover_control.motor_control`.
"""
from __future__ import annotations

import time

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from sensor_msgs.msg import JointState

from deprover_control.motor_control import Command, DriverConfig, MotorDriverCore, MotorModel
from deprover_control.nodes.common import (COMMAND_QOS, Health, ParameterError, param, run_node, sensor_qos, to_ns,
                                           to_stamp)
from deprover_msgs.msg import DeploymentCommand, MotorPwm


class MotorDriverNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('motor_driver', **kwargs)
        drive = param(self, 'drive', 'current', choices=('current', 'voltage'))
        try:
            motor = MotorModel(stall_torque_nm=param(self, 'stall_torque_nm', 4.86e-3, 0, None, lo_open=True),
                               no_load_speed_rpm=param(self, 'no_load_speed_rpm', 6300.0, 0, None, lo_open=True),
                               torque_constant_nm_per_a=param(self, 'torque_constant_nm_per_a', 4.46e-3, 0, None, lo_open=True),
                               gear_ratio=param(self, 'gear_ratio', 275.0, 0, None, lo_open=True),
                               gear_efficiency=param(self, 'gear_efficiency', 1.0, 0, 1, lo_open=True), drive=drive)
            self.core = MotorDriverCore(DriverConfig(
                motor=motor, k_pos_per_s=param(self, 'k_pos_per_s', 2.0, 0, None, lo_open=True),
                k_rate_nms_per_rad=param(self, 'k_rate_nms_per_rad', 0.02, 0, None, lo_open=True),
                command_timeout_s=param(self, 'command_timeout_s', 0.5, 0, None, lo_open=True),
                stall_time_s=param(self, 'stall_time_s', 2.0, 0, None, lo_open=True)))
        except ValueError as err:
            raise ParameterError(str(err)) from err
        self.wait_s = param(self, 'command_wait_s', 0.05, 0.0, 10.0)
        reliable = param(self, 'reliable_sensors', True)
        self.health = Health(self)
        self.pub = self.create_publisher(MotorPwm, '/motor/pwm', COMMAND_QOS)
        self.create_subscription(DeploymentCommand, '/deployment_cmd', self.on_command, COMMAND_QOS)
        self.create_subscription(JointState, '/joint_states', self.on_joint, sensor_qos(reliable))
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.005, self.flush_waiting, clock=self.wall)
        self.waiting: dict[int, tuple[float, float, float]] = {}   # stamp -> (theta, rate, wall arrival)
        self.cmd_stamps: set[int] = set()
        self.ticks = 0

    def on_command(self, msg: DeploymentCommand) -> None:
        stamp = to_ns(msg.header.stamp)
        why = self.core.command(Command(msg.mode, msg.target, msg.max_torque_nm, msg.max_rate_radps, msg.sequence, stamp))
        if why:
            self.health.event(3, f'deployment command rejected: {why}')
            return
        self.cmd_stamps.add(stamp)
        if stamp in self.waiting:
            theta, rate, _ = self.waiting.pop(stamp)
            self.answer(stamp, theta, rate)

    def on_joint(self, msg: JointState) -> None:
        if not msg.position:
            return
        stamp = to_ns(msg.header.stamp)
        theta = msg.position[0]
        rate = msg.velocity[0] if msg.velocity else 0.0
        if self.wait_s <= 0.0 or stamp in self.cmd_stamps:
            self.answer(stamp, theta, rate)
        else:
            self.waiting[stamp] = (theta, rate, time.monotonic())

    def flush_waiting(self) -> None:
        now = time.monotonic()
        for stamp in sorted(self.waiting):
            theta, rate, arrived = self.waiting[stamp]
            if now - arrived >= self.wait_s:
                del self.waiting[stamp]
                self.answer(stamp, theta, rate)

    def answer(self, stamp: int, theta: float, rate: float) -> None:
        # older waiting samples are answered first (stamp order)
        for old in sorted(s for s in self.waiting if s < stamp):
            t, r, _ = self.waiting.pop(old)
            self.answer(old, t, r)
        self.cmd_stamps = {s for s in self.cmd_stamps if s > stamp}
        self.health.stamp_fn = lambda: stamp
        out = self.core.step(stamp, theta, rate)
        for severity, text in out.events:
            self.health.event(severity, text)
        self.ticks += 1
        pwm = MotorPwm(duty=out.duty, enable=out.enable, tick=self.ticks)
        pwm.header.stamp = to_stamp(stamp)
        self.pub.publish(pwm)
        self.health.values = {'duty': f'{out.duty:.5f}', 'watchdog': 'stale' if self.core.stale else 'ok'}


def main(args=None) -> int:
    return run_node(MotorDriverNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

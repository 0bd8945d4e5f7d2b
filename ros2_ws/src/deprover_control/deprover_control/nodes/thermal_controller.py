"""thermal_controller node: the state machine of the paper's Fig. 2 (core: deprover_control.controller).

Inputs: /attitude (estimate), /joint_states (encoder), /temperature. Per control tick (the
estimate and encoder sample of the same stamp) it publishes one /deployment_cmd stamped with
that tick. A 10 Hz sim-time timer checks for stale inputs (it keeps commanding SAFE when the
ticks stop coming). Serves the Hop action (/hop) and the command service (/controller/command).
Parameters: `ControllerConfig`, `RoverDescription` and `ControllerNodeSettings`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState, Temperature

from deprover_control.controller import ControllerConfig, HopOutcome, Inputs, Output, ThermalControllerCore
from deprover_control.enums import ControllerStateId, EventCode, MotorMode, Phase, Severity
from deprover_control.events import CoreEvent
from deprover_control.nodes.common import (COMMAND_QOS, STATE_QOS, Health, declare, reject_unknown_parameters,
                                           run_node, sensor_qos, to_ns, to_stamp)
from deprover_control.params import spec
from deprover_control.rover import RoverDescription
from deprover_control.ticks import Tick, TickAssembler
from deprover_control.units import NS_PER_S, kelvin
from deprover_msgs.action import Hop
from deprover_msgs.msg import AttitudeEstimate, ControllerState, DeploymentCommand
from deprover_msgs.srv import Command

CHECK_PERIOD_S = 0.1               # stale-input check on sim time
STATE_PERIOD_NS = NS_PER_S         # /controller/state at least this often (and on change)
TICKS_STOPPED_NS = 200_000_000     # no tick for this long: the timer commands (SAFE still closes)


@dataclass(frozen=True)
class ControllerNodeSettings:
    reliable_sensors: bool = spec(True, 'sensor topics reliable (lockstep: every tick must arrive)')


class ThermalControllerNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('thermal_controller', **kwargs)
        reject_unknown_parameters(self, ControllerConfig, RoverDescription, ControllerNodeSettings)
        rover = declare(self, RoverDescription)
        self.core = ThermalControllerCore(declare(self, ControllerConfig, rover=rover))
        settings = declare(self, ControllerNodeSettings)
        self.health = Health(self)
        # events carry the stamp of the last control tick processed, so a replay of the bag
        # knows exactly between which ticks a goal or command arrived
        self.health.stamp_fn = lambda: max(0, self.last_tick_ns)
        self.cmd_pub = self.create_publisher(DeploymentCommand, '/deployment_cmd', COMMAND_QOS)
        self.state_pub = self.create_publisher(ControllerState, '/controller/state', STATE_QOS)
        self.create_subscription(AttitudeEstimate, '/attitude', self.on_attitude, STATE_QOS)
        self.create_subscription(JointState, '/joint_states', self.on_joint, sensor_qos(settings.reliable_sensors))
        self.create_subscription(Temperature, '/temperature', self.on_temperature, sensor_qos(settings.reliable_sensors))
        self.create_service(Command, '/controller/command', self.on_command)
        self.action = ActionServer(self, Hop, '/hop', execute_callback=self.execute_hop,
                                   goal_callback=self.on_goal, cancel_callback=lambda gh: CancelResponse.REJECT)
        self.create_timer(CHECK_PERIOD_S, self.on_check)
        self.ticks = TickAssembler(('attitude', 'joint'))
        self.last_tick_ns = -1
        self.sequence = 0
        self.last_cmd: tuple | None = None
        self.last_state_pub: tuple | None = None
        self.hop_future: Future | None = None
        self.goal_handle = None
        self.last_estimate: AttitudeEstimate | None = None
        self.last_state_ns = -STATE_PERIOD_NS

    # ---------------------------------------------------------------- inputs
    def on_temperature(self, msg: Temperature) -> None:
        self.core.temperature(to_ns(msg.header.stamp), kelvin(msg.temperature))

    def on_attitude(self, msg: AttitudeEstimate) -> None:
        self._add('attitude', msg)

    def on_joint(self, msg: JointState) -> None:
        self._add('joint', msg)

    def _add(self, channel: str, msg) -> None:
        for tick in self.ticks.add(channel, to_ns(msg.header.stamp), msg):
            self._tick(tick)

    def _tick(self, tick: Tick) -> None:
        est, joint = tick.inputs.get('attitude'), tick.inputs.get('joint')
        x = Inputs(stamp_ns=tick.stamp_ns)
        if est is not None:
            self.last_estimate = est
            x.attitude_rad, x.rate_radps, x.phase = est.attitude_rad, est.rate_radps, Phase(est.phase)
            x.time_to_landing_s, x.time_since_liftoff_s = est.time_to_landing_s, est.time_since_liftoff_s
            x.liftoff_v = (est.liftoff_vx_mps, est.liftoff_vz_mps)
        if joint is not None and joint.position:
            x.hinge_rad = joint.position[0]
        self.last_tick_ns = tick.stamp_ns
        self._emit(self.core.tick(x), tick.stamp_ns)

    def on_check(self) -> None:
        now = self.get_clock().now().nanoseconds
        out = self.core.check(now)
        # commands belong to ticks; only when the ticks have stopped (a dead estimator) does the
        # timer keep commanding, so that SAFE still closes the lid
        self._emit(out, now, publish_command=now - self.last_tick_ns > TICKS_STOPPED_NS)

    # ---------------------------------------------------------------- outputs
    def _emit(self, out: Output, stamp_ns: int, publish_command: bool = True) -> None:
        for ev in out.events:
            self.health.event(ev)
        if publish_command:
            c = out.command
            key = (c.mode, c.target, c.max_torque_nm, c.max_rate_radps)
            if key != self.last_cmd:
                self.sequence += 1
                self.last_cmd = key
            msg = DeploymentCommand(mode=int(c.mode), target=c.target, max_torque_nm=c.max_torque_nm,
                                    max_rate_radps=c.max_rate_radps, sequence=self.sequence)
            msg.header.stamp = to_stamp(stamp_ns)
            self.cmd_pub.publish(msg)
        law, cfg = self.core.law, self.core.cfg
        state_key = (out.state, out.reason, law.theta_th1_rad, law.theta_th2_rad)
        if state_key != self.last_state_pub or stamp_ns - self.last_state_ns >= STATE_PERIOD_NS:
            self.last_state_pub = state_key
            self.last_state_ns = stamp_ns
            st = ControllerState(state=int(out.state), theta_th1_rad=float(law.theta_th1_rad),
                                 theta_th2_rad=float(law.theta_th2_rad), hysteresis_rad=float(law.hysteresis_rad),
                                 temp_max_k=cfg.temp_max_k, temp_min_k=cfg.temp_min_k,
                                 hinge_target_rad=out.command.target if out.command.mode == MotorMode.POSITION
                                 else math.nan, hops_completed=self.core.hops_completed, reason=out.reason)
            st.header.stamp = to_stamp(stamp_ns)
            self.state_pub.publish(st)
        self.health.values = {'state': ControllerStateId(out.state).name}
        if self.goal_handle is not None and self.core.hopping():
            est = self.last_estimate
            fb = Hop.Feedback(controller_state=int(out.state),
                              time_since_liftoff_s=est.time_since_liftoff_s if est else math.nan,
                              attitude_rad=est.attitude_rad if est else math.nan)
            self.goal_handle.publish_feedback(fb)
        if out.hop_done is not None and self.hop_future is not None and not self.hop_future.done():
            self.hop_future.set_result(out.hop_done)

    # ---------------------------------------------------------------- hop action
    def on_goal(self, goal: Hop.Goal) -> GoalResponse:
        values = dict(mode=goal.mode, torque_nm=goal.torque_nm, target_speed_mps=goal.target_speed_mps)
        ok, reason = self.core.request_hop(goal.mode, goal.torque_nm, goal.target_speed_mps)
        if not ok:
            self.health.event(CoreEvent.of(Severity.WARNING_LO, EventCode.HOP_GOAL_REJECTED,
                                           f'hop goal rejected: {reason}', **values))
            return GoalResponse.REJECT
        self.health.event(CoreEvent.of(Severity.COMMAND, EventCode.HOP_GOAL_ACCEPTED,
                                       f'hop goal accepted: mode {goal.mode}, torque {goal.torque_nm:g} N m, '
                                       f'speed {goal.target_speed_mps:g} m/s', **values))
        self.hop_future = Future()
        return GoalResponse.ACCEPT

    async def execute_hop(self, goal_handle) -> Hop.Result:
        self.goal_handle = goal_handle
        outcome: HopOutcome = await self.hop_future
        self.goal_handle = None
        result = Hop.Result(success=outcome.success, flight_time_s=outcome.flight_time_s,
                            liftoff_speed_mps=outcome.liftoff_speed_mps, landing_x_m=outcome.landing_x_m,
                            landing_z_m=0.0, reason=outcome.reason)
        if outcome.success:
            goal_handle.succeed()
        else:
            goal_handle.abort()
        return result

    # ---------------------------------------------------------------- command service
    def on_command(self, request: Command.Request, response: Command.Response) -> Command.Response:
        args = list(request.args)
        status, message = self.core.service(request.opcode, args)
        response.status, response.message = int(status), message
        values = {'opcode': request.opcode, 'status': int(status), **{f'arg{i}': a for i, a in enumerate(args)}}
        self.health.event(CoreEvent.of(Severity.COMMAND, EventCode.COMMAND_RECEIVED,
                                       f'command {request.opcode} {args}: status {int(status)}, {message}', **values))
        now = self.get_clock().now().nanoseconds
        self._emit(self.core.check(now), now, publish_command=False)   # the next tick commands
        return response


def main(args=None) -> int:
    return run_node(ThermalControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

"""thermal_controller node: the state machine of the paper's Fig. 2 (core: deprover_control.controller).

Inputs: /attitude (estimate), /joint_states (encoder), /temperature. Per control tick (the
estimate and encoder sample of the same stamp) it publishes one /deployment_cmd stamped with
that tick. A 10 Hz sim-time timer checks for stale inputs (it keeps commanding SAFE when the
ticks stop coming). Serves the Hop action (/hop) and the command service (/controller/command).
"""
from __future__ import annotations

import math

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.node import Node
from rclpy.task import Future
from sensor_msgs.msg import JointState, Temperature

from deprover_control import controller as ctl
from deprover_control.nodes.common import (COMMAND_QOS, STATE_QOS, Health, ParameterError, param, run_node,
                                           sensor_qos, to_ns, to_stamp)
from deprover_control.thermal_law import LawConfig
from deprover_control.ticks import TickAssembler
from deprover_msgs.action import Hop
from deprover_msgs.msg import AttitudeEstimate, ControllerState, DeploymentCommand, Event
from deprover_msgs.srv import Command

ZERO_C = 273.15


class ThermalControllerNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('thermal_controller', **kwargs)
        th1 = math.radians(param(self, 'theta_th1_deg', 73.16, 0.0, 180.0, lo_open=True, hi_open=True))
        th2 = math.radians(param(self, 'theta_th2_deg', 288.45, 180.0, 360.0, lo_open=True, hi_open=True))
        t_min = param(self, 'temp_min_c', -30.0, -273.15, None, lo_open=True) + ZERO_C
        try:
            law = LawConfig(th1, th2, hysteresis_rad=math.radians(param(self, 'hysteresis_deg', 3.0, 0.0, 89.0)),
                            cold_guard_k=t_min + param(self, 'cold_guard_margin_c', 10.0, 0.0, 100.0),
                            cold_release_k=t_min + param(self, 'cold_release_margin_c', 15.0, 0.0, 100.0))
            self.core = ctl.ThermalControllerCore(ctl.ControllerConfig(
                law=law, temp_min_k=t_min,
                temp_max_k=param(self, 'temp_max_c', 60.0, -273.15, None, lo_open=True) + ZERO_C,
                safe_temp_max_k=param(self, 'safe_temp_max_c', 75.0, -273.15, None, lo_open=True) + ZERO_C,
                safe_temp_min_k=param(self, 'safe_temp_min_c', -35.0, -273.15, None, lo_open=True) + ZERO_C,
                attitude_stale_s=param(self, 'attitude_stale_s', 0.5, 0.0, None, lo_open=True),
                temperature_stale_s=param(self, 'temperature_stale_s', 5.0, 0.0, None, lo_open=True),
                max_hop_torque_nm=param(self, 'max_hop_torque_nm', 0.1, 0.0, None, lo_open=True),
                speed_per_sqrt_torque=param(self, 'speed_per_sqrt_torque', 0.724, 0.0, None, lo_open=True),
                escape_velocity_mps=param(self, 'escape_velocity_mps', 0.313, 0.0, None, lo_open=True),
                close_margin_s=param(self, 'close_margin_s', 8.0, 0.0, None, lo_open=True),
                settle_s=param(self, 'settle_s', 3.0, 0.0, None, lo_open=True),
                max_push_s=param(self, 'max_push_s', 30.0, 0.0, None, lo_open=True),
                lid_torque_nm=param(self, 'lid_torque_nm', 5e-3, 0.0, None, lo_open=True),
                lid_rate_radps=param(self, 'lid_rate_radps', 1.0, 0.0, None, lo_open=True),
                passive=param(self, 'passive', False)))
        except ValueError as err:
            raise ParameterError(str(err)) from err
        reliable = param(self, 'reliable_sensors', True)
        self.health = Health(self)
        # events carry the stamp of the last control tick processed, so a replay of the bag
        # knows exactly between which ticks a goal or command arrived
        self.health.stamp_fn = lambda: max(0, self.last_tick_ns)
        self.cmd_pub = self.create_publisher(DeploymentCommand, '/deployment_cmd', COMMAND_QOS)
        self.state_pub = self.create_publisher(ControllerState, '/controller/state', STATE_QOS)
        self.create_subscription(AttitudeEstimate, '/attitude', self.on_attitude, STATE_QOS)
        self.create_subscription(JointState, '/joint_states', self.on_joint, sensor_qos(reliable))
        self.create_subscription(Temperature, '/temperature', self.on_temperature, sensor_qos(reliable))
        self.create_service(Command, '/controller/command', self.on_command)
        self.action = ActionServer(self, Hop, '/hop', execute_callback=self.execute_hop,
                                   goal_callback=self.on_goal, cancel_callback=lambda gh: CancelResponse.REJECT)
        self.create_timer(0.1, self.on_check)
        self.ticks = TickAssembler(('attitude', 'joint'))
        self.phase = ctl.ON_GROUND
        self.last_tick_ns = -1
        self.sequence = 0
        self.last_cmd: tuple | None = None
        self.last_state_pub: tuple | None = None
        self.hop_future: Future | None = None
        self.goal_handle = None
        self.last_estimate: AttitudeEstimate | None = None
        self.state_period_ns = 1_000_000_000
        self.last_state_ns = -self.state_period_ns

    # ---------------------------------------------------------------- inputs
    def on_temperature(self, msg: Temperature) -> None:
        self.core.temperature(to_ns(msg.header.stamp), msg.temperature + ZERO_C)

    def on_attitude(self, msg: AttitudeEstimate) -> None:
        self._add('attitude', msg)

    def on_joint(self, msg: JointState) -> None:
        self._add('joint', msg)

    def _add(self, channel: str, msg) -> None:
        for tick in self.ticks.add(channel, to_ns(msg.header.stamp), msg):
            self._tick(tick)

    def _tick(self, tick) -> None:
        est, joint = tick.inputs.get('attitude'), tick.inputs.get('joint')
        x = ctl.Inputs(stamp_ns=tick.stamp_ns)
        if est is not None:
            self.last_estimate = est
            x.attitude_rad, x.rate_radps, x.phase = est.attitude_rad, est.rate_radps, est.phase
            x.time_to_landing_s, x.time_since_liftoff_s = est.time_to_landing_s, est.time_since_liftoff_s
            x.liftoff_v = (est.liftoff_vx_mps, est.liftoff_vz_mps)
            x.liftoff_event = self.phase == ctl.ON_GROUND and est.phase == ctl.IN_FLIGHT
            x.touchdown_event = self.phase == ctl.IN_FLIGHT and est.phase == ctl.ON_GROUND
            self.phase = est.phase
        if joint is not None and joint.position:
            x.hinge_rad = joint.position[0]
        self.last_tick_ns = tick.stamp_ns
        self._emit(self.core.tick(x), tick.stamp_ns)

    def on_check(self) -> None:
        now = self.get_clock().now().nanoseconds
        out = self.core.check(now)
        # commands belong to ticks; only when the ticks have stopped (a dead estimator) does the
        # timer keep commanding, so that SAFE still closes the lid
        stale_ticks = now - self.last_tick_ns > 200_000_000
        self._emit(out, now, publish_command=stale_ticks)

    # ---------------------------------------------------------------- outputs
    def _emit(self, out: ctl.Output, stamp_ns: int, publish_command: bool = True) -> None:
        for severity, text in out.events:
            self.health.event(severity, text)
        if publish_command:
            c = out.command
            key = (c.mode, c.target, c.max_torque_nm, c.max_rate_radps)
            if key != self.last_cmd:
                self.sequence += 1
                self.last_cmd = key
            msg = DeploymentCommand(mode=c.mode, target=c.target, max_torque_nm=c.max_torque_nm,
                                    max_rate_radps=c.max_rate_radps, sequence=self.sequence)
            msg.header.stamp = to_stamp(stamp_ns)
            self.cmd_pub.publish(msg)
        state_key = (out.state, out.reason, self.core.law.theta_th1_rad, self.core.law.theta_th2_rad)
        if state_key != self.last_state_pub or stamp_ns - self.last_state_ns >= self.state_period_ns:
            self.last_state_pub = state_key
            self.last_state_ns = stamp_ns
            law = self.core.law
            st = ControllerState(state=out.state, theta_th1_rad=float(law.theta_th1_rad),
                                 theta_th2_rad=float(law.theta_th2_rad), hysteresis_rad=float(law.hysteresis_rad),
                                 temp_max_k=self.core.cfg.temp_max_k, temp_min_k=self.core.cfg.temp_min_k,
                                 hinge_target_rad=out.command.target if out.command.mode == 0 else math.nan,
                                 hops_completed=self.core.hops_completed, reason=out.reason)
            st.header.stamp = to_stamp(stamp_ns)
            self.state_pub.publish(st)
        self.health.values = {'state': ctl.STATE_NAMES[out.state]}
        if self.goal_handle is not None and self.core.hopping():
            est = self.last_estimate
            fb = Hop.Feedback(controller_state=out.state,
                              time_since_liftoff_s=est.time_since_liftoff_s if est else math.nan,
                              attitude_rad=est.attitude_rad if est else math.nan)
            self.goal_handle.publish_feedback(fb)
        if out.hop_done is not None and self.hop_future is not None and not self.hop_future.done():
            self.hop_future.set_result(out.hop_done)

    # ---------------------------------------------------------------- hop action
    def on_goal(self, goal: Hop.Goal) -> GoalResponse:
        ok, reason = self.core.request_hop(goal.mode, goal.torque_nm, goal.target_speed_mps, self.phase)
        if not ok:
            self.health.event(Event.WARNING_LO, f'hop goal rejected: {reason}')
            return GoalResponse.REJECT
        self.health.event(Event.COMMAND, f'hop goal accepted: mode {goal.mode}, torque {goal.torque_nm:g} N m, '
                                         f'speed {goal.target_speed_mps:g} m/s')
        self.hop_future = Future()
        return GoalResponse.ACCEPT

    async def execute_hop(self, goal_handle) -> Hop.Result:
        self.goal_handle = goal_handle
        outcome: ctl.HopOutcome = await self.hop_future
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
        status, message = self.core.service(request.opcode, list(request.args))
        response.status, response.message = status, message
        self.health.event(Event.COMMAND, f'command {request.opcode} {list(request.args)}: status {status}, {message}')
        now = self.get_clock().now().nanoseconds
        self._emit(self.core.check(now), now, publish_command=False)   # the next tick commands
        return response


def main(args=None) -> int:
    return run_node(ThermalControllerNode, args)


if __name__ == '__main__':
    raise SystemExit(main())

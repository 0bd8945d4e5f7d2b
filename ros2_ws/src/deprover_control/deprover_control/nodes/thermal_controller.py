"""thermal_controller node: the state machine of the paper's Fig. 2 (core: deprover_control.controller).

Inputs: /attitude (estimate), /joint_states (encoder), /temperature. Per control tick (the
estimate and encoder sample of the same stamp, and the temperature sample when one is due) it
publishes one /deployment_cmd stamped with that tick, carrying the control period to the next
tick. A tick whose inputs have not all come within `lockstep_timeout_s` of wall time is a
fault: a LOCKSTEP_TIMEOUT event naming the missing topic, then the tick runs without it (no
attitude: the lid is held closed; stale for long: SAFE). A 10 Hz sim-time timer checks for
stale inputs when ticks stop coming in real-time mode. Serves the Hop action (/hop: goals queue
and start at ticks) and the command service (/controller/command).
Parameters: `ControllerConfig`, `RoverDescription` and `ControllerNodeSettings`.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import JointState, Temperature

from deprover_control.controller import (ControllerConfig, HopGoal, HopOutcome, Inputs, Output,
                                         ThermalControllerCore)
from deprover_control.enums import (ControllerStateId, EventCode, HopMode, HopStart, MotorMode, Phase, RestingAttitude,
                                    Severity)
from deprover_control.events import CoreEvent, lockstep_timeout
from deprover_control.nodes.common import (COMMAND_QOS, HOP_RESULT_QOS, STATE_QOS, Health, declare, publisher_qos,
                                           reject_unknown_parameters, run_node, sensor_qos, set_stamp, to_ns, to_stamp)
from deprover_control.nodes.intra import DeproverNode
from deprover_control.params import spec
from deprover_control.rover import RoverDescription
from deprover_control.traverse import TraverseConfig
from deprover_control.ticks import Tick, TickAssembler, sample_due
from deprover_control.units import NS_PER_S, kelvin, seconds_to_ns
from deprover_msgs.action import Hop
from deprover_msgs.msg import AttitudeEstimate, ControllerState, DeploymentCommand
from deprover_msgs.srv import Command

CHECK_PERIOD_S = 0.1               # stale-input check on sim time
DEADLINE_POLL_S = 0.02             # wall-clock period of the lockstep-timeout check
STATE_PERIOD_NS = NS_PER_S         # /controller/state at least this often (and on change), at ticks
FEEDBACK_PERIOD_NS = NS_PER_S      # Hop feedback at least this often (and on a state change), at ticks
TICKS_STOPPED_NS = 200_000_000     # no tick for this long: the timer commands (SAFE still closes)
CHANNEL_TOPICS = {'attitude': '/attitude', 'joint': '/joint_states', 'temp': '/temperature'}
CHANNEL_STALE = {'attitude': 'attitude estimate stale', 'joint': 'encoder stale', 'temp': 'temperature stale'}
# the subject of the core's fault events: the topic that shows the fault (a stalled hinge: the
# encoder, whose publisher stands for the hinge's hardware)
EVENT_SUBJECTS = {EventCode.HINGE_STALL: CHANNEL_TOPICS['joint']}

PHASES, RESTING_ATTITUDES = frozenset(Phase), frozenset(RestingAttitude)   # the valid values, per tick


@dataclass(frozen=True)
class ControllerNodeSettings:
    reliable_sensors: bool = spec(True, 'sensor topics reliable (lockstep: every tick must arrive)')
    lockstep_timeout_s: float = spec(4.0, "wall time to wait for a tick's inputs before it is a fault", 's',
                                     lo=0.01, hi=600.0)
    inject_drop_command_tick: int = spec(-1, 'fault injection: the N-th /deployment_cmd (counted from 0; one a tick) '
                                             'is never published (-1: never)', lo=-1)


class ThermalControllerNode(DeproverNode):
    # the config classes whose parameters it declares (also listed by --help)
    PARAMETERS = (ControllerConfig, RoverDescription, TraverseConfig, ControllerNodeSettings)

    def __init__(self, **kwargs) -> None:
        super().__init__('thermal_controller', **kwargs)
        reject_unknown_parameters(self, *self.PARAMETERS)
        rover = declare(self, RoverDescription)
        traverse = declare(self, TraverseConfig)
        self.core = ThermalControllerCore(declare(self, ControllerConfig, rover=rover, traverse=traverse))
        settings = declare(self, ControllerNodeSettings)
        self.health = Health(self)
        self.state_id = ControllerStateId.CLOSED
        self.health.values_fn = lambda: {'state': ControllerStateId(self.state_id).name}
        # events carry the stamp of the last control tick processed, so a replay of the bag
        # knows exactly between which ticks a goal or command arrived
        self.health.stamp_fn = lambda: max(0, self.last_tick_ns)
        self.cmd_pub = self.create_publisher(DeploymentCommand, '/deployment_cmd', publisher_qos(COMMAND_QOS))
        self._cmd = DeploymentCommand()
        self.commands_sent = 0
        self.drop_command_tick = settings.inject_drop_command_tick
        self.state_pub = self.create_publisher(ControllerState, '/controller/state', publisher_qos(STATE_QOS))
        self.create_subscription(AttitudeEstimate, '/attitude', self.on_attitude, STATE_QOS)
        self.create_subscription(JointState, '/joint_states', self.on_joint, sensor_qos(settings.reliable_sensors))
        self.create_subscription(Temperature, '/temperature', self.on_temperature, sensor_qos(settings.reliable_sensors))
        self.create_service(Command, '/controller/command', self.on_command)
        self.action = ActionServer(self, Hop, '/hop', execute_callback=self.execute_hop, goal_callback=self.on_goal,
                                   handle_accepted_callback=self.on_accepted,
                                   cancel_callback=lambda gh: CancelResponse.REJECT,
                                   result_service_qos_profile=HOP_RESULT_QOS)
        self.create_timer(CHECK_PERIOD_S, self.on_check)
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(DEADLINE_POLL_S, self.on_deadline, clock=self.wall)
        self.timeout_s = settings.lockstep_timeout_s
        temp_period_ns = rover.temperature_period_ns
        self.ticks = TickAssembler(('attitude', 'joint'), extra_required=lambda s: (
            ('temp',) if sample_due(self.last_tick_ns if self.last_tick_ns >= 0 else None, s, temp_period_ns) else ()))
        self.last_tick_ns = -1
        self.sequence = 0
        self.last_cmd: tuple | None = None
        self.last_state_pub: tuple | None = None
        self.handles: dict[bytes, object] = {}        # goal id -> its goal handle (queued or flying)
        self.outcomes: dict[bytes, HopOutcome] = {}   # goal id -> its outcome, until executed
        self.last_estimate: AttitudeEstimate | None = None
        self.last_feedback: tuple | None = None       # (goal, state) of the last Hop feedback
        self.last_feedback_ns = 0
        self.last_state_ns = -STATE_PERIOD_NS
        self.timeouts = 0
        self._emit(self.core.check(0), 0, publish_command=False)    # the initial state, latched

    # ---------------------------------------------------------------- inputs
    def on_temperature(self, msg: Temperature) -> None:
        self._add('temp', msg)

    def on_attitude(self, msg: AttitudeEstimate) -> None:
        self._add('attitude', msg)

    def on_joint(self, msg: JointState) -> None:
        self._add('joint', msg)

    def _add(self, channel: str, msg) -> None:
        for tick in self.ticks.add(channel, to_ns(msg.header.stamp), msg, time.monotonic()):
            self._tick(tick)

    def on_deadline(self) -> None:
        for tick in self.ticks.expire(time.monotonic(), self.timeout_s):
            self.last_tick_ns = max(self.last_tick_ns, tick.stamp_ns)
            for channel in tick.missing:
                self.timeouts += 1
                self.health.event(lockstep_timeout(CHANNEL_TOPICS[channel], tick.stamp_ns, self.timeout_s))
                self.core.input_lost(CHANNEL_STALE[channel], CHANNEL_TOPICS[channel])
            self._tick(tick)

    def _tick(self, tick: Tick) -> None:
        est, joint, temp = tick.inputs.get('attitude'), tick.inputs.get('joint'), tick.inputs.get('temp')
        if temp is not None:
            self.core.temperature(to_ns(temp.header.stamp), kelvin(temp.temperature))
        x = Inputs(stamp_ns=tick.stamp_ns)
        if est is not None:
            self.last_estimate = est
            phase = Phase(est.phase) if est.phase in PHASES else None     # a bad value is no phase
            x.attitude_rad, x.rate_radps, x.phase = est.attitude_rad, est.rate_radps, phase
            x.time_to_landing_s, x.time_since_liftoff_s = est.time_to_landing_s, est.time_since_liftoff_s
            x.liftoff_v = (est.liftoff_vx_mps, est.liftoff_vz_mps)
            x.resting = (RestingAttitude(est.resting_attitude) if est.resting_attitude in RESTING_ATTITUDES
                         else RestingAttitude.UNKNOWN)
            x.resting_confidence = est.resting_confidence
            x.position_x_m = est.position_x_m
        if joint is not None and joint.position:
            x.hinge_rad = joint.position[0]
            x.hinge_rate_radps = joint.velocity[0] if joint.velocity else None
        self.last_tick_ns = tick.stamp_ns
        self._emit(self.core.tick(x), tick.stamp_ns)

    def on_check(self) -> None:
        """Stale inputs when ticks have stopped coming (real-time mode): only a fault acts."""
        now = self.get_clock().now().nanoseconds
        out = self.core.check(now)
        if out.events:
            # commands belong to ticks; only when the ticks have stopped does the timer command,
            # so that SAFE still closes the lid
            self._emit(out, now, publish_command=now - self.last_tick_ns > TICKS_STOPPED_NS)

    # ---------------------------------------------------------------- outputs
    def _emit(self, out: Output, stamp_ns: int, publish_command: bool = True) -> None:
        for ev in out.events:
            self.health.event(replace(ev, subject=EVENT_SUBJECTS.get(ev.code, ev.subject)))
        if publish_command:
            c = out.command
            key = (c.mode, c.target, c.max_torque_nm, c.max_rate_radps)
            if key != self.last_cmd:
                self.sequence += 1
                self.last_cmd = key
            msg = self.outgoing(self._cmd)   # refilled, or new when composed
            msg.mode, msg.target, msg.max_torque_nm = int(c.mode), c.target, c.max_torque_nm
            msg.max_rate_radps, msg.sequence, msg.control_period_ns = c.max_rate_radps, self.sequence, int(out.period_ns)
            set_stamp(msg.header.stamp, stamp_ns)
            self.commands_sent += 1
            if self.commands_sent - 1 != self.drop_command_tick:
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
        self.state_id = out.state
        handle = self.handles.get(self.core.active)
        feedback_key = (self.core.active, out.state)
        if handle is not None and self.core.hopping() and (
                feedback_key != self.last_feedback or stamp_ns - self.last_feedback_ns >= FEEDBACK_PERIOD_NS):
            self.last_feedback, self.last_feedback_ns = feedback_key, stamp_ns
            est = self.last_estimate
            handle.publish_feedback(Hop.Feedback(controller_state=int(out.state),
                                                 time_since_liftoff_s=est.time_since_liftoff_s if est else math.nan,
                                                 attitude_rad=est.attitude_rad if est else math.nan))
        if out.hop_finished is not None and out.hop_done is not None:
            self._resolve(out.hop_finished, out.hop_done)
        for key in out.aborted:
            self._resolve(key, HopOutcome(False, math.nan, math.nan, self.core.position_x, f'aborted: {out.reason}'))

    def _resolve(self, key: bytes, outcome: HopOutcome) -> None:
        """The goal's outcome is known: execute it now (the result goes out at once)."""
        handle = self.handles.pop(key, None)
        if handle is not None:
            self.outcomes[key] = outcome
            handle.execute()

    # ---------------------------------------------------------------- hop action
    def _after_tick_s(self) -> float:
        """When a goal or command came: after the tick of this stamp (-1: before the first) [s]."""
        return self.last_tick_ns / NS_PER_S if self.last_tick_ns >= 0 else -1.0

    def _goal_values(self, goal: Hop.Goal) -> dict:
        return dict(mode=goal.mode, torque_nm=goal.torque_nm, target_speed_mps=goal.target_speed_mps,
                    start=goal.start, start_time_s=goal.start_time_s, target_x_m=goal.target_x_m,
                    after_tick_s=self._after_tick_s())

    def on_goal(self, goal: Hop.Goal) -> GoalResponse:
        torque, reason = self.core.check_hop(goal.mode, goal.torque_nm, goal.target_speed_mps, goal.start,
                                             goal.start_time_s, goal.target_x_m)
        if torque is None:
            self.health.event(CoreEvent.of(Severity.WARNING_LO, EventCode.HOP_GOAL_REJECTED,
                                           f'hop goal rejected: {reason}', **self._goal_values(goal)))
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def on_accepted(self, goal_handle) -> None:
        """Queue the accepted goal (in the order accepted); it is executed when it ends."""
        goal = goal_handle.request
        key = bytes(goal_handle.goal_id.uuid)
        torque, _ = self.core.check_hop(goal.mode, goal.torque_nm, goal.target_speed_mps, goal.start,
                                        goal.start_time_s, goal.target_x_m)
        start = HopStart(goal.start)
        self.health.event(CoreEvent.of(Severity.COMMAND, EventCode.HOP_GOAL_ACCEPTED,
                                       f'hop goal accepted: mode {goal.mode}, torque {goal.torque_nm:g} N m, '
                                       f'speed {goal.target_speed_mps:g} m/s, start {start.name}'
                                       + (f' at {goal.start_time_s:g} s' if start == HopStart.AT_TIME else ''),
                                       **self._goal_values(goal)))
        self.handles[key] = goal_handle
        self.core.enqueue_hop(HopGoal(key, torque, start, seconds_to_ns(goal.start_time_s),
                                      goal.target_x_m if goal.mode == HopMode.TRAVERSE else math.nan))

    def execute_hop(self, goal_handle) -> Hop.Result:
        """Runs once the outcome is known (`_resolve`): a goal stays ACCEPTED while it is queued
        and while it flies (its feedback tells the phase), then goes EXECUTING -> SUCCEEDED or
        ABORTED in one callback. (A coroutine awaiting the outcome would be resumed by rclpy's
        executors on every spin, busy-waiting for the whole hop.)"""
        outcome = self.outcomes.pop(bytes(goal_handle.goal_id.uuid))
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
        values = {'opcode': request.opcode, 'status': int(status), 'after_tick_s': self._after_tick_s(),
                  **{f'arg{i}': a for i, a in enumerate(args)}}
        self.health.event(CoreEvent.of(Severity.COMMAND, EventCode.COMMAND_RECEIVED,
                                       f'command {request.opcode} {args}: status {int(status)}, {message}', **values))
        now = self.get_clock().now().nanoseconds
        self._emit(self.core.check(now), now, publish_command=False)   # the next tick commands
        return response


def main(args=None) -> int:
    return run_node(ThermalControllerNode, args, usage=__doc__, parameters=ThermalControllerNode.PARAMETERS)


if __name__ == '__main__':
    raise SystemExit(main())

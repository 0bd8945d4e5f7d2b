"""Replay a recorded mission through a fresh attitude_estimator and thermal_controller.

The recorded sensor topics are fed, in stamp order and with the lockstep rules of the live
system, into freshly constructed estimator and controller *nodes* (their real callbacks, with
their shipped parameters plus any overrides, in a private ROS context that is never spun; the
publishers are captured). Hop goals and commands are re-applied between the same ticks as in
the run (the controller stamps its events with the last tick it processed). The outputs are
compared tick by tick with the recorded /attitude and /deployment_cmd: a regression check of
the onboard software against a recorded run. Goals and commands are read from the events'
codes and named values (never from their text).
"""
from __future__ import annotations

import math
import os
from types import SimpleNamespace
from collections import defaultdict
from pathlib import Path

from deprover_control.enums import EventCode
from deprover_control.units import NS_PER_S
from deprover_sim.recording.bag import BagError
from deprover_sim.recording.reader import read_bag

REPLAYED = ('/imu', '/contact_switches', '/joint_states', '/sun_sensor', '/temperature', '/attitude',
            '/deployment_cmd', '/events')


def _stamp(msg) -> int:
    return int(msg.header.stamp.sec) * NS_PER_S + int(msg.header.stamp.nanosec)


def _read(path: Path) -> dict[str, list]:
    got = read_bag(path, REPLAYED, count_only=())
    return {t: got.of(t) for t in REPLAYED}


class _ReplayedGoal:
    """Stands in for an action goal handle: the replayed controller queues and flies the goal;
    nobody listens to its feedback or result."""

    def __init__(self, goal, index: int) -> None:
        self.request = goal
        self.goal_id = SimpleNamespace(uuid=index.to_bytes(16, 'big'))

    def execute(self) -> None:
        pass

    def publish_feedback(self, feedback) -> None:
        pass


def recorded_actions(events: list) -> list[tuple[int, str, tuple]]:
    """(after, 'goal' | 'command', arguments) of the controller's accepted hop goals and received
    commands, in order, from the events' codes and values. `after` is the stamp of the last tick
    the controller had processed when it came (-1: before the first tick) [ns]: it takes effect
    before the next tick. Events without `after_tick_s` (older bags) use their own stamp."""
    actions = []
    for e in events:
        if e.source != 'thermal_controller':
            continue
        values = dict(zip(e.value_names, e.values))
        after = values.get('after_tick_s')
        after_ns = _stamp(e) if after is None else (-1 if after < 0 else int(round(after * NS_PER_S)))
        if e.code == EventCode.HOP_GOAL_ACCEPTED:
            actions.append((after_ns, 'goal', (int(values['mode']), values['torque_nm'], values['target_speed_mps'],
                                               int(values.get('start', 0)), values.get('start_time_s', 0.0),
                                               values.get('target_x_m', 0.0))))
        elif e.code == EventCode.COMMAND_RECEIVED:
            args = [values[f'arg{i}'] for i in range(len(values)) if f'arg{i}' in values]
            actions.append((after_ns, 'command', (int(values['opcode']), args)))
    actions.sort(key=lambda a: a[0])
    return actions


def recorded_parameters(bag: Path) -> dict[str, dict]:
    """The parameters each node ran with: the mission's params.yaml beside the bag (written by
    the orchestrator), or nothing (a bag recorded by hand: the shipped defaults)."""
    import yaml
    path = Path(bag).parent / 'params.yaml'
    if not path.is_file():
        return {}
    doc = yaml.safe_load(path.read_text()) or {}
    return {name: dict((section or {}).get('ros__parameters') or {}) for name, section in doc.items()}


def replay(path: Path, controller_overrides: dict | None = None, estimator_overrides: dict | None = None) -> dict:
    """Re-run the bag's sensor data through fresh onboard nodes (with the parameters the run
    used, plus the overrides); report where they differ."""
    import rclpy
    from rclpy.action import GoalResponse
    from rclpy.context import Context

    from deprover_msgs.action import Hop
    from deprover_sim.system.domain import DomainLease
    from deprover_sim.system.graph import make_node

    data = _read(Path(path))
    if not data['/imu']:
        raise BagError(f'{path}: no /imu messages to replay')
    by_stamp: dict[int, dict] = defaultdict(dict)
    for topic, key in (('/imu', 'imu'), ('/contact_switches', 'contact'), ('/joint_states', 'joint'),
                       ('/sun_sensor', 'sun')):
        for m in data[topic]:
            by_stamp[_stamp(m)][key] = m
    temps = sorted(data['/temperature'], key=_stamp)
    actions = recorded_actions(data['/events'])

    from rclpy.serialization import deserialize_message, serialize_message
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    lease = DomainLease()
    context = Context()
    rclpy.init(args=[], context=context, domain_id=lease.domain_id)
    est = ctl = None
    try:
        ran = recorded_parameters(Path(path))
        est = make_node(context, 'attitude_estimator', **{**ran.get('attitude_estimator', {}),
                                                          **(estimator_overrides or {})})
        ctl = make_node(context, 'thermal_controller', **{**ran.get('thermal_controller', {}),
                                                          **(controller_overrides or {})})
        estimates, commands = {}, {}

        def delivered(m):
            """What a subscriber receives: a copy through the wire format (the nodes refill one
            message object per tick)."""
            return deserialize_message(serialize_message(m), type(m))

        def on_estimate(m) -> None:
            m = delivered(m)
            estimates[_stamp(m)] = m
            ctl._add('attitude', m)
        est.pub.publish = on_estimate
        ctl.cmd_pub.publish = lambda m: commands.__setitem__(_stamp(m), delivered(m))
        ctl.state_pub.publish = lambda m: None
        for node in (est, ctl):
            node.health.events.publish = lambda m: None
            node.health.diag.publish = lambda m: None
        i_temp = i_act = 0
        incomplete = 0
        for stamp in sorted(by_stamp):
            tick = by_stamp[stamp]
            if not {'imu', 'contact', 'joint'} <= set(tick):   # the recorder missed a sample
                incomplete += 1
                continue
            # goals and commands that came after the previous tick take effect before this one
            while i_act < len(actions) and actions[i_act][0] < stamp:
                _, kind, args = actions[i_act]
                if kind == 'goal':
                    goal = Hop.Goal(mode=args[0], torque_nm=args[1], target_speed_mps=args[2], start=args[3],
                                    start_time_s=args[4], target_x_m=args[5])
                    if ctl.on_goal(goal) == GoalResponse.ACCEPT:
                        ctl.on_accepted(_ReplayedGoal(goal, i_act))
                else:
                    ctl.core.service(args[0], args[1])
                i_act += 1
            while i_temp < len(temps) and _stamp(temps[i_temp]) <= stamp:
                ctl.on_temperature(temps[i_temp])
                i_temp += 1
            for key in ('sun', 'imu', 'contact', 'joint'):
                if key in tick:
                    est._add(key, tick[key])
            if 'joint' in tick:
                ctl._add('joint', tick['joint'])
        report = _compare(data, estimates, commands, len(by_stamp), len(actions), controller_overrides or {})
        report['incomplete_ticks_skipped'] = incomplete
        return report
    finally:
        for node in (est, ctl):
            if node is not None:
                node.destroy_node()
        context.try_shutdown()
        lease.release()


def _compare(data, estimates, commands, ticks, actions, overrides) -> dict:
    rec_est = {_stamp(m): m for m in data['/attitude']}
    rec_cmd = {}
    for m in data['/deployment_cmd']:
        rec_cmd.setdefault(_stamp(m), m)     # the tick's command (a timer command may follow)
    att_diff, rate_diff, phase_diff = 0.0, 0.0, 0
    first = None
    for s, m in rec_est.items():
        r = estimates.get(s)
        if r is None:
            continue
        d = abs((r.attitude_rad - m.attitude_rad + math.pi) % (2 * math.pi) - math.pi)
        att_diff = max(att_diff, d)
        rate_diff = max(rate_diff, abs(r.rate_radps - m.rate_radps))
        if r.phase != m.phase:
            phase_diff += 1
    cmd_diff = 0
    for s, m in sorted(rec_cmd.items()):
        r = commands.get(s)
        if r is None:
            continue
        # the control period is part of the command (the schedule is deterministic data)
        if (r.mode != m.mode or abs(r.target - m.target) > 1e-12 or abs(r.max_torque_nm - m.max_torque_nm) > 1e-15
                or r.control_period_ns != m.control_period_ns):
            cmd_diff += 1
            if first is None:
                first = {'t_s': s / NS_PER_S,
                         'recorded': {'mode': m.mode, 'target': m.target, 'control_period_ns': m.control_period_ns},
                         'replayed': {'mode': r.mode, 'target': r.target, 'control_period_ns': r.control_period_ns}}
    compared_est = len(set(rec_est) & set(estimates))
    compared_cmd = len(set(rec_cmd) & set(commands))
    differs = att_diff > 1e-9 or rate_diff > 1e-9 or phase_diff > 0 or cmd_diff > 0
    return {'ticks': ticks, 'actions_replayed': actions, 'overrides': overrides,
            'estimates_compared': compared_est, 'commands_compared': compared_cmd,
            'max_attitude_diff_rad': att_diff, 'max_rate_diff_radps': rate_diff,
            'phase_mismatches': phase_diff, 'command_mismatches': cmd_diff,
            'first_command_mismatch': first, 'differs': differs}


def format_report(r: dict) -> str:
    verdict = 'DIFFERENT' if r['differs'] else 'IDENTICAL'
    lines = [f"replay: {r['ticks']} ticks, {r['actions_replayed']} goals/commands re-applied"
             + (f", overrides {r['overrides']}" if r['overrides'] else ''),
             f"  estimates compared   {r['estimates_compared']}: max |d attitude| {r['max_attitude_diff_rad']:.3g} rad, "
             f"max |d rate| {r['max_rate_diff_radps']:.3g} rad/s, phase mismatches {r['phase_mismatches']}",
             f"  commands compared    {r['commands_compared']}: mismatches {r['command_mismatches']}"]
    if r['first_command_mismatch']:
        f = r['first_command_mismatch']
        lines.append(f"  first mismatch at t = {f['t_s']:.2f} s: recorded {f['recorded']}, replayed {f['replayed']}")
    lines.append(f'  verdict              {verdict} to the recorded run')
    return '\n'.join(lines)

"""Replay reads hop goals and commands from the events' codes and named values, not their text."""
from __future__ import annotations

from types import SimpleNamespace

from deprover_control.enums import EventCode, Opcode
from deprover_sim.mission.replay import recorded_actions


def _event(code: EventCode, stamp_ns: int, text: str, source: str = 'thermal_controller', **values):
    stamp = SimpleNamespace(sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
    return SimpleNamespace(source=source, code=int(code), value_names=list(values), values=list(values.values()),
                           text=text, header=SimpleNamespace(stamp=stamp))


def test_goals_and_commands_come_from_codes_and_values_whatever_the_text_says():
    events = [
        _event(EventCode.COMMAND_RECEIVED, 3_020_000_000, 'reworded entirely', opcode=float(Opcode.SET_THRESHOLDS),
               status=0.0, arg0=1.2, arg1=5.0),
        _event(EventCode.HOP_GOAL_ACCEPTED, 1_500_000_000, 'no numbers here', mode=0.0, torque_nm=1e-3,
               target_speed_mps=0.0),
        _event(EventCode.HOP_GOAL_REJECTED, 1_600_000_000, 'hop goal accepted: mode 0, torque 1 N m', mode=0.0,
               torque_nm=1.0, target_speed_mps=0.0),
        _event(EventCode.HOP_GOAL_ACCEPTED, 2_000_000_000, 'from another node', source='plant', mode=0.0,
               torque_nm=2e-3, target_speed_mps=0.0),
    ]
    assert recorded_actions(events) == [
        (1_500_000_000, 'goal', (0, 1e-3, 0.0, 0, 0.0, 0.0)),   # recorded before goals had a start: NOW
        (3_020_000_000, 'command', (int(Opcode.SET_THRESHOLDS), [1.2, 5.0])),
    ]


def test_a_command_without_arguments_replays_with_none():
    events = [_event(EventCode.COMMAND_RECEIVED, 40_000_000, '', opcode=float(Opcode.SAFE), status=0.0)]
    assert recorded_actions(events) == [(40_000_000, 'command', (int(Opcode.SAFE), []))]


def test_a_scheduled_goal_replays_with_its_start():
    events = [_event(EventCode.HOP_GOAL_ACCEPTED, 0, '', mode=0.0, torque_nm=1e-3, target_speed_mps=0.0,
                     start=1.0, start_time_s=12.5)]
    assert recorded_actions(events) == [(0, 'goal', (0, 1e-3, 0.0, 1, 12.5, 0.0))]


def test_a_goal_queued_before_the_first_tick_applies_before_it():
    events = [_event(EventCode.HOP_GOAL_ACCEPTED, 0, '', mode=0.0, torque_nm=1e-3, target_speed_mps=0.0,
                     start=2.0, start_time_s=0.0, after_tick_s=-1.0),
              _event(EventCode.COMMAND_RECEIVED, 40_000_000, '', opcode=float(Opcode.NOOP), status=0.0,
                     after_tick_s=0.04)]
    assert recorded_actions(events) == [(-1, 'goal', (0, 1e-3, 0.0, 2, 0.0, 0.0)),
                                        (40_000_000, 'command', (int(Opcode.NOOP), []))]


def test_a_traverse_goal_replays_with_its_target():
    events = [_event(EventCode.HOP_GOAL_ACCEPTED, 0, '', mode=2.0, torque_nm=0.0, target_speed_mps=0.0,
                     start=2.0, start_time_s=0.0, target_x_m=-1.2, after_tick_s=-1.0)]
    assert recorded_actions(events) == [(-1, 'goal', (2, 0.0, 0.0, 2, 0.0, -1.2))]

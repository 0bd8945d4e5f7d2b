"""The console summary says when hops landed but the controller had not ended them (settled)
before the sim-time limit: the bag's "hops completed" and the orchestrator's verdict then differ;
and a goal accepted that never started still counts as commanded."""
from __future__ import annotations

from deprover_sim.mission.analysis import format_summary


def _summary(**extra) -> dict:
    hop = {'hop': 1, 'lifted_off': True, 'flight_time_s': 40.0, 'distance_m': 0.07, 'landed_closed': True,
           'speed_mps': 0.0228, 'hop_angle_deg': 3.8}
    return {'hops': [hop, {**hop, 'hop': 2}], 'hops_commanded': 2, 'hops_completed': 2, 'thermal_hops': 0,
            'distance_travelled_m': 0.9, 'sim_time_s': 200.0, 'temperature_min_c': 30.0, 'temperature_max_c': 31.0,
            'time_above_max_s': 0, 'time_below_min_s': 0, 'time_in_state_s': {'CLOSED': 200.0},
            'events_by_severity': {}, 'controller_to_motor_latency': {'samples': 0}, **extra}


def test_hops_landed_but_not_settled_before_the_limit_are_named():
    line = next(li for li in format_summary(_summary(hop_goals_finished=1)).splitlines() if li.startswith('hops'))
    assert line == ('hops completed        2 of 2 commanded (landed; 1 of 2 settled, the controller\'s end of a '
                    'hop, before the sim-time limit)')


def test_no_note_when_every_landed_hop_was_ended_or_the_count_is_unknown():
    for extra in ({'hop_goals_finished': 2}, {}, {'hop_goals_finished': None}, {'hop_goals_finished': 0, 'target_x_m': 1.0}):
        line = next(li for li in format_summary(_summary(**extra)).splitlines() if li.startswith('hops'))
        assert line == 'hops completed        2 of 2 commanded', extra


def _bag_with_an_accepted_goal(path):
    """A bag of three truth samples and the controller's HOP_GOAL_ACCEPTED: a goal queued that
    the mission ended before it started."""
    from deprover_control.enums import EventCode
    from deprover_control.nodes.cdr import encoder
    from deprover_msgs.msg import Event, RoverState
    from deprover_sim.recording.bag import BagWriter
    writer = BagWriter(path)
    for k in range(3):
        truth = RoverState(temperature_k=300.0)
        truth.header.stamp.sec = k
        writer.record('/truth/rover_state', encoder(RoverState)(truth))
    event = Event(source='thermal_controller', code=int(EventCode.HOP_GOAL_ACCEPTED), message='hop goal accepted')
    event.header.stamp.sec = 1
    writer.record('/events', encoder(Event)(event))
    writer.close()


def test_a_goal_queued_but_never_started_is_still_commanded(tmp_path):
    from deprover_sim.mission.analysis import analyze
    _bag_with_an_accepted_goal(tmp_path / 'bag')
    s = analyze(tmp_path / 'bag')
    assert (s['hops_commanded'], s['hop_goals_accepted'], s['hops_completed'], s['hops']) == (1, 1, 0, [])
    line = next(li for li in format_summary(s).splitlines() if li.startswith('hops'))
    assert line == 'hops completed        0 of 1 commanded'

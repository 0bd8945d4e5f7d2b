"""The onboard node system, all four nodes in one process (in-process executor, lockstep)."""
from __future__ import annotations

import ast
import math
import os
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from rclpy.action import ActionClient

from deprover_control.nodes.common import COMMAND_QOS, EVENT_QOS, STATE_QOS
from deprover_msgs.action import Hop
from deprover_msgs.msg import AttitudeEstimate, ControllerState, Event, MotorPwm, RoverState
from deprover_sim.hop.geometry import uniform_rover
from deprover_sim.hop.simulation import nominal_config, simulate_hop
from deprover_sim.thermal.model import ThermalParams, thresholds
from deprover_control.controller import ControllerConfig
from graph import make_graph
from ros_harness import RosHarness

REPO = Path(__file__).resolve().parents[1]
NS = 1_000_000_000


def _t(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


@dataclass
class Recorder:
    truth: list = field(default_factory=list)
    states: list = field(default_factory=list)
    events: list = field(default_factory=list)
    attitude: list = field(default_factory=list)
    pwm: list = field(default_factory=list)


def observe(harness: RosHarness) -> tuple[object, Recorder]:
    rec = Recorder()
    node = harness.node('observer')
    node.create_subscription(RoverState, '/truth/rover_state', rec.truth.append, STATE_QOS)
    node.create_subscription(ControllerState, '/controller/state', rec.states.append, STATE_QOS)
    node.create_subscription(Event, '/events', rec.events.append, EVENT_QOS)
    node.create_subscription(AttitudeEstimate, '/attitude', rec.attitude.append, STATE_QOS)
    node.create_subscription(MotorPwm, '/motor/pwm', rec.pwm.append, COMMAND_QOS)
    return node, rec


def send_hop(harness: RosHarness, node, torque_nm: float = 1e-3, speed_mps: float = 0.0, mode: int = 0):
    client = ActionClient(node, Hop, '/hop')
    harness.spin_until(client.server_is_ready, 20, 'the hop action server')
    send = client.send_goal_async(Hop.Goal(mode=mode, torque_nm=torque_nm, target_speed_mps=speed_mps))
    harness.spin_until(send.done, 20, 'the goal response')
    return send.result()


def run_hop(plant: dict | None = None, controller: dict | None = None, start_delay_s: float = 2.0):
    """One hop from the surface, the goal accepted before the first tick (deterministic)."""
    h = RosHarness()
    try:
        make_graph(h, plant={'start_delay_s': start_delay_s, **(plant or {})}, controller=controller)
        node, rec = observe(h)
        goal = send_hop(h, node)
        assert goal.accepted
        accepted_before_first_tick = not rec.truth
        result = goal.get_result_async()
        h.spin_until(result.done, 600, 'the hop result')
        h.spin_until(lambda: rec.truth and _t(rec.truth[-1]) > _t(rec.states[-1]) if rec.states else False, 5)
        return result.result().result, rec, accepted_before_first_tick
    finally:
        h.close()


FIFTY_HZ = {'multirate': False}     # every tick at 50 Hz (the schedule the 401-tick comparison counts)


@pytest.fixture(scope='module')
def nominal_hop():
    return run_hop(controller=FIFTY_HZ)


def _liftoff_index(truth) -> int:
    return next(i for i, m in enumerate(truth) if m.phase == RoverState.PHASE_IN_FLIGHT)


def test_hop_goal_lifts_off_flies_lands_and_reports(nominal_hop):
    result, rec, _ = nominal_hop
    assert result.success, result.reason
    i_lift = _liftoff_index(rec.truth)
    t_lift = _t(rec.truth[i_lift])
    i_land = next(i for i in range(i_lift, len(rec.truth)) if any(
        fz > 0 for fz in rec.truth[i].contact_fz_n) or rec.truth[i].hops_completed > 0)
    t_land = _t(rec.truth[i_land])
    # flight time from the onboard estimate vs truth (debounce and ticks: 0.1 s)
    assert result.flight_time_s == pytest.approx(t_land - t_lift, abs=0.15)
    # where it came to rest, by dead reckoning through the flight and the bounces, vs the true
    # centre of mass once settled (the bounces roll it well past the 70 mm of the flight);
    # measured 11 mm off over 0.22 m (0.2 mm/s of lift-off velocity error is 9 mm over 47 s)
    rest = rec.truth[-1]
    assert abs(rest.com_x_m - rec.truth[i_land].com_x_m) > 0.05, 'the bounces moved it'
    assert result.landing_x_m == pytest.approx(rest.com_x_m - rec.truth[0].com_x_m, abs=0.02)
    names = [s.state for s in rec.states]
    for state in (ControllerState.HOP, ControllerState.OPEN, ControllerState.CLOSE_BEFORE_LANDING, ControllerState.CLOSED):
        assert state in names
    assert rec.states[-1].state == ControllerState.CLOSED


def test_hop_speed_and_angle_match_the_standalone_hop(nominal_hop):
    _, rec, _ = nominal_hop
    m = rec.truth[_liftoff_index(rec.truth)]
    speed, angle = math.hypot(m.com_vx_mps, m.com_vz_mps), math.degrees(math.atan2(m.com_vx_mps, m.com_vz_mps))
    ref = simulate_hop(nominal_config(uniform_rover(), 1e-3, to_rest=False))
    assert speed == pytest.approx(ref.speed_mps, rel=0.05)
    assert angle == pytest.approx(ref.hop_angle_deg, rel=0.05)


def test_lid_opens_only_while_the_radiator_faces_space(nominal_hop):
    _, rec, _ = nominal_hop
    th1, th2 = ControllerConfig().theta_th1_rad, ControllerConfig().theta_th2_rad
    # the flight the law governs: from lift-off to the first touchdown (in the bounces after it
    # the lid is held closed, and an impact can jolt it open at 0.06 rad/s for a moment)
    i_lift = _liftoff_index(rec.truth)
    i_land = next(i for i in range(i_lift, len(rec.truth)) if rec.truth[i].hops_completed > 0)
    opening = [m for m in rec.truth[i_lift:i_land] if m.phase == RoverState.PHASE_IN_FLIGHT
               and m.hinge_rate_radps > 0.05]
    assert len(opening) > 20, 'the lid opened in flight'
    margin = math.radians(4.0)   # estimator error + one tick of tumble
    for m in opening:
        a = m.attitude_rad % (2 * math.pi)
        assert not (th1 + margin < a < th2 - margin), f'opening at theta_R = {math.degrees(a):.1f} deg'


def test_lid_is_closed_at_touchdown(nominal_hop):
    _, rec, _ = nominal_hop
    i_lift = _liftoff_index(rec.truth)
    i_land = next(i for i in range(i_lift, len(rec.truth)) if rec.truth[i].hops_completed > 0)
    assert abs(math.degrees(rec.truth[i_land].hinge_angle_rad)) < 2.0


def test_estimator_tracks_the_true_attitude_in_flight(nominal_hop):
    _, rec, _ = nominal_hop
    truth = {m.header.stamp.sec * NS + m.header.stamp.nanosec: m for m in rec.truth}
    errs = []
    for est in rec.attitude:
        m = truth.get(est.header.stamp.sec * NS + est.header.stamp.nanosec)
        if m is not None and m.phase == RoverState.PHASE_IN_FLIGHT:
            errs.append(abs((est.attitude_rad - m.attitude_rad + math.pi) % (2 * math.pi) - math.pi))
    assert len(errs) > 500 and max(errs) < math.radians(2.0)


def test_lockstep_runs_with_the_same_seed_give_identical_truth(nominal_hop):
    _, rec1, before1 = nominal_hop
    # a second, shorter run: compare the first 8 s of sim time (push, lift-off, first lid moves)
    h = RosHarness()
    try:
        make_graph(h, plant={'start_delay_s': 2.0, 'max_sim_time_s': 8.0}, controller=FIFTY_HZ)
        node, rec2 = observe(h)
        goal = send_hop(h, node)
        before2 = not rec2.truth
        h.spin_until(lambda: rec2.truth and _t(rec2.truth[-1]) >= 8.0, 120, '8 s of sim time')
    finally:
        h.close()
    assert before1 and before2, 'both goals were accepted before the first tick'
    a = [(_t(m), m.body_b.x_m, m.body_b.z_m, m.body_b.pitch_rad, m.hinge_angle_rad, m.temperature_k)
         for m in rec1.truth if _t(m) <= 8.0]
    b = [(_t(m), m.body_b.x_m, m.body_b.z_m, m.body_b.pitch_rad, m.hinge_angle_rad, m.temperature_k)
         for m in rec2.truth if _t(m) <= 8.0]
    assert len(a) == len(b) == 401
    assert a == b


# ---------------------------------------------------------------------------------- faults
def test_estimator_stops_so_controller_goes_safe_and_closes():
    h = RosHarness()
    try:
        g = make_graph(h, plant={'start_delay_s': 2.0})
        node, rec = observe(h)
        assert send_hop(h, node).accepted
        h.spin_until(lambda: any(s.state == ControllerState.OPEN for s in rec.states)
                     and rec.truth[-1].hinge_angle_rad > math.radians(90), 300, 'the lid open in flight')
        est = g['attitude_estimator']
        h.executor.remove_node(est)
        h.nodes.remove(est)
        est.destroy_node()
        t_stop = _t(rec.truth[-1])
        h.spin_until(lambda: rec.states[-1].state == ControllerState.SAFE, 120, 'SAFE')
        assert 'attitude estimate stale' in rec.states[-1].reason
        h.spin_until(lambda: abs(rec.truth[-1].hinge_angle_rad) < math.radians(3), 300, 'the lid closed')
        assert _t(rec.truth[-1]) - t_stop < 10.0
    finally:
        h.close()


def test_motor_driver_without_commands_sets_duty_zero():
    h = RosHarness()
    try:
        g = make_graph(h, plant={'start_delay_s': 0.5})
        node, rec = observe(h)
        h.spin_until(lambda: len(rec.pwm) > 20, 60, 'PWM flowing')
        ctrl = g['thermal_controller']
        h.executor.remove_node(ctrl)
        h.nodes.remove(ctrl)
        ctrl.destroy_node()
        n0 = len(rec.pwm)
        h.spin_until(lambda: any('command watchdog' in e.text for e in rec.events), 120, 'the watchdog event')
        t_event = next(_t(e) for e in rec.events if 'command watchdog' in e.text)
        h.spin_until(lambda: len([p for p in rec.pwm if _t(p) > t_event]) > 10, 60, 'PWM after the watchdog')
        later = [p for p in rec.pwm if _t(p) > t_event]
        assert all(p.duty == 0.0 and not p.enable for p in later)
    finally:
        h.close()


def test_nan_sensor_value_is_rejected_counted_and_not_propagated():
    h = RosHarness()
    try:
        make_graph(h, plant={'start_delay_s': 0.5, 'inject_nan_imu_tick': 20})
        node, rec = observe(h)
        h.spin_until(lambda: len(rec.attitude) > 60, 60, 'estimates')
        assert rec.attitude[-1].rejected_samples == 1
        assert all(math.isfinite(a.attitude_rad) and math.isfinite(a.rate_radps) for a in rec.attitude)
        assert any('rejected' in e.text and e.source == 'attitude_estimator' for e in rec.events)
    finally:
        h.close()


@pytest.mark.parametrize('goal, reason', [
    (dict(torque_nm=math.nan), 'torque_nm = nan is outside the allowed range'),
    (dict(torque_nm=-1e-3), 'torque_nm = -0.001 is outside the allowed range'),
    (dict(torque_nm=2.0), 'is outside the allowed range (0, 1] N m'),
    (dict(torque_nm=0.5), 'predicted hop speed 0.512 m/s would exceed the escape velocity 0.313 m/s'),
    (dict(mode=1, speed_mps=0.35), 'would exceed the escape velocity'),
    (dict(mode=7), 'is not MODE_TORQUE'),
])
def test_bad_hop_goal_is_rejected_with_a_reason(goal, reason):
    h = RosHarness()
    try:
        make_graph(h, plant={'start_delay_s': 0.5}, controller={'max_hop_torque_nm': 1.0})
        node, rec = observe(h)
        h.spin_until(lambda: len(rec.truth) > 5, 60, 'ticks')
        res = send_hop(h, node, **goal)
        assert not res.accepted
        h.spin_until(lambda: any('hop goal rejected' in e.text for e in rec.events), 10, 'the rejection event')
        text = next(e.text for e in rec.events if 'hop goal rejected' in e.text)
        assert reason in text
    finally:
        h.close()


def test_second_goal_while_hopping_is_rejected():
    h = RosHarness()
    try:
        make_graph(h, plant={'start_delay_s': 1.0})
        node, rec = observe(h)
        assert send_hop(h, node).accepted
        h.spin_until(lambda: len(rec.truth) > 10, 60, 'ticks')
        assert not send_hop(h, node).accepted
        h.spin_until(lambda: any('already hopping' in e.text for e in rec.events), 10, 'the rejection event')
    finally:
        h.close()


# --------------------------------------------------------------------------- static checks
def test_control_package_never_imports_the_simulator_nor_subscribes_to_truth():
    src = REPO / 'ros2_ws/src/deprover_control/deprover_control'
    for path in src.rglob('*.py'):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                assert not any(a.name.startswith('deprover_sim') for a in node.names), path
            elif isinstance(node, ast.ImportFrom):
                assert not (node.module or '').startswith('deprover_sim'), path
            elif isinstance(node, ast.Constant) and isinstance(node.value, str):
                assert not node.value.startswith('/truth'), f'{path}: {node.value}'


def test_controller_thresholds_are_the_thermal_modules():
    cfg = ControllerConfig()
    th1, th2 = thresholds(ThermalParams())
    assert math.degrees(cfg.theta_th1_rad) == pytest.approx(math.degrees(th1), abs=0.01)
    assert math.degrees(cfg.theta_th2_rad) == pytest.approx(math.degrees(th2), abs=0.01)


@pytest.mark.parametrize('pkg, exe, arg, message', [
    ('deprover_sim', 'plant', 'control_rate_hz:=-5.0', 'parameter control_rate_hz = -5.0 is outside the allowed range'),
    ('deprover_control', 'thermal_controller', 'theta_th1_deg:=200.0', 'parameter theta_th1_deg = 200.0'),
    ('deprover_control', 'motor_driver', 'drive:=magic', "parameter drive = 'magic' is not one of"),
    ('deprover_control', 'attitude_estimator', 'debounce_ticks:=0', 'parameter debounce_ticks = 0'),
])
def test_nodes_reject_bad_parameters_at_start(pkg, exe, arg, message):
    out = subprocess.run(['ros2', 'run', pkg, exe, '--ros-args', '-p', arg], capture_output=True, text=True,
                         timeout=60, env=dict(os.environ, ROS_DOMAIN_ID='0'))
    assert out.returncode == 2
    assert message in out.stderr


def test_an_integer_for_a_float_parameter_is_accepted_and_an_unknown_parameter_is_refused(ros):
    from deprover_control.nodes.common import ParameterError
    from deprover_sim.system.graph import make_node
    plant = ros.add_node(make_node(ros.context, 'plant', truth_rate_hz=10, gravity_g=1))
    assert plant.truth_period_ns == 100_000_000 and plant.core.cfg.gravity_mps2 == pytest.approx(9.80665, rel=1e-12)
    with pytest.raises(ParameterError, match='unknown parameter no_such_param for node motor_driver'):
        make_node(ros.context, 'motor_driver', no_such_param=3)
    with pytest.raises(ParameterError, match=r'parameter ratio_h = 1.5 is outside the allowed range \(0, 1\)'):
        make_node(ros.context, 'attitude_estimator', ratio_h=1.5)


# ------------------------------------------------------------------------ thermal, services
THERMAL_TEST_PLANT = {'start_delay_s': 1.0, 'heat_capacity_j_per_k': 8.0, 'qr_w': 2.0}
# A small heat capacity (8 J/K: thermal time constant ~0.5 min instead of ~1 h) makes the
# temperature respond within a 47 s hop, so a few hops show what hours of hopping would.


def test_repeated_hops_keep_the_deployment_rover_in_range():
    h = RosHarness()
    try:
        make_graph(h, plant=THERMAL_TEST_PLANT)
        node, rec = observe(h)
        for _ in range(2):
            goal = send_hop(h, node)
            assert goal.accepted
            res = goal.get_result_async()
            h.spin_until(res.done, 600, 'the hop result')
        temps = [m.temperature_k - 273.15 for m in rec.truth]
        # truth comes with every tick, and a tick in flight lasts up to flight_period_s: by sim time
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in rec.truth]
        flying_s = sum(b - a for a, b, m in zip(stamps, stamps[1:], rec.truth)
                       if m.phase == RoverState.PHASE_IN_FLIGHT)
        assert flying_s > 0.5 * (stamps[-1] - stamps[0]), 'mostly in flight'
        assert -30.0 <= min(temps) and max(temps) <= 60.0
        assert max(temps) > 35.0, 'the run was hot enough to matter'
    finally:
        h.close()


def test_the_same_hop_with_the_passive_rover_exceeds_60c():
    h = RosHarness()
    try:
        make_graph(h, plant={**THERMAL_TEST_PLANT, 'passive': True}, controller={'passive': True})
        node, rec = observe(h)
        assert send_hop(h, node).accepted
        h.spin_until(lambda: rec.truth and rec.truth[-1].temperature_k - 273.15 > 60.0, 600, 'over 60 degC')
        assert rec.truth[-1].phase == RoverState.PHASE_IN_FLIGHT
    finally:
        h.close()


def _command(h: RosHarness, node, opcode: int, args=()):
    from deprover_msgs.srv import Command
    client = node.create_client(Command, '/controller/command')
    h.spin_until(client.service_is_ready, 20, 'the command service')
    future = client.call_async(Command.Request(opcode=opcode, args=list(args)))
    h.spin_until(future.done, 20, 'the command response')
    return future.result()


def test_command_service_safe_reset_thresholds_noop():
    from deprover_msgs.srv import Command
    h = RosHarness()
    try:
        make_graph(h, plant={'start_delay_s': 0.5})
        node, rec = observe(h)
        h.spin_until(lambda: len(rec.truth) > 60, 60, 'ticks')
        assert _command(h, node, Command.Request.NOOP).status == Command.Response.OK
        r = _command(h, node, Command.Request.SET_THRESHOLDS, [math.nan, 5.0])
        assert r.status == Command.Response.VALIDATION_ERROR and 'finite' in r.message
        r = _command(h, node, Command.Request.SET_THRESHOLDS, [2.0, 1.0])
        assert r.status == Command.Response.VALIDATION_ERROR and '0 < theta_th1 < pi < theta_th2' in r.message
        assert _command(h, node, Command.Request.SET_THRESHOLDS, [1.2, 5.0]).status == Command.Response.OK
        h.spin_until(lambda: rec.states[-1].theta_th1_rad == 1.2, 10, 'the new thresholds')
        assert _command(h, node, 99).status == Command.Response.VALIDATION_ERROR
        assert _command(h, node, Command.Request.SAFE).status == Command.Response.OK
        h.spin_until(lambda: rec.states[-1].state == ControllerState.SAFE, 10, 'SAFE')
        assert not send_hop(h, node).accepted, 'no hop from SAFE'
        r = _command(h, node, Command.Request.RESET)
        assert r.status == Command.Response.OK
        h.spin_until(lambda: rec.states[-1].state == ControllerState.CLOSED, 10, 'CLOSED')
        assert any('SAFE commanded' in e.text for e in rec.events)
    finally:
        h.close()


def test_every_node_publishes_a_heartbeat_on_diagnostics():
    from diagnostic_msgs.msg import DiagnosticArray
    h = RosHarness()
    try:
        make_graph(h, plant={'start_delay_s': 0.2})
        node = h.node('diag_observer')
        beats: dict[str, list[int]] = {}

        def on_diag(msg):
            for st in msg.status:
                hb = next(int(kv.value) for kv in st.values if kv.key == 'heartbeat')
                beats.setdefault(st.name, []).append(hb)

        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, COMMAND_QOS)
        names = {'plant', 'attitude_estimator', 'thermal_controller', 'motor_driver'}
        h.spin_until(lambda: names <= set(beats) and all(len(beats[n]) >= 3 for n in names), 120, 'heartbeats')
        for n in names:
            assert beats[n][:3] == sorted(beats[n][:3]) and beats[n][2] > beats[n][0]
    finally:
        h.close()


def test_realtime_clock_mode_paces_sim_time_to_the_wall():
    import time
    h = RosHarness()
    try:
        make_graph(h, plant={'clock_mode': 'realtime'})
        node, rec = observe(h)
        h.spin_until(lambda: len(rec.truth) > 5, 30, 'ticks')
        w0, s0 = time.monotonic(), _t(rec.truth[-1])
        h.spin_until(lambda: time.monotonic() - w0 > 2.0, 10)
        rate = (_t(rec.truth[-1]) - s0) / (time.monotonic() - w0)
        assert 0.7 < rate < 1.1, f'sim/wall = {rate:.2f}'
    finally:
        h.close()


@pytest.mark.parametrize('package, node, some_parameter', [
    ('deprover_sim', 'plant', 'lockstep_timeout_s'), ('deprover_sim', 'bag_recorder', 'include_hidden_topics'),
    ('deprover_control', 'thermal_controller', 'theta_th1_deg'), ('deprover_control', 'motor_driver', 'k_pos_per_s'),
    ('deprover_control', 'attitude_estimator', 'gyro_noise_std'), ('deprover_sim', 'composed', None),
])
def test_ros2_run_help_prints_the_usage_and_parameters_without_starting_the_node(package, node, some_parameter):
    import subprocess
    from pathlib import Path
    repo = Path(__file__).resolve().parents[1]
    out = subprocess.run(['bash', '-c', f'source {repo}/scripts/env.sh >/dev/null && ros2 run {package} {node} --help'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith(f'usage: ros2 run {package} {node}')
    assert 'WARN' not in out.stderr and 'lockstep' not in out.stderr, 'it did not start'
    if some_parameter:
        assert f'\n  {some_parameter} = ' in out.stdout


def test_the_recorder_flushes_what_it_received_within_a_second_of_wall_time(tmp_path):
    # 0.4 s of stamps: the sim-time rule alone (a chunk per second of log time) would hold them;
    # the recorder's wall-clock timer puts them on disk within FLUSH_PERIOD_S
    import time

    from sensor_msgs.msg import Temperature

    from deprover_control.nodes.common import RELIABLE_SENSOR_QOS, publisher_qos
    from deprover_sim.nodes.bag_recorder import FLUSH_PERIOD_S
    from deprover_sim.recording.salvage import scan_bag
    from graph import make_node
    h = RosHarness()
    try:
        rec = make_node(h, 'bag_recorder', bag_path=str(tmp_path / 'bag'))
        pub = h.node('talker').create_publisher(Temperature, '/temperature', publisher_qos(RELIABLE_SENSOR_QOS))
        h.wait_for_matching(pub)
        for k in range(5):
            msg = Temperature(temperature=20.0)
            msg.header.stamp.nanosec = k * 100_000_000
            pub.publish(msg)
        h.spin_until(lambda: rec.counts().get('/temperature', 0) == 5, 10.0, 'the recorder got them')
        received = time.monotonic()
        def on_disk() -> int:
            return sum(1 for topic, _, _ in scan_bag(tmp_path / 'bag').messages if topic == '/temperature')
        h.spin_until(lambda: on_disk() == 5, FLUSH_PERIOD_S + 2.0, 'on disk')
        assert time.monotonic() - received <= FLUSH_PERIOD_S + 0.5
        assert not scan_bag(tmp_path / 'bag').closed, 'flushed, not closed'
    finally:
        h.close()

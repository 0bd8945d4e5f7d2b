"""The mission: orchestrator with real processes, rosbag2 recording, analysis and replay."""
from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from deprover_sim.recording.bag import TOPICS

REPO = Path(__file__).resolve().parents[1]
CLI = str(REPO / 'scripts/deprover')
SHORT = {'mission': {'name': 'test', 'hops': 1, 'duration_s': 150.0,
                     'node_overrides': {'plant': {'truth_rate_hz': 10.0, 'clock_every_ticks': 5}}}}


def _write(tmp: Path, doc) -> Path:
    path = tmp / 'mission.yaml'
    path.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc))
    return path


def _node_pids() -> set[int]:
    """Node processes of this checkout (another checkout's missions on the machine are not ours)."""
    out = subprocess.run(['pgrep', '-f', f'{REPO}/ros2_ws/install/deprover_'], capture_output=True, text=True)
    return {int(p) for p in out.stdout.split()}


def _cut_copy(out: Path, tmp: Path, share: float, name: str = 'bag', metadata: bool = True) -> Path:
    """A copy of the mission's bag with its MCAP file cut to `share` of its size (what a
    SIGKILLed recorder leaves), without metadata.yaml unless `metadata`."""
    import shutil
    bag = tmp / name
    shutil.copytree(out / 'bag', bag)
    if not metadata:
        (bag / 'metadata.yaml').unlink()
    mcap = next(bag.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[: int(mcap.stat().st_size * share)])
    return bag


@pytest.fixture(scope='module')
def mission(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('mission')
    out = tmp / 'out'
    run = subprocess.run([CLI, 'mission', '--config', str(_write(tmp, SHORT)), '--out', str(out)],
                         capture_output=True, text=True, timeout=600)
    return run, out


def test_short_mission_runs_through_the_orchestrator(mission):
    run, out = mission
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    assert 'all 5 nodes alive' in run.stdout
    assert 'hops completed        1 of 1 commanded' in run.stdout
    assert (out / 'bag' / 'metadata.yaml').exists()
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['hops_completed'] == 1 and summary['hops'][0]['landed_closed']
    assert summary['landings_open'] == 0
    domain = summary['ros_domain_id']
    assert f'on ROS domain {domain} (to look at it: source scripts/env.sh; ROS_DOMAIN_ID={domain} ros2 topic list)' \
        in run.stdout
    # the estimator's resting class before the hop (sensors only) agrees with the truth
    first = summary['hops'][0]
    assert first['resting_attitude_before'] == first['resting_attitude_truth'] == 'UPRIGHT'
    assert first['resting_confidence_before'] > 0.9 and first['manoeuvre'] == 'deploy_A'
    assert 0.02 < summary['hops'][0]['speed_mps'] < 0.026
    for name in ('temperature', 'trajectory_xz', 'angles', 'velocity', 'ground_force'):
        assert (out / 'plots' / f'{name}.png').stat().st_size > 10_000
    assert not _node_pids(), 'no node process left running'


def test_bag_has_every_topic_with_complete_metadata(mission):
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    _, out = mission
    meta = yaml.safe_load((out / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    recorded = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    assert set(recorded) == set(TOPICS)
    for topic, (ros_type, _) in TOPICS.items():
        assert recorded[topic]['topic_metadata']['type'] == ros_type
    # read back with a stock Jazzy typestore: the project types come from the bag itself
    counts = {}
    with AnyReader([out / 'bag'], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    for topic, t in recorded.items():
        assert counts.get(topic, 0) == t['message_count'], topic
    # every control tick's samples were recorded: one per tick on each per-tick topic
    ticks = counts['/imu']
    assert counts['/joint_states'] == counts['/contact_switches'] == ticks
    assert abs(counts['/motor/pwm'] - ticks) <= 1 and abs(counts['/attitude'] - ticks) <= 1
    # a sun sample at every tick that holds a multiple of its 0.1 s period (ticks.sample_due)
    from deprover_control.ticks import sample_due
    stamps = [0]
    with AnyReader([out / 'bag']) as reader:
        conn = [c for c in reader.connections if c.topic == '/imu']
        stamps = [reader.deserialize(raw, c.msgtype).header.stamp for c, _, raw in reader.messages(connections=conn)]
    ns = [s.sec * 1_000_000_000 + s.nanosec for s in stamps]
    due = sum(sample_due(p, t, 100_000_000) for p, t in zip([None] + ns[:-1], ns))
    assert counts['/sun_sensor'] == due
    # the Hop action's hidden topics are not recorded unless asked (include_hidden_topics)
    assert not any('/_action/' in topic for topic in recorded)


def test_every_channel_decodes_with_the_independent_mcap_decoder(mission):
    # mcap-ros2-support reads the bag's own schemas (no rosbags, no project code)
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    _, out = mission
    counts: dict[str, int] = {}
    with open(next((out / 'bag').glob('*.mcap')), 'rb') as f:
        for _, channel, _, decoded in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert decoded is not None
    assert set(counts) == set(TOPICS) and counts['/imu'] > 500   # every channel, none skipped (1 hop: ~900 ticks)
    meta = yaml.safe_load((out / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    for t in meta['topics_with_message_count']:
        assert counts.get(t['topic_metadata']['name'], 0) == t['message_count'], t['topic_metadata']['name']


def test_analyze_of_the_bag_equals_the_mission_summary(mission):
    _, out = mission
    run = subprocess.run([CLI, 'analyze', str(out / 'bag'), '--json', '--plots', str(out / 'replots')],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    again = json.loads(run.stdout)
    summary = json.loads((out / 'summary.json').read_text())
    for key in ('hops', 'temperature_min_c', 'temperature_max_c', 'time_in_state_s', 'events_by_severity',
                'controller_to_motor_latency', 'distance_travelled_m', 'flight_times_s', 'hop_speeds_mps'):
        assert again[key] == summary[key], key
    assert (out / 'replots' / 'temperature.png').exists()


def test_replay_of_the_unchanged_controller_reports_no_difference(mission):
    _, out = mission
    run = subprocess.run([CLI, 'replay', str(out / 'bag'), '--json'], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    report = json.loads(run.stdout)
    assert not report['differs'] and report['commands_compared'] > 600   # one hop: ~900 ticks multi-rate
    assert report['max_attitude_diff_rad'] == 0.0


def test_replay_with_a_changed_threshold_reports_a_difference(mission):
    _, out = mission
    # 7 deg past the recorded 73 deg: the replayed controller schedules its ticks at another
    # switch (the control period is compared too: at 0.5 s flight ticks the spin turns ~17 deg a
    # tick, so the state alone could change at the same recorded tick)
    run = subprocess.run([CLI, 'replay', str(out / 'bag'), '--json', '--set', 'theta_th1_deg=80.0'],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 1
    report = json.loads(run.stdout)
    assert report['differs'] and report['command_mismatches'] > 0


def _start_mission(tmp: Path) -> tuple[subprocess.Popen, Path]:
    out = tmp / 'out'
    # paced to the wall clock (--realtime): the graph surely still runs when it is looked at and
    # killed seconds later (in lockstep, 3000 s of sim time with 5 s rest ticks took under 15 s)
    doc = {'mission': dict(SHORT['mission'], duration_s=300.0)}
    proc = subprocess.Popen([CLI, 'mission', '--config', str(_write(tmp, doc)), '--out', str(out), '--realtime'],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    return proc, out


def _read_until(proc: subprocess.Popen, text: str, timeout: float) -> str:
    seen = ''
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        seen += line
        if text in line:
            return seen
    raise AssertionError(f'{text!r} not seen; output so far:\n{seen}')


def _kill_mid_mission(tmp: Path, executable: str, after_s: float, look=None) -> tuple[subprocess.Popen, str, Path]:
    """Start a mission, SIGKILL its `executable` (package/name) after_s past the goals (first
    calling look(output so far), if given); (proc, output, out)."""
    proc, out = _start_mission(tmp)
    try:
        seen = _read_until(proc, 'goal(s) queued', 120)
        time.sleep(after_s)
        if look is not None:
            look(seen)
        # this mission's process only (its params file is in `out`): never another run's
        pids = subprocess.run(['pgrep', '-f', f'lib/{executable} .*{out}/params.yaml'], capture_output=True, text=True)
        assert pids.stdout.split(), f"the mission's {executable} process"
        for pid in pids.stdout.split():
            os.kill(int(pid), signal.SIGKILL)
        rest, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return proc, rest, out


def test_a_node_killed_mid_mission_leaves_a_valid_bag_and_names_the_node(tmp_path):
    proc, rest, out = _kill_mid_mission(tmp_path, 'deprover_control/motor_driver', 2.0)
    assert proc.returncode == 1
    assert 'node motor_driver died' in rest
    assert json.loads((out / 'summary.json').read_text())['bag_salvaged_messages'] is None, 'the recorder closed it'
    run = subprocess.run([CLI, 'analyze', str(out / 'bag'), '--json'], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)['message_counts']['/imu'] > 50
    assert not _node_pids()


def test_ctrl_c_stops_every_process_and_closes_the_bag(tmp_path):
    proc, out = _start_mission(tmp_path)
    try:
        _read_until(proc, 'goal(s) queued', 120)
        time.sleep(1.0)
        os.kill(proc.pid, signal.SIGINT)
        rest, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, rest
    assert 'interrupted' in rest
    assert (out / 'bag' / 'metadata.yaml').exists()
    assert not _node_pids(), 'no orphan node processes'


@pytest.mark.parametrize('doc, message', [
    (None, 'does not exist'),
    ('mission: [1, 2\n', 'is not valid YAML at line'),
    ({'mission': {'hops': 1, 'warp_drive': True}}, 'unknown key "warp_drive"'),
    ({'mission': {'hops': -1}}, '"hops" = -1 is outside the allowed range [0, 1000]'),
    ({'mission': {'passive': True, 'compare_passive': True}}, '"passive" and "compare_passive" cannot both be true'),
    ({'mission': {'hop_torque_nm': 'lots'}}, '"hop_torque_nm" = \'lots\' must be of type float in (0, 0.1] N m'),
    ({'flight': {}}, 'expected one top-level key "mission" holding a mapping (found: flight)'),
])
def test_bad_mission_yaml_is_a_clear_error(tmp_path, doc, message):
    path = tmp_path / 'absent.yaml' if doc is None else _write(tmp_path, doc)
    run = subprocess.run([CLI, 'mission', '--config', str(path), '--out', str(tmp_path / 'o')],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2
    assert message in run.stderr and 'Traceback' not in run.stderr


@pytest.mark.parametrize('args, message', [
    (['--hops', 'abc'], "argument --hops: 'abc' is not an integer in [0, 1000]"),
    (['--seed', '1.5'], "argument --seed: '1.5' is not an integer in [-1, 2^31)"),
])
def test_a_flag_that_is_not_a_number_names_its_range(tmp_path, args, message):
    run = subprocess.run([CLI, 'mission', *args, '--out', str(tmp_path / 'o')], capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 2 and message in run.stderr and len(run.stderr.splitlines()) == 1, run.stderr


def test_analyze_reads_what_a_cut_bag_holds_and_says_what_was_cut(tmp_path, mission):
    _, out = mission
    run = subprocess.run([CLI, 'analyze', str(tmp_path / 'nope')], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and 'no such bag' in run.stderr and 'Traceback' not in run.stderr
    whole = json.loads(subprocess.run([CLI, 'analyze', str(out / 'bag'), '--json'], capture_output=True,
                                      text=True, timeout=120).stdout)
    assert whole['bag_damage'] is None
    broken = _cut_copy(out, tmp_path, 1 / 3, 'broken')
    run = subprocess.run([CLI, 'analyze', str(broken), '--json'], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and 'Traceback' not in run.stderr, run.stderr
    cut = json.loads(run.stdout)
    assert 'bytes cut' in cut['bag_damage'] and 'not closed' in cut['bag_damage']
    # a third of the file: about a third of the messages (chunks close every second of sim time,
    # so the cut loses at most the last one), over the first part of the run
    share = cut['message_counts']['/imu'] / whole['message_counts']['/imu']
    assert 0.25 < share < 0.4 and 0.0 < cut['sim_time_s'] < whole['sim_time_s'], (share, cut['sim_time_s'])
    text = subprocess.run([CLI, 'analyze', str(broken)], capture_output=True, text=True, timeout=120).stdout
    assert text.startswith('bag damaged')
    empty = tmp_path / 'empty'
    empty.mkdir()
    (empty / 'x.mcap').write_bytes(b'\x89MCAP0\r\n' + b'\x00' * 20)
    run = subprocess.run([CLI, 'analyze', str(empty)], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and 'no complete chunk' in run.stderr and run.stderr.count('\n') == 1, run.stderr


def test_recover_rebuilds_a_closed_bag_from_a_cut_one(tmp_path, mission):
    _, out = mission
    bag = _cut_copy(out, tmp_path, 0.6, metadata=False)
    run = subprocess.run([CLI, 'recover', str(bag), '--json'], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    rec = json.loads(run.stdout)
    assert rec['recovered'] and rec['messages'] > 1000 and (bag / 'metadata.yaml').exists()
    assert (tmp_path / 'bag.unclosed').exists()
    again = subprocess.run([CLI, 'recover', str(bag)], capture_output=True, text=True, timeout=120)
    assert again.returncode == 0 and 'nothing to recover' in again.stdout
    run = subprocess.run([CLI, 'analyze', str(bag), '--json'], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and json.loads(run.stdout)['bag_damage'] is None


def test_a_sigkilled_orchestrator_leaves_no_node_running_and_a_closed_bag(tmp_path):
    proc, out = _start_mission(tmp_path)
    try:
        _read_until(proc, 'goal(s) queued', 120)
        time.sleep(2.0)
        os.kill(proc.pid, signal.SIGKILL)          # scripts/deprover execs the orchestrator
        proc.wait(timeout=30)
        deadline = time.monotonic() + 10.0
        while _node_pids() and time.monotonic() < deadline:
            time.sleep(0.2)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert not _node_pids(), 'a node outlived its orchestrator'
    assert (out / 'bag' / 'metadata.yaml').exists(), 'the recorder closed its bag on the way out'
    run = subprocess.run([CLI, 'analyze', str(out / 'bag'), '--json'], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and json.loads(run.stdout)['message_counts']['/imu'] > 50


def test_an_unclosed_bag_is_salvaged_up_to_its_last_flushed_chunk(tmp_path, mission):
    # what a SIGKILLed recorder leaves: the MCAP cut mid-chunk, no summary, no metadata.yaml
    from deprover_sim.recording.salvage import salvage
    _, out = mission
    bag = _cut_copy(out, tmp_path, 0.6, metadata=False)
    _, n = salvage(bag)
    assert n > 1000 and (bag / 'metadata.yaml').exists() and (tmp_path / 'bag.unclosed').exists()
    run = subprocess.run([CLI, 'analyze', str(bag), '--json'], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)['message_counts']['/imu'] > 500


def test_a_six_hop_traverse_reaches_its_target_and_reports_each_hop(tmp_path):
    # seed 4, deterministic (measured in the seed table, README; the sequence is chaotic, and the
    # sensor noise is drawn per tick, so a change of the tick schedule draws another one):
    # upright, the target behind -> a reposition swing (3e-4 N m) that lands on the hinge side; a
    # side swing that creeps 2 cm, then one 3x harder (no progress) that tips it upside down;
    # deploy B aimed at half the way (the speed law times the range gain) -> +0.42 m, on the far
    # side; a far-side swing (+0.23 m, its learnt reach) -> upside down; deploy B -> -1.04 m,
    # within 0.1 m of -1.0 m
    cfg = _write(tmp_path, {'mission': {'name': 'traverse', 'node_overrides': {'plant': {'truth_rate_hz': 10.0}}}})
    out = tmp_path / 'out'
    run = subprocess.run([CLI, 'mission', '--config', str(cfg), '--target-x', '-1.0', '--max-hops', '6', '--seed', '4',
                          '--composed', '--out', str(out)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert 'target x = -1 m reached after 6 hops' in run.stdout
    s = json.loads((out / 'summary.json').read_text())
    assert s['reached_target'] is True and s['target_x_m'] == -1.0
    assert abs(s['final_x_m'] + 1.0) <= 0.1 and s['landings_open'] == 0
    faces = [h['resting_attitude_before'] for h in s['hops']]
    assert faces == [h['resting_attitude_truth'] for h in s['hops']] == \
        ['UPRIGHT', 'HINGE_SIDE', 'HINGE_SIDE', 'UPSIDE_DOWN', 'FAR_SIDE', 'UPSIDE_DOWN']
    assert [h['manoeuvre'] for h in s['hops']] == ['reposition', 'side_swing', 'side_swing', 'deploy_B', 'side_swing',
                                                   'deploy_B']
    assert s['hops'][1]['speed_mps'] < s['hops'][2]['speed_mps'] / 1.5, 'the second side swing is the harder one'
    assert s['hops'][3]['useful'] > 0.3 and s['hops'][5]['useful'] > 0.3, 'each deploy B gained most of its share'
    # the onboard dead reckoning (through the bounces) where the rover stopped: within 0.05 m
    onboard = float(re.findall(r'onboard estimate x = ([+-][0-9.]+) m after goal 6', run.stdout)[-1])
    assert abs(onboard - s['final_x_m']) < 0.05, (onboard, s['final_x_m'])
    with open(out / 'plots' / 'traverse.png', 'rb') as f:
        assert f.read(8) == b'\x89PNG\r\n\x1a\n'
    params = yaml.safe_load((out / 'params.yaml').read_text())
    assert params['plant']['ros__parameters']['seed'] == 4


def test_a_traverse_that_runs_out_of_hops_fails_and_says_where_it_got(tmp_path):
    cfg = _write(tmp_path, {'mission': {'name': 'short-traverse', 'node_overrides': {'plant': {'truth_rate_hz': 10.0}}}})
    run = subprocess.run([CLI, 'mission', '--config', str(cfg), '--target-x', '5', '--max-hops', '1', '--composed',
                          '--out', str(tmp_path / 'out')], capture_output=True, text=True, timeout=600)
    assert run.returncode == 1
    assert 'target x = 5 m not reached in 1 hops (x = ' in run.stdout
    s = json.loads((tmp_path / 'out' / 'summary.json').read_text())
    assert s['reached_target'] is False and s['exit_code'] == 1


@pytest.mark.parametrize('args, field', [(['--target-x', 'nan'], '--target-x'), (['--target-x', '1e9'], '--target-x'),
                                         (['--max-hops', '0'], '--max-hops'), (['--seed', '-5'], '--seed'),
                                         (['--max-hops', '3'], 'needs --target-x')])
def test_bad_traverse_flags_are_one_line_naming_the_flag(args, field, tmp_path):
    run = subprocess.run([CLI, 'mission', *args, '--out', str(tmp_path / 'out')], capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 2 and field in run.stderr and 'Traceback' not in run.stderr, run.stderr


def test_a_nan_target_in_the_mission_file_is_refused(tmp_path):
    cfg = _write(tmp_path, 'mission:\n  target_x_m: .nan\n')
    run = subprocess.run([CLI, 'mission', '--config', str(cfg), '--out', str(tmp_path / 'out')], capture_output=True,
                         text=True, timeout=60)
    assert run.returncode == 2 and 'target_x_m' in run.stderr and 'Traceback' not in run.stderr, run.stderr


def _topics_on_the_printed_domain(seen: str) -> None:
    # what the mission prints is enough to look at it: every ICD topic is listed
    domain = re.search(r'ROS_DOMAIN_ID=(\d+) ros2 topic list', seen).group(1)
    listed = subprocess.run(['bash', '-c', f'source {REPO}/scripts/env.sh >/dev/null && '
                             f'ROS_DOMAIN_ID={domain} ros2 topic list'], capture_output=True, text=True, timeout=60)
    assert listed.returncode == 0 and set(TOPICS) <= set(listed.stdout.split()), listed.stdout


def test_a_sigkilled_recorder_fails_the_mission_by_name_and_its_bag_is_recovered(tmp_path):
    proc, rest, out = _kill_mid_mission(tmp_path, 'deprover_sim/bag_recorder', 1.0, look=_topics_on_the_printed_domain)
    assert proc.returncode == 1 and 'node bag_recorder died' in rest, rest
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['exit_code'] == 1 and summary['failed_node'] == 'bag_recorder'
    assert (out / 'bag' / 'metadata.yaml').exists() and (out / 'bag.unclosed').exists(), 'salvaged'
    assert summary['bag_salvaged_messages'] > 50 and 'bag salvaged' in rest, 'the summary says it was salvaged'
    run = subprocess.run([CLI, 'analyze', str(out / 'bag'), '--json'], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and json.loads(run.stdout)['message_counts']['/imu'] > 50, run.stderr
    assert not _node_pids()


def test_the_fault_campaign_names_every_fault_and_leaves_nothing_running(tmp_path):
    # four rows of `scripts/deprover faults` (the whole campaign, 15 rows, is in the README):
    # a hung node, a sensor gone silent, a dropped motor command, a hinge that seizes
    work = tmp_path / 'faults'
    run = subprocess.run([CLI, 'faults', '--json', '--out', str(work), '--only', 'stop_attitude_estimator',
                          '--only', 'stale_sensor', '--only', 'dropped_motor_command', '--only', 'stalled_hinge'],
                         capture_output=True, text=True, timeout=600)
    result = json.loads(run.stdout)
    rows = {r['fault']: r for r in result['rows']}
    assert run.returncode == 0 and result['passed'] == result['total'] == 4, json.dumps(result, indent=1)
    assert rows['stop attitude_estimator']['failed_node'] == 'attitude_estimator'
    assert rows['stale sensor (/temperature silent)']['failed_node'] == 'plant'
    assert rows['dropped motor command']['failed_node'] == 'thermal_controller'
    # the hinge the plant simulates; the controller saw it and went SAFE by itself
    stalled = rows['stalled hinge']
    assert stalled['failed_node'] == 'plant' and stalled['safe_by'] == 'onboard'
    assert stalled['end_reason'].startswith('hinge stalled')
    for row in rows.values():
        assert row['exit_code'] == 1 and row['safe'] and row['bag_readable'] and row['orphans'] == 0
    assert json.loads((work / 'faults.json').read_text()) == result
    assert not _node_pids()
    bad = subprocess.run([CLI, 'faults', '--only', 'warp_core_breach'], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and 'is not a fault' in bad.stderr


@pytest.mark.parametrize('value, problem', [
    ('10', None),                       # an integer for a float is fine
    ('1e-1', None),                     # YAML 1.2 floats: 1e-1 is a number, not a string
    ('1e6', 'truth_rate_hz = 1000000.0 is outside the allowed range [0.01, 1000] Hz'),
    ('fast', "truth_rate_hz = 'fast' must be a number"),
])
def test_node_overrides_are_checked_against_the_declared_parameters_before_anything_starts(tmp_path, value, problem):
    from deprover_sim.errors import UsageError
    from deprover_sim.mission.orchestrator import load_mission
    path = _write(tmp_path, f'mission:\n  hops: 0\n  node_overrides:\n    plant: {{truth_rate_hz: {value}}}\n')
    if problem is None:
        assert load_mission(path).node_overrides['plant']['truth_rate_hz'] == float(value)
    else:
        with pytest.raises(UsageError, match=re.escape(problem)):
            load_mission(path)


def test_bad_output_paths_are_one_line_errors(tmp_path, mission):
    _, out = mission
    target = tmp_path / 'a_file'
    target.write_text('x')
    for args, message in ((['mission', '--out', str(target)], 'is a file, not a folder'),
                          (['mission', '--out', '/proc/nope/x'], 'cannot create the folder'),
                          (['analyze', str(out / 'bag'), '--plots', '/proc/nope'], '/proc/nope'),
                          (['thermal', '--plot', '/nonexistent/dir/x.png'], 'does not exist or is not writable')):
        run = subprocess.run([CLI, *args], capture_output=True, text=True, timeout=120)
        assert run.returncode == 2 and message in run.stderr and run.stderr.count('\n') == 1, (args, run.stderr)
        assert not run.stdout, (args, run.stdout)

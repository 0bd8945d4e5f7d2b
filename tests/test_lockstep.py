"""Lockstep v2: identical reruns (bags compared stream by stream), across process layouts, and
the multi-rate schedule against 50 Hz everywhere."""
from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest
import yaml

from deprover_sim.recording.compare import compare

REPO = Path(__file__).resolve().parents[1]
CLI = str(REPO / 'scripts/deprover')
# one hop when settled and an AT_TIME goal: both kinds of scheduled start
AT_S = 140.0      # the first hop's bounces end at ~111 s (multirate and 50 Hz): at rest by then
SCENARIO = {'mission': {'name': 'rerun', 'duration_s': 260.0,
                        'schedule': [{'when': 'settled'}, {'at_s': AT_S}],
                        # truth every tick: the landing position is read from it to 20 ms
                        'node_overrides': {'plant': {'truth_rate_hz': 50.0, 'clock_every_ticks': 5}}}}


def _run(tmp: Path, name: str, doc: dict, *flags: str) -> tuple[subprocess.CompletedProcess, Path]:
    cfg = tmp / f'{name}.yaml'
    cfg.write_text(yaml.safe_dump(doc))
    out = tmp / name
    run = subprocess.run([CLI, 'mission', '--config', str(cfg), '--out', str(out), *flags],
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    return run, out


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('lockstep')
    return {name: _run(tmp, name, SCENARIO, *flags)[1] for name, flags in
            (('first', ()), ('second', ()), ('composed', ('--composed',)))}


def test_two_runs_of_the_same_scenario_record_identical_streams(runs):
    c = compare(runs['first'] / 'bag', runs['second'] / 'bag')
    assert c.identical, '\n'.join(c.differences)
    assert c.streams >= 15 and c.messages > 5000      # per publisher: 13 topics, /events from 5 nodes


def test_the_composed_graph_records_the_same_streams_as_one_process_per_node(runs):
    c = compare(runs['first'] / 'bag', runs['composed'] / 'bag')
    assert c.identical, '\n'.join(c.differences)


def test_both_scheduled_hops_flew_and_the_second_started_at_its_sim_time(runs):
    s = json.loads((runs['first'] / 'summary.json').read_text())
    assert s['exit_code'] == 0 and s['hops_completed'] == 2
    # the AT_TIME goal: HOP entered at the first tick at or after AT_S (the rover was at rest,
    # so the rest period was cut to end exactly there)
    assert s['hops'][1]['liftoff_time_s'] > AT_S
    from deprover_sim.mission.analysis import read_bag
    rec = read_bag(runs['first'] / 'bag', topics=('/controller/state',))
    hop_entries = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in rec.states if m.state == 1]
    assert any(abs(t - AT_S) < 1e-9 for t in hop_entries), hop_entries


@pytest.fixture(scope='module')
def fifty_hz(tmp_path_factory, runs):
    tmp = tmp_path_factory.mktemp('fifty')
    doc = yaml.safe_load(yaml.safe_dump(SCENARIO))
    doc['mission']['node_overrides']['thermal_controller'] = {'multirate': False}
    return _run(tmp, 'fifty', doc)[1]


def test_the_multirate_schedule_gives_the_50_hz_results(runs, fifty_hz):
    multi = json.loads((runs['first'] / 'summary.json').read_text())
    ref = json.loads((fifty_hz / 'summary.json').read_text())
    assert len(multi['hops']) == len(ref['hops']) == 2
    assert all(h['landed_closed'] for h in multi['hops'] + ref['hops'])
    # the first hop: the same lift-off and landing, from the hop's own lift-off. A later hop
    # starts wherever the bounces after the previous landing left the rover, a sensitive
    # sequence (tests/test_hop_reference): compared only when it rests on the same face
    same = [k for k, (hm, hr) in enumerate(zip(multi['hops'], ref['hops']))
            if k == 0 or hm['resting_attitude_truth'] == hr['resting_attitude_truth']]
    for hm, hr in [(multi['hops'][k], ref['hops'][k]) for k in same]:
        assert hm['speed_mps'] == pytest.approx(hr['speed_mps'], rel=5e-3)
        assert abs(hm['hop_angle_deg'] - hr['hop_angle_deg']) < 0.2
        assert abs(hm['distance_m'] - hr['distance_m']) < 1e-3, (hm, hr)
    for key in ('temperature_min_c', 'temperature_max_c'):
        assert abs(multi[key] - ref[key]) < 0.1, key
    # the same mission phases in the same order; the attitude law's OPEN / FLIGHT_CLOSED toggles
    # within each flight may differ by one where a switch falls within a tick of the close
    # margin (the estimator at rest fuses one sun sample per long tick, not 50: its lift-off
    # velocity, so its landing prediction, differs by ~0.1 mm/s)
    phases_m, toggles_m = _phases(_state_sequence(runs['first']))
    phases_r, toggles_r = _phases(_state_sequence(fifty_hz))
    assert phases_m == phases_r
    assert len(toggles_m) == len(toggles_r)
    assert all(abs(toggles_m[k] - toggles_r[k]) <= 1 for k in same), (toggles_m, toggles_r)
    # and it is cheaper: fewer ticks (most of this scenario is hinge motion and contact dynamics)
    assert multi['message_counts']['/imu'] < 0.7 * ref['message_counts']['/imu']


def _phases(seq: list[int]) -> tuple[list[int], list[int]]:
    """(the sequence without the flight law's OPEN/FLIGHT_CLOSED states, the number of those
    states in each hop)."""
    phases, toggles = [], []
    for s in seq:
        if s in (2, 5):                 # OPEN, FLIGHT_CLOSED
            if toggles:
                toggles[-1] += 1
            continue
        if s == 1:                      # HOP: a new hop
            toggles.append(0)
        phases.append(s)
    return phases, toggles


def _state_sequence(out: Path) -> list[int]:
    from deprover_sim.mission.analysis import read_bag
    seq = []
    for _, m in read_bag(out / 'bag', topics=('/controller/state',)).states:
        if not seq or seq[-1] != m.state:
            seq.append(m.state)
    return seq

"""The paper's thermal claim shown by the node system: the same scenario for the active and the
passive rover, side by side (a shortened `make mission`: heat capacity 100 J/K instead of 1000,
so the 3-hour story plays in 25 minutes of sim time; the trend window and the thermal-hop
margin are scaled with it)."""
from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
CLI = str(REPO / 'scripts/deprover')
SCENARIO = {'mission': {
    'name': 'thermal-short', 'hops': 0, 'duration_s': 1500.0, 'compare_passive': True, 'composed': True,
    'rover': {'deploy': 'B'},                              # upside down: the radiator faces the surface
    'node_overrides': {'plant': {'heat_capacity_j_per_k': 100.0, 'truth_rate_hz': 10.0},
                       'thermal_controller': {'thermal_trend_s': 60.0, 'thermal_hop_margin_s': 200.0}}}}


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('thermal')
    cfg = tmp / 'mission.yaml'
    cfg.write_text(yaml.safe_dump(SCENARIO))
    out = tmp / 'out'
    proc = subprocess.run([CLI, 'mission', '--config', str(cfg), '--out', str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    return proc, out, json.loads((out / 'summary.json').read_text())


def test_the_passive_rover_overheats_where_the_active_one_stays_in_range(run):
    _, _, s = run
    # upside down the open radiator sees the 140 degC surface: the passive rover heads for its
    # open equilibrium there (138.5 degC); the active one is closed and insulated
    p = s['passive']
    assert p['temperature_max_c'] > 130.0 and p['time_above_max_s'] > 1000.0
    assert -30.0 < s['temperature_min_c'] and s['temperature_max_c'] < 60.0
    assert s['time_above_max_s'] == 0.0 and s['time_below_min_s'] == 0.0
    assert p['exit_code'] == 0 and s['exit_code'] == 0


def test_the_active_rover_sheds_heat_by_a_thermal_hop_and_by_rest_cooling(run):
    _, _, s = run
    assert s['thermal_hops'] >= 1
    thermal = [h for h in s['hops'] if h['thermal']]
    assert thermal[0]['resting_attitude_before'] == 'UPSIDE_DOWN' and thermal[0]['manoeuvre'] == 'deploy_B'
    # the flight with the law sheds heat beyond Q_R's (the radiator faced space part of it):
    # about 110 J for a 68 s deploy-B flight
    assert s['heat_shed_per_flight_j'] and all(q > 50.0 for q in s['heat_shed_per_flight_j'])
    assert s['landings_open'] == 0
    assert s['time_in_state_s']['REST_OPEN'] > 300.0, 'rest cooling once upright'
    assert s['passive']['time_in_state_s']['REST_OPEN'] == 0.0 and s['passive']['hops_completed'] == 0


def test_the_standalone_thermal_model_fed_the_recorded_history_reproduces_the_mission(run):
    _, _, s = run
    assert s['thermal_model_max_diff_k'] < 0.5
    passive = json.loads((Path(s['passive']['bag']).parent / 'summary.json').read_text())
    assert passive['thermal_model_max_diff_k'] < 0.5


def test_the_side_by_side_plot_and_the_printed_report(run):
    proc, out, s = run
    assert (out / 'plots' / 'thermal_compare.png').stat().st_size > 20_000
    assert str(out / 'plots' / 'thermal_compare.png') in s['plots']
    import re
    assert 'passive rover' in proc.stdout
    assert int(re.findall(r'thermal hops +([0-9]+)', proc.stdout)[-1]) == s['thermal_hops']

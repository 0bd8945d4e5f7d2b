"""An asteroid day through the node system (shortened: a 1-hour rotation and C = 200 J/K, so a
rest-cooling cycle spans dusk and night): the sun sensor is blind at night, the lid is closed at
night unless the rover is warm enough to shed heat, the standalone model with the same day
reproduces the temperature."""
from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
CLI = str(REPO / 'scripts/deprover')
PERIOD_S = 3600.0
SCENARIO = {'mission': {
    'name': 'day-short', 'hops': 0, 'duration_s': PERIOD_S, 'composed': True,
    'rover': {'rotation_period_s': PERIOD_S, 'site_latitude_deg': 0.0, 'local_time_start_h': 16.0},
    'node_overrides': {'plant': {'heat_capacity_j_per_k': 200.0, 'initial_temp_c': 44.0, 'truth_rate_hz': 10.0}}}}


@pytest.fixture(scope='module')
def run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp('day')
    cfg = tmp / 'mission.yaml'
    cfg.write_text(yaml.safe_dump(SCENARIO))
    out = tmp / 'out'
    proc = subprocess.run([CLI, 'mission', '--config', str(cfg), '--out', str(out)], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    return out, json.loads((out / 'summary.json').read_text())


def _elevation(t_s: float) -> float:
    from deprover_control.rover import RoverDescription
    r = RoverDescription(rotation_period_s=PERIOD_S, local_time_start_h=16.0)
    return r.sun_at(t_s)[0]


def test_the_sun_sensor_sees_the_sun_by_day_only(run):
    from deprover_sim.recording.reader import read_bag
    out, _ = run
    bag = read_bag(out / 'bag', ['/sun_sensor'], count_only=[])
    samples = [(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m.sun_visible) for m in bag.of('/sun_sensor')]
    day = [v for t, v in samples if _elevation(t) > 0.01]
    night = [v for t, v in samples if _elevation(t) < -0.01]
    assert day and night and all(day) and not any(night)


def test_at_night_the_lid_is_open_only_while_the_rover_is_warm(run):
    from deprover_control.controller import ControllerConfig
    from deprover_sim.recording.reader import read_bag
    out, s = run
    bag = read_bag(out / 'bag', ['/truth/rover_state'], count_only=[])
    truth = [(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9, m) for m in bag.of('/truth/rover_state')]
    close_below = ControllerConfig().rest_close_below_k
    night = [m for t, m in truth if _elevation(t) < 0.0]
    assert len(night) > 100
    assert any(m.radiator_exposure > 0.5 for m in night), 'rest cooling under the night sky'
    # fully open only while warmer than the close temperature: the swing back from the ground to
    # exposure 0.9 (220 -> 143 deg at 0.05 rad/s) takes about 30 s, in which it cools by up to
    # about 1.3 K at C = 200 J/K under the night sky
    assert all(m.temperature_k > close_below - 2.0 for m in night if m.radiator_exposure > 0.9), \
        'open at night below the close temperature'
    assert any(m.radiator_exposure < 0.01 and m.temperature_k < close_below + 5.0 for m in night), \
        'cool at night: closed'
    assert -30.0 < s['temperature_min_c'] and s['temperature_max_c'] < 60.0


def test_the_standalone_model_with_the_same_day_reproduces_the_mission(run):
    out, s = run
    assert s['thermal_model_max_diff_k'] < 0.5
    assert (out / 'plots' / 'asteroid_day.png').stat().st_size > 20_000

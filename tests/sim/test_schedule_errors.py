"""A mission file's schedule entries: each bad one is one message naming the entry and the field,
with its allowed values (the CLI exits 2 with it)."""
from __future__ import annotations

import pytest

from deprover_sim.errors import UsageError
from deprover_sim.mission.orchestrator import load_mission


@pytest.mark.parametrize('entry, says', [
    ('{at_s: soon}', "schedule[0].at_s = 'soon' is not a number (allowed range [0, 1e6] s)"),
    ('{at_s: -1.0}', 'schedule[0].at_s = -1.0 is outside the allowed range [0, 1e6] s'),
    ('{at_s: .nan}', 'schedule[0].at_s = nan is not a number (allowed range [0, 1e6] s)'),
    ('{when: settled, torque_nm: 0.5}', 'schedule[0].torque_nm = 0.5 is outside the allowed range (0, 0.1] N m'),
    ('{when: later}', "schedule[0].when = 'later' is not one of: settled"),
    ('{at_s: 5, when: settled}', 'must be a mapping with at_s: <sim time s> or when: settled'),
    ('{at_s: 5, torq_nm: 0.001}', 'schedule[0].torq_nm is not a key of a schedule entry (allowed: at_s, torque_nm, when)'),
])
def test_a_bad_schedule_entry_is_named(tmp_path, entry, says):
    path = tmp_path / 'm.yaml'
    path.write_text(f'mission: {{name: x, duration_s: 20, schedule: [{entry}]}}\n')
    with pytest.raises(UsageError) as err:
        load_mission(path)
    assert says in str(err.value) and '\n' not in str(err.value)


def test_a_good_schedule_loads():
    from pathlib import Path
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'm.yaml'
        path.write_text('mission: {name: x, duration_s: 200, schedule: [{when: settled}, {at_s: 120, torque_nm: 0.002}]}\n')
        assert load_mission(path).schedule == [{'when': 'settled'}, {'at_s': 120, 'torque_nm': 0.002}]


def test_a_goal_after_the_missions_end_is_named_before_anything_starts(tmp_path):
    from deprover_sim.mission.orchestrator import run
    path = tmp_path / 'm.yaml'
    path.write_text('mission: {name: x, duration_s: 300, schedule: [{when: settled}, {at_s: 400}]}\n')
    with pytest.raises(UsageError) as err:
        run(path, tmp_path / 'out', None, None, False)
    assert "schedule[1].at_s = 400 s is not before the mission's end" in str(err.value)
    assert 'duration_s = 300 s' in str(err.value) and not (tmp_path / 'out').exists()
    with pytest.raises(UsageError) as err:          # --duration shortens it: named as the flag
        run(path, tmp_path / 'out', None, 200.0, False)
    assert '(--duration = 200 s)' in str(err.value)

"""`deprover traverse-seeds`: its inputs, and the table it makes of runs (from summaries, no runs)."""
from __future__ import annotations

import json

import pytest

from deprover_sim.cli.main import main
from deprover_sim.cli.traverse_seeds import MAX_SEEDS, parse_seeds


def test_seeds_parse_as_ranges_and_lists():
    assert parse_seeds('1-3,7') == [1, 2, 3, 7]
    assert parse_seeds('5') == [5]


@pytest.mark.parametrize('argv, field', [
    (['--target-x', '-1', '--seeds', '3-1'], '--seeds'), (['--target-x', '-1', '--seeds', 'a'], '--seeds'),
    (['--target-x', '-1', '--seeds', f'0-{MAX_SEEDS - 1},{MAX_SEEDS}-{MAX_SEEDS + 1}'], '--seeds'),
    (['--target-x', 'nan'], '--target-x'), ([], '--target-x'), (['--target-x', '-1', '--jobs', '0'], '--jobs'),
    (['--target-x', '-1', '--max-hops', '0'], '--max-hops'), (['--from', '/nonexistent/x'], '--from')])
def test_a_bad_input_is_one_line_naming_the_field(argv, field, capsys):
    assert main(['traverse-seeds', *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0] and 'Traceback' not in err[0]


def test_the_table_of_earlier_runs_counts_the_reached_ones_and_survives_a_broken_summary(tmp_path, capsys):
    for seed, final in ((1, -0.97), (2, -1.3)):
        (tmp_path / f'seed{seed}').mkdir()
        (tmp_path / f'seed{seed}' / 'summary.json').write_text(json.dumps({
            'target_x_m': -1.0, 'exit_code': 0, 'reached_target': abs(final + 1.0) <= 0.1, 'final_x_m': final,
            'landings_open': 0, 'temperature_max_c': 54.0,
            'hops': [{'lifted_off': True, 'manoeuvre': 'deploy_B'}, {'lifted_off': False, 'manoeuvre': 'at_target'}]}))
    (tmp_path / 'seed3').mkdir()
    (tmp_path / 'seed3' / 'summary.json').write_text('{"trunc')     # a run killed mid-write
    assert main(['traverse-seeds', '--from', str(tmp_path), '--seeds', '1-3']) == 1    # not all reached
    table = json.loads((tmp_path / 'traverse_seeds.json').read_text())
    assert table['target_x_m'] == -1.0, 'labelled with the runs target, not the command line'
    assert (table['seeds'], table['reached']) == (3, 1)
    assert [r['hops_flown'] for r in table['runs'][:2]] == [1, 1], 'hops that lifted off'
    assert table['runs'][2]['error'] == 'no readable summary.json'
    md = (tmp_path / 'traverse_seeds.md').read_text()
    assert '| 1 | yes | -0.970 | 1 | deploy_B | 54.0 |' in md and '| 3 | no |' in md
    assert (tmp_path / 'traverse_seeds.png').stat().st_size > 5000

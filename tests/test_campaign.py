"""Dispersion campaigns (`scripts/deprover campaign`): per-sample seeds, identical reruns, resume
after an interruption, the same table on a separate `dask scheduler` + `dask worker`, and bad
input named in one line (exit 2) with nothing already computed lost."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
import yaml

from deprover_sim.campaign import runner
from deprover_sim.campaign.sample import draw, run_sample, sample_seed
from deprover_sim.campaign.spec import PARAMETERS, parse_campaign
from deprover_sim.errors import UsageError

ROOT = Path(__file__).resolve().parents[1]
CLI = str(ROOT / 'scripts' / 'deprover')
# cheap samples (the lid's hop from upright, to rest: ~0.3 s each), every kind of distribution
DOC = {'campaign': {'name': 'test', 'seed': 11, 'samples': 20, 'parameters': {
    'torque_nm': {'dist': 'normal', 'mean': 1e-3, 'std': 2e-4, 'low': 6e-4, 'high': 1.4e-3},
    'mu_static': {'dist': 'uniform', 'low': 0.45, 'high': 0.7},
    'stiffness_n_per_m': {'dist': 'loguniform', 'low': 5e3, 'high': 2e4},
    'slope_deg': {'dist': 'uniform', 'low': -5.0, 'high': 5.0},
    'gravity_g': {'dist': 'fixed', 'value': 1e-4},
    'deploy': {'dist': 'choice', 'values': ['A']}}}}
CFG = parse_campaign(DOC)


class Table(list):
    """The rows of samples.parquet; == compares the Arrow tables (NaN equal to NaN)."""

    def __init__(self, table) -> None:
        super().__init__(table.to_pylist())
        self.table = table

    def __eq__(self, other) -> bool:
        return isinstance(other, Table) and self.table.equals(other.table)


def _table(out: Path) -> Table:
    return Table(pq.read_table(out / 'samples.parquet'))


@pytest.fixture(scope='module')
def reference(tmp_path_factory) -> list[dict]:
    """The 20-sample campaign, uninterrupted, on an in-process LocalCluster."""
    out = tmp_path_factory.mktemp('ref')
    rows, figures = runner.run(CFG, out, workers=0, say=lambda s: None)
    runner.write_table(rows, out)
    assert figures['computed_samples'] == 20
    return _table(out)


def test_every_sample_has_its_own_seed_and_reruns_alone(reference):
    assert [r['index'] for r in reference] == list(range(20))
    assert len({r['sample_seed'] for r in reference}) == 20
    assert reference[7]['sample_seed'] == sample_seed(11, 7) == draw(CFG, 7)['sample_seed']
    alone = {k: v for k, v in run_sample(draw(CFG, 7)).items() if not k.startswith('_')}
    assert alone == reference[7]
    # every input is in the row, drawn within its bounds
    for r in reference:
        assert set(PARAMETERS) <= set(r)
        assert 6e-4 <= r['torque_nm'] <= 1.4e-3 and 5e3 <= r['stiffness_n_per_m'] <= 2e4 and r['gravity_g'] == 1e-4
        assert r['lifted_off'] and r['error'] == '' and r['end_reason'] == 'rest'
        assert r['landing_attitude'] in ('UPRIGHT', 'UPSIDE_DOWN', 'HINGE_SIDE', 'FAR_SIDE')


def test_a_smaller_rerun_reports_the_first_samples_only(reference, tmp_path):
    rows, _ = runner.run(CFG, tmp_path, workers=0, say=lambda s: None, stop_after=5)
    fewer = parse_campaign(DOC, samples=3)
    rows, figures = runner.run(fewer, tmp_path, workers=0, say=lambda s: None)
    assert [r['index'] for r in rows] == [0, 1, 2] and rows == reference[:3]


def test_a_rerun_of_the_campaign_gives_the_identical_table(reference, tmp_path):
    rows, _ = runner.run(CFG, tmp_path, workers=0, say=lambda s: None)
    runner.write_table(rows, tmp_path)
    assert _table(tmp_path) == reference


def test_an_interrupted_campaign_resumes_and_ends_with_the_same_table(reference, tmp_path):
    rows, figures = runner.run(CFG, tmp_path, workers=0, say=lambda s: None, stop_after=7)
    assert figures['computed_samples'] == 7
    assert len(runner.prepare_output(CFG, tmp_path)) == 7            # on disk, nothing lost
    rows, figures = runner.run(CFG, tmp_path, workers=0, say=lambda s: None)
    assert (figures['resumed_samples'], figures['computed_samples']) == (7, 13)
    runner.write_table(rows, tmp_path)
    assert _table(tmp_path) == reference
    # a third run has nothing left to do
    _, figures = runner.run(CFG, tmp_path, workers=0, say=lambda s: None)
    assert (figures['resumed_samples'], figures['computed_samples']) == (20, 0)


def test_a_separate_dask_scheduler_and_worker_give_the_same_table(reference, tmp_path):
    sched_file = tmp_path / 'scheduler.json'
    env = dict(os.environ)
    procs = [subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_scheduler', '--port', '0',
                               '--scheduler-file', str(sched_file), '--no-dashboard'],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    try:
        deadline = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())['address']
        procs.append(subprocess.Popen([sys.executable, '-m', 'distributed.cli.dask_worker', address, '--nthreads', '1',
                                       '--nworkers', '2', '--no-dashboard'],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env))
        config = tmp_path / 'campaign.yaml'
        config.write_text(yaml.safe_dump(DOC))
        out = tmp_path / 'out'
        run = subprocess.run([CLI, 'campaign', '--config', str(config), '--out', str(out), '--scheduler', address],
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, run.stderr[-2000:]
        summary = json.loads(run.stdout)
        assert summary['samples'] == 20 and summary['lifted_off_fraction'] == 1.0
        assert _table(out) == reference
        assert {Path(p).name for p in summary['plots']} == {'speed_hist.png', 'angle_hist.png', 'landing_attitude.png',
                                                             'distance_cdf.png', 'sensitivity.png'}
        rho = summary['sensitivity_spearman']['speed_mps']['torque_nm']
        assert rho > 0.8, 'the hop speed rises with the torque (v ~ sqrt(T))'
    finally:
        for p in reversed(procs):
            p.send_signal(signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.mark.parametrize('change, field', [
    ({'parameters': {'warp_factor': 3}}, 'parameters.warp_factor: unknown parameter'),
    ({'parameters': {'mu_static': {'dist': 'uniform', 'low': 0.7, 'high': 0.5}}}, 'inverted bounds'),
    ({'parameters': {'torque_nm': {'dist': 'normal', 'mean': 1e-3, 'std': -1e-4, 'low': 1e-4, 'high': 2e-3}}},
     'parameters.torque_nm.std = -0.0001: must be >= 0'),
    ({'samples': 0}, 'campaign.samples = 0'),
    ({'parameters': {'slope_deg': {'dist': 'uniform', 'low': -50, 'high': 0}}}, 'parameters.slope_deg.low = -50'),
    ({'parameters': {'mu_dynamic': {'dist': 'uniform', 'low': 0.3, 'high': 0.6}}}, 'parameters.mu_dynamic'),
    ({'parameters': {'deploy': {'dist': 'uniform', 'low': 0, 'high': 1}}}, 'parameters.deploy.dist'),
    ({'parameters': {'gravity_g': {'dist': 'gaussian'}}}, 'parameters.gravity_g.dist'),
    ({'parameters': {'mass_kg': {'dist': 'loguniform', 'low': 1.0}}}, 'parameters.mass_kg.high: missing'),
    ({'name': '../../evil'}, 'campaign.name'),
])
def test_bad_campaign_input_is_named(change, field):
    doc = json.loads(json.dumps(DOC))
    for key, value in change.items():
        if key == 'parameters':
            doc['campaign']['parameters'].update(value)
        else:
            doc['campaign'][key] = value
    with pytest.raises(UsageError, match=field.replace('.', r'\.').replace('(', r'\(')):
        parse_campaign(doc)


def test_bad_input_on_the_command_line_is_one_line_and_loses_nothing(reference, tmp_path):
    config = tmp_path / 'campaign.yaml'
    config.write_text(yaml.safe_dump(DOC))
    out = tmp_path / 'out'
    rows, _ = runner.run(CFG, out, workers=0, say=lambda s: None, stop_after=3)
    before = {p.name: p.read_bytes() for p in (out / 'parts').iterdir()}
    other = json.loads(json.dumps(DOC))
    other['campaign']['seed'] = 12
    (tmp_path / 'other.yaml').write_text(yaml.safe_dump(other))
    cases = [(['--samples', '0'], '--samples = 0'),
             (['--scheduler', 'tcp://127.0.0.1:9'], 'unreachable'),
             (['--workers', '0'], '--workers = 0'),
             (['--sample', '20'], '--sample = 20'),
             (['--config', str(tmp_path / 'other.yaml')], 'holds another campaign')]
    for extra, text in cases:
        args = [CLI, 'campaign', '--config', str(config), '--out', str(out)] + extra
        run = subprocess.run(args, capture_output=True, text=True, timeout=120)
        assert run.returncode == 2 and text in run.stderr and len(run.stderr.strip().splitlines()) == 1, run.stderr
    assert {p.name: p.read_bytes() for p in (out / 'parts').iterdir()} == before


def _interrupted_cli(tmp_path: Path, act):
    """The CLI campaign (40 samples, LocalCluster of 2 workers) acted on by `act(proc)` once its
    first part is on disk: (out, the process, the uninterrupted table, the config)."""
    doc = json.loads(json.dumps(DOC))
    doc['campaign']['samples'] = 40
    config = tmp_path / 'campaign.yaml'
    config.write_text(yaml.safe_dump(doc))
    out = tmp_path / 'out'
    # started with SIGINT ignored, as a shell starts a background job (`... &`): the CLI still
    # takes Ctrl-C (Python alone would not)
    proc = subprocess.Popen([CLI, 'campaign', '--config', str(config), '--out', str(out), '--workers', '2'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    deadline = time.monotonic() + 120
    while not list((out / 'parts').glob('part-*.parquet')) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    act(proc)
    proc.communicate(timeout=300)
    ref_out = tmp_path / 'ref'
    rows, _ = runner.run(parse_campaign(doc), ref_out, workers=0, say=lambda s: None)
    runner.write_table(rows, ref_out)
    return out, proc, _table(ref_out), config


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM], ids=['SIGINT', 'SIGTERM'])
def test_ctrl_c_keeps_what_finished_and_the_rerun_ends_with_the_same_table(tmp_path, sig):
    out, proc, reference, config = _interrupted_cli(tmp_path, lambda p: p.send_signal(sig))
    assert proc.returncode == 130
    kept = len(runner.finished(parse_campaign(yaml.safe_load(config.read_text())), out))
    assert 0 < kept < 40
    run = subprocess.run([CLI, 'campaign', '--config', str(config), '--out', str(out), '--workers', '2'],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-1500:]
    summary = json.loads(run.stdout)
    assert summary['resumed_samples'] == kept and summary['computed_samples'] == 40 - kept
    assert _table(out) == reference


def test_a_killed_worker_loses_nothing(tmp_path):
    import psutil

    on_disk = []

    def kill_a_worker(proc):
        workers = [c for c in psutil.Process(proc.pid).children(recursive=True)
                   if 'multiprocessing' in ' '.join(c.cmdline())]
        assert workers, 'the LocalCluster has worker processes'
        on_disk.append(sum(pq.read_metadata(f).num_rows for f in (tmp_path / 'out' / 'parts').glob('part-*.parquet')))
        workers[-1].kill()
    out, proc, reference, _ = _interrupted_cli(tmp_path, kill_a_worker)
    assert on_disk[0] < 40, 'killed while samples were still to run'
    assert proc.returncode == 0
    assert _table(out) == reference


def test_a_server_that_is_not_a_dask_scheduler_is_named_even_with_nothing_to_run(reference, tmp_path):
    import socket
    import threading
    listener = socket.socket()
    listener.bind(('127.0.0.1', 0))
    listener.listen()
    accepted = []
    threading.Thread(target=lambda: accepted.append(listener.accept()), daemon=True).start()   # silent, as HTTP
    address = f'tcp://127.0.0.1:{listener.getsockname()[1]}'
    with pytest.raises(UsageError, match='no Dask scheduler answers there'):
        runner.connect(address, None)
    listener.close()
    # a finished campaign rerun against a bad scheduler: named too, and the table is kept
    rows, _ = runner.run(CFG, tmp_path, workers=0, say=lambda s: None)
    with pytest.raises(UsageError, match='unreachable'):
        runner.run(CFG, tmp_path, scheduler='tcp://127.0.0.1:9', say=lambda s: None)
    assert len(runner.finished(CFG, tmp_path)) == 20

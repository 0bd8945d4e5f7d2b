"""Running a campaign on Dask, resumably.

The output folder holds `campaign.json` (the campaign's identity), `parts/*.parquet` (finished
samples, written atomically in batches as they come back) and, at the end, `samples.parquet`
(every sample, sorted by index), `summary.json` and `plots/`. A rerun with the same --out reads
the parts, skips the finished samples and runs the rest, so an interrupted campaign (Ctrl-C, a
killed worker, a killed client) continues where it stopped and ends with the same table as an
uninterrupted run. A lost worker's tasks are retried by the scheduler (`RETRIES`).
"""
from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from deprover_sim.campaign.sample import draw, error_text, no_outputs, run_sample, schema
from deprover_sim.campaign.spec import CampaignConfig
from deprover_sim.errors import UsageError

RETRIES = 1                   # a task that raised is run once more (a worker's death: the scheduler's allowed-failures)
FLUSH_S = 2.0                 # finished samples reach the disk at least this often
FLUSH_ROWS = 200              # ... or in batches of this many
CONNECT_TIMEOUT_S = 10.0      # an unreachable --scheduler is named after this long
PROBE_S = 5.0                 # ... and one that does not send its handshake within this


def _write_atomic(table: pa.Table, path: Path) -> None:
    tmp = path.with_name(path.name + '.tmp')
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _table(rows: list[dict]) -> pa.Table:
    return pa.Table.from_pylist([{k: v for k, v in r.items() if not k.startswith('_')} for r in rows], schema=schema())


def _read_parts(parts: Path) -> list[dict]:
    rows = []
    for f in sorted(parts.glob('part-*.parquet')):
        rows.extend(pq.read_table(f).to_pylist())
    return rows


def _next_part(parts: Path) -> int:
    """The number after the highest part written (never an existing one)."""
    numbers = [int(f.stem.split('-')[1]) for f in parts.glob('part-*.parquet') if f.stem.split('-')[1].isdigit()]
    return max(numbers, default=-1) + 1


def finished(cfg: CampaignConfig, out: Path) -> list[dict]:
    """The rows of this campaign's samples already in `out` (index < samples), read only."""
    done = {}
    for row in _read_parts(out / 'parts') if (out / 'parts').is_dir() else []:
        if row['index'] < cfg.samples:
            done.setdefault(row['index'], row)
    return [done[i] for i in sorted(done)]


def prepare_output(cfg: CampaignConfig, out: Path) -> list[dict]:
    """Claim `out` for this campaign; the rows already finished there (a rerun), by index."""
    if out.exists() and not out.is_dir():
        raise UsageError(f'--out {out}: is a file, not a folder (choose another)')
    ident = out / 'campaign.json'
    if out.exists() and any(out.iterdir()) and not ident.exists():
        raise UsageError(f'--out {out}: exists, is not empty and holds no campaign (choose another)')
    if ident.exists():
        try:
            held = json.loads(ident.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError):
            raise UsageError(f'--out {out}: {ident.name} is damaged (not JSON); choose another --out') from None
        if held.get('fingerprint') != cfg.fingerprint():
            raise UsageError(f'--out {out}: holds another campaign ({_differences(held, cfg.identity())} differ); '
                             f'choose another --out (nothing there was changed)')
    try:
        (out / 'parts').mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UsageError(f'--out {out}: cannot create the folder ({err.strerror})') from None
    if not ident.exists():
        tmp = ident.with_name(ident.name + '.tmp')
        tmp.write_text(json.dumps({'fingerprint': cfg.fingerprint(), **cfg.identity()}, indent=2))
        os.replace(tmp, ident)
    return finished(cfg, out)


def _differences(held: dict, ident: dict) -> str:
    """The fields in which a held campaign differs from this one (parameters by name)."""
    fields = [k for k in ('name', 'seed', 'core') if held.get(k) != ident.get(k)]
    a, b = held.get('parameters', {}), ident['parameters']
    fields += [f'parameters.{p}' for p in sorted(set(a) | set(b)) if a.get(p) != b.get(p)]
    return ', '.join(fields) or 'the fingerprint'


def _probe(scheduler: str) -> None:
    """A Dask scheduler speaks first (its handshake): anything else at the address is named."""
    import socket
    host, sep, port = scheduler.removeprefix('tcp://').rpartition(':')
    if not scheduler.startswith('tcp://') or not sep or not port.isdigit():
        raise UsageError(f'--scheduler {scheduler}: not a scheduler address (expected tcp://HOST:PORT)')
    try:
        with socket.create_connection((host.strip('[]'), int(port)), timeout=CONNECT_TIMEOUT_S) as sock:
            sock.settimeout(PROBE_S)
            if not sock.recv(8):
                raise UsageError(f'--scheduler {scheduler}: the server closed the connection: not a Dask scheduler')
    except socket.timeout:
        raise UsageError(f'--scheduler {scheduler}: no Dask scheduler answers there (nothing within '
                         f'{CONNECT_TIMEOUT_S:g} s, or a server that does not speak first)') from None
    except OSError as err:
        raise UsageError(f'--scheduler {scheduler}: unreachable ({err.strerror or err})') from None


def connect(scheduler: str | None, workers: int | None):
    """A Dask client: on `scheduler` (tcp://host:port), or on a LocalCluster of `workers`
    single-threaded worker processes (default: every core); workers=0: in this process
    (threads, for tests). Returns (client, cluster or None)."""
    from distributed import Client, LocalCluster
    if scheduler:
        _probe(scheduler)
        try:
            return Client(scheduler, timeout=f'{CONNECT_TIMEOUT_S}s'), None
        except (OSError, TimeoutError) as err:
            raise UsageError(f'--scheduler {scheduler}: unreachable ({str(err).splitlines()[0][:160]})') from None
        except Exception as err:         # noqa: BLE001  (a server that is not a Dask scheduler)
            raise UsageError(f'--scheduler {scheduler}: not a Dask scheduler ({type(err).__name__})') from None
    if workers == 0:
        cluster = LocalCluster(n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None)
    else:
        n = workers or os.cpu_count() or 1
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=40)
    return Client(cluster), cluster


class Progress:
    """One line per update: done/total, rate and ETA (on stderr via `say`)."""

    def __init__(self, total: int, already: int, say: Callable[[str], None], every_s: float = 2.0) -> None:
        self.total, self.already, self.say, self.every_s = total, already, say, every_s
        self.t0 = self.last = time.monotonic()
        self.done = 0

    def step(self) -> None:
        self.done += 1
        now = time.monotonic()
        if now - self.last < self.every_s and self.done + self.already < self.total:
            return
        self.last = now
        rate = self.done / (now - self.t0) if now > self.t0 else 0.0
        left = self.total - self.already - self.done
        eta = f'{left / rate:.0f} s' if rate > 0 else '?'
        n = self.already + self.done
        bar = '#' * int(30 * n / self.total)
        self.say(f'[campaign] [{bar:<30}] {n}/{self.total} samples, {rate:.1f} samples/s, ETA {eta}')


def run(cfg: CampaignConfig, out: Path, scheduler: str | None = None, workers: int | None = None,
        say: Callable[[str], None] = print, stop_after: int | None = None) -> tuple[list[dict], dict]:
    """Every sample of the campaign, resuming from `out`: (rows sorted by index, run figures).
    `stop_after`: return after this many new samples (a test's interruption)."""
    kept = prepare_output(cfg, out)
    done = {r['index'] for r in kept}
    todo = [i for i in range(cfg.samples) if i not in done]
    figures = {'resumed_samples': len(done), 'computed_samples': 0, 'wall_s': 0.0, 'samples_per_s': None}
    if not todo:
        if scheduler:
            _probe(scheduler)           # a bad --scheduler is named even with nothing left to run
        return kept, figures
    client, cluster = connect(scheduler, workers)
    t0 = time.monotonic()
    rows: list[dict] = []
    pending: list[dict] = []
    part = _next_part(out / 'parts')
    last_flush = time.monotonic() - FLUSH_S     # the first sample to finish reaches the disk at once
    progress = Progress(cfg.samples, len(done), say)

    def flush() -> None:
        nonlocal part, pending, last_flush
        if pending:
            _write_atomic(_table(pending), out / 'parts' / f'part-{part:06d}.parquet')
            part += 1
            pending = []
        last_flush = time.monotonic()

    try:
        from distributed import as_completed
        n_workers = len(client.scheduler_info().get('workers', {}))
        say(f'[campaign] {cfg.name}: {len(todo)} of {cfg.samples} samples to run ({len(done)} already in {out}) on '
            f'{n_workers} worker(s) at {client.scheduler.address}' + (' (none yet: waiting for workers)'
                                                                       if not n_workers else ''))
        tag = cfg.fingerprint()
        inputs = {f'sample-{tag}-{i}': draw(cfg, i) for i in todo}
        futures = client.map(run_sample, list(inputs.values()), key=list(inputs), retries=RETRIES, pure=False)
        for fut in as_completed(futures):
            try:
                row = fut.result()
            except Exception as err:     # noqa: BLE001  (e.g. its worker died every time: a row saying so)
                row = no_outputs(inputs[fut.key], error=error_text(err))
            rows.append(row)
            pending.append(row)
            progress.step()
            if len(pending) >= FLUSH_ROWS or time.monotonic() - last_flush >= FLUSH_S:
                flush()
            if stop_after is not None and len(rows) >= stop_after:
                break
    finally:
        try:
            flush()                 # whatever finished is kept, however the run ends
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    wall = time.monotonic() - t0
    figures.update(computed_samples=len(rows), wall_s=wall, samples_per_s=len(rows) / wall if wall > 0 else None)
    every = {r['index']: r for r in kept}
    for r in rows:
        every.setdefault(r['index'], {k: v for k, v in r.items() if not k.startswith('_')})
    return [every[i] for i in sorted(every) if i < cfg.samples], figures


def write_table(rows: list[dict], out: Path) -> Path:
    path = out / 'samples.parquet'
    _write_atomic(_table(rows), path)
    return path

"""`deprover traverse-seeds`: the same traverse for each sensor-noise seed, and its distribution.

Each seed is one `deprover mission --target-x M --max-hops N --seed S` in its own process (its own
bag and summary under OUT/seed<S>/), `--jobs` at a time; the table (`traverse_seeds.json`,
`traverse_seeds.md`) and a plot (`traverse_seeds.png`) come from the runs' `summary.json`.
`--from OUT` tabulates runs already made there without running anything.
"""
from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from deprover_sim.errors import UsageError
from deprover_sim.mission.orchestrator import TARGET_TOLERANCE_M as TOLERANCE_M

MAX_JOBS = 8
MAX_SEEDS = 10_000


def parse_seeds(text: str) -> list[int]:
    """'1-10' or '1,4,7' (or a mix) -> the seeds, each in [0, 2^31)."""
    seeds: list[int] = []
    for part in text.split(','):
        lo, sep, hi = part.strip().partition('-')
        try:
            a = int(lo)
            b = int(hi) if sep else a
        except ValueError:
            raise UsageError(f'--seeds {text!r}: expected A-B or A,B,C (integers in [0, 2^31))') from None
        if not (0 <= a <= b < 2 ** 31) or b - a >= MAX_SEEDS:
            raise UsageError(f'--seeds {text!r}: each seed in [0, 2^31), ranges ascending, at most {MAX_SEEDS} seeds')
        seeds.extend(range(a, b + 1))
        if len(seeds) > MAX_SEEDS:
            raise UsageError(f'--seeds {text!r}: at most {MAX_SEEDS} seeds')
    return sorted(set(seeds))


def _row(seed: int, summary: dict | None, code: int | None) -> dict:
    if summary is None:
        return {'seed': seed, 'exit_code': code, 'reached_target': False, 'error': 'no readable summary.json'}
    hops = [h for h in summary.get('hops', []) if h.get('lifted_off')]
    return {'seed': seed, 'exit_code': summary.get('exit_code', code), 'reached_target': summary.get('reached_target'),
            'final_x_m': summary.get('final_x_m'), 'hops_flown': len(hops),
            'landings_open': summary.get('landings_open'),
            'manoeuvres': [h.get('manoeuvre') for h in hops],
            'temperature_max_c': summary.get('temperature_max_c'), 'wall_time_s': summary.get('wall_time_s')}


def _run_one(seed: int, args: argparse.Namespace, out: Path) -> dict:
    run_dir = out / f'seed{seed}'
    cmd = [sys.executable, '-m', 'deprover_sim.cli.main', 'mission', '--target-x', repr(args.target_x),
           '--max-hops', str(args.max_hops), '--seed', str(seed), '--out', str(run_dir)]
    if args.composed:
        cmd.append('--composed')
    t0 = time.monotonic()
    with open(out / f'seed{seed}.log', 'w') as log:
        code = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT).returncode
    row = _row(seed, _load(run_dir), code)
    print(f'[traverse-seeds] seed {seed}: exit {code}, final x {row.get("final_x_m", math.nan):+.3f} m, '
          f'{row.get("hops_flown", 0)} hops flown, {time.monotonic() - t0:.0f} s wall', flush=True)
    return row


def _load(run_dir: Path) -> dict | None:
    """The run's summary.json, None if it is missing or unreadable (a run killed mid-write)."""
    try:
        return json.loads((run_dir / 'summary.json').read_text())
    except (OSError, ValueError):
        return None


def tabulate(rows: list[dict], target_x_m: float, max_hops: int) -> dict:
    """The distribution over seeds: how many reached, hops flown, final x spread."""
    reached = [r for r in rows if r.get('reached_target')]
    hops = sorted(r['hops_flown'] for r in reached)
    finals = [r['final_x_m'] for r in rows if isinstance(r.get('final_x_m'), (int, float))]
    return {'target_x_m': target_x_m, 'max_hops': max_hops, 'seeds': len(rows), 'reached': len(reached),
            'landings_open': sum(int(r.get('landings_open') or 0) for r in rows),
            'hops_to_reach_median': hops[len(hops) // 2] if hops else None,
            'hops_to_reach_max': hops[-1] if hops else None,
            'final_x_min_m': min(finals) if finals else None, 'final_x_max_m': max(finals) if finals else None,
            'runs': rows}


def markdown(table: dict) -> str:
    lines = [f"Traverse to x = {table['target_x_m']:g} m (within {TOLERANCE_M:g} m, at most {table['max_hops']} hops): "
             f"{table['reached']} of {table['seeds']} seeds reached, {table['landings_open']} landings with the lid open.",
             '', '| seed | reached | final x [m] | hops flown | manoeuvres | max T [degC] |', '|---|---|---|---|---|---|']
    for r in table['runs']:
        fx = r.get('final_x_m')
        tmax = r.get('temperature_max_c')
        if fx is None:
            lines.append(f"| {r['seed']} | no | - | - | {r.get('error', '-')} | - |")
            continue
        lines.append(f"| {r['seed']} | {'yes' if r.get('reached_target') else 'no'} | {fx:+.3f} | "
                     f"{r.get('hops_flown', '-')} | {', '.join(r.get('manoeuvres') or [])} | "
                     f"{f'{tmax:.1f}' if tmax is not None else '-'} |")
    return '\n'.join(lines) + '\n'


def plot(table: dict, path: Path) -> str:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    rows = [r for r in table['runs'] if r.get('final_x_m') is not None]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    t = table['target_x_m']
    ax1.axhspan(t - TOLERANCE_M, t + TOLERANCE_M, color='#c8f0c8', label=f'target +- {TOLERANCE_M:g} m')
    ax1.scatter([r['seed'] for r in rows], [r['final_x_m'] for r in rows],
                c=['C2' if r.get('reached_target') else 'C3' for r in rows], zorder=3)
    ax1.set_xlabel('seed')
    ax1.set_ylabel('true final x [m]')
    ax1.legend(fontsize=7)
    ax1.grid(alpha=0.3)
    ax2.bar([r['seed'] for r in rows], [r.get('hops_flown', 0) for r in rows],
            color=['C2' if r.get('reached_target') else 'C3' for r in rows])
    ax2.set_xlabel('seed')
    ax2.set_ylabel('hops flown')
    ax2.grid(alpha=0.3, axis='y')
    fig.suptitle(f"Traverse to x = {t:g} m: {table['reached']} of {table['seeds']} seeds reached (green)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def _traverse_seeds(args: argparse.Namespace) -> int:
    if args.target_x is None and not args.from_dir:
        raise UsageError('--target-x is required (the traverse target [m], in [-1e4, 1e4])')
    if args.target_x is None:
        args.target_x = math.nan          # taken from the runs' summaries
    elif not (math.isfinite(args.target_x) and abs(args.target_x) <= 1e4):
        raise UsageError(f'--target-x = {args.target_x} is outside the allowed range [-1e4, 1e4] m')
    if not 1 <= args.max_hops <= 1000:
        raise UsageError(f'--max-hops = {args.max_hops} is outside the allowed range [1, 1000]')
    if not 1 <= args.jobs <= MAX_JOBS:
        raise UsageError(f'--jobs = {args.jobs} is outside the allowed range [1, {MAX_JOBS}]')
    seeds = parse_seeds(args.seeds)
    if args.from_dir:
        out = Path(args.from_dir)
        if not out.is_dir():
            raise UsageError(f'--from {out}: no such folder (the OUT of an earlier traverse-seeds run)')
    else:
        out = Path(args.out or f'out/traverse-seeds-{time.strftime("%Y%m%d-%H%M%S")}')
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise UsageError(f'--out {out}: cannot create it ({err.strerror})') from None
    if args.from_dir:
        rows = [_row(s, _load(out / f'seed{s}'), None) for s in seeds]
        # label the table with what the runs were given, not this command line's flags
        given = [_load(out / f'seed{s}') for s in seeds]
        targets = {g.get('target_x_m') for g in given if g}
        if len(targets) == 1:
            args.target_x = float(targets.pop())
    else:
        print(f'[traverse-seeds] {len(seeds)} runs to x = {args.target_x:g} m, {args.jobs} at a time; output {out}',
              flush=True)
        with ThreadPoolExecutor(args.jobs) as pool:
            rows = list(pool.map(lambda s: _run_one(s, args, out), seeds))
    table = tabulate(rows, args.target_x, args.max_hops)
    try:
        (out / 'traverse_seeds.json').write_text(json.dumps(table, indent=2, default=float))
        (out / 'traverse_seeds.md').write_text(markdown(table))
        table['plot'] = plot(table, out / 'traverse_seeds.png')
    except OSError as err:
        raise UsageError(f'--out {out}: cannot write the table ({err.strerror})') from None
    print(markdown(table))
    print(f'[traverse-seeds] {out / "traverse_seeds.json"}, {out / "traverse_seeds.md"}, {table["plot"]}')
    return 0 if table['reached'] == table['seeds'] else 1


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('traverse-seeds', help='the same traverse for each sensor-noise seed; the distribution')
    p.add_argument('--target-x', type=float, metavar='M', help='traverse target x [m] (required unless --from)')
    p.add_argument('--seeds', default='1-10', help="seeds: 'A-B' or 'A,B,C' (default 1-10)")
    p.add_argument('--max-hops', type=int, default=20, metavar='N', help='hop budget per run (20)')
    p.add_argument('--jobs', type=int, default=2, help=f'runs at a time [1, {MAX_JOBS}] (2)')
    p.add_argument('--composed', action='store_true', help='each run with every node in one process')
    p.add_argument('--out', help='output folder (default: out/traverse-seeds-<date>-<time>)')
    p.add_argument('--from', dest='from_dir', metavar='OUT', help='tabulate the runs already in OUT (run nothing)')
    p.set_defaults(func=_traverse_seeds)

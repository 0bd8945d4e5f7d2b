"""`deprover campaign`: a dispersion campaign (Monte Carlo over the uncertain parameters) on Dask.

    deprover campaign --config FILE [--samples N] [--scheduler tcp://host:8786] [--workers N]
                      [--out DIR] [--sample K]

Runs on a LocalCluster of this machine's cores by default, or on a running scheduler (whose
workers need only the project installed: `source scripts/env.sh; dask worker tcp://host:8786`).
Rerun with the same --out to continue an interrupted campaign. `--sample K` reruns sample K
alone and prints its row (no Dask, nothing written).
"""
from __future__ import annotations

import argparse
import json
import signal
import sys
import time
from pathlib import Path

from deprover_sim.errors import UsageError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser('campaign', help='dispersion campaign: Monte Carlo hops over uncertain parameters on Dask '
                                        '(Parquet table, summary, plots; resumable)')
    p.add_argument('--config', required=True, help='campaign YAML (example: ros2_ws/src/deprover_sim/config/'
                                                   'campaign.yaml; parameters and ranges: deprover_sim/campaign/spec.py)')
    p.add_argument('--samples', type=int, help='number of samples (overrides the YAML)')
    p.add_argument('--scheduler', metavar='ADDR', help='an existing Dask scheduler, e.g. tcp://host:8786 '
                                                       '(default: a LocalCluster on this machine)')
    p.add_argument('--workers', type=int, metavar='N', help='LocalCluster worker processes (default: every core)')
    p.add_argument('--out', help='output folder (default: out/campaign-<name>); rerun with it to resume')
    p.add_argument('--sample', type=int, metavar='K', help='rerun sample K alone; print its row as JSON')
    p.set_defaults(func=_campaign)


def _campaign(args: argparse.Namespace) -> int:
    from deprover_sim.campaign import report, runner
    from deprover_sim.campaign.sample import draw, run_sample
    from deprover_sim.campaign.spec import load_campaign
    cfg = load_campaign(Path(args.config), args.samples)
    if args.workers is not None and not 1 <= args.workers <= 256:
        raise UsageError(f'--workers = {args.workers}: expected an integer in [1, 256]')
    if args.sample is not None:
        if not 0 <= args.sample < cfg.samples:
            raise UsageError(f'--sample = {args.sample}: expected an index in [0, {cfg.samples - 1}]')
        row = run_sample(draw(cfg, args.sample))
        print(json.dumps({k: v for k, v in row.items() if not k.startswith('_')}, indent=2, default=str))
        return 0
    out = Path(args.out) if args.out else Path('out') / f'campaign-{cfg.name}'

    def say(text: str) -> None:
        print(text, file=sys.stderr, flush=True)

    # Ctrl-C and SIGTERM stop the campaign keeping what finished, also when started in the
    # background by a shell (`... &`: SIGINT inherited ignored, and Python would not handle it)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    t0 = time.monotonic()
    try:
        rows, figures = runner.run(cfg, out, args.scheduler, args.workers, say)
    except KeyboardInterrupt:
        kept = len(runner.finished(cfg, out))
        say(f'[campaign] interrupted: {kept} of {cfg.samples} samples kept in {out}; rerun the same command to '
            f'continue')
        return 130
    table = runner.write_table(rows, out)
    summary = report.summarize(rows, cfg)
    summary.update(figures, table=str(table), total_wall_s=time.monotonic() - t0)
    summary['plots'] = report.plot(rows, cfg, out / 'plots')
    (out / 'summary.json').write_text(json.dumps(summary, indent=2, default=float))
    lo = summary['speed_mps']
    say(f'[campaign] {cfg.samples} samples: lifted off {summary["lifted_off_fraction"] or 0.0:.1%}, escape exceeded '
        f'{summary["escape_exceeded"]}, speed p50 {lo.get("p50", float("nan")) * 1e3:.2f} mm/s; errors '
        f'{summary["errors"]}; table {table}, summary {out / "summary.json"}, plots {out / "plots"}')
    print(json.dumps(summary, indent=2, default=float))
    return 0

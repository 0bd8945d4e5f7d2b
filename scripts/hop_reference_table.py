#!/usr/bin/env python3
"""Re-measure the convergence table of tests/test_hop_reference.py (REF, RHS_EVALS and the
tight rtol pins) after a deliberate change of the hop physics or numerics:

    source scripts/env.sh && python scripts/hop_reference_table.py [--tight]

Prints each case at rtol 1e-6, 1e-7, 1e-8 in the REF layout, the right-hand-side evaluations
at 1e-6, the bounce branch of the nominal hop to rest, and with --tight the nominal lift-off at
rtol 1e-9, 1e-10, 3e-11. Paste what changed into the test and say why in the commit.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / 'tests'))

import test_hop_reference as ref  # noqa: E402


def main() -> int:
    rtols = (1e-6, 1e-7, 1e-8)
    evals = {}
    for case, quantities in ref.REF.items():
        runs = [ref.probed_run(case, rtol=r, budget_factor=1e3) for r in rtols]
        evals[case] = runs[0][1].rhs_evals
        print(f"    '{case}': dict(")
        for key in quantities:
            vals = [ref._quantity(sim, res, key) for sim, res in runs]
            change = max(abs(vals[0] - vals[1]), abs(vals[1] - vals[2]))
            print(f"        {key}=({vals[0]:.11g}, {vals[1]:.11g}, {vals[2]:.11g}),   # change {change:.2g}")
        print('    ),')
        if case == 'nominal':
            for r, (sim, res) in zip(rtols, runs):
                print(f'    # rtol {r:g}: {res.bounces} bounces, rest at {res.rest_x_m * 1e3:.2f} mm, '
                      f'{res.rest_time_s:.2f} s')
    print('RHS_EVALS =', evals)
    if '--tight' in sys.argv:
        for r in (1e-9, 1e-10, 3e-11):
            sim, res = ref.probed_run('nominal', rtol=r, budget_factor=1e3)
            print(f'nominal rtol {r:g}: speed {res.speed_mps:.12g} m/s, angle {res.hop_angle_deg:.9g} deg, '
                  f'lift-off {res.liftoff_time_s:.9g} s, {res.bounces} bounces, rest {res.rest_x_m * 1e3:.2f} mm '
                  f'at {res.rest_time_s:.2f} s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())

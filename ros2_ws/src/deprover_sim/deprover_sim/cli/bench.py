"""`deprover bench`: wall-clock figures of the expensive parts (printed, never asserted in tests).

Each section is a function returning a dict of figures; `--json` prints them merged into one
object. Times are the best of a few repetitions (the least disturbed by the other core's load).
"""
from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable

import numpy as np


def _best_of(fn: Callable[[], object], repeat: int) -> tuple[float, object]:
    best, out = float('inf'), None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


_FIRST_HOP = ('import time; t = time.perf_counter(); from deprover_sim.hop.geometry import uniform_rover; '
              'from deprover_sim.hop.simulation import nominal_config, simulate_hop; '
              'simulate_hop(nominal_config(uniform_rover(), 1e-3, to_rest=False)); '
              't1 = time.perf_counter(); simulate_hop(nominal_config(uniform_rover(), 1e-3, to_rest=False)); '
              'print(t1 - t, time.perf_counter() - t1)')


def _first_call() -> dict:
    """The nominal hop's first call in a fresh process (imports included): with the compiled core
    loaded from its disk cache, compiled from scratch (an empty cache), and in plain Python
    (DEPROVER_PYTHON_CORE=1: the second call is the Python core's hop)."""
    import subprocess
    import sys
    import tempfile

    def run(**env: str) -> tuple[float, float]:
        out = subprocess.run([sys.executable, '-c', _FIRST_HOP], capture_output=True, text=True, check=True,
                             env={**os.environ, **env})
        first, second = out.stdout.split()
        return float(first), float(second)
    run()                               # the disk cache exists from here on
    cached, _ = run()
    with tempfile.TemporaryDirectory() as empty:
        cold, _ = run(NUMBA_CACHE_DIR=empty)
    python_first, python_s = run(DEPROVER_PYTHON_CORE='1')
    return {'hop_first_call_wall_s': cached, 'hop_first_call_compile_wall_s': cold,
            'hop_first_call_python_wall_s': python_first, 'hop_python_wall_s': python_s}


def bench_hop(repeat: int) -> dict:
    from deprover_sim.hop.geometry import uniform_rover
    from deprover_sim.hop.simulation import nominal_config, simulate_hop
    from deprover_sim.hop.studies import RoverParams, torque_sweep
    geo = uniform_rover()
    hop_s, r = _best_of(lambda: simulate_hop(nominal_config(geo, 1e-3, to_rest=False)), repeat)
    rest_s, r_rest = _best_of(lambda: simulate_hop(nominal_config(geo, 1e-3, to_rest=True)), max(1, repeat // 2))
    torques = np.logspace(-6, -1, 11)
    sweep1_s, _ = _best_of(lambda: torque_sweep(RoverParams(), torques, workers=1, refine_min=False), 1)
    sweep_s, _ = _best_of(lambda: torque_sweep(RoverParams(), torques, workers=os.cpu_count(), refine_min=False),
                          max(1, repeat // 2))
    refined_s, _ = _best_of(lambda: torque_sweep(RoverParams(), torques, workers=os.cpu_count()), 1)
    first = _first_call()
    return {
        **first, 'hop_python_over_compiled': first['hop_python_wall_s'] / hop_s,
        'hop_wall_s': hop_s, 'hop_rhs_evals': r.rhs_evals, 'hop_steps': r.steps,
        'hop_us_per_rhs_eval': 1e6 * hop_s / r.rhs_evals,
        'hop_to_rest_wall_s': rest_s, 'hop_to_rest_rhs_evals': r_rest.rhs_evals, 'hop_to_rest_bounces': r_rest.bounces,
        'torque_sweep_points': len(torques), 'torque_sweep_wall_s': sweep_s,
        'torque_sweep_one_core_wall_s': sweep1_s, 'torque_sweep_parallel_speedup': sweep1_s / sweep_s,
        'torque_sweep_with_min_torque_refinement_wall_s': refined_s,
        'cores': os.cpu_count(),
    }


def bench_thermal(repeat: int) -> dict:
    from deprover_sim.thermal.history import MAP_LE_M, MAP_QR_W, MODELS, run_histories, run_history
    from deprover_sim.thermal.model import ThermalParams
    p = ThermalParams()
    passive_s, _ = _best_of(lambda: run_history(p, 'passive'), repeat)
    deploy_s, _ = _best_of(lambda: run_history(p, 'deployment'), repeat)
    grid = p.with_(radiator_side_m=MAP_LE_M[:, None], internal_heat_w=MAP_QR_W[None, :])
    map_s, _ = _best_of(lambda: run_histories(grid, MODELS), max(1, repeat // 2))
    return {'thermal_history_wall_s': max(passive_s, deploy_s), 'thermal_history_passive_wall_s': passive_s,
            'thermal_history_deployment_wall_s': deploy_s, 'thermal_map_wall_s': map_s,
            'thermal_map_designs': int(MAP_LE_M.size * MAP_QR_W.size)}


def bench_graph(repeat: int) -> dict:
    from deprover_sim.cli.bench_graph import (graph_ticks_per_s, ring_roundtrips_per_s,
                                              ring_roundtrips_per_s_multiprocess)
    import statistics

    def median3(fn, **kw) -> float:       # the figures are medians of 3
        return statistics.median(fn(**kw) for _ in range(3))
    ring = median3(ring_roundtrips_per_s, executor='events')
    ring_single = median3(ring_roundtrips_per_s, executor='single')
    ring_multi = median3(ring_roundtrips_per_s_multiprocess)
    multi = graph_ticks_per_s(composed=False)
    composed = graph_ticks_per_s(composed=True)
    return {'ring_roundtrips_per_s': ring, 'ring_roundtrips_per_s_single_threaded': ring_single,
            'ring_roundtrips_per_s_multiprocess': ring_multi,
            'graph_ticks_per_s_multiprocess': multi, 'graph_ticks_per_s_composed': composed,
            'graph_control_rate_hz': 50.0,
            'graph_rtf_multiprocess': multi / 50.0, 'graph_rtf_composed': composed / 50.0,
            'graph_rtf_inprocess': composed / 50.0,          # the composed graph is the in-process one
            'graph_multiprocess_vs_ring_ceiling': multi / (ring_multi / 5.0) if ring_multi else None,
            'graph_composed_vs_ring_ceiling': composed / (ring / 5.0) if ring else None}


def bench_mission(repeat: int) -> dict:
    from deprover_sim.cli.bench_graph import mission_3h, mission_rtf, recorder_msgs_per_s, rerun_identical
    out = recorder_msgs_per_s()
    out.update(mission_rtf())
    out.update(mission_3h(composed=False))
    out.update(mission_3h(composed=True))
    out['rerun_identical'] = rerun_identical()
    return out


def bench_tick(repeat: int) -> dict:
    from deprover_sim.cli.bench_tick import tick_profile
    return tick_profile()


def bench_foxglove(repeat: int) -> dict:
    from deprover_sim.cli.bench_graph import live_view_cost
    return live_view_cost()


def bench_campaign(repeat: int) -> dict:
    """The default campaign (config/campaign.yaml) on a LocalCluster of every core and of one
    worker process (start-up excluded: samples/s over the samples), and 1000 samples on all cores."""
    import tempfile
    from pathlib import Path

    from deprover_sim.campaign import runner
    from deprover_sim.campaign.spec import load_campaign
    from deprover_sim.mission.orchestrator import default_mission_file
    # 200 samples: hops to rest vary 10x in cost, so a short run measures its last long sample
    cfg = load_campaign(default_mission_file('campaign.yaml'), samples=200)
    out = {}
    for key, workers in (('campaign_samples_per_s', os.cpu_count() or 1), ('campaign_samples_per_s_one_process', 1)):
        with tempfile.TemporaryDirectory() as tmp:
            _, figures = runner.run(cfg, Path(tmp), workers=workers, say=lambda s: None)
        out[key] = figures['samples_per_s']
    out['campaign_parallel_speedup'] = out['campaign_samples_per_s'] / out['campaign_samples_per_s_one_process']
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.monotonic()
        runner.run(load_campaign(default_mission_file('campaign.yaml'), samples=1000), Path(tmp), say=lambda s: None)
        out['campaign_1000_wall_s'] = time.monotonic() - t0
    return out


SECTIONS: dict[str, Callable[[int], dict]] = {'hop': bench_hop, 'thermal': bench_thermal, 'graph': bench_graph,
                                              'mission': bench_mission, 'campaign': bench_campaign,
                                              'foxglove': bench_foxglove, 'tick': bench_tick}

LABELS = {
    'hop_wall_s': 'nominal hop, start to first touchdown, compiled core [s]',
    'hop_first_call_wall_s': '  first call in a fresh process, imports and cached core load included [s]',
    'hop_first_call_compile_wall_s': '  the same with an empty cache (numba compiles) [s]',
    'hop_first_call_python_wall_s': '  the same in plain Python (DEPROVER_PYTHON_CORE=1) [s]',
    'hop_python_wall_s': '  the nominal hop in plain Python [s]',
    'hop_python_over_compiled': '  plain Python / compiled (ratio)',
    'hop_rhs_evals': '  right-hand-side evaluations',
    'hop_us_per_rhs_eval': '  wall per evaluation, integrator included [us]',
    'hop_to_rest_wall_s': 'nominal hop to rest, bounces included [s]',
    'torque_sweep_wall_s': '11-point torque sweep, all cores [s]',
    'torque_sweep_one_core_wall_s': '11-point torque sweep, one core [s]',
    'torque_sweep_parallel_speedup': '  parallel speed-up (ratio)',
    'torque_sweep_with_min_torque_refinement_wall_s': '  plus 3 parallel rounds narrowing the min torque [s]',
    'thermal_history_wall_s': '3-hour thermal history, slower model [s]',
    'thermal_history_passive_wall_s': '  passive [s]',
    'thermal_history_deployment_wall_s': '  deployment [s]',
    'thermal_map_wall_s': 'thermal-map, 99 designs x 3 models (passive, deployment, thermostat), 3 h [s]',
    'ring_roundtrips_per_s': 'bare 4-node ring of std_msgs/Header, one process, EventsExecutor [round trips/s]',
    'ring_roundtrips_per_s_single_threaded': '  the same, SingleThreadedExecutor [round trips/s]',
    'ring_roundtrips_per_s_multiprocess': 'bare 4-node ring, 4 processes, EventsExecutor [round trips/s]',
    'graph_ticks_per_s_multiprocess': 'lockstep graph at 50 Hz, one process per node [ticks/s]',
    'graph_ticks_per_s_composed': 'lockstep graph at 50 Hz, composed (one process) [ticks/s]',
    'graph_multiprocess_vs_ring_ceiling': '  vs the 4-process ring ceiling at 5 hops a tick (ratio)',
    'graph_composed_vs_ring_ceiling': '  vs the 1-process ring ceiling at 5 hops a tick (ratio)',
    'mission_3h_wall_s': '3-hour mission, 7 hops, recorded, one process per node [s]',
    'mission_3h_rtf': '  its real-time factor [x real time]',
    'mission_3h_wall_s_composed': '3-hour mission, composed [s]',
    'mission_3h_rtf_composed': '  its real-time factor [x real time]',
    'rerun_identical': 'two runs of a scenario record identical streams',
    'recorder_msgs_per_s': 'bag recorder, none lost [messages/s]',
    'campaign_samples_per_s': 'campaign (config/campaign.yaml, hops to rest), LocalCluster, all cores [samples/s]',
    'campaign_samples_per_s_one_process': '  one worker process [samples/s]',
    'campaign_parallel_speedup': '  all cores vs one (ratio)',
    'campaign_1000_wall_s': '  1000 samples on all cores, start-up included [s]',
    'live_view_rtf_plain': '300 s one-hop mission, no live view [x real time]',
    'live_view_rtf_foxglove': '  with --foxglove, no client [x real time]',
    'live_view_rtf_foxglove_stalled_viewer': '  with a client on every channel that never reads [x real time]',
    'live_view_rtf_ratio': '  with / without the live view, no client (ratio)',
    'mission_rtf': 'default mission through the orchestrator [x real time]',
    'tick_inprocess_ticks_per_s': 'composed graph in this process, 50 Hz hop, callbacks timed [ticks/s]',
    'tick_us_per_tick': '  wall time a tick [us]',
    'tick_us_in_callbacks': '  of it in subscription and timer callbacks [us]',
    'tick_us_by_callback': '  per callback [us a tick]',
    'mission_wall_s': '  its wall time, start-up and analysis included [s]',
}


def register(sub) -> None:
    p = sub.add_parser('bench', help='benchmarks: wall times and ratios')
    p.add_argument('--only', choices=sorted(SECTIONS), action='append', help='run only these sections')
    p.add_argument('--repeat', type=int, default=5, help='repetitions per timing of the hop, thermal and graph '
                                                         'sections (best is reported); missions run once')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.set_defaults(func=cmd_bench)


def cmd_bench(args: argparse.Namespace) -> int:
    from deprover_sim.errors import UsageError
    if not 1 <= args.repeat <= 100:
        raise UsageError(f'repeat = {args.repeat} is outside the allowed range [1, 100]')
    out: dict = {}
    for name in args.only or list(SECTIONS):
        if not args.json:
            print(f'[bench] {name} ...', flush=True)
        out.update(SECTIONS[name](args.repeat))
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            label = LABELS.get(k, k)
            print(f'  {label:<52} {v:.4g}' if isinstance(v, float) else f'  {label:<52} {v}')
    return 0

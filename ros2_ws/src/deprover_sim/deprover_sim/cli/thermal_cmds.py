"""`deprover thermal | thermal-sweep | thermal-map | thresholds`: the paper's thermal studies.

Degrees and degC at this edge only; everything inside is SI (rad, K).
"""
from __future__ import annotations

import argparse
import math

import numpy as np

from deprover_control.units import ZERO_C_K
from deprover_sim.errors import ParameterError, UsageError

from deprover_sim.thermal.history import (MAP_LE_M, MAP_QR_W, MAX_STEPS, SWEEP_LE_M,  # noqa: E402
                                          SWEEP_QR_W, min_dt_s)

def _kelvin_to_c(k: float) -> float:
    return k - ZERO_C_K


def _same(v: float) -> float:
    return v


# field of ThermalParams -> (the command-line flag that sets it, its unit, SI -> that unit): the
# error messages speak the flag's language
FLAGS = {'radiator_side_m': ('--le', 'm', _same), 'internal_heat_w': ('--qr', 'W', _same),
         'ground_temp_k': ('--surface-temp-c', 'degC', _kelvin_to_c),
         'sun_elevation_rad': ('--sun-elev-deg', 'deg', math.degrees),
         'sun_azimuth_rad': ('--sun-azimuth-deg', 'deg', math.degrees),
         'initial_temp_k': ('--initial-temp-c', 'degC', _kelvin_to_c),
         'tumble_rate_radps': ('--tumble-rate-deg', 'deg/s', math.degrees),
         'temp_max_k': ('--t-max-c', 'degC', _kelvin_to_c), 'temp_min_k': ('--t-min-c', 'degC', _kelvin_to_c),
         'osr_emissivity': ('--osr-emissivity', '', _same), 'osr_absorptivity': ('--osr-absorptivity', '', _same),
         'ground_emissivity': ('--ground-emissivity', '', _same), 'albedo': ('--albedo', '', _same),
         'heat_capacity_j_per_k': ('--heat-capacity', 'J/K', _same),
         'solar_flux_w_m2': ('--solar-flux', 'W/m^2', _same)}


def _restated(err: ParameterError, value) -> str:
    """The error in the flag's terms: '--sun-elev-deg = 200 deg is outside ... [-90, 90]'."""
    flag, unit, from_si = FLAGS[err.field]
    unit = f' {unit}' if unit else ''
    if err.bounds is None:
        return f'{flag} = {value!r}{unit} is not a finite number' if 'finite' in str(err) else f'{flag}: {err}'
    lo, hi, lb, rb = err.bounds
    note = f' ({err.note})' if err.note else ''
    return (f'{flag} = {value!r}{unit} is outside the allowed range {lb}{from_si(lo):.6g}, {from_si(hi):.6g}{rb}'
            f'{note}')


def _flag_value(args: argparse.Namespace, field: str):
    return getattr(args, FLAGS[field][0][2:].replace('-', '_'), None)


def run_thermal(fn, args: argparse.Namespace, *a, exclude: set[str] = frozenset(), **kw):
    """fn(*a, **kw) with its parameter errors restated in the command's flags (not for the
    fields in `exclude`: values the command set itself, such as a sweep's grid)."""
    try:
        return fn(*a, **kw)
    except ParameterError as err:
        if err.field not in FLAGS or err.field in exclude or _flag_value(args, err.field) is None:
            raise
        raise ParameterError(_restated(err, _flag_value(args, err.field)), field=err.field) from err


def add_thermal_args(p: argparse.ArgumentParser, design: bool = True) -> None:
    if design:
        p.add_argument('--le', type=float, default=0.2, metavar='M', help='radiator side L_E [m] (0.2)')
        p.add_argument('--qr', type=float, default=4.0, metavar='W', help='internal heat Q_R [W] (4)')
    p.add_argument('--surface-temp-c', type=float, default=140.0, metavar='C', help='asteroid surface [degC] (140)')
    p.add_argument('--sun-elev-deg', type=float, default=60.0, metavar='D', help='sun elevation lambda [deg] (60)')
    p.add_argument('--sun-azimuth-deg', type=float, default=85.0, metavar='D',
                   help='sun azimuth psi from the direction of travel [deg] (85)')
    p.add_argument('--initial-temp-c', type=float, default=30.0, metavar='C', help='initial temperature [degC] (30)')
    p.add_argument('--tumble-rate-deg', type=float, default=30.0, metavar='D', help='tumble rate [deg/s] (30)')
    p.add_argument('--t-max-c', type=float, default=60.0, metavar='C', help='allowable maximum [degC] (60)')
    p.add_argument('--t-min-c', type=float, default=-30.0, metavar='C', help='allowable minimum [degC] (-30)')
    p.add_argument('--osr-emissivity', type=float, default=0.8, help='OSR IR emissivity, (0, 1] (0.8)')
    p.add_argument('--osr-absorptivity', type=float, default=0.1, help='OSR solar absorptivity, [0, 1] (0.1)')
    p.add_argument('--ground-emissivity', type=float, default=0.9, help='surface IR emissivity, (0, 1] (0.9)')
    p.add_argument('--albedo', type=float, default=0.1, help='surface albedo, [0, 1] (0.1)')
    p.add_argument('--solar-flux', type=float, default=1515.0, metavar='W/M2', help='solar flux [W/m^2] (1515)')
    p.add_argument('--heat-capacity', type=float, default=1000.0, metavar='J/K', help='heat capacity C [J/K] (1000)')


def thermal_params(args: argparse.Namespace, **override):
    from deprover_sim.thermal.model import ThermalParams
    values = dict(radiator_side_m=getattr(args, 'le', 0.2), internal_heat_w=getattr(args, 'qr', 4.0),
                  ground_temp_k=args.surface_temp_c + ZERO_C_K, sun_elevation_rad=math.radians(args.sun_elev_deg),
                  sun_azimuth_rad=math.radians(args.sun_azimuth_deg), initial_temp_k=args.initial_temp_c + ZERO_C_K,
                  tumble_rate_radps=math.radians(args.tumble_rate_deg), temp_max_k=args.t_max_c + ZERO_C_K,
                  temp_min_k=args.t_min_c + ZERO_C_K, osr_emissivity=args.osr_emissivity,
                  osr_absorptivity=args.osr_absorptivity, ground_emissivity=args.ground_emissivity,
                  albedo=args.albedo, solar_flux_w_m2=args.solar_flux, heat_capacity_j_per_k=args.heat_capacity)
    values.update(override)
    return run_thermal(ThermalParams, args, exclude=set(override), **values)


def _check_duration(args: argparse.Namespace) -> None:
    if not (math.isfinite(args.duration) and 0 < args.duration <= 30 * 86400):
        raise UsageError(f'--duration = {args.duration!r} s is outside the allowed range (0, 2592000]')
    if not (math.isfinite(args.dt) and 0 < args.dt <= 60):
        raise UsageError(f'--dt = {args.dt!r} s is outside the allowed range (0, 60]')
    steps = math.ceil(args.duration / args.dt)
    if steps > MAX_STEPS:
        raise UsageError(f'--dt = {args.dt!r} s gives {steps} steps over --duration {args.duration:g} s; at most '
                         f'{MAX_STEPS} (--dt >= {min_dt_s(args.duration):g} s)')


def _scalar(v):
    a = np.asarray(v)
    return float(a) if a.ndim == 0 else a.tolist()


from deprover_sim.cli.hop_cmds import emit as _emit  # noqa: E402  (one output convention)


def _common_run_args(p: argparse.ArgumentParser) -> None:
    p.add_argument('--model', choices=('passive', 'deployment', 'thermostat'), default='deployment',
                   help='passive (always open), deployment (the paper\'s law) or thermostat (open where it cools)')
    p.add_argument('--duration', type=float, default=3 * 3600.0, metavar='S', help='run length [s] (10800 = 3 h)')
    p.add_argument('--dt', type=float, default=2.0, metavar='S', help='integration step [s] (2)')
    p.add_argument('--json', action='store_true')
    p.add_argument('--plot', metavar='FILE.png')


# ------------------------------------------------------------------------------- thermal
def register(sub) -> None:
    p = sub.add_parser('thermal', help='temperature history, passive or deployment model (Fig. 5-6)')
    add_thermal_args(p)
    _common_run_args(p)
    p.set_defaults(func=cmd_thermal)
    p = sub.add_parser('thermal-sweep', help='L_E or Q_R variation on one plot (Fig. 5(a,b), 6(a,b))')
    p.add_argument('variable', choices=('le', 'qr'))
    add_thermal_args(p)
    _common_run_args(p)
    p.set_defaults(func=cmd_sweep)
    p = sub.add_parser('thermal-map', help='max/min temperature over an (L_E, Q_R) grid, every model')
    add_thermal_args(p, design=False)
    p.add_argument('--duration', type=float, default=3 * 3600.0, metavar='S')
    p.add_argument('--dt', type=float, default=2.0, metavar='S')
    p.add_argument('--json', action='store_true')
    p.add_argument('--plot', metavar='FILE.png')
    p.set_defaults(func=cmd_map)
    p = sub.add_parser('thresholds', help='theta_Th1, theta_Th2 and the equilibrium curve over attitude')
    add_thermal_args(p)
    p.add_argument('--json', action='store_true')
    p.add_argument('--plot', metavar='FILE.png')
    p.set_defaults(func=cmd_thresholds)


def _figures_dict(run, params) -> dict:
    fig = {k: _scalar(v) for k, v in run.figures(params).items()}
    th1, th2 = run.thresholds_rad
    fig['theta_th1_deg'] = None if th1 is None else _scalar(np.degrees(th1))
    fig['theta_th2_deg'] = None if th2 is None else _scalar(np.degrees(th2))
    return fig


def cmd_thermal(args: argparse.Namespace) -> int:
    from deprover_sim.thermal.history import run_history
    _check_duration(args)
    params = thermal_params(args)
    run = run_thermal(run_history, args, params, args.model, args.duration, args.dt)
    out = {'model': args.model, 'le_m': args.le, 'qr_w': args.qr, 'duration_s': args.duration, 'dt_s': args.dt}
    out.update(_figures_dict(run, params))
    if args.plot:
        from deprover_sim.thermal.plots import plot_histories
        plot_histories(run.t_s, [run.temp_k - ZERO_C_K], [f'{args.model}, L_E = {args.le:g} m, Q_R = {args.qr:g} W'],
                       f'{args.model} rover: temperature history', args.t_min_c, args.t_max_c, args.plot)
        out['plot'] = args.plot
    lines = [f"thermal ({args.model}, L_E = {args.le:g} m, Q_R = {args.qr:g} W, {args.duration / 3600:g} h)",
             f"  T max / min / final   {out['t_max_c']:.2f} / {out['t_min_c']:.2f} / {out['t_final_c']:.2f} degC",
             f"  time above {args.t_max_c:g} degC   {out['time_above_max_s']:.0f} s",
             f"  time below {args.t_min_c:g} degC  {out['time_below_min_s']:.0f} s",
             f"  fraction open         {out['open_fraction']:.3f}",
             f"  energy balance error  {out['energy_balance_rel_error']:.2e} (relative)"]
    if out['theta_th1_deg'] is not None:
        lines.append(f"  thresholds            {out['theta_th1_deg']:.2f}, {out['theta_th2_deg']:.2f} deg")
    _emit(out, args.json, lines)
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from deprover_sim.thermal.history import run_history
    _check_duration(args)
    if args.variable == 'le':
        values, key = SWEEP_LE_M, 'le_m'
        params = thermal_params(args, radiator_side_m=values)
        label = [f'L_E = {v:.2f} m' for v in values]
        title = f'{args.model}: radiator area variation (Q_R = {args.qr:g} W)'
    else:
        values, key = SWEEP_QR_W, 'qr_w'
        params = thermal_params(args, internal_heat_w=values)
        label = [f'Q_R = {v:g} W' for v in values]
        title = f'{args.model}: internal heat variation (L_E = {args.le:g} m)'
    run = run_thermal(run_history, args, params, args.model, args.duration, args.dt)
    figs = run.figures(params)
    th1, th2 = run.thresholds_rad
    rows = []
    for i, v in enumerate(values):
        row = {key: float(v)}
        row.update({k: float(np.asarray(f)[i]) if np.ndim(f) else float(f) for k, f in figs.items()})
        if th1 is not None:
            row['theta_th1_deg'] = float(np.degrees(np.broadcast_to(th1, values.shape)[i]))
            row['theta_th2_deg'] = float(np.degrees(np.broadcast_to(th2, values.shape)[i]))
        rows.append(row)
    out = {'model': args.model, 'variable': args.variable, 'duration_s': args.duration, 'points': rows,
           'all_exceed_max': all(r['t_max_c'] > args.t_max_c for r in rows),
           'all_within_range': all(r['t_max_c'] <= args.t_max_c and r['t_min_c'] >= args.t_min_c for r in rows)}
    if args.plot:
        from deprover_sim.thermal.plots import plot_histories
        plot_histories(run.t_s, [run.temp_k[:, i] - ZERO_C_K for i in range(len(values))], label, title,
                       args.t_min_c, args.t_max_c, args.plot)
        out['plot'] = args.plot
    lines = [title] + [f"  {r[key]:6.2f}: T max {r['t_max_c']:7.2f}, min {r['t_min_c']:7.2f}, final {r['t_final_c']:7.2f} "
                       f"degC, open {r['open_fraction']:.3f}" for r in rows]
    _emit(out, args.json, lines)
    return 0


def cmd_map(args: argparse.Namespace) -> int:
    from deprover_sim.thermal.history import MODELS, run_histories
    _check_duration(args)
    params = thermal_params(args, radiator_side_m=MAP_LE_M[:, None], internal_heat_w=MAP_QR_W[None, :])
    maps, in_range = {}, {}
    for model, run in run_thermal(run_histories, args, params, MODELS, args.duration, args.dt).items():
        figs = run.figures(params)
        maps[model] = {k: np.asarray(figs[k]).tolist() for k in ('t_max_c', 't_min_c', 'open_fraction')}
        in_range[model] = (np.asarray(figs['t_max_c']) <= args.t_max_c) & (np.asarray(figs['t_min_c']) >= args.t_min_c)
    ok, passive_ok = in_range['deployment'], in_range['passive']
    region = [{'le_m': float(MAP_LE_M[i]), 'qr_w': float(MAP_QR_W[j])} for i, j in zip(*np.nonzero(ok))]
    out = {'le_m': MAP_LE_M.tolist(), 'qr_w': MAP_QR_W.tolist(), 'duration_s': args.duration, 'maps': maps,
           'deployment_in_range': ok.tolist(), 'deployment_in_range_points': region,
           'passive_in_range_points': [{'le_m': float(MAP_LE_M[i]), 'qr_w': float(MAP_QR_W[j])}
                                       for i, j in zip(*np.nonzero(passive_ok))],
           'in_range_counts': {m: int(v.sum()) for m, v in in_range.items()},
           'thermostat_minus_passive_max_k': float(np.max(np.asarray(maps['thermostat']['t_max_c'])
                                                          - np.asarray(maps['passive']['t_max_c']))),
           'thermostat_minus_deployment_max_k': float(np.max(np.asarray(maps['thermostat']['t_max_c'])
                                                             - np.asarray(maps['deployment']['t_max_c'])))}
    if args.plot:
        from deprover_sim.thermal.plots import plot_map
        plot_map(MAP_LE_M, MAP_QR_W, maps, args.t_min_c, args.t_max_c, args.plot)
        out['plot'] = args.plot
    lines = [f'thermal map over {args.duration / 3600:g} h: deployment rover within {args.t_min_c:g}..{args.t_max_c:g} degC '
             f'(# in range, . not)', '  L_E \\ Q_R ' + ' '.join(f'{q:4.0f}' for q in MAP_QR_W)]
    lines += [f'  {MAP_LE_M[i]:8.2f}   ' + ' '.join('   #' if ok[i, j] else '   .' for j in range(len(MAP_QR_W)))
              for i in range(len(MAP_LE_M))]
    counts = out['in_range_counts']
    lines.append(f'  {len(region)} of {ok.size} designs in range (deployment); {counts["passive"]} (passive); '
                 f'{counts["thermostat"]} (thermostat, never more than '
                 f'{max(0.0, out["thermostat_minus_deployment_max_k"]):.2f} K above the paper law)')
    _emit(out, args.json, lines)
    return 0


def cmd_thresholds(args: argparse.Namespace) -> int:
    from deprover_sim.thermal.model import equilibrium_temp_k, heat_terms_w, thresholds
    params = thermal_params(args)
    th1, th2 = thresholds(params)
    theta = np.radians(np.arange(0.0, 360.5, 1.0))
    t_eq = np.asarray(equilibrium_temp_k(params, theta)) - ZERO_C_K
    terms = {k: float(v) for k, v in heat_terms_w(params, 0.0).items()}
    out = {'theta_th1_deg': math.degrees(th1), 'theta_th2_deg': math.degrees(th2),
           't_eq_facing_space_c': float(t_eq[0]), 't_eq_facing_surface_c': float(t_eq[180]),
           'curve': {'theta_deg': np.degrees(theta).tolist(), 't_eq_c': t_eq.tolist()},
           'heat_facing_space_w': terms,
           'heat_facing_surface_w': {k: float(v) for k, v in heat_terms_w(params, math.pi).items()}}
    if args.plot:
        from deprover_sim.thermal.plots import plot_thresholds
        plot_thresholds(np.degrees(theta), t_eq, math.degrees(th1), math.degrees(th2), args.t_max_c, args.plot)
        out['plot'] = args.plot
    lines = [f"thresholds (L_E = {args.le:g} m, Q_R = {args.qr:g} W, surface {args.surface_temp_c:g} degC, "
             f"sun elevation {args.sun_elev_deg:g} deg)",
             f"  theta_Th1 = {out['theta_th1_deg']:.2f} deg, theta_Th2 = {out['theta_th2_deg']:.2f} deg "
             f"(closed in between, eq. 1)",
             f"  open equilibrium: {out['t_eq_facing_space_c']:.1f} degC facing space, "
             f"{out['t_eq_facing_surface_c']:.1f} degC facing the surface"]
    _emit(out, args.json, lines)
    return 0

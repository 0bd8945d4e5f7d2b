"""`deprover hop`, `deprover sweep`, `deprover experiment`: the paper's hop studies."""
from __future__ import annotations

import argparse
import json
import math

import numpy as np

from deprover_sim.errors import UsageError
from deprover_sim.hop.geometry import check_positive, check_range
from deprover_sim.hop.studies import RoverParams

_P = RoverParams()
TABLE2 = dict(torque=_P.torque_nm, ratio_h=_P.ratio_h, gravity_g=_P.gravity_g, mass=_P.mass_kg, width=_P.width_m,
              height=_P.height_m)


def add_rover_args(p: argparse.ArgumentParser) -> None:
    p.add_argument('--torque', type=float, default=TABLE2['torque'], metavar='NM',
                   help='constant hinge torque until lift-off [N m] (Table 2: 1e-3)')
    p.add_argument('--ratio-h', type=float, default=TABLE2['ratio_h'], metavar='X',
                   help='height of A / total height, in [0.005, 0.98] (Table 2: 0.2)')
    p.add_argument('--aspect', type=float, default=None, metavar='X',
                   help='aspect ratio h/r at the mass and density of --width/--height (default: as given)')
    p.add_argument('--gravity-g', type=float, default=TABLE2['gravity_g'], metavar='X',
                   help='gravity in multiples of g0 = 9.80665 m/s^2, in [1e-8, 100] (Table 2: 1e-4)')
    p.add_argument('--deploy', choices=('A', 'B'), default='A',
                   help='A: B on the ground, A swings; B: rover reversed, B swings')
    p.add_argument('--mass', type=float, default=TABLE2['mass'], metavar='KG', help='total mass [kg], in [0.001, 10000] (1.2)')
    p.add_argument('--width', type=float, default=TABLE2['width'], metavar='M', help='width r [m] (0.12)')
    p.add_argument('--height', type=float, default=TABLE2['height'], metavar='M', help='total height h [m] (0.12)')


# What the hop simulation answers in bounded time (each end measured: 0.7-37 s). Beyond them a
# part becomes massless or the flight endless: ratio_h -> 0 or 1 (a massless lid or body), a
# mass below 1 g (the contact's time scale collapses the integrator's step), gravity below
# 1e-8 g0 (days of flight); above, nothing moves, stiffly.
HOP_RANGES = {'torque': (0.0, 100.0, 'N m'), 'ratio_h': (0.005, 0.98, ''), 'gravity_g': (1e-8, 100.0, 'g0'),
              'mass': (1e-3, 1e4, 'kg'), 'width': (1e-4, 100.0, 'm'), 'height': (1e-4, 100.0, 'm'),
              'aspect': (0.01, 100.0, '(h/r)')}


def rover_params(args: argparse.Namespace):
    from deprover_sim.hop.studies import RoverParams
    check_range('torque', args.torque, *HOP_RANGES['torque'], lo_open=False)
    for name in ('ratio_h', 'gravity_g', 'mass', 'width', 'height') + (('aspect',) if args.aspect is not None else ()):
        check_range(name, getattr(args, name), *HOP_RANGES[name], lo_open=False, hi_open=False)
    return RoverParams(torque_nm=args.torque, ratio_h=args.ratio_h, aspect=args.aspect, gravity_g=args.gravity_g,
                       deploy=args.deploy, mass_kg=args.mass, width_m=args.width, height_m=args.height)


def emit(obj: dict, as_json: bool, lines: list[str]) -> None:
    if as_json:
        print(json.dumps(obj, indent=2, allow_nan=False, default=float))
    else:
        print('\n'.join(lines))


def _fmt(v, unit: str = '', scale: float = 1.0, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return '-'
    return f'{v * scale:.{digits}g}{unit}'


# ------------------------------------------------------------------------------------ hop
def register_hop(sub) -> None:
    p = sub.add_parser('hop', help='one hop of the Table 2 rover (section 4.2)')
    add_rover_args(p)
    p.add_argument('--formulation', choices=('dae', 'reduced'), default='dae',
                   help='eq. (6) DAE (default) or the reduced-coordinate cross-check')
    p.add_argument('--first-touchdown', action='store_true', help='stop at the first touchdown (no bounces)')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--plot', metavar='FILE.png', help='velocity and ground-force histories (Fig. 9-10)')
    p.set_defaults(func=cmd_hop)


def cmd_hop(args: argparse.Namespace) -> int:
    from deprover_sim.hop.simulation import simulate_hop
    params = rover_params(args)
    result = simulate_hop(params.config(formulation=args.formulation, record=bool(args.plot),
                                        to_rest=not args.first_touchdown))
    out = result.summary()
    out['torque_nm'] = params.torque_nm
    out['deploy'] = params.deploy
    if args.plot:
        from deprover_sim.hop.plots import plot_hop_history
        plot_hop_history(result, args.plot)
        out['plot'] = args.plot
    lines = [f"hop ({'deploy ' + params.deploy}, T = {params.torque_nm:g} N m, g = {params.gravity_g:g} G)",
             f"  hopped          {result.hopped}",
             f"  lift-off        {_fmt(result.liftoff_time_s, ' s')}",
             f"  v_x, v_z        {_fmt(result.vx_mps, '', 1e3)}, {_fmt(result.vz_mps, ' mm/s', 1e3)}",
             f"  speed           {_fmt(result.speed_mps, ' mm/s', 1e3)}",
             f"  hop angle       {_fmt(result.hop_angle_deg, ' deg')} (from vertical, + toward the hinge)",
             f"  flight time     {_fmt(result.flight_time_s, ' s')}",
             f"  distance        {_fmt(result.distance_m, ' m')}",
             f"  bounces         {result.bounces}, at rest at x = {_fmt(result.rest_x_m, ' m')}"]
    emit(out, args.json, lines)
    return 0


# ---------------------------------------------------------------------------------- sweep
def register_sweep(sub) -> None:
    p = sub.add_parser('sweep', help='torque (Fig. 11-12), aspect (Fig. 13-14) or ratio-h (Fig. 15-16) sweep')
    p.add_argument('study', choices=('torque', 'aspect', 'ratio-h'))
    add_rover_args(p)
    p.add_argument('--points', type=int, default=None, help='number of points (torque 21, aspect 9, ratio-h 9)')
    p.add_argument('--body-radius', type=float, default=50.0, metavar='M',
                   help='radius of the asteroid for the escape velocity sqrt(2 g R) [m] (50)')
    p.add_argument('--workers', type=int, default=None, help='processes (default: all cores)')
    p.add_argument('--json', action='store_true')
    p.add_argument('--plot', metavar='FILE.png')
    p.set_defaults(func=cmd_sweep)


MAX_WORKERS = 64


def check_workers(workers: int | None) -> None:
    """--workers: None (all cores) or 1..MAX_WORKERS processes."""
    if workers is not None and not 1 <= workers <= MAX_WORKERS:
        raise UsageError(f'workers = {workers} is outside the allowed range [1, {MAX_WORKERS}]')


def cmd_sweep(args: argparse.Namespace) -> int:
    from deprover_sim.hop import studies
    params = rover_params(args)
    if args.points is not None and not 2 <= args.points <= 200:
        raise UsageError(f'points = {args.points} is outside the allowed range [2, 200]')
    check_workers(args.workers)
    check_positive('body_radius', args.body_radius, 'm')
    if args.study == 'torque':
        res = studies.torque_sweep(params, np.logspace(-6, -1, args.points or 21), args.body_radius, args.workers)
        lines = ['torque sweep (Fig. 11-12)', f"{'T [N m]':>10} {'hop':>5} {'speed [mm/s]':>13} {'angle [deg]':>12}"]
        lines += [f"{p['torque_nm']:10.3g} {str(p['hopped']):>5} {_fmt(p['speed_mps'], '', 1e3):>13} "
                  f"{_fmt(p['hop_angle_deg']):>12}" for p in res['points']]
        lines += [f"min hop torque       {_fmt(res['min_hop_torque_nm'], ' N m')} (lid lifts at "
                  f"{res['lid_lift_threshold_nm']:.3g}, body tips at {res['tip_threshold_nm']:.3g} N m)",
                  f"escape velocity      {res['escape_velocity_mps']:.4g} m/s -> torque "
                  f"{_fmt(res['escape_torque_nm'], ' N m')} ({res['escape_torque_note']})",
                  f"hop angle settles    above {_fmt(res['angle_settles_above_nm'], ' N m')} (within 1 deg)",
                  f"speed exponent       v ~ T^{_fmt(res['speed_exponent_mid'])} over 1e-4..1e-2 N m"]
        if args.plot:
            from deprover_sim.hop.plots import plot_torque_sweep
            plot_torque_sweep(res, args.plot)
    elif args.study == 'aspect':
        res = studies.aspect_sweep(params, np.logspace(math.log10(0.25), math.log10(4.0), args.points or 9), args.workers)
        lines = ['aspect sweep h/r (Fig. 13-14)'] + [
            f"  h/r = {p['aspect']:6.3f}: speed {_fmt(p['speed_mps'], ' mm/s', 1e3)}, distance {_fmt(p['distance_m'], ' m')}"
            for p in res['points']]
        if args.plot:
            from deprover_sim.hop.plots import plot_shape_sweep
            plot_shape_sweep(res, 'aspect', 'aspect ratio h/r', args.plot, 'Fig. 13-14')
    else:
        res = studies.ratio_h_sweep(params, np.linspace(0.1, 0.9, args.points or 9), args.workers)
        lines = ['ratio_h sweep (Fig. 15-16)'] + [
            f"  ratio_h = {p['ratio_h']:.2f}: speed {_fmt(p['speed_mps'], ' mm/s', 1e3)}, distance {_fmt(p['distance_m'], ' m')}"
            for p in res['points']]
        if args.plot:
            from deprover_sim.hop.plots import plot_shape_sweep
            plot_shape_sweep(res, 'ratio_h', 'deployment ratio ratio_h', args.plot, 'Fig. 15-16')
    if args.plot:
        res['plot'] = args.plot
    emit(res, args.json, lines)
    return 0


# ----------------------------------------------------------------------------- experiment
def register_experiment(sub) -> None:
    p = sub.add_parser('experiment', help='the drop-tower experiments 1-3 (Tables 3-5, Fig. 19-21)')
    p.add_argument('which', nargs='?', default='all', choices=('1', '2', '3', 'all'))
    p.add_argument('--workers', type=int, default=None)
    p.add_argument('--angle-weight', type=float, default=1.0, metavar='W',
                   help='weight of the hop angles in the calibration fit to experiments 2-3, in [0, 10] '
                        '(1: each angle weighted by its error from 5 %% velocity errors; 0: speeds only)')
    p.add_argument('--json', action='store_true')
    p.add_argument('--plot', metavar='FILE.png', help='travel distance against time (Fig. 19-21)')
    p.set_defaults(func=cmd_experiment)


def _calibration_lines(cal: dict) -> list[str]:
    """The fitted drive and how well it does, for the text output."""
    res = ', '.join(f"exp {n} {v:+.1%}" for n, v in cal['residuals'].items())
    ang = ', '.join(f"exp {n} {v:+.1f}" for n, v in cal['hop_angle_error_deg'].items())
    ratio = cal['speed_ratio_3_over_2']
    return ['calibrated drive (fitted to experiments 2 and 3; experiment 1 is a prediction):',
            f"  supply voltage      {cal['supply_voltage_v']:.3f} V (data sheet nominal "
            f"{cal['bounds']['supply_voltage_v'][0]:.2f} V)",
            f"  servo saturation    {cal['servo_saturation_deg']:.2f} deg error "
            f"(kp = {cal['servo_kp_per_rad']:.3f}/rad)",
            f"  speed residuals     {res}",
            f"  prediction, exp {cal['predicts']}   {cal['predicted_speed_mps'] * 1e3:.1f} mm/s against "
            f"{cal['measured_speed_mps'][str(cal['predicts'])] * 1e3:.1f} measured ({cal['prediction_error']:+.1%})",
            f"  speed ratio 3/2     {ratio['calibrated']:.3f} (measured {ratio['measured']:.3f})",
            f"  hop angle sim-meas  {ang} deg",
            f"  fit                 {cal['evaluations']} evaluations from the grid point "
            f"{cal['grid_start']['supply_voltage_v']:.2f} V, {cal['grid_start']['servo_saturation_deg']:.1f} deg; "
            f"cost {cal['cost']:.3g} (angle weight {cal['angle_weight']:g})",
            f"  not explained       {cal['unexplained']}"]


def cmd_experiment(args: argparse.Namespace) -> int:
    from deprover_sim.hop import studies
    check_range('angle_weight', args.angle_weight, *studies.ANGLE_WEIGHT_RANGE, lo_open=False, hi_open=False)
    check_workers(args.workers)
    numbers = [1, 2, 3] if args.which == 'all' else [int(args.which)]
    res = studies.run_experiments(numbers, args.workers, angle_weight=args.angle_weight)
    lines = ['drop-tower experiments at 1e-3 G (prototype of Table 3, commands of Table 4)',
             f"{'exp':>3} {'model':>10} {'angle [deg]':>16} {'v_hx [mm/s]':>18} {'v_hz [mm/s]':>18}",
             f"{'':>3} {'':>10} {'sim/meas (ratio)':>16} {'sim/meas (ratio)':>18} {'sim/meas (ratio)':>18}"]
    for e in res['experiments']:
        m = e['measured']
        for name, model in e['models'].items():
            s, r = model['simulated'], model['ratio_sim_over_experiment']
            cell = lambda k, sc: f"{_fmt(s[k], '', sc, 3)}/{m[k] * sc:.3g} ({_fmt(r[k], '', 1, 2)})"  # noqa: E731
            lines.append(f"{e['experiment']:>3} {name:>10} {cell('hop_angle_deg', 1):>16} {cell('vhx_mps', 1e3):>18} "
                         f"{cell('vhz_mps', 1e3):>18}")
    lines.append('motor models:')
    lines += [f'  {k}: {v}' for k, v in res['motor_models'].items()]
    lines += _calibration_lines(res['calibration'])
    if args.plot:
        from deprover_sim.hop.plots import plot_experiments
        plot_experiments(res, args.plot)
        res['plot'] = args.plot
    if args.json:
        for e in res['experiments']:
            for model in e['models'].values():
                model['travel_t_s'] = [round(t, 5) for t in model['travel_t_s']]
                model['travel_distance_m'] = [round(d, 7) for d in model['travel_distance_m']]
    emit(res, args.json, lines)
    return 0


# ----------------------------------------------------------------------------- manoeuvres
MANOEUVRE_TORQUE_RANGE_NM = (1e-5, 0.05)
MANOEUVRE_STOP_RANGE_DEG = (5.0, 180.0)


def _float_list(text: str, name: str, lo: float, hi: float, unit: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(',') if v.strip()]
    except ValueError:
        raise UsageError(f'{name} = {text!r}: expected comma-separated numbers in [{lo:g}, {hi:g}] {unit}') from None
    if not values or len(values) > 20 or any(not lo <= v <= hi for v in values):
        raise UsageError(f'{name} = {text!r}: 1 to 20 values, each in [{lo:g}, {hi:g}] {unit}')
    return values


def register_manoeuvres(sub) -> None:
    p = sub.add_parser('manoeuvres', help='what one lid swing does from each resting face (the traverse table)')
    p.add_argument('--torques', default='3e-4,1e-3,3e-3', metavar='T1,T2,..',
                   help='push torques [N m] (3e-4,1e-3,3e-3)')
    p.add_argument('--stops', default='60,180', metavar='DEG1,..', help='lid angle that ends the push [deg] (60,180)')
    p.add_argument('--gravity-g', type=float, default=1e-4, help='surface gravity [G] (1e-4)')
    p.add_argument('--workers', type=int, default=None, help='processes (default: all cores)')
    p.add_argument('--json', action='store_true')
    p.set_defaults(func=cmd_manoeuvres)


def cmd_manoeuvres(args: argparse.Namespace) -> int:
    import json
    from deprover_sim.hop.manoeuvres import manoeuvre_table, markdown
    torques = _float_list(args.torques, 'torques', *MANOEUVRE_TORQUE_RANGE_NM, 'N m')
    stops = _float_list(args.stops, 'stops', *MANOEUVRE_STOP_RANGE_DEG, 'deg')
    if not 1e-6 <= args.gravity_g <= 1e-2:
        raise UsageError(f'gravity_g = {args.gravity_g!r} is outside the allowed range [1e-06, 0.01] G')
    check_workers(args.workers)
    rows = manoeuvre_table(torques, stops, args.gravity_g, args.workers)
    print(json.dumps({'study': 'manoeuvres', 'gravity_g': args.gravity_g, 'rows': rows}, indent=2, default=float)
          if args.json else markdown(rows))
    return 0

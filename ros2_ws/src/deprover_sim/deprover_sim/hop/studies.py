"""The paper's hop studies: torque, aspect-ratio and ratio_h sweeps (section 4.3-4.4) and the
drop-tower experiments (section 5). Sweeps run their points on all cores."""
from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from deprover_control.params import edge_default
from deprover_control.rover import RoverDescription
from deprover_control.units import escape_velocity_mps
from deprover_sim.hop.geometry import (STANDARD_GRAVITY_MPS2, RoverGeometry, check_positive, check_range,
                                       prototype_rover, rover_with_aspect, uniform_rover)
from deprover_sim.hop.motor import AngleServo, DCMotor, servo_motor_law
from deprover_sim.hop.simulation import HopConfig, HopResult, nominal_config, simulate_hop


_TABLE2 = RoverDescription()
TABLE2_TORQUE_NM = 1e-3          # Table 2's constant hop torque


@dataclass(frozen=True)
class RoverParams:
    """Command-line parameters of a Table 2 rover (SI; gravity in multiples of g0)."""

    torque_nm: float = TABLE2_TORQUE_NM
    ratio_h: float = _TABLE2.ratio_h
    aspect: float | None = None      # h/r at constant mass and density; None: use width/height
    gravity_g: float = edge_default(RoverDescription, 'gravity_mps2')
    deploy: str = _TABLE2.deploy
    mass_kg: float = _TABLE2.mass_kg
    width_m: float = _TABLE2.width_m
    height_m: float = _TABLE2.height_m

    def geometry(self) -> RoverGeometry:
        if self.aspect is None:
            return uniform_rover(self.mass_kg, self.width_m, self.height_m, self.ratio_h)
        return rover_with_aspect(self.aspect, self.mass_kg, self.width_m, self.height_m, self.ratio_h)

    def config(self, **kwargs) -> HopConfig:
        check_range('torque', self.torque_nm, 0.0, 100.0, 'N m', lo_open=False)
        check_positive('gravity_g', self.gravity_g, 'g0')
        return nominal_config(self.geometry(), self.torque_nm, gravity_mps2=self.gravity_g * STANDARD_GRAVITY_MPS2,
                              deploy=self.deploy, **kwargs)


def run_point(params: RoverParams, **kwargs) -> HopResult:
    """One hop of the study (picklable for the process pool)."""
    return simulate_hop(params.config(**kwargs))


def _map(fn: Callable, items: Sequence, workers: int | None) -> list:
    workers = workers or os.cpu_count() or 1
    if workers <= 1 or len(items) <= 1:
        return [fn(item) for item in items]
    with ProcessPoolExecutor(max_workers=min(workers, len(items))) as pool:
        return list(pool.map(fn, items))


def _first_touchdown(params: RoverParams) -> HopResult:
    return run_point(params, to_rest=False)


def escape_velocity(gravity_mps2: float, body_radius_m: float) -> float:
    """Escape velocity of a homogeneous sphere with the given surface gravity: sqrt(2 g R) [m/s]."""
    check_positive('body_radius', body_radius_m, 'm')
    return escape_velocity_mps(gravity_mps2, body_radius_m)


def point_row(key: str, value: float, r: HopResult) -> dict:
    row = {key: value}
    row.update(r.summary())
    return row


def torque_sweep(base: RoverParams, torques: Sequence[float], body_radius_m: float = 50.0,
                 workers: int | None = None, refine_min: bool = True) -> dict:
    """Hop speed and angle against constant torque (Fig. 11-12)."""
    pts = [RoverParams(**{**base.__dict__, 'torque_nm': float(t)}) for t in torques]
    results = _map(_first_touchdown, pts, workers)
    rows = [point_row('torque_nm', p.torque_nm, r) for p, r in zip(pts, results)]
    geo = base.geometry()
    g = base.gravity_g * STANDARD_GRAVITY_MPS2
    v_esc = escape_velocity(g, body_radius_m)
    hops = [(p.torque_nm, r) for p, r in zip(pts, results) if r.hopped]
    min_torque = _min_hop_torque(base, pts, results, workers, rounds=3 if refine_min else 0)
    escape_torque, escape_note = _escape_torque(hops, v_esc)
    settle = _angle_settles_above(hops)
    return {
        'study': 'torque', 'points': rows,
        'min_hop_torque_nm': min_torque,
        'lid_lift_threshold_nm': geo.mass_a_kg * g * geo.width_m / 2.0,
        'tip_threshold_nm': geo.total_mass_kg * g * geo.width_m / 2.0,
        'body_radius_m': body_radius_m, 'escape_velocity_mps': v_esc,
        'escape_torque_nm': escape_torque, 'escape_torque_note': escape_note,
        'angle_settles_above_nm': settle,
        'speed_exponent_mid': _exponent(hops, 1e-4, 1e-2),
    }


def _min_hop_torque(base: RoverParams, pts: list[RoverParams], results: list[HopResult],
                    workers: int | None = None, rounds: int = 3) -> float | None:
    """Narrow (in log torque) the bracket between the largest no-hop and the smallest hop point:
    each round runs one interior point per core in parallel (2 cores, 3 rounds: 27x narrower)."""
    ok = [r.hopped for r in results]
    if not any(ok):
        return None
    i = ok.index(True)
    if i == 0:
        return pts[0].torque_nm
    lo, hi = math.log(pts[i - 1].torque_nm), math.log(pts[i].torque_nm)
    n = max(1, workers or os.cpu_count() or 1)
    for _ in range(rounds):
        xs = [lo + (hi - lo) * (k + 1) / (n + 1) for k in range(n)]
        hops = [r.hopped for r in _map(_first_touchdown, [RoverParams(**{**base.__dict__, 'torque_nm': math.exp(x)})
                                                          for x in xs], workers)]
        new_lo, new_hi = lo, hi
        for x, hopped in zip(xs, hops):
            if hopped:
                new_hi = min(new_hi, x)
            else:
                new_lo = max(new_lo, x)
        lo, hi = new_lo, new_hi
    return math.exp(hi)


def _escape_torque(hops: list[tuple[float, HopResult]], v_esc: float) -> tuple[float | None, str]:
    for (t0, r0), (t1, r1) in zip(hops, hops[1:]):
        if r0.speed_mps < v_esc <= r1.speed_mps:
            f = (math.log(v_esc) - math.log(r0.speed_mps)) / (math.log(r1.speed_mps) - math.log(r0.speed_mps))
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0))), 'inside the sweep (log interpolation)'
    if hops and hops[0][1].speed_mps >= v_esc:
        return hops[0][0], 'every hop of the sweep exceeds the escape velocity'
    if len(hops) >= 2:
        (t0, r0), (t1, r1) = hops[-2], hops[-1]
        n = (math.log(r1.speed_mps) - math.log(r0.speed_mps)) / (math.log(t1) - math.log(t0))
        return t1 * (v_esc / r1.speed_mps) ** (1.0 / n), f'beyond the sweep: extrapolated with v ~ T^{n:.3f}'
    return None, 'not enough hops to say'


def _angle_settles_above(hops: list[tuple[float, HopResult]], band_deg: float = 1.0) -> float | None:
    """Smallest torque from which every larger torque's hop angle stays within band of the last."""
    if not hops:
        return None
    last = hops[-1][1].hop_angle_deg
    settle = hops[-1][0]
    for t, r in reversed(hops):
        if abs(r.hop_angle_deg - last) <= band_deg:
            settle = t
        else:
            break
    return settle


def _exponent(hops: list[tuple[float, HopResult]], lo: float, hi: float) -> float | None:
    pts = [(math.log(t), math.log(r.speed_mps)) for t, r in hops if lo <= t <= hi]
    if len(pts) < 2:
        return None
    x, y = np.array(pts).T
    return float(np.polyfit(x, y, 1)[0])


def aspect_sweep(base: RoverParams, aspects: Sequence[float], workers: int | None = None) -> dict:
    """Hop speed and distance against aspect ratio h/r at constant mass and density (Fig. 13-14)."""
    pts = [RoverParams(**{**base.__dict__, 'aspect': float(a)}) for a in aspects]
    results = _map(_first_touchdown, pts, workers)
    return {'study': 'aspect', 'points': [point_row('aspect', p.aspect, r) for p, r in zip(pts, results)]}


def ratio_h_sweep(base: RoverParams, ratios: Sequence[float], workers: int | None = None) -> dict:
    """Hop speed and distance against the deployment ratio ratio_h (Fig. 15-16)."""
    pts = [RoverParams(**{**base.__dict__, 'ratio_h': float(x)}) for x in ratios]
    results = _map(_first_touchdown, pts, workers)
    return {'study': 'ratio-h', 'points': [point_row('ratio_h', p.ratio_h, r) for p, r in zip(pts, results)]}


# ------------------------------------------------------------------------------ experiments
@dataclass(frozen=True)
class Experiment:
    number: int
    deploy: str                 # the body that swings (Table 4)
    angle_deg: float            # servo angle command (Table 4)
    hop_angle_deg: float        # measured (Table 5)
    vhx_mps: float
    vhz_mps: float


EXPERIMENTS = (
    Experiment(1, 'A', 20.0, 11.6, 9.06e-3, 44.3e-3),
    Experiment(2, 'B', 20.0, 17.6, 41.6e-3, 131e-3),
    Experiment(3, 'B', 60.0, 20.6, 97.8e-3, 260e-3),
)
DROP_GRAVITY_G = 1e-3
DROP_DURATION_S = 2.5

MOTOR_MODELS: dict[str, tuple[DCMotor, str]] = {
    'dc': (DCMotor(), 'DC motor at its nominal voltage: back-EMF (no-load speed limit), eta = 1, '
                      'no rotor inertia  [the default: every term is from the data sheet]'),
    'dc-lossy': (DCMotor(gear_efficiency=0.7, rotor_inertia_kgm2=1e-8),
                 'DC motor with gear efficiency 0.7 and rotor inertia 1e-8 kg m^2 (reflected: '
                 f'{275**2 * 1e-8:.2e} kg m^2)  [lower bound]'),
    'torque': (DCMotor(back_emf=False), 'torque source: duty x geared stall torque, no speed limit  [upper bound]'),
}


def experiment_config(exp: Experiment, motor: DCMotor, servo: AngleServo = AngleServo(),
                      record: bool = False) -> HopConfig:
    """The drop-tower run of Table 4 with the prototype of Table 3 at 1e-3 G for 2.5 s."""
    law = servo_motor_law(motor, servo, math.radians(exp.angle_deg))
    return HopConfig(geometry=prototype_rover(), push_law=law, flight_law=law,
                     gravity_mps2=DROP_GRAVITY_G * STANDARD_GRAVITY_MPS2, deploy=exp.deploy,
                     reflected_inertia_kgm2=motor.reflected_inertia_kgm2, to_rest=True,
                     max_time_s=DROP_DURATION_S, record=record)


def _run_experiment(args: tuple[int, str]) -> HopResult:
    number, motor_name = args
    exp = EXPERIMENTS[number - 1]
    return simulate_hop(experiment_config(exp, MOTOR_MODELS[motor_name][0], record=True))


def travel_distance(result: HopResult, gravity_mps2: float, t_end: float = DROP_DURATION_S,
                    n: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """Centre-of-mass distance from its start against time over the drop [s, m] (Fig. 19-21)."""
    h = result.history
    t = np.array(h.t)
    x, z = np.array(h.com_x), np.array(h.com_z)
    x0, z0 = x[0], z[0]
    if result.lifted_off:
        # the free flight is exact and analytic: fill it in densely; keep the history elsewhere
        t_land = min(t_end, result.touchdown_time_s) if math.isfinite(result.touchdown_time_s) else t_end
        pre, post = t <= result.liftoff_time_s, t >= t_land
        tt = np.linspace(result.liftoff_time_s, t_land, n)
        dt = tt - result.liftoff_time_s
        xf = result.liftoff_x_m + result.vx_mps * dt
        zf = result.liftoff_z_m + result.vz_mps * dt - 0.5 * gravity_mps2 * dt * dt
        t = np.concatenate([t[pre], tt, t[post]])
        x = np.concatenate([x[pre], xf, x[post]])
        z = np.concatenate([z[pre], zf, z[post]])
    return t, np.hypot(x - x0, z - z0)


# ------------------------------------------------------------------ the calibrated drive
# The paper gives neither the drop-tower supply voltage nor the servo gain. The `calibrated` drive
# fits both to the deploy-B runs (experiments 2 and 3) and predicts experiment 1.
CALIBRATION_FITTED_TO = (2, 3)
CALIBRATION_PREDICTS = 1
VOLTAGE_BOUNDS_V = (DCMotor().nominal_voltage_v, 12.0)       # data-sheet 2.94 V .. a 3-cell Li pack
SATURATION_BOUNDS_RAD = (math.radians(5.0), math.radians(90.0))
SPEED_SIGMA_REL = 0.05       # assumed relative error of each Table 5 velocity component (so ~ of the speed)
ANGLE_WEIGHT_RANGE = (0.0, 10.0)   # allowed weight of the hop-angle terms (1: as their error)
GRID_POINTS = 6              # per unknown, log spaced, before the least-squares refinement
FIT_WINDOW_S = 0.25          # fit runs stop here: every lift-off inside the bounds is before 0.05 s
_SPEED_FLOOR_MPS = 1e-9      # a run that does not move scores ln(1e-9 / v_meas), not -inf


@dataclass(frozen=True)
class Calibration:
    """The fitted drive: supply voltage [V] and servo saturation angle [rad], with the fit."""

    supply_voltage_v: float
    servo_saturation_rad: float
    angle_weight: float          # weight of the hop-angle terms in the cost (1: as their error)
    cost: float                  # sum of squared weighted residuals at the optimum
    evaluations: int             # cost evaluations of the refinement (2 simulations each)
    grid_start: tuple[float, float]   # best grid point (V, rad) the refinement started from
    status: str
    grid_hop_angle_range_deg: dict[int, tuple[float, float]]   # per experiment, over the whole grid
    sigma_ln: tuple[float, float]     # 1-sigma of (ln V, ln saturation) for SPEED_SIGMA_REL speed errors
    back_emf: bool = True             # False: the same fit for a torque source (voltage scales the torque)
    voltage_bounds_v: tuple[float, float] = VOLTAGE_BOUNDS_V
    grid_points: int = GRID_POINTS

    def motor(self) -> DCMotor:
        return DCMotor(supply_voltage_v=self.supply_voltage_v, back_emf=self.back_emf)

    def servo(self) -> AngleServo:
        return servo_saturating_at(self.servo_saturation_rad)


def servo_saturating_at(saturation_rad: float) -> AngleServo:
    """The angle servo whose duty reaches 100 % at this position error: kp = 1/saturation [rad]."""
    check_range('servo_saturation', saturation_rad, 0.0, math.pi, 'rad')
    return AngleServo(kp_per_rad=1.0 / saturation_rad)


def measured_speed_mps(exp: Experiment) -> float:
    """Table 5's lift-off speed |v_h| [m/s]."""
    return math.hypot(exp.vhx_mps, exp.vhz_mps)


def angle_sigma_rad(exp: Experiment, speed_sigma_rel: float = SPEED_SIGMA_REL) -> float:
    """Error of the hop angle atan(v_hx/v_hz) when each component has an independent relative
    error speed_sigma_rel: sqrt(2) sigma sin(theta) cos(theta) [rad]."""
    th = math.atan2(exp.vhx_mps, exp.vhz_mps)
    return math.sqrt(2.0) * speed_sigma_rel * math.sin(th) * math.cos(th)


def _calibrated_hop(args: tuple[int, float, float, bool, bool]) -> HopResult:
    """One experiment with the drive (V, saturation rad, back-EMF) (picklable for the process pool).
    fit_only: stop at FIT_WINDOW_S (the lift-off values are the same; the whole 2.5 s drop if
    the rover has not left the ground by then)."""
    number, voltage_v, saturation_rad, back_emf, fit_only = args
    cfg = experiment_config(EXPERIMENTS[number - 1], DCMotor(supply_voltage_v=voltage_v, back_emf=back_emf),
                            servo_saturating_at(saturation_rad), record=not fit_only)
    if fit_only:
        r = simulate_hop(dataclasses.replace(cfg, max_time_s=FIT_WINDOW_S, to_rest=False))
        if r.lifted_off:
            return r
    return simulate_hop(cfg)


def fit_residuals(exp: Experiment, r: HopResult, angle_weight: float) -> list[float]:
    """Weighted residuals of one run: ln(v_sim/v_meas)/sigma, and the hop angle over its error."""
    res = [math.log(max(r.speed_mps, _SPEED_FLOOR_MPS) / measured_speed_mps(exp)) / SPEED_SIGMA_REL]
    if angle_weight > 0.0:
        err = math.radians(r.hop_angle_deg - exp.hop_angle_deg) if math.isfinite(r.hop_angle_deg) else math.pi / 2
        res.append(math.sqrt(angle_weight) * err / angle_sigma_rad(exp))
    return res


@contextmanager
def _mapper(workers: int | None) -> Iterator[Callable[[Callable, Sequence], list]]:
    """A map over one process pool kept for the whole fit (serial for one worker)."""
    workers = workers or os.cpu_count() or 1
    if workers <= 1:
        yield lambda fn, items: [fn(item) for item in items]
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        yield lambda fn, items: list(pool.map(fn, items))


def _cost_vector(pmap: Callable, x: Sequence[float], angle_weight: float, back_emf: bool) -> np.ndarray:
    """Residuals of the fitted experiments at x = (ln V, ln saturation rad)."""
    v, sat = math.exp(x[0]), math.exp(x[1])
    runs = pmap(_calibrated_hop, [(n, v, sat, back_emf, True) for n in CALIBRATION_FITTED_TO])
    return np.array([c for n, r in zip(CALIBRATION_FITTED_TO, runs)
                     for c in fit_residuals(EXPERIMENTS[n - 1], r, angle_weight)])


def _grid_start(pmap: Callable, lo: np.ndarray, hi: np.ndarray, points: int, angle_weight: float,
                back_emf: bool) -> tuple[np.ndarray, dict[int, tuple[float, float]]]:
    """Best point (ln V, ln rad) of a grid evenly spaced in ln between lo and hi, and the range of
    every experiment's hop angle over the grid [deg] (experiment 1 is run for that range only)."""
    grid = [(a, b) for a in np.linspace(lo[0], hi[0], points) for b in np.linspace(lo[1], hi[1], points)]
    numbers = [e.number for e in EXPERIMENTS]
    runs = pmap(_calibrated_hop, [(n, math.exp(a), math.exp(b), back_emf, True) for a, b in grid for n in numbers])
    by_point = [dict(zip(numbers, runs[k:k + len(numbers)])) for k in range(0, len(runs), len(numbers))]
    costs = []
    for point in by_point:
        res = [c for n in CALIBRATION_FITTED_TO for c in fit_residuals(EXPERIMENTS[n - 1], point[n], angle_weight)]
        costs.append(float(np.dot(res, res)))
    angles = {n: [p[n].hop_angle_deg for p in by_point if math.isfinite(p[n].hop_angle_deg)] for n in numbers}
    return np.array(grid[int(np.argmin(costs))]), {n: (min(a), max(a)) for n, a in angles.items() if a}


def _sigma_ln(jac: np.ndarray) -> tuple[float, float]:
    """Linearised 1-sigma of the fitted (ln V, ln saturation): sqrt(diag((J^T J)^-1)) (the
    residuals are already in units of their errors); inf if the fit does not fix a parameter."""
    try:
        cov = np.linalg.inv(jac.T @ jac)
    except np.linalg.LinAlgError:
        return math.inf, math.inf
    return float(math.sqrt(max(cov[0, 0], 0.0))), float(math.sqrt(max(cov[1, 1], 0.0)))


def calibrate(workers: int | None = None, angle_weight: float = 1.0, grid_points: int = GRID_POINTS,
              back_emf: bool = True, voltage_bounds_v: tuple[float, float] = VOLTAGE_BOUNDS_V) -> Calibration:
    """Fit supply voltage [V] and servo saturation angle to experiments 2 and 3: a grid evenly
    spaced in ln over the bounds, then bounded least squares (trust region) on the weighted
    residuals. Deterministic; 3 x grid_points^2 grid runs plus ~30 refinement runs, ~0.02 s each
    (stopped at FIT_WINDOW_S). back_emf=False fits a torque source instead (the alternative the
    docs discuss; give it voltage bounds below the nominal voltage)."""
    from scipy.optimize import least_squares
    check_range('angle_weight', angle_weight, *ANGLE_WEIGHT_RANGE, lo_open=False, hi_open=False)
    check_range('grid_points', grid_points, 1.0, 50.0, lo_open=False, hi_open=False)
    check_range('voltage_bounds_v[0]', voltage_bounds_v[0], 0.0, voltage_bounds_v[1], 'V')
    lo = np.log([voltage_bounds_v[0], SATURATION_BOUNDS_RAD[0]])
    hi = np.log([voltage_bounds_v[1], SATURATION_BOUNDS_RAD[1]])
    with _mapper(min(workers or os.cpu_count() or 1, len(EXPERIMENTS) * grid_points ** 2)) as pmap:
        x0, angle_ranges = _grid_start(pmap, lo, hi, grid_points, angle_weight, back_emf)
        # finite-difference step 1e-3 in ln: far above the integrator's 1e-6 noise, far below the fit's scale
        fit = least_squares(lambda x: _cost_vector(pmap, x, angle_weight, back_emf), np.clip(x0, lo, hi),
                            bounds=(lo, hi), diff_step=1e-3, xtol=1e-6, ftol=1e-8, max_nfev=60)
    return Calibration(supply_voltage_v=float(math.exp(fit.x[0])), servo_saturation_rad=float(math.exp(fit.x[1])),
                       angle_weight=angle_weight, cost=float(2.0 * fit.cost), evaluations=int(fit.nfev),
                       grid_start=(float(math.exp(x0[0])), float(math.exp(x0[1]))), status=str(fit.message),
                       grid_hop_angle_range_deg=angle_ranges, sigma_ln=_sigma_ln(fit.jac), back_emf=back_emf,
                       voltage_bounds_v=(float(voltage_bounds_v[0]), float(voltage_bounds_v[1])),
                       grid_points=int(grid_points))


def _speed_error(exp: Experiment, r: HopResult) -> float:
    """Relative lift-off speed error v_sim / v_meas - 1."""
    return r.speed_mps / measured_speed_mps(exp) - 1.0


def _unexplained(runs: dict[int, HopResult], grid_angles: dict[int, tuple[float, float]]) -> str:
    """What the calibrated drive (and the whole fit grid) does not reproduce, in numbers."""
    r1, e1, e2 = runs[1], EXPERIMENTS[0], EXPERIMENTS[1]
    lo1, hi1 = grid_angles.get(1, (math.nan, math.nan))
    lo2, hi2 = grid_angles.get(2, (math.nan, math.nan))
    return (f"experiment 1's {e1.hop_angle_deg:g} deg hop angle: the calibrated drive lifts the rover off after "
            f"{r1.liftoff_time_s * 1e3:.0f} ms with the lid {r1.hinge_at_liftoff_deg:.1f} deg open, at "
            f"{round(r1.hop_angle_deg, 1) + 0.0:.1f} deg, and no drive of the fit grid gives more than {hi1:.1f} deg; "
            f"experiment 2's {e2.hop_angle_deg:g} deg: the grid gives {lo2:.1f}-{hi2:.1f} deg, "
            f"the calibrated drive {runs[2].hop_angle_deg:.1f} deg")


def calibration_report(cal: Calibration, runs: dict[int, HopResult]) -> dict:
    """The JSON `calibration` object: fitted values, residuals of 2 and 3, prediction of 1."""
    e2, e3 = EXPERIMENTS[1], EXPERIMENTS[2]
    p = CALIBRATION_PREDICTS
    return {
        'supply_voltage_v': cal.supply_voltage_v,
        'servo_saturation_deg': math.degrees(cal.servo_saturation_rad),
        'servo_kp_per_rad': 1.0 / cal.servo_saturation_rad,
        'uncertainty': {'supply_voltage_v': cal.supply_voltage_v * cal.sigma_ln[0],
                        'servo_saturation_deg': math.degrees(cal.servo_saturation_rad) * cal.sigma_ln[1],
                        'note': f'linearised 1 sigma for a {SPEED_SIGMA_REL:.0%} error of each measured velocity '
                                'component (the weights of the cost)'},
        'fitted_to': list(CALIBRATION_FITTED_TO),
        'residuals': {str(n): _speed_error(EXPERIMENTS[n - 1], runs[n]) for n in CALIBRATION_FITTED_TO},
        'predicts': p,
        'prediction_error': _speed_error(EXPERIMENTS[p - 1], runs[p]),
        'predicted_speed_mps': runs[p].speed_mps,
        'predicted_hop_angle_deg': runs[p].hop_angle_deg,
        'measured_speed_mps': {str(e.number): measured_speed_mps(e) for e in EXPERIMENTS},
        'hop_angle_error_deg': {str(e.number): runs[e.number].hop_angle_deg - e.hop_angle_deg for e in EXPERIMENTS},
        'speed_ratio_3_over_2': {'calibrated': runs[3].speed_mps / runs[2].speed_mps,
                                 'measured': measured_speed_mps(e3) / measured_speed_mps(e2)},
        'cost': cal.cost,
        'evaluations': cal.evaluations,
        'grid_start': {'supply_voltage_v': cal.grid_start[0], 'servo_saturation_deg': math.degrees(cal.grid_start[1])},
        'grid_hop_angle_range_deg': {str(n): list(v) for n, v in cal.grid_hop_angle_range_deg.items()},
        'bounds': {'supply_voltage_v': list(cal.voltage_bounds_v),
                   'servo_saturation_deg': [math.degrees(b) for b in SATURATION_BOUNDS_RAD]},
        'method': (f'{cal.grid_points}x{cal.grid_points} log grid over the bounds, then bounded least squares '
                   '(scipy trust-region-reflective) on ln(v_sim/v_meas)/sigma_v of experiments 2 and 3, plus '
                   'angle_weight x (hop-angle error / sigma_theta)^2, sigma_v = '
                   f'{SPEED_SIGMA_REL:g} per velocity component, sigma_theta = sqrt(2) sigma_v sin cos theta'),
        'angle_weight': cal.angle_weight,
        'status': cal.status,
        'unexplained': _unexplained(runs, cal.grid_hop_angle_range_deg),
    }


def _measured(exp: Experiment) -> dict:
    """Table 5's row [deg, m/s]."""
    return {'hop_angle_deg': exp.hop_angle_deg, 'vhx_mps': exp.vhx_mps, 'vhz_mps': exp.vhz_mps}


def _model_entry(exp: Experiment, r: HopResult) -> dict:
    """One model's run against Table 5: simulated values, ratios, travel distance (Fig. 19-21)."""
    measured = _measured(exp)
    sim = {'hopped': r.hopped, 'hop_angle_deg': r.hop_angle_deg, 'vhx_mps': r.vx_mps, 'vhz_mps': r.vz_mps,
           'speed_mps': r.speed_mps, 'liftoff_time_s': r.liftoff_time_s}
    sim = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in sim.items()}
    ratio = {k: (sim[k] / measured[k] if sim[k] is not None and measured[k] else None) for k in measured}
    td = travel_distance(r, DROP_GRAVITY_G * STANDARD_GRAVITY_MPS2)
    return {'simulated': sim, 'ratio_sim_over_experiment': ratio,
            'travel_t_s': td[0].tolist(), 'travel_distance_m': td[1].tolist()}


def _calibrated_description(cal: Calibration) -> str:
    return (f'DC motor at a fitted {cal.supply_voltage_v:.2f} V supply, servo saturating at '
            f'{math.degrees(cal.servo_saturation_rad):.1f} deg error (kp = {1 / cal.servo_saturation_rad:.3f}/rad), '
            'back-EMF, eta = 1: both fitted to experiments 2 and 3, experiment 1 is a prediction')


def run_experiments(numbers: Sequence[int], workers: int | None = None, angle_weight: float = 1.0) -> dict:
    """Simulate the chosen experiments with every motor model and the drive calibrated on
    experiments 2-3; compare with Table 5."""
    cal = calibrate(workers, angle_weight)
    jobs = [(n, m) for n in numbers for m in MOTOR_MODELS]
    cal_numbers = [e.number for e in EXPERIMENTS]     # all three: the report needs 2-3 and 1
    cal_jobs = [(n, cal.supply_voltage_v, cal.servo_saturation_rad, cal.back_emf, False) for n in cal_numbers]
    results = dict(zip(jobs, _map(_run_experiment, jobs, workers)))
    cal_runs = dict(zip(cal_numbers, _map(_calibrated_hop, cal_jobs, workers)))
    out = []
    for n in numbers:
        exp = EXPERIMENTS[n - 1]
        models = {m: _model_entry(exp, results[(n, m)]) for m in MOTOR_MODELS}
        models['calibrated'] = _model_entry(exp, cal_runs[n])
        out.append({'experiment': n, 'deploy': exp.deploy, 'angle_command_deg': exp.angle_deg,
                    'measured': _measured(exp), 'models': models})
    descriptions = {k: v[1] for k, v in MOTOR_MODELS.items()}
    descriptions['calibrated'] = _calibrated_description(cal)
    return {'study': 'experiment', 'default_motor_model': 'dc', 'motor_models': descriptions,
            'gravity_g': DROP_GRAVITY_G, 'duration_s': DROP_DURATION_S, 'experiments': out,
            'calibration': calibration_report(cal, cal_runs)}

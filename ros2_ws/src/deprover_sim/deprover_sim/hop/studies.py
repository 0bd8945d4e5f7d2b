"""The paper's hop studies: torque, aspect-ratio and ratio_h sweeps (section 4.3-4.4) and the
drop-tower experiments (section 5). Sweeps run their points on all cores."""
from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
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


def run_experiments(numbers: Sequence[int], workers: int | None = None) -> dict:
    """Simulate the chosen experiments with every motor model; compare with Table 5."""
    jobs = [(n, m) for n in numbers for m in MOTOR_MODELS]
    results = dict(zip(jobs, _map(_run_experiment, jobs, workers)))
    out = []
    for n in numbers:
        exp = EXPERIMENTS[n - 1]
        measured = {'hop_angle_deg': exp.hop_angle_deg, 'vhx_mps': exp.vhx_mps, 'vhz_mps': exp.vhz_mps}
        models = {}
        for m in MOTOR_MODELS:
            r = results[(n, m)]
            sim = {'hopped': r.hopped, 'hop_angle_deg': r.hop_angle_deg, 'vhx_mps': r.vx_mps, 'vhz_mps': r.vz_mps,
                   'speed_mps': r.speed_mps, 'liftoff_time_s': r.liftoff_time_s}
            sim = {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in sim.items()}
            ratio = {k: (sim[k] / measured[k] if sim[k] is not None and measured[k] else None) for k in measured}
            td = travel_distance(r, DROP_GRAVITY_G * STANDARD_GRAVITY_MPS2)
            models[m] = {'simulated': sim, 'ratio_sim_over_experiment': ratio,
                         'travel_t_s': td[0].tolist(), 'travel_distance_m': td[1].tolist()}
        out.append({'experiment': n, 'deploy': exp.deploy, 'angle_command_deg': exp.angle_deg,
                    'measured': measured, 'models': models})
    return {'study': 'experiment', 'default_motor_model': 'dc',
            'motor_models': {k: v[1] for k, v in MOTOR_MODELS.items()},
            'gravity_g': DROP_GRAVITY_G, 'duration_s': DROP_DURATION_S, 'experiments': out}

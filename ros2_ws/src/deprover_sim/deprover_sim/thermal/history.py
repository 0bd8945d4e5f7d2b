"""Temperature histories of the paper's thermal study (section 3.3): the rover always hops and
tumbles at a constant rate in the X-Z plane (assumptions (ii)-(v)).

Passive model: B1 always exposed. Deployment model: B1 exposed while the lid is open, by the
switching law of `deprover_control.thermal_law` (eq. (1)-(2) + hysteresis + cold protection),
with the lid moving instantly (the paper's idealisation; the node system moves it for real).

Integration, per step of dt (default 2 s = 60 deg of tumble):
* the open fraction f of the step and the heat absorbed over its open part are exact: the
  attitude is linear in time, the law's switch attitudes are known, and the absorbed heat has a
  closed-form antiderivative (also across the sun terminator). After its first switch the law
  repeats every turn (closed on (Th1, Th2 + h) turning forward, (Th1 - h, Th2) turning back), so
  the inputs of every step come from cumulative closed-arc integrals in one vectorised pass; a
  step may hold any number of switches. Until its first switch (at the start and after each
  release of the cold guard) the law holds its state and the step is assembled from the switch
  distance;
* the thermostat decides at attitudes sampled every <= 2 deg along the step with the step's
  starting temperature; opening cools where the face's absorbed heat per unit emission g(theta)
  is below T^4, so the samples sorted by g and their running sums give its open fraction and
  heat in one search per step;
* the temperature advances by RK4 with those inputs held; the emitted energy of the RK4 update
  is accumulated, so the energy balance C (T_end - T_0) = E_absorbed + E_internal - E_emitted
  closes to rounding.
Vectorised: L_E and Q_R may be arrays, a whole design grid runs in one pass, and
`run_histories` runs several models side by side in the same pass (one step loop for all).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Literal

import numpy as np

from deprover_control.thermal_law import LawConfig
from deprover_control.units import ZERO_C_K
from deprover_sim.errors import ParameterError
from deprover_sim.thermal.model import ThermalParams, absorbed_heat_fn, step_temperature
from deprover_sim.thermal.tumbling import (ENGINES, Setting, flat_params, law_config_for,  # noqa: F401
                                           thermostat_config_for)   # the law's configurations: re-exported

Model = Literal['passive', 'deployment', 'thermostat']
MODELS: tuple[Model, ...] = ('passive', 'deployment', 'thermostat')
MAX_STEPS = 2_000_000                       # steps of one history (30 days at dt >= 1.3 s)
MAX_HISTORY_CELLS = 100_000_000             # steps x designs x models kept (two float64 arrays, 1.6 GB)
CHUNK_STEPS = 1024                          # steps whose inputs are prepared at once
DEFAULT_DT_S = 2.0
DEFAULT_DURATION_S = 3 * 3600.0
SWEEP_LE_M = np.linspace(0.1, 0.5, 5)      # Fig. 5(a)/6(a): L_E^2 = 0.1^2 .. 0.5^2 m^2 at Q_R = 4 W
SWEEP_QR_W = np.linspace(0.0, 10.0, 6)     # Fig. 5(b)/6(b): Q_R = 0 .. 10 W at L_E = 0.2 m
MAP_LE_M = np.linspace(0.1, 0.5, 9)        # thermal-map grid
MAP_QR_W = np.linspace(0.0, 10.0, 11)


@dataclass
class ThermalRun:
    """A temperature history and its figures (arrays shaped like the design grid)."""

    t_s: np.ndarray                 # (n+1,)
    temp_k: np.ndarray              # (n+1, *grid)
    open_fraction: np.ndarray       # (n, *grid) open fraction of each step
    theta_r_rad: np.ndarray         # (n+1,)
    thresholds_rad: tuple
    energy: dict

    def figures(self, p: ThermalParams) -> dict:
        """t_max/min/final, time above/below the limits, fraction open, energy closure."""
        dt = np.diff(self.t_s)
        above = (self.temp_k[1:] > p.temp_max_k)
        below = (self.temp_k[1:] < p.temp_min_k)
        shape = (-1,) + (1,) * (self.temp_k.ndim - 1)
        return {
            't_max_c': self.temp_k.max(axis=0) - ZERO_C_K,
            't_min_c': self.temp_k.min(axis=0) - ZERO_C_K,
            't_final_c': self.temp_k[-1] - ZERO_C_K,
            'time_above_max_s': (above * dt.reshape(shape)).sum(axis=0),
            'time_below_min_s': (below * dt.reshape(shape)).sum(axis=0),
            'open_fraction': (self.open_fraction * dt.reshape(shape)).sum(axis=0) / dt.sum(),
            'energy_balance_rel_error': self.energy['closure_rel_error'],
        }

def _stage(temp_k, h, q, e_prev, k):
    """One RK4 stage: the emission k t^4 at t = T + h (q - e_prev)."""
    t = q - e_prev
    t *= h
    t += temp_k
    t *= t
    t *= t
    t *= k
    return t




def run_history(p: ThermalParams, model: Model, duration_s: float = DEFAULT_DURATION_S,
                dt_s: float = DEFAULT_DT_S, law: LawConfig | None = None, theta0_rad: float = 0.0) -> ThermalRun:
    """Integrate the tumbling rover's temperature over `duration_s` (see the module docstring)."""
    return run_histories(p, (model,), duration_s, dt_s, law, theta0_rad)[model]


def min_dt_s(duration_s: float, max_steps: int = MAX_STEPS) -> float:
    """The smallest dt [s] that keeps duration_s within max_steps, rounded up to 3 digits."""
    x = duration_s / max_steps
    scale = 10.0 ** (math.floor(math.log10(x)) - 2)
    return math.ceil(x / scale * (1 - 1e-12)) * scale


RK4_STIFFNESS_MAX = 2.5     # 4 e sigma A T^3 dt / C: RK4 is stable and monotone below ~2.78


def _check_stable(p: ThermalParams, dt_s: float, n_cells: int) -> None:
    """Refuse a heat capacity the explicit step cannot integrate at dt: the open radiator's
    stiffness 4 e sigma A T^3 / C at the hottest it can be open (the start or the hottest open
    equilibrium) times dt must stay below RK4_STIFFNESS_MAX."""
    k = np.broadcast_to(np.asarray(p.emission_w_per_k4, dtype=float), (n_cells,))
    q_max = np.max(np.asarray(absorbed_heat_fn(p)(np.linspace(0.0, 2 * math.pi, 721)[:, None])), axis=0)
    hot = np.maximum(np.asarray(p.initial_temp_k, dtype=float), ((q_max + p.internal_heat_w) / k) ** 0.25)
    c_min = float(np.max(4.0 * k * hot ** 3 * dt_s / RK4_STIFFNESS_MAX))
    c = np.asarray(p.heat_capacity_j_per_k, dtype=float)
    if np.any(c < c_min):
        raise ParameterError(f'heat_capacity_j_per_k = {float(np.min(c))!r} J/K is outside the allowed range '
                             f'[{c_min:.3g}, inf) at dt = {dt_s:g} s (the temperature step would be unstable)',
                             field='heat_capacity_j_per_k', bounds=(c_min, math.inf, '[', ')'),
                             note=f'at --dt {dt_s:g} s for this radiator and heat; a smaller --dt allows less')


def _design_grid(p: ThermalParams) -> tuple:
    return np.broadcast(*(np.asarray(getattr(p, f.name)) for f in fields(p))).shape


def run_histories(p: ThermalParams, models=MODELS, duration_s: float = DEFAULT_DURATION_S,
                  dt_s: float = DEFAULT_DT_S, law: LawConfig | None = None,
                  theta0_rad: float = 0.0) -> dict[str, ThermalRun]:
    """Several models of the same designs side by side, in one step loop: {model: ThermalRun}."""
    if isinstance(models, str):
        raise ParameterError(f'models = {models!r}: give a sequence of model names, e.g. ({models!r},)')
    models = tuple(models)
    for m in models:
        if m not in MODELS:
            raise ParameterError(f"model = {m!r} is not one of 'passive', 'deployment', 'thermostat'")
    if not models or len(set(models)) != len(models):
        raise ParameterError(f'models = {models!r}: give each of {MODELS} at most once, at least one')
    if not (math.isfinite(duration_s) and 0 < duration_s <= 30 * 86400):
        raise ParameterError(f'duration = {duration_s!r} s is outside the allowed range (0, 2.592e6]')
    if not (math.isfinite(dt_s) and 0 < dt_s <= 60):
        raise ParameterError(f'dt = {dt_s!r} s is outside the allowed range (0, 60]')
    if not math.isfinite(theta0_rad):
        raise ParameterError(f'theta0 = {theta0_rad!r} rad is not a finite number')
    n = int(math.ceil(duration_s / dt_s))
    if n > MAX_STEPS:
        raise ParameterError(f'dt = {dt_s!r} s gives {n} steps over {duration_s:g} s; at most {MAX_STEPS} '
                             f'(dt >= {min_dt_s(duration_s):g} s)')
    grid = _design_grid(p)
    n_cells = int(np.prod(grid, dtype=int))
    if n * n_cells * len(models) > MAX_HISTORY_CELLS:
        raise ParameterError(f'{n} steps x {n_cells} designs x {len(models)} models is more history than is kept '
                             f'({MAX_HISTORY_CELLS:.3g} values): a larger dt (here >= '
                             f'{min_dt_s(duration_s, MAX_HISTORY_CELLS // (n_cells * len(models))):g} s) or a shorter '
                             f'duration')
    dt_s = duration_s / n
    st = Setting(flat_params(p, grid, n_cells), grid, n_cells, float(p.tumble_rate_radps), dt_s, float(theta0_rad))
    _check_stable(st.p, dt_s, n_cells)
    engines = [ENGINES[m](st, law, p) for m in models]
    dynamic = [(j, e) for j, e in enumerate(engines) if e.dynamic]
    t = np.arange(n + 1) * dt_s
    theta = theta0_rad + st.omega_radps * t
    shape = (len(models), n_cells)
    temp = np.empty((len(models), n + 1, n_cells))    # each model's history contiguous
    frac = np.empty((len(models), n, n_cells))
    T = np.broadcast_to(np.asarray(st.p.initial_temp_k, dtype=float), shape).copy()
    temp[:, 0] = T
    k = np.broadcast_to(np.asarray(st.p.emission_w_per_k4, dtype=float), (n_cells,))
    q_r = np.broadcast_to(np.asarray(st.p.internal_heat_w, dtype=float), (n_cells,))
    c = np.broadcast_to(np.asarray(st.p.heat_capacity_j_per_k, dtype=float), (n_cells,))
    half, full, sixth = 0.5 * dt_s / c, dt_s / c, dt_s / 6.0
    e_abs, e_emit = np.zeros(shape), np.zeros(shape)
    samples = max(getattr(e, 'samples', 1) for e in engines)
    chunk = max(1, min(CHUNK_STEPS, 4_000_000 // (samples * max(n_cells, 1))))
    for i0 in range(0, n, chunk):
        i1 = min(n, i0 + chunk)
        a, b = theta[i0:i1], theta[i0 + 1:i1 + 1]
        fk, qk = np.empty((i1 - i0, *shape)), np.empty((i1 - i0, *shape))
        for j, engine in enumerate(engines):
            fk[:, j], qk[:, j] = engine.inputs(theta[i0:i1 + 1])
        for s in range(i1 - i0):
            f, q = fk[s], qk[s]
            for j, engine in dynamic:
                engine.step(s, a[s], b[s], T[j], f[j], q[j])
            # RK4 of C dT/dt = f (q - k T^4) + Q_R with f, q held over the step
            kf = k * f
            qq = f * q
            qq += q_r
            e1 = T * T
            e1 *= e1
            e1 *= kf
            e2 = _stage(T, half, qq, e1, kf)
            e3 = _stage(T, half, qq, e2, kf)
            e4 = _stage(T, full, qq, e3, kf)
            e2 += e3
            e2 *= 2.0
            e2 += e1
            e2 += e4
            emitted = e2
            emitted *= sixth
            qq *= dt_s
            qq -= emitted
            qq /= c
            T = T + qq
            e_emit += emitted
            temp[:, i0 + s + 1] = T
        frac[:, i0:i1] = fk.transpose(1, 0, 2)
        e_abs += (fk * qk).sum(axis=0) * dt_s
        if not np.isfinite(T).all():
            raise ParameterError(f'the temperature diverged at t = {t[i1]:g} s: heat capacity '
                                 f'{np.min(c):g} J/K is too small for dt = {dt_s:g} s', field='heat_capacity_j_per_k')
    e_int = np.broadcast_to(q_r * duration_s, shape)
    stored = c * (temp[:, -1] - temp[:, 0])
    runs = {}
    for j, (m, engine) in enumerate(zip(models, engines)):
        scale = np.maximum(np.maximum(np.abs(e_abs[j]), np.abs(e_emit[j])), np.abs(e_int[j]) + 1e-300)
        closure = float(np.max(np.abs(stored[j] - (e_abs[j] + e_int[j] - e_emit[j])) / scale))
        runs[m] = ThermalRun(t_s=t, temp_k=temp[j].reshape((n + 1, *grid)),
                             open_fraction=frac[j].reshape((n, *grid)), theta_r_rad=theta,
                             thresholds_rad=engine.thresholds,
                             energy={'absorbed_j': e_abs[j].reshape(grid), 'internal_j': e_int[j].reshape(grid),
                                     'emitted_j': e_emit[j].reshape(grid), 'stored_j': stored[j].reshape(grid),
                                     'closure_rel_error': closure})
    return runs

def replay_recorded(p: ThermalParams, t_s, attitude_rad, exposure, temp0_k: float,
                    max_step_s: float = 1.0, environment=None) -> np.ndarray:
    """The standalone model fed a recorded history: the temperature at each sample time [K].

    Between samples the attitude (unwrapped) and the exposure are taken linear in time and the
    temperature advances in RK4 steps of at most max_step_s at their midpoints; the mission's
    recorded temperature checks against it (the consistency test of the thermal mission).
    `environment(t)`, if given, is the ThermalParams at time t (an asteroid day)."""
    t = np.asarray(t_s, dtype=float)
    att = np.unwrap(np.asarray(attitude_rad, dtype=float))
    x = np.asarray(exposure, dtype=float)
    absorbed = absorbed_heat_fn(p)
    out = np.empty_like(t)
    temp = float(temp0_k)
    out[0] = temp
    for i in range(1, len(t)):
        span = t[i] - t[i - 1]
        n = max(1, int(math.ceil(span / max_step_s)))
        for k in range(n):
            f = (k + 0.5) / n
            theta = att[i - 1] + f * (att[i] - att[i - 1])
            xk = x[i - 1] + f * (x[i] - x[i - 1])
            if environment is None:
                q = float(absorbed(theta))
            else:
                pk = environment(t[i - 1] + f * span)
                q = float(absorbed_heat_fn(pk)(theta))
            temp, _ = step_temperature(p, temp, q, xk, span / n)
        out[i] = temp
    return out

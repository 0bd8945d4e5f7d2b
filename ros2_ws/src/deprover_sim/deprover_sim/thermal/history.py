"""Temperature histories of the paper's thermal study (section 3.3): the rover always hops and
tumbles at a constant rate in the X-Z plane (assumptions (ii)-(v)).

Passive model: B1 always exposed. Deployment model: B1 exposed while the lid is open, by the
switching law of `deprover_control.thermal_law` (eq. (1)-(2) + hysteresis + cold protection),
with the lid moving instantly (the paper's idealisation; the node system moves it for real).

Integration, per step of dt (default 2 s = 60 deg of tumble):
* the law's decision at the step start and the exact attitude at which it next switches give
  the open fraction f of the step (the attitude is linear in time, so this is exact);
* the absorbed heat is averaged over the open part exactly (closed-form antiderivative, also
  across the sun terminator);
* the temperature advances by RK4 with those inputs held; the emitted energy of the RK4 update
  is accumulated, so the energy balance C (T_end - T_0) = E_absorbed + E_internal - E_emitted
  closes to rounding.
Vectorised: L_E and Q_R may be arrays, and a whole design grid runs in one pass.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from deprover_control.thermal_law import (LawConfig, ThermostatConfig, decide, initial_decision, switch_distance,
                                          thermostat_decide)
from deprover_control.units import ZERO_C_K
from deprover_sim.errors import ParameterError
from deprover_sim.thermal.model import (ThermalParams, absorbed_heat_antiderivative_fn, absorbed_heat_fn,
                                        radiator_model, step_temperature, thresholds)

Model = Literal['passive', 'deployment', 'thermostat']
THERMOSTAT_SAMPLE_RAD = math.radians(2.0)   # the thermostat's decision sampled this finely along each step's arc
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


def law_config_for(p: ThermalParams, hysteresis_rad: float = math.radians(3.0),
                   cold_guard_margin_k: float = 10.0, cold_release_margin_k: float = 15.0) -> LawConfig:
    """The deployment law with thresholds computed from the thermal model of `p`."""
    th1, th2 = thresholds(p)
    return LawConfig(theta_th1_rad=th1, theta_th2_rad=th2, hysteresis_rad=hysteresis_rad,
                     cold_guard_k=p.temp_min_k + cold_guard_margin_k,
                     cold_release_k=p.temp_min_k + cold_release_margin_k)


def thermostat_config_for(p: ThermalParams, hysteresis_k: float = 0.3, cold_guard_margin_k: float = 10.0,
                          cold_release_margin_k: float = 15.0) -> ThermostatConfig:
    """The thermostat with the radiator model of `p` and the paper law's cold guard."""
    return ThermostatConfig(radiator_model(p), hysteresis_k, p.temp_min_k + cold_guard_margin_k,
                            p.temp_min_k + cold_release_margin_k)


def run_history(p: ThermalParams, model: Model, duration_s: float = DEFAULT_DURATION_S,
                dt_s: float = DEFAULT_DT_S, law: LawConfig | None = None, theta0_rad: float = 0.0) -> ThermalRun:
    """Integrate the tumbling rover's temperature over `duration_s` (see the module docstring)."""
    if model not in ('passive', 'deployment', 'thermostat'):
        raise ParameterError(f"model = {model!r} is not one of 'passive', 'deployment', 'thermostat'")
    if not (math.isfinite(duration_s) and 0 < duration_s <= 30 * 86400):
        raise ParameterError(f'duration = {duration_s!r} s is outside the allowed range (0, 2.592e6]')
    if not (math.isfinite(dt_s) and 0 < dt_s <= 60):
        raise ParameterError(f'dt = {dt_s!r} s is outside the allowed range (0, 60]')
    omega = float(p.tumble_rate_radps)
    grid = np.broadcast(np.asarray(p.radiator_side_m), np.asarray(p.internal_heat_w)).shape
    if model == 'deployment' and law is None:
        law = law_config_for(p)
    if law is not None and omega != 0.0:
        # at most one switch per step: the step turns less than the narrower arc of the law
        band = np.mod(np.asarray(law.theta_th2_rad) - np.asarray(law.theta_th1_rad), 2 * math.pi)
        arcs = np.concatenate([np.ravel(band[band > 0]), np.ravel(2 * math.pi - band[band > 0] - law.hysteresis_rad)])
        if arcs.size:
            dt_s = min(dt_s, 0.9 * float(arcs.min()) / abs(omega))
    n = int(math.ceil(duration_s / dt_s))
    dt_s = duration_s / n
    t = np.arange(n + 1) * dt_s
    theta = theta0_rad + omega * t
    temp = np.empty((n + 1, *grid))
    frac = np.empty((n, *grid))
    temp[0] = p.initial_temp_k
    e_abs = np.zeros(grid)
    e_emit = np.zeros(grid)
    direction = 1.0 if omega >= 0 else -1.0
    absorbed = absorbed_heat_fn(p)
    antider = absorbed_heat_antiderivative_fn(p)
    turn = abs(omega) * dt_s
    T = np.full(grid, float(p.initial_temp_k))
    if model == 'deployment':
        is_open, cold = initial_decision(law, np.full(grid, theta0_rad), T)
        is_open, cold = np.asarray(is_open), np.asarray(cold)
    if model == 'thermostat':
        stat = thermostat_config_for(p)
        m = max(1, int(math.ceil(abs(omega) * dt_s / THERMOSTAT_SAMPLE_RAD)))
        sub = (np.arange(m) + 0.5) / m                   # midpoints of m equal parts of each step's arc
        is_open = np.ones(grid, dtype=bool)              # as the paper law starts: open if it helps
        cold = np.zeros(grid, dtype=bool)
    for i in range(n):
        a = theta[i]
        if model == 'passive':
            f = np.ones(grid)
            lo, hi = np.full(grid, a), np.full(grid, a + omega * dt_s)
        elif model == 'thermostat':
            # the decision at each part's midpoint attitude with this step's starting temperature
            # (the temperature changes by < 0.1 K in a step): open fraction and mean absorbed heat
            angles = (a + omega * dt_s * sub).reshape((m,) + (1,) * len(grid))
            opened, cold = thermostat_decide(stat, is_open, cold, angles, T)
            opened = np.broadcast_to(opened, (m, *grid))
            cold = np.asarray(cold).reshape((-1, *grid))[0] if np.ndim(cold) > len(grid) else np.asarray(cold)
            q_sub = np.broadcast_to(stat.model.absorbed_w(angles), (m, *grid))
            f = opened.mean(axis=0)
            q = np.where(f > 0, (q_sub * opened).sum(axis=0) / np.maximum(opened.sum(axis=0), 1), q_sub[0])
            is_open = opened[-1]
            T, emitted = step_temperature(p, T, q, f, dt_s)
            e_abs += f * q * dt_s
            e_emit += emitted
            temp[i + 1] = T
            frac[i] = f
            continue
        else:
            is_open, cold = decide(law, is_open, cold, a, T)
            is_open, cold = np.asarray(is_open), np.asarray(cold)
            d = np.where(cold, np.inf, switch_distance(law, is_open, a, direction))
            switches = d < turn
            ds = np.minimum(d, turn) * direction
            # open part of the step: [a, a+ds] if open now and switching, [a+ds, b] if closed now
            b = a + omega * dt_s
            lo = np.where(is_open, a, np.where(switches, a + ds, b))
            hi = np.where(is_open, np.where(switches, a + ds, b), np.where(switches, b, b))
            f = np.abs(hi - lo) / max(turn, 1e-300) if turn > 0 else is_open.astype(float)
        span = hi - lo
        safe = np.abs(span) > 1e-12
        q = np.where(safe, (antider(hi) - antider(lo)) / np.where(safe, span, 1.0), absorbed(lo))
        T, emitted = step_temperature(p, T, q, f, dt_s)
        e_abs += f * q * dt_s
        e_emit += emitted
        temp[i + 1] = T
        frac[i] = f
        if model == 'deployment':
            # a switch inside the step: the law has moved on to the other decision
            is_open = np.where(switches & ~cold, ~is_open, is_open)
    e_int = np.broadcast_to(np.asarray(p.internal_heat_w, dtype=float) * duration_s, grid)
    stored = p.heat_capacity_j_per_k * (temp[-1] - temp[0])
    scale = np.maximum(np.maximum(np.abs(e_abs), np.abs(e_emit)), np.abs(e_int) + 1e-300)
    closure = float(np.max(np.abs(stored - (e_abs + e_int - e_emit)) / scale))
    th = (law.theta_th1_rad, law.theta_th2_rad) if law is not None and model == 'deployment' else (None, None)
    return ThermalRun(t_s=t, temp_k=temp, open_fraction=frac, theta_r_rad=theta, thresholds_rad=th,
                      energy={'absorbed_j': e_abs, 'internal_j': e_int, 'emitted_j': e_emit,
                              'stored_j': stored, 'closure_rel_error': closure})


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

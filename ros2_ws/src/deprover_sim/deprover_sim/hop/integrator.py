"""Adaptive Dormand-Prince 5(4) integration with located discrete events.

The right-hand side is smooth between events; the caller's `guards(t, y)` returns values whose
sign change (from >= 0 to < 0) marks an event (a contact mode switch, lift-off, touchdown).
A step that crosses a guard is retried shorter (secant estimate of the crossing) until the
crossing lies within `event_tol_s` of the step end; then the step is accepted and `on_event`
may change the discrete state (and so the right-hand side) or stop the integration.
"""
from __future__ import annotations

from collections.abc import Callable
import math
from dataclasses import dataclass, field

import numpy as np

from deprover_sim.errors import SimulationError

# Dormand-Prince 5(4) tableau
_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0)
_A = ((),
      (1 / 5,),
      (3 / 40, 9 / 40),
      (44 / 45, -56 / 15, 32 / 9),
      (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
      (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656),
      (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84))
_B5 = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0.0)
_E = (71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40)  # b5 - b4
_A_ROWS = [np.array(row) for row in _A]
_E_ROW = np.array(_E)
A_MATRIX = np.array([list(row) + [0.0] * (7 - len(row)) for row in _A])   # the tableau, square (compiled stages)
E_ROW = _E_ROW

Rhs = Callable[[float, np.ndarray], np.ndarray]
Stages = Callable[[float, np.ndarray, float, np.ndarray], tuple[np.ndarray, np.ndarray, float]]
"""(t, y, h, k1) -> (the 5th-order solution at t + h, its slope k7, the RMS error norm)."""
Guards = Callable[[float, np.ndarray], np.ndarray]


@dataclass
class Tolerances:
    """Error control: per-component |err| <= atol + rtol * |y| (RMS norm) [state units]."""

    rtol: float = 1e-8
    atol: np.ndarray | float = 1e-10
    h_max_s: float = 0.05
    h_min_s: float = 1e-12
    event_tol_s: float = 1e-7


@dataclass
class Stats:
    rhs_evals: int = 0
    steps: int = 0
    rejected: int = 0
    event_retries: int = 0


@dataclass
class StepResult:
    """Why `integrate` returned."""

    t: float
    y: np.ndarray
    reason: str                 # 'end' or the event callback's reason
    stats: Stats = field(default_factory=Stats)
    h_next_s: float = math.nan  # the step the error control proposes next (before clipping to t_end)


def python_stages(rhs: Rhs, tol: Tolerances, n: int) -> Stages:
    """The six stages of a step and its RMS error norm, in Python with `rhs`."""
    ks = np.empty((7, n))

    def stages(t: float, y: np.ndarray, h: float, k1: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        ks[0] = k1
        for i in range(1, 7):
            yi = y + h * (_A_ROWS[i] @ ks[:i])
            ks[i] = rhs(t + _C[i] * h, yi)
        err = h * (_E_ROW @ ks)
        r = err / (tol.atol + tol.rtol * np.maximum(np.abs(y), np.abs(yi)))
        return yi, ks[6].copy(), math.sqrt(float(r @ r) / n)  # stage 7 at the 5th-order solution (FSAL)
    return stages


def integrate(rhs: Rhs, t0: float, y0: np.ndarray, t_end: float, tol: Tolerances,
              guards: Guards | None = None,
              on_event: Callable[[float, np.ndarray, np.ndarray], tuple[str | None, np.ndarray]] | None = None,
              on_step: Callable[[float, np.ndarray], str | None] | None = None,
              h0: float | None = None, stats: Stats | None = None, stages: Stages | None = None) -> StepResult:
    """Integrate dy/dt = rhs(t, y) from t0 to t_end.

    on_event(t, y, triggered_mask) -> (stop_reason or None, y') is called when guards cross;
    it may modify discrete state captured by `rhs` and return a changed y (resets).
    on_step(t, y) -> stop_reason or None is called after every accepted step; it may change, in
    place, state components whose derivative does not depend on them (FSAL stays valid).
    stages: the six stages of a step and its error norm, compiled (`compiled.dp_step`); by
    default computed here with `rhs`.
    """
    stats = stats or Stats()
    t, y = float(t0), np.array(y0, dtype=float)
    h = h0 if h0 is not None else min(tol.h_max_s, 1e-4)
    k1 = rhs(t, y)
    n = y.size
    stats.rhs_evals += 1
    stages = stages or python_stages(rhs, tol, n)

    g0 = guards(t, y) if guards is not None else None
    retries = 0
    while t < t_end:
        h_full = min(h, tol.h_max_s)
        # a step that would leave a sliver (< h_min or 1 ppm of the step) lands on t_end exactly
        to_end = h_full * (1.0 + 1e-6) + tol.h_min_s >= t_end - t
        h = t_end - t if to_end else h_full
        if h < tol.h_min_s:
            raise SimulationError(f'step size collapsed to {h:.3g} s at t = {t:.6g} s')
        y_new, k7, en = stages(t, y, h, k1)
        stats.rhs_evals += 6
        if not np.isfinite(en):
            raise SimulationError(f'non-finite state at t = {t:.6g} s (step {h:.3g} s)')
        if en > 1.0:
            stats.rejected += 1
            h *= max(0.2, 0.9 * en ** -0.2)
            continue
        triggered = None
        if guards is not None:
            g1 = guards(t + h, y_new)
            triggered = (g0 >= 0.0) & (g1 < 0.0)
            if triggered.any() and retries < 40:
                tau = h * float(np.min(g0[triggered] / (g0[triggered] - g1[triggered])))
                if h - tau > tol.event_tol_s:
                    # the crossing lies well inside the step: aim just past it
                    retries += 1
                    stats.event_retries += 1
                    h = max(tol.event_tol_s * 0.5, min(0.7 * h, tau + 0.5 * tol.event_tol_s))
                    continue
        retries = 0
        stats.steps += 1
        t = t_end if to_end else t + h
        y = y_new
        k1 = k7
        if on_step is not None:
            stop = on_step(t, y)  # may reset state components whose derivative is 0
            if stop is not None:
                return StepResult(t, y, stop, stats)
        if triggered is not None and triggered.any():
            reason, y = on_event(t, y, triggered)
            k1 = rhs(t, y)
            stats.rhs_evals += 1
            g0 = guards(t, y)
            if reason is not None:
                return StepResult(t, y, reason, stats)
        elif guards is not None:
            g0 = g1
        h_taken = h
        h *= min(5.0, 0.9 * en ** -0.2) if en > 1e-10 else 5.0
        if t >= t_end and h_taken < h_full:
            h = h_full          # the last step was clipped to t_end: propose what was due
    return StepResult(t, y, 'end', stats, h)

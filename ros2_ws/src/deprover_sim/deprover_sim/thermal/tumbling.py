"""Per-step inputs of the tumbling rover's thermal models (see `history` for the integration).

Each model gives, for a chunk of steps, the open fraction f and the mean absorbed heat q of
every step that do not depend on the temperature (`inputs`), and corrects them at each step
for what does (`step`: the cold guard, the law until its first switch, the thermostat).
Designs are flat inside: one axis of n_cells.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from deprover_control.thermal_law import (TWO_PI, LawConfig, ThermostatConfig, arc_offset, attitude_open,
                                          cold_hold_next, switch_distance, wide_band_full)
from deprover_sim.errors import ParameterError
from deprover_sim.thermal.model import (ThermalParams, absorbed_heat_antiderivative_fn, absorbed_heat_fn,
                                        radiator_model, thresholds)

SNAP_FRACTION = 1e-9                        # open fractions this close to 0 or 1 are 0 or 1 (rounding)
THERMOSTAT_SAMPLE_RAD = math.radians(2.0)   # the thermostat's decision sampled this finely along each step's arc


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


def _flat(value, grid: tuple, n_cells: int):
    """A parameter as a flat (n_cells,) float array of the design grid."""
    return np.broadcast_to(np.asarray(value, dtype=float), grid).reshape(n_cells).copy()


def flat_params(p: ThermalParams, grid: tuple, n_cells: int) -> ThermalParams:
    """`p` with every array parameter flattened to (n_cells,): one axis of designs inside."""
    arrays = {f.name: _flat(getattr(p, f.name), grid, n_cells) for f in fields(p) if np.ndim(getattr(p, f.name))}
    arrays.setdefault('radiator_side_m', _flat(p.radiator_side_m, grid, n_cells))
    return replace(p, **arrays)


def _flat_law(law: LawConfig, grid: tuple, n_cells: int) -> LawConfig:
    return replace(law, **{f.name: _flat(getattr(law, f.name), grid, n_cells) for f in fields(law)})


@dataclass(frozen=True)
class Setting:
    """What every model's inputs depend on: flat parameters, the tumble and the step."""

    p: ThermalParams          # array parameters flat, (n_cells,)
    grid: tuple               # the design grid's shape (n_cells designs)
    n_cells: int
    omega_radps: float
    dt_s: float
    theta0_rad: float

    @property
    def turn_rad(self) -> float:
        """Rotation in one step [rad, >= 0]."""
        return abs(self.omega_radps) * self.dt_s

    @property
    def direction(self) -> float:
        """+1 turning counter-clockwise (omega >= 0), -1 clockwise."""
        return 1.0 if self.omega_radps >= 0 else -1.0

    def arc_starts(self, theta: np.ndarray) -> np.ndarray:
        """The lower end of each step's attitude arc for step-start attitudes theta[:-1] [rad]."""
        a = np.asarray(theta[:-1], dtype=float)
        return a if self.direction > 0 else a - self.turn_rad


def _col(x: np.ndarray) -> np.ndarray:
    """Per-step attitudes (k,) as a column against the designs (k, 1)."""
    return np.asarray(x, dtype=float)[:, None]


SHORT_ARC_RAD = 1e-6          # arcs shorter than this are integrated by the midpoint rule


def arc_integral(antider, absorbed, lo, span):
    """Integral of the absorbed heat over [lo, lo + span] [W rad] (span >= 0), exact, at any
    attitude: whole turns count F(2 pi) - F(0) each, the rest is taken from lo reduced modulo
    2 pi (never a difference of two large attitudes); an arc shorter than SHORT_ARC_RAD by its
    midpoint (below the rounding of F)."""
    turns = np.floor(span / TWO_PI)
    rem = span - TWO_PI * turns
    u = np.mod(lo, TWO_PI)
    rest = antider(u + rem) - antider(u)
    short = rem < SHORT_ARC_RAD
    if np.any(short):
        rest = np.where(short, absorbed(u + 0.5 * rem) * rem, rest)
    return turns * (antider(TWO_PI) - antider(0.0)) + rest


def _overlap(u, rem, lo, hi):
    """Length of [u, u + rem] inside [lo, hi]; exactly rem when inside, 0 when outside."""
    inside = rem - np.maximum(0.0, lo - u) - np.maximum(0.0, u + rem - hi)
    return np.where((u >= hi) | (u + rem <= lo), 0.0, np.maximum(inside, 0.0))


class _ColdGuard:
    """The cold guard of a law (`cold_hold_next`), skipped while every design is clearly warm."""

    def __init__(self, cfg, n_cells: int, temp0_k) -> None:
        self.cfg = cfg
        self.guard_k = np.broadcast_to(np.asarray(cfg.cold_guard_k, dtype=float), (n_cells,))
        self.cold = np.asarray(cold_hold_next(cfg, np.zeros(n_cells, dtype=bool), temp0_k), dtype=bool)
        self.any = bool(self.cold.any())

    def update(self, temp_k) -> np.ndarray | None:
        """Advance the guard; the designs it released this step (None if none)."""
        if not (self.any or (temp_k < self.guard_k).any()):
            return None
        was = self.cold
        self.cold = np.asarray(cold_hold_next(self.cfg, was, temp_k), dtype=bool)
        self.any = bool(self.cold.any())
        released = was & ~self.cold
        return released if released.any() else None


class _Passive:
    """Always open: f = 1 and the exact mean absorbed heat over each step's arc."""

    dynamic = False

    def __init__(self, st: Setting, law: LawConfig | None, p_grid: ThermalParams) -> None:
        self.st = st
        self.antider = absorbed_heat_antiderivative_fn(st.p)
        self.absorbed = absorbed_heat_fn(st.p)
        self.thresholds = (None, None)

    def inputs(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        k, turn = theta.size - 1, self.st.turn_rad
        lo = _col(self.st.arc_starts(theta))
        if turn > 0.0:
            q = arc_integral(self.antider, self.absorbed, lo, turn) / turn
        else:
            q = self.absorbed(lo)
        return np.ones((k, self.st.n_cells)), np.broadcast_to(q, (k, self.st.n_cells))


class _Deployment:
    """The paper's law (`deprover_control.thermal_law`, hysteresis and cold guard included).

    Synced designs follow the periodic schedule: turning forward the lid is closed on
    (Th1, Th2 + h) each turn, turning back on (Th1 - h, Th2); the whole turn where the band or
    the wider band is the whole turn, never where the band is empty. A design is unsynced from
    the start or a release of the cold guard until its first switch, holding its state."""

    dynamic = True

    def __init__(self, st: Setting, law: LawConfig | None, p_grid: ThermalParams) -> None:
        law = law_config_for(p_grid) if law is None else law
        self.thresholds = (law.theta_th1_rad, law.theta_th2_rad)
        try:
            flat = _flat_law(law, st.grid, st.n_cells)
        except ValueError as err:
            raise ParameterError(f'the law\'s thresholds (shape {np.shape(law.theta_th1_rad)}) do not fit the '
                                 f'design grid {st.grid}') from err
        self.st, self.law = st, flat
        self.antider = absorbed_heat_antiderivative_fn(st.p)
        self.absorbed = absorbed_heat_fn(st.p)
        th1, th2, h = self.law.theta_th1_rad, self.law.theta_th2_rad, self.law.hysteresis_rad
        self.full = self.law.closed_band_full | wide_band_full(self.law)
        self.closed_len = np.where(self.full, TWO_PI,
                                   np.where(self.law.closed_band_empty, 0.0, arc_offset(th2, th1) + h))
        self.closed_start = np.mod(th1 if st.direction > 0 else th2 - self.closed_len, TWO_PI)
        # F at the closed arcs' ends in the arc's frame: c0, c0 + Lc, c0 + 2 pi, c0 + 2 pi + Lc
        self.f_arc = [self.antider(self.closed_start + x) for x in (0.0, self.closed_len, TWO_PI,
                                                                   TWO_PI + self.closed_len)]
        self.closed_turn_j = self.f_arc[1] - self.f_arc[0]
        self.turn_j = self.f_arc[2] - self.f_arc[0]
        self.static = st.turn_rad == 0.0
        temp0 = np.broadcast_to(np.asarray(st.p.initial_temp_k, dtype=float), (st.n_cells,))
        self.guard = _ColdGuard(self.law, st.n_cells, temp0)
        self.state = np.asarray(attitude_open(self.law, np.ones(st.n_cells, dtype=bool), st.theta0_rad), dtype=bool)
        self.unsynced = np.full(st.n_cells, True) if self.static else self.state != self._periodic_state(st.theta0_rad)

    def _periodic_state(self, theta: float) -> np.ndarray:
        off = np.mod(theta - self.closed_start, TWO_PI)
        return ~(self.full | ((off > 0.0) & (off < self.closed_len)))

    def _open_arc(self, lo, span):
        """Open measure [rad] and open absorbed-heat integral [W rad] of the periodic schedule over
        [lo, lo + span] (span >= 0), in the closed arc's own frame (exact at any attitude): the arc
        starts u past the closed arc's start and meets it at most twice, in [0, Lc] and
        [2 pi, 2 pi + Lc]; F is needed only at its own two ends and the arcs' fixed ones."""
        c0, lc, F = self.closed_start, self.closed_len, self.antider
        turns = np.floor(span / TWO_PI)
        rem = span - TWO_PI * turns
        u = np.mod(lo - c0, TWO_PI)
        end = u + rem
        in_first, in_second = _overlap(u, rem, 0.0, lc), _overlap(u, rem, TWO_PI, TWO_PI + lc)
        open_rad = turns * (TWO_PI - lc) + np.maximum(rem - in_first - in_second, 0.0)
        f_u, f_end = F(c0 + u), F(c0 + end)
        closed = (np.where(in_first > 0.0, np.where(end <= lc, f_end, self.f_arc[1]) - f_u, 0.0)
                  + np.where(in_second > 0.0, np.where(end <= TWO_PI + lc, f_end, self.f_arc[3]) - self.f_arc[2], 0.0))
        open_j = turns * (self.turn_j - self.closed_turn_j) + np.where(
            open_rad >= span, f_end - f_u, np.maximum(f_end - f_u - closed, 0.0))
        short = rem < SHORT_ARC_RAD
        if np.any(short):          # below F's rounding: the heat at the arc's middle
            open_j = np.where(short, turns * (self.turn_j - self.closed_turn_j)
                              + (open_rad - turns * (TWO_PI - lc)) * self.absorbed(c0 + u + 0.5 * rem), open_j)
        return open_rad, np.where(open_rad > 0.0, open_j, 0.0)

    def _fraction_and_heat(self, open_rad, open_j, lo):
        """(open fraction of the step, mean absorbed heat over its open part [W]) from the open
        measure [rad] and integral [W rad]; the heat at the arc's start lo where nothing is open."""
        turn = self.st.turn_rad
        f = open_rad / turn
        # a boundary inside a step is located to the rounding of the attitude (~1e-16 x |theta|)
        f = np.where(f < SNAP_FRACTION, 0.0, np.where(f > 1.0 - SNAP_FRACTION, 1.0, f))
        q = np.where(open_rad > 1e-12 * turn, open_j / np.maximum(open_rad, 1e-300), self.absorbed(lo))
        return f, q

    def inputs(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        shape = (theta.size - 1, self.st.n_cells)
        if self.static:
            return np.zeros(shape), np.zeros(shape)          # every step is assembled in `step`
        lo = _col(self.st.arc_starts(theta))
        f, q = self._fraction_and_heat(*self._open_arc(lo, self.st.turn_rad), lo)
        return np.broadcast_to(f, shape), np.broadcast_to(q, shape)

    def step(self, k: int, a: float, b: float, temp_k: np.ndarray, f: np.ndarray, q: np.ndarray) -> None:
        """Correct step k's inputs (views f, q) for the cold guard and the unsynced designs."""
        released = self.guard.update(temp_k)
        if released is not None:
            s = np.asarray(attitude_open(self.law, np.zeros(self.st.n_cells, dtype=bool), a), dtype=bool)
            self.state = np.where(released, s, self.state)
            self.unsynced = np.where(released, self.static | (s != self._periodic_state(a)), self.unsynced)
        if self.unsynced.any():
            self._unsynced_step(a, b, f, q)
        if self.guard.any:
            f[self.guard.cold] = 0.0

    def _unsynced_step(self, a: float, b: float, f: np.ndarray, q: np.ndarray) -> None:
        u = self.unsynced
        if self.static:
            f[u] = self.state[u]
            q[u] = np.broadcast_to(self.absorbed(a), u.shape)[u]
            return
        turn, forward = self.st.turn_rad, self.st.direction > 0
        d = np.broadcast_to(switch_distance(self.law, self.state, a, self.st.direction), u.shape)
        first = np.minimum(d, turn)                     # in the held state, then the periodic schedule
        rest = turn - first
        first_lo = a if forward else a - first
        m_later, w_later = self._open_arc(a + first if forward else a - turn, rest)
        held_j = arc_integral(self.antider, self.absorbed, first_lo, first)
        later = d < turn
        open_rad = np.where(self.state, first, 0.0) + np.where(later, m_later, 0.0)
        open_j = np.where(self.state, held_j, 0.0) + np.where(later, w_later, 0.0)
        f_u, q_u = self._fraction_and_heat(open_rad, open_j, np.full(u.shape, a if forward else a - turn))
        f[u], q[u] = f_u[u], q_u[u]
        self.unsynced = u & (d > turn)


class _Thermostat:
    """Open wherever opening cools (`thermal_law.thermostat_decide`), decided at attitudes
    sampled every <= THERMOSTAT_SAMPLE_RAD along each step with the step's starting temperature."""

    dynamic = True

    def __init__(self, st: Setting, law: LawConfig | None, p_grid: ThermalParams) -> None:
        self.st = st
        self.thresholds = (None, None)
        stat = thermostat_config_for(st.p)
        model, n = stat.model, st.n_cells
        self.k = np.broadcast_to(np.asarray(model.emission_w_per_k4, dtype=float), (n,))
        self.alpha = np.broadcast_to(np.asarray(model.sun_w, dtype=float), (n,)) / self.k      # K^4
        self.beta = np.broadcast_to(np.asarray(model.ground_w, dtype=float), (n,)) / self.k
        self.uniform = bool(np.allclose(self.alpha, self.alpha[0], rtol=1e-12, atol=0.0)
                            and np.allclose(self.beta, self.beta[0], rtol=1e-12, atol=0.0))
        self.sun_x, self.sun_z = float(model.sun_x), float(model.sun_z)
        self.samples = max(1, int(math.ceil(st.turn_rad / THERMOSTAT_SAMPLE_RAD)))
        self.sub = (np.arange(self.samples) + 0.5) / self.samples    # midpoints of equal parts of each arc
        self.hysteresis_k = stat.hysteresis_k
        temp0 = np.broadcast_to(np.asarray(st.p.initial_temp_k, dtype=float), (n,))
        self.guard = _ColdGuard(stat, n, temp0)
        self.is_open = np.ones(n, dtype=bool)                       # as the paper law starts: open if it helps

    def inputs(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # keeps this chunk's samples (u, v; sorted g and their sums) for `step` to read by index
        a = theta[:-1]
        angles = _col(a) + (self.st.omega_radps * self.st.dt_s) * self.sub[None, :]
        c, s = np.cos(angles), np.sin(angles)
        self.u = np.maximum(0.0, self.sun_z * c - self.sun_x * s)      # (k, samples)
        self.v = 1.0 - c
        if self.uniform:
            g = self.alpha[0] * self.u + self.beta[0] * self.v         # absorbed per emission [K^4]
            self.g_sorted = np.sort(g, axis=1)
            self.g_sums = np.concatenate([np.zeros((a.size, 1)), np.cumsum(self.g_sorted, axis=1)], axis=1)
            self.g_last = g[:, -1]
        shape = (a.size, self.st.n_cells)
        return np.zeros(shape), np.zeros(shape)                        # every step is assembled in `step`

    def step(self, k: int, a: float, b: float, temp_k: np.ndarray, f: np.ndarray, q: np.ndarray) -> None:
        self.guard.update(temp_k)
        t2 = temp_k * temp_k
        cooler = np.maximum(temp_k - self.hysteresis_k, 0.0)
        c2 = cooler * cooler
        bound = np.where(self.is_open, t2 * t2, c2 * c2)               # opening cools where g < bound
        if self.uniform:
            count = np.searchsorted(self.g_sorted[k], bound)
            f[:] = count / self.samples
            q[:] = self.k * self.g_sums[k][count] / np.maximum(count, 1)
            self.is_open = self.g_last[k] < bound
        else:
            g = self.alpha * self.u[k][:, None] + self.beta * self.v[k][:, None]     # (samples, n)
            opened = g < bound
            count = opened.sum(axis=0)
            f[:] = count / self.samples
            q[:] = self.k * (g * opened).sum(axis=0) / np.maximum(count, 1)
            self.is_open = opened[-1]
        if self.guard.any:
            f[self.guard.cold] = 0.0
            self.is_open = self.is_open & ~self.guard.cold


ENGINES = {'passive': _Passive, 'deployment': _Deployment, 'thermostat': _Thermostat}

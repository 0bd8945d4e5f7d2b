"""The attitude-switched deployment law of the paper's eq. (1)-(2), as flown.

Eq. (1)-(2): the lid is closed (theta_AB = 0) while theta_Th1 < theta_R < theta_Th2 (the
radiator B1 faces the hot surface), open (theta_AB = 180 deg) otherwise (B1 faces space).

What a flight engineer adds (the paper does not):
* Hysteresis on the attitude: open -> closed as soon as theta_R enters (Th1, Th2); closed ->
  open only once theta_R has left the wider band (Th1 - h, Th2 + h). The lid never opens inside
  the hot band, and estimator noise at a threshold cannot make it chatter. Where the wider band
  covers the whole turn (the open arc is no wider than 2 h), a closed lid stays closed.
* Cold protection: below `cold_guard_k` (default 10 K above the -30 degC limit) the lid is held
  closed, keeping the internal heat Q_R in (closed: dT/dt = Q_R / C >= 0), until the temperature
  is back above `cold_release_k`. So the law can never freeze the rover.

Two limits, one meaning each: thresholds equal (Th1 = Th2, e.g. (pi, pi)) make the closed band
empty: no attitude is too hot, open everywhere; (0, 2 pi) make it the whole turn: every attitude
is too hot (the open face is above the limit even facing space), closed everywhere.

Angles in rad (any value: the arcs are measured modulo 2 pi); temperatures in K. Pure: no ROS,
no simulator. Every function works on floats and, elementwise, on numpy arrays (the thermal
studies run a whole design grid at once).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi


def arc_offset(theta_rad, lo_rad):
    """Counter-clockwise angle from lo to theta, in [0, 2 pi) [rad]."""
    return np.mod(theta_rad - lo_rad, TWO_PI)


def in_band(theta_rad, lo_rad, hi_rad):
    """True where theta lies strictly inside the counter-clockwise arc from lo to hi."""
    off = arc_offset(theta_rad, lo_rad)
    return (off > 0.0) & (off < arc_offset(hi_rad, lo_rad))


@dataclass(frozen=True)
class LawConfig:
    """Thresholds and margins of the switching law [rad, K] (floats or equal-shape arrays)."""

    theta_th1_rad: float
    theta_th2_rad: float
    hysteresis_rad: float = math.radians(3.0)
    cold_guard_k: float = 243.15 + 10.0
    cold_release_k: float = 243.15 + 15.0

    def __post_init__(self) -> None:
        for name in ('theta_th1_rad', 'theta_th2_rad', 'hysteresis_rad', 'cold_guard_k', 'cold_release_k'):
            v = np.asarray(getattr(self, name), dtype=float)
            if not np.all(np.isfinite(v)):
                raise ValueError(f'{name} = {getattr(self, name)!r} must be finite')
        h = np.asarray(self.hysteresis_rad)
        if np.any(h < 0.0) or np.any(h >= math.pi / 2):
            raise ValueError(f'hysteresis_rad = {self.hysteresis_rad!r} is outside the allowed range [0, pi/2)')
        if np.any(np.asarray(self.cold_guard_k) <= 0.0) or np.any(np.asarray(self.cold_guard_k) > self.cold_release_k):
            raise ValueError(f'cold_guard_k = {self.cold_guard_k!r} K must be > 0 and <= cold_release_k = '
                             f'{self.cold_release_k!r} K')

    @property
    def closed_band_full(self):
        """True where every attitude is too hot, (Th1, Th2) = (0, 2 pi): closed everywhere."""
        return (np.asarray(self.theta_th1_rad) == 0.0) & (np.asarray(self.theta_th2_rad) == TWO_PI)

    @property
    def closed_band_empty(self):
        """True where no attitude is too hot (equal thresholds): open everywhere."""
        return (arc_offset(self.theta_th2_rad, self.theta_th1_rad) == 0.0) & ~self.closed_band_full


def wide_band_full(cfg: LawConfig):
    """True where the band a closed lid must leave, (Th1 - h, Th2 + h), is the whole turn."""
    return ~cfg.closed_band_empty & (arc_offset(cfg.theta_th2_rad, cfg.theta_th1_rad) + 2.0 * cfg.hysteresis_rad
                                     >= TWO_PI)


def cold_hold_next(cfg: LawConfig, cold_hold, temp_k):
    """The cold guard: on below cold_guard_k, off again only above cold_release_k [K]."""
    return np.where(cold_hold, temp_k < cfg.cold_release_k, temp_k < cfg.cold_guard_k)


def attitude_open(cfg: LawConfig, was_open, theta_r_rad):
    """The attitude part of the law: open at theta_R [rad], given whether it was open (eq. (1)-(2)
    with the hysteresis; no cold guard)."""
    h = cfg.hysteresis_rad
    stays_closed_band = in_band(theta_r_rad, cfg.theta_th1_rad - h, cfg.theta_th2_rad + h) | wide_band_full(cfg)
    hot = np.where(was_open, in_band(theta_r_rad, cfg.theta_th1_rad, cfg.theta_th2_rad), stays_closed_band)
    return ~cfg.closed_band_full & (~hot | cfg.closed_band_empty)


def decide(cfg: LawConfig, was_open, cold_hold, theta_r_rad, temp_k):
    """Next (open, cold_hold) for attitude theta_R [rad] and temperature [K], given the last."""
    if _all_floats(theta_r_rad, temp_k, cfg.theta_th1_rad, cfg.theta_th2_rad, cfg.hysteresis_rad,
                   cfg.cold_guard_k, cfg.cold_release_k) and _all_bools(was_open, cold_hold):
        return _decide_scalar(cfg, bool(was_open), bool(cold_hold), theta_r_rad, temp_k)
    cold = cold_hold_next(cfg, cold_hold, temp_k)
    is_open = ~cold & attitude_open(cfg, was_open, theta_r_rad)
    if np.ndim(is_open) == 0:
        return bool(is_open), bool(cold)
    return is_open, cold


def _all_floats(*values) -> bool:
    return all(isinstance(v, float) for v in values)


def _all_bools(*values) -> bool:
    return all(isinstance(v, (bool, np.bool_)) for v in values)


def _decide_scalar(cfg: LawConfig, was_open: bool, cold_hold: bool, theta: float, temp_k: float) -> tuple[bool, bool]:
    """`decide` of one rover (the controller's per-tick call): the same comparisons on the same
    numbers with math instead of numpy (Python's float % is numpy's mod: floored, fmod-based;
    tests/control/test_thermal_law_scalar.py holds them equal)."""
    th1, th2, h = cfg.theta_th1_rad, cfg.theta_th2_rad, cfg.hysteresis_rad

    def inside(lo: float, hi: float) -> bool:
        off = (theta - lo) % TWO_PI
        return off > 0.0 and off < (hi - lo) % TWO_PI
    cold = temp_k < cfg.cold_release_k if cold_hold else temp_k < cfg.cold_guard_k
    full = th1 == 0.0 and th2 == TWO_PI
    empty = (th2 - th1) % TWO_PI == 0.0 and not full
    wide_full = not empty and (th2 - th1) % TWO_PI + 2.0 * h >= TWO_PI
    hot = inside(th1, th2) if was_open else (inside(th1 - h, th2 + h) or wide_full)
    return (not cold) and (not full) and ((not hot) or empty), cold


def initial_decision(cfg: LawConfig, theta_r_rad, temp_k):
    """(open, cold_hold) of a law started at this attitude and temperature (no history)."""
    return decide(cfg, np.ones_like(np.asarray(theta_r_rad), dtype=bool), np.zeros_like(np.asarray(temp_k), dtype=bool),
                  theta_r_rad, temp_k)


def switch_distance(cfg: LawConfig, is_open, theta_r_rad, direction):
    """Rotation [rad, >= 0] until the attitude part of the law changes its decision, turning
    in `direction` (+1 counter-clockwise, -1 clockwise) at constant temperature; inf where it
    never changes (closed band empty or full, or closed with the wider band the whole turn)."""
    h = cfg.hysteresis_rad
    fwd = direction > 0
    # open: the next entry into (Th1, Th2): at Th1 turning forward, at Th2 turning back
    # closed: the exit of (Th1 - h, Th2 + h): at Th2 + h forward, at Th1 - h back
    target = np.where(is_open, np.where(fwd, cfg.theta_th1_rad, cfg.theta_th2_rad),
                      np.where(fwd, cfg.theta_th2_rad + h, cfg.theta_th1_rad - h))
    dist = np.where(fwd, arc_offset(target, theta_r_rad), arc_offset(theta_r_rad, target))
    never = cfg.closed_band_empty | cfg.closed_band_full | (~np.asarray(is_open, dtype=bool) & wide_band_full(cfg))
    return np.where(never, np.inf, dist)


# ---------------------------------------------------------------- the thermostat (beyond the paper)
POLICIES = ('paper', 'thermostat')


@dataclass(frozen=True)
class RadiatorModel:
    """What the thermostat knows of the open radiator B1: the heat it absorbs at attitude theta,
    sun_w max(0, sun_z cos theta - sun_x sin theta) + ground_w (1 - cos theta) [W], and its
    emission coefficient e sigma A [W/K^4] (the plant's thermal model in five numbers, computed
    from it, never typed in: `deprover_sim.thermal.model.radiator_model`)."""

    sun_w: float
    sun_x: float
    sun_z: float
    ground_w: float
    emission_w_per_k4: float

    def absorbed_w(self, theta_r_rad):
        c, s = np.cos(theta_r_rad), np.sin(theta_r_rad)
        return self.sun_w * np.maximum(0.0, self.sun_z * c - self.sun_x * s) + self.ground_w * (1.0 - c)


@dataclass(frozen=True)
class ThermostatConfig:
    """The thermostat: open wherever opening cools the rover at its present attitude (the face
    emits more than it absorbs), with a temperature hysteresis, and never when cold (the same
    cold guard as the paper's law) [K]."""

    model: RadiatorModel
    hysteresis_k: float = 0.3
    cold_guard_k: float = 243.15 + 10.0
    cold_release_k: float = 243.15 + 15.0


def thermostat_decide(cfg: ThermostatConfig, was_open, cold_hold, theta_r_rad, temp_k):
    """Next (open, cold_hold): closed -> open once opening cools by the hysteresis margin
    (e sigma A (T - h)^4 > Q_abs(theta)), open -> closed as soon as it no longer cools or the
    rover is cold. Elementwise over arrays."""
    t = np.asarray(temp_k, dtype=float)
    cold = np.where(cold_hold, t < cfg.cold_release_k, t < cfg.cold_guard_k)
    q = cfg.model.absorbed_w(theta_r_rad)
    k = cfg.model.emission_w_per_k4
    cools = k * t ** 4 > q
    cools_clearly = k * np.maximum(t - cfg.hysteresis_k, 0.0) ** 4 > q
    is_open = ~cold & np.where(was_open, cools, cools_clearly)
    if np.ndim(is_open) == 0:
        return bool(is_open), bool(cold)
    return is_open, cold


def thermostat_switch_distance(cfg: ThermostatConfig, is_open: bool, theta_r_rad: float, direction: float,
                               temp_k: float, step_rad: float = math.radians(1.0)) -> float:
    """Rotation [rad] until the thermostat's decision changes, turning in `direction` at constant
    temperature, to step_rad (scanned over one turn); inf if it does not change in a turn."""
    k = np.arange(1, int(math.ceil(TWO_PI / step_rad)) + 1)
    angles = theta_r_rad + math.copysign(1.0, direction) * step_rad * k
    opened, _ = thermostat_decide(cfg, np.full(k.shape, is_open), np.zeros(k.shape, dtype=bool), angles,
                                  np.full(k.shape, float(temp_k)))
    changed = np.flatnonzero(opened != is_open)
    return float(step_rad * k[changed[0]] - step_rad) if changed.size else math.inf

"""The switching law's scalar path (`decide` of one rover, the controller's per-tick call) gives
the array path's decisions on the same inputs, edge cases included: thresholds on the arc's
ends, the closed band empty, full and wider than the turn, the cold guard's limits."""
from __future__ import annotations

import math

import numpy as np

from deprover_control.thermal_law import TWO_PI, LawConfig, attitude_open, cold_hold_next, decide


def _array_decide(cfg: LawConfig, was_open, cold_hold, theta, temp):
    cold = cold_hold_next(cfg, cold_hold, temp)
    return ~cold & attitude_open(cfg, was_open, theta), cold


def test_the_scalar_law_decides_as_the_array_law():
    rng = np.random.default_rng(7)
    laws = [LawConfig(1.2, 5.1), LawConfig(0.0, TWO_PI), LawConfig(2.0, 2.0), LawConfig(5.0, 1.0),
            LawConfig(0.3, 6.2, hysteresis_rad=0.1), LawConfig(math.radians(73.16), math.radians(288.45))]
    checked = 0
    for cfg in laws:
        specials = [cfg.theta_th1_rad, cfg.theta_th2_rad, cfg.theta_th1_rad - cfg.hysteresis_rad,
                    cfg.theta_th2_rad + cfg.hysteresis_rad, 0.0, TWO_PI, -1e-12, math.pi]
        thetas = np.concatenate([rng.uniform(-7.0, 13.0, 400), specials])
        temps = np.concatenate([rng.uniform(240.0, 270.0, 20), [cfg.cold_guard_k, cfg.cold_release_k]])
        for theta in thetas:
            for temp in temps:
                for was_open in (False, True):
                    for cold_hold in (False, True):
                        want = _array_decide(cfg, np.array(was_open), np.array(cold_hold), np.array(theta),
                                             np.array(temp))
                        got = decide(cfg, was_open, cold_hold, float(theta), float(temp))
                        assert got == (bool(want[0]), bool(want[1])), (cfg, theta, temp, was_open, cold_hold)
                        assert type(got[0]) is bool and type(got[1]) is bool
                        checked += 1
    assert checked == len(laws) * 408 * 22 * 4

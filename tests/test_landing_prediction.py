"""Landing prediction from the geometry against the plant's contact dynamics, for hops from each
resting face: once the lid is closed in flight, deprover_control.landing predicts the first
touchdown from the true state (centre-of-mass parabola, the closed rover's lowest corner spinning
at its rate); the dynamics, checked every 5 ms, find it."""
from __future__ import annotations

import math
import statistics

import pytest

from deprover_control.enums import RestingAttitude as R
from deprover_sim.hop.manoeuvres import run_manoeuvre

FACES = (R.UPRIGHT, R.UPSIDE_DOWN, R.HINGE_SIDE, R.FAR_SIDE)
# Measured (1e-3 N m, push to 60 deg, 5 ms checks): prediction - touchdown = +1.4 ms (UPRIGHT),
# +8.7 ms (UPSIDE_DOWN), +217 ms (HINGE_SIDE: a grazing corner, where a small spin error moves the
# contact a lot), -7.2 ms (FAR_SIDE); at 3e-4 N m: +9.7, +2.7, -5.0, +46 ms.


@pytest.fixture(scope='module')
def hops():
    """One hop from each face, to its first touchdown (about 4 s each)."""
    return {f: run_manoeuvre(f, 1e-3, math.radians(60.0), chunk_s=0.005, to_touchdown=True, t_max_s=200.0)
            for f in FACES}


@pytest.mark.parametrize('face', FACES)
def test_the_predicted_touchdown_matches_the_dynamics(hops, face):
    r = hops[face]
    assert r.lifted_off and math.isfinite(r.predicted_touchdown_s) and math.isfinite(r.touchdown_time_s), r
    err = r.predicted_touchdown_s - r.touchdown_time_s
    flight = r.touchdown_time_s - r.liftoff_time_s
    assert abs(err) <= 0.25 and abs(err) <= 0.02 * flight, f'{face.name}: {err:+.3f} s over a {flight:.1f} s flight'


def test_the_typical_error_is_within_two_checks(hops):
    errors = [abs(r.predicted_touchdown_s - r.touchdown_time_s) for r in hops.values()]
    assert statistics.median(errors) <= 0.01, errors

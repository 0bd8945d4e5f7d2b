"""The manoeuvre table: what one lid swing does from each resting face (hop.manoeuvres)."""
from __future__ import annotations

import math
import subprocess
from pathlib import Path

import pytest

from deprover_control.enums import RestingAttitude as R
from deprover_sim.hop.manoeuvres import run_manoeuvre

CLI = str(Path(__file__).resolve().parents[1] / 'scripts/deprover')


def test_upside_down_the_main_body_swings_and_throws_the_rover_toward_its_hinge():
    # deploy B (section 5): A on the ground, B swings; the hinge of the upside-down rover is on
    # the world's -X side. Measured: lifts off, 0.89 m toward -X, rests on the far side after ~120 s
    r = run_manoeuvre(R.UPSIDE_DOWN, 1e-3, math.radians(60.0))
    assert r.lifted_off and r.dx_m < -0.5, r
    assert r.end in {c.name for c in R if c != R.UNKNOWN}, 'comes to rest on a face'


def test_upright_the_lid_swings_and_the_rover_hops_toward_the_hinge_side():
    r = run_manoeuvre(R.UPRIGHT, 1e-3, math.radians(60.0))
    assert r.lifted_off and r.dx_m > 0.05, r


def test_a_push_too_weak_to_swing_the_lid_leaves_the_rover_where_it_was():
    # 1e-5 N m is below the 1.4e-5 N m that lifts the lid off its stop at 1e-4 G
    r = run_manoeuvre(R.UPRIGHT, 1e-5, math.radians(60.0), t_max_s=60.0)
    assert not r.lifted_off and abs(r.dx_m) < 1e-4 and r.end == 'UPRIGHT', r


@pytest.mark.parametrize('args, field', [(['--torques', '0'], 'torques'), (['--stops', '200'], 'stops'),
                                         (['--torques', 'x'], 'torques'), (['--gravity-g', '1'], 'gravity_g'),
                                         (['--workers', '0'], 'workers')])
def test_bad_input_is_one_line_naming_the_field(args, field):
    run = subprocess.run([CLI, 'manoeuvres', *args], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and field in run.stderr and 'Traceback' not in run.stderr, run.stderr

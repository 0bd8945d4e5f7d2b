"""The plant's jammed hinge (fault injection `inject_hinge_stall_tick`): the hinge holds its angle
under a hop's push, whether it seizes before the push or in the middle of the swing."""
from __future__ import annotations

import math

import pytest

from deprover_control.motor_control import MotorModel
from deprover_control.rover import RoverDescription
from deprover_sim.plant_core import PlantCore, PlantParams

TICK_NS = 20_000_000
PUSH_NM = 1e-3                          # the mission's hop torque
DUTY = PUSH_NM / MotorModel().output_stall_torque_nm     # current drive: duty = torque / stall torque


def _push(jam_at_tick: int | None, ticks: int = 100) -> tuple[PlantCore, list[float]]:
    """2 s of a 1e-3 N m push; the hinge angle after each tick [rad]."""
    core = PlantCore(PlantParams().plant_config(RoverDescription(), MotorModel()))
    hinge = []
    for k in range(ticks):
        if k == jam_at_tick:
            core.jam_hinge()
        core.step(DUTY, True, TICK_NS)
        hinge.append(core.truth.hinge_rad)
    return core, hinge


def test_a_free_hinge_opens_under_the_push():
    _, hinge = _push(None)
    assert hinge[-1] > math.radians(60.0)


def test_a_hinge_jammed_before_the_push_stays_closed_and_the_rover_at_rest():
    core, hinge = _push(0)
    # the closed stop and the jam together: within 1e-5 deg of where it seized (on the stop) under the push
    assert abs(core.jam_rad) < math.radians(1e-5)
    assert max(abs(h - core.jam_rad) for h in hinge) < math.radians(1e-5)
    assert core.path_counts['rest'] >= 95         # a rigid rover at rest: the exact rest path
    # the hinge torque is the jam's share of holding the lid's weight, none of the push
    assert abs(core.truth.torque_nm) < RoverDescription().hinge_gravity_torque_nm < 0.1 * PUSH_NM


@pytest.mark.parametrize('jam_at_tick', [5, 15])
def test_a_hinge_jammed_mid_swing_holds_that_angle(jam_at_tick):
    core, hinge = _push(jam_at_tick)
    jam = core.jam_rad
    assert jam == pytest.approx(hinge[jam_at_tick - 1], abs=1e-15) and jam > math.radians(0.1)
    # the swinging lid stops at once: the stiff jam gives at most 0.01 deg
    assert max(abs(h - jam) for h in hinge[jam_at_tick:]) < math.radians(0.01)

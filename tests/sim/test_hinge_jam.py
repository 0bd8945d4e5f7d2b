"""The plant's jammed hinge (fault injection `inject_hinge_stall_tick`): the hinge holds its angle
under a hop's push, whether it seizes before the push or in the middle of the swing; and the
controller's stall threshold checked against the free hinge on every face."""
from __future__ import annotations

import math

import pytest

from deprover_control.controller import HINGE_STALL_LOAD_FACTOR, ControllerConfig
from deprover_control.enums import RestingAttitude
from deprover_control.motor_control import MotorModel
from deprover_control.resting import NOMINAL_PITCH_RAD
from deprover_control.rover import RoverDescription
from deprover_sim.hop.contact import GroundContact
from deprover_sim.hop.dynamics import ContactDynamics
from deprover_sim.hop.motor import constant_torque
from deprover_sim.hop.multibody import TwoBodyModel
from deprover_sim.hop.simulation import initial_state, resting_state
from deprover_sim.hop.studies import RoverParams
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


@pytest.mark.parametrize('face', list(NOMINAL_PITCH_RAD), ids=lambda f: f.name)
def test_a_push_at_the_stall_threshold_moves_a_free_hinge_well_within_hop_stall_s(face):
    # the controller calls a push still hop_stall_s after it began a stall once its torque is over
    # HINGE_STALL_LOAD_FACTOR x the gravity load: on every face the free hinge moves
    # hop_stall_angle in under half that time (measured 0.5-1.7 s at 1e-4 g)
    cfg = ControllerConfig()
    rover = cfg.rover
    torque = HINGE_STALL_LOAD_FACTOR * rover.hinge_gravity_torque_nm
    model = TwoBodyModel(RoverParams().geometry(), GroundContact(), rover.gravity_mps2)
    if face in (RestingAttitude.UPRIGHT, RestingAttitude.UPSIDE_DOWN):
        y = initial_state(model, 'A' if face == RestingAttitude.UPRIGHT else 'B')
    else:
        y = resting_state(model, NOMINAL_PITCH_RAD[face])
        settle = ContactDynamics(model, constant_torque(0.0), 'dae', 1e-6)
        settle.set_modes_from_heights(y)
        y = settle.full(settle.integrate(0.0, settle.own(y), 5.0, h0=1e-4).y)
    theta0 = y[5] - y[2]
    dyn = ContactDynamics(model, constant_torque(torque), 'dae', 1e-6)
    dyn.set_modes_from_heights(y)
    moved_at = []

    def on_step(t: float, yy) -> str | None:
        if abs(yy[5] - yy[2] - theta0) >= cfg.hop_stall_angle_rad:
            moved_at.append(t)
            return 'moved'
        return None

    dyn.integrate(0.0, dyn.own(y), cfg.hop_stall_s, h0=1e-4, on_step=on_step)
    assert moved_at and moved_at[0] < 0.5 * cfg.hop_stall_s

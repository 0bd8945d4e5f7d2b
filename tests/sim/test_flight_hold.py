"""In flight, the closed lid pressed onto its stop by a constant torque (the controller's
`flight_hold_torque_nm`): the spin alone throws a free lid off the stop; held, the rover is one
rigid body, and the plant's closed-form flight for it matches the integrated contact DAE."""
from __future__ import annotations

import math

import numpy as np
import pytest

from deprover_control.controller import ControllerConfig
from deprover_control.motor_control import MotorModel
from deprover_control.rover import RoverDescription
from deprover_sim.plant_core import PlantCore, PlantParams

SPIN_RADPS = 0.6                     # about the tumble after the nominal hop (0.56-0.59 rad/s)
HOLD_NM = ControllerConfig().flight_hold_torque_nm
HOLD_DUTY = -HOLD_NM / MotorModel().output_stall_torque_nm     # current drive: duty = torque / stall torque
TICK_NS = 20_000_000


def _spinning_closed_rover(rigid_path: bool = True) -> PlantCore:
    """The closed rover 10 m up, spinning at SPIN_RADPS as one rigid body."""
    core = PlantCore(PlantParams().plant_config(RoverDescription(), MotorModel()))
    y = core.y.copy()
    y[[1, 4]] += 10.0
    xc, zc = core.model.com(y)[0:2]
    for k in (0, 3):                                   # rigid rotation about the centre of mass
        y[6 + k] = -SPIN_RADPS * (y[k + 1] - zc)
        y[6 + k + 1] = SPIN_RADPS * (y[k] - xc)
    y[8] = y[11] = SPIN_RADPS
    core.y = y
    if not rigid_path:
        core._rigid_in_flight = lambda: False
    return core


def _fly(core: PlantCore, duty: float, ticks_ns: list[int]) -> None:
    for dt in ticks_ns:
        core.step(duty, duty != 0.0, dt)


def test_the_spin_throws_a_free_closed_lid_off_its_stop_and_the_plant_integrates_it():
    core = _spinning_closed_rover()
    _fly(core, 0.0, [TICK_NS] * 25)                    # 0.5 s, motor off
    # from rest on the stop at ~0.26 rad/s^2 (the opening torque over the hinge's inertia)
    assert core.path_counts['ballistic'] == 0            # still at the start, but not in equilibrium
    assert math.radians(0.5) < core.model.hinge(core.y)[0] < math.radians(3.0)


def test_pressed_by_the_hold_torque_the_lid_stays_on_its_stop_and_the_plant_flies_it_in_closed_form():
    settle = [TICK_NS] * 25                            # the stop's contact rings down
    held = _spinning_closed_rover()
    _fly(held, HOLD_DUTY, settle + [500_000_000] * 20)  # then 10 s of 0.5 s ticks
    ref = _spinning_closed_rover(rigid_path=False)      # the contact DAE all the way
    _fly(ref, HOLD_DUTY, settle + [500_000_000] * 20)
    # the stop's load rings down over ~3 s (a sink of 1e-5 rad), then every tick in closed form
    assert held.path_counts['ballistic'] >= 14 and ref.path_counts['ballistic'] == 0
    for core in (held, ref):
        theta, thd = core.model.hinge(core.y)
        assert -2e-5 < theta <= 0.0 and abs(thd) < 1e-4       # on the stop (a penalty contact: sunk 1.2e-5 rad)
    # the same flight: attitude, spin, centre of mass
    assert held.y[5] == pytest.approx(ref.y[5], abs=1e-6)
    assert held.y[11] == pytest.approx(ref.y[11], rel=1e-6)
    assert np.allclose(held.model.com(held.y), ref.model.com(ref.y), atol=1e-7)


def test_the_hold_torque_exceeds_the_spins_opening_torque_with_margin():
    # the stop's load at the equilibrium sink: hold - opening torque = k_stop (-theta)
    core = _spinning_closed_rover(rigid_path=False)
    _fly(core, HOLD_DUTY, [TICK_NS] * 50)
    load = -core.model.k_stop * core.model.hinge(core.y)[0]
    opening = HOLD_NM - load
    assert 0.0 < opening < 0.5 * HOLD_NM                # 6.9e-4 N m s^2 x spin^2 = 2.5e-4 N m at 0.6 rad/s
    assert opening == pytest.approx(6.9e-4 * SPIN_RADPS ** 2, rel=0.05)

"""The estimator classifies the resting attitude from the plant's own sensor samples (noisy
accelerometer, latched contact switches) for the closed rover on each of its four faces."""
from __future__ import annotations

import math

import pytest

from deprover_control.enums import Phase, RestingAttitude as R
from deprover_control.estimator import AttitudeEstimatorCore, EstimatorConfig
from deprover_control.resting import NOMINAL_PITCH_RAD
from deprover_sim.hop.simulation import resting_state
from deprover_sim.plant_core import PlantCore, PlantParams
from deprover_control.motor_control import MotorModel
from deprover_control.rover import RoverDescription

TICK_NS = 20_000_000


def _plant_on_face(pitch: float, seed: int = 3) -> PlantCore:
    plant = PlantCore(PlantParams(seed=seed).plant_config(RoverDescription(), MotorModel()))
    plant.y = resting_state(plant.model, pitch)
    plant.dyn.set_modes_from_heights(plant.y)
    return plant


@pytest.mark.parametrize('cls', list(NOMINAL_PITCH_RAD))
def test_the_estimator_finds_the_face_the_plant_rests_on(cls):
    plant = _plant_on_face(NOMINAL_PITCH_RAD[cls])
    est = AttitudeEstimatorCore(EstimatorConfig())
    out = None
    for k in range(100):                       # 2 s at 50 Hz: settle, then be still
        plant.step(0.0, False, TICK_NS)
        gyro, accel = plant.imu()
        out = est.step(plant.t_ns, gyro, accel, plant.contact_switches(), plant.encoder(0.02)[:2])
    assert out.phase == Phase.ON_GROUND
    assert out.resting.attitude == cls, out.resting
    assert out.resting.confidence > 0.95
    truth_pitch = math.atan2(math.sin(plant.truth.body_b[2]), math.cos(plant.truth.body_b[2]))
    assert math.atan2(math.sin(out.resting.pitch_rad - truth_pitch), math.cos(out.resting.pitch_rad - truth_pitch)) \
        == pytest.approx(0.0, abs=math.radians(1.0))


def test_no_resting_class_in_flight_or_while_moving():
    plant = _plant_on_face(0.0)
    est = AttitudeEstimatorCore(EstimatorConfig())
    first = est.step(0, 0.0, plant.imu()[1], plant.contact_switches(), (0.0, 0.0))
    assert first.resting.attitude == R.UNKNOWN, 'not yet still for 0.5 s'
    out = est.step(TICK_NS, 0.5, plant.imu()[1], [False] * 8, (0.0, 0.0))
    out = est.step(2 * TICK_NS, 0.5, plant.imu()[1], [False] * 8, (0.0, 0.0))
    assert out.phase == Phase.IN_FLIGHT and out.resting.attitude == R.UNKNOWN

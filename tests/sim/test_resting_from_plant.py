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
        sun_angle, _, visible = plant.sun_sensor()
        out = est.step(plant.t_ns, gyro, accel, plant.contact_switches(), plant.encoder(0.02)[:2],
                       (sun_angle, visible))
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


def test_the_at_rest_path_holds_only_a_static_equilibrium():
    # started 1 um too deep, the springs push the rover up at 0.017 m/s^2: that is not rest, and
    # the plant integrates it (it used to hold it, and the accelerometer read 20 g_asteroid for
    # ever); once the contact has settled the rest path takes over, the sensors reading 1 g
    plant = _plant_on_face(0.0)
    plant.step(0.0, False, TICK_NS)
    assert plant.path_counts['rest'] == 0
    for _ in range(100):
        plant.step(0.0, False, TICK_NS)
    assert plant.path_counts['rest'] > 50
    fx, fz = plant.truth.accel_b_world
    assert math.hypot(fx, fz + plant.cfg.gravity_mps2) == pytest.approx(plant.cfg.gravity_mps2, rel=1e-3)

"""Position from the onboard sensors: the plant's accelerometer is the mean specific force over
each sample (a delta-velocity IMU), and the estimator dead-reckons the centre of mass's x through
the push, the flight, the bounces and the slide, from the plant's own samples (no truth)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from deprover_control.estimator import AttitudeEstimatorCore, EstimatorConfig
from deprover_control.motor_control import MotorModel
from deprover_control.resting import NOMINAL_PITCH_RAD
from deprover_control.rover import RoverDescription
from deprover_sim.hop.simulation import resting_state
from deprover_sim.plant_core import PlantCore, PlantParams

TICK_NS = 20_000_000
TICK_S = TICK_NS / 1e9


def _plant(pitch: float, seed: int = 3, **params) -> PlantCore:
    plant = PlantCore(PlantParams(seed=seed, **params).plant_config(RoverDescription(), MotorModel()))
    plant.y = resting_state(plant.model, pitch)
    plant.dyn.set_modes_from_heights(plant.y)
    return plant


def test_the_accelerometer_measures_a_whole_impact_between_two_samples():
    # the closed rover dropped 5 mm, falling at 30 mm/s sideways and down: the bounce takes a
    # few tens of ms; the sum of the samples (rotated, gravity added back) is B's velocity change
    plant = _plant(0.0, accel_noise_std=0.0, gyro_noise_std=0.0)
    plant.y[1] += 0.005
    plant.y[4] += 0.005
    plant.y[[6, 9]] = 0.03
    plant.y[[7, 10]] = -0.03
    plant.dyn.set_modes_from_heights(plant.y)
    plant.truth = plant._truth(1.0)
    v0 = np.array(plant.y[[9, 10]])
    dv = np.zeros(2)
    peak = 0.0
    for _ in range(50):                           # 1 s: the fall and the first bounce
        phi0 = plant.y[5]
        plant.step(0.0, False, TICK_NS)
        _, (fx, fz) = plant.imu()
        peak = max(peak, math.hypot(fx, fz))
        phi = 0.5 * (phi0 + plant.y[5])
        c, s = math.cos(phi), math.sin(phi)
        dv += np.array([c * fx - s * fz, s * fx + c * fz - plant.cfg.gravity_mps2]) * TICK_S
    assert peak > 100 * plant.cfg.gravity_mps2, 'the impact was sampled'
    true_dv = np.array(plant.y[[9, 10]]) - v0
    assert np.linalg.norm(true_dv) > 0.02
    # rotating each 20 ms sum at one mid attitude is the only approximation: 2 % of the change
    assert np.linalg.norm(dv - true_dv) < 0.02 * np.linalg.norm(true_dv)


def _hop(face, torque_nm: float, seed: int = 3, total_s: float = 150.0) -> tuple[float, float]:
    """Push at a constant torque until the lid passes 90 deg, then close it (saturated PD) and
    hold; the estimator fed the plant's IMU, encoder, switches and sun sensor. (true dx, estimated dx)."""
    plant = _plant(NOMINAL_PITCH_RAD[face], seed)
    est = AttitudeEstimatorCore(EstimatorConfig())
    stall = plant.cfg.motor.output_stall_torque_nm
    x0 = plant.model.com(plant.y)[0]
    est.x_com = x0
    pushed = False
    out = None
    for _ in range(int(total_s / TICK_S)):
        pushed = pushed or plant.truth.hinge_rad > math.radians(90.0)
        tq = torque_nm if not pushed else -(5e-3 * plant.truth.hinge_rad + 2e-2 * plant.truth.hinge_rate_radps)
        plant.step(max(-1e-3, min(torque_nm, tq)) / stall, True, TICK_NS)
        gyro, accel = plant.imu()
        sun_angle, _, visible = plant.sun_sensor()
        out = est.step(plant.t_ns, gyro, accel, plant.contact_switches(), plant.encoder(TICK_S)[:2],
                       (sun_angle, visible))
    return plant.truth.com[0] - x0, out.position_x_m - x0


@pytest.mark.parametrize('face', list(NOMINAL_PITCH_RAD), ids=lambda f: f.name)
def test_dead_reckoning_follows_a_hop_from_each_face_to_rest(face):
    true_dx, est_dx = _hop(face, 1e-3)
    # measured: errors of 0.2-20 mm over 0.09-1.5 m (flights of 60-100 s and bounces)
    assert abs(est_dx - true_dx) < 0.03 + 0.03 * abs(true_dx), (true_dx, est_dx)

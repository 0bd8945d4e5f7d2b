"""Position from the onboard sensors: the plant's IMU is a strapdown one (delta-angle and
delta-velocity over each sample, the latter in B's frame at the sample's stamp), and the estimator dead-reckons the centre of mass's x through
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


def _falling_spinning_rover(spin_radps: float) -> PlantCore:
    """The closed rover 5 mm up, falling at 30 mm/s sideways and down and spinning (one rigid body)."""
    plant = _plant(0.0, accel_noise_std=0.0, gyro_noise_std=0.0)
    y = plant.y
    y[[1, 4]] += 0.005
    xc, zc = plant.model.com(y)[0:2]
    for k in (0, 3):
        y[6 + k] = 0.03 - spin_radps * (y[k + 1] - zc)
        y[6 + k + 1] = -0.03 + spin_radps * (y[k] - xc)
    y[8] = y[11] = spin_radps
    plant.dyn.set_modes_from_heights(y)
    plant.truth = plant._truth(1.0)
    return plant


@pytest.mark.parametrize('tick_ns, spin', [(TICK_NS, 0.0), (TICK_NS, 0.5), (1_000_000_000, 0.5)],
                         ids=['20 ms', '20 ms spinning', 'one 1 s sample spinning'])
def test_the_imu_measures_a_whole_impact_inside_a_sample_exactly(tick_ns, spin):
    # the fall and the first bounce (a few tens of ms) within 1 s: the samples' specific force,
    # rotated with the attitude at each stamp (the gyro's integrated angle), gravity added back, sums
    # to B's velocity change, whether the impact spans two 20 ms samples or lies inside one
    plant = _falling_spinning_rover(spin)
    v0, phi = np.array(plant.y[[9, 10]]), plant.y[5]
    dv = np.zeros(2)
    peak = 0.0
    for _ in range(1_000_000_000 // tick_ns):
        plant.step(0.0, False, tick_ns)
        angle0 = plant.imu_angle_rad
        _, (fx, fz) = plant.imu()
        dt = tick_ns / 1e9
        fx, fz = fx - plant.cfg.accel.bias, fz - plant.cfg.accel.bias
        phi += plant.imu_angle_rad - angle0 - plant.cfg.gyro.bias * dt     # the gyro's delta-angle
        peak = max(peak, math.hypot(fx, fz))
        c, s = math.cos(phi), math.sin(phi)
        dv += np.array([c * fx - s * fz, s * fx + c * fz - plant.cfg.gravity_mps2]) * dt
    assert peak > 10 * plant.cfg.gravity_mps2, 'the impact was sampled'
    true_dv = np.array(plant.y[[9, 10]]) - v0
    assert np.linalg.norm(true_dv) > 0.02
    assert phi == pytest.approx(plant.y[5], abs=1e-12)                    # the delta-angles sum exactly
    assert np.linalg.norm(dv - true_dv) < 1e-9 * np.linalg.norm(true_dv)   # and the delta-velocities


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

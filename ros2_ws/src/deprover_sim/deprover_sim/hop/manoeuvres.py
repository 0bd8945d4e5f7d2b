"""What one lid swing does from each resting face: the manoeuvre table of the traverse.

A manoeuvre is a push with a constant opening hinge torque T until the lid reaches theta_stop
(or the rover leaves the ground, or PUSH_MAX_S has passed), then the lid driven closed (saturated PD, the flight law) and
held closed until the rover is at rest again. The same motor action has different effects by
face: upright, the lid swings (deploy A, the paper's hop); upside down, the main body swings
(deploy B, section 5); on a side, the swing tips or throws the rover. In the 2D model the rover
cannot turn about the vertical, so each face fixes the direction a manoeuvre moves it in the
world (the hinge side for deploy A and B, the top of the rover for the sides).

`run_manoeuvre` integrates the contact dynamics (the plant's, at the default tolerance) from the
closed rover settled on a face to rest and reports where it went and the face it ended on.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from deprover_control.enums import RestingAttitude
from deprover_control.landing import predict_touchdown_s
from deprover_control.rover import RoverDescription
from deprover_control.resting import NOMINAL_PITCH_RAD, nearest_face
from deprover_sim.hop.contact import GroundContact
from deprover_sim.hop.dynamics import ContactDynamics
from deprover_sim.hop.geometry import STANDARD_GRAVITY_MPS2, RoverGeometry, uniform_rover
from deprover_sim.hop.multibody import TwoBodyModel
from deprover_sim.hop.simulation import REST_SPEED_MPS, REST_SPIN_RADPS, resting_state

CHUNK_S = 0.05               # integration chunk between checks [s]
SETTLE_S = 1.0               # the sunk start settles this long before the push [s]
CLOSE_KP_NM_PER_RAD = 5e-3   # closing law: PD on the hinge, saturated at the push torque
CLOSE_KD_NMS_PER_RAD = 2e-2
CLOSED_RAD = math.radians(1.0)
AIRBORNE_M = 1e-6            # every corner this far above the ground: in flight
PUSH_MAX_S = 30.0            # a push that has not reached the stop by then ends (too weak to swing)


@dataclass(frozen=True)
class ManoeuvreResult:
    start: str                   # RestingAttitude name of the start face
    torque_nm: float
    stop_deg: float
    lifted_off: bool
    max_clearance_m: float       # highest lowest-corner height reached [m]
    dx_m: float                  # centre-of-mass displacement in world x, start to rest [m]
    end: str                     # RestingAttitude name of the face it came to rest on ('' if not at rest)
    end_pitch_deg: float
    rest_time_s: float           # from the start of the push (NaN: not at rest by t_max) [s]
    liftoff_time_s: float = math.nan      # first check with every corner off the ground [s]
    touchdown_time_s: float = math.nan    # first check with a corner on the ground again [s]
    predicted_touchdown_s: float = math.nan   # landing.predict_touchdown_s from the true state, once
    #                                           the lid is closed in flight (CHUNK_S resolution) [s]


def run_manoeuvre(start: RestingAttitude, torque_nm: float, stop_rad: float, gravity_g: float = 1e-4,
                  geometry: RoverGeometry | None = None, t_max_s: float = 600.0, chunk_s: float = CHUNK_S,
                  to_touchdown: bool = False) -> ManoeuvreResult:
    """One manoeuvre from the closed rover settled on `start`, to rest or t_max_s (to the first
    touchdown after the landing prediction with `to_touchdown`); state checks every chunk_s (a
    shorter chunk catches shorter grazing contacts)."""
    model = TwoBodyModel(geometry or uniform_rover(), GroundContact(), gravity_g * STANDARD_GRAVITY_MPS2)
    g = model.geometry
    rover = RoverDescription(mass_kg=g.total_mass_kg, width_m=g.width_m, height_m=g.height_a_m + g.height_b_m,
                             ratio_h=g.height_a_m / (g.height_a_m + g.height_b_m), gravity_mps2=model.g)
    pushing = [True]

    def law(t: float, theta: float, theta_dot: float) -> float:
        if pushing[0]:
            return torque_nm
        return max(-torque_nm, min(torque_nm, -CLOSE_KP_NM_PER_RAD * theta - CLOSE_KD_NMS_PER_RAD * theta_dot))

    dyn = ContactDynamics(model, law)
    y = resting_state(model, NOMINAL_PITCH_RAD[start])
    dyn.set_modes_from_heights(y)
    pushing[0] = False
    y = dyn.integrate(0.0, y, SETTLE_S).y
    pushing[0] = True
    x0 = model.com(y)[0]
    t, lifted, clearance = 0.0, False, 0.0
    flight = {'liftoff_time_s': math.nan, 'touchdown_time_s': math.nan, 'predicted_touchdown_s': math.nan}
    while t < t_max_s:
        y = dyn.integrate(SETTLE_S + t, y, SETTLE_S + t + chunk_s).y
        t += chunk_s
        theta = float(y[5] - y[2])
        low = min(model.corner_heights(y))
        clearance = max(clearance, low)
        if not lifted and low > AIRBORNE_M:
            flight['liftoff_time_s'] = t
        lifted = lifted or low > AIRBORNE_M
        if lifted and math.isnan(flight['touchdown_time_s']):
            if low < AIRBORNE_M and not math.isnan(flight['predicted_touchdown_s']):
                flight['touchdown_time_s'] = t
                if to_touchdown:
                    break
            elif math.isnan(flight['predicted_touchdown_s']) and abs(theta) < CLOSED_RAD and abs(y[11] - y[8]) < 1e-3:
                # from the true state now (time 0 of the prediction), the lid closed: one rigid body
                _, z_now, _, vz_now = model.com(y)
                flight['predicted_touchdown_s'] = t + predict_touchdown_s(rover, z_now, vz_now, 0.0, float(y[5]),
                                                                          float(y[11]), closed=True)
        if pushing[0] and (theta >= stop_rad or lifted or t >= PUSH_MAX_S):
            pushing[0] = False
        _, _, vx, vz = model.com(y)
        if (not pushing[0] and abs(theta) < CLOSED_RAD and low < AIRBORNE_M and math.hypot(vx, vz) < REST_SPEED_MPS
                and abs(y[8]) < REST_SPIN_RADPS and abs(y[11]) < REST_SPIN_RADPS):
            end = nearest_face(float(y[5]))
            return ManoeuvreResult(start.name, torque_nm, math.degrees(stop_rad), lifted, clearance,
                                   float(model.com(y)[0] - x0), end.name,
                                   math.degrees(math.atan2(math.sin(y[5]), math.cos(y[5]))), t, **flight)
    return ManoeuvreResult(start.name, torque_nm, math.degrees(stop_rad), lifted, clearance,
                           float(model.com(y)[0] - x0), '', math.nan, math.nan, **flight)


def _job(args: tuple) -> dict:
    start, torque, stop, gravity_g = args
    return asdict(run_manoeuvre(RestingAttitude[start], torque, math.radians(stop), gravity_g))


def manoeuvre_table(torques_nm: list[float], stops_deg: list[float], gravity_g: float = 1e-4,
                    workers: int | None = None) -> list[dict]:
    """Every face x torque x stop angle, on all cores (each a few seconds)."""
    from concurrent.futures import ProcessPoolExecutor
    import os
    jobs = [(c.name, tq, st, gravity_g) for c in NOMINAL_PITCH_RAD for tq in torques_nm for st in stops_deg]
    with ProcessPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
        return list(pool.map(_job, jobs))


def markdown(rows: list[dict]) -> str:
    """The table for docs/manoeuvres.md."""
    lines = ['| start face | torque [N m] | stop [deg] | lifted off | clearance [mm] | dx [mm] | ends on | rest after [s] |',
             '|---|---|---|---|---|---|---|---|']
    for r in rows:
        lines.append(f"| {r['start']} | {r['torque_nm']:g} | {r['stop_deg']:g} | {'yes' if r['lifted_off'] else 'no'} | "
                     f"{1e3 * r['max_clearance_m']:.1f} | {1e3 * r['dx_m']:+.1f} | {r['end'] or 'not at rest'} | "
                     f"{r['rest_time_s']:.1f} |")
    return '\n'.join(lines)


if __name__ == '__main__':
    import json
    import sys
    rows = manoeuvre_table([float(v) for v in sys.argv[1].split(',')], [float(v) for v in sys.argv[2].split(',')])
    print(json.dumps(rows, indent=1, default=float))
    print(markdown(rows))

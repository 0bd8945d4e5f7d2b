"""One campaign sample: its inputs drawn from its own seed, and one hop simulated to rest.

Sample i of a campaign with seed S draws from numpy's SeedSequence(S, spawn_key=(i,)), the
parameters in name order, so any sample can be rerun alone and gives the same row on any
machine and worker. Pure functions (no Dask): the runner ships `run_sample` to the workers.
"""
from __future__ import annotations

import math
import time

import numpy as np

from deprover_control.enums import RestingAttitude
from deprover_control.resting import nearest_face
from deprover_control.units import STANDARD_GRAVITY_MPS2
from deprover_sim.campaign.spec import PARAMETERS, CampaignConfig, Distribution
from deprover_sim.errors import SimulationError, UsageError
from deprover_sim.hop.contact import GroundContact
from deprover_sim.hop.simulation import simulate_hop
from deprover_sim.hop.studies import RoverParams, escape_velocity

NORMAL_TRIES = 10_000              # redraws of a truncated normal before giving up on its bounds
OUTPUTS = ('hopped', 'lifted_off', 'speed_mps', 'hop_angle_deg', 'liftoff_time_s', 'flight_time_s', 'distance_m',
           'rest_x_m', 'bounces', 'landing_attitude', 'escape_speed_mps', 'escape_exceeded', 'end_reason', 'error')
"""The columns of a sample's result (after `index`, `sample_seed` and the inputs)."""


STRING_OUTPUTS = ('landing_attitude', 'end_reason', 'error')
BOOL_OUTPUTS = ('hopped', 'lifted_off', 'escape_exceeded')


def schema():
    """The table's columns and types (pyarrow), in order."""
    import pyarrow as pa
    cols = [('index', pa.int64()), ('sample_seed', pa.int64())]
    cols += [(n, pa.string() if PARAMETERS[n].categorical else pa.float64()) for n in sorted(PARAMETERS)]
    cols += [(o, pa.string() if o in STRING_OUTPUTS else pa.bool_() if o in BOOL_OUTPUTS
              else pa.int64() if o == 'bounces' else pa.float64()) for o in OUTPUTS]
    return pa.schema(cols)


def error_text(err: Exception) -> str:
    """One line naming a sample's error (its type unless it is a named input or model error)."""
    first = str(err).splitlines()[0] if str(err) else ''
    text = first if isinstance(err, (UsageError, SimulationError)) else f'{type(err).__name__}: {first}'
    return text[:300]


def no_outputs(inputs: dict, escape_speed_mps: float = math.nan, error: str = '') -> dict:
    """The row of a sample before (or without) its hop: the inputs and empty outputs."""
    row = dict(inputs)
    row.update({k: None for k in OUTPUTS})
    row.update(hopped=False, lifted_off=False, bounces=0, landing_attitude=RestingAttitude.UNKNOWN.name,
               escape_speed_mps=escape_speed_mps, escape_exceeded=False, end_reason='', error=error)
    return row


def sample_seed(campaign_seed: int, index: int) -> int:
    """The 63-bit seed of sample `index` (from SeedSequence(campaign_seed, spawn_key=(index,)))."""
    state = np.random.SeedSequence(campaign_seed, spawn_key=(index,)).generate_state(1, np.uint64)[0]
    return int(state) & (2 ** 63 - 1)


def _draw_one(d: Distribution, rng: np.random.Generator):
    if d.kind == 'fixed':
        return d.value
    if d.kind == 'uniform':
        return float(rng.uniform(d.low, d.high))
    if d.kind == 'loguniform':
        return float(math.exp(rng.uniform(math.log(d.low), math.log(d.high))))
    if d.kind == 'choice':
        return d.values[int(rng.choice(len(d.values), p=list(d.weights)))]
    if d.std == 0.0:
        return d.mean
    for _ in range(NORMAL_TRIES):
        v = float(rng.normal(d.mean, d.std))
        if d.low <= v <= d.high:
            return v
    return float(min(max(d.mean, d.low), d.high))     # bounds far in the tail: the mean (clipped)


def draw(cfg: CampaignConfig, index: int) -> dict:
    """The inputs of sample `index`: every PARAMETERS name, drawn or at its default."""
    seed = sample_seed(cfg.seed, index)
    rng = np.random.default_rng(seed)
    inputs = {'index': index, 'sample_seed': seed}
    for name in sorted(PARAMETERS):
        d = cfg.parameters.get(name)
        inputs[name] = PARAMETERS[name].default if d is None else _draw_one(d, rng)
    return inputs


def run_sample(inputs: dict) -> dict:
    """One hop from the sample's inputs, simulated to rest: the inputs plus OUTPUTS. A sample
    that cannot be simulated gets its error text (one line) and NaN outputs, never an exception."""
    t0 = time.monotonic()
    escape = escape_velocity(inputs['gravity_g'] * STANDARD_GRAVITY_MPS2, inputs['body_radius_m'])
    row = no_outputs(inputs, escape)
    try:
        params = RoverParams(torque_nm=inputs['torque_nm'], ratio_h=inputs['ratio_h'], gravity_g=inputs['gravity_g'],
                             deploy=inputs['deploy'], mass_kg=inputs['mass_kg'])
        contact = GroundContact(stiffness_n_per_m=inputs['stiffness_n_per_m'],
                                damping_ns_per_m=inputs['damping_ns_per_m'],
                                mu_static=inputs['mu_static'], mu_dynamic=inputs['mu_dynamic'])
        side = 1.0 if inputs['deploy'] == 'A' else -1.0
        # the slope is given toward the hinge side; the simulation's x is the world's
        res = simulate_hop(params.config(contact=contact, slope_rad=side * math.radians(inputs['slope_deg'])))
        row.update(hopped=bool(res.hopped), lifted_off=bool(res.lifted_off), speed_mps=res.speed_mps,
                   hop_angle_deg=res.hop_angle_deg, liftoff_time_s=res.liftoff_time_s,
                   flight_time_s=res.flight_time_s, distance_m=res.distance_m, rest_x_m=res.rest_x_m,
                   bounces=int(res.bounces), end_reason=str(getattr(res.end_reason, 'value', res.end_reason)),
                   escape_exceeded=bool(res.lifted_off and res.speed_mps >= escape))
        if math.isfinite(res.rest_pitch_rad):
            row['landing_attitude'] = nearest_face(res.rest_pitch_rad).name
        elif not res.lifted_off:         # still on the face it started from
            start = RestingAttitude.UPRIGHT if inputs['deploy'] == 'A' else RestingAttitude.UPSIDE_DOWN
            row['landing_attitude'] = start.name
    except Exception as err:         # noqa: BLE001  (a sample that breaks the model is a row, not the end)
        row['error'] = error_text(err)
    for k in OUTPUTS:                # what a sample does not have is null in the table (NaN != NaN)
        if isinstance(row[k], float) and not math.isfinite(row[k]):
            row[k] = None
    row['_wall_s'] = time.monotonic() - t0       # not part of the table (not deterministic)
    return row

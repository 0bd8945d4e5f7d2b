"""A dispersion campaign's definition: the uncertain parameters, each with a distribution and its
bounds, read from YAML and checked before anything runs (one line naming the field, exit 2).

    campaign:
      name: dispersion
      seed: 1                       # the campaign seed: sample i draws from SeedSequence(seed, i)
      samples: 200
      parameters:
        mu_static: {dist: uniform, low: 0.4, high: 0.6}
        torque_nm: {dist: normal, mean: 1.0e-3, std: 1.0e-4, low: 5.0e-4, high: 2.0e-3}
        stiffness_n_per_m: {dist: loguniform, low: 3.0e+3, high: 3.0e+4}
        gravity_g: {dist: fixed, value: 1.0e-4}     # or just: gravity_g: 1.0e-4
        deploy: {dist: choice, values: [A, B]}

A normal is truncated to [low, high] (redrawn until inside). Parameters not named keep their
PARAMETERS default. Units are those in the names (degrees for slope_deg, multiples of g0 for
gravity_g); the table and the summary use the same names.
"""
from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from deprover_sim import yaml12
from deprover_sim.errors import UsageError
from deprover_sim.hop.contact import GroundContact
from deprover_sim.hop.studies import RoverParams, TABLE2_TORQUE_NM

KINDS = ('uniform', 'normal', 'loguniform', 'fixed', 'choice')
MAX_SAMPLES = 1_000_000          # every sample's inputs are drawn up front (about 1 kB each)
NAME = re.compile(r'^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$')    # the name is part of the default --out


@dataclass(frozen=True)
class ParameterRange:
    """An uncertain parameter the campaign may vary: default and allowed range [its unit]."""

    default: float | str
    lo: float = math.nan
    hi: float = math.nan
    unit: str = ''
    choices: tuple[str, ...] = ()
    what: str = ''

    @property
    def categorical(self) -> bool:
        return bool(self.choices)


_C, _R = GroundContact(), RoverParams()
PARAMETERS: dict[str, ParameterRange] = {
    'torque_nm': ParameterRange(TABLE2_TORQUE_NM, 1e-6, 0.1, 'N m', what='constant hop torque until lift-off'),
    'gravity_g': ParameterRange(_R.gravity_g, 1e-8, 100.0, 'g0', what='surface gravity'),
    'slope_deg': ParameterRange(0.0, -45.0, 45.0, 'deg', what='ground slope, > 0 descending toward the hinge side'),
    'mu_static': ParameterRange(_C.mu_static, 0.0, 10.0, what='static friction coefficient mu'),
    'mu_dynamic': ParameterRange(_C.mu_dynamic, 0.0, 10.0, what="kinetic friction coefficient mu' (<= mu)"),
    'stiffness_n_per_m': ParameterRange(_C.stiffness_n_per_m, 1e2, 1e6, 'N/m', what='ground stiffness k_g'),
    'damping_ns_per_m': ParameterRange(_C.damping_ns_per_m, 0.0, 1e4, 'N s/m', what='ground damping c_g'),
    'mass_kg': ParameterRange(_R.mass_kg, 0.05, 100.0, 'kg', what='total mass'),
    'ratio_h': ParameterRange(_R.ratio_h, 0.05, 0.9, what='deployment ratio h_A / h'),
    'body_radius_m': ParameterRange(50.0, 1.0, 1e6, 'm', what='radius of the small body (escape speed sqrt(2 g R))'),
    'deploy': ParameterRange(_R.deploy, choices=('A', 'B'), what='initial attitude: A (upright, the lid swings) or '
                                                                  'B (upside down, the main body swings)'),
}


@dataclass(frozen=True)
class Distribution:
    """One parameter's distribution: kind and its numbers (bounds always [low, high])."""

    kind: str
    low: float = math.nan
    high: float = math.nan
    mean: float = math.nan
    std: float = math.nan
    value: float | str = math.nan
    values: tuple = ()
    weights: tuple = ()

    def as_dict(self) -> dict:
        keys = {'uniform': ('low', 'high'), 'loguniform': ('low', 'high'), 'normal': ('mean', 'std', 'low', 'high'),
                'fixed': ('value',), 'choice': ('values', 'weights')}[self.kind]
        return {'dist': self.kind, **{k: (list(getattr(self, k)) if isinstance(getattr(self, k), tuple)
                                          else getattr(self, k)) for k in keys}}


@dataclass(frozen=True)
class CampaignConfig:
    name: str = 'campaign'
    seed: int = 0
    samples: int = 100
    parameters: dict[str, Distribution] = field(default_factory=dict)

    def identity(self) -> dict:
        """What makes two campaigns the same (the sample count may grow: a rerun extends it)."""
        from deprover_sim.hop.dynamics import PYTHON_CORE
        # a hop to rest is chaotic: rows are reproducible on one core only (tests/test_compiled_core.py)
        return {'name': self.name, 'seed': self.seed, 'core': 'python' if PYTHON_CORE else 'compiled',
                'parameters': {k: self.parameters[k].as_dict() for k in sorted(self.parameters)}}

    def fingerprint(self) -> str:
        return hashlib.sha256(json.dumps(self.identity(), sort_keys=True).encode()).hexdigest()[:16]


def _number(where: str, v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise UsageError(f'{where} = {v!r}: expected a finite number')
    return float(v)


def _in_range(where: str, v: float, p: ParameterRange) -> None:
    if not p.lo <= v <= p.hi:
        raise UsageError(f'{where} = {v:g}{" " + p.unit if p.unit else ""} is outside the allowed range '
                         f'[{p.lo:g}, {p.hi:g}]')


def parse_distribution(name: str, doc) -> Distribution:
    """One entry of `parameters`; UsageError naming the field on anything wrong."""
    where = f'parameters.{name}'
    if name not in PARAMETERS:
        raise UsageError(f'{where}: unknown parameter (known: {", ".join(PARAMETERS)})')
    p = PARAMETERS[name]
    if not isinstance(doc, dict):
        doc = {'dist': 'fixed', 'value': doc}
    kind = doc.get('dist')
    if kind not in KINDS:
        raise UsageError(f'{where}.dist = {kind!r} is not one of {", ".join(KINDS)}')
    if p.categorical and kind not in ('fixed', 'choice'):
        raise UsageError(f'{where}.dist = {kind!r}: {name} takes one of {", ".join(p.choices)}; use fixed or choice')
    if not p.categorical and kind == 'choice':
        raise UsageError(f'{where}.dist = choice: {name} is a number; use uniform, normal, loguniform or fixed')
    need = {'uniform': ('low', 'high'), 'loguniform': ('low', 'high'), 'normal': ('mean', 'std', 'low', 'high'),
            'fixed': ('value',), 'choice': ('values',)}[kind]
    allowed = set(need) | {'dist'} | ({'weights'} if kind == 'choice' else set())
    for key in doc:
        if key not in allowed:
            raise UsageError(f'{where}.{key}: not a field of a {kind} distribution (fields: {", ".join(sorted(allowed))})')
    for key in need:
        if key not in doc:
            raise UsageError(f'{where}.{key}: missing (a {kind} distribution needs {", ".join(need)})')
    if kind == 'choice':
        values = doc['values']
        if not isinstance(values, list) or not values:
            raise UsageError(f'{where}.values = {values!r}: expected a non-empty list of {", ".join(p.choices)}')
        for v in values:
            if v not in p.choices:
                raise UsageError(f'{where}.values: {v!r} is not one of {", ".join(p.choices)}')
        weights = doc.get('weights', [1.0] * len(values))
        if not isinstance(weights, list) or len(weights) != len(values):
            raise UsageError(f'{where}.weights: expected {len(values)} numbers, one per value')
        ws = [_number(f'{where}.weights', w) for w in weights]
        if any(w < 0 for w in ws) or sum(ws) <= 0:
            raise UsageError(f'{where}.weights = {weights}: must be >= 0 with a positive sum')
        return Distribution('choice', values=tuple(values), weights=tuple(w / sum(ws) for w in ws))
    if kind == 'fixed':
        v = doc['value']
        if p.categorical:
            if v not in p.choices:
                raise UsageError(f'{where}.value = {v!r} is not one of {", ".join(p.choices)}')
            return Distribution('fixed', value=v)
        v = _number(f'{where}.value', v)
        _in_range(f'{where}.value', v, p)
        return Distribution('fixed', value=v)
    low, high = _number(f'{where}.low', doc['low']), _number(f'{where}.high', doc['high'])
    _in_range(f'{where}.low', low, p)
    _in_range(f'{where}.high', high, p)
    if low > high:
        raise UsageError(f'{where}: low = {low:g} is above high = {high:g} (inverted bounds)')
    if kind == 'loguniform' and low <= 0:
        raise UsageError(f'{where}.low = {low:g}: a loguniform distribution needs low > 0')
    if kind == 'normal':
        mean, std = _number(f'{where}.mean', doc['mean']), _number(f'{where}.std', doc['std'])
        if std < 0:
            raise UsageError(f'{where}.std = {std:g}: must be >= 0')
        if not low <= mean <= high:
            raise UsageError(f'{where}.mean = {mean:g} is outside its bounds [{low:g}, {high:g}]')
        return Distribution('normal', low=low, high=high, mean=mean, std=std)
    return Distribution(kind, low=low, high=high)


def _bounds(d: Distribution) -> tuple[float, float]:
    if d.kind == 'fixed':
        return float(d.value), float(d.value)
    return d.low, d.high


def _check_together(params: dict[str, Distribution]) -> None:
    """Constraints between parameters that must hold for every sample."""
    mu = _bounds(params['mu_static']) if 'mu_static' in params else (_C.mu_static,) * 2
    mud = _bounds(params['mu_dynamic']) if 'mu_dynamic' in params else (_C.mu_dynamic,) * 2
    if mud[1] > mu[0]:
        raise UsageError(f"parameters.mu_dynamic: up to {mud[1]:g}, above mu_static's lowest {mu[0]:g} "
                         f"(mu' <= mu must hold in every sample)")


def parse_campaign(doc, samples: int | None = None) -> CampaignConfig:
    """The `campaign:` document (already loaded); --samples overrides its count."""
    if not isinstance(doc, dict) or not isinstance(doc.get('campaign'), dict):
        raise UsageError('campaign file: expected a mapping with a top-level "campaign:" key')
    c = doc['campaign']
    for key in c:
        if key not in ('name', 'seed', 'samples', 'parameters'):
            raise UsageError(f'campaign.{key}: unknown key (keys: name, seed, samples, parameters)')
    seed = c.get('seed', 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 63:
        raise UsageError(f'campaign.seed = {seed!r}: expected an integer in [0, 2^63)')
    n = samples if samples is not None else c.get('samples', 100)
    field_name = '--samples' if samples is not None else 'campaign.samples'
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_SAMPLES:
        raise UsageError(f'{field_name} = {n!r}: expected an integer in [1, {MAX_SAMPLES}]')
    raw = c.get('parameters') or {}
    if not isinstance(raw, dict):
        raise UsageError('campaign.parameters: expected a mapping of parameter name to distribution')
    params = {name: parse_distribution(str(name), d) for name, d in raw.items()}
    _check_together(params)
    name = str(c.get('name', 'campaign'))
    if not NAME.match(name) or '..' in name:
        raise UsageError(f'campaign.name = {name!r}: letters, digits, _ . - (at most 64, no ..): it names the '
                         f'default output folder')
    return CampaignConfig(name=name, seed=seed, samples=n, parameters=params)


def load_campaign(path: Path, samples: int | None = None) -> CampaignConfig:
    try:
        text = Path(path).read_text()
    except OSError as err:
        raise UsageError(f'--config {path}: cannot read ({err.strerror})') from None
    try:
        doc = yaml12.safe_load(text)
    except Exception as err:         # noqa: BLE001  (any YAML error: one line)
        mark = getattr(err, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark is not None else ''
        raise UsageError(f'--config {path}: not valid YAML{where} ({str(err).splitlines()[0]})') from None
    return parse_campaign(doc, samples)

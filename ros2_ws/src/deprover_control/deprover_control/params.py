"""Parameters declared once: a config dataclass field carries its ROS name, unit, range and
description (generate_parameter_library's idea, in plain Python).

    hysteresis_rad: float = spec(3.0, 'hysteresis band around the thresholds', edge=DEG,
                                 lo=0.0, hi=89.0)

declares the ROS parameter `hysteresis_deg` (default 3.0, range [0, 89] deg) and stores the
field in SI (rad). The node declares its parameters from the fields (`nodes.common.declare`),
`__post_init__` checks the ranges (`check_fields`), and `docs` list them. Fields without a spec
are not parameters (nested configs, derived data). Pure: no rclpy.
"""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

from deprover_control.units import STANDARD_GRAVITY_MPS2, celsius, kelvin


class ConfigError(ValueError):
    """A parameter is invalid: the message names it, its value and the allowed range."""


@dataclass(frozen=True)
class Edge:
    """How a field appears at the edge (ROS parameter, YAML, CLI): its unit and conversion."""

    suffix: str                         # the parameter name ends in it: '_deg', '_c', '_g'
    unit: str
    to_si: Callable[[float], float]
    from_si: Callable[[float], float]


DEG = Edge('_deg', 'deg', math.radians, math.degrees)
DEGC = Edge('_c', 'degC', kelvin, celsius)
DELTA_DEGC = Edge('_c', 'degC', lambda x: x, lambda x: x)           # a temperature difference
GEES = Edge('_g', 'G', lambda g: g * STANDARD_GRAVITY_MPS2, lambda a: a / STANDARD_GRAVITY_MPS2)


@dataclass(frozen=True)
class Spec:
    """Metadata of one parameter field (ranges and default in edge units)."""

    name: str                           # ROS parameter name
    default: object                     # edge units
    description: str
    unit: str = ''                      # edge unit
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple | None = None
    edge: Edge | None = None

    @property
    def kind(self) -> type:
        return type(self.default)

    def range_text(self) -> str:
        if self.choices is not None:
            return 'one of ' + ', '.join(map(repr, self.choices))
        if self.kind is bool:
            return 'true or false'
        if self.kind is str:
            return 'text'
        lb = '(' if self.lo_open or self.lo is None else '['
        rb = ')' if self.hi_open or self.hi is None else ']'
        lo = '-inf' if self.lo is None else f'{self.lo:g}'
        hi = 'inf' if self.hi is None else f'{self.hi:g}'
        return f'{lb}{lo}, {hi}{rb}'

    def problem(self, value) -> str | None:
        """Why `value` (edge units) is not allowed, or None."""
        if self.choices is not None:
            return None if value in self.choices else f'is not {self.range_text()}'
        if self.kind is bool:
            return None if isinstance(value, bool) else 'must be true or false'
        if self.kind is str:
            return None if isinstance(value, str) else 'must be a string'
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f'must be {"an integer" if self.kind is int else "a number"}'
        if self.kind is int and not isinstance(value, int):
            return 'must be an integer'
        if not math.isfinite(value):
            return 'must be finite'
        bad_lo = self.lo is not None and (value <= self.lo if self.lo_open else value < self.lo)
        bad_hi = self.hi is not None and (value >= self.hi if self.hi_open else value > self.hi)
        if bad_lo or bad_hi:
            return f'is outside the allowed range {self.range_text()}{" " + self.unit if self.unit else ""}'
        return None


def spec(default, description: str, unit: str = '', *, lo: float | None = None, hi: float | None = None,
         lo_open: bool = False, hi_open: bool = False, choices: tuple | None = None, edge: Edge | None = None,
         name: str | None = None):
    """A dataclass field that is a parameter. `default`, `lo`, `hi` are in edge units; the
    field holds `edge.to_si(value)`. The ROS name is the field name with its SI suffix replaced
    by the edge's (`theta_th1_rad` -> `theta_th1_deg`), unless `name` is given."""
    meta = Spec(name='', default=default, description=description, unit=edge.unit if edge else unit, lo=lo, hi=hi,
                lo_open=lo_open, hi_open=hi_open, choices=choices, edge=edge)
    si_default = edge.to_si(default) if edge else default
    return dataclasses.field(default=si_default, metadata={'spec': meta, 'ros_name': name})


def _ros_name(f: dataclasses.Field) -> str:
    if f.metadata.get('ros_name'):
        return f.metadata['ros_name']
    edge: Edge | None = f.metadata['spec'].edge
    if edge is None:
        return f.name
    base = f.name.rsplit('_', 1)[0] if f.name.endswith(('_rad', '_k', '_mps2')) else f.name
    return base + edge.suffix


def specs(cls) -> list[tuple[str, Spec]]:
    """(field name, spec with its ROS name) of every parameter field of a config dataclass."""
    out = []
    for f in dataclasses.fields(cls):
        if 'spec' in f.metadata:
            out.append((f.name, dataclasses.replace(f.metadata['spec'], name=_ros_name(f))))
    return out


def edge_default(cls, field_name: str):
    """The default of a parameter field as the edge states it (deg, degC, G), exactly."""
    return next(s.default for name, s in specs(cls) if name == field_name)


def edge_value(s: Spec, si_value):
    return s.edge.from_si(si_value) if s.edge is not None else si_value


def check_fields(obj) -> None:
    """Range-check every parameter field of a config dataclass instance (ConfigError)."""
    for field_name, s in specs(type(obj)):
        value = getattr(obj, field_name)
        shown = edge_value(s, value) if isinstance(value, (int, float)) and not isinstance(value, bool) else value
        why = s.problem(shown)
        if why:
            raise ConfigError(f'parameter {s.name} = {shown!r} {why}')


def from_values(cls, values: dict[str, object], **fixed):
    """An instance of `cls` from ROS parameter values (edge units, by ROS name); missing names
    take the defaults. An int is accepted for a float parameter. ConfigError names the first
    bad parameter."""
    kwargs = dict(fixed)
    for field_name, s in specs(cls):
        if s.name not in values:
            continue
        value = values[s.name]
        if s.kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        why = s.problem(value)
        if why:
            raise ConfigError(f'parameter {s.name} = {value!r} {why}')
        kwargs[field_name] = s.edge.to_si(value) if s.edge is not None else value
    return cls(**kwargs)


def parameter_names(*classes) -> set[str]:
    """Every ROS parameter name the config classes declare."""
    return {s.name for cls in classes for _, s in specs(cls)}


def markdown_table(cls) -> str:
    """The parameters of a config class as a Markdown table (for docs)."""
    rows = ['| parameter | default | unit | range | meaning |', '|---|---|---|---|---|']
    for _, s in specs(cls):
        rows.append(f'| `{s.name}` | {s.default!r} | {s.unit} | {s.range_text()} | {s.description} |')
    return '\n'.join(rows)

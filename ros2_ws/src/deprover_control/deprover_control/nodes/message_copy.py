"""Fast deep copies of rclpy messages (the composed nodes' outgoing messages: `DeproverNode.outgoing`).

A generated message's constructor costs 4-13 us (a Python property call per field, imports
inside `__init__`, a new numpy array per fixed array). `copier(msg_class)` generates, once per
type, a function that copies a message slot by slot with nothing shared that could change:
nested messages copied in turn, arrays and sequences copied, strings and numbers (immutable)
taken as they are. tests/test_intra_process.py holds it to equality and independence for
every recorded type.
"""
from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache


def _numpy_copy(value):
    """A numeric fixed array's copy (a numpy array, or what an unchecked setter stored)."""
    import numpy
    return value.copy() if isinstance(value, numpy.ndarray) else numpy.array(value)


def _kind(t) -> str:
    from rosidl_parser import definition as d
    if isinstance(t, (d.BasicType, d.AbstractGenericString)):
        return 'value'
    if isinstance(t, d.NamespacedType):
        return 'message'
    if isinstance(t, (d.Array, d.AbstractSequence)):
        inner = t.value_type
        if isinstance(inner, d.NamespacedType):
            return 'messages'
        numeric = isinstance(inner, d.BasicType) and inner.typename not in ('boolean', 'octet', 'char')
        # rclpy's numbers: numpy arrays (fixed) and array.array (sequences); the rest lists
        return ('array' if isinstance(t, d.Array) else 'sequence') if numeric else 'list'
    raise TypeError(f'{t!r}: not a message field type')


@lru_cache(maxsize=None)
def copier(msg_class) -> Callable[[object], object]:
    """The deep-copy function of `msg_class` (an rclpy message class)."""
    from deprover_control.nodes.cdr import nested_class
    consts: dict[str, object] = {'_cls': msg_class}
    lines = ['n = _cls.__new__(_cls)', 'n._check_fields = m._check_fields']
    for k, (name, t) in enumerate(zip(msg_class.get_fields_and_field_types(), msg_class.SLOT_TYPES)):
        slot = f'_{name}'
        kind = _kind(t)
        if kind == 'value':
            lines.append(f'n.{slot} = m.{slot}')
        elif kind == 'message':
            consts[f'_c{k}'] = copier(nested_class(t))
            lines.append(f'n.{slot} = _c{k}(m.{slot})')
        elif kind == 'messages':
            consts[f'_c{k}'] = copier(nested_class(t.value_type))
            lines.append(f'n.{slot} = [_c{k}(x) for x in m.{slot}]')
        elif kind == 'array':
            lines.append(f'n.{slot} = _array(m.{slot})')
            consts['_array'] = _numpy_copy
        elif kind == 'sequence':
            lines.append(f'n.{slot} = m.{slot}[:]')
        else:
            lines.append(f'n.{slot} = list(m.{slot})')
    lines.append('return n')
    source = 'def copy(m):\n' + '\n'.join('    ' + line for line in lines) + '\n'
    exec(compile(source, f'<message copier {msg_class.__name__}>', 'exec'), consts)   # noqa: S102 (generated above)
    return consts['copy']


def message_copy(msg):
    """A deep copy of `msg`, sharing nothing mutable with it."""
    return copier(type(msg))(msg)

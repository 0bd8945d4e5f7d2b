"""A fast CDR encoder of rclpy messages: the bytes rmw_fastrtps would publish, with the alignment
padding zeroed (the canonical form `recording.compare` compares).

`encoder(msg_class)` generates, once per message type, a Python function that packs the
message's fields with precompiled `struct` formats: plain CDR (XCDR1, little endian: the
4-byte encapsulation header 00 01 00 00, then every primitive aligned to its size from the
end of that header; strings as uint32 length with the NUL counted, then the bytes and NUL;
sequences as a uint32 count, then the elements). It costs 1-4 us a message where
`rclpy.serialization.serialize_message` (message conversion plus the middleware's serialiser)
costs 4-15 us: in the composed process, a raw in-process reader of a tick topic (the bag
recorder's) gets its messages encoded with it (`nodes.intra`). tests/test_cdr.py holds it to
the bytes a DDS reader takes (padding zeroed) for every recorded type. The messages must be
well typed (what the generated setters check with ROS_PYTHON_CHECK_FIELDS=1: a bool field a bool,
a float64 a float, numbers in range); the middleware converts an ill-typed value its own way.
"""
from __future__ import annotations

import struct
from collections.abc import Callable
from functools import lru_cache

ENCAPSULATION = b'\x00\x01\x00\x00'      # CDR, little endian
# rosidl basic type -> (struct code, size)
PRIMITIVES = {
    'boolean': ('?', 1), 'octet': ('c', 1), 'uint8': ('B', 1), 'int8': ('b', 1),
    'uint16': ('H', 2), 'int16': ('h', 2), 'uint32': ('I', 4), 'int32': ('i', 4),
    'uint64': ('Q', 8), 'int64': ('q', 8), 'float': ('f', 4), 'double': ('d', 8),
}
# a little-endian host: an array.array's raw bytes are its CDR elements
_LITTLE = struct.pack('=H', 1) == struct.pack('<H', 1)


class UnsupportedType(TypeError):
    """The message has a field kind the encoder does not generate code for."""


class _Gen:
    """Code generation state: the source lines and what is known of the stream offset."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.consts: dict[str, object] = {}
        self.fmt = ''                 # the open run of fixed-size fields: struct format ...
        self.args: list[str] = []     # ... and the value expressions
        self.known = 8                # the offset is known modulo `known` ...
        self.off = 0                  # ... and is `off` modulo it (from the end of the header)
        self.n = 0

    def const(self, value) -> str:
        self.n += 1
        name = f'_c{self.n}'
        self.consts[name] = value
        return name

    def align(self, size: int) -> None:
        """Align the stream to `size` bytes before the next field."""
        if size <= 1:
            return
        if size <= self.known:
            pad = (-self.off) % size
            if pad:
                self.fmt += f'{pad}x'
            self.off = (self.off + pad) % self.known
            return
        self.flush()
        self.lines.append(f'b += _ZEROS[:(4 - len(b)) % {size}]')
        self.consts['_ZEROS'] = bytes(8)
        self.known, self.off = size, 0

    def advance(self, nbytes: int) -> None:
        self.off = (self.off + nbytes) % self.known

    def unknown(self) -> None:
        """After a variable-length field: nothing is known of the offset."""
        self.known, self.off = 1, 0

    def primitive(self, typename: str, expr: str) -> None:
        code, size = PRIMITIVES[typename]
        self.align(size)
        self.fmt += code
        self.args.append(expr)
        self.advance(size)

    def flush(self) -> None:
        if self.fmt:
            s = self.const(struct.Struct('<' + self.fmt))
            self.lines.append(f'b += {s}.pack({", ".join(self.args)})')
            self.fmt, self.args = '', []


def _octets(value) -> bytes:
    """An octet array or sequence (bytes, or a list of 1-byte bytes) as bytes."""
    return bytes(value) if isinstance(value, (bytes, bytearray)) else b''.join(value)


def _rosidl():
    from rosidl_parser import definition
    return definition


def _fields(msg_class) -> list[tuple[str, object]]:
    return list(zip(msg_class.get_fields_and_field_types().keys(), msg_class.SLOT_TYPES))


def nested_class(t) -> type:
    """The rclpy class of a nested type (an action's parts: Hop_Feedback is Hop.Feedback)."""
    import importlib
    module = importlib.import_module('.'.join(t.namespaces))
    if hasattr(module, t.name):
        return getattr(module, t.name)
    base, _, part = t.name.partition('_')
    found = getattr(getattr(module, base, None), part, None) if part else None
    if found is None:
        raise UnsupportedType(f'{".".join(t.namespaces)}.{t.name}: no such class')
    return found


def _emit_message(g: _Gen, msg_class, expr: str, depth: int = 0) -> None:
    fields = _fields(msg_class)
    if not fields:
        g.primitive('uint8', '0')          # an empty message holds one placeholder byte (rosidl)
    for name, t in fields:
        _emit_field(g, t, f'{expr}.{name}', depth)


def _emit_string(g: _Gen, expr: str, var: str) -> None:
    g.align(4)
    g.flush()
    g.lines.append(f'{var} = {expr}.encode()')
    g.lines.append(f'b += _len_pack(len({var}) + 1)')
    g.lines.append(f'b += {var}')
    g.lines.append('b += b"\\0"')
    g.consts['_len_pack'] = struct.Struct('<I').pack
    g.unknown()


def _emit_field(g: _Gen, t, expr: str, depth: int) -> None:
    d = _rosidl()
    if isinstance(t, d.BasicType):
        if t.typename not in PRIMITIVES:
            raise UnsupportedType(f'{expr}: {t.typename}')
        g.primitive(t.typename, expr)
    elif isinstance(t, d.AbstractWString):
        raise UnsupportedType(f'{expr}: wide strings')
    elif isinstance(t, d.AbstractString):
        _emit_string(g, expr, f'_s{depth}')
    elif isinstance(t, d.NamespacedType):
        _emit_message(g, nested_class(t), expr, depth)
    elif isinstance(t, d.Array):
        _emit_array(g, t, expr, depth)
    elif isinstance(t, d.AbstractSequence):
        _emit_sequence(g, t, expr, depth)
    else:
        raise UnsupportedType(f'{expr}: {t!r}')


def _emit_array(g: _Gen, t, expr: str, depth: int) -> None:
    d = _rosidl()
    vt = t.value_type
    if isinstance(vt, d.BasicType):
        if vt.typename not in PRIMITIVES:
            raise UnsupportedType(f'{expr}: {vt.typename}')
        code, size = PRIMITIVES[vt.typename]
        g.align(size)
        if code == 'c':                    # octets: a list of 1-byte bytes (or bytes)
            g.fmt += f'{t.size}s'
            g.args.append(f'_octets({expr})')
            g.consts['_octets'] = _octets
        else:
            g.fmt += f'{t.size}{code}' if code != '?' else '?' * t.size
            # numpy arrays (numeric) unpack their Python values; lists (bool) as they are
            g.args.append(f'*{expr}' if code == '?' else f'*{expr}.tolist()')
        g.advance(size * t.size)
        return
    for k in range(t.size):
        _emit_field(g, vt, f'{expr}[{k}]', depth + 1)


def _emit_sequence(g: _Gen, t, expr: str, depth: int) -> None:
    d = _rosidl()
    vt = t.value_type
    g.align(4)
    g.flush()
    seq = f'_q{depth}'
    g.lines.append(f'{seq} = {expr}')
    g.lines.append(f'b += _len_pack(len({seq}))')
    g.consts['_len_pack'] = struct.Struct('<I').pack
    if isinstance(vt, d.BasicType):
        if vt.typename not in PRIMITIVES:
            raise UnsupportedType(f'{expr}: {vt.typename}')
        code, size = PRIMITIVES[vt.typename]
        g.lines.append(f'if {seq}:')
        if size > 1:
            g.lines.append(f'    b += _ZEROS[:(4 - len(b)) % {size}]')
            g.consts['_ZEROS'] = bytes(8)
        if code == '?':
            g.lines.append(f'    b += bytes(map(bool, {seq}))')
        elif code == 'c':
            g.lines.append(f'    b += _octets({seq})')
            g.consts['_octets'] = _octets
        else:
            # array.array (rclpy's sequences of numbers): its raw bytes when the codes agree
            g.lines.append(f'    b += {seq}.tobytes() if getattr({seq}, "typecode", None) == {code!r} and _LITTLE '
                           f'else _struct_pack(f"<{{len({seq})}}{code}", *{seq})')
            g.consts['_LITTLE'] = _LITTLE
            g.consts['_struct_pack'] = struct.pack
        g.unknown()
        return
    # strings or messages: one at a time, each from an unknown offset
    inner = _Gen()
    inner.known, inner.off = 1, 0
    inner.consts, inner.n = g.consts, g.n          # (one namespace: constant names go on counting)
    item = f'_i{depth}'
    _emit_field(inner, vt, item, depth + 1)
    inner.flush()
    g.n = inner.n
    g.lines.append(f'for {item} in {seq}:')
    g.lines.extend('    ' + line for line in (inner.lines or ['pass']))
    g.unknown()


@lru_cache(maxsize=None)
def encoder(msg_class) -> Callable[[object], bytes]:
    """The CDR encoder of `msg_class` (an rclpy message class): msg -> serialized bytes.
    UnsupportedType for a field kind it does not cover."""
    g = _Gen()
    _emit_message(g, msg_class, 'm')
    g.flush()
    body = '\n'.join('    ' + line for line in ['b = bytearray(_HEADER)', *g.lines, 'return bytes(b)'])
    g.consts['_HEADER'] = ENCAPSULATION
    source = f'def encode(m):\n{body}\n'
    namespace = dict(g.consts)
    exec(compile(source, f'<cdr encoder {msg_class.__name__}>', 'exec'), namespace)   # noqa: S102 (generated above)
    fn = namespace['encode']
    fn.source = source
    return fn

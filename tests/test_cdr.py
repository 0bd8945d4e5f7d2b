"""The in-process CDR encoder (deprover_control.nodes.cdr) writes what the middleware delivers:
for every recorded type, random contents encode to the bytes a DDS reader takes, with the
padding zeroed, and decode back to the same message."""
from __future__ import annotations

import math
import random

import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosidl_parser import definition as d

from deprover_control.nodes.cdr import UnsupportedType, encoder
from deprover_sim.nodes.bag_recorder import _msg_class
from deprover_sim.recording.bag import ALL_TOPICS, project_typestore

INTS = {'uint8': (0, 255), 'int8': (-128, 127), 'uint16': (0, 65535),
        'int16': (-32768, 32767), 'uint32': (0, 2**32 - 1), 'int32': (-2**31, 2**31 - 1),
        'uint64': (0, 2**64 - 1), 'int64': (-2**63, 2**63 - 1)}
WORDS = ['', 'a', 'hinge', 'body_b', 'ünï', 'x' * 13]


def _value(t, rng: random.Random, sizes: list[int]):
    """A random value of rosidl type t; sequences take their lengths from `sizes` in turn."""
    if isinstance(t, d.BasicType):
        if t.typename == 'octet':
            return bytes([rng.randint(0, 255)])
        if t.typename == 'boolean':
            return rng.random() < 0.5
        if t.typename in ('double', 'float'):
            v = rng.choice([0.0, -1.5, 1e-300, math.pi, rng.uniform(-1e6, 1e6)])
            return float(np.float32(v)) if t.typename == 'float' else v
        lo, hi = INTS[t.typename]
        return rng.choice([lo, hi, rng.randint(lo, hi)])
    if isinstance(t, d.AbstractString):
        return rng.choice(WORDS)
    if isinstance(t, d.NamespacedType):
        return _message(_class_of(t), rng, sizes)
    if isinstance(t, d.Array):
        return [_value(t.value_type, rng, sizes) for _ in range(t.size)]
    if isinstance(t, d.AbstractSequence):
        n = sizes.pop(0) if sizes else rng.randint(0, 3)
        if isinstance(t, d.BoundedSequence):
            n = min(n, t.maximum_size)
        return [_value(t.value_type, rng, sizes) for _ in range(n)]
    raise AssertionError(t)


def _class_of(t):
    from deprover_control.nodes.cdr import nested_class
    return nested_class(t)


def _message(cls, rng: random.Random, sizes: list[int]):
    msg = cls(check_fields=True)       # every value set is checked: the encoder's precondition
    for name, t in zip(cls.get_fields_and_field_types(), cls.SLOT_TYPES):
        setattr(msg, name, _value(t, rng, sizes))
    return msg


RECORDED = sorted({ros_type for ros_type, _ in ALL_TOPICS.values()})
SAMPLES = 24
QOS = QoSProfile(depth=SAMPLES, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture(scope='module')
def store():
    return project_typestore()


def _samples(cls, seed: str) -> list:
    rng = random.Random(seed)
    # empty sequences, single elements and longer ones, at every offset a string leaves
    return [_message(cls, rng, [k % 4, (k // 4) % 3, 2, 0, 1]) for k in range(SAMPLES)]


def test_random_messages_encode_to_the_bytes_dds_delivers(ros, store):
    """Each recorded type's random messages, published on DDS and taken raw (what the recorder
    gets from another process), against the encoder: the same bytes once the padding is zeroed,
    the same length, and they decode to the message."""
    node = ros.node('cdr_check')
    taken: dict[str, list[bytes]] = {t: [] for t in RECORDED}
    pubs = {}
    for k, ros_type in enumerate(RECORDED):
        cls = _msg_class(ros_type)
        topic = f'/cdr_check/t{k}'
        pubs[ros_type] = node.create_publisher(cls, topic, QOS)
        node.create_subscription(cls, topic, taken[ros_type].append, QOS, raw=True)
    for pub in pubs.values():
        ros.wait_for_matching(pub)
    sent = {t: _samples(_msg_class(t), t) for t in RECORDED}
    for ros_type, msgs in sent.items():
        for msg in msgs:
            pubs[ros_type].publish(msg)
    ros.spin_until(lambda: all(len(v) == SAMPLES for v in taken.values()), timeout_s=20.0)
    for ros_type, msgs in sent.items():
        cls, encode = _msg_class(ros_type), encoder(_msg_class(ros_type))
        for k, (msg, raw) in enumerate(zip(msgs, taken[ros_type])):
            ours = encode(msg)
            canonical = bytes(store.serialize_cdr(store.deserialize_cdr(raw, ros_type), ros_type))
            assert ours == canonical, f'{ros_type} sample {k}: {ours.hex()} != {canonical.hex()}'
            assert len(ours) == len(raw), f'{ros_type} sample {k}'
            assert deserialize_message(ours, cls) == msg, f'{ros_type} sample {k}'


def test_padding_is_zero_and_the_layout_is_plain_cdr():
    from sensor_msgs.msg import JointState
    msg = JointState(name=['hinge'], position=[1.0], velocity=[], effort=[2.0])
    msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id = 7, 9, 'ab'
    data = encoder(JointState)(msg)
    # header 00 01 00 00 | sec 7 | nanosec 9 | "ab\0" (len 3) | pad 1 | names: 1, "hinge\0" (len 6),
    # pad 2 | position: 1, pad 4, 1.0 | velocity: 0 | effort: 1, (aligned at 8 already) 2.0
    expected = bytes.fromhex('00010000' '07000000' '09000000' '03000000' '616200' '00'
                             '01000000' '06000000' '68696e676500' '0000'
                             '01000000' '00000000' '000000000000f03f'
                             '00000000'
                             '01000000' '0000000000000040')
    assert data == expected


def test_a_kind_it_does_not_cover_is_refused_by_name():
    class WideStrings:          # the shape of a generated class with a wstring field
        SLOT_TYPES = (d.UnboundedWString(),)

        @staticmethod
        def get_fields_and_field_types():
            return {'text': 'wstring'}
    with pytest.raises(UnsupportedType, match='m.text: wide strings'):
        encoder(WideStrings)


def _mutables(msg, path='m'):
    """(path, object) of every mutable part of a message: nested messages, arrays, sequences."""
    out = []
    for name in type(msg).get_fields_and_field_types():
        value = getattr(msg, name)
        if hasattr(type(value), 'get_fields_and_field_types'):
            out.append((f'{path}.{name}', value))
            out.extend(_mutables(value, f'{path}.{name}'))
        elif isinstance(value, (list, np.ndarray)) or type(value).__name__ == 'array':
            out.append((f'{path}.{name}', value))
            for k, item in enumerate(value):
                if hasattr(type(item), 'get_fields_and_field_types'):
                    out.append((f'{path}.{name}[{k}]', item))
                    out.extend(_mutables(item, f'{path}.{name}[{k}]'))
    return out


@pytest.mark.parametrize('ros_type', RECORDED)
def test_a_message_copy_is_equal_and_shares_nothing_mutable(ros_type):
    """The composed publishers' outgoing copies (deprover_control.nodes.message_copy)."""
    from deprover_control.nodes.message_copy import message_copy
    for msg in _samples(_msg_class(ros_type), ros_type + ' copy')[:8]:
        copy = message_copy(msg)
        assert copy == msg and type(copy) is type(msg)
        shared = {id(obj) for _, obj in _mutables(msg)} & {id(obj) for _, obj in _mutables(copy)}
        assert not shared, [p for p, obj in _mutables(copy) if id(obj) in shared]


def test_a_copy_takes_what_an_unchecked_setter_stored():
    """Without ROS_PYTHON_CHECK_FIELDS a setter stores a tuple as given: the copy is still a list."""
    from deprover_control.nodes.message_copy import message_copy
    from deprover_msgs.msg import AttitudeEstimate, ContactSwitches
    switches = ContactSwitches()
    switches.closed = (True,) * 8
    estimate = AttitudeEstimate()
    estimate.covariance = (1.0, 2.0, 3.0, 4.0)
    assert message_copy(switches).closed == [True] * 8
    assert list(message_copy(estimate).covariance) == [1.0, 2.0, 3.0, 4.0]

"""TickAssembler: per-stamp assembly of the required channels, released in stamp order."""
from __future__ import annotations

import itertools

import pytest

from deprover_control.ticks import TickAssembler

T1, T2, T3 = 20_000_000, 40_000_000, 60_000_000
REQ = ('imu', 'contacts')


def feed(asm: TickAssembler, arrivals):
    """(channel, stamp) arrivals, value = f'{channel}@{stamp}'; the ticks released, in order."""
    out = []
    for channel, stamp in arrivals:
        out += asm.add(channel, stamp, f'{channel}@{stamp}')
    return out


def summary(ticks):
    return [(t.stamp_ns, sorted(t.inputs), t.partial) for t in ticks]


CASES = [
    # id, arrivals, released (stamp, channels, partial), dropped late
    ('one complete tick', [('imu', T1), ('contacts', T1)], [(T1, ['contacts', 'imu'], False)], 0),
    ('incomplete: nothing yet', [('imu', T1)], [], 0),
    ('newer sample first, both complete',
     [('imu', T2), ('imu', T1), ('contacts', T1), ('contacts', T2)],
     [(T1, ['contacts', 'imu'], False), (T2, ['contacts', 'imu'], False)], 0),
    ('the newer completes first: the older goes partial',
     [('imu', T1), ('imu', T2), ('contacts', T2)],
     [(T1, ['imu'], True), (T2, ['contacts', 'imu'], False)], 0),
    ('the late sample of the partial tick is dropped',
     [('imu', T1), ('imu', T2), ('contacts', T2), ('contacts', T1)],
     [(T1, ['imu'], True), (T2, ['contacts', 'imu'], False)], 1),
    ('a sample again at a released stamp is dropped',
     [('imu', T1), ('contacts', T1), ('imu', T1)], [(T1, ['contacts', 'imu'], False)], 1),
    ('a tick with no sample is not invented',
     [('imu', T1), ('contacts', T1), ('imu', T3), ('contacts', T3)],
     [(T1, ['contacts', 'imu'], False), (T3, ['contacts', 'imu'], False)], 0),
    ('two older partials released with the complete one',
     [('contacts', T1), ('imu', T2), ('imu', T3), ('contacts', T3)],
     [(T1, ['contacts'], True), (T2, ['imu'], True), (T3, ['contacts', 'imu'], False)], 0),
]


@pytest.mark.parametrize('arrivals, released, dropped', [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_assembly(arrivals, released, dropped):
    asm = TickAssembler(REQ)
    assert summary(feed(asm, arrivals)) == released
    assert asm.dropped_late == dropped


def test_tick_inputs_carry_the_values():
    asm = TickAssembler(REQ)
    (tick,) = feed(asm, [('contacts', T1), ('imu', T1)])
    assert tick.inputs == {'imu': f'imu@{T1}', 'contacts': f'contacts@{T1}'}


ARRIVALS = [(c, s) for s in (T1, T2, T3) for c in REQ]


def test_any_arrival_order_releases_each_stamp_once_in_order_and_loses_nothing_silently():
    for order in itertools.permutations(ARRIVALS):            # all 720 orders of 3 ticks x 2 channels
        asm = TickAssembler(REQ)
        ticks = feed(asm, order)
        stamps = [t.stamp_ns for t in ticks]
        assert stamps == sorted(set(stamps)), order           # stamp order, each once
        assert not ticks[-1].partial, order                   # a release is triggered by a complete tick
        for t in ticks:
            assert t.partial == (set(t.inputs) != set(REQ)), order
        # all six arrived: every sample was delivered or counted as late
        assert sum(len(t.inputs) for t in ticks) + asm.dropped_late == 6, order


def extra_sun(stamp_ns: int):
    """A 10 Hz sun sensor: required at every stamp that is a multiple of 100 ms."""
    return ('sun',) if stamp_ns % 100_000_000 == 0 else ()


@pytest.mark.parametrize('arrivals, released', [
    ([('imu', 80_000_000), ('contacts', 80_000_000)], [(80_000_000, ['contacts', 'imu'], False)]),
    ([('imu', 100_000_000), ('contacts', 100_000_000)], []),
    ([('imu', 100_000_000), ('contacts', 100_000_000), ('sun', 100_000_000)],
     [(100_000_000, ['contacts', 'imu', 'sun'], False)]),
    ([('imu', 100_000_000), ('contacts', 100_000_000), ('imu', 120_000_000), ('contacts', 120_000_000)],
     [(100_000_000, ['contacts', 'imu'], True), (120_000_000, ['contacts', 'imu'], False)]),
], ids=['not a sun stamp', 'sun stamp waits for the sun', 'sun stamp complete', 'lost sun sample: partial'])
def test_extra_required_channels_at_some_stamps(arrivals, released):
    asm = TickAssembler(REQ, extra_required=extra_sun)
    assert summary(feed(asm, arrivals)) == released


def test_max_pending_overflow_releases_everything_pending_as_partial():
    asm = TickAssembler(REQ, max_pending=3)
    stamps = [k * T1 for k in range(1, 5)]
    assert feed(asm, [('imu', s) for s in stamps[:3]]) == []  # 3 pending: within the limit
    ticks = asm.add('imu', stamps[3], 'x')                    # the 4th overflows
    assert [(t.stamp_ns, t.partial) for t in ticks] == [(s, True) for s in stamps]
    assert asm.last_released_ns == stamps[3]
    assert asm.add('contacts', stamps[3], 'late') == [] and asm.dropped_late == 1


# ---------------------------------------------------------------------- strict lockstep: deadlines
def test_an_incomplete_tick_is_waited_for_then_released_partial_with_what_it_lacks():
    asm = TickAssembler(('a', 'b'))
    assert asm.add('a', 20, 'x', now=0.0) == []
    assert asm.expire(1.0, deadline_s=1.0) == []                 # exactly the deadline: still waiting
    (tick,) = asm.expire(1.5, deadline_s=1.0)
    assert (tick.stamp_ns, tick.partial, tick.missing, tick.inputs) == (20, True, ('b',), {'a': 'x'})


def test_a_lost_channel_is_not_waited_for_until_it_comes_back():
    asm = TickAssembler(('a', 'b'))
    asm.add('a', 20, 1, now=0.0)
    asm.expire(5.0, deadline_s=1.0)                              # b lost
    (tick,) = asm.add('a', 40, 2, now=5.0)                       # released at once without b
    assert tick.partial and tick.missing == ()                   # b excused, not missing
    assert asm.add('b', 60, 3, now=6.0) == []                    # b is back: waited for again
    assert [t.stamp_ns for t in asm.add('a', 60, 4, now=6.0)] == [60]


def test_sample_due_marks_the_ticks_that_hold_a_multiple_of_the_period():
    from deprover_control.ticks import sample_due
    period = 100_000_000
    assert sample_due(None, 0, period)                           # the first tick
    assert not sample_due(0, 20_000_000, period)
    assert sample_due(80_000_000, 100_000_000, period)           # lands on the multiple
    assert sample_due(90_000_000, 110_000_000, period)           # straddles it
    assert not sample_due(100_000_000, 190_000_000, period)
    assert sample_due(0, 5_000_000_000, period)                  # a long tick: one sample

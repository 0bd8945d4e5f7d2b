"""The plant's start gate (deprover_sim.lockstep): the first tick waits until every plant topic has
the ICD's subscriptions plus `extra`, the /motor/pwm publisher is up, and the start delay passed."""
from __future__ import annotations

import pytest

from deprover_sim import icd
from deprover_sim.lockstep import StartGate, required_subscriptions

# The ICD table (docs/ICD.md, deprover_sim.icd): onboard-graph subscribers of each plant topic
ICD_SUBSCRIBERS = {
    '/clock': 3,                 # estimator, controller, driver
    '/truth/rover_state': 0,     # tools only (bag recorder), never the onboard software
    '/imu': 1,                   # estimator
    '/sun_sensor': 1,            # estimator
    '/joint_states': 3,          # estimator, controller, driver
    '/temperature': 1,           # controller
    '/contact_switches': 1,      # estimator
}
SECOND_NS = 1_000_000_000


@pytest.mark.parametrize('extra', [0, 1, 2])
def test_the_required_counts_are_the_icd_subscribers_plus_extra(extra):
    assert required_subscriptions(extra) == {t: n + extra for t, n in ICD_SUBSCRIBERS.items()}


def test_the_required_topics_are_what_the_plant_publishes_less_the_every_node_topics():
    plant = {t.name for t in icd.TOPICS if t.publisher == icd.PLANT}
    assert set(required_subscriptions(1)) == plant - {'/events', '/diagnostics'}
    assert all(required_subscriptions(0)[t] == icd.subscriber_count(t) for t in plant)


def test_the_gate_for_the_graph():
    gate = StartGate.for_graph(1, 2 * SECOND_NS)
    assert (dict(gate.required), gate.pwm_publishers, gate.delay_ns) == (required_subscriptions(1), 1, 2 * SECOND_NS)


GATE = StartGate.for_graph(1, 2 * SECOND_NS)
MET = dict(GATE.required)


def test_the_gate_opens_when_all_is_met():
    assert GATE.missing(MET, 1, 2 * SECOND_NS) == []


@pytest.mark.parametrize('topic', sorted(ICD_SUBSCRIBERS))
def test_the_gate_reports_a_topic_short_of_one_subscription(topic):
    n = MET[topic]
    assert GATE.missing({**MET, topic: n - 1}, 1, 2 * SECOND_NS) == [f'{topic}: {n - 1} of {n} subscriptions']


@pytest.mark.parametrize('topic', sorted(ICD_SUBSCRIBERS))
def test_the_gate_reports_a_topic_nobody_subscribed(topic):
    subs = {t: n for t, n in MET.items() if t != topic}
    assert GATE.missing(subs, 1, 2 * SECOND_NS) == [f'{topic}: 0 of {MET[topic]} subscriptions']


def test_the_gate_reports_every_missing_topic_in_icd_order():
    got = GATE.missing({}, 1, 2 * SECOND_NS)
    assert got == [f'{t}: 0 of {n} subscriptions' for t, n in MET.items()]
    assert [g.split(':')[0] for g in got] == [t.name for t in icd.published_by(icd.PLANT)
                                              if t.name in ICD_SUBSCRIBERS]


def test_the_gate_waits_for_the_pwm_publisher():
    assert GATE.missing(MET, 0, 2 * SECOND_NS) == ['/motor/pwm: 0 of 1 publishers']


@pytest.mark.parametrize('waited_ns, missing', [
    (0, ['start delay: 0.00 of 2.00 s']),
    (2 * SECOND_NS - 1, ['start delay: 2.00 of 2.00 s']),        # 1 ns short (shown rounded) still waits
    (2 * SECOND_NS, []),
    (2 * SECOND_NS + 1, []),
], ids=['start', 'delay - 1 ns', 'exactly the delay', 'after'])
def test_the_gate_opens_exactly_at_the_delay(waited_ns, missing):
    assert GATE.missing(MET, 1, waited_ns) == missing


def test_more_than_required_is_fine():
    assert GATE.missing({t: n + 5 for t, n in MET.items()} | {'/other': 1}, 2, 10 * SECOND_NS) == []


def test_everything_missing_is_reported_together():
    got = GATE.missing({}, 0, 0)
    assert len(got) == len(MET) + 2
    assert got[-2:] == ['/motor/pwm: 0 of 1 publishers', 'start delay: 0.00 of 2.00 s']


def test_with_extra_0_a_topic_without_onboard_subscribers_needs_none():
    gate = StartGate.for_graph(0, 0)
    subs = {t: n for t, n in required_subscriptions(0).items() if n > 0}
    assert '/truth/rover_state' not in subs
    assert gate.missing(subs, 1, 0) == []


def test_a_gate_without_peers_waits_only_for_the_delay():
    gate = StartGate({}, 0, SECOND_NS)                 # the plant's wait_for_peers: false
    assert gate.missing({}, 0, SECOND_NS - 1) == ['start delay: 1.00 of 1.00 s']
    assert gate.missing({}, 0, SECOND_NS) == []


def _unreached(values: dict) -> list[str]:
    from types import SimpleNamespace

    from deprover_sim.mission.live import LiveLink
    return LiveLink._unreached(SimpleNamespace(values=values), 'attitude_estimator')


def test_the_orchestrator_waits_until_each_output_reaches_its_readers():
    """Matching is not symmetric: the controller's reader of /attitude can see the estimator's
    writer before that writer sees it (the first estimates would be lost: in real time the
    controller then found its attitude stale). The estimator's heartbeat says how many readers
    its /attitude writer has matched: the controller's and the recorder's are needed."""
    assert _unreached({'attitude_estimator': {'matched_readers': '/attitude=1,/diagnostics=2,/events=2'}}) == [
        'attitude_estimator: /attitude reaches 1 of its 2 readers']
    assert _unreached({'attitude_estimator': {'matched_readers': '/attitude=2,/diagnostics=0'}}) == []
    assert _unreached({'attitude_estimator': {'matched_readers': '/events=1'}}) == [
        'attitude_estimator: /attitude reaches 0 of its 2 readers']
    assert _unreached({'attitude_estimator': {}}) == []       # (no heartbeat values yet: the beat check waits)

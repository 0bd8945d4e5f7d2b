"""In-process delivery of the tick topics (composed mode, deprover_control.nodes.intra): the order
of delivery, no nested callbacks, what DDS readers still get (and no DDS write without one), a
raw reader's bytes, /clock for sim-time nodes, the start gate's counts and fresh outgoing messages."""
from __future__ import annotations

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState

from deprover_control.nodes.cdr import encoder
from deprover_control.nodes.common import COMMAND_QOS, SENSOR_QOS
from deprover_control.nodes.intra import INTRA_TOPICS, DeproverNode, IntraProcess, IntraSubscription
from deprover_msgs.msg import AttitudeEstimate
from ros_harness import RosHarness


class _Reader:
    def __init__(self, bus: IntraProcess, log: list, name: str, topic: str, then=None) -> None:
        self.log, self.name, self.then = log, name, then
        bus.subscribe(None, object, topic, self)

    def __call__(self, msg) -> None:
        self.log.append((self.name, msg))
        if self.then is not None:
            self.then(msg)


def test_messages_are_delivered_in_publication_order_and_never_inside_another_callback():
    bus, log = IntraProcess(), []
    depth = {'now': 0, 'max': 0}

    def estimator_then(msg):                    # a reader that publishes in its callback
        depth['now'] += 1
        depth['max'] = max(depth['max'], depth['now'])
        bus.deliver(bus.readers('/attitude'), f'attitude of {msg}')
        depth['now'] -= 1
    _Reader(bus, log, 'estimator', '/imu', estimator_then)
    _Reader(bus, log, 'recorder', '/imu')
    _Reader(bus, log, 'controller', '/attitude')
    bus.deliver(bus.readers('/imu'), 'imu 1')
    bus.deliver(bus.readers('/imu'), 'imu 2')
    assert log == [('estimator', 'imu 1'), ('recorder', 'imu 1'), ('controller', 'attitude of imu 1'),
                   ('estimator', 'imu 2'), ('recorder', 'imu 2'), ('controller', 'attitude of imu 2')]
    assert depth['max'] == 1 and bus.delivered == 6


def test_a_raising_callback_leaves_nothing_queued_for_later():
    bus, log = IntraProcess(), []

    def boom(msg):
        bus.deliver(bus.readers('/attitude'), 'queued behind the failure')
        raise RuntimeError('callback failed')
    _Reader(bus, log, 'estimator', '/imu', boom)
    _Reader(bus, log, 'controller', '/attitude')
    with pytest.raises(RuntimeError):
        bus.deliver(bus.readers('/imu'), 'imu 1')
    bus.deliver(bus.readers('/attitude'), 'next')
    assert log == [('estimator', 'imu 1'), ('controller', 'next')]


def test_the_intra_topics_are_the_icd_topics_with_onboard_readers_but_the_ticks_end():
    from deprover_sim import icd
    onboard_read = {t.name for t in icd.TOPICS if t.subscribers}
    # /motor/pwm: each tick ends in one DDS message to the plant; /mission/start: the orchestrator's
    assert INTRA_TOPICS == onboard_read - {'/motor/pwm', '/mission/start'}
    # composed, the truth too: no onboard reader, the recorder's in process
    from deprover_sim.nodes.composed import COMPOSED_TOPICS
    assert COMPOSED_TOPICS == INTRA_TOPICS | {'/truth/rover_state'}
    assert '/truth/rover_state' in {t.name for t in icd.published_by(icd.PLANT)}


def test_a_remapped_or_relative_name_is_resolved_before_it_is_matched(ros):
    bus = IntraProcess()
    node = ros.add_node(DeproverNode('estimator', intra=bus, context=ros.context))
    assert isinstance(node.create_subscription(JointState, 'joint_states', print, SENSOR_QOS), IntraSubscription)
    assert bus.count('/joint_states') == 1
    spaced = ros.add_node(DeproverNode('spaced', namespace='/rover2', intra=bus, context=ros.context))
    assert not isinstance(spaced.create_subscription(JointState, 'joint_states', print, SENSOR_QOS), IntraSubscription)
    assert bus.count('/joint_states') == 1            # /rover2/joint_states is no intra topic


@pytest.fixture
def ros():
    h = RosHarness()
    yield h
    h.close()


def test_composed_readers_get_the_object_and_dds_readers_the_same_bytes(ros):
    bus = IntraProcess()
    pub_node = ros.add_node(DeproverNode('plant', intra=bus, context=ros.context))
    sub_node = ros.add_node(DeproverNode('estimator', intra=bus, context=ros.context))
    recorder = ros.node('recorder')
    got, raw = [], []
    sub = sub_node.create_subscription(JointState, '/joint_states', got.append, SENSOR_QOS)
    assert isinstance(sub, IntraSubscription) and sub not in sub_node.subscriptions   # not a DDS reader
    recorder.create_subscription(JointState, '/joint_states', raw.append, SENSOR_QOS, raw=True)
    pub = pub_node.create_publisher(JointState, '/joint_states', SENSOR_QOS)
    ros.wait_for_matching(pub, 2)                   # the DDS reader and the composed one
    assert pub.get_subscription_count() == 2
    msg = JointState(name=['hinge'], position=[0.25], velocity=[0.5], effort=[1e-3])
    msg.header.stamp.sec = 7
    pub.publish(msg)
    assert got == [msg] and got[0] is msg           # at once, in process, the object itself
    ros.spin_until(lambda: raw, what='the DDS reader')
    assert raw == [serialize_message(msg)]
    assert sub_node.destroy_subscription(sub) and bus.count('/joint_states') == 0
    pub.publish(msg)
    assert len(got) == 1


def test_a_raw_composed_reader_gets_the_cdr_bytes_and_dds_is_written_only_to_a_reader(ros):
    """The composed recorder's raw subscription hears the tick topic in process, as the bytes DDS
    would deliver (padding zeroed); with no DDS reader matched nothing is written to DDS, and
    once an outside reader matches it gets every later message."""
    bus = IntraProcess()
    plant = ros.add_node(DeproverNode('plant', intra=bus, context=ros.context))
    recorder = ros.add_node(DeproverNode('recorder', intra=bus, context=ros.context))
    recorded, outside = [], []
    sub = recorder.create_subscription(JointState, '/joint_states', recorded.append, SENSOR_QOS, raw=True)
    assert isinstance(sub, IntraSubscription) and sub.raw
    pub = plant.create_publisher(JointState, '/joint_states', SENSOR_QOS)
    msg = JointState(name=['hinge'], position=[0.25], velocity=[0.5], effort=[1e-3])
    msg.header.stamp.sec, msg.header.frame_id = 7, 'ab'
    pub.publish(msg)
    assert recorded == [encoder(JointState)(msg)] and pub.dds_writes == 0
    assert deserialize_message(recorded[0], JointState) == msg
    viewer = ros.node('viewer')
    viewer.create_subscription(JointState, '/joint_states', outside.append, SENSOR_QOS, raw=True)
    ros.wait_for_matching(pub._dds, 1)
    pub.publish(msg)
    ros.spin_until(lambda: outside, what='the outside DDS reader')
    assert pub.dds_writes == 1 and len(recorded) == 2
    assert deserialize_message(outside[0], JointState) == msg


def test_a_latched_tick_topic_is_always_written_so_a_late_reader_gets_the_latest(ros):
    """Transient local: a reader that joins gets the writer's history first, so it is written
    with no reader too; one that joins after another has left gets the latest, not a stale one."""
    from deprover_control.nodes.common import STATE_QOS, publisher_qos
    bus = IntraProcess()
    estimator = ros.add_node(DeproverNode('estimator', intra=bus, context=ros.context))
    pub = estimator.create_publisher(AttitudeEstimate, '/attitude', publisher_qos(STATE_QOS))
    first, late = [], []
    viewer = ros.node('viewer')
    sub = viewer.create_subscription(AttitudeEstimate, '/attitude', first.append, STATE_QOS)
    ros.wait_for_matching(pub._dds, 1)
    pub.publish(AttitudeEstimate(attitude_rad=1.0))
    ros.spin_until(lambda: first, what='the first reader')
    viewer.destroy_subscription(sub)
    ros.spin_until(lambda: pub._dds.get_subscription_count() == 0, what='the first reader gone')
    pub.publish(AttitudeEstimate(attitude_rad=1.25))
    assert pub.dds_writes == 2
    ros.node('late').create_subscription(AttitudeEstimate, '/attitude', late.append, STATE_QOS)
    ros.spin_until(lambda: late, what='the late reader of the latched sample')
    assert late[0].attitude_rad == 1.25


def test_a_plain_node_and_a_non_tick_topic_use_dds(ros):
    bus = IntraProcess()
    plain = ros.node('plain')
    composed = ros.add_node(DeproverNode('composed', intra=bus, context=ros.context))
    assert not isinstance(plain.create_subscription(JointState, '/joint_states', print, SENSOR_QOS), IntraSubscription)
    assert not isinstance(composed.create_subscription(JointState, '/motor/pwm', print, COMMAND_QOS), IntraSubscription)
    assert bus.count('/joint_states') == 0 and bus.count('/motor/pwm') == 0


def test_sim_time_follows_a_clock_delivered_in_process(ros):
    from rclpy.parameter import Parameter
    bus = IntraProcess()
    plant = ros.add_node(DeproverNode('plant', intra=bus, context=ros.context))
    onboard = ros.add_node(DeproverNode('onboard', intra=bus, context=ros.context,
                                        parameter_overrides=[Parameter('use_sim_time', value=True)]))
    assert bus.count('/clock') == 1                 # the TimeSource's subscription, in process
    clock = plant.create_publisher(ClockMsg, '/clock', COMMAND_QOS)
    msg = ClockMsg()
    msg.clock.sec, msg.clock.nanosec = 12, 340_000_000
    clock.publish(msg)
    assert onboard.get_clock().now().nanoseconds == 12_340_000_000


def test_the_plants_start_gate_counts_composed_subscriptions(ros):
    from deprover_sim.nodes.plant import system_subscriber_count
    bus = IntraProcess()
    plant = ros.add_node(DeproverNode('plant', intra=bus, context=ros.context))
    onboard = ros.add_node(DeproverNode('onboard', intra=bus, context=ros.context))
    onboard.create_subscription(AttitudeEstimate, '/attitude', print, COMMAND_QOS)
    assert system_subscriber_count(plant, '/attitude') == 1


def test_outgoing_messages_are_new_when_composed_and_refilled_otherwise(ros):
    bus = IntraProcess()
    composed = ros.add_node(DeproverNode('composed', intra=bus, context=ros.context))
    alone = ros.add_node(DeproverNode('alone', context=ros.context))
    kept = AttitudeEstimate(attitude_rad=0.5)
    assert alone.outgoing(kept) is kept
    fresh = composed.outgoing(kept)
    assert fresh is not kept and fresh == kept and fresh.header is not kept.header
    fresh.covariance[0] = 2.0
    assert kept.covariance[0] == 0.0


def test_the_heartbeat_counts_each_outputs_matched_readers_in_process_too(ros):
    from deprover_control.nodes.common import Health
    bus = IntraProcess()
    estimator = ros.add_node(DeproverNode('estimator', intra=bus, context=ros.context))
    controller = ros.add_node(DeproverNode('controller', intra=bus, context=ros.context))
    health = Health(estimator)
    pub = estimator.create_publisher(AttitudeEstimate, '/attitude', COMMAND_QOS)
    controller.create_subscription(AttitudeEstimate, '/attitude', print, COMMAND_QOS)
    assert dict(health.matched_readers())['/attitude'] == 1          # the in-process reader
    ros.node('viewer').create_subscription(AttitudeEstimate, '/attitude', print, COMMAND_QOS)
    ros.wait_for_matching(pub._dds, 1)
    assert dict(health.matched_readers())['/attitude'] == 2          # and a DDS one

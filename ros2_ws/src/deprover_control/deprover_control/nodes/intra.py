"""In-process delivery of the tick topics between nodes composed in one process (the idea of
rclcpp's intra-process communication, which rclpy lacks).

In the composed container every node of the lockstep data path lives in one process, the bag
recorder with them. A message the plant, estimator or controller publishes on a tick topic
(`INTRA_TOPICS`) is handed, as the same Python object, to the subscriptions the composed nodes
made on that topic, which are not DDS readers: no DDS write, no take, no CDR decoding, no
message built per reader. A raw subscription (the recorder's) gets the message's CDR bytes, encoded
once in process (`nodes.cdr`: the bytes the middleware would have sent, padding zeroed). The
message still goes out on DDS, unchanged, whenever a DDS reader is matched (a live view, any
external tool), and always on a latched topic (/attitude, the truth: transient local, so the
writer's history, which a late reader gets first, is never stale); with no DDS reader of a
volatile one there is nobody to write to, and the write is skipped.

Delivery is in publication order (one FIFO queue). The first publish delivers at once, its
readers' callbacks running inside the publisher's; a message published during a delivery waits
its turn, so no delivery runs inside another and no node is re-entered through a cycle. The one
cycle of the graph, /motor/pwm, is not an intra topic: each control tick still ends in one DDS
message to the plant, and the executor runs timers, services and the Hop action between ticks,
never inside one. What a node receives it may keep, and must not change (the readers of a
message share it, and a tick's messages share their stamp): publishers of intra topics hand
over a new message each time (`DeproverNode.outgoing`), never one they refill. In-process
readers get every message: the QoS asked for (depth, best effort, transient local) and callback
groups do not apply in process; nothing publishes on an intra topic before every composed node
exists, so no late reader misses a latched sample.
A composed node's intra subscriptions hear only the composed publishers: a process outside
that publishes on a tick topic reaches neither the composed nodes nor the composed recorder.
"""
from __future__ import annotations

from collections import deque
from collections.abc import Callable
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy

from deprover_control.nodes.cdr import encoder
from deprover_control.nodes.message_copy import message_copy

# the topics published and read inside one control tick (docs/ICD.md "Composed mode"): those
# with onboard readers (deprover_sim.icd; tests/test_intra_process.py holds the two together)
# but /motor/pwm, the tick's end (a DDS message each tick), and /mission/start. (The composed
# container adds the plant's truth, which only the recorder reads: deprover_sim.nodes.composed.)
INTRA_TOPICS = frozenset({'/clock', '/imu', '/joint_states', '/contact_switches', '/sun_sensor', '/temperature',
                          '/attitude', '/deployment_cmd'})


class IntraSubscription:
    """A composed node's subscription to an intra topic (the attributes rclpy's has and the nodes
    use); `raw`: it gets the CDR bytes of each message."""

    def __init__(self, node: Node, topic: str, msg_type: type, callback: Callable[[Any], None],
                 raw: bool = False) -> None:
        self.node, self.topic_name, self.msg_type, self.callback = node, topic, msg_type, callback
        self.raw = raw

    def __repr__(self) -> str:
        return f'IntraSubscription({self.node.get_name()} {self.topic_name})'


class IntraPublisher:
    """A DDS publisher whose messages the composed subscriptions receive in process, and DDS
    readers (a live view, a tool) while one is matched (latched topics: always written)."""

    def __init__(self, bus: 'IntraProcess', dds_publisher) -> None:
        self._bus, self._dds = bus, dds_publisher
        self.topic_name = dds_publisher.topic_name
        self._readers = bus.readers(self.topic_name)      # the list itself: later subscriptions join it
        # a latched topic is always written: a reader that joins gets the writer's history first,
        # which must hold the latest samples (after a reader has left too)
        self._latched = dds_publisher.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
        self.dds_writes = 0                               # messages written to DDS (tests, benchmarks)

    def publish(self, msg) -> None:
        if self._latched or self._dds.get_subscription_count():   # (volatile, no reader: nobody to write to)
            self._dds.publish(msg)
            self.dds_writes += 1
        if self._readers:
            self._bus.deliver(self._readers, msg)

    def get_subscription_count(self) -> int:
        """DDS readers plus the composed subscriptions."""
        return self._dds.get_subscription_count() + len(self._readers)

    def __getattr__(self, name: str):
        return getattr(self._dds, name)


class IntraProcess:
    """The in-process delivery shared by the nodes of one composed process."""

    def __init__(self, topics: frozenset[str] = INTRA_TOPICS) -> None:
        self.topics = frozenset(topics)
        self._readers: dict[str, list[IntraSubscription]] = {t: [] for t in self.topics}
        self._queue: deque[tuple[tuple[IntraSubscription, ...], Any]] = deque()
        self._delivering = False
        self.delivered = 0                     # callbacks run (for benchmarks and tests)

    def readers(self, topic: str) -> list[IntraSubscription]:
        return self._readers[topic]

    def count(self, topic: str) -> int:
        """The composed subscriptions on `topic` (0 for a topic that is not intra)."""
        return len(self._readers.get(topic, ()))

    def subscribe(self, node: Node, msg_type: type, topic: str, callback: Callable[[Any], None],
                  raw: bool = False) -> IntraSubscription:
        sub = IntraSubscription(node, topic, msg_type, callback, raw)
        self._readers[topic].append(sub)
        return sub

    def unsubscribe(self, sub: IntraSubscription) -> bool:
        readers = self._readers.get(sub.topic_name, [])
        if sub in readers:
            readers.remove(sub)
            return True
        return False

    def deliver(self, readers: list[IntraSubscription], msg) -> None:
        """Hand `msg` to `readers` after what is queued; run the queue unless it is running."""
        self._queue.append((tuple(readers), msg))
        if self._delivering:
            return
        self._delivering = True
        try:
            while self._queue:
                subs, m = self._queue.popleft()
                data = None
                for sub in subs:
                    if sub.raw:
                        if data is None:
                            data = encoder(type(m))(m)
                        sub.callback(data)
                    else:
                        sub.callback(m)
                    self.delivered += 1
        except BaseException:
            self._queue.clear()                # a callback raised: nothing stale is delivered later
            raise
        finally:
            self._delivering = False


class DeproverNode(Node):
    """A deprover node; given an `intra` delivery (composed mode), its publishers and
    subscriptions on intra topics use it."""

    def __init__(self, node_name: str, *, intra: IntraProcess | None = None, **kwargs) -> None:
        self.intra = intra                     # before Node's: its TimeSource subscribes to /clock
        self.intra_subscriptions: list[IntraSubscription] = []
        super().__init__(node_name, **kwargs)

    def _intra_name(self, topic: str) -> str | None:
        """The resolved name of `topic` (namespace, remapping) if it is delivered in process."""
        if self.intra is None:
            return None
        name = self.resolve_topic_name(topic)
        return name if name in self.intra.topics else None

    def create_publisher(self, msg_type, topic, qos_profile, **kwargs):
        pub = super().create_publisher(msg_type, topic, qos_profile, **kwargs)
        return IntraPublisher(self.intra, pub) if self._intra_name(topic) else pub

    def create_subscription(self, msg_type, topic, callback, qos_profile, **kwargs):
        """On an intra topic, an in-process reader (raw: of the CDR bytes, as the bag recorder's)."""
        name = self._intra_name(topic)
        if name is not None:
            sub = self.intra.subscribe(self, msg_type, name, callback, bool(kwargs.get('raw', False)))
            self.intra_subscriptions.append(sub)
            return sub
        return super().create_subscription(msg_type, topic, callback, qos_profile, **kwargs)

    def destroy_subscription(self, subscription) -> bool:
        if isinstance(subscription, IntraSubscription):
            if subscription in self.intra_subscriptions:
                self.intra_subscriptions.remove(subscription)
            return self.intra.unsubscribe(subscription)
        return super().destroy_subscription(subscription)

    def destroy_node(self) -> None:
        for sub in list(self.intra_subscriptions):
            self.destroy_subscription(sub)
        super().destroy_node()

    def outgoing(self, reused):
        """The message to fill for the next publish on an intra topic: `reused` (refilled each
        time: DDS serialises at once) when not composed; composed, a new copy of it (the
        receivers get the object itself and may keep it; `reused` stays as it was made)."""
        return reused if self.intra is None else message_copy(reused)

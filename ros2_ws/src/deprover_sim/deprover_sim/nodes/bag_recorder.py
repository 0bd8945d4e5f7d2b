"""bag_recorder node: records every topic of the system to a rosbag2 bag (MCAP, version 9).

Subscribes raw (serialized CDR, no deserialisation cost) to the topics of
`deprover_sim.mission.bag.TOPICS` and stamps each message with the sim time of its arrival.
On SIGINT/SIGTERM, or when the node is destroyed, the bag is closed valid with everything
received so far (metadata.yaml written). It never overwrites an existing bag.
Parameter `bag_path` (required): the bag folder to create.
"""
from __future__ import annotations

from pathlib import Path

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from deprover_control.nodes.common import EVENT_QOS, Health, ParameterError, param, run_node
from deprover_sim.mission.bag import TOPICS, BagError, BagWriter

# deep queues: the recorder must keep every message even when it falls a little behind
DEEP_STATE_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
DEEP_COMMAND_QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
QOS = {'state': DEEP_STATE_QOS, 'command': DEEP_COMMAND_QOS, 'event': EVENT_QOS, 'status': DEEP_STATE_QOS}


def _msg_class(ros_type: str):
    import importlib
    pkg, kind, name = ros_type.split('/')
    if kind == 'action':
        base, part = name.split('_', 1)
        action = getattr(importlib.import_module(f'{pkg}.action'), base)
        return getattr(action.Impl, part)
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


class BagRecorderNode(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__('bag_recorder', **kwargs)
        path = self.declare_parameter('bag_path', '').value
        if not path:
            raise ParameterError('parameter bag_path is required: the bag folder to create (it must not exist)')
        try:
            self.bag = BagWriter(Path(path))
        except (BagError, OSError) as err:
            raise ParameterError(f'parameter bag_path = {path!r}: {err}') from err
        # sensors: reliable like the lockstep system (nothing dropped), best effort otherwise
        reliable = param(self, 'reliable_sensors', True)
        sensor = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
                            durability=DurabilityPolicy.VOLATILE)
        qos = dict(QOS, sensor=sensor)
        self.health = Health(self)
        for topic, (ros_type, kind) in TOPICS.items():
            self.create_subscription(_msg_class(ros_type), topic, self._writer(topic), qos[kind], raw=True)
        self.get_logger().info(f'recording {len(TOPICS)} topics to {path}')

    def _writer(self, topic: str):
        def write(data: bytes) -> None:
            self.bag.write(topic, self.get_clock().now().nanoseconds, data)
        return write

    def counts(self) -> dict[str, int]:
        return {t: c.count for t, c in self.bag.counts.items()}

    def destroy_node(self) -> None:
        self.bag.close()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(BagRecorderNode, args)   # SIGINT and SIGTERM close the bag


if __name__ == '__main__':
    raise SystemExit(main())

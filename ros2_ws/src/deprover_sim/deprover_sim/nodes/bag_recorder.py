"""bag_recorder node: records every topic of the system to a rosbag2 bag (MCAP, version 9).

Subscribes raw (serialized CDR, no deserialisation cost) to the topics of
`deprover_sim.recording.bag.TOPICS` (the ICD topics; the Hop action's hidden ones with
`include_hidden_topics`) and logs each message at its own stamp (`BagWriter.record`).
Composed (an `intra` delivery), the tick topics reach it in process as CDR bytes encoded there
(`deprover_control.nodes.intra`), the others on DDS.
On SIGINT/SIGTERM, or when the node is destroyed, the bag is closed valid with everything
received so far (metadata.yaml written). Killed outright (SIGKILL), it leaves complete chunks up
to the last second (of sim time: `BagWriter`; of wall time: a steady-clock timer flushes the
open chunk every FLUSH_PERIOD_S), which `scripts/deprover recover` turns into a closed bag. It
never overwrites an existing bag.
Parameter `bag_path` (required): the bag folder to create. With `record_scene`, every truth
sample is also drawn as the scene (`viz.scene`: bodies, hinge, radiator, ground, sun) and recorded
on /scene as a visualization_msgs/MarkerArray at the truth's stamp, so a viewer opening the bag
(Foxglove's 3D panel, docs/foxglove/) shows the rover moving; the rover's dimensions and sun are
the shared RoverDescription parameters.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from pathlib import Path

from rclpy.clock import Clock, ClockType
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from deprover_control.nodes.common import EVENT_QOS, Health, ParameterError, declare, reject_unknown_parameters, run_node
from deprover_control.nodes.intra import DeproverNode
from deprover_control.params import spec
from deprover_control.rover import RoverDescription
from deprover_sim.recording.bag import HIDDEN_TOPICS, SCENE_TOPICS, TOPICS, BagError, BagWriter, cdr_stamp_ns

TRUTH_TOPIC = '/truth/rover_state'
FLUSH_PERIOD_S = 1.0   # wall time between flushes of the open chunk (steady clock, not sim time)
DEPTH = 1000       # deep queues (as the writers': WRITER_DEPTH): the recorder keeps every message when it falls behind
DEEP_STATE_QOS = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
DEEP_COMMAND_QOS = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
QOS = {'state': DEEP_STATE_QOS, 'command': DEEP_COMMAND_QOS, 'event': EVENT_QOS, 'status': DEEP_STATE_QOS}


@dataclass(frozen=True)
class RecorderSettings:
    bag_path: str = spec('', 'the bag folder to create (required; it must not exist)')
    reliable_sensors: bool = spec(True, 'sensor subscriptions reliable, as the system (lockstep)')
    include_hidden_topics: bool = spec(False, "also record the Hop action's hidden topics (/hop/_action/*), "
                                              'as rosbag2 --include-hidden-topics')
    record_scene: bool = spec(False, 'also record the scene drawn from each truth sample on /scene '
                                     '(visualization_msgs/MarkerArray): a bag viewer shows the rover moving')


def _msg_class(ros_type: str):
    pkg, kind, name = ros_type.split('/')
    if kind == 'action':
        base, part = name.split('_', 1)
        action = getattr(importlib.import_module(f'{pkg}.action'), base)
        return getattr(action.Impl, part)
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


class BagRecorderNode(DeproverNode):
    # the config classes whose parameters it declares (also listed by --help)
    PARAMETERS = (RecorderSettings, RoverDescription)

    def __init__(self, **kwargs) -> None:
        super().__init__('bag_recorder', **kwargs)
        reject_unknown_parameters(self, *self.PARAMETERS)
        s = declare(self, RecorderSettings)
        self.rover = declare(self, RoverDescription)
        if not s.bag_path:
            raise ParameterError('parameter bag_path is required: the bag folder to create (it must not exist)')
        try:
            self.topics = {**TOPICS, **(HIDDEN_TOPICS if s.include_hidden_topics else {})}
            self.bag = BagWriter(Path(s.bag_path), {**self.topics, **(SCENE_TOPICS if s.record_scene else {})})
        except (BagError, OSError) as err:
            raise ParameterError(f'parameter bag_path = {s.bag_path!r}: {err}') from err
        sensor = QoSProfile(depth=DEPTH, reliability=ReliabilityPolicy.RELIABLE if s.reliable_sensors
                            else ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)
        qos = dict(QOS, sensor=sensor)
        self.health = Health(self)
        for topic, (ros_type, kind) in self.topics.items():
            write = self._scene_writer() if s.record_scene and topic == TRUTH_TOPIC else self._writer(topic)
            self.create_subscription(_msg_class(ros_type), topic, write, qos[kind], raw=True)
        # wall clock on purpose: it decides only when data reaches the disk, never what is recorded
        self.create_timer(FLUSH_PERIOD_S, self.bag.flush, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f'recording {len(self.topics)} topics to {s.bag_path}')

    def _writer(self, topic: str):
        def write(data: bytes) -> None:
            self.bag.record(topic, data)
        return write

    def _scene_writer(self):
        """Record the truth sample, then its scene at the same stamp."""
        from rclpy.serialization import deserialize_message, serialize_message

        from deprover_msgs.msg import RoverState
        from deprover_sim.nodes.scene_markers import marker_array, shapes_of
        topic = next(iter(SCENE_TOPICS))

        def write(data: bytes) -> None:
            self.bag.record(TRUTH_TOPIC, data)
            t_ns = cdr_stamp_ns(data)
            shapes = shapes_of(self.rover, deserialize_message(data, RoverState))
            self.bag.write(topic, t_ns, serialize_message(marker_array(shapes, t_ns)))
        return write

    def counts(self) -> dict[str, int]:
        """Messages recorded per topic (in a chunk or queued for the open one)."""
        pending = self.bag.pending_counts()
        return {t: c.count + pending[t] for t, c in self.bag.counts.items()}

    def destroy_node(self) -> None:
        self.bag.close()
        super().destroy_node()


def main(args=None) -> int:
    return run_node(BagRecorderNode, args, usage=__doc__, parameters=BagRecorderNode.PARAMETERS)   # SIGINT and SIGTERM close the bag


if __name__ == '__main__':
    raise SystemExit(main())

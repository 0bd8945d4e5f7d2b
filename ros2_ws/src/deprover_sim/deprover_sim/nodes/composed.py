"""composed: the whole graph in one process on one executor (the ROS 2 component-container
idea): the bag recorder (its `bag_path` is required; `--no-recorder` leaves it out), then
attitude_estimator, thermal_controller, motor_driver and plant. Same topics, same parameters
(one node-scoped params file), same recorded streams as one process per node
(tests/test_lockstep.py); no inter-process hops, and the tick topics handed from node to node
in process (`deprover_control.nodes.intra`), the recorder's as CDR bytes encoded in process;
on DDS too whenever another reader, a live view or a tool, is there).

    ros2 run deprover_sim composed --ros-args --params-file all_nodes.yaml
"""
from __future__ import annotations

import sys
from functools import partial

from deprover_control.nodes.attitude_estimator import AttitudeEstimatorNode
from deprover_control.nodes.common import asks_for_help, run_nodes
from deprover_control.nodes.intra import INTRA_TOPICS, IntraProcess
from deprover_control.nodes.motor_driver import MotorDriverNode
from deprover_control.nodes.thermal_controller import ThermalControllerNode
from deprover_sim.nodes.bag_recorder import TRUTH_TOPIC, BagRecorderNode
from deprover_sim.nodes.plant import PlantNode

# delivered in process: the tick topics, and the truth (no onboard reader: for the recorder; a
# live view reads it over DDS)
COMPOSED_TOPICS = INTRA_TOPICS | {TRUTH_TOPIC}


def composed_bus() -> IntraProcess:
    """The in-process delivery of one composed container."""
    return IntraProcess(COMPOSED_TOPICS)


# the recorder first (its subscriptions match before the plant ticks), the plant last
ONBOARD = [AttitudeEstimatorNode, ThermalControllerNode, MotorDriverNode]


def main(args=None) -> int:
    if asks_for_help(args):
        print(f'usage: ros2 run deprover_sim composed [--no-recorder] [--ros-args --params-file FILE]\n\n'
              f'{__doc__.strip()}\n\nIts nodes\' parameters: ros2 run <package> <node> --help, or '
              f'scripts/deprover parameters.')
        return 0
    argv = sys.argv if args is None else args
    with_recorder = '--no-recorder' not in argv
    argv = [a for a in argv if a != '--no-recorder']
    intra = composed_bus()
    factories = [partial(cls, intra=intra) for cls in ([BagRecorderNode] if with_recorder else []) + ONBOARD + [PlantNode]]
    return run_nodes(factories, argv)


if __name__ == '__main__':
    raise SystemExit(main())

"""Build the four-node graph in one process (for the node-system tests and the bench)."""
from __future__ import annotations

from pathlib import Path

import yaml
from rclpy.parameter import Parameter

from deprover_control.nodes.attitude_estimator import AttitudeEstimatorNode
from deprover_control.nodes.motor_driver import MotorDriverNode
from deprover_control.nodes.thermal_controller import ThermalControllerNode
from deprover_sim.nodes.plant import PlantNode

SRC = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src'
CONFIGS = {
    'plant': (PlantNode, SRC / 'deprover_sim/config/plant.yaml'),
    'attitude_estimator': (AttitudeEstimatorNode, SRC / 'deprover_control/config/attitude_estimator.yaml'),
    'thermal_controller': (ThermalControllerNode, SRC / 'deprover_control/config/thermal_controller.yaml'),
    'motor_driver': (MotorDriverNode, SRC / 'deprover_control/config/motor_driver.yaml'),
}


def yaml_params(name: str) -> dict:
    """The ros__parameters of one node's shipped YAML."""
    return dict(yaml.safe_load(CONFIGS[name][1].read_text())[name]['ros__parameters'])


def make_node(harness, name: str, **overrides):
    cls, _ = CONFIGS[name]
    params = yaml_params(name)
    params.update(overrides)
    node = cls(context=harness.context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])
    return harness.add_node(node)


def make_graph(harness, plant=None, estimator=None, controller=None, driver=None) -> dict:
    """All four nodes in the harness's executor, with YAML parameters plus overrides."""
    return {
        'attitude_estimator': make_node(harness, 'attitude_estimator', **(estimator or {})),
        'thermal_controller': make_node(harness, 'thermal_controller', **(controller or {})),
        'motor_driver': make_node(harness, 'motor_driver', **(driver or {})),
        'plant': make_node(harness, 'plant', **(plant or {})),
    }

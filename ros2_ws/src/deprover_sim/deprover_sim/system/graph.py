"""The four-node graph with its shipped YAML parameters (in one process, or as processes)."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

import yaml

NODES = {  # name -> (package, executable)
    'plant': ('deprover_sim', 'plant'),
    'attitude_estimator': ('deprover_control', 'attitude_estimator'),
    'thermal_controller': ('deprover_control', 'thermal_controller'),
    'motor_driver': ('deprover_control', 'motor_driver'),
    'bag_recorder': ('deprover_sim', 'bag_recorder'),
}


def config_path(name: str) -> Path:
    """The installed parameter file share/<pkg>/config/<name>.yaml."""
    from ament_index_python.packages import get_package_share_directory
    pkg, _ = NODES[name]
    return Path(get_package_share_directory(pkg)) / 'config' / f'{name}.yaml'


def yaml_params(name: str) -> dict:
    """The ros__parameters of one node's shipped YAML."""
    return dict(yaml.safe_load(config_path(name).read_text())[name]['ros__parameters'])


def node_class(name: str):
    if name == 'plant':
        from deprover_sim.nodes.plant import PlantNode
        return PlantNode
    if name == 'attitude_estimator':
        from deprover_control.nodes.attitude_estimator import AttitudeEstimatorNode
        return AttitudeEstimatorNode
    if name == 'thermal_controller':
        from deprover_control.nodes.thermal_controller import ThermalControllerNode
        return ThermalControllerNode
    from deprover_control.nodes.motor_driver import MotorDriverNode
    return MotorDriverNode


def make_node(context, name: str, **overrides):
    """One node in `context` with its YAML parameters plus overrides."""
    from rclpy.parameter import Parameter
    params = yaml_params(name)
    params.update(overrides)
    return node_class(name)(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


def start_process(name: str, domain_id: int, overrides: dict | None = None, log=None,
                  params_file: Path | None = None) -> subprocess.Popen:
    """`ros2 run <pkg> <exe> --ros-args --params-file <yaml> [-p k:=v ...]` as its own process."""
    pkg, exe = NODES[name]
    cmd = ['ros2', 'run', pkg, exe, '--ros-args', '--params-file', str(params_file or config_path(name))]
    for k, v in (overrides or {}).items():
        cmd += ['-p', f'{k}:={_ros_value(v)}']
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    return subprocess.Popen(cmd, env=env, stdout=log or subprocess.DEVNULL, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _ros_value(v) -> str:
    if isinstance(v, bool):
        return 'true' if v else 'false'
    return str(v)

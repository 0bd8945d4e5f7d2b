"""The node graph: which nodes, which parameters each declares, how to make one in-process or
start one as a process (found through the ament index, as ros2cli does: `lib/<pkg>/<exe>`
under the package's install prefix)."""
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
    'foxglove_bridge': ('deprover_sim', 'foxglove_bridge'),       # the live view (mission --foxglove)
}
EXECUTABLES = {**NODES, 'composed': ('deprover_sim', 'composed')}   # processes the orchestrator starts
# shared descriptions -> the nodes that declare them (set once, applied to each)
SHARED = {'rover': ('plant', 'attitude_estimator', 'thermal_controller', 'bag_recorder', 'foxglove_bridge'),
          'motor': ('plant', 'motor_driver')}


def config_classes(name: str) -> tuple:
    """The config dataclasses whose parameters the node declares."""
    from deprover_control.controller import ControllerConfig
    from deprover_control.estimator import EstimatorConfig
    from deprover_control.motor_control import DriverConfig, MotorModel
    from deprover_control.rover import RoverDescription
    if name == 'plant':
        from deprover_sim.nodes.plant import PlantNodeSettings
        from deprover_sim.plant_core import PlantParams
        return PlantParams, RoverDescription, MotorModel, PlantNodeSettings
    if name == 'attitude_estimator':
        from deprover_control.nodes.attitude_estimator import EstimatorNodeSettings
        return EstimatorConfig, RoverDescription, EstimatorNodeSettings
    if name == 'thermal_controller':
        from deprover_control.nodes.thermal_controller import ControllerNodeSettings
        return ControllerConfig, RoverDescription, ControllerNodeSettings
    if name == 'motor_driver':
        from deprover_control.nodes.motor_driver import DriverNodeSettings
        return DriverConfig, MotorModel, DriverNodeSettings
    if name == 'foxglove_bridge':
        from deprover_sim.nodes.foxglove_bridge import BridgeSettings
        return BridgeSettings, RoverDescription
    from deprover_sim.nodes.bag_recorder import RecorderSettings
    return RecorderSettings, RoverDescription


def parameter_names(name: str) -> set[str]:
    """Every parameter the node accepts."""
    from deprover_control.params import parameter_names as names
    return names(*config_classes(name)) | {'use_sim_time'}


def shared_class(kind: str):
    from deprover_control.motor_control import MotorModel
    from deprover_control.rover import RoverDescription
    return {'rover': RoverDescription, 'motor': MotorModel}[kind]


def with_shared(name: str, overrides: dict | None = None, shared: dict[str, dict] | None = None) -> dict:
    """A node's overrides with the shared descriptions (rover, motor) it declares merged in."""
    out: dict = {}
    for kind, values in (shared or {}).items():
        if name in SHARED[kind]:
            out.update(values)
    out.update(overrides or {})
    return out


def config_path(name: str) -> Path:
    """The installed parameter file share/<pkg>/config/<name>.yaml."""
    from ament_index_python.packages import get_package_share_directory
    pkg, _ = NODES[name]
    return Path(get_package_share_directory(pkg)) / 'config' / f'{name}.yaml'


def yaml_params(name: str) -> dict:
    """The ros__parameters of one node's shipped YAML (the deliberate overrides of its defaults)."""
    doc = yaml.safe_load(config_path(name).read_text()) or {}
    return dict((doc.get(name) or {}).get('ros__parameters') or {})


def executable(name: str) -> Path:
    """lib/<pkg>/<exe> under the package's install prefix (the ament index)."""
    from ament_index_python.packages import get_package_prefix
    pkg, exe = EXECUTABLES[name]
    path = Path(get_package_prefix(pkg)) / 'lib' / pkg / exe
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f'{path}: no executable {exe} of package {pkg} (run scripts/setup.sh)')
    return path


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
    if name == 'motor_driver':
        from deprover_control.nodes.motor_driver import MotorDriverNode
        return MotorDriverNode
    from deprover_sim.nodes.bag_recorder import BagRecorderNode
    return BagRecorderNode


def make_node(context, name: str, shared: dict[str, dict] | None = None, intra=None, **overrides):
    """One node in `context` with its YAML parameters, the shared descriptions and overrides;
    `intra` (an `IntraProcess`): composed, its tick topics delivered in process."""
    from rclpy.parameter import Parameter
    params = yaml_params(name)
    params.update(with_shared(name, overrides, shared))
    extra = {} if intra is None else {'intra': intra}
    return node_class(name)(context=context, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
                            **extra)


def start_process(name: str, domain_id: int, overrides: dict | None = None, log=None,
                  params_file: Path | None = None) -> subprocess.Popen:
    """`lib/<pkg>/<exe> --ros-args --params-file <yaml> [-p k:=v ...]` as its own process group."""
    cmd = [str(executable(name)), '--ros-args', '--params-file', str(params_file or config_path(name))]
    for k, v in (overrides or {}).items():
        cmd += ['-p', f'{k}:={ros_value(v)}']
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    return subprocess.Popen(cmd, env=env, stdout=log or subprocess.DEVNULL, stderr=subprocess.STDOUT,
                            start_new_session=True, preexec_fn=_interrupt_when_parent_dies)


def _interrupt_when_parent_dies() -> None:
    """In the child, before exec: SIGINT when the process that started it dies, however it dies
    (Linux PR_SET_PDEATHSIG), so no node outlives its orchestrator and the recorder closes its
    bag on the way out. SIGINT is made the default first: an orchestrator started in the
    background by a shell (`... &`) has it ignored, and a node would inherit that."""
    import ctypes
    import signal
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, int(signal.SIGINT), 0, 0, 0)


def ros_value(v) -> str:
    """A parameter value as `-p name:=value` spells it (YAML)."""
    if isinstance(v, bool):
        return 'true' if v else 'false'
    if isinstance(v, str):
        return yaml.safe_dump(v, default_style="'").strip()
    return repr(float(v)) if isinstance(v, float) else str(v)

"""The mission orchestrator: nodes as processes, liveness, the hop scenario, the summary.

Starts plant, attitude_estimator, thermal_controller, motor_driver and bag_recorder, each as
its own process from the ament index (`lib/<pkg>/<exe>`, as `ros2 run` finds it) with its
parameter file, on a ROS domain of its own. The shared descriptions (mission keys `rover` and
`motor`) go to every node that declares them; the controller's attitude thresholds are
computed from the plant's thermal model unless the mission sets them. Waits until every node is alive
(a diagnostics heartbeat from each, the action server ready, /motor/pwm and /imu matched),
then sends the scenario's Hop goals one after the other while printing progress. It watches the
processes and heartbeats: if one dies or goes silent it commands SAFE, names the node, and ends
with exit 1. On success, failure or Ctrl-C it stops every process it started (recorder last, so
the bag closes with everything), analyses the bag and prints the summary.
"""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from deprover_control.controller import MAX_HOP_GOALS
from deprover_control.enums import EventCode, HopStart
from deprover_sim import yaml12
from deprover_sim.errors import UsageError
from deprover_sim.system.graph import SHARED, parameter_names, start_process, with_shared, yaml_params

NODE_NAMES = ('plant', 'attitude_estimator', 'thermal_controller', 'motor_driver', 'bag_recorder')
BRIDGE = 'foxglove_bridge'      # the live view, a process of its own when asked for (--foxglove)
END_QUIET_S = 1.0       # wall time after the last tick before the nodes are stopped
RESULT_GRACE_S = 1.0    # wall time for hop results sent at the last ticks to arrive (delivery, not data)
MISSION_KEYS = {
    'name': str, 'hops': int, 'target_distance_m': float, 'hop_torque_nm': float, 'duration_s': float,
    'realtime': bool, 'heartbeat_timeout_s': float, 'startup_timeout_s': float, 'hop_timeout_s': float,
    'node_overrides': dict, 'rover': dict, 'motor': dict, 'composed': bool, 'schedule': list,
    'target_x_m': float, 'max_hops': int, 'seed': int, 'passive': bool, 'compare_passive': bool,
    'foxglove': bool, 'foxglove_port': int, 'record_scene': bool,
}
TARGET_TOLERANCE_M = 0.1       # a traverse has reached x = target_x_m within this
TRAVERSE_S_PER_HOP = 300.0     # a traverse's default sim-time limit per allowed hop (a 5e-3 N m deploy B: 150 s of flight, then bounces)


@dataclass
class MissionConfig:
    name: str = 'daytime-traverse'
    hops: int = 3                                  # Hop goals each when settled (0: none; the controller's own may fly)
    target_distance_m: float = 0.0                 # report whether the rover got this far from its start
    hop_torque_nm: float = 1e-3
    duration_s: float = 400.0
    realtime: bool = False
    composed: bool = False                         # every node in one process (deprover_sim composed)
    schedule: list = field(default_factory=list)   # hop goals: {at_s: S} or {when: settled}, each with an
    #                                                optional torque_nm; empty: `hops` goals, each when settled
    heartbeat_timeout_s: float = 5.0
    startup_timeout_s: float = 60.0
    hop_timeout_s: float = 600.0
    node_overrides: dict = field(default_factory=dict)
    target_x_m: float = math.nan                   # a traverse: hop until within TARGET_TOLERANCE_M of this x
    max_hops: int = 20                             # ... or until this many hops
    seed: int = -1                                 # the plant's noise seed (-1: its default)
    rover: dict = field(default_factory=dict)      # RoverDescription parameters, for every node that declares them
    motor: dict = field(default_factory=dict)      # MotorModel parameters, likewise
    passive: bool = False                          # the passive rover: radiator always exposed, no law
    compare_passive: bool = False                  # then run the scenario again with the passive rover
    foxglove: bool = False                         # the live view: foxglove_bridge at ws://<host>:foxglove_port
    foxglove_port: int | None = None               # None: node_overrides.foxglove_bridge.port, else the bridge's default
    record_scene: bool = False                     # the recorder also records /scene (the drawn rover)

    def shared(self) -> dict[str, dict]:
        return {'rover': self.rover, 'motor': self.motor}

    @property
    def node_names(self) -> tuple[str, ...]:
        """The nodes this mission starts and watches."""
        return NODE_NAMES + ((BRIDGE,) if self.foxglove else ())


def default_mission_file(name: str = 'mission.yaml') -> Path:
    """A scenario shipped in share/deprover_sim/config (mission.yaml: the default mission;
    traverse.yaml: the default of a traverse)."""
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory('deprover_sim')) / 'config' / name


def load_mission(path: Path | None) -> MissionConfig:
    """Read and validate a mission YAML; UsageError names the file, key and problem."""
    path = Path(path) if path else default_mission_file()
    if not path.is_file():
        raise UsageError(f'mission file {path} does not exist')
    try:
        doc = yaml12.safe_load(path.read_text())
    except yaml.YAMLError as err:
        mark = getattr(err, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        raise UsageError(f'mission file {path} is not valid YAML{where}: {getattr(err, "problem", err)}') from None
    if not isinstance(doc, dict) or set(doc) != {'mission'} or not isinstance(doc['mission'], dict):
        found = (f' (found: {", ".join(sorted(map(str, doc)))})' if isinstance(doc, dict) and set(doc) != {'mission'}
                 else '')
        raise UsageError(f'mission file {path}: expected one top-level key "mission" holding a mapping{found}')
    m = doc['mission']
    cfg = MissionConfig()
    for key, value in m.items():
        if key not in MISSION_KEYS:
            raise UsageError(f'mission file {path}: unknown key "{key}" (allowed: {", ".join(sorted(MISSION_KEYS))})')
        want = MISSION_KEYS[key]
        if want is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, want) or (want is int and isinstance(value, bool)):
            within = f' in {RANGES[key][1]}' if key in RANGES else ''
            raise UsageError(f'mission file {path}: "{key}" = {value!r} must be of type {want.__name__}{within}')
        if key == 'target_x_m' and not math.isfinite(value):       # NaN is the internal "no traverse"
            raise UsageError(f'mission file {path}: "target_x_m" = {value!r} is outside the allowed range '
                             f'[-1e4, 1e4] m (leave it out for no traverse)')
        setattr(cfg, key, value)
    _validate(cfg, path)
    return cfg


# the allowed value of each ranged mission key: (test, the range as said)
RANGES: dict[str, tuple] = {
    'hops': (lambda v: 0 <= v <= MAX_HOP_GOALS, f'[0, {MAX_HOP_GOALS}] (0: none commanded)'),
    'hop_torque_nm': (lambda v: 0 < v <= 0.1, '(0, 0.1] N m'),
    'duration_s': (lambda v: 0 < v <= 1e6, '(0, 1e6] s'),
    'target_distance_m': (lambda v: 0 <= v < 1e6, '[0, 1e6) m (0: no target)'),
    'target_x_m': (lambda v: math.isnan(v) or abs(v) <= 1e4, '[-1e4, 1e4] m'),
    'max_hops': (lambda v: 1 <= v <= MAX_HOP_GOALS, f'[1, {MAX_HOP_GOALS}]'),
    'seed': (lambda v: -1 <= v < 2 ** 31, '[-1, 2^31) (-1: the plant default)'),
    'heartbeat_timeout_s': (lambda v: 0 < v <= 600, '(0, 600] s'),
    'startup_timeout_s': (lambda v: 0 < v <= 600, '(0, 600] s'),
    'hop_timeout_s': (lambda v: 0 < v <= 1e5, '(0, 1e5] s'),
}


def _validate(cfg: MissionConfig, path) -> None:
    for key, (test, rng) in RANGES.items():
        value = getattr(cfg, key)
        ok = test(value)
        unset = key == 'target_x_m' and math.isnan(value)          # NaN: not a traverse
        if not ok or (isinstance(value, float) and not math.isfinite(value) and not unset):
            raise UsageError(f'mission file {path}: "{key}" = {value!r} is outside the allowed range {rng}')
    for node, over in cfg.node_overrides.items():
        if node not in NODE_NAMES + (BRIDGE,) or not isinstance(over, dict):
            raise UsageError(f'mission file {path}: node_overrides.{node} is not one of '
                             f'{", ".join(NODE_NAMES + (BRIDGE,))} '
                             f'with a mapping of parameters')
        known = parameter_names(node)
        for key in over:
            if key not in known:
                raise UsageError(f'mission file {path}: node_overrides.{node}.{key} is not a parameter of {node} '
                                 f'(see docs/PARAMETERS.md)')
    for kind in SHARED:
        for key in getattr(cfg, kind):
            if key not in _shared_names(kind):
                raise UsageError(f'mission file {path}: {kind}.{key} is not a {kind} parameter '
                                 f'({", ".join(sorted(_shared_names(kind)))})')
    if len(cfg.schedule) > MAX_HOP_GOALS:
        raise UsageError(f'mission file {path}: schedule has {len(cfg.schedule)} goals, allowed at most {MAX_HOP_GOALS}')
    for k, item in enumerate(cfg.schedule):
        _check_schedule_item(k, item, path)
    if cfg.foxglove_port is not None:
        _check_bridge_port(f'mission file {path}: "foxglove_port" = {cfg.foxglove_port!r}', cfg.foxglove_port)
        if not cfg.foxglove:
            raise UsageError(f'mission file {path}: "foxglove_port" = {cfg.foxglove_port!r} needs "foxglove": true '
                             f'(it is the live view\'s port)')
        over_port = cfg.node_overrides.get(BRIDGE, {}).get('port')
        if over_port is not None and over_port != cfg.foxglove_port:
            raise UsageError(f'mission file {path}: "foxglove_port" = {cfg.foxglove_port!r} and '
                             f'node_overrides.{BRIDGE}.port = {over_port!r} differ (set the port once)')
    if cfg.passive and cfg.compare_passive:
        raise UsageError(f'mission file {path}: "passive" and "compare_passive" cannot both be true '
                         f'(compare_passive runs the passive rover after the active one)')
    _check_nodes_configurable(cfg, path)


def bridge_port(cfg: 'MissionConfig') -> int:
    """The live view's port: foxglove_port, else node_overrides.foxglove_bridge.port, else
    BridgeSettings.port (one default)."""
    from deprover_sim.nodes.foxglove_bridge import BridgeSettings
    if cfg.foxglove_port is not None:
        return int(cfg.foxglove_port)
    return int(cfg.node_overrides.get(BRIDGE, {}).get('port', BridgeSettings.port))


def check_bridge_address(cfg: 'MissionConfig', host: str, port: int) -> None:
    """UsageError naming the setting (port or host) when host:port cannot be bound; it binds as
    the relay does (SO_REUSEADDR: a port a closed viewer left in TIME_WAIT is free)."""
    import errno
    import socket
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except (OSError, UnicodeError) as err:
            why = getattr(err, 'strerror', None) or str(err)
            if isinstance(err, (socket.gaierror, UnicodeError)) or getattr(err, 'errno', None) == errno.EADDRNOTAVAIL:
                raise UsageError(f'node_overrides.{BRIDGE}.host = {host!r}: cannot serve there ({why}); '
                                 f'give an address of this machine (127.0.0.1, 0.0.0.0)') from None
            raise UsageError(f'--foxglove-port = {port}: cannot serve on {host} ({why}); '
                             f'choose another port in [1, 65535]') from None


def _check_bridge_port(where: str, port: int) -> None:
    """UsageError unless the live view's port is one BridgeSettings.port allows (its range, once)."""
    from deprover_control.params import ConfigError, from_values
    from deprover_sim.nodes.foxglove_bridge import BridgeSettings
    try:
        from_values(BridgeSettings, {'port': port})
    except ConfigError as err:
        raise UsageError(f'{where}: {err}') from None


SCHEDULE_KEYS = frozenset({'at_s', 'when', 'torque_nm'})


def _check_schedule_item(k: int, item, path) -> None:
    where = f'mission file {path}: schedule[{k}]'
    unknown = sorted(set(item) - SCHEDULE_KEYS) if isinstance(item, dict) else []
    if unknown:
        raise UsageError(f'{where}.{unknown[0]} is not a key of a schedule entry (allowed: {", ".join(sorted(SCHEDULE_KEYS))})')
    if not isinstance(item, dict) or (('at_s' in item) == ('when' in item)):
        raise UsageError(f'{where} = {item!r} must be a mapping with at_s: <sim time s> or when: settled, '
                         f'and optionally torque_nm')
    if 'when' in item and item['when'] != 'settled':
        raise UsageError(f'{where}.when = {item["when"]!r} is not one of: settled')
    for key, lo, hi, rng in (('at_s', 0.0, 1e6, '[0, 1e6] s'), ('torque_nm', 0.0, 0.1, '(0, 0.1] N m')):
        if key in item:
            v = item[key]
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
                raise UsageError(f'{where}.{key} = {v!r} is not a number (allowed range {rng})')
            if not (lo <= v <= hi if key == 'at_s' else lo < v <= hi):
                raise UsageError(f'{where}.{key} = {v!r} is outside the allowed range {rng}')


def _shared_names(kind: str) -> set[str]:
    from deprover_control.params import parameter_names as names
    from deprover_sim.system.graph import shared_class
    return names(shared_class(kind))


def _check_nodes_configurable(cfg: 'MissionConfig', path) -> None:
    """Each node's parameters build a valid configuration (UsageError names the first bad one)."""
    from deprover_control.params import ConfigError, from_values
    from deprover_sim.system.graph import config_classes
    for name in NODE_NAMES + (BRIDGE,):
        values = {**yaml_params(name), **with_shared(name, cfg.node_overrides.get(name), cfg.shared())}
        try:
            if name == 'thermal_controller':
                values = {**controller_thresholds_deg(cfg), **values}
            for cls in config_classes(name):
                from_values(cls, values)   # nested configs take their defaults here
        except (ConfigError, TypeError, ValueError) as err:
            raise UsageError(f'mission file {path}: {name}: {err}') from None


def controller_thresholds_deg(cfg: 'MissionConfig') -> dict[str, float]:
    """theta_th1_deg / theta_th2_deg of the plant's thermal model (its L_E, Q_R, surface, sun) at
    the controller's temperature limit, and the radiator model the thermostat uses (radiator_*):
    derived, not typed in."""
    from deprover_control.controller import ControllerConfig
    from deprover_control.motor_control import MotorModel
    from deprover_control.params import from_values
    from deprover_control.rover import RoverDescription
    from deprover_sim.plant_core import PlantParams
    from deprover_sim.thermal.model import radiator_model, thresholds
    plant = {**yaml_params('plant'), **with_shared('plant', cfg.node_overrides.get('plant'), cfg.shared())}
    ctl = {**yaml_params('thermal_controller'), **cfg.node_overrides.get('thermal_controller', {})}
    world = from_values(PlantParams, plant).plant_config(from_values(RoverDescription, plant),
                                                         from_values(MotorModel, plant))
    # on a rotating body: the hottest hour (local noon), the case the thresholds must hold in
    thermal = world.thermal if world.day is None else world.day.hottest(world.thermal)
    controller = from_values(ControllerConfig, ctl)
    th1, th2 = thresholds(thermal, controller.temp_max_k)
    m = radiator_model(thermal)
    out = {'radiator_sun_w': float(m.sun_w), 'radiator_sun_x': float(m.sun_x), 'radiator_sun_z': float(m.sun_z),
           'radiator_ground_w': float(m.ground_w), 'radiator_emission_w_per_k4': float(m.emission_w_per_k4)}
    if 0.0 < th1 < math.pi < th2 < 2.0 * math.pi:
        out.update({'theta_th1_deg': math.degrees(float(th1)), 'theta_th2_deg': math.degrees(float(th2))})
    elif controller.policy == 'paper' and 'theta_th1_deg' not in ctl:
        what = ('too hot at every attitude (the open face is above temp_max even facing space)' if th1 == 0.0
                else 'never too hot at any attitude')
        raise UsageError(f'the thermal design (L_E {thermal.radiator_side_m:g} m, Q_R {thermal.internal_heat_w:g} W) '
                         f'is {what}: the paper law has no thresholds for it; use node_overrides.thermal_controller.'
                         f'policy: thermostat, or set theta_th1_deg / theta_th2_deg')
    return out


class Stop(Exception):
    """The mission ends early: `code` is the exit status, `why` the reason."""

    def __init__(self, code: int, why: str) -> None:
        super().__init__(why)
        self.code, self.why = code, why


class Mission:
    def __init__(self, cfg: MissionConfig, out_dir: Path, printer=print) -> None:
        self.cfg = cfg
        self.out = Path(out_dir)
        self.bag = self.out / 'bag'
        self.say = printer
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, object] = {}
        self.interrupted = False
        self.failed_node: str | None = None
        self.salvaged: int | None = None          # messages salvaged from an unclosed bag (None: it was closed)
        self.domain_id: int | None = None            # the leased ROS domain (printed, in the summary)
        self.ticking_since = math.nan      # wall clock at /mission/start
        self.tick_wall_s: float | None = None   # wall time from the first tick to the sim-time limit
        self.tick_wall_source: str | None = None   # whose figure: 'plant' (its heartbeat) or 'orchestrator'
        self.goals_finished: int | None = None    # hop goals the controller had ended at the sim-time limit
        self.live_view_error: str | None = None      # the live view (foxglove_bridge) was lost: why
        self.port = bridge_port(cfg)                # the live view's port (if cfg.foxglove)

    # ---------------------------------------------------------------- processes
    def node_parameters(self) -> dict[str, dict]:
        """Every node's effective parameters: its YAML, the shared descriptions, the mission's
        overrides and what the orchestrator sets (written to params.yaml: the run's record)."""
        thresholds = controller_thresholds_deg(self.cfg)
        out = {}
        for name in self.cfg.node_names:
            over = {**yaml_params(name), **with_shared(name, self.cfg.node_overrides.get(name), self.cfg.shared())}
            if name == 'plant':
                # start ticking once the onboard nodes and the recorder are subscribed, so the
                # bag holds every tick from the first (the delay covers the recorder's
                # subscriptions to the onboard nodes' topics)
                over.setdefault('wait_for_peers', True)
                over.setdefault('wait_for_start', True)
                over.setdefault('extra_subscribers', 1)
                over.setdefault('start_delay_s', 1.5)
                over.setdefault('clock_mode', 'realtime' if self.cfg.realtime else 'lockstep')
                over.setdefault('max_sim_time_s', float(self.cfg.duration_s))
                if self.cfg.seed >= 0:
                    over['seed'] = int(self.cfg.seed)
            if name == 'thermal_controller':
                for key, value in thresholds.items():
                    over.setdefault(key, value)
            if self.cfg.passive and name in ('plant', 'thermal_controller'):
                over['passive'] = True          # one switch: no lid in the plant, no law onboard
            if name == 'bag_recorder':
                over['bag_path'] = str(self.bag)
                if self.cfg.record_scene:
                    over['record_scene'] = True
            if name == BRIDGE:
                over['port'] = self.port
            out[name] = over
        return out

    def _start(self, domain: int) -> None:
        (self.out / 'logs').mkdir(parents=True, exist_ok=True)
        params_file = self.out / 'params.yaml'
        params_file.write_text(yaml.safe_dump({name: {'ros__parameters': values}
                                               for name, values in self.node_parameters().items()}, sort_keys=True))
        groups = {'composed': 'composed'} if self.cfg.composed else {name: name for name in NODE_NAMES}
        if self.cfg.foxglove:          # its own process in either layout (not on the tick's executor)
            groups[BRIDGE] = BRIDGE
        for proc_name, exe in groups.items():
            self.logs[proc_name] = open(self.out / 'logs' / f'{proc_name}.log', 'w')
            self.procs[proc_name] = start_process(exe, domain, None, self.logs[proc_name], params_file)

    def stop_all(self) -> None:
        """SIGINT every process (recorder last), then SIGKILL what is left after 10 s."""
        order = [n for n in self.procs if n != 'bag_recorder'] + (['bag_recorder'] if 'bag_recorder' in self.procs else [])
        for name in order:
            p = self.procs.get(name)
            if p is None or p.poll() is not None:
                continue
            if name == 'bag_recorder':      # the recorder last, once the others are gone
                for other in order[:-1]:
                    q = self.procs.get(other)
                    if q is not None:
                        try:
                            q.wait(timeout=10)
                        except subprocess.TimeoutExpired:
                            pass
            try:
                os.killpg(p.pid, signal.SIGINT)
                os.killpg(p.pid, signal.SIGCONT)    # a stopped (hung) process resumes to close its files
            except ProcessLookupError:
                continue
        deadline = time.monotonic() + 10.0
        for name in order:
            p = self.procs.get(name)
            if p is None:
                continue
            try:
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                p.wait(timeout=5)
        for f in self.logs.values():
            f.close()

    def _bridge_host(self) -> str:
        """The address the live view listens on (BridgeSettings.host, or the mission's override)."""
        from deprover_sim.nodes.foxglove_bridge import BridgeSettings
        return str(self.cfg.node_overrides.get(BRIDGE, {}).get('host', BridgeSettings.host))

    @property
    def foxglove_url(self) -> str | None:
        return f'ws://{self._bridge_host()}:{self.port}' if self.cfg.foxglove else None

    def _check_port(self) -> None:
        """UsageError naming the setting when the live view cannot be served at its address."""
        check_bridge_address(self.cfg, self._bridge_host(), self.port)

    # ---------------------------------------------------------------- the run
    def run(self) -> tuple[int, dict | None]:
        from deprover_sim.mission.live import LiveLink
        from deprover_sim.system.domain import DomainLease
        if self.bag.exists():
            raise UsageError(f'{self.bag} exists: refusing to overwrite a recorded mission (choose another --out)')
        make_output_folder(self.out)
        if self.cfg.foxglove:
            self._check_port()
        lease = DomainLease()
        self.domain_id = lease.domain_id
        self.say(f'[mission] on ROS domain {lease.domain_id} (to look at it: source scripts/env.sh; '
                 f'ROS_DOMAIN_ID={lease.domain_id} ros2 topic list)')
        old_int = signal.signal(signal.SIGINT, self._on_sigint)
        old_term = signal.signal(signal.SIGTERM, self._on_sigint)
        code, why = 0, 'mission complete'
        wall0 = time.monotonic()
        link = None
        try:
            try:
                self._start(lease.domain_id)
            except (FileNotFoundError, PermissionError) as err:
                raise Stop(1, f'cannot start the nodes: {err}') from None
            link = LiveLink(lease.domain_id)
            self._wait_alive(link)
            self._scenario(link)
        except Stop as stop:
            code, why = stop.code, stop.why
            if link is not None and code not in (0, 130):
                link.command_safe()
        finally:
            wall = time.monotonic() - wall0
            if link is not None:
                sim_s = link.sim_time_s()
                link.close()
            else:
                sim_s = 0.0
            self.stop_all()
            lease.release()
            signal.signal(signal.SIGINT, old_int)
            signal.signal(signal.SIGTERM, old_term)
        self.say(f'[mission] {why}')
        summary = None
        if self.bag.exists() and not (self.bag / 'metadata.yaml').exists():
            self._salvage()
        if (self.bag / 'metadata.yaml').exists():
            from deprover_sim.mission.analysis import analyze, format_summary, plot, traverse_figures, traverse_plot
            from deprover_sim.recording.bag import BagError
            try:
                summary = analyze(self.bag)
            except BagError as err:
                self.say(f'[mission] no summary: {err}')
                return code or 1, None
            summary.update({'mission': self.cfg.name, 'exit_code': code, 'end_reason': why,
                            'failed_node': self.failed_node, 'wall_time_s': wall,
                            'bag_salvaged_messages': self.salvaged,
                            'real_time_factor': summary.get('sim_time_s', sim_s) / wall if wall > 0 else None,
                            'bag': str(self.bag), 'ros_domain_id': self.domain_id, 'live_sim_time_s': sim_s,
                            'tick_wall_s': self.tick_wall_s, 'tick_wall_source': self.tick_wall_source,
                            'hop_goals_finished': self.goals_finished,
                            'composed': self.cfg.composed,
                            'foxglove_url': self.foxglove_url,
                            'ticks_per_s': (summary.get('message_counts', {}).get('/imu', 0) / self.tick_wall_s
                                            if self.tick_wall_s else None)})
            if self.cfg.target_distance_m > 0 and not self.traverse:
                # judged at the sim-time limit from the bag (an early stop read x at a wall-clock moment)
                got = abs(summary['distance_travelled_m'])
                reached = got >= self.cfg.target_distance_m
                why = (f'{why}; target distance {self.cfg.target_distance_m:g} m '
                       f'{"reached" if reached else "not reached"} ({got:.3f} m)')
                summary.update({'target_distance_m': self.cfg.target_distance_m, 'target_distance_reached': reached,
                                'end_reason': why})
                self.say(f'[mission] {why}')
            if self.traverse:
                summary.update(traverse_figures(self.bag, summary, self.cfg.target_x_m, TARGET_TOLERANCE_M))
                code, why = self._traverse_verdict(code, why, summary)
                summary.update({'exit_code': code, 'end_reason': why})
                self.say(f'[mission] {why}')
            summary['plots'] = plot(self.bag, self.out / 'plots')
            from deprover_sim.mission.day_plot import day_plot, run_day
            if run_day(self.bag) is not None:
                summary['plots'].append(day_plot(self.bag, self.out / 'plots' / 'asteroid_day.png'))
            if self.traverse:
                summary['plots'].append(traverse_plot(self.bag, self.out / 'plots' / 'traverse.png',
                                                      self.cfg.target_x_m, TARGET_TOLERANCE_M))
            code = self._thermal_verdict(code, summary)
            code = self._live_view_verdict(code, summary)
            (self.out / 'summary.json').write_text(json.dumps(summary, indent=2, default=float))
            if self.cfg.compare_passive and not self.cfg.passive:
                if code == 0:
                    code = self._compare_passive(code, summary)
                    (self.out / 'summary.json').write_text(json.dumps(summary, indent=2, default=float))
                else:
                    self.say(f"[mission] the active run {'was interrupted' if code == 130 else 'failed'}: "
                             'no passive comparison')
            if self.cfg.passive or self.cfg.compare_passive:
                self.say(f"[mission] summary of the {'passive' if self.cfg.passive else 'active'} rover:")
            self.say(format_summary(summary))
            self.say(f'[mission] bag {self.bag}, plots {self.out / "plots"}, summary {self.out / "summary.json"}')
            if code != 0:          # the verdict last, where a reader of the console looks
                self.say(f"[mission] FAILED (exit {code}): {summary['end_reason']}")
        return code, summary

    def _live_view_verdict(self, code: int, summary: dict) -> int:
        """A live view asked for and lost fails the mission (exit 1, named in end_reason)."""
        summary['live_view_error'] = self.live_view_error
        if self.live_view_error is None:
            return code
        summary['end_reason'] = f"{summary['end_reason']}; the live view was lost: {self.live_view_error}"
        summary['exit_code'] = code or 1
        return code or 1

    def _thermal_verdict(self, code: int, summary: dict) -> int:
        """An active rover that left its temperature range, or a thermal hop that failed (no
        lift-off, landed open), fails the mission (exit 1, the reason in end_reason); the passive
        rover is expected to overheat (that is the comparison)."""
        if self.cfg.passive:
            return code
        why = []
        if summary.get('time_above_max_s', 0) > 0 or summary.get('time_below_min_s', 0) > 0:
            why.append(f"temperature left the range ({summary['temperature_min_c']:.1f} .. "
                       f"{summary['temperature_max_c']:.1f} degC: {summary['time_above_max_s']:.0f} s above, "
                       f"{summary['time_below_min_s']:.0f} s below)")
        for h in summary.get('hops', []):
            if h.get('thermal') and (not h.get('lifted_off') or h.get('landed_closed') is False):
                why.append(f"thermal hop {h['hop']} failed ({'no lift-off' if not h.get('lifted_off') else 'landed open'})")
        if not why:
            return code
        summary['end_reason'] = f"{summary['end_reason']}; " + '; '.join(why)
        summary['exit_code'] = code or 1
        self.say(f"[mission] {'; '.join(why)}")
        return code or 1

    def _compare_passive(self, code: int, summary: dict) -> int:
        """The same scenario with the passive rover (into <out>/passive): its temperature figures
        under summary['passive'] and the side-by-side plot. A failed passive run fails the mission."""
        from dataclasses import replace

        from deprover_sim.mission.comparison import compare_plot, passive_figures
        if self.interrupted:
            return code
        self.say('[mission] the same scenario with the passive rover (radiator always exposed, no law)')
        cfg = replace(self.cfg, passive=True, compare_passive=False)
        try:
            p_code, p_summary = Mission(cfg, self.out / 'passive', printer=self.say).run()
        except (UsageError, OSError) as err:
            p_code, p_summary = 1, None
            self.say(f'[mission] the passive run could not run: {err}')
        if p_code == 130:                     # Ctrl-C during the passive run: the mission was interrupted
            summary['end_reason'] = f"{summary['end_reason']}; the passive run was interrupted"
            summary['exit_code'] = 130
            if p_summary is not None:
                summary['passive'] = passive_figures(p_summary)
            return 130
        if p_summary is None:
            summary['passive'] = None
            summary['end_reason'] = f"{summary['end_reason']}; the passive run recorded nothing (exit {p_code})"
            summary['exit_code'] = code or 1
            return code or 1
        summary['passive'] = passive_figures(p_summary)
        try:
            summary['plots'].append(compare_plot(self.bag, self.out / 'passive' / 'bag',
                                                 self.out / 'plots' / 'thermal_compare.png'))
        except Exception as err:  # noqa: BLE001  (a plot must not lose the summaries)
            self.say(f'[mission] no side-by-side plot: {type(err).__name__}: {err}')
        if p_code != 0:
            summary['end_reason'] = f"{summary['end_reason']}; the passive run failed: {p_summary.get('end_reason')}"
            code = code or 1
            summary['exit_code'] = code
        return code

    def _salvage(self) -> None:
        """The recorder died before closing the bag: keep what its flushed chunks hold."""
        from deprover_sim.recording.bag import BagError
        from deprover_sim.recording.salvage import salvage
        try:
            _, n = salvage(self.bag)
            self.salvaged = n
            self.say(f'[mission] the bag was not closed (recorder died): salvaged {n} messages of its flushed '
                     f'chunks into {self.bag} (the original kept as {self.bag.name}.unclosed)')
        except (BagError, OSError) as err:
            self.say(f'[mission] the bag was not closed and could not be salvaged: {err}')

    def _on_sigint(self, signum, frame) -> None:
        self.interrupted = True

    def _check_nodes(self, link, startup: bool = False) -> None:
        """Ctrl-C, a dead process, or (once running) a silent heartbeat ends the mission. The
        live view is a ground tool: its loss is noted (the mission ends non-zero, naming it)
        but does not stop the flight."""
        if self.interrupted:
            raise Stop(130, 'interrupted (Ctrl-C) during startup' if startup
                       else 'interrupted (Ctrl-C): stopping every node')
        for name, p in self.procs.items():
            if p.poll() is not None:
                if name == BRIDGE and not startup:
                    self._live_view_lost(f'foxglove_bridge exited (code {p.returncode}); see {self.out}/logs/{name}.log')
                    continue
                self.failed_node = name
                if startup:
                    raise Stop(1, f'node {name} exited during startup (code {p.returncode}); '
                                  f'see {self.out}/logs/{name}.log')
                safe = '' if name == 'composed' else '; commanded SAFE'   # (the controller died with it)
                raise Stop(1, f'node {name} died (exit code {p.returncode}){safe}')
        if startup:
            return
        stale = link.stale_heartbeats(self.cfg.heartbeat_timeout_s, self.cfg.node_names)
        if BRIDGE in stale:
            self._live_view_lost(f'foxglove_bridge stopped its heartbeat (> {self.cfg.heartbeat_timeout_s} s)')
            stale.remove(BRIDGE)
        if stale:
            self.failed_node = stale[0]
            raise Stop(1, f'node {stale[0]} stopped its heartbeat (> {self.cfg.heartbeat_timeout_s} s); commanded SAFE')

    def _live_view_lost(self, why: str) -> None:
        if self.live_view_error is None:
            self.live_view_error = why
            self.say(f'[mission] the live view is lost: {why} (the mission goes on; it will end with exit 1)')

    def _wait_alive(self, link) -> None:
        deadline = time.monotonic() + self.cfg.startup_timeout_s
        while True:
            link.spin(0.05)
            self._check_nodes(link, startup=True)
            missing = link.missing(self.cfg.node_names)
            if not missing:
                self.say(f'[mission] all {len(self.cfg.node_names)} nodes alive: heartbeats, action server, '
                         f'matched topics')
                if self.cfg.foxglove:
                    self.say(f'[mission] Foxglove live view: {self.foxglove_url} (Open connection > Foxglove '
                             f'WebSocket; layout docs/foxglove/deprover-layout.json)')
                return
            if time.monotonic() > deadline:
                self.failed_node = missing[0]
                raise Stop(1, f'startup: not alive after {self.cfg.startup_timeout_s} s: {", ".join(missing)}')

    @property
    def traverse(self) -> bool:
        """A traverse: hop (each when settled) until within TARGET_TOLERANCE_M of target_x_m."""
        return math.isfinite(self.cfg.target_x_m)

    def goals(self) -> list:
        """The scheduled Hop goals: each at a sim time or when settled (from `schedule`, else
        `hops` goals, each when settled), all queued before the first tick."""
        from deprover_control.enums import HopMode, HopStart
        from deprover_msgs.action import Hop
        if self.traverse:      # the controller plans each from the face and its estimate
            return [Hop.Goal(mode=int(HopMode.TRAVERSE), torque_nm=0.0, start=int(HopStart.WHEN_SETTLED),
                             target_x_m=float(self.cfg.target_x_m)) for _ in range(self.cfg.max_hops)]
        items = self.cfg.schedule or [{'when': 'settled'}] * self.cfg.hops
        out = []
        for item in items:
            torque = float(item.get('torque_nm', self.cfg.hop_torque_nm))
            if 'at_s' in item:
                out.append(Hop.Goal(mode=int(HopMode.TORQUE), torque_nm=torque, start=int(HopStart.AT_TIME),
                                    start_time_s=float(item['at_s'])))
            else:
                out.append(Hop.Goal(mode=int(HopMode.TORQUE), torque_nm=torque, start=int(HopStart.WHEN_SETTLED)))
        return out

    def _scenario(self, link) -> None:
        cfg = self.cfg
        goals = self.goals()
        ok, why = link.queue_hops(goals, cfg.name)
        if not ok:
            raise Stop(1, f'scheduling: {why}')
        if self.traverse:
            self.say(f'[mission] traverse to x = {cfg.target_x_m:+.3f} m: {len(goals)} goal(s) queued, each when '
                     f'settled (up to max_hops; once at the target the rest end at once)')
        else:
            self.say(f'[mission] {len(goals)} hop goal(s) queued' + (': ' if goals else '') + ', '.join(
                f'at {g.start_time_s:g} s' if g.start == HopStart.AT_TIME else 'when settled' for g in goals))
        link.start()
        self.ticking_since = time.monotonic()
        done, failures, last_print, t_last = 0, [], 0.0, time.monotonic()
        while done < len(goals):
            link.spin(0.05)
            self._check_nodes(link)
            self._check_faults(link)
            for k in range(done, link.hops_done()):
                res = link.hop_result(k)
                # (the controller's figures: lift-off to touchdown as its ticks saw them; the
                # summary's are the truth's, to the truth sample)
                self.say(f'[mission] hop {k + 1} done: success {res.success}, flight {res.flight_time_s:.2f} s '
                         f'(onboard estimate), {res.reason}')
                if not res.success:
                    failures.append(f'hop {k + 1}: {res.reason}')
                done, t_last = k + 1, time.monotonic()
                if self.traverse:
                    self.say(f'[mission] traverse: onboard estimate x = {res.landing_x_m:+.3f} m after goal {done} '
                             f'(target {cfg.target_x_m:+.3f} m)')
            if done < len(goals):
                self._sim_limit(link, len(goals))
            if time.monotonic() - last_print > 2.0:
                last_print = time.monotonic()
                self.say(f'[mission] t = {link.sim_time_s():7.1f} s  hops {done}/{len(goals)}  '
                         f'T = {link.temperature_c():6.2f} degC  state {link.state_name()}')
            if time.monotonic() - t_last > cfg.hop_timeout_s:
                raise Stop(1, f'hop {done + 1}: no result within {cfg.hop_timeout_s} s of wall time')
        # the run ends at the sim-time limit, a defined tick: the bag is a function of the scenario
        while not link.sim_ended():
            link.spin(0.05)
            self._check_nodes(link)
            self._check_faults(link)
        ended = time.monotonic()
        self.goals_finished = done
        link.spin(END_QUIET_S)                 # the last tick's messages reach the recorder
        self.tick_wall_s = self._tick_wall_s(link, ended)
        self._end(failures, f'mission complete: {len(goals)} hops, {cfg.duration_s:g} s of sim time')

    def _traverse_verdict(self, code: int, why: str, summary: dict) -> tuple[int, str]:
        """A traverse succeeds when the true final position (the bag's, at the sim-time limit:
        the same on every rerun) is within TARGET_TOLERANCE_M of the target."""
        target, final, hops = self.cfg.target_x_m, summary['final_x_m'], len(summary.get('hops', []))
        if summary['reached_target']:
            return code, f'{why}; target x = {target:g} m reached after {hops} hops (x = {final:+.3f} m)'
        return code or 1, f'{why}; target x = {target:g} m not reached in {hops} hops (x = {final:+.3f} m)'

    @staticmethod
    def _end(failures: list[str], why: str) -> None:
        """A mission with a failed hop is a failure (exit 1), whatever else went well."""
        if failures:
            raise Stop(1, f'{why}, but {len(failures)} failed: ' + '; '.join(failures))
        raise Stop(0, why)

    def _check_faults(self, link) -> None:
        """A lockstep timeout fails the mission, naming the node that did not publish; a stalled
        hinge names the node that stands for the hinge's hardware (the encoder's publisher)."""
        if link.faults:
            from deprover_sim import icd
            ev = link.faults[0]
            topic = icd.BY_NAME.get(ev.subject)
            node = topic.publisher if topic is not None else ev.source
            self.failed_node = node
            if ev.code == EventCode.HINGE_STALL:
                raise Stop(1, f'hinge stalled: the hinge ({node}\'s hardware) does not move under the push (reported '
                              f'by {ev.source}, which went SAFE: {ev.text})')
            raise Stop(1, f'lockstep timeout: {node} did not publish {ev.subject} in time '
                          f'(reported by {ev.source}: {ev.text}); commanded SAFE')

    def _tick_wall_s(self, link, ended: float) -> float:
        """Wall time from the first tick to the sim-time limit: the plant's own figure (its final
        heartbeat; `tick_wall_source` 'plant'), else from /mission/start to `ended`, when the
        end was seen (that one holds the start gate's wait too; 'orchestrator')."""
        deadline = time.monotonic() + 1.0      # the final beat follows the SIMULATION_END event at once
        while link.plant_ticking_wall_s() is None and time.monotonic() < deadline:
            link.spin(0.02)
        figure = link.plant_ticking_wall_s()
        self.tick_wall_source = 'plant' if figure is not None else 'orchestrator'
        return figure if figure is not None else ended - self.ticking_since

    def _sim_limit(self, link, total: int) -> None:
        """At the sim-time limit with goals open: a result the controller sent at one of the last
        ticks may still be on its way (the action's result and the plant's SIMULATION_END event
        travel on different channels); collect those, then fail for the goals still open."""
        if link.sim_ended():
            ended = time.monotonic()
            deadline = ended + RESULT_GRACE_S
            while link.hops_done() < total and time.monotonic() < deadline:
                link.spin(0.02)
            if link.hops_done() == total:
                return                          # every goal done before the end: the loop reports them
            self.tick_wall_s = self._tick_wall_s(link, ended)
            self.goals_finished = link.hops_done()
            raise Stop(1, f'sim time limit {self.cfg.duration_s:g} s reached with {link.hops_done()} of {total} '
                          f'hops done')


def make_output_folder(out: Path) -> None:
    """The run's output folder, created (UsageError naming --out if it cannot be)."""
    if out.exists() and not out.is_dir():
        raise UsageError(f'--out {out}: is a file, not a folder (choose another --out)')
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UsageError(f'--out {out}: cannot create the folder ({err.strerror})') from None


def run(config: Path | None, out: Path | None, hops: int | None, duration: float | None, realtime: bool,
        composed: bool = False, target_x: float | None = None, max_hops: int | None = None,
        seed: int | None = None, foxglove: bool = False, foxglove_port: int | None = None,
        record_scene: bool = False) -> int:
    """`deprover mission`: returns the exit status. A traverse (--target-x) without --config
    runs the traverse scenario (config/traverse.yaml), not the thermal mission."""
    if config is None and target_x is not None:
        config = default_mission_file('traverse.yaml')
    cfg = load_mission(config)
    if hops is not None:
        if not 0 <= hops <= MAX_HOP_GOALS:
            raise UsageError(f'--hops = {hops} is outside the allowed range [0, {MAX_HOP_GOALS}] (0: none commanded)')
        cfg.hops = hops
    if duration is not None:
        if not (math.isfinite(duration) and 0 < duration <= 1e6):
            raise UsageError(f'--duration = {duration!r} s is outside the allowed range (0, 1e6]')
        cfg.duration_s = duration
    if target_x is not None:
        if not (math.isfinite(target_x) and abs(target_x) <= 1e4):
            raise UsageError(f'--target-x = {target_x!r} m is outside the allowed range [-1e4, 1e4]')
        cfg.target_x_m = float(target_x)
    if max_hops is not None:
        if target_x is None and not math.isfinite(cfg.target_x_m):
            raise UsageError('--max-hops = {} needs --target-x (it is the budget of a traverse)'.format(max_hops))
        if not 1 <= max_hops <= MAX_HOP_GOALS:
            raise UsageError(f'--max-hops = {max_hops} is outside the allowed range [1, {MAX_HOP_GOALS}]')
        cfg.max_hops = max_hops
    if seed is not None:
        if not 0 <= seed < 2 ** 31:
            raise UsageError(f'--seed = {seed} is outside the allowed range [0, 2^31)')
        cfg.seed = seed
    for k, item in enumerate(cfg.schedule):
        if 'at_s' in item and item['at_s'] >= cfg.duration_s:
            src = '--duration' if duration is not None else f'mission file {config}: duration_s'
            raise UsageError(f'schedule[{k}].at_s = {item["at_s"]!r} s is not before the mission\'s end ({src} = '
                             f'{cfg.duration_s:g} s): the goal would never start')
    if math.isfinite(cfg.target_x_m):
        cfg.target_distance_m = 0.0          # a traverse runs to its sim-time limit and judges the end
        if duration is None:
            cfg.duration_s = max(cfg.duration_s, cfg.max_hops * TRAVERSE_S_PER_HOP)
    if foxglove_port is not None:
        _check_bridge_port(f'--foxglove-port = {foxglove_port}', foxglove_port)
        if not (foxglove or cfg.foxglove):
            raise UsageError(f'--foxglove-port = {foxglove_port} needs --foxglove (it is the live view\'s port)')
        cfg.foxglove_port = foxglove_port            # the flag wins over the file's settings
        cfg.node_overrides.get(BRIDGE, {}).pop('port', None)
    cfg.realtime = cfg.realtime or realtime
    cfg.composed = cfg.composed or composed
    cfg.foxglove = cfg.foxglove or foxglove
    cfg.record_scene = cfg.record_scene or record_scene
    out = Path(out) if out else Path(os.environ.get('DEPROVER_ROOT', '.')) / 'out' / time.strftime('mission-%Y%m%d-%H%M%S')
    hops = cfg.max_hops if math.isfinite(cfg.target_x_m) else len(cfg.schedule) if cfg.schedule else cfg.hops
    mission = Mission(cfg, out, printer=lambda s: print(s, flush=True))
    if cfg.foxglove:
        mission._check_port()                # a live view that cannot be served: named, nothing made
    make_output_folder(out)                  # a bad --out is named before anything is printed
    if math.isfinite(cfg.target_x_m):
        print(f'[mission] traverse to x = {cfg.target_x_m:g} m (within {TARGET_TOLERANCE_M:g} m), at most '
              f'{cfg.max_hops} hops' + (f', seed {cfg.seed}' if cfg.seed >= 0 else ''), flush=True)
    print(f'[mission] {cfg.name}: {hops} hops (default torque {cfg.hop_torque_nm:g} N m), up to {cfg.duration_s:g} s '
          f'of sim time, {"real time" if cfg.realtime else "lockstep"}{", composed" if cfg.composed else ""}; output {out}',
          flush=True)
    code, _ = mission.run()
    return code


if __name__ == '__main__':
    sys.exit(run(None, None, None, None, False))

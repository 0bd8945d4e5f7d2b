"""Workspace issue: interfaces round-trip, `ros2 run` resolution, idempotent setup, clear errors."""
from __future__ import annotations

import os
import random
import shutil
import subprocess
import threading
from pathlib import Path

import numpy as np
import pytest
from rclpy.action import ActionClient, ActionServer

import deprover_msgs.action as dm_action
import deprover_msgs.msg as dm_msg
import deprover_msgs.srv as dm_srv

REPO = Path(__file__).resolve().parents[1]
MSG_DIR = REPO / 'ros2_ws' / 'src' / 'deprover_msgs' / 'msg'
MSG_TYPES = sorted(p.stem for p in MSG_DIR.glob('*.msg'))

_INT_RANGES = {'uint8': (0, 255), 'int8': (-128, 127), 'uint16': (0, 65535), 'int16': (-32768, 32767),
               'uint32': (0, 2**32 - 1), 'int32': (-2**31, 2**31 - 1), 'uint64': (0, 2**63),
               'int64': (-2**62, 2**62), 'octet': (0, 255), 'byte': (0, 255)}


def _random_value(type_name: str, rng: random.Random, current):
    """A non-default value for one field type as rosidl_generator_py spells it."""
    if type_name.startswith('sequence<') or type_name.endswith(']'):
        inner = type_name[len('sequence<'):-1] if type_name.startswith('sequence<') else type_name.split('[')[0]
        n = len(current) if type_name.endswith(']') and not type_name.startswith('sequence') else 3
        values = [_random_value(inner, rng, None) for _ in range(n)]
        if isinstance(current, np.ndarray):
            return np.array(values, dtype=current.dtype)
        return values
    if type_name in ('double', 'float'):
        return rng.uniform(-1e3, 1e3)
    if type_name == 'boolean':
        return rng.random() < 0.5
    if type_name == 'string':
        return f'text-{rng.randint(0, 10**6)}'
    if type_name in _INT_RANGES:
        lo, hi = _INT_RANGES[type_name]
        return rng.randint(lo, hi)
    pkg, name = type_name.split('/')
    module = __import__(f'{pkg}.msg', fromlist=[name])
    return _filled(getattr(module, name)(), rng)


def _filled(msg, rng: random.Random):
    """`msg` with every field set to a random non-default value."""
    for field, type_name in msg.get_fields_and_field_types().items():
        setattr(msg, field, _random_value(type_name, rng, getattr(msg, field)))
    return msg


@pytest.mark.parametrize('type_name', MSG_TYPES)
def test_custom_message_round_trips_through_real_pub_sub(ros, type_name):
    msg_type = getattr(dm_msg, type_name)
    sent = _filled(msg_type(), random.Random(type_name))
    node = ros.node('round_trip')
    pub = node.create_publisher(msg_type, f'/test/{type_name}', 10)
    got = []
    sub = node.create_subscription(msg_type, f'/test/{type_name}', got.append, 10)
    ros.wait_for_matching(pub)
    ros.wait_for_matching(sub)
    pub.publish(sent)
    ros.spin_until(lambda: got, what=f'a {type_name} message')
    assert got[0] == sent


def test_command_service_round_trips_with_fprime_status(ros):
    node = ros.node('cmd_server')
    seen = []

    def handle(request, response):
        seen.append((request.opcode, list(request.args)))
        response.status = dm_srv.Command.Response.VALIDATION_ERROR
        response.message = 'args[0] = nan is outside [-pi, pi]'
        return response

    node.create_service(dm_srv.Command, '/test/command', handle)
    client = node.create_client(dm_srv.Command, '/test/command')
    ros.spin_until(lambda: client.service_is_ready(), what='command service')
    req = dm_srv.Command.Request(opcode=dm_srv.Command.Request.SET_THRESHOLDS, args=[0.5, 2.5])
    future = client.call_async(req)
    ros.spin_until(future.done, what='command response')
    assert seen == [(3, [0.5, 2.5])]
    assert future.result().status == dm_srv.Command.Response.VALIDATION_ERROR
    assert 'outside' in future.result().message


def test_hop_action_round_trips_goal_feedback_result(ros):
    node = ros.node('hop_server')

    def execute(goal_handle):
        feedback = dm_action.Hop.Feedback(controller_state=dm_msg.ControllerState.HOP,
                                          time_since_liftoff_s=0.25, attitude_rad=0.1)
        goal_handle.publish_feedback(feedback)
        goal_handle.succeed()
        return dm_action.Hop.Result(success=True, flight_time_s=123.5, liftoff_speed_mps=0.02,
                                    landing_x_m=1.5, landing_z_m=0.0, reason='landed closed')

    ActionServer(node, dm_action.Hop, '/test/hop', execute)
    client = ActionClient(node, dm_action.Hop, '/test/hop')
    ros.spin_until(client.server_is_ready, what='hop action server')
    feedbacks = []
    goal = dm_action.Hop.Goal(mode=dm_action.Hop.Goal.MODE_TORQUE, torque_nm=1e-3)
    send = client.send_goal_async(goal, feedback_callback=lambda fb: feedbacks.append(fb.feedback))
    ros.spin_until(send.done, what='goal acceptance')
    assert send.result().accepted
    result_future = send.result().get_result_async()
    ros.spin_until(result_future.done, what='hop result')
    result = result_future.result().result
    assert result.success and result.flight_time_s == 123.5 and result.reason == 'landed closed'
    ros.spin_until(lambda: feedbacks, what='feedback')
    assert feedbacks[0].time_since_liftoff_s == 0.25


# ------------------------------------------------------------------------------- ros2 command
def _ros2(*args: str, env: dict[str, str] | None = None, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run(['ros2', *args], capture_output=True, text=True, timeout=timeout,
                          env=env or dict(os.environ))


def test_ros2_run_resolves_a_real_installed_executable():
    out = _ros2('run', 'deprover_sim', 'deprover', '--help')
    assert out.returncode == 0, out.stderr
    assert 'mission' in out.stdout


def test_ros2_run_unknown_package_fails_clearly():
    out = _ros2('run', 'no_such_pkg', 'deprover')
    assert out.returncode == 1
    assert "Package 'no_such_pkg' not found" in out.stderr


def test_ros2_run_unknown_executable_fails_clearly():
    out = _ros2('run', 'deprover_sim', 'no_such_exe')
    assert out.returncode == 1
    assert "no executable 'no_such_exe'" in out.stderr


def test_ros2_pkg_executables_lists_in_ros2cli_format():
    out = _ros2('pkg', 'executables', 'deprover_sim')
    assert out.returncode == 0, out.stderr
    lines = out.stdout.split('\n')[:-1]
    assert 'deprover_sim deprover' in lines
    assert all(line.split(' ')[0] == 'deprover_sim' and len(line.split(' ')) == 2 for line in lines)
    installed = sorted(p.name for p in (REPO / 'ros2_ws/install/deprover_sim/lib/deprover_sim').iterdir())
    assert [line.split(' ')[1] for line in lines] == installed


def test_ros2_other_verbs_say_they_need_real_ros2cli():
    out = _ros2('bag', 'record', '-a')
    assert out.returncode == 2
    assert 'needs the real ros2cli' in out.stderr


def test_ros2_topic_list_and_echo_see_a_live_publisher(ros):
    node = ros.node('talker')
    pub = node.create_publisher(dm_msg.Event, '/test/events', 10)
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id))
    stop = threading.Event()

    def publish_until_stopped():
        n = 0
        while not stop.is_set():
            pub.publish(dm_msg.Event(id=7, severity=dm_msg.Event.WARNING_HI, source='talker', text=f'n={n}'))
            n += 1
            stop.wait(0.05)

    thread = threading.Thread(target=publish_until_stopped, daemon=True)
    thread.start()
    try:
        # discovery of a new participant takes one announcement round; 2 s was missed once with
        # both cores busy (two simulations beside the suite): the listing spins 5 s
        listing = _ros2('topic', 'list', '-t', '--spin-time', '5', env=env)
        echo = _ros2('topic', 'echo', '/test/events', '--once', '--timeout', '20', env=env)
    finally:
        stop.set()
        thread.join()
    assert '/test/events [deprover_msgs/msg/Event]' in listing.stdout.splitlines()
    assert echo.returncode == 0, echo.stderr
    assert 'severity: 4' in echo.stdout and 'source: talker' in echo.stdout and '---' in echo.stdout


# ------------------------------------------------------------------------------------ setup
def _setup(*args: str, env: dict[str, str] | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(['bash', str(REPO / 'scripts/setup.sh'), *args], capture_output=True,
                          text=True, timeout=timeout, env=env or dict(os.environ))


def test_setup_is_idempotent_second_run_does_nothing():
    first = _setup()
    assert first.returncode == 0, first.stderr
    second = _setup()
    assert second.returncode == 0, second.stderr
    assert 'installing' not in second.stdout and 'colcon build' not in second.stdout
    assert second.stdout.strip().splitlines() == [line for line in second.stdout.strip().splitlines()
                                                  if line.startswith('[setup] ready')]
    check = _setup('--check')
    assert check.returncode == 0 and check.stdout.strip() == 'up to date'


def _copy_workspace(tmp_path: Path) -> Path:
    ws = tmp_path / 'ws'
    shutil.copytree(REPO / 'ros2_ws' / 'src', ws / 'src', ignore=shutil.ignore_patterns('__pycache__'))
    (ws / 'build').mkdir()
    shutil.copy(REPO / 'ros2_ws/build/.deprover-build.sha256', ws / 'build')
    (ws / 'install').mkdir()
    (ws / 'install/setup.bash').write_text('')
    return ws


@pytest.mark.parametrize('changed', ['deprover_msgs/msg/Event.msg', 'deprover_sim/package.xml'])
def test_setup_sees_that_an_interface_or_package_xml_change_needs_a_rebuild(tmp_path, changed):
    ws = _copy_workspace(tmp_path)
    env = dict(os.environ, DEPROVER_WS=str(ws))
    assert _setup('--check', env=env).returncode == 0
    path = ws / 'src' / changed
    path.write_text(path.read_text() + ('\n# changed\n' if path.suffix == '.msg' else '\n<!-- changed -->\n'))
    check = _setup('--check', env=env)
    assert check.returncode == 1
    assert 'stale: build' in check.stdout


def test_setup_names_a_broken_msg_file_and_line(tmp_path):
    ws = _copy_workspace(tmp_path)
    (ws / 'build/.deprover-build.sha256').unlink()
    msg = ws / 'src/deprover_msgs/msg/MotorPwm.msg'
    lines = msg.read_text().splitlines()
    lines[2] = 'float64 duty this-is-not-a-default'
    msg.write_text('\n'.join(lines) + '\n')
    out = _setup(env=dict(os.environ, DEPROVER_WS=str(ws)))
    assert out.returncode != 0
    assert f'{msg}:3:' in out.stderr


def _path_without(tmp_path: Path, *missing: str) -> str:
    """A PATH dir with links to every tool setup.sh uses, except `missing`."""
    bindir = tmp_path / 'bin'
    bindir.mkdir()
    for tool in ('bash', 'python3', 'python3.11', 'cmake', 'g++', 'make', 'sha256sum', 'sort', 'cut',
                 'cat', 'grep', 'sed', 'find', 'mktemp', 'tail', 'head', 'dirname', 'rm', 'env'):
        found = shutil.which(tool, path=os.environ['PATH'].replace(str(REPO / '.venv/bin') + ':', ''))
        if found and tool not in missing:
            (bindir / tool).symlink_to(found)
    return str(bindir)


@pytest.mark.parametrize('missing', ['cmake', 'g++'])
def test_setup_stops_naming_a_missing_build_tool(tmp_path, missing):
    env = dict(os.environ, PATH=_path_without(tmp_path, missing))
    out = subprocess.run([str(tmp_path / 'bin/bash'), str(REPO / 'scripts/setup.sh')], capture_output=True,
                         text=True, timeout=60, env=env)
    assert out.returncode == 1
    assert f'missing build tool: {missing} (apt-get install {missing})' in out.stderr


def test_setup_stops_naming_an_unreachable_package_index(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith('PIP_') and k != 'VIRTUAL_ENV'}
    env.update(PIP_CONFIG_FILE=os.devnull, PIP_INDEX_URL='http://127.0.0.1:9/simple/',
               PIP_RETRIES='0', PIP_TIMEOUT='2', DEPROVER_VENV=str(tmp_path / 'venv'),
               PATH=os.environ['PATH'].replace(str(REPO / '.venv/bin') + ':', ''))
    out = _setup(env=env, timeout=180)
    assert out.returncode == 1
    assert 'package index is unreachable' in out.stderr
    assert not (tmp_path / 'venv/.deprover-requirements.sha256').exists()


def test_the_orchestrator_finds_node_executables_through_the_ament_index_not_the_shim():
    from deprover_sim.system.graph import NODES, executable
    for name, (pkg, exe) in NODES.items():
        path = executable(name)
        assert path == REPO / 'ros2_ws' / 'install' / pkg / 'lib' / pkg / exe
        assert 'scripts/bin' not in str(path)


HEARTBEAT_NODE = '''
from deprover_control.nodes.common import Health, run_node
from rclpy.node import Node

class Beating(Node):
    def __init__(self):
        super().__init__('beating')
        self.health = Health(self, period_s=0.1)      # a steady (wall-clock) timer

raise SystemExit(run_node(Beating))
'''


def test_the_executor_every_process_spins_fires_steady_timers_to_other_processes(ros):
    # EventsExecutor spun without a timeout fires no timer and takes nothing from other
    # processes (nodes.common.make_executor): a node process must beat here within seconds
    import sys
    import time
    from diagnostic_msgs.msg import DiagnosticArray
    from deprover_control.nodes.common import COMMAND_QOS
    beats = []
    ros.node('listener').create_subscription(DiagnosticArray, '/diagnostics', beats.append, COMMAND_QOS)
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros.domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.Popen([sys.executable, '-c', HEARTBEAT_NODE], env=env, start_new_session=True)
    try:
        ros.spin_until(lambda: len(beats) >= 3, 30, 'three heartbeats from the node process')
    finally:
        proc.send_signal(2)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:      # a hung executor ignores Ctrl-C: no orphan left
            os.killpg(proc.pid, 9)
            proc.wait(timeout=10)
    assert proc.returncode == 0

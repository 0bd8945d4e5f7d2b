"""Real-time factor of the four-node lockstep graph, and the bare 4-node ring round trip."""
from __future__ import annotations

import math
import os
import signal
import statistics
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from deprover_sim.system.domain import DomainLease
from deprover_sim.icd import GRAPH_NODES
from deprover_sim.system.graph import make_node, start_process


class _World:
    def __init__(self, executor: str = 'single') -> None:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.lease = DomainLease()
        self.context = Context()
        rclpy.init(args=[], context=self.context, domain_id=self.lease.domain_id)
        if executor == 'events':
            from rclpy.experimental import EventsExecutor
            self.executor = EventsExecutor(context=self.context)
        else:
            self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes: list[Node] = []

    def add(self, node: Node) -> Node:
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def spin_for(self, seconds: float, until=None) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end and not (until and until()):
            self.executor.spin_once(timeout_sec=0.01)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=2.0)
        for n in self.nodes:
            n.destroy_node()
        self.context.try_shutdown()
        self.lease.release()


def ring_roundtrips_per_s(seconds: float = 3.0, executor: str = 'events') -> float:
    """Four nodes in one process pass a std_msgs/Header around a ring (reliable, one message in
    flight, the issue's ceiling) on one executor; full round trips per second."""
    from std_msgs.msg import Header
    from deprover_control.nodes.common import COMMAND_QOS
    w = _World(executor)
    try:
        pubs, count = [], [0]
        nodes = [w.add(Node(f'ring_{i}', context=w.context)) for i in range(4)]
        for i, n in enumerate(nodes):
            pubs.append(n.create_publisher(Header, f'/ring/n{(i + 1) % 4}', COMMAND_QOS))
        for i, n in enumerate(nodes):
            def relay(msg, i=i):
                if i == 0:
                    count[0] += 1
                pubs[i].publish(msg)
            n.create_subscription(Header, f'/ring/n{i}', relay, COMMAND_QOS)
        w.spin_for(10.0, until=lambda: all(p.get_subscription_count() >= 1 for p in pubs))
        pubs[3].publish(Header(frame_id='ring'))
        w.spin_for(0.5)
        c0, t0 = count[0], time.monotonic()
        w.spin_for(seconds)
        return (count[0] - c0) / (time.monotonic() - t0)
    finally:
        w.close()


def _relay_main(index: int, domain_id: int) -> None:
    """One ring member in its own process (python -m deprover_sim.cli.bench_graph INDEX DOMAIN).
    SIGINT (the bench's stop) ends the spinning between messages, not inside a publish."""
    from std_msgs.msg import Header
    from rclpy.task import Future
    from deprover_control.nodes.common import COMMAND_QOS, SPIN_TIMEOUT_S, make_executor
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    rclpy.init(args=[], domain_id=domain_id)
    stop = Future()
    signal.signal(signal.SIGINT, lambda signum, frame: stop.done() or stop.set_result(signum))
    node = Node(f'ring_{index}')
    pub = node.create_publisher(Header, f'/ring/n{(index + 1) % 4}', COMMAND_QOS)
    node.create_subscription(Header, f'/ring/n{index}', pub.publish, COMMAND_QOS)
    ex = make_executor()
    ex.add_node(node)
    try:
        while not stop.done():
            ex.spin_until_future_complete(stop, timeout_sec=SPIN_TIMEOUT_S)
    finally:
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()


def ring_roundtrips_per_s_multiprocess(seconds: float = 3.0) -> float:
    """The same ring, each member in its own process (member 0 here, counting)."""
    import subprocess
    import sys
    from std_msgs.msg import Header
    from deprover_control.nodes.common import COMMAND_QOS
    w = _World('events')
    procs = [subprocess.Popen([sys.executable, '-m', 'deprover_sim.cli.bench_graph', str(i), str(w.lease.domain_id)],
                              start_new_session=True) for i in (1, 2, 3)]
    try:
        count = [0]
        node = w.add(Node('ring_0', context=w.context))
        pub = node.create_publisher(Header, '/ring/n1', COMMAND_QOS)

        def relay(msg):
            count[0] += 1
            pub.publish(msg)
        sub = node.create_subscription(Header, '/ring/n0', relay, COMMAND_QOS)
        w.spin_for(20.0, until=lambda: pub.get_subscription_count() >= 1 and sub.get_publisher_count() >= 1)
        w.spin_for(1.0)
        pub.publish(Header(frame_id='ring'))
        w.spin_for(1.0)
        c0, t0 = count[0], time.monotonic()
        w.spin_for(seconds)
        return (count[0] - c0) / (time.monotonic() - t0)
    finally:
        _stop(procs)
        w.close()


def _stop(procs) -> None:
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGINT)
        except ProcessLookupError:
            pass
    for p in procs:
        try:
            p.wait(timeout=10)
        except Exception:
            os.killpg(p.pid, signal.SIGKILL)


def _mission(doc: dict, composed: bool = False) -> dict:
    """Run one mission quietly in a temporary folder; its summary plus the wall time."""
    import tempfile
    from pathlib import Path

    import yaml

    from deprover_sim.mission.orchestrator import Mission, load_mission
    tmp = Path(tempfile.mkdtemp(prefix='deprover-bench-'))
    cfg_path = tmp / 'mission.yaml'
    cfg_path.write_text(yaml.safe_dump(doc))
    cfg = load_mission(cfg_path)
    cfg.composed = composed
    t0 = time.monotonic()
    code, summary = Mission(cfg, tmp / 'out', printer=lambda s: None).run()
    return {'exit_code': code, 'wall_s': time.monotonic() - t0, 'summary': summary or {}, 'out': tmp / 'out'}


def graph_ticks_per_s(composed: bool, sim_s: float = 20.0, repeat: int = 3) -> float:
    """Control ticks per wall second in the 50 Hz active phase (every tick at 50 Hz: push,
    lift-off, flight with the lid moving), the recorder on; the ticks recorded over the plant's
    wall time from its first tick to its last (start-up and shutdown left out). Median of
    `repeat` missions."""
    doc = {'mission': {'name': 'bench-ticks', 'hops': 1, 'duration_s': sim_s, 'hop_timeout_s': 600.0,
                       'node_overrides': {'thermal_controller': {'multirate': False}}}}
    rates = []
    for _ in range(repeat):
        s = _mission(doc, composed)['summary']
        ticks = s.get('message_counts', {}).get('/imu', 0)
        rates.append(ticks / s['tick_wall_s'] if s.get('tick_wall_s') else math.nan)
    return statistics.median(rates)


THREE_HOURS = {'mission': {'name': 'bench-3h', 'duration_s': 10800.0, 'hop_timeout_s': 3000.0,
                           'schedule': [{'at_s': 600.0 + 1500.0 * k} for k in range(7)]}}


def mission_3h(composed: bool = False) -> dict:
    """A 3-hour lockstep mission with 7 scheduled hops, recorded: wall time and real-time factor."""
    run = _mission(THREE_HOURS, composed)
    s = run['summary']
    suffix = '_composed' if composed else ''
    return {f'mission_3h_wall_s{suffix}': run['wall_s'], f'mission_3h_rtf{suffix}': s.get('real_time_factor'),
            f'mission_3h_hops{suffix}': s.get('hops_completed'), f'mission_3h_exit_code{suffix}': run['exit_code'],
            f'mission_3h_ticks{suffix}': s.get('message_counts', {}).get('/imu')}


def rerun_identical() -> bool:
    """Two runs of a short scheduled scenario record identical streams (recording.compare)."""
    from deprover_sim.recording.compare import compare
    doc = {'mission': {'name': 'bench-rerun', 'duration_s': 120.0, 'schedule': [{'when': 'settled'}]}}
    a, b = _mission(doc), _mission(doc)
    return bool(a['exit_code'] == 0 and b['exit_code'] == 0 and compare(a['out'] / 'bag', b['out'] / 'bag').identical)


def recorder_msgs_per_s(n: int = 20000, batch: int = 30) -> dict:
    """Messages per second the bag recorder writes with none lost: a publisher in the same
    process sends `n` IMU, joint and truth messages (reliable) in batches of `batch`, each batch
    once the previous one is on disk, so the rate is what the recorder sustains."""
    import tempfile
    from pathlib import Path

    from rclpy.parameter import Parameter
    from sensor_msgs.msg import Imu, JointState

    from deprover_control.nodes.common import RELIABLE_SENSOR_QOS, STATE_QOS
    from deprover_msgs.msg import RoverState
    from deprover_sim.nodes.bag_recorder import BagRecorderNode
    w = _World()
    tmp = Path(tempfile.mkdtemp(prefix='deprover-bench-'))
    try:
        rec = w.add(BagRecorderNode(context=w.context, parameter_overrides=[
            Parameter('bag_path', value=str(tmp / 'bag')), Parameter('use_sim_time', value=False)]))
        src = w.add(Node('bench_source', context=w.context))
        pubs = [(src.create_publisher(Imu, '/imu', RELIABLE_SENSOR_QOS), Imu()),
                (src.create_publisher(JointState, '/joint_states', RELIABLE_SENSOR_QOS),
                 JointState(name=['hinge'], position=[0.1], velocity=[0.0], effort=[0.0])),
                (src.create_publisher(RoverState, '/truth/rover_state', STATE_QOS), RoverState())]
        w.spin_for(10.0, until=lambda: all(p.get_subscription_count() >= 1 for p, _ in pubs))
        w.spin_for(0.5)
        sent = 0
        t0 = time.monotonic()
        while sent < n and time.monotonic() - t0 < 60.0:
            for _ in range(batch):
                pub, msg = pubs[sent % len(pubs)]
                pub.publish(msg)
                sent += 1
            # keep the publisher at most one batch ahead: the rate is what the recorder sustains
            w.spin_for(5.0, until=lambda: sum(rec.counts().values()) >= sent)
        wall = time.monotonic() - t0
        got = sum(rec.counts().values())
        return {'recorder_msgs_per_s': got / wall, 'recorder_messages_sent': sent, 'recorder_messages_recorded': got}
    finally:
        w.close()
        import shutil
        shutil.rmtree(tmp, ignore_errors=True)


LIVE_VIEW = {'mission': {'name': 'bench-live-view', 'duration_s': 300.0, 'schedule': [{'when': 'settled'}]}}


def _stalled_viewer(port: int, stop, subscribed) -> None:
    """A Foxglove client that subscribes to every channel (then sets `subscribed`) and never
    reads again (until `stop`)."""
    import json
    import socket

    from websockets.sync.client import connect
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and not stop.is_set():
        with socket.socket() as sock:
            if sock.connect_ex(('127.0.0.1', port)) == 0:
                break
        time.sleep(0.1)
    try:
        with connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.websocket.v1'], max_size=None,
                     max_queue=4) as ws:
            json.loads(ws.recv())
            channels = []
            while len(channels) < 15:
                msg = json.loads(ws.recv())
                if msg['op'] == 'advertise':
                    channels += msg['channels']
            ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [{'id': k, 'channelId': c['id']}
                                                                     for k, c in enumerate(channels)]}))
            subscribed.set()
            stop.wait()
    except Exception:         # noqa: BLE001  (the mission's end closes it)
        pass


def live_view_cost() -> dict:
    """A 300 s one-hop mission without the live view, with it and no client, and with a client
    subscribed to every channel that never reads: real-time factors (whole run) and ticks/s."""
    import copy
    import socket
    import threading
    out = {}
    for key, foxglove, viewer in (('plain', False, False), ('foxglove', True, False), ('foxglove_stalled_viewer', True, True)):
        doc = copy.deepcopy(LIVE_VIEW)
        stop, subscribed = threading.Event(), threading.Event()
        if foxglove:
            with socket.socket() as sock:
                sock.bind(('127.0.0.1', 0))
                port = sock.getsockname()[1]
            doc['mission'].update({'foxglove': True, 'foxglove_port': port})
            if viewer:
                threading.Thread(target=_stalled_viewer, args=(port, stop, subscribed), daemon=True).start()
        run = _mission(doc)
        stop.set()
        s = run['summary']
        out[f'live_view_rtf_{key}'] = s.get('real_time_factor')
        out[f'live_view_ticks_per_s_{key}'] = s.get('ticks_per_s')
        out[f'live_view_exit_code_{key}'] = run['exit_code']
        if viewer:        # the figure stands only if the client was there
            out['live_view_stalled_viewer_subscribed'] = subscribed.is_set()
    if out['live_view_rtf_plain'] and out['live_view_rtf_foxglove']:
        out['live_view_rtf_ratio'] = out['live_view_rtf_foxglove'] / out['live_view_rtf_plain']
    return out


def mission_rtf() -> dict:
    """The default mission through the orchestrator: its real-time factor and wall time."""
    import tempfile
    from pathlib import Path

    from deprover_sim.mission.orchestrator import Mission, load_mission
    tmp = Path(tempfile.mkdtemp(prefix='deprover-bench-mission-'))
    t0 = time.monotonic()
    code, summary = Mission(load_mission(None), tmp / 'out', printer=lambda s: None).run()
    return {'mission_rtf': (summary or {}).get('real_time_factor'), 'mission_wall_s': time.monotonic() - t0,
            'mission_exit_code': code, 'mission_sim_s': (summary or {}).get('sim_time_s')}


if __name__ == '__main__':
    import sys
    _relay_main(int(sys.argv[1]), int(sys.argv[2]))

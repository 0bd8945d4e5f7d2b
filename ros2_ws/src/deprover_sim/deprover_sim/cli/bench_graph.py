"""Real-time factor of the four-node lockstep graph, and the bare 4-node ring round trip."""
from __future__ import annotations

import os
import signal
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from deprover_sim.system.domain import DomainLease
from deprover_sim.icd import GRAPH_NODES
from deprover_sim.system.graph import make_node, start_process


class _World:
    def __init__(self) -> None:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.lease = DomainLease()
        self.context = Context()
        rclpy.init(args=[], context=self.context, domain_id=self.lease.domain_id)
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


def ring_roundtrips_per_s(seconds: float = 3.0) -> float:
    """Four nodes in one process pass a counter around a ring; full round trips per second."""
    from std_msgs.msg import UInt64
    from deprover_control.nodes.common import COMMAND_QOS
    w = _World()
    try:
        pubs, count = [], [0]
        nodes = [w.add(Node(f'ring_{i}', context=w.context)) for i in range(4)]
        for i, n in enumerate(nodes):
            pubs.append(n.create_publisher(UInt64, f'/ring/n{(i + 1) % 4}', COMMAND_QOS))
        for i, n in enumerate(nodes):
            def relay(msg, i=i):
                if i == 0:
                    count[0] += 1
                pubs[i].publish(UInt64(data=msg.data + 1))
            n.create_subscription(UInt64, f'/ring/n{i}', relay, COMMAND_QOS)
        w.spin_for(10.0, until=lambda: all(p.get_subscription_count() >= 1 for p in pubs))
        pubs[3].publish(UInt64(data=0))
        w.spin_for(0.5)
        c0, t0 = count[0], time.monotonic()
        w.spin_for(seconds)
        return (count[0] - c0) / (time.monotonic() - t0)
    finally:
        w.close()


def _hop_client(w: _World):
    from rclpy.action import ActionClient
    from rosgraph_msgs.msg import Clock
    from deprover_control.nodes.common import to_ns
    from deprover_msgs.action import Hop
    node = w.add(Node('bench_client', context=w.context))
    clock = [0]
    node.create_subscription(Clock, '/clock', lambda m: clock.__setitem__(0, to_ns(m.clock)), 10)
    client = ActionClient(node, Hop, '/hop')
    return node, client, clock


def _measure(w: _World, client, clock, seconds: float) -> float:
    from deprover_control.enums import HopMode
    from deprover_msgs.action import Hop
    w.spin_for(30.0, until=client.server_is_ready)
    w.spin_for(30.0, until=lambda: clock[0] > 0)
    client.send_goal_async(Hop.Goal(mode=int(HopMode.TORQUE), torque_nm=1e-3))
    w.spin_for(1.0)
    s0, t0 = clock[0], time.monotonic()
    w.spin_for(seconds)
    return (clock[0] - s0) * 1e-9 / (time.monotonic() - t0)


def graph_rtf_inprocess(seconds: float = 5.0) -> float:
    """Sim seconds per wall second, all four nodes in this process, lockstep, 50 Hz, hopping."""
    w = _World()
    try:
        for name in ('attitude_estimator', 'thermal_controller', 'motor_driver', 'plant'):
            w.add(make_node(w.context, name, **({'start_delay_s': 0.5} if name == 'plant' else {})))
        _, client, clock = _hop_client(w)
        return _measure(w, client, clock, seconds)
    finally:
        w.close()


def graph_rtf_multiprocess(seconds: float = 6.0) -> float:
    """The same with each node in its own process (started with ros2 run)."""
    w = _World()
    procs = []
    try:
        for name in GRAPH_NODES:
            procs.append(start_process(name, w.lease.domain_id, {'start_delay_s': 2.0} if name == 'plant' else None))
        _, client, clock = _hop_client(w)
        return _measure(w, client, clock, seconds)
    finally:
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
        w.close()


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

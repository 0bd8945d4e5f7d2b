"""Where a composed tick's wall time goes: the graph in this process (recorder on, one executor,
the tick topics in process, as `deprover_sim composed`), a Hop goal at 50 Hz, every subscription
and timer callback timed (each without the callbacks it sets off in process).

`scripts/deprover bench --only tick --json`: ticks/s in process, wall time per tick, the part
inside callbacks (the rest: the executor's takes, conversions and dispatch) and each callback's
share [us a tick]. A tool for cutting the per-tick cost; it never asserts.
"""
from __future__ import annotations

import os
import shutil
import tempfile
import time
from collections import Counter

DEFAULT_SIM_S = 40.0        # push, lift-off and most of the flight of the default hop (2,000 ticks)


def _timed(totals: Counter, key: str, fn, stack: list[float]):
    """fn, its wall time added to totals[key], less that of the timed callbacks run inside it
    (composed, a publish delivers in process: the readers' callbacks run within the publisher's)."""
    clock = time.perf_counter

    def call(*args, **kwargs):
        t0 = clock()
        stack.append(0.0)
        try:
            return fn(*args, **kwargs)
        finally:
            inner, dt = stack.pop(), clock() - t0
            totals[key] += dt - inner
            if stack:
                stack[-1] += dt
    return call


def spin_until(executor, done, timeout_s: float) -> None:
    """Spin until done(); TimeoutError naming the wait after timeout_s of wall time."""
    deadline = time.monotonic() + timeout_s
    while not done():
        if time.monotonic() > deadline:
            raise TimeoutError(f'not done after {timeout_s} s: {done}')
        executor.spin_once(timeout_sec=0.01)


def start_hop(executor, mission, plant) -> None:
    """A default Hop goal (1e-3 N m when settled) from the node `mission`, accepted before the
    first tick, then /mission/start; returns once the plant (waiting for it) has started."""
    from rclpy.action import ActionClient
    from std_msgs.msg import Empty

    from deprover_control.enums import HopMode, HopStart
    from deprover_control.nodes.common import STATE_QOS
    from deprover_msgs.action import Hop
    hop = ActionClient(mission, Hop, '/hop')
    start = mission.create_publisher(Empty, '/mission/start', STATE_QOS)
    spin_until(executor, hop.server_is_ready, 20.0)
    goal = hop.send_goal_async(Hop.Goal(mode=int(HopMode.TORQUE), torque_nm=1e-3, start=int(HopStart.WHEN_SETTLED)))
    spin_until(executor, goal.done, 20.0)
    start.publish(Empty())
    spin_until(executor, lambda: plant.started, 20.0)


def tick_profile(sim_s: float = DEFAULT_SIM_S, intra: bool = True) -> dict:
    """The composed graph's tick, timed; `intra`: tick topics in process, as the composed container."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    from rclpy.task import Future

    from deprover_control.nodes.common import SPIN_TIMEOUT_S
    from deprover_sim.nodes.composed import composed_bus
    from deprover_sim.icd import GRAPH_NODES
    from deprover_sim.system.domain import DomainLease
    from deprover_sim.system.graph import make_node
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    lease, context, tmp = DomainLease(), Context(), tempfile.mkdtemp(prefix='deprover-bench-tick-')
    rclpy.init(args=[], context=context, domain_id=lease.domain_id)
    executor = EventsExecutor(context=context)
    nodes, bus = [], composed_bus() if intra else None
    quiet = ('bag_recorder', *GRAPH_NODES)              # a benchmark prints figures, not the nodes' news
    levels = {name: rclpy.logging.get_logger_effective_level(name) for name in quiet}
    for name in quiet:
        rclpy.logging.set_logger_level(name, rclpy.logging.LoggingSeverity.WARN)
    try:
        nodes = [make_node(context, 'bag_recorder', intra=bus, bag_path=f'{tmp}/bag', use_sim_time=True),
                 make_node(context, 'attitude_estimator', intra=bus, use_sim_time=True),
                 make_node(context, 'thermal_controller', intra=bus, use_sim_time=True, multirate=False),
                 make_node(context, 'motor_driver', intra=bus, use_sim_time=True),
                 make_node(context, 'plant', intra=bus, clock_mode='lockstep', extra_subscribers=1, max_sim_time_s=sim_s,
                           start_delay_s=0.5, use_sim_time=False, wait_for_peers=True, wait_for_start=True)]
        plant = nodes[-1]
        mission = Node('bench_tick_mission', context=context)
        nodes.append(mission)
        totals: Counter = Counter()
        stack: list[float] = []
        for node in nodes[:-1]:
            for sub in [*node.subscriptions, *getattr(node, 'intra_subscriptions', ())]:
                sub.callback = _timed(totals, f'{node.get_name()} {sub.topic_name}', sub.callback, stack)
            for timer in node.timers:
                timer.callback = _timed(totals, f'{node.get_name()} timers', timer.callback, stack)
        for node in nodes:
            executor.add_node(node)
        start_hop(executor, mission, plant)
        totals.clear()
        t0, tick0, never = time.monotonic(), plant.tick, Future()
        while not plant.finished and time.monotonic() - t0 < 600.0:
            executor.spin_until_future_complete(never, timeout_sec=SPIN_TIMEOUT_S)
        wall, ticks = time.monotonic() - t0, plant.tick - tick0
        per_tick = {k: 1e6 * v / ticks for k, v in totals.most_common()}
        return {'tick_inprocess_ticks_per_s': ticks / wall, 'tick_inprocess_ticks': ticks,
                'tick_us_per_tick': 1e6 * wall / ticks, 'tick_us_in_callbacks': sum(per_tick.values()),
                'tick_us_by_callback': {k: round(v, 1) for k, v in per_tick.items() if v >= 0.5}}
    finally:
        executor.shutdown(timeout_sec=1.0)
        for node in reversed(nodes):
            node.destroy_node()
        context.try_shutdown()
        lease.release()
        shutil.rmtree(tmp, ignore_errors=True)
        for name, level in levels.items():
            rclpy.logging.set_logger_level(name, level)

"""Composed with the tick topics in process records what the same graph records over DDS, also
when a sensor goes silent (a lockstep timeout, then the sensor excused) and up to a lost motor
command: the in-process delivery changes when callbacks run, never what a tick computes. (After
a lost command the driver answers each sample at once until a command comes again, so the tick
it recovers at depends on arrival order, in any layout: docs/ICD.md.)"""
from __future__ import annotations

import os
import time
from pathlib import Path

from deprover_control.enums import EventCode

SIM_S = 4.0                       # 200 ticks at 50 Hz: the push and the lift-off
SILENT_TICK, DROPPED_COMMAND = 60, 120


def _run(bag: Path, intra: bool) -> None:
    """The graph and the recorder on one EventsExecutor, a hop when settled, /contact_switches
    silent from SILENT_TICK and the controller's command of tick DROPPED_COMMAND never sent."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node

    from deprover_sim.nodes.composed import composed_bus
    from deprover_sim.cli.bench_tick import spin_until, start_hop
    from deprover_sim.system.domain import DomainLease
    from deprover_sim.system.graph import make_node
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    lease, context = DomainLease(), Context()
    rclpy.init(args=[], context=context, domain_id=lease.domain_id)
    executor = EventsExecutor(context=context)
    bus = composed_bus() if intra else None
    nodes = []
    try:
        nodes = [make_node(context, 'bag_recorder', intra=bus, bag_path=str(bag), use_sim_time=True),
                 make_node(context, 'attitude_estimator', intra=bus, use_sim_time=True, lockstep_timeout_s=0.3),
                 make_node(context, 'thermal_controller', intra=bus, use_sim_time=True, multirate=False,
                           lockstep_timeout_s=0.6, inject_drop_command_tick=DROPPED_COMMAND),
                 make_node(context, 'motor_driver', intra=bus, use_sim_time=True, command_wait_s=0.9),
                 make_node(context, 'plant', intra=bus, clock_mode='lockstep', extra_subscribers=1,
                           max_sim_time_s=SIM_S, start_delay_s=0.2, use_sim_time=False, wait_for_peers=True,
                           wait_for_start=True, lockstep_timeout_s=1.2, inject_silent_sensor='/contact_switches',
                           inject_silent_tick=SILENT_TICK)]
        plant = nodes[-1]
        mission = Node('mission', context=context)
        nodes.append(mission)
        for node in nodes:
            executor.add_node(node)
        start_hop(executor, mission, plant)
        spin_until(executor, lambda: plant.finished, 120.0)
        end = time.monotonic() + 1.0        # the last tick's messages reach the recorder
        spin_until(executor, lambda: time.monotonic() > end, 5.0)
    finally:
        executor.shutdown(timeout_sec=1.0)
        for node in reversed(nodes):
            node.destroy_node()             # the recorder closes the bag
        context.try_shutdown()
        lease.release()


def _streams_until(bag: Path, t_ns: int) -> dict[str, list[bytes]]:
    """The recorded streams of the messages stamped before t_ns (/mission/start, an Empty, whole)."""
    from deprover_sim.recording.bag import cdr_stamp_ns
    from deprover_sim.recording.compare import streams
    return {name: [m for m in msgs if name == '/mission/start' or cdr_stamp_ns(m) < t_ns]
            for name, msgs in streams(bag).items()}


def test_faults_give_the_same_streams_in_process_as_over_dds(tmp_path):
    _run(tmp_path / 'dds', intra=False)
    _run(tmp_path / 'intra', intra=True)
    lost_ns = DROPPED_COMMAND * 20_000_000                 # the lost command's tick (50 Hz)
    a, b = _streams_until(tmp_path / 'dds', lost_ns + 1), _streams_until(tmp_path / 'intra', lost_ns + 1)
    assert a == b, sorted(k for k in a if a[k] != b.get(k))
    assert len(a['/imu']) == DROPPED_COMMAND + 1 and len(a['/motor/pwm']) == DROPPED_COMMAND + 1
    from deprover_sim.mission.analysis import read_bag
    from deprover_sim.recording.compare import streams
    rec = read_bag(tmp_path / 'intra', topics=('/events',))
    timeouts = {m.subject for _, m in rec.events if m.code == EventCode.LOCKSTEP_TIMEOUT}
    assert {'/contact_switches', '/deployment_cmd'} <= timeouts, timeouts     # both faults struck
    assert len(streams(tmp_path / 'intra')['/imu']) == round(SIM_S * 50) + 1  # every tick ran to the end

"""Shared plumbing of the deprover nodes: QoS, stamps, events, heartbeat, parameter checks."""
from __future__ import annotations

import math
import sys
from collections.abc import Callable

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from deprover_control.controller import MAX_HOP_GOALS
from deprover_control.events import CoreEvent
from deprover_control.params import ConfigError, Spec, from_values, parameter_names, specs
from deprover_control.units import NS_PER_S
from deprover_msgs.msg import Event

SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
EVENT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
# the Hop action's results: goals ending in consecutive ticks (a traverse's goals at the target)
# answer their result requests in a burst; the default depth (10) dropped the oldest answers
HOP_RESULT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=MAX_HOP_GOALS, reliability=ReliabilityPolicy.RELIABLE,
                            durability=DurabilityPolicy.VOLATILE)
# lockstep needs every tick's message: sensors may be made reliable by parameter
RELIABLE_SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.VOLATILE)


# the samples a publisher keeps until every reliable reader has them: lockstep paces the onboard
# readers, but the recorder may fall behind under load, and a writer that keeps 1 (state) or 10
# samples overwrote what it had not yet delivered (a rerun's bag missed a few messages)
WRITER_DEPTH = 1000


def publisher_qos(qos: QoSProfile) -> QoSProfile:
    """The QoS a publisher of this class offers: the same, keeping at least WRITER_DEPTH samples."""
    return QoSProfile(history=qos.history, depth=max(qos.depth, WRITER_DEPTH), reliability=qos.reliability,
                      durability=qos.durability)


class ParameterError(ValueError):
    """A node parameter is invalid: the message names it and the allowed range."""


def sensor_qos(reliable: bool) -> QoSProfile:
    return RELIABLE_SENSOR_QOS if reliable else SENSOR_QOS


def to_ns(stamp: TimeMsg) -> int:
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def to_stamp(t_ns: int) -> TimeMsg:
    return TimeMsg(sec=int(t_ns // NS_PER_S), nanosec=int(t_ns % NS_PER_S))


def set_stamp(stamp: TimeMsg, t_ns: int) -> None:
    """Write t_ns into an existing stamp (a reused message: rclpy's publish serialises at once)."""
    stamp.sec, stamp.nanosec = int(t_ns // NS_PER_S), int(t_ns % NS_PER_S)


def _descriptor(s: Spec) -> ParameterDescriptor:
    """The ROS descriptor of one parameter: type, description with unit and range, read only.

    Numbers are declared with dynamic typing so that an integer given for a float parameter
    (YAML `10` for `10.0`) is accepted; `params.from_values` checks the type and the range."""
    desc = f'{s.description} [{s.unit or "-"}], {s.range_text()}'
    d = ParameterDescriptor(description=desc, read_only=True)
    if s.kind in (int, float):
        d.dynamic_typing = True
        lo = -math.inf if s.lo is None else s.lo
        hi = math.inf if s.hi is None else s.hi
        if s.kind is int:
            big = 2 ** 62
            d.integer_range = [IntegerRange(from_value=int(max(lo, -big)), to_value=int(min(hi, big)), step=1)]
        else:
            d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    else:
        d.type = ParameterType.PARAMETER_BOOL if s.kind is bool else ParameterType.PARAMETER_STRING
    return d


def declare(node: Node, cls, **fixed):
    """Declare every parameter of the config dataclass `cls` on `node` and return the instance
    built from their values (plus the `fixed` non-parameter fields). ParameterError names the
    first invalid parameter and its allowed range."""
    values = {}
    for _, s in specs(cls):
        if not node.has_parameter(s.name):
            try:
                node.declare_parameter(s.name, s.default, _descriptor(s))
            except (InvalidParameterValueException, InvalidParameterTypeException) as err:
                override = node._parameter_overrides.get(s.name)     # what the user gave
                value = override.value if override is not None else None
                why = s.problem(value) or f'is invalid ({err})'
                raise ParameterError(f'parameter {s.name} = {value!r} {why}') from None
        values[s.name] = node.get_parameter(s.name).value
    try:
        return from_values(cls, values, **fixed)
    except (ConfigError, ValueError) as err:
        raise ParameterError(str(err)) from err


def reject_unknown_parameters(node: Node, *classes) -> None:
    """ParameterError if an override (params file or -p) names a parameter that none of the
    config `classes` declares (rclpy would ignore it silently)."""
    known = parameter_names(*classes) | {'use_sim_time'}
    unknown = sorted(set(node._parameter_overrides) - known)   # rclpy keeps the overrides there
    if unknown:
        raise ParameterError(f'unknown parameter {unknown[0]} for node {node.get_name()} '
                             f'(known: {", ".join(sorted(known))})')


class Health:
    """Events and a diagnostics heartbeat for one node."""

    def __init__(self, node: Node, period_s: float = 1.0, clock=None) -> None:
        # the heartbeat is about the process being alive: it beats on the wall clock, also
        # before sim time starts; its stamps are the node's (sim) time
        from rclpy.clock import Clock, ClockType
        clock = clock or Clock(clock_type=ClockType.STEADY_TIME)
        self.node = node
        self.events = node.create_publisher(Event, '/events', publisher_qos(EVENT_QOS))
        self.diag = node.create_publisher(DiagnosticArray, '/diagnostics', publisher_qos(COMMAND_QOS))
        self.counter = 0
        self.event_id = 0
        self.level = DiagnosticStatus.OK
        self.message = 'ok'
        self.values: dict[str, str] = {}
        self.values_fn: Callable[[], dict[str, str]] | None = None   # evaluated at each beat (not per tick)
        self.stamp_fn: Callable[[], int] = lambda: node.get_clock().now().nanoseconds
        self.timer = node.create_timer(period_s, self.beat, clock=clock) if period_s > 0 else None
        # the first beat at once (a supervisor knows the node is up without waiting a period)
        self._first = node.create_timer(0.0, self._first_beat, clock=clock) if period_s > 0 else None

    def _first_beat(self) -> None:
        self._first.cancel()
        self.node.destroy_timer(self._first)
        self.beat()

    def event(self, ev: CoreEvent) -> None:
        """Publish one event (stamped with the node's `stamp_fn`) and log it."""
        self.event_id += 1
        msg = Event(id=self.event_id, severity=int(ev.severity), source=self.node.get_name(), code=int(ev.code),
                    value_names=[k for k, _ in ev.values], values=[float(v) for _, v in ev.values], text=ev.text,
                    subject=ev.subject)
        msg.header.stamp = to_stamp(self.stamp_fn())
        self.events.publish(msg)
        if Event.WARNING_LO <= ev.severity <= Event.FATAL:
            self.node.get_logger().warning(ev.text)
        else:
            self.node.get_logger().info(ev.text)

    def matched_readers(self) -> list[tuple[str, int]]:
        """(topic, readers matched) of each of the node's outputs, its own /rosout and
        /parameter_events aside."""
        intra = getattr(self.node, 'intra', None)
        return sorted((pub.topic_name, pub.get_subscription_count() + (intra.count(pub.topic_name) if intra else 0))
                      for pub in self.node.publishers
                      if pub.topic_name not in ('/rosout', '/parameter_events'))

    def beat(self) -> None:
        self.counter += 1
        status = DiagnosticStatus(level=self.level, name=self.node.get_name(), message=self.message,
                                  hardware_id='deprover')
        values = {**self.values, **(self.values_fn() if self.values_fn is not None else {})}
        # the inputs whose publishers this node's readers have not matched yet: a supervisor
        # starts the lockstep ticks only when every node reports none (a message sent before
        # the reader matched its writer is lost, a volatile tick input with it)
        values['unmatched_inputs'] = ','.join(sorted({sub.topic_name for sub in self.node.subscriptions
                                                      if sub.get_publisher_count() == 0}))
        # ... and, per output, the readers its writer has matched (composed: with the in-process
        # ones): matching is not symmetric, a reader can see a writer that does not see it yet
        values['matched_readers'] = ','.join(f'{topic}={count}' for topic, count in self.matched_readers())
        status.values = [KeyValue(key='heartbeat', value=str(self.counter))] + [
            KeyValue(key=k, value=v) for k, v in values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = to_stamp(self.stamp_fn())
        self.diag.publish(arr)


SPIN_TIMEOUT_S = 0.1      # EventsExecutor must be spun with a finite timeout (see make_executor)


def make_executor(context=None):
    """The executor every deprover process spins: rclpy's EventsExecutor, unless
    DEPROVER_EXECUTOR=single asks for the SingleThreadedExecutor (for comparison).

    EventsExecutor in this wheel must be spun with a finite timeout (`spin_forever`): spun
    without one, no timer fires and messages from other processes never arrive (an infinite
    deadline overflows and the spinning thread holds the queue lock). Guard conditions are not
    supported; the nodes use none."""
    import os
    from rclpy.executors import SingleThreadedExecutor
    if os.environ.get('DEPROVER_EXECUTOR', 'events') == 'single':
        return SingleThreadedExecutor(context=context)
    from rclpy.experimental import EventsExecutor
    return EventsExecutor(context=context)


def spin_forever(executor, context=None) -> None:
    """Spin until the context shuts down, always with a finite timeout: in spin_until_future_complete
    on a future that never completes, so the executor handles every ready event in one call (C++
    for the EventsExecutor) instead of one event per Python spin_once."""
    from rclpy.task import Future
    ok = (context.ok if context is not None else rclpy.ok)
    never = Future()
    while ok():
        executor.spin_until_future_complete(never, timeout_sec=SPIN_TIMEOUT_S)


def _spin_maybe_profiled(executor, nodes: list[Node]) -> None:
    """spin_forever; with DEPROVER_PROFILE_DIR set, under cProfile, the statistics written to
    <dir>/<node names>-<pid>.prof when the process ends (a tool for finding per-tick cost)."""
    import os
    folder = os.environ.get('DEPROVER_PROFILE_DIR')
    if not folder:
        spin_forever(executor)
        return
    import cProfile
    profile = cProfile.Profile()
    try:
        profile.runcall(spin_forever, executor)
    finally:
        os.makedirs(folder, exist_ok=True)
        names = '+'.join(n.get_name() for n in nodes)
        profile.dump_stats(os.path.join(folder, f'{names}-{os.getpid()}.prof'))


def usage_text(package: str, name: str, usage: str, parameters: tuple) -> str:
    """`ros2 run <package> <name> --help`: what the node is and every parameter it declares."""
    lines = [f'usage: ros2 run {package} {name} [--ros-args -p NAME:=VALUE ... | --params-file FILE]', '',
             (usage or '').strip(), '', 'parameters (name, default, unit, range: meaning):']
    for cls in parameters:
        for _, s in specs(cls):
            unit = f' {s.unit}' if s.unit else ''
            lines.append(f'  {s.name} = {s.default!r}{unit}, {s.range_text()}: {s.description}')
    return '\n'.join(lines)


def asks_for_help(args) -> bool:
    """-h / --help among the node's own arguments (before --ros-args)."""
    own = own_arguments(args)
    return '-h' in own or '--help' in own


def run_nodes(factories: list[Callable[[], Node]], args=None, executor_factory: Callable | None = None) -> int:
    """The standard main() of one or several nodes in one process: init, build (parameter
    errors exit 2), spin on one executor (`make_executor`'s, or `executor_factory`'s), clean
    shutdown (nodes destroyed in reverse order)."""
    import signal
    rclpy.init(args=args)
    # SIGTERM ends the process like Ctrl-C (clean shutdown, files closed); set after init,
    # which installs rclpy's own handlers
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    nodes: list[Node] = []
    executor = None
    try:
        for factory in factories:
            nodes.append(factory())
        executor = (executor_factory or make_executor)()
        for node in nodes:
            executor.add_node(node)
        _spin_maybe_profiled(executor, nodes)
        return 0
    except ParameterError as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        # shutting down: a second Ctrl-C / SIGTERM must not interrupt closing (the bag)
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        if executor is not None:
            executor.shutdown(timeout_sec=1.0)
        for node in reversed(nodes):
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


def run_node(factory: Callable[[], Node], args=None, usage: str = '', parameters: tuple = (),
             executor_factory: Callable | None = None) -> int:
    """The standard main() of one node; `--help` prints its usage and parameters and exits 0
    without starting it."""
    if asks_for_help(args):
        name = getattr(factory, '__name__', 'node')
        package = getattr(factory, '__module__', 'deprover').split('.')[0]
        print(usage_text(package, _node_executable(name), usage, parameters))
        return 0
    own = own_arguments(args)
    if own:
        name = _node_executable(getattr(factory, '__name__', 'node'))
        print(f'error: {name} takes no argument {own[0]!r}: set parameters with --ros-args -p NAME:=VALUE '
              f'(or --params-file FILE); --help lists them', file=sys.stderr)
        return 2
    return run_nodes([factory], args, executor_factory)


def own_arguments(args=None) -> list[str]:
    """The arguments before --ros-args (a node takes none but --help)."""
    argv = list(sys.argv[1:] if args is None else args)
    return argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv


def _node_executable(class_name: str) -> str:
    """PlantNode -> plant, AttitudeEstimatorNode -> attitude_estimator (the executables' names)."""
    import re
    stem = class_name[:-4] if class_name.endswith('Node') else class_name
    return re.sub(r'(?<!^)(?=[A-Z])', '_', stem).lower()

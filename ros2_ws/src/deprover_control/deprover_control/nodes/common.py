"""Shared plumbing of the deprover nodes: QoS, stamps, events, heartbeat, parameter checks."""
from __future__ import annotations

import math
import sys
from collections.abc import Callable

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from deprover_msgs.msg import Event

NS = 1_000_000_000

SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT,
                        durability=DurabilityPolicy.VOLATILE)
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
STATE_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
EVENT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)
# lockstep needs every tick's message: sensors may be made reliable by parameter
RELIABLE_SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.VOLATILE)


class ParameterError(ValueError):
    """A node parameter is invalid: the message names it and the allowed range."""


def sensor_qos(reliable: bool) -> QoSProfile:
    return RELIABLE_SENSOR_QOS if reliable else SENSOR_QOS


def to_ns(stamp: TimeMsg) -> int:
    return int(stamp.sec) * NS + int(stamp.nanosec)


def to_stamp(t_ns: int) -> TimeMsg:
    return TimeMsg(sec=int(t_ns // NS), nanosec=int(t_ns % NS))


def param(node: Node, name: str, default, lo: float | None = None, hi: float | None = None,
          choices: tuple | None = None, lo_open: bool = False, hi_open: bool = False):
    """Declare a parameter and return its value, validated (ParameterError names it and the range)."""
    value = node.declare_parameter(name, default).value
    if choices is not None:
        if value not in choices:
            raise ParameterError(f'parameter {name} = {value!r} is not one of {", ".join(map(repr, choices))}')
        return value
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ParameterError(f'parameter {name} = {value!r} must be true or false')
        return value
    if isinstance(default, (int, float)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ParameterError(f'parameter {name} = {value!r} must be a finite number')
        bad_lo = lo is not None and (value <= lo if lo_open else value < lo)
        bad_hi = hi is not None and (value >= hi if hi_open else value > hi)
        if bad_lo or bad_hi:
            lb, rb = ('(' if lo_open else '['), (')' if hi_open else ']')
            raise ParameterError(f'parameter {name} = {value!r} is outside the allowed range '
                                 f'{lb}{"-inf" if lo is None else f"{lo:g}"}, {"inf" if hi is None else f"{hi:g}"}{rb}')
        return float(value) if isinstance(default, float) else int(value)
    return value


class Health:
    """Events and a diagnostics heartbeat for one node."""

    def __init__(self, node: Node, period_s: float = 1.0, clock=None) -> None:
        # the heartbeat is about the process being alive: it beats on the wall clock, also
        # before sim time starts; its stamps are the node's (sim) time
        from rclpy.clock import Clock, ClockType
        clock = clock or Clock(clock_type=ClockType.STEADY_TIME)
        self.node = node
        self.events = node.create_publisher(Event, '/events', EVENT_QOS)
        self.diag = node.create_publisher(DiagnosticArray, '/diagnostics', COMMAND_QOS)
        self.counter = 0
        self.event_id = 0
        self.level = DiagnosticStatus.OK
        self.message = 'ok'
        self.values: dict[str, str] = {}
        self.stamp_fn: Callable[[], int] = lambda: node.get_clock().now().nanoseconds
        self.timer = node.create_timer(period_s, self.beat, clock=clock) if period_s > 0 else None

    def event(self, severity: int, text: str) -> None:
        self.event_id += 1
        msg = Event(id=self.event_id, severity=severity, source=self.node.get_name(), text=text)
        msg.header.stamp = to_stamp(self.stamp_fn())
        self.events.publish(msg)
        if Event.WARNING_LO <= severity <= Event.FATAL:
            self.node.get_logger().warning(text)
        else:
            self.node.get_logger().info(text)

    def beat(self) -> None:
        self.counter += 1
        status = DiagnosticStatus(level=self.level, name=self.node.get_name(), message=self.message,
                                  hardware_id='deprover')
        status.values = [KeyValue(key='heartbeat', value=str(self.counter))] + [
            KeyValue(key=k, value=v) for k, v in self.values.items()]
        arr = DiagnosticArray(status=[status])
        arr.header.stamp = to_stamp(self.stamp_fn())
        self.diag.publish(arr)


def run_node(factory: Callable[[], Node], args=None) -> int:
    """The standard main(): init, build (parameter errors exit 2), spin, clean shutdown."""
    import signal
    rclpy.init(args=args)
    # SIGTERM ends the node like Ctrl-C (clean shutdown, files closed); set after init, which
    # installs rclpy's own handlers
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    node = None
    try:
        node = factory()
        rclpy.spin(node)
        return 0
    except ParameterError as err:
        print(f'error: {err}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()

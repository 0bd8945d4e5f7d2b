"""In-process ROS test harness: private Context, executor, ROS domain, and waits without sleeps.

Each `RosHarness` owns one rclpy Context initialised on a ROS domain id that no other test
process on this machine holds (an exclusive lock file per id), with discovery limited to
localhost. Teardown is ordered: executor shutdown, spin thread joined, nodes destroyed,
context shut down, domain released.
"""
from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from deprover_sim.system.domain import DomainLease  # noqa: E402  (one implementation)


class RosHarness:
    """One test's ROS world: context, executor, nodes, optional background spinning."""

    def __init__(self) -> None:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.lease = DomainLease()
        self.domain_id = self.lease.domain_id
        self.context = Context()
        rclpy.init(args=[], context=self.context, domain_id=self.domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes: list[Node] = []
        self._thread: threading.Thread | None = None

    def add_node(self, node: Node) -> Node:
        """Register a node (created with `context=harness.context`) with the executor."""
        self.nodes.append(node)
        self.executor.add_node(node)
        return node

    def node(self, name: str, **kwargs) -> Node:
        """Create and register a plain node in this harness's context."""
        return self.add_node(Node(name, context=self.context, **kwargs))

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float = 10.0,
                   what: str = 'condition') -> None:
        """Spin the executor until `predicate()` is true; AssertionError after timeout_s."""
        deadline = time.monotonic() + timeout_s
        while not predicate():
            if time.monotonic() > deadline:
                raise AssertionError(f'timed out after {timeout_s} s waiting for {what}')
            if self._thread is None:
                self.executor.spin_once(timeout_sec=0.01)
            else:
                time.sleep(0.005)

    def wait_for_matching(self, endpoint, count: int = 1, timeout_s: float = 10.0) -> None:
        """Wait until a publisher has `count` subscribers (or a subscription `count` publishers)."""
        if hasattr(endpoint, 'get_subscription_count'):
            self.spin_until(lambda: endpoint.get_subscription_count() >= count, timeout_s,
                            f'{count} subscriber(s) on {endpoint.topic_name}')
        else:
            self.spin_until(lambda: endpoint.get_publisher_count() >= count, timeout_s,
                            f'{count} publisher(s) on {endpoint.topic_name}')

    def start_spinning(self) -> None:
        """Spin in a background thread (for code that blocks on futures)."""
        if self._thread is None:
            self._thread = threading.Thread(target=self._spin, name='ros-harness-spin', daemon=True)
            self._thread.start()

    def _spin(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.01)
        except Exception:  # shutdown races end the thread; teardown reports real failures
            pass

    def close(self) -> None:
        """Ordered teardown: executor, spin thread, nodes, context, domain lease."""
        self.executor.shutdown(timeout_sec=2.0)
        if self._thread is not None:
            if self.context.ok():
                self.context.try_shutdown()
            self._thread.join(timeout=5.0)
            self._thread = None
        for node in reversed(self.nodes):
            node.destroy_node()
        self.nodes.clear()
        if self.context.ok():
            self.context.try_shutdown()
        self.lease.release()

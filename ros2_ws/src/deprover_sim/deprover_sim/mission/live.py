"""The orchestrator's live link to the running graph (rclpy, its own context and domain)."""
from __future__ import annotations

import math
import os
import time

import rclpy
from std_msgs.msg import Empty
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.node import Node

from deprover_sim import icd
from deprover_control.enums import ControllerStateId, EventCode, Opcode
from deprover_control.nodes.common import COMMAND_QOS, EVENT_QOS, HOP_RESULT_QOS, STATE_QOS, to_ns
from deprover_control.units import NS_PER_S, celsius
from deprover_msgs.action import Hop
from deprover_msgs.msg import ControllerState, Event
from deprover_msgs.srv import Command

RECORDER = 1      # the bag recorder's subscription on every topic
# events that fail a mission at once, naming the publisher of their subject topic
FAULT_CODES = (EventCode.LOCKSTEP_TIMEOUT, EventCode.HINGE_STALL)


class LiveLink:
    """A supervisor's view: heartbeats (/diagnostics: liveness, and the plant's sim time, x and
    temperature once a wall second), controller state, events, the Hop action client and the
    command service. It takes none of the per-tick streams (/clock, /truth/rover_state): they
    cost the graph as much CPU as the plant on this machine."""

    def __init__(self, domain_id: int) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from deprover_control.nodes.common import make_executor
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        self.context = Context()
        rclpy.init(args=[], context=self.context, domain_id=domain_id)
        self.node = Node('mission_orchestrator', context=self.context)
        self.executor = make_executor(self.context)
        self.executor.add_node(self.node)
        self.beats: dict[str, float] = {}
        self._state: ControllerState | None = None
        self.plant: dict[str, str] = {}            # the plant's last heartbeat values
        self.values: dict[str, dict[str, str]] = {}   # every node's last heartbeat values
        self.plant_beats = 0
        self.sim_end_s: float | None = None        # from the plant's SIMULATION_END event
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, COMMAND_QOS)
        self.node.create_subscription(ControllerState, '/controller/state', self._on_state, STATE_QOS)
        self.node.create_subscription(Event, '/events', self._on_event, EVENT_QOS)
        self.start_pub = self.node.create_publisher(Empty, '/mission/start', STATE_QOS)
        self.faults: list = []                     # FAULT_CODES events, in arrival order
        self.hop = ActionClient(self.node, Hop, '/hop', result_service_qos_profile=HOP_RESULT_QOS)
        self.cmd = self.node.create_client(Command, '/controller/command')
        self._results: list = []                   # per queued goal: its result future

    def _on_diag(self, msg) -> None:
        now = time.monotonic()
        for st in msg.status:
            self.beats[st.name] = now
            self.values[st.name] = {kv.key: kv.value for kv in st.values}
            if st.name == 'plant':
                self.plant = {kv.key: kv.value for kv in st.values}
                self.plant_beats += 1

    def _on_event(self, msg) -> None:
        if msg.code in FAULT_CODES:
            self.faults.append(msg)
        elif msg.code == EventCode.SIMULATION_END and msg.source == 'plant':
            values = dict(zip(msg.value_names, msg.values))
            self.sim_end_s = float(values.get('sim_time_s', to_ns(msg.header.stamp) / NS_PER_S))

    def _on_state(self, msg) -> None:
        self._state = msg

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=max(0.0, min(0.02, end - time.monotonic())))

    # ------------------------------------------------------------ liveness
    def missing(self, names) -> list[str]:
        """What the graph still lacks before the mission may start (empty: all there): every
        node's heartbeat, the action server, the controller's state, and both sides of every tick
        topic matched, as the nodes' heartbeats report them (in-process readers counted)."""
        out = [n for n in names if n not in self.beats]
        if not self.hop.server_is_ready():
            out.append('thermal_controller (/hop action server)')
        if self._state is None:
            out.append('thermal_controller (/controller/state)')
        for name in names:
            unmatched = self.values.get(name, {}).get('unmatched_inputs', '')
            if unmatched:
                out.append(f'{name}: no publisher matched yet on {unmatched}')
            out.extend(self._unreached(name))
        return out

    def _unreached(self, name: str) -> list[str]:
        """The node's tick outputs whose writer has not matched every onboard reader and the
        recorder's yet (its heartbeat's matched_readers; a first message would miss them)."""
        reported = self.values.get(name, {}).get('matched_readers')
        if reported is None:
            return []
        counts = dict(item.rsplit('=', 1) for item in reported.split(',') if '=' in item)
        out = []
        for topic in icd.published_by(name):
            need = len(topic.subscribers) + RECORDER
            got = int(counts.get(topic.name, 0))
            if topic.subscribers and got < need:
                out.append(f'{name}: {topic.name} reaches {got} of its {need} readers')
        return out

    def stale_heartbeats(self, timeout_s: float, names) -> list[str]:
        """The nodes among `names` (those the mission started) whose heartbeat is older than the timeout."""
        now = time.monotonic()
        return [n for n in names if n in self.beats and now - self.beats[n] > timeout_s]

    # ------------------------------------------------------------ status
    def state(self) -> ControllerStateId | None:
        if self._state is None or self._state.state not in tuple(ControllerStateId):
            return None
        return ControllerStateId(self._state.state)

    def state_name(self) -> str:
        state = self.state()
        return '?' if state is None else state.name

    def _plant_value(self, key: str) -> float:
        try:
            return float(self.plant[key])
        except (KeyError, ValueError):
            return math.nan

    def com_x(self) -> float:
        """The rover's x at the plant's last heartbeat [m] (NaN before the first)."""
        return self._plant_value('com_x_m')

    def temperature_c(self) -> float:
        return self._plant_value('temperature_c')

    def sim_time_s(self) -> float:
        """Sim time: exact once the plant has ended, else at its last heartbeat [s]."""
        if self.sim_end_s is not None:
            return self.sim_end_s
        t = self._plant_value('sim_time_s')
        return 0.0 if math.isnan(t) else t

    def sim_ended(self) -> bool:
        """The plant reached its sim-time limit: its SIMULATION_END event came, or (should the
        event be lost) its heartbeat says so."""
        return self.sim_end_s is not None or self.plant.get('finished') == 'true'

    def plant_ticking_wall_s(self) -> float | None:
        """The plant's wall time from its first tick to its end, from its final heartbeat (None
        before that beat has come)."""
        if self.plant.get('finished') != 'true':
            return None
        try:
            return float(self.plant['ticking_wall_s'])
        except (KeyError, ValueError):
            return None

    def wait_plant_beat(self, timeout_s: float = 3.0) -> bool:
        """Spin until the plant's next heartbeat (fresh x, T and sim time); False on timeout."""
        n, deadline = self.plant_beats, time.monotonic() + timeout_s
        while self.plant_beats == n and time.monotonic() < deadline:
            self.spin(0.02)
        return self.plant_beats > n

    # ------------------------------------------------------------ commands
    def queue_hops(self, goals: list, mission_name: str) -> tuple[bool, str]:
        """Send every scheduled goal (Hop.Goal) before the first tick, with goal ids derived from
        the mission name and the goal's index (so a rerun records the same bytes); True once the
        controller has accepted them all."""
        import hashlib
        import uuid

        from unique_identifier_msgs.msg import UUID
        futures = []
        for k, goal in enumerate(goals):
            key = uuid.UUID(bytes=hashlib.sha256(f'{mission_name}/hop/{k}'.encode()).digest()[:16])
            futures.append(self.hop.send_goal_async(goal, goal_uuid=UUID(uuid=list(key.bytes))))
            deadline = time.monotonic() + 10.0
            while not futures[-1].done() and time.monotonic() < deadline:   # accepted in order
                self.spin(0.02)
            if not futures[-1].done():
                return False, f'hop {k + 1}: no goal response within 10 s'
            handle = futures[-1].result()
            if not handle.accepted:
                return False, f'hop {k + 1}: rejected by the controller (see /events)'
            self._results.append(handle.get_result_async())
        return True, 'accepted'

    def start(self) -> None:
        """Tell the plant to tick (the goals are queued)."""
        self.start_pub.publish(Empty())

    def hops_done(self) -> int:
        """How many of the queued goals have a result, counted from the first."""
        n = 0
        for f in self._results:
            if not f.done():
                break
            n += 1
        return n

    def hop_result(self, k: int):
        return self._results[k].result().result

    def command_safe(self) -> None:
        if not self.cmd.service_is_ready():
            return
        future = self.cmd.call_async(Command.Request(opcode=int(Opcode.SAFE)))
        deadline = time.monotonic() + 2.0
        while not future.done() and time.monotonic() < deadline:
            self.spin(0.02)

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()

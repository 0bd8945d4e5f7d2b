"""rosbag2 bags (MCAP storage, metadata version 9) of the deprover system, with rosbags.

The typestore is ROS 2 Jazzy's plus deprover_msgs, read from the installed .msg/.srv/.action
files, so every connection carries its full message definition: other ROS 2 tools read the bag
with no project code. Writing fails closed: an existing bag is never overwritten.
"""
from __future__ import annotations

import re
import signal
import struct
import threading
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from deprover_sim import icd

# topic -> (ROS type, QoS class): every ICD topic, recorded by default
TOPICS: dict[str, tuple[str, str]] = {t.name: (t.type, t.qos) for t in icd.TOPICS}
# the Hop action's hidden topics: recorded only when asked (recorder parameter
# include_hidden_topics), as rosbag2 does; their generated type names are not valid message
# names for every decoder. The hop's progress is on ordinary topics: /controller/state, /events.
HIDDEN_TOPICS: dict[str, tuple[str, str]] = {
    '/hop/_action/feedback': ('deprover_msgs/action/Hop_FeedbackMessage', 'command'),
    '/hop/_action/status': ('action_msgs/msg/GoalStatusArray', 'status'),
}
# the scene drawn from the truth (recorder parameter record_scene; not an ICD topic: no node
# publishes it, the recorder writes it, and the live view serves it as foxglove.SceneUpdate)
SCENE_TOPICS: dict[str, tuple[str, str]] = {'/scene': ('visualization_msgs/msg/MarkerArray', 'state')}
ALL_TOPICS: dict[str, tuple[str, str]] = {**TOPICS, **HIDDEN_TOPICS, **SCENE_TOPICS}


class BagError(RuntimeError):
    """A bag cannot be written or read: the message names the path and the problem."""


def _msgs_share() -> Path:
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory('deprover_msgs'))


def _strip(text: str) -> str:
    return '\n'.join(line.split('#', 1)[0].rstrip() for line in text.splitlines())


def project_types(share: Path | None = None) -> dict:
    """rosbags type definitions of every deprover_msgs message, service part and action part."""
    share = share or _msgs_share()
    types: dict = {}
    for path in sorted((share / 'msg').glob('*.msg')):
        types.update(get_types_from_msg(_strip(path.read_text()), f'deprover_msgs/msg/{path.stem}'))
    for path in sorted((share / 'action').glob('*.action')):
        goal, result, feedback = re.split(r'^---\s*$', path.read_text(), flags=re.M)
        name = f'deprover_msgs/action/{path.stem}'
        types.update(get_types_from_msg(_strip(goal), f'{name}_Goal'))
        types.update(get_types_from_msg(_strip(result), f'{name}_Result'))
        types.update(get_types_from_msg(_strip(feedback), f'{name}_Feedback'))
        types.update(get_types_from_msg(f'unique_identifier_msgs/UUID goal_id\n{name}_Feedback feedback',
                                        f'{name}_FeedbackMessage'))
    return types


def project_typestore(share: Path | None = None):
    """Jazzy's typestore with the deprover types registered."""
    store = get_typestore(Stores.ROS2_JAZZY)
    store.register(project_types(share))
    return store


def stamped_first(store, msgtype: str) -> bool:
    """The type's first field is a std_msgs/Header or a builtin_interfaces/Time (so its CDR
    payload starts with the stamp: int32 sec, uint32 nanosec after the 4-byte encapsulation)."""
    from rosbags.typesys.store import Nodetype
    fields = store.fielddefs[msgtype][1]
    if not fields:
        return False
    kind, rest = fields[0][1]
    return kind == Nodetype.NAME and rest in ('std_msgs/msg/Header', 'builtin_interfaces/msg/Time')


def cdr_stamp_ns(data: bytes) -> int:
    """The leading stamp of a CDR payload of a `stamped_first` type [ns]."""
    sec, nsec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return sec * 1_000_000_000 + nsec


def _fields_text(store, msgtype: str) -> tuple[str, list[str]]:
    """ros2msg text of one type's fields, and the complex types it uses."""
    from rosbags.typesys.store import Nodetype
    consts, fields = store.fielddefs[msgtype]
    lines = [f'{ctype} {cname}={cval}' for cname, ctype, cval in consts]
    nested = []

    def spell(desc) -> str:
        kind, rest = desc
        if kind == Nodetype.BASE:
            name, size = rest
            return name if not size else f'{name}<={size}'
        if kind == Nodetype.NAME:
            nested.append(rest)
            return rest.replace('/msg/', '/')
        inner, size = rest
        base = spell(inner)
        if kind == Nodetype.ARRAY:
            return f'{base}[{size}]'
        return f'{base}[<={size}]' if size else f'{base}[]'
    for fname, desc in fields:
        lines.append(f'{spell(desc)} {fname}')
    return '\n'.join(lines), nested


def action_msgdef(store, msgtype: str) -> str:
    """The ros2msg definition (with MSG: blocks for nested types) of an action part type."""
    text, nested = _fields_text(store, msgtype)
    parts, seen = [text], set()
    while nested:
        sub = nested.pop(0)
        if sub in seen:
            continue
        seen.add(sub)
        sub_text, more = _fields_text(store, sub)
        nested.extend(more)
        parts.append('=' * 80 + f'\nMSG: {sub.replace("/msg/", "/")}\n{sub_text}')
    return '\n'.join(parts)


@dataclass
class TopicCount:
    topic: str
    msgtype: str
    count: int = 0


CHUNK_SPAN_NS = 1_000_000_000     # a chunk is closed and flushed once it spans this much log time
# an MCAP Message record: opcode u8, record length u64, then channel id u16, sequence u32, log
# time u64, publish time u64 and the payload (rosbags writes sequence 0 and log = publish time)
_MESSAGE_HEAD = struct.Struct('<BQHIQQ')
_MESSAGE_OPCODE = 0x05
_MESSAGE_FIXED_BYTES = 2 + 4 + 8 + 8
_MESSAGE_RECORD_BYTES = 1 + 8 + _MESSAGE_FIXED_BYTES    # a record less its payload
_ROSBAGS_CHUNK_LIMIT = 2**20     # rosbags closes a chunk once it holds more bytes than this
DEFERRED_SIGNALS = {signal.SIGINT, signal.SIGTERM}


@contextmanager
def signals_deferred():
    """SIGINT/SIGTERM held off while records are written: the nodes turn them into
    KeyboardInterrupt, which must not land between the parts of an MCAP record (a half-written
    record misaligns the file; a chunk closed twice duplicates messages). Python runs signal
    handlers in the main thread whichever thread the OS delivered the signal to (rclpy's DDS
    threads included), so the handlers are swapped for one that only notes the signal; the
    noted signals go to the handlers that were there on exit."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    old = {sig: signal.signal(sig, lambda signum, frame: caught.append(signum)) for sig in DEFERRED_SIGNALS}
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)
        for sig in caught:
            handler = old[sig]
            if callable(handler):
                handler(sig, None)
            elif handler != signal.SIG_IGN:
                signal.raise_signal(sig)         # the default action, now


class BagWriter:
    """Open a new MCAP bag; `write(topic, t_ns, cdr_bytes)`; `close()` (idempotent).

    Crash-safe: a chunk is closed and flushed to the file once its messages span CHUNK_SPAN_NS
    of log (sim) time, and by `flush()` (the recorder calls it every second of wall time), so a
    writer killed at any moment leaves complete chunks up to the last second; `salvage` and
    `scripts/deprover recover` rebuild a closed bag from them. Messages wait in a list until
    their chunk is written (the open chunk was in memory before too): a message costs one
    append, and the chunk's records are packed at once, the bytes rosbags' writer would give."""

    def __init__(self, path: Path, topics: dict[str, tuple[str, str]] = TOPICS, typestore=None) -> None:
        self.path = Path(path)
        if self.path.exists():
            raise BagError(f'{self.path} exists: refusing to overwrite a bag (choose another --out)')
        self.path.parent.mkdir(parents=True, exist_ok=True)
        store = typestore or project_typestore()
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.open()
        self.connections = {}
        self.counts: dict[str, TopicCount] = {}
        for topic, (msgtype, _) in topics.items():
            if '/action/' in msgtype:
                # rosbags writes definitions of /msg/ types only; an action part's is spelled out
                self.connections[topic] = self.writer.add_connection(
                    topic, msgtype, msgdef=action_msgdef(store, msgtype), rihs01=store.hash_rihs01(msgtype))
            else:
                self.connections[topic] = self.writer.add_connection(topic, msgtype, typestore=store)
            self.counts[topic] = TopicCount(topic, msgtype)
        self.stamped = {topic: stamped_first(store, msgtype) for topic, (msgtype, _) in topics.items()}
        self._channel_ids = {topic: conn.id for topic, conn in self.connections.items()}
        self._topic_of = {cid: topic for topic, cid in self._channel_ids.items()}
        self._pending: list[tuple[int, int, bytes]] = []      # (channel id, log time, CDR) not yet in a chunk
        self._recount_pending()
        self.latest_stamp_ns = 0
        self.closed = False
        self._storage().bio.flush()            # the file's header on disk at once

    def record(self, topic: str, data: bytes) -> None:
        """Write one received message, logged at its own stamp (sim time: the same log times on
        every rerun), or, for a type without a leading stamp (the action's feedback and status),
        at the latest stamp recorded (that one depends on the arrival order across topics)."""
        if self.stamped[topic]:
            t_ns = cdr_stamp_ns(data)
            if t_ns > self.latest_stamp_ns:
                self.latest_stamp_ns = t_ns
        else:
            t_ns = self.latest_stamp_ns
        self.write(topic, t_ns, data)

    def write(self, topic: str, t_ns: int, data: bytes) -> None:
        """Queue one message for the open chunk (one list append: a signal cannot split it).
        The chunk is written, closed and flushed once its messages span CHUNK_SPAN_NS or its
        records pass rosbags' 1 MiB (where rosbags' writer closed it: the same chunks)."""
        if self.closed:
            return
        t_ns = int(t_ns)
        cid = self._channel_ids[topic]
        self._pending.append((cid, t_ns, data))
        self._pending_count[cid] += 1
        self._pending_bytes += _MESSAGE_RECORD_BYTES + len(data)
        span = self._pending_span
        if t_ns < span[0]:
            span[0] = t_ns
        if t_ns > span[1]:
            span[1] = t_ns
        if span[1] - span[0] >= CHUNK_SPAN_NS or self._pending_bytes > _ROSBAGS_CHUNK_LIMIT:
            self.flush()

    def pending_counts(self) -> dict[str, int]:
        """Messages per topic received and not yet in a chunk."""
        return {topic: self._pending_count[cid] for topic, cid in self._channel_ids.items()}

    def _storage(self):
        # rosbags' MCAP writer (rosbags pinned in requirements.txt): its open chunk and file
        return self.writer.storage

    def _write_pending(self) -> None:
        """The queued messages into the open chunk: the same records, index entries and
        statistics as rosbags' `Writer.write` (tests/sim/test_bag_log_times.py), packed a batch
        at a time; a chunk past rosbags' 1 MiB limit is closed as rosbags closes it. Called with
        signals deferred; should it raise, the messages not yet written stay queued."""
        if not self._pending:
            return
        storage, writer = self._storage(), self.writer
        written = 0
        try:
            while written < len(self._pending):
                count, full = self._write_batch(written)
                written += count                  # (in the chunk: never written twice)
                if full:
                    storage.close_chunk()
        finally:
            del self._pending[:written]          # (empty unless the loop raised)
            self._recount_pending()
            # the writer's own statistics (metadata.yaml) are those of the storage's records
            writer.min_timestamp, writer.max_timestamp = storage.message_start_time, storage.message_end_time

    def _recount_pending(self) -> None:
        """The queue's per-channel counts, record bytes and log-time span, from the queue."""
        self._pending_count = dict.fromkeys(self._topic_of, 0)   # channel id -> messages queued
        for cid, _, _ in self._pending:
            self._pending_count[cid] += 1
        self._pending_bytes = sum(_MESSAGE_RECORD_BYTES + len(d) for _, _, d in self._pending)   # [bytes]
        self._pending_span = [min((t for _, t, _ in self._pending), default=2**63 - 1),   # [ns]
                              max((t for _, t, _ in self._pending), default=0)]

    def _write_batch(self, start: int) -> tuple[int, bool]:
        """Message records of the queue from `start` into the open chunk in one write, up to the
        one that takes the chunk past rosbags' limit, with rosbags' index entries and
        statistics: how many were written, and whether the chunk is full (to be closed)."""
        storage = self._storage()
        chunk, pending, pack = storage.chunk, self._pending, _MESSAGE_HEAD.pack
        pos = chunk.bio.tell()
        parts, index = [], []
        end = start
        while end < len(pending):
            cid, t_ns, data = pending[end]
            end += 1
            parts.append(pack(_MESSAGE_OPCODE, _MESSAGE_FIXED_BYTES + len(data), cid, 0, t_ns, t_ns))
            parts.append(data)
            index.append((cid, t_ns, pos))
            pos += _MESSAGE_RECORD_BYTES + len(data)
            if pos > _ROSBAGS_CHUNK_LIMIT:
                break
        chunk.bio.write(b''.join(parts))
        times = [t for _, t, _ in index]
        first, last = min(times), max(times)
        storage.message_start_time = min(first, storage.message_start_time)
        storage.message_end_time = max(last, storage.message_end_time)
        chunk.message_start_time = min(first, chunk.message_start_time)
        chunk.message_end_time = max(last, chunk.message_end_time)
        msgs, stats, counts, topic_of = chunk.msgs, storage.channel_stats, self.writer.counts, self._topic_of
        for cid, t_ns, offset in index:
            msgs[cid].append((t_ns, offset))
            stats[cid] += 1
            counts[cid] += 1
            self.counts[topic_of[cid]].count += 1
        return end - start, pos > _ROSBAGS_CHUNK_LIMIT

    def flush(self) -> None:
        """Write the queued messages, close the open chunk (if it holds a message) and push the
        file to the OS, so that it survives the process."""
        if self.closed:
            return
        with signals_deferred():
            self._write_pending()
            storage = self._storage()
            if storage.chunk.msgs:
                storage.close_chunk()
            storage.bio.flush()

    def close(self) -> None:
        if not self.closed:
            with signals_deferred():
                self._write_pending()
                self.closed = True
                self.writer.close()

"""Reading and recovering a bag whose recorder died before closing it (no metadata.yaml, no
MCAP summary), the role of `ros2 bag reindex`.

The MCAP file of such a bag holds complete chunks up to the last one the writer flushed (the
recorder closes a chunk at least every second of sim time and of wall time), then a cut tail.
`scan_mcap` parses every complete record (MCAP v0: opcode u8, length u64, body; strings
u32-length-prefixed), inside uncompressed chunks too, and says where the file was cut;
`salvage` writes the messages into a new, properly closed bag. What was still in the writer's
open chunk is lost.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

from deprover_sim.recording.bag import ALL_TOPICS, TOPICS, BagError, BagWriter

MAGIC = b'\x89MCAP0\r\n'
OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK, OP_FOOTER = 0x03, 0x04, 0x05, 0x06, 0x02


def _string(buf: bytes, i: int) -> tuple[str, int]:
    n = struct.unpack_from('<I', buf, i)[0]
    return buf[i + 4:i + 4 + n].decode(), i + 4 + n


def _records(buf: bytes, i: int = 0):
    """(offset, opcode, body) of every complete record from offset i."""
    while i + 9 <= len(buf):
        op, n = buf[i], struct.unpack_from('<Q', buf, i + 1)[0]
        if i + 9 + n > len(buf):
            return
        yield i, op, buf[i + 9:i + 9 + n]
        i += 9 + n


@dataclass
class Scan:
    """What an MCAP file holds, read record by record."""

    size_bytes: int
    readable_bytes: int = 0                        # end of the last complete top-level record
    closed: bool = False                           # it has its footer (the writer closed it)
    chunks: int = 0
    skipped_chunks: int = 0                        # compressed chunks (not written by this recorder)
    schemas: dict[int, str] = field(default_factory=dict)                  # id -> type name
    channels: dict[int, tuple[str, int]] = field(default_factory=dict)     # id -> (topic, schema id)
    messages: list[tuple[str, int, bytes]] = field(default_factory=list)   # (topic, log time ns, CDR)

    def msgtype(self, topic: str) -> str | None:
        """The ROS type of a topic: the ICD's, else the channel's schema name."""
        if topic in ALL_TOPICS:
            return ALL_TOPICS[topic][0]
        for name, schema in self.channels.values():
            if name == topic:
                return self.schemas.get(schema)
        return None

    def damage(self) -> str | None:
        """One line on what was cut, None for a closed file."""
        if self.closed:
            return None
        last = max((t for _, t, _ in self.messages), default=None)
        upto = f', messages up to t = {last / 1e9:.3f} s' if last is not None else ''
        skipped = f'; {self.skipped_chunks} compressed chunks not read' if self.skipped_chunks else ''
        return (f'the MCAP file was not closed (its writer died): {self.readable_bytes:,} of {self.size_bytes:,} '
                f'bytes readable in {self.chunks} complete chunks{upto}; '
                f'{self.size_bytes - self.readable_bytes:,} bytes cut{skipped}')


def scan_mcap(path: Path) -> Scan:
    """Every complete record of the MCAP file at `path` (BagError if it is not MCAP)."""
    data = Path(path).read_bytes()
    if len(data) < len(MAGIC) and MAGIC.startswith(data):
        return Scan(size_bytes=len(data))              # cut before its first record: nothing to read
    if not data.startswith(MAGIC):
        raise BagError(f'{path}: not an MCAP file')
    scan = Scan(size_bytes=len(data), readable_bytes=len(MAGIC))

    def take(op: int, body: bytes) -> None:
        if op == OP_SCHEMA:
            sid = struct.unpack_from('<H', body, 0)[0]
            scan.schemas[sid] = _string(body, 2)[0]
        elif op == OP_CHANNEL:
            cid, sid = struct.unpack_from('<HH', body, 0)
            scan.channels[cid] = (_string(body, 4)[0], sid)
        elif op == OP_MESSAGE:
            cid, _, log_time, _ = struct.unpack_from('<HIQQ', body, 0)
            if cid in scan.channels:
                scan.messages.append((scan.channels[cid][0], log_time, bytes(body[22:])))

    for offset, op, body in _records(data, len(MAGIC)):
        scan.readable_bytes = offset + 9 + len(body)
        if op == OP_CHUNK:
            compression, j = _string(body, 28)
            if compression:
                scan.skipped_chunks += 1
                continue
            scan.chunks += 1
            records_len = struct.unpack_from('<Q', body, j)[0]
            for _, inner_op, inner in _records(body[j + 8:j + 8 + records_len]):
                take(inner_op, inner)
        elif op == OP_FOOTER:
            scan.closed = data.endswith(MAGIC)
        else:
            take(op, body)
    return scan


def scan_bag(bag: Path) -> Scan:
    """`scan_mcap` of the bag folder's MCAP file (BagError if there is none)."""
    bag = Path(bag)
    files = sorted(bag.glob('*.mcap'))
    if not files:
        raise BagError(f'{bag}: no MCAP file in the bag folder')
    return scan_mcap(files[0])


def salvage(bag: Path) -> tuple[Path, int]:
    """Rewrite the readable part of an unclosed bag as `<bag>` (the original kept as
    `<bag>.unclosed`); (path, messages recovered). BagError if nothing can be read."""
    bag = Path(bag)
    scan = scan_bag(bag)
    if not scan.messages:
        raise BagError(f'{bag}: nothing readable to salvage')
    kept = bag.with_name(bag.name + '.unclosed')
    if kept.exists():
        raise BagError(f'{kept} exists: refusing to overwrite an earlier recovery')
    bag.rename(kept)
    recorded = {topic for topic, _, _ in scan.messages}       # the hidden topics only if they were recorded
    writer = BagWriter(bag, {t: v for t, v in ALL_TOPICS.items() if t in TOPICS or t in recorded})
    written = 0
    try:
        for topic, t_ns, raw in sorted(scan.messages, key=lambda m: m[1]):
            if topic in writer.connections:
                writer.write(topic, t_ns, raw)
                written += 1
    finally:
        writer.close()
    return bag, written

"""Salvage a bag whose recorder died before closing it (no metadata.yaml, no MCAP summary).

The MCAP file of such a bag holds complete chunks up to the last one the writer flushed, then a
truncated tail. Every complete (uncompressed) chunk is parsed record by record (MCAP v0:
opcode u8, length u64, body; strings u32-length-prefixed) and its messages are written into a
new, properly closed bag beside it. What was still in the writer's open chunk is lost.
"""
from __future__ import annotations

import struct
from pathlib import Path

from deprover_sim.recording.bag import TOPICS, BagError, BagWriter

MAGIC = b'\x89MCAP0\r\n'
OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 0x04, 0x05, 0x06


def _string(buf: bytes, i: int) -> tuple[str, int]:
    n = struct.unpack_from('<I', buf, i)[0]
    return buf[i + 4:i + 4 + n].decode(), i + 4 + n


def _records(buf: bytes, i: int = 0):
    """(opcode, body) of every complete record from offset i."""
    while i + 9 <= len(buf):
        op, n = buf[i], struct.unpack_from('<Q', buf, i + 1)[0]
        if i + 9 + n > len(buf):
            return
        yield op, buf[i + 9:i + 9 + n]
        i += 9 + n


def salvage(bag: Path) -> tuple[Path, int]:
    """Rewrite the readable part of an unclosed bag as `<bag>` (the original kept as
    `<bag>.unclosed`); (path, messages recovered). BagError if nothing can be read."""
    bag = Path(bag)
    files = sorted(bag.glob('*.mcap'))
    if not files or not files[0].read_bytes().startswith(MAGIC):
        raise BagError(f'{bag}: no MCAP file to salvage')
    data = files[0].read_bytes()
    channels: dict[int, str] = {}
    messages: list[tuple[str, int, bytes]] = []

    def take(op: int, body: bytes) -> None:
        if op == OP_CHANNEL:
            cid = struct.unpack_from('<H', body, 0)[0]
            topic, _ = _string(body, 4)
            channels[cid] = topic
        elif op == OP_MESSAGE:
            cid, _, log_time, _ = struct.unpack_from('<HIQQ', body, 0)
            if cid in channels:
                messages.append((channels[cid], log_time, bytes(body[22:])))

    for op, body in _records(data, len(MAGIC)):
        if op == OP_CHUNK:
            compression, j = _string(body, 28)
            if compression:
                continue                      # only uncompressed chunks (the writer's default)
            records_len = struct.unpack_from('<Q', body, j)[0]
            for inner_op, inner in _records(body[j + 8:j + 8 + records_len]):
                take(inner_op, inner)
        else:
            take(op, body)
    if not messages:
        raise BagError(f'{bag}: nothing readable to salvage')
    kept = bag.with_name(bag.name + '.unclosed')
    bag.rename(kept)
    writer = BagWriter(bag)
    try:
        for topic, t_ns, raw in messages:
            if topic in TOPICS:
                writer.write(topic, t_ns, raw)
    finally:
        writer.close()
    return bag, len(messages)

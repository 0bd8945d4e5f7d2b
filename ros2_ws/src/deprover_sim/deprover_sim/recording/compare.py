"""Are two recorded runs the same? Per-publisher message streams, byte for byte.

A stream is the sequence of serialised messages of one topic from one publisher, in the order
recorded. Each topic has one publisher except /events (every node: split by its `source`); the
interleaving of different publishers and the recorder's receive stamps depend on the wall
clock, the streams do not. /diagnostics (wall-clock heartbeats) is left out.

Bytes are compared canonically: each recorded message is deserialised and serialised again
(rosbags CDR, zero padding). The middleware's own serialiser leaves the alignment padding of a
message uninitialised (stale bytes of earlier strings), so two messages with equal fields can
differ in their raw recorded bytes; every field's bytes are compared, the padding is not.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from deprover_sim.recording.bag import BagError

WALL_CLOCK_TOPICS = ('/diagnostics',)


def streams(path: Path) -> dict[str, list[bytes]]:
    """stream name (topic, or '/events:<source>') -> serialised messages in recorded order."""
    from rosbags.highlevel import AnyReader
    path = Path(path)
    if not (path / 'metadata.yaml').exists():
        raise BagError(f'{path}: not a rosbag2 bag (no metadata.yaml)')
    out: dict[str, list[bytes]] = {}
    with AnyReader([path]) as reader:
        store = reader.typestore
        conns = [c for c in reader.connections if c.topic not in WALL_CLOCK_TOPICS]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            name = f'/events:{msg.source}' if conn.topic == '/events' else conn.topic
            out.setdefault(name, []).append(bytes(store.serialize_cdr(msg, conn.msgtype)))
    return out


@dataclass
class Comparison:
    identical: bool
    streams: int = 0
    messages: int = 0
    differences: list[str] = field(default_factory=list)     # first difference per stream


def compare(a: Path, b: Path) -> Comparison:
    """Compare the streams of two bags; the report names each stream that differs and where."""
    sa, sb = streams(a), streams(b)
    diffs = []
    for name in sorted(set(sa) | set(sb)):
        xa, xb = sa.get(name, []), sb.get(name, [])
        if xa == xb:
            continue
        k = next((i for i, (p, q) in enumerate(zip(xa, xb)) if p != q), min(len(xa), len(xb)))
        diffs.append(f'{name}: {len(xa)} vs {len(xb)} messages, first difference at message {k}')
    return Comparison(not diffs, len(set(sa) | set(sb)), sum(len(v) for v in sa.values()), diffs)

"""Assemble the inputs of one control tick by their stamps (deterministic lockstep).

Messages of different topics arrive in any order. A node that needs several per-tick inputs
(for example imu and contact switches) registers them as required channels; `add` returns the
ticks that have become complete, oldest first. A tick that is still incomplete when a newer one
completes is released too, marked partial (a lost best-effort sample must not stall the chain).
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Tick:
    stamp_ns: int
    inputs: dict[str, object] = field(default_factory=dict)
    partial: bool = False


class TickAssembler:
    """Collect required channels per stamp; release complete ticks in stamp order."""

    def __init__(self, required: tuple[str, ...], max_pending: int = 64,
                 extra_required=None) -> None:
        """`extra_required(stamp_ns)` names channels required only at some stamps (a sensor
        sampled slower than the control rate)."""
        self.required = tuple(required)
        self.extra_required = extra_required
        self.max_pending = max_pending
        self._pending: dict[int, dict[str, object]] = {}
        self.last_released_ns = -1
        self.dropped_late = 0

    def _required(self, stamp_ns: int) -> tuple[str, ...]:
        if self.extra_required is None:
            return self.required
        return self.required + tuple(self.extra_required(stamp_ns))

    def add(self, channel: str, stamp_ns: int, value: object) -> list[Tick]:
        """Add one input; return the ticks released by it (maybe none)."""
        if stamp_ns <= self.last_released_ns:
            self.dropped_late += 1
            return []
        self._pending.setdefault(stamp_ns, {})[channel] = value
        complete = [s for s, d in self._pending.items() if all(c in d for c in self._required(s))]
        if not complete and len(self._pending) <= self.max_pending:
            return []
        newest = max(complete) if complete else max(self._pending)
        out = []
        for s in sorted(k for k in self._pending if k <= newest):
            d = self._pending.pop(s)
            out.append(Tick(s, d, partial=not all(c in d for c in self._required(s))))
        self.last_released_ns = newest
        return out

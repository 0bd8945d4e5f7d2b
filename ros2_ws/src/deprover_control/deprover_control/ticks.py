"""Assemble the inputs of one control tick by their stamps (deterministic lockstep).

Messages of different topics arrive in any order. A node that needs several per-tick inputs
(for example imu and contact switches) registers them as required channels; `add` returns the
ticks that have become complete, oldest first. A tick that is still incomplete when a newer one
completes is released too, marked partial (a lost best-effort sample must not stall the chain).

Strict lockstep: an incomplete tick is waited for. `expire(now)` releases, marked partial with
the channels it lacks, a tick whose first input arrived more than `deadline_s` of the caller's
wait clock ago: a fault the node reports, never a silent substitute. `sample_due` says at which
ticks a sensor sampled slower than the control rate has a sample, from sim time alone.
"""
from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class Tick:
    stamp_ns: int
    inputs: dict[str, object] = field(default_factory=dict)
    partial: bool = False
    missing: tuple[str, ...] = ()          # required channels it lacks (partial ticks)


def sample_due(prev_ns: int | None, now_ns: int, period_ns: int) -> bool:
    """A sensor of this period has a sample at the tick `now` if a multiple of its period lies
    in (prev, now] (the first tick, prev None, always has one) [ns]."""
    return prev_ns is None or now_ns // period_ns > prev_ns // period_ns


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
        self._first_seen: dict[int, float] = {}
        self.excused: set[str] = set()     # required channels lost (timed out): not waited for until back
        self.last_released_ns = -1
        self.dropped_late = 0

    def _required(self, stamp_ns: int) -> tuple[str, ...]:
        req = self.required if self.extra_required is None else self.required + tuple(self.extra_required(stamp_ns))
        return tuple(c for c in req if c not in self.excused) if self.excused else req

    def add(self, channel: str, stamp_ns: int, value: object, now: float = 0.0) -> list[Tick]:
        """Add one input (arrived at wait-clock time `now`); return the ticks released by it."""
        self.excused.discard(channel)          # a lost channel is back
        if stamp_ns <= self.last_released_ns:
            self.dropped_late += 1
            return []
        self._pending.setdefault(stamp_ns, {})[channel] = value
        self._first_seen.setdefault(stamp_ns, now)
        if len(self._pending) == 1:          # one tick in flight (lockstep): only it can be complete
            d = self._pending[stamp_ns]
            complete = [stamp_ns] if all(c in d for c in self._required(stamp_ns)) else []
        else:
            complete = [s for s, d in self._pending.items() if all(c in d for c in self._required(s))]
        if not complete and len(self._pending) <= self.max_pending:
            return []
        newest = max(complete) if complete else max(self._pending)
        return self._release(newest)

    def _release(self, upto_ns: int) -> list[Tick]:
        out = []
        for s in sorted(k for k in self._pending if k <= upto_ns):
            d = self._pending.pop(s)
            self._first_seen.pop(s, None)
            missing = tuple(c for c in self._required(s) if c not in d)
            lacking = missing or any(c not in d for c in self.excused)     # an excused channel is absent too
            out.append(Tick(s, d, partial=bool(lacking), missing=missing))
        self.last_released_ns = max(self.last_released_ns, upto_ns)
        return out

    def expire(self, now: float, deadline_s: float) -> list[Tick]:
        """Ticks whose first input came more than deadline_s before `now` (with every older
        pending tick), released partial with their missing channels; those channels are then
        excused (not waited for) until a message of theirs arrives again."""
        late = [s for s, t in self._first_seen.items() if now - t > deadline_s]
        out = self._release(max(late)) if late else []
        for tick in out:
            self.excused.update(tick.missing)
        return out

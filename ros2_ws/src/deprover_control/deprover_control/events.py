"""Events raised by the pure cores: severity, code, named values, text (published by the nodes
as deprover_msgs/Event)."""
from __future__ import annotations

from dataclasses import dataclass

from deprover_control.enums import EventCode, Severity
from deprover_control.units import NS_PER_S


@dataclass(frozen=True)
class CoreEvent:
    severity: Severity
    code: EventCode
    text: str
    values: tuple[tuple[str, float], ...] = ()
    subject: str = ''                  # what it is about (a topic), '' if nothing in particular

    @classmethod
    def of(cls, severity: Severity, code: EventCode, text: str, subject: str = '', **values: float) -> 'CoreEvent':
        return cls(severity, code, text, tuple((k, float(v)) for k, v in values.items()), subject)

    def value(self, name: str) -> float:
        return dict(self.values)[name]


def lockstep_timeout(topic: str, stamp_ns: int, waited_s: float) -> CoreEvent:
    """A tick's input did not come within the wait: a fault, reported, never papered over."""
    return CoreEvent.of(Severity.WARNING_HI, EventCode.LOCKSTEP_TIMEOUT,
                        f'lockstep timeout: no {topic} for the tick at t = {stamp_ns / NS_PER_S:.3f} s within '
                        f'{waited_s:g} s of wall time', subject=topic, stamp_s=stamp_ns / NS_PER_S, waited_s=waited_s)

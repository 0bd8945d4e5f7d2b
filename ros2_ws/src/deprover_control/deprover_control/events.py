"""Events raised by the pure cores: severity, code, named values, text (published by the nodes
as deprover_msgs/Event)."""
from __future__ import annotations

from dataclasses import dataclass

from deprover_control.enums import EventCode, Severity


@dataclass(frozen=True)
class CoreEvent:
    severity: Severity
    code: EventCode
    text: str
    values: tuple[tuple[str, float], ...] = ()

    @classmethod
    def of(cls, severity: Severity, code: EventCode, text: str, **values: float) -> 'CoreEvent':
        return cls(severity, code, text, tuple((k, float(v)) for k, v in values.items()))

    def value(self, name: str) -> float:
        return dict(self.values)[name]

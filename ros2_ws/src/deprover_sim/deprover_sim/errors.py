"""Exceptions of deprover_sim, one per concern."""
from __future__ import annotations


class UsageError(ValueError):
    """Bad user input (a parameter, a file, a command): the message names the field and the valid range."""


class ParameterError(UsageError):
    """A physical parameter is outside its allowed range. `field` and `bounds` (lo, hi, '[' or
    '(', ']' or ')'), when given, let a front end restate it in its own flags and units; `note`
    says what the range depends on."""

    def __init__(self, message: str, field: str | None = None, bounds: tuple | None = None,
                 note: str = '') -> None:
        super().__init__(message)
        self.field, self.bounds, self.note = field, bounds, note


class SimulationError(RuntimeError):
    """The integration failed (step size collapsed, non-finite state)."""

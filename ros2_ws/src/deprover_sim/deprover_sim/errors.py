"""Exceptions of deprover_sim, one per concern."""
from __future__ import annotations


class UsageError(ValueError):
    """Bad user input (a parameter, a file, a command): the message names the field and the valid range."""


class ParameterError(UsageError):
    """A physical parameter is outside its allowed range."""


class SimulationError(RuntimeError):
    """The integration failed (step size collapsed, non-finite state)."""

"""Errors raised by the heat solver (plain exceptions; the CLI maps them to exit codes)."""


class ThermalInstability(FloatingPointError):
    """The heat solver produced a non-finite temperature.

    The message says when (simulated time and step). A FloatingPointError, so callers that
    caught the bare error before keep catching it."""

    def __init__(self, message: str, *, time: float | None = None, step: int | None = None):
        super().__init__(message)
        self.time = time
        self.step = step

"""SIGINT and SIGTERM as requests to stop where a run can keep its work.

:func:`handlers` installs the handlers (the CLI does, in its main thread: Python takes signals
there only). A first signal records a stop request. Between :func:`defer` and :func:`undefer` (the DEM's drive,
coupling.stages.dem) nothing is raised: the DEM's state is only consistent between steps, so the
drive looks at the request at the end of each drive period, writes its checkpoint there and
raises :class:`Interrupted`. Anywhere else (settling, the heat and sound stages, writing the
outputs, a sweep's main process) there is no state to save, and the handler raises
:class:`Interrupted` at once; a second signal always does, for a user who will not wait for
the period to end.

The request is a plain per-process flag, so a thread (a dask worker's task) sees a request
that its process's main thread, or a call from the sweep's client, made with :func:`request`.
"""

from __future__ import annotations

from contextlib import contextmanager
import os
import signal
import sys
import threading

SIGNALS = (signal.SIGINT, signal.SIGTERM)
_state = {"signum": None, "deferring": 0}


class Interrupted(KeyboardInterrupt):
    """A run stopped by a signal. ``checkpoint``: where its state was saved (None: nowhere)."""

    def __init__(self, signum: int, checkpoint=None):
        super().__init__(signum, checkpoint)
        self.signum, self.checkpoint = int(signum), checkpoint

    @property
    def signal_name(self) -> str:
        return signal.Signals(self.signum).name

    @property
    def exit_status(self) -> int:
        """128 + the signal's number, as a shell reports a process the signal killed (130, 143)."""
        return 128 + self.signum

    def __reduce__(self):
        return (type(self), (self.signum, self.checkpoint))


def request(signum: int) -> None:
    """Ask the run in this process to stop at its next checkpoint."""
    _state["signum"] = int(signum)


def requested() -> int | None:
    """The signal number of a pending stop request, else None."""
    return _state["signum"]


def clear() -> None:
    _state["signum"] = None


def defer() -> None:
    """Begin a block whose caller honours a stop request itself, at a consistent state
    (end it with :func:`undefer`, in a ``finally``)."""
    _state["deferring"] += 1


def undefer() -> None:
    _state["deferring"] -= 1


def _handler(signum, frame):
    first = _state["signum"] is None
    request(signum)
    if first and _state["deferring"]:
        if sys.stderr is not None and sys.stderr.isatty():
            # os.write, not print: the signal may have come in the middle of a print to stderr
            os.write(2, f"\n{signal.Signals(signum).name}: stopping at the end of this drive period to write "
                        "a checkpoint (send it again to stop at once)\n".encode())
        return
    raise Interrupted(signum)


@contextmanager
def handlers():
    """SIGINT and SIGTERM handled as above for the block (a no-op outside the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _handler) for s in SIGNALS}
    clear()
    try:
        yield
    finally:
        for s, h in previous.items():
            signal.signal(s, h)
        clear()

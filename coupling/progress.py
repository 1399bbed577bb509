"""What a run says while it works: tqdm bars in a terminal, log lines without one.

The stages report through one callable, ``progress(stage, *info)``:

* ``progress("settle", phase, time, ke_ratio)`` while a new bed settles (no known total);
* ``progress(stage, k, total, time)`` after step ``k`` of ``total`` of a stage with a count
  (``transient`` and ``analysis`` periods, ``heat`` steps, ``sound field`` windows);
* ``progress(stage, k, total, time, note)`` for an "auto" stage: ``total`` is its cap until
  it stops, then ``k`` (the stage ends early); ``note`` says where its test stands (for the
  window: the current interval of the input power and the target).

:class:`Progress` draws one bar per stage when ``bars`` is true (stderr is a terminal);
otherwise it logs through the ``graindamp`` logger at INFO: a line when a stage starts,
one per tenth of its count or per ``every`` seconds, whichever comes first, each with the
estimated time left, and one when it ends. Loggers are silent until configured: the CLI
does that with :func:`configure_logging`, a notebook with ``logging.basicConfig``.
"""

from __future__ import annotations

import logging
import sys
import time as _time
import warnings

log = logging.getLogger("graindamp")

UNITS = {"heat": "step", "sound field": "window"}


def _eta(seconds: float) -> str:
    if seconds != seconds or seconds == float("inf"):
        return "?"
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


class _Stage:
    """Log-line state of one counted stage."""

    def __init__(self, total: int, k: int, now: float):
        self.total = total
        self.k0 = k  # the rate is timed from the first report (a resumed stage starts late)
        self.started = now
        self.last_line = now
        self.next_tenth = 1


class Progress:
    """``progress(stage, *info)`` for run_case: bars in a terminal, else log lines (module docstring)."""

    def __init__(self, bars: bool, every: float = 60.0, clock=_time.monotonic, enabled: bool = True):
        self.enabled = enabled  # False: says nothing (a sweep worker's run, progress=False)
        self.bars_enabled = bars
        self.every = every
        self.clock = clock
        self.bars = {}
        self.stages = {}
        self.settle_last = None

    def __call__(self, stage, *info):
        if not self.enabled:
            return
        if self.bars_enabled:
            self._bar(stage, *info)
        elif stage == "settle":
            self._settle_line(*info)
        else:
            self._line(stage, *info)

    # ------------------------------------------------------------------ terminal
    def _bar(self, stage, *info):
        from tqdm import tqdm
        # a tqdm bar has no truth value while its total is unknown (the settle bar's): look
        # bars up by key, never with `bars.get(stage) or ...`
        if stage == "settle":
            phase, t, ratio = info
            if stage not in self.bars:
                self.bars[stage] = tqdm(desc="settle", unit="ms", bar_format="{desc}: {postfix}", file=sys.stderr)
            self.bars[stage].set_postfix_str(f"{phase} t = {t * 1e3:.0f} ms, KE/(N m g d) = {ratio:.2e}")
            return
        k, total, t, *note = info
        if stage not in self.bars:
            self.bars[stage] = tqdm(desc=stage, total=total, file=sys.stderr, unit=UNITS.get(stage, "period"))
        bar = self.bars[stage]
        if bar.total != total:  # an auto stage that stopped before its cap
            bar.total = total
        if note:
            bar.set_postfix_str(note[0], refresh=False)
        bar.update(1)
        if k == total:
            bar.close()

    # ------------------------------------------------------------------ log lines
    def _settle_line(self, phase, t, ratio):
        now = self.clock()
        if self.settle_last is None:
            log.info("settle: settling a new bed (it is cached for later runs)")
            self.settle_last = now
        elif now - self.settle_last >= self.every:
            log.info("settle: %s phase, t = %.0f ms, KE/(N m g d) = %.2e", phase, t * 1e3, ratio)
            self.settle_last = now

    def _line(self, stage, k, total, t, note=None):
        now = self.clock()
        unit = UNITS.get(stage, "period")
        st = self.stages.get(stage)
        if st is None:
            st = self.stages[stage] = _Stage(total, k, now)
            log.info("%s: %s %ss", stage, f"auto, at most {total}" if note is not None else total, unit)
        tenth = k * 10 // max(total, 1)
        if k == total or tenth >= st.next_tenth or now - st.last_line >= self.every:
            rate = (now - st.started) / (k - st.k0) if k > st.k0 else float("nan")
            if note is not None:  # an auto stage: its end is its test's, not a count's
                tail = " (stopped)" if k == total else f" of at most {total}"
                log.info("%s: %d %ss done%s; %s", stage, k, unit, tail, note)
                st.last_line = now
                st.next_tenth = tenth + 1
                return
            left = "" if k == total else f", about {_eta(rate * (total - k))} left"
            log.info("%s: %d of %d %ss done (%.0f %%)%s", stage, k, total, unit, 100 * k / max(total, 1), left)
            st.last_line = now
            st.next_tenth = tenth + 1

    def close(self):
        for b in self.bars.values():
            b.close()


class _Formatter(logging.Formatter):
    def format(self, record):
        text = record.getMessage()
        if record.levelno >= logging.WARNING:
            return f"{record.levelname.lower()}: {text}"
        return text


def one_line_warning(message, category, filename, lineno, file=None, line=None):
    """``warnings.showwarning`` that logs ``warning: <message>`` as one line."""
    # a user reads what is wrong, not where in graindamp the warning was raised
    log.warning("%s", " ".join(str(message).split()))


def configure_logging(verbosity: int = 0) -> None:
    """The CLI's logging: ``graindamp`` lines on stderr (INFO by default, WARNING with -q, DEBUG
    with -v) and Python warnings as one ``warning: ...`` line each."""
    level = {-1: logging.WARNING, 0: logging.INFO}.get(verbosity, logging.DEBUG if verbosity > 0 else logging.WARNING)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(_Formatter())
    log.handlers[:] = [handler]
    log.setLevel(level)
    log.propagate = False
    warnings.showwarning = one_line_warning

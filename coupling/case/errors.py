"""The one exception type for bad case files.

A :class:`CaseError` carries the dotted key path (``drive.gamma``), the offending value and a
text that says what is allowed; ``str(err)`` is a single readable line::

    drive.gamma = -1.0: must be > 0 (reduced acceleration A ω²/g)

The line is at most :data:`MAX_MESSAGE_CHARS` characters: values are shortened
(:func:`format_value`), long keys and long explanations are cut with "…", so that a
300-digit number or a pasted file never floods a terminal. The CLI turns it into exit
status 2. It subclasses :class:`ValueError` so that generic callers that catch
``ValueError`` keep working.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import PurePath

__all__ = ["CaseError", "CaseFileError", "MISSING", "MAX_MESSAGE_CHARS", "cap_message", "format_key", "format_value"]

_MAX_VALUE_CHARS = 80
_MAX_KEY_CHARS = 120   # above the longest key a case can name with a quoted table name
MAX_MESSAGE_CHARS = 200
_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+\Z")  # \Z: "$" would let a trailing newline through


class _Missing:
    """Sentinel for 'the key is absent' (TOML has no null, so None never means absent)."""

    _instance = None

    def __new__(cls):
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "(missing)"

    def __bool__(self) -> bool:
        return False


MISSING = _Missing()


def format_key(path) -> str:
    """Dotted TOML key for a path of segments; segments that are not bare keys are quoted.

    ``("interactions", "steel_304/pmma", "restitution")`` ->
    ``interactions."steel_304/pmma".restitution`` (valid as a ``--set`` key).
    """
    if isinstance(path, str):
        return path
    parts = []
    for seg in path:
        seg = str(seg)
        parts.append(seg if _BARE_KEY.match(seg) else json.dumps(seg, ensure_ascii=False))
    return ".".join(parts)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _shorten(text: str, limit: int = _MAX_VALUE_CHARS) -> str:
    return text if len(text) <= limit else text[: limit - 1] + "…"


def cap_message(text: str) -> str:
    """``text`` cut to :data:`MAX_MESSAGE_CHARS` characters (a "…" marks the cut)."""
    return _shorten(text, MAX_MESSAGE_CHARS)


def format_value(value) -> str:
    """A short, single-line, TOML-like rendering of a value for error messages."""
    if value is MISSING:
        return "(missing)"
    if value is None:
        return "(none)"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        if abs(value) < 10**15:
            return str(value)
        try:
            return f"{value:.6g}"
        except OverflowError:  # beyond a float: say how long it is instead
            return f"{'-' if value < 0 else ''}(an integer of {len(str(abs(value)))} digits)"
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return _shorten(json.dumps(value, ensure_ascii=False))
    if isinstance(value, PurePath):
        return _shorten(json.dumps(str(value), ensure_ascii=False))
    if isinstance(value, (list, tuple)):
        items = []
        total = 0
        for item in value:
            text = format_value(item)
            items.append(text)
            total += len(text) + 2
            if total > _MAX_VALUE_CHARS:
                break
        return _shorten("[" + ", ".join(items) + "]")
    if isinstance(value, dict):
        inner = ", ".join(f"{format_key([k])} = {format_value(v)}" for k, v in list(value.items())[:6])
        return _shorten("{" + inner + "}")
    return _shorten(_one_line(repr(value)))


class CaseError(ValueError):
    """A bad case file or an impossible parameter, found before any compute.

    Attributes
    ----------
    key:
        dotted key path, e.g. ``"drive.gamma"`` (for whole-file problems: the file name).
    value:
        the offending value (:data:`MISSING` when a required key is absent).
    allowed:
        text of the allowed range or choices, e.g. ``"must be > 0 (reduced acceleration A ω²/g)"``.
    """

    def __init__(self, key, value, allowed: str):
        self.key = format_key(key)
        self.value = value
        self.allowed = _one_line(allowed)
        super().__init__(self.key, value, self.allowed)

    def __str__(self) -> str:
        return cap_message(f"{_shorten(self.key, _MAX_KEY_CHARS)} = {format_value(self.value)}: {self.allowed}")

    def __reduce__(self):  # picklable (dask workers in sweeps)
        return (type(self), (self.key, self.value, self.allowed))


class CaseFileError(CaseError):
    """The case file itself (or a file it names) cannot be read: missing, unreadable, bad TOML.

    ``str(err)`` is ``"<file>: <what is wrong>"``.
    """

    def __init__(self, path, problem: str):
        super().__init__(str(path), MISSING, problem)

    def __str__(self) -> str:
        return cap_message(f"{_shorten(self.key, _MAX_KEY_CHARS)}: {self.allowed}")

    def __reduce__(self):
        return (type(self), (self.key, self.allowed))


class CaseErrors(CaseError):
    """Several independent errors of one case file, reported together (the first is this
    error's key, value and allowed text); ``str`` gives one line per error."""

    def __init__(self, errors):
        self.errors = list(errors)
        first = self.errors[0]
        super().__init__(first.key, first.value, first.allowed)

    def __str__(self) -> str:
        # the CLI prefixes "error: " to the first line; each further line gets its own
        return "\nerror: ".join(str(e) for e in self.errors)

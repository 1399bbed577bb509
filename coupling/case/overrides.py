"""``--set dotted.key=value`` overrides, applied to the raw case data before validation.

Setting one key of an either/or pair (``drive.gamma`` / ``drive.amplitude``,
``particles.count`` / ``particles.total_mass``, ``dem.time_step`` / ``dem.time_step_fraction``)
drops the other one from the base case (unless the same override batch sets both), so a sweep
over amplitude works on a base case that gives Γ.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping

from coupling.case.errors import MISSING, CaseError, cap_message, format_key, format_value

__all__ = ["OverrideError", "EXCLUSIVE", "parse_override", "apply_overrides"]

# Either/or pairs: an override of one drops the other from the base case.
EXCLUSIVE = {
    ("drive", "gamma"): ("drive", "amplitude"),
    ("drive", "amplitude"): ("drive", "gamma"),
    ("particles", "count"): ("particles", "total_mass"),
    ("particles", "total_mass"): ("particles", "count"),
    ("dem", "time_step"): ("dem", "time_step_fraction"),
    ("dem", "time_step_fraction"): ("dem", "time_step"),
}


class OverrideError(CaseError):
    """A malformed ``--set`` override; ``str(err)`` is ``--set "<text>": <problem>``."""

    def __init__(self, text, problem: str):
        super().__init__("--set", text, problem)

    def __str__(self) -> str:
        return cap_message(f"--set {format_value(self.value)}: {self.allowed}")

    def __reduce__(self):
        return (type(self), (self.value, self.allowed))


_OVERRIDE_HELP = 'expected "dotted.key=value" with a TOML value, e.g. drive.gamma=2.5 or case.fidelity=fast'


def parse_override(text) -> tuple[tuple[str, ...], object]:
    """Parse ``"dotted.key=value"``: the key as a TOML dotted key, the value as a TOML value
    (falling back to the bare string when it is not valid TOML, so ``particles.material=pmma``
    works). Raises :class:`OverrideError`."""
    if not isinstance(text, str):
        raise OverrideError(text, _OVERRIDE_HELP)
    if "=" not in text:
        raise OverrideError(text, f"no '=': {_OVERRIDE_HELP}")
    key_text, _, raw = text.partition("=")
    key_text, raw = key_text.strip(), raw.strip()
    if not key_text:
        raise OverrideError(text, f"empty key: {_OVERRIDE_HELP}")
    if any(c in key_text for c in "\r\n#[]"):
        raise OverrideError(text, f"the key is not a dotted TOML key: {_OVERRIDE_HELP}")
    try:
        parsed = tomllib.loads(f"{key_text} = 0")
    except tomllib.TOMLDecodeError:
        raise OverrideError(text, f"the key is not a dotted TOML key: {_OVERRIDE_HELP}") from None
    path: list[str] = []
    node = parsed
    while isinstance(node, dict):
        if len(node) != 1:
            raise OverrideError(text, f"the key is not a single dotted key: {_OVERRIDE_HELP}")
        (k, node), = node.items()
        path.append(k)
    if node != 0 or isinstance(node, bool):
        raise OverrideError(text, f"the key is not a dotted TOML key: {_OVERRIDE_HELP}")
    if not raw:
        raise OverrideError(text, f"empty value: {_OVERRIDE_HELP}")
    value: object = raw
    if "\n" not in raw and "\r" not in raw:
        try:
            doc = tomllib.loads(f"v = {raw}")
        except tomllib.TOMLDecodeError:
            pass
        else:
            if set(doc) == {"v"}:
                value = doc["v"]
    return tuple(path), value


def apply_overrides(data: Mapping, overrides) -> dict:
    """Return a deep copy of ``data`` with ``--set`` overrides applied (either/or pairs: see the module docstring)."""
    if isinstance(overrides, str):
        overrides = [overrides]
    out = copy.deepcopy(dict(data))
    parsed = [(text, *parse_override(text)) for text in (overrides or ())]
    set_paths = {path for _, path, _ in parsed}
    for text, path, value in parsed:
        node = out
        for depth, seg in enumerate(path[:-1]):
            child = node.get(seg, MISSING)
            if child is MISSING:
                child = node[seg] = {}
            elif not isinstance(child, dict):
                if isinstance(child, Mapping):
                    child = node[seg] = dict(child)
                else:
                    raise OverrideError(
                        text,
                        f"{format_key(path[: depth + 1])} is {format_value(child)}, not a table, "
                        f"so {format_key(path)} cannot be set",
                    )
            node = child
        node[path[-1]] = value
        partner = EXCLUSIVE.get(path)
        if partner is not None and partner not in set_paths:
            section = out.get(partner[0])
            if isinstance(section, dict):
                section.pop(partner[1], None)
    return out


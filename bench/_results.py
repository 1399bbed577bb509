"""Small result files of the bench studies, written so that a killed write never leaves half a file.

Each study keeps one JSON file per run under bench/results/, committed, so that a study spread
over sessions and machines resumes from what is in the repository. `make bench` skips files
whose name starts with an underscore.
"""

from __future__ import annotations

import json
import math
from pathlib import Path


def save_json(path: Path, obj) -> Path:
    """Write ``obj`` as indented JSON to ``path`` through a temporary file renamed over it, with
    the permissions the umask gives (coupling.output.files.atomic_write)."""
    from coupling.output.files import atomic_write

    return atomic_write(path, lambda tmp: Path(tmp).write_text(json.dumps(obj, indent=1, default=float)))


def power_ratio(a: dict, b: dict) -> tuple[float, float]:
    """⟨P_in⟩ of result ``a`` over that of ``b``, and the ratio's 95 % half-width: the two runs'
    relative half-widths combined in quadrature (independent runs)."""
    q = a["input_power"] / b["input_power"]
    rel = math.hypot(a["input_power_half_width"] / a["input_power"], b["input_power_half_width"] / b["input_power"])
    return q, q * rel

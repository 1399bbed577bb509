"""Small result files of the bench studies, written so that a killed write never leaves half a file.

Each study keeps one JSON file per run under bench/results/, committed, so that a study spread
over sessions and machines resumes from what is in the repository. `make bench` skips files
whose name starts with an underscore.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path


def save_json(path: Path, obj) -> Path:
    """Write ``obj`` as indented JSON to ``path`` through a temporary file renamed over it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(obj, f, indent=1, default=float)
    os.replace(tmp, path)
    return path

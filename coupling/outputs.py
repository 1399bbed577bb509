"""Writing results: atomic NetCDF and JSON files.

A file is written under a temporary name in its own directory and renamed into place, so a
half-written file never looks complete (rename is atomic on POSIX file systems).
"""

import json
import math
import os
from pathlib import Path
import tempfile


def _atomic(path: Path, write):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_dataset(ds, path):
    """Write an xarray Dataset as NetCDF4 atomically."""
    _atomic(path, lambda tmp: ds.to_netcdf(tmp, engine="netcdf4"))


def _finite_json(obj):
    """Non-finite floats as strings ("nan", "inf"), as Case.to_dict writes them: json would
    write bare NaN / Infinity, which strict JSON readers reject."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return str(obj)
    if isinstance(obj, dict):
        return {k: _finite_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_json(v) for v in obj]
    return obj


def write_json(obj, path):
    def w(tmp):
        with open(tmp, "w") as f:
            json.dump(_finite_json(obj), f, indent=2, sort_keys=False, default=str, allow_nan=False)
            f.write("\n")
    _atomic(path, w)

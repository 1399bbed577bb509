"""Writing results: atomic NetCDF and JSON files.

A file is written under a temporary name in its own directory and renamed into place, so a
half-written file never looks complete (rename is atomic on POSIX file systems). A write that
fails (no permission, a read-only or full disk) raises coupling.run_folder.OutputError naming
the file it was writing, not the temporary.
"""

import json
import math
import os
from pathlib import Path
import shutil
import tempfile

from coupling.run_folder import OutputError, cause


def _atomic(path: Path, write):
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        os.close(fd)
        write(tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(path, f"cannot write ({cause(exc)})") from exc
        raise


def _netcdf_failure(exc: RuntimeError, ds, path: Path) -> str:
    """netCDF4 reports a full disk as RuntimeError('NetCDF: HDF error'), without errno: say so
    when the folder has less room than the data."""
    try:
        free = shutil.disk_usage(path.parent).free
    except OSError:
        return str(exc)
    if free < ds.nbytes + (1 << 20):
        return f"cannot write (No space left on device: {free} bytes free; {exc})"
    return f"cannot write ({exc})"


def write_dataset(ds, path):
    """Write an xarray Dataset as NetCDF4 atomically."""
    try:
        _atomic(path, lambda tmp: ds.to_netcdf(tmp, engine="netcdf4"))
    except RuntimeError as exc:
        if not str(exc).startswith("NetCDF:"):
            raise
        raise OutputError(path, _netcdf_failure(exc, ds, Path(path))) from exc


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

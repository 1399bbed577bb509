"""Writing results: one atomic writer for every output file, NetCDF with CF global attributes.

The rest of CF-1.10 is in the Datasets the stages build (coupling.output.cf: numbers as scalar
variables with units, dB levels with their reference; coupling.output.ugrid: the container mesh);
tests/coupling/cf_rules.py states the rules the files are checked against.

A file is written under a unique temporary name in its own directory and renamed into place,
so a half-written file never looks complete (rename is atomic on POSIX file systems). The
temporary keeps the target's suffix, since Pillow and Matplotlib pick the format from it.
Results get the permissions the process's umask gives new files (0644 under the usual 022),
so a group can read them; checkpoints, which only the run reads back, stay owner-only
(coupling.output.checkpoint). A write that fails (no permission, a read-only or full disk) raises
coupling.output.run_folder.OutputError naming the file it was writing, not the temporary.
"""

import datetime
from importlib.metadata import PackageNotFoundError, version
import json
import math
import os
from pathlib import Path
import shutil
import sys
import tempfile

from coupling.output.cf import describe_coordinates
from coupling.output.run_folder import OutputError, cause

CONVENTIONS = "CF-1.10"
REFERENCES = ("Exploring the collision, acoustic and thermal energy dissipation distribution of "
              "discrete mass (the source paper of graindamp's model); graindamp docs/physics.md")


def _umask() -> int:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)  # no /proc: read it by setting it (and put it back at once)
    os.umask(mask)
    return mask


def atomic_write(path, write) -> Path:
    """``write(tmp)`` fills a temporary file beside ``path``, which then replaces ``path``."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix or ".tmp")
        os.close(fd)
        write(tmp)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, OutputError):
            raise OutputError(path, f"cannot write ({cause(exc)})") from exc
        raise
    return path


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


def package_version() -> str:
    """graindamp's installed version ("unknown" when run from a tree that is not installed)."""
    try:
        return version("graindamp")
    except PackageNotFoundError:
        return "unknown"


def cf_global_attributes(ds) -> dict:
    """CF-1.10 global attributes a graindamp file carries (those it already has are kept)."""
    case = ds.attrs.get("case", "")
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    command = " ".join(Path(a).name if i == 0 else a for i, a in enumerate(sys.argv)) or "python"
    return {"Conventions": CONVENTIONS,
            "title": f"graindamp results of case {case}" if case else "graindamp results",
            "source": f"graindamp {package_version()}",
            "history": f"{now} written by graindamp ({command})",
            "references": REFERENCES}


def write_dataset(ds, path):
    """Write an xarray Dataset as NetCDF4 atomically, with the CF global attributes and a
    ``long_name`` on each label coordinate (coupling.output.cf.describe_coordinates)."""
    ds = describe_coordinates(ds)
    ds.attrs = {**cf_global_attributes(ds), **ds.attrs}
    try:
        atomic_write(path, lambda tmp: ds.to_netcdf(tmp, engine="netcdf4"))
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
    atomic_write(path, w)

"""Are two run (or sweep) folders the same result, bit for bit?

    python bench/compare_outputs.py OLD_DIR NEW_DIR [--ignore-attr NAME ...]

Walks both folders. NetCDF files are compared variable by variable (values bit for bit,
NaN equal to NaN, dtypes, dimensions, coordinates and attributes); ``manifest.json`` key by
key, leaving out what differs between any two runs (wall and CPU times, stage timings,
versions, the history line, whether the bed came from the cache); every other file byte for
byte, hidden files (a run's lock) left out. Prints one line per file and a verdict, and
exits 0 only when every file of both folders matches. Used to show that a refactoring left
results unchanged, and to check a resumed run against an uninterrupted one.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import re
import sys

import numpy as np
import xarray as xr

# manifest keys and global attributes that describe the run, not its result
VOLATILE = {"wall_time", "cpu_time", "versions", "history", "date_created", "resumed_from_checkpoint", "cached"}
# attributes (older files) and scalar variables that time a stage (energy.nc's heat_time_solve)
TIMING = re.compile(r"(^|_)time_\w*_s$")
TIMING_VARIABLE = re.compile(r"^heat_time_(links|container|setup|solve|outputs|total)$")


def _same_array(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if a.dtype.kind in "fc":  # bit for bit: -0.0 is not 0.0, a NaN equals the same NaN
        return np.ascontiguousarray(a).tobytes() == np.ascontiguousarray(b).tobytes()
    return bool(np.array_equal(a, b))


def _same_value(x, y) -> bool:
    if isinstance(x, np.ndarray) or isinstance(y, np.ndarray):
        return _same_array(x, y)
    if isinstance(x, float) and isinstance(y, float) and x != x and y != y:
        return True  # NaN == NaN
    return x == y


def _same_attrs(a: dict, b: dict, ignore: set) -> list[str]:
    out = []
    for k in sorted((set(a) | set(b)) - ignore):
        if TIMING.search(k):
            continue
        if k not in a or k not in b:
            out.append(f"attribute {k} only in {'new' if k in b else 'old'}")
        elif not _same_value(a[k], b[k]):
            out.append(f"attribute {k}: {str(a[k])[:60]} != {str(b[k])[:60]}")
    return out


def compare_netcdf(old: Path, new: Path, ignore: set) -> list[str]:
    a, b = xr.load_dataset(old), xr.load_dataset(new)
    out = _same_attrs(a.attrs, b.attrs, ignore)
    for name in sorted(set(a.variables) | set(b.variables)):
        if TIMING_VARIABLE.match(name) or name == "wall_time":  # sweep.nc's wall_time per point
            continue
        if name not in a.variables or name not in b.variables:
            out.append(f"variable {name} only in {'new' if name in b.variables else 'old'}")
            continue
        va, vb = a.variables[name], b.variables[name]
        if va.dims != vb.dims:
            out.append(f"{name}: dims {va.dims} != {vb.dims}")
        elif not _same_array(va.values, vb.values):
            diff = ""
            if va.dtype.kind in "fc" and va.shape == vb.shape:
                d = np.abs(va.values - vb.values)
                diff = f" (max |diff| {np.nanmax(d):.3g})" if np.isfinite(d).any() else " (NaN pattern)"
            out.append(f"{name}: values differ{diff}")
        out += [f"{name}: {m}" for m in _same_attrs(va.attrs, vb.attrs, set())]
    return out


def compare_manifest(old: Path, new: Path, ignore: set) -> list[str]:
    a, b = json.loads(old.read_text()), json.loads(new.read_text())
    out = []

    def walk(x, y, where):
        if isinstance(x, dict) and isinstance(y, dict):
            for k in sorted(set(x) | set(y)):
                if k in ignore:
                    continue
                if k not in x or k not in y:
                    out.append(f"{where}{k} only in {'new' if k in y else 'old'}")
                else:
                    walk(x[k], y[k], f"{where}{k}.")
        elif x != y:
            out.append(f"{where.rstrip('.')}: {str(x)[:60]} != {str(y)[:60]}")
    walk(a, b, "")
    return out


def compare(old: Path, new: Path, ignore: set) -> tuple[int, int]:
    """Print one line per file; return (files compared, files differing)."""
    # hidden files (a run folder's .lock) belong to the run, not to its results
    names = sorted({p.relative_to(old) for p in old.rglob("*") if p.is_file() and not p.name.startswith(".")}
                   | {p.relative_to(new) for p in new.rglob("*") if p.is_file() and not p.name.startswith(".")})
    bad = 0
    for rel in names:
        a, b = old / rel, new / rel
        if not a.is_file() or not b.is_file():
            problems = [f"only in {'new' if b.is_file() else 'old'}"]
        elif rel.suffix == ".nc":
            problems = compare_netcdf(a, b, ignore)
        elif rel.name == "manifest.json":
            problems = compare_manifest(a, b, ignore)
        else:
            problems = [] if a.read_bytes() == b.read_bytes() else ["bytes differ"]
        bad += bool(problems)
        print(f"{'same' if not problems else 'DIFFERS'}  {rel}")
        for p in problems[:12]:
            print(f"        {p}")
    return len(names), bad


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", type=Path)
    ap.add_argument("new", type=Path)
    ap.add_argument("--ignore-attr", action="append", default=[], metavar="NAME",
                    help="another attribute or manifest key to leave out (repeatable)")
    args = ap.parse_args(argv)
    for d in (args.old, args.new):
        if not d.is_dir():
            print(f"error: {d}: not a directory", file=sys.stderr)
            return 2
    n, bad = compare(args.old, args.new, VOLATILE | set(args.ignore_attr))
    print(f"{n - bad} of {n} files the same" + ("" if not bad else f"; {bad} differ"))
    return 0 if not bad and n else 1


if __name__ == "__main__":
    sys.exit(main())

"""``graindamp sweep``: many cases from one base case, on dask.distributed, one combined Dataset.

A sweep file (TOML) names a base case and the axes whose Cartesian product is the sweep::

    base = "state_e_gas_like.toml"      # relative to the sweep file
    name = "fig6"                       # optional; default: the sweep file's stem
    [set]                               # optional: overrides applied to every point
    "case.fidelity" = "fast"
    [axes]
    "drive.frequency" = [20, 50, 100]
    "drive.gamma" = [0.8, 1.2, 2.5, 6]

Keys in ``[set]`` and ``[axes]`` are dotted keys with the meaning of ``--set`` (either/or
pairs included: an axis over ``drive.amplitude`` drops the base case's ``drive.gamma``);
unquoted dotted keys (nested tables) work too. :func:`load_sweep` validates the file and
resolves every point's case before anything runs, so a bad value anywhere is one
:class:`~coupling.case.errors.CaseError` (exit 2), never a failed point hours into a sweep. The
sweep file and its base are read only when they are regular files of at most
:data:`MAX_TOML_BYTES` (dem.files): a base naming a FIFO, a device or a directory is refused.

Outputs, in ``DIR/<sweep name>/``:

- ``points/<point name>/``: what ``graindamp run`` writes for that point. The point name is
  ``<base case name>__<label><value>__...`` with one label per axis: the key's last segment
  (``state_e_gas_like__frequency20__gamma0.8``), or the whole key when two axes share a
  last segment; names over 100 characters are cut and end in a hash of the full name.
- ``sweep.nc``: the combined Dataset. Each axis is a dimension named after its key with
  non-alphanumerics replaced by ``_`` (``drive_frequency``, attribute ``key`` = the dotted
  key, ``units`` the key's unit from coupling.case.schema for a number). Every variable of the
  points' ``energy.nc`` is stacked over those dimensions (keeping its own, e.g.
  ``dissipation[mechanism, contact]``), NaN where a point is not ok; its flags (``steady``,
  ``converged``) are stored as int8 with fill value -1 there, its counts as floats. String
  variables ``status`` (ok | unstable | failed | interrupted), ``message`` (the diagnosis or error, "" when
  ok) and ``vibration_state`` ("" when not ok); ``wall_time`` (s, the manifest's total).

Re-running a sweep runs only the points that are not done. A point is done when its
``manifest.json`` says ``status = "ok"`` and records the same resolved case as the point
resolves to now; the case's ``source`` path is left out of that comparison so that a moved
or copied sweep directory is not recomputed. A point that is not done runs again through
run_case, which clears its folder of the earlier run's files but keeps its checkpoint: a
point whose run was killed continues from its last checkpoint (``checkpoint_every``,
``graindamp sweep --checkpoint-every``) and ends as an uninterrupted run would.

Signals. SIGINT or SIGTERM to the sweep's process (``graindamp sweep`` handles them) asks every
worker to stop: a running point checkpoints at the end of its drive period and comes back as
``interrupted``, points not started come back at once, and no sweep.nc is written; running
the same command again continues. Each worker process also takes the two signals itself
(:func:`install_worker_handlers`, on the workers there when the sweep starts): a terminal's
Ctrl-C, which reaches the workers too, so no longer kills them before they checkpoint; a
worker sent SIGTERM alone checkpoints its point, exits, and dask runs the point again
elsewhere from that checkpoint. A worker that dask starts later (a restart) keeps dask's own
handling: killed by either signal, its point resumes from its last periodic checkpoint.
While the sweep stops, ``points/.stopping`` exists, so that a point dask hands to a
restarted worker then does not start.

Each point is one dask task (:func:`run_point`) that calls :func:`~coupling.pipeline.run_case`
in the worker and returns a small status record; a failing point never stops the others. By
default the tasks run on a ``LocalCluster`` of single-threaded worker processes; with
``scheduler`` they go to an existing cluster, whose workers must have graindamp installed
and see the same file system.

Nothing is open to the network by default. The local cluster's scheduler, workers and
dashboard listen on 127.0.0.1 only, and every connection between them is TLS with a
temporary certificate made for this sweep (``Security.temporary``): another process on the
same machine cannot join the cluster or submit code to its workers. Workers run no dashboard.
An existing scheduler is reached with the ``security`` given (CLI: ``--tls-ca-file``,
``--tls-cert``, ``--tls-key``), or with dask's ``distributed.comm.tls`` configuration; a
``tcp://`` address is unauthenticated, and a warning says so when it is not on this machine. A fresh worker loads the Warp kernels that earlier runs
compiled into ~/.cache/warp, and the settled beds of ~/.cache/graindamp, instead of
rebuilding them.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import re
import signal
import sys
import time as _time
import tomllib
import warnings
from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from coupling import interrupt
from coupling.case import Case, apply_overrides, is_safe_name, resolve_case
from coupling.case.errors import MISSING, CaseError, CaseFileError, format_key, format_value
from coupling.output import cf, run_folder
from coupling.progress import one_line_warning
from dem.files import read_regular_file

__all__ = ["Axis", "Point", "Sweep", "SweepResult", "is_sweep_file", "load_sweep", "run_sweep", "run_point", "combine"]

_TOP_KEYS = ("base", "name", "set", "axes")
_MAX_NAME = 100
MAX_TOML_BYTES = 2**20  # a sweep file or its base case: a few kB in practice
_UNSAFE = re.compile(r"[^A-Za-z0-9_.\-]+")


@dataclass(frozen=True)
class Axis:
    key: str                    # dotted key as --set spells it, e.g. "drive.frequency"
    path: tuple[str, ...]
    dim: str                    # dimension name in sweep.nc, e.g. "drive_frequency"
    values: tuple               # as given in the sweep file


@dataclass(frozen=True)
class Point:
    name: str
    values: tuple               # one value per axis
    index: tuple[int, ...]      # position on the grid
    case: Case


@dataclass(frozen=True)
class Sweep:
    name: str
    source: Path
    base: Path
    settings: tuple[str, ...]   # the [set] table as --set texts
    axes: tuple[Axis, ...]
    points: tuple[Point, ...]   # C order over the axes

    def directory(self, out_dir) -> Path:
        return Path(out_dir) / self.name

    def points_dir(self, out_dir) -> Path:
        return self.directory(out_dir) / "points"


@dataclass
class SweepResult:
    directory: Path
    dataset: object             # xarray.Dataset, as written to sweep.nc
    records: list[dict]         # one per point, in point order (see run_point)

    @property
    def all_ok(self) -> bool:
        return all(r["status"] == "ok" for r in self.records)


# --------------------------------------------------------------------------------------
# Loading and validation
# --------------------------------------------------------------------------------------


def _read_toml(path: Path, key=None, shown=None) -> dict:
    """The TOML table in ``path``; errors name ``key`` = ``shown`` (the path as written), or the file."""
    def bad(problem):
        return CaseError(key, str(path) if shown is None else shown, problem) if key else CaseFileError(path, problem)
    try:
        # a regular file of bounded size only: a base pointing at a FIFO or /dev/zero must not
        # hang or fill memory before the sweep has said anything
        text = read_regular_file(path, MAX_TOML_BYTES).decode("utf-8")
    except UnicodeDecodeError:
        raise bad("is not UTF-8 text") from None
    except ValueError as exc:
        raise bad(str(exc)) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise bad(f"invalid TOML: {exc}") from None


def _dotted_path(text: str, where: str) -> tuple[str, ...]:
    try:
        doc = tomllib.loads(f"{text} = 0") if text.strip() else None
    except tomllib.TOMLDecodeError:
        doc = None
    path = []
    while isinstance(doc, dict) and len(doc) == 1:
        (k, doc), = doc.items()
        path.append(k)
    if doc != 0 or not path:
        raise CaseError(where, text, "a key here must be a dotted key such as drive.frequency")
    return tuple(path)


def _leaves(table: Mapping, where: str) -> list[tuple[tuple[str, ...], str, object]]:
    """(path, shown key, value) for every leaf; top-level keys may be dotted texts
    ("drive.frequency"), keys of nested tables are single segments."""
    out = []

    def walk(node, prefix):
        for k, v in node.items():
            path = prefix + (k,) if prefix else _dotted_path(k, where)
            if isinstance(v, Mapping):
                walk(v, path)
            else:
                out.append((path, format_key(path), v))
    walk(table, ())
    return out


def _toml_value(value, key) -> str:
    """A TOML literal that parses back to ``value`` (for apply_overrides' --set texts)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if value != value else ("inf" if value > 0 else "-inf"))
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # JSON string escapes are valid TOML
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v, key) for v in value) + "]"
    raise CaseError(key, value, "must be a number, string, boolean or list")


def _value_kind(v) -> str | None:
    if isinstance(v, bool):
        return "boolean"
    if isinstance(v, (int, float)):
        return "number"
    if isinstance(v, str):
        return "string"
    return None


def _check_axis(key, values) -> None:
    if not isinstance(values, list):
        raise CaseError(key, values, "an axis must be a list of values, e.g. [20, 50, 100]")
    if not values:
        raise CaseError(key, values, "an axis must list at least one value")
    kinds = {_value_kind(v) for v in values}
    if None in kinds:
        raise CaseError(key, values, "axis values must be numbers, strings or booleans")
    if len(kinds) > 1:
        raise CaseError(key, values, "axis values must all be of one kind (numbers, strings or booleans)")
    for i, v in enumerate(values):
        if isinstance(v, float) and math.isnan(v):
            raise CaseError(key, values, f"item {i} is nan")
        if v in values[:i]:
            raise CaseError(key, values, f"item {i} = {format_value(v)} repeats an earlier value")


def _value_label(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v).replace("+", "")
    return _UNSAFE.sub("-", str(v))


def _point_name(base: str, labels: list[str], values: tuple) -> str:
    name = "__".join([base] + [f"{lab}{_value_label(v)}" for lab, v in zip(labels, values)])
    if len(name) > _MAX_NAME:
        digest = hashlib.sha1(name.encode()).hexdigest()[:12]
        name = f"{name[:_MAX_NAME - 14]}__{digest}"
    return name


def _dim_name(path) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", "_".join(path)).strip("_")


def is_sweep_file(path) -> bool:
    """True when ``path`` reads as a sweep file (top-level ``base`` or ``axes``, no ``[case]``).

    Anything unreadable is not a sweep file, so the case loader reports what is wrong with it.
    """
    try:
        data = tomllib.loads(read_regular_file(path, MAX_TOML_BYTES).decode("utf-8"))
    except (OSError, ValueError):  # UnicodeDecodeError and TOMLDecodeError are ValueErrors
        return False
    return "case" not in data and ("base" in data or "axes" in data)


def load_sweep(path) -> Sweep:
    """Read and validate a sweep file and resolve every point's case (no compute)."""
    path = Path(path)
    data = _read_toml(path)
    for k, v in data.items():
        if k not in _TOP_KEYS:
            raise CaseError((k,), v, "unknown key in a sweep file; allowed keys: " + ", ".join(_TOP_KEYS))
    base_text = data.get("base")
    if not isinstance(base_text, str) or not base_text:
        raise CaseError("base", data.get("base", MISSING),
                        "required: the base case file, a path relative to the sweep file")
    base = path.parent / base_text
    if not base.exists():  # a stat, which opens nothing; what exists is vetted when it is read
        raise CaseError("base", base_text, f"no such case file ({base})")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not is_safe_name(name):
        raise CaseError("name", name, "must be a string of letters, digits, _ - . (at most 100 characters)")

    settings_table = data.get("set", {})
    if not isinstance(settings_table, Mapping):
        raise CaseError("set", settings_table, 'must be a table of dotted overrides, e.g. "case.fidelity" = "fast"')
    set_leaves = _leaves(settings_table, "set")
    settings = tuple(f"{shown}={_toml_value(v, ('set', shown))}" for _, shown, v in set_leaves)

    axes_table = data.get("axes")
    if not isinstance(axes_table, Mapping) or not axes_table:
        raise CaseError("axes", data.get("axes", MISSING),
                        'required: a table of dotted keys -> lists, e.g. "drive.frequency" = [20, 50]')
    axis_leaves = _leaves(axes_table, "axes")
    set_paths = {p for p, _, _ in set_leaves}
    axes, seen = [], set()
    for p, shown, values in axis_leaves:
        key = ("axes", shown)
        _check_axis(key, values)
        if p == ("case", "name"):
            raise CaseError(key, values, "the sweep names its points; set case.name in the base case or [set]")
        if p in set_paths:
            raise CaseError(key, values, f"{shown} is also in [set]; give it in one place")
        if p in seen:
            raise CaseError(key, values, "the same key appears twice in [axes]")
        seen.add(p)
        axes.append(Axis(shown, p, _dim_name(p), tuple(values)))
    dims = [a.dim for a in axes]
    for a in axes:
        if dims.count(a.dim) > 1:
            raise CaseError(("axes", a.key), list(a.values), f"its dimension name {a.dim!r} clashes with another axis")

    raw = _read_toml(base, "base", base_text)
    case_table = apply_overrides(raw, settings).get("case")
    base_name = case_table.get("name") if isinstance(case_table, Mapping) else None
    if not isinstance(base_name, str):
        base_name = base.stem  # as the case loader names it; a bad case table is reported below
    last = [a.path[-1] for a in axes]
    labels = [_UNSAFE.sub("-", a.path[-1] if last.count(a.path[-1]) == 1 else a.dim) for a in axes]

    points, names = [], {}
    for index in itertools.product(*(range(len(a.values)) for a in axes)):
        values = tuple(a.values[i] for a, i in zip(axes, index))
        pname = _point_name(base_name, labels, values)
        if pname in names:
            raise CaseError("axes", [list(names[pname]), list(values)],
                            f"these points get the same name {pname!r}; use values that differ in letters, digits, _ - .")
        names[pname] = values
        overrides = list(settings) + [f"{a.key}={_toml_value(v, ('axes', a.key))}" for a, v in zip(axes, values)]
        overrides.append(f"case.name={json.dumps(pname)}")
        try:
            case = resolve_case(raw, base.parent, overrides, source=base)
        except CaseError as exc:
            raise CaseError(exc.key, exc.value, f"{exc.allowed} (sweep point {pname})") from None
        points.append(Point(pname, values, index, case))
    return Sweep(name, path, base, settings, tuple(axes), tuple(points))


# --------------------------------------------------------------------------------------
# Running
# --------------------------------------------------------------------------------------


def point_record(name, status, message="", wall_time=math.nan, ran=True) -> dict:
    return {"name": name, "status": status, "message": message, "wall_time": wall_time, "ran": ran}


STOPPING = ".stopping"  # in the points folder while a sweep stops (a restarted worker has no request)
# this worker process: points running now, and whether it was sent SIGTERM
_worker = {"running": 0, "terminated": False}


def _worker_signal(signum, frame):
    """SIGINT or SIGTERM in a worker process: its running point checkpoints at the end of the
    drive period. After SIGINT the point comes back as interrupted; after SIGTERM the process
    then exits (status 143; at once when no point runs) and dask runs the point again on
    another worker, from that checkpoint."""
    interrupt.request(signum)
    if signum == signal.SIGTERM:
        _worker["terminated"] = True
        if not _worker["running"]:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)


def install_worker_handlers() -> bool:
    """Take SIGINT and SIGTERM in this dask worker process (run in its main thread by
    ``Client.run``). Without this, a terminal's Ctrl-C, which reaches the workers too, would
    kill them before the sweep could have their points checkpoint."""
    import threading
    if threading.current_thread() is not threading.main_thread():
        return False
    for s in interrupt.SIGNALS:
        signal.signal(s, _worker_signal)
    return True


def run_point(case: Case, points_dir: str, checkpoint_every: float | None = None) -> dict:
    """One sweep point, in a dask worker: run the case, return a status record
    ``{name, status: ok|unstable|failed|interrupted, message, wall_time, ran}``. A failing
    run is a record, not an exception.

    A point that runs again continues from the checkpoint its killed run left (run_case
    keeps it and clears the folder of every other file of the earlier run).
    ``checkpoint_every`` (s, None: run_case's default) is how often the DEM saves one."""
    from dem.errors import InstabilityError
    from thermal.errors import ThermalInstability

    # a worker's log shows a Python warning as the one line a run's terminal shows
    warnings.showwarning = one_line_warning
    if interrupt.requested() is not None or (Path(points_dir) / STOPPING).exists():
        # the sweep is stopping: leave the point to the next one
        return point_record(case.name, "interrupted", "not started: the sweep was stopping", ran=False)
    kwargs = {} if checkpoint_every is None else {"checkpoint_every": checkpoint_every}
    if case.dem.threads == "auto":
        # a worker is one core (threads_per_worker=1): the points share the machine's cores
        case = dataclasses.replace(case, dem=dataclasses.replace(case.dem, threads=1))
    t0 = _time.perf_counter()
    _worker["running"] += 1
    try:
        from coupling.pipeline import run_case
        result = run_case(case, points_dir, progress=False, **kwargs)
    except interrupt.Interrupted as exc:
        if _worker["terminated"]:
            os._exit(exc.exit_status)  # the checkpoint is on disk; the point runs again elsewhere
        where = f"checkpoint in {exc.checkpoint}" if exc.checkpoint else "no checkpoint yet"
        return point_record(case.name, "interrupted", f"{exc.signal_name}: {where}", _time.perf_counter() - t0)
    except (InstabilityError, ThermalInstability) as exc:
        return point_record(case.name, "unstable", str(exc), _time.perf_counter() - t0)
    except Exception as exc:  # a failing point must not stop the sweep
        return point_record(case.name, "failed", f"{type(exc).__name__}: {exc}", _time.perf_counter() - t0)
    finally:
        _worker["running"] -= 1
    return point_record(case.name, "ok", "", float(result.manifest["wall_time"]["total"]))


def done_record(point: Point, directory: Path) -> dict | None:
    from coupling.pipeline import recorded_case_matches

    try:
        manifest = json.loads((directory / "manifest.json").read_text())
    except (OSError, ValueError):
        return None
    if (not isinstance(manifest, dict) or manifest.get("status") != "ok"
            or not (directory / "energy.nc").is_file()
            or not recorded_case_matches(manifest.get("case"), point.case)):
        return None
    wall = (manifest.get("wall_time") or {}).get("total", math.nan)
    return point_record(point.name, "ok", "", float(wall), ran=False)


def scheduler_security(ca_file=None, cert=None, key=None):
    """dask ``Security`` for an existing scheduler: mutual TLS from the given PEM files, or
    (none given) whatever dask's configuration says. A missing file is a CaseError."""
    from distributed.security import Security

    given = {"--tls-ca-file": ca_file, "--tls-cert": cert, "--tls-key": key}
    if not any(given.values()):
        return Security()
    for option, path in given.items():
        if path is None:
            raise CaseError(option, None, "--tls-ca-file, --tls-cert and --tls-key go together")
        if not Path(path).is_file():
            raise CaseError(option, path, "must be a readable PEM file")
    return Security(tls_ca_file=str(ca_file), tls_client_cert=str(cert), tls_client_key=str(key),
                    require_encryption=True)


def _is_loopback(location: str) -> bool:
    import ipaddress
    import socket
    from distributed.comm.addressing import parse_host_port

    host = parse_host_port(location)[0]
    try:
        return all(ipaddress.ip_address(info[4][0]).is_loopback
                   for info in socket.getaddrinfo(host, None))
    except (OSError, ValueError):
        return False


def _local_cluster(n_workers: int):
    """A cluster only this process can use: loopback addresses and TLS with a throwaway certificate."""
    from dask.distributed import Client, LocalCluster
    from distributed.security import Security

    security = Security.temporary()
    # the dashboard on any free port: several sweeps (and engineers) share this machine's
    # ports, and None still means the configured 8787 (a warning when a second sweep runs)
    cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address="127.0.0.1:0", worker_dashboard_address=None,
                           security=security)
    print(f"sweep: dashboard at {cluster.dashboard_link} (this machine only)", file=sys.stderr, flush=True)
    return Client(cluster, security=security), cluster


def _result(fut, name) -> dict:
    try:
        return fut.result()
    except Exception as exc:  # the worker itself died (e.g. KilledWorker)
        return point_record(name, "failed", f"{type(exc).__name__}: {exc}")


def _stop(client, futures: dict, records: dict, exc: interrupt.Interrupted, points_dir: Path):
    """A signal in the sweep's process: every worker's running point checkpoints at the end of
    its drive period and comes back, points not started come back at once; then ``exc`` is
    raised with ``points``, the names of the points that left a checkpoint."""
    (points_dir / STOPPING).touch()
    try:
        client.run(interrupt.request, exc.signum)
    except Exception:  # workers that are gone have nothing to checkpoint
        pass
    for fut, name in futures.items():  # a second signal raises here and stops at once
        if name not in records:
            records[name] = _result(fut, name)
    try:
        client.run(interrupt.clear)  # the workers of a --scheduler cluster outlive this sweep
    except Exception:
        pass
    (points_dir / STOPPING).unlink(missing_ok=True)
    exc.checkpoint = points_dir
    exc.points = [n for n, r in records.items()
                  if r["status"] == "interrupted" and (points_dir / n / "checkpoint.npz").is_file()]
    raise exc


def _check_scheduler(scheduler: str) -> str:
    """Refuse a scheduler address that does not parse; returns the text of that refusal."""
    from distributed.comm.addressing import parse_address, parse_host_port
    bad_address = "not a scheduler address such as tls://host:8786 ({})"
    try:
        protocol, location = parse_address(scheduler)
        if protocol in ("tcp", "tls"):
            parse_host_port(location)
    except ValueError as exc:
        raise CaseError("--scheduler", scheduler, bad_address.format(exc)) from None
    return bad_address


def forget_failed_client() -> None:
    """Undo what a Client that failed to start leaves behind: it stays registered as the
    process's default client and leaves dask's scheduler set to distributed, so every later
    xarray write in this process would wait on a distributed lock."""
    import dask
    from distributed import client as dclient
    dask.config.refresh()
    getattr(dclient, "_set_global_client", lambda c: None)(None)


def _warn_if_open(scheduler: str) -> None:
    from distributed.comm.addressing import parse_address
    protocol, location = parse_address(scheduler)
    if protocol == "tcp" and not _is_loopback(location):
        print(f"warning: {scheduler} is plain tcp: anyone who reaches it can run code on its workers; "
              "use a tls:// scheduler with --tls-ca-file, --tls-cert and --tls-key", file=sys.stderr)


def _execute(points: list[Point], points_dir: Path, workers: int, scheduler, progress,
             checkpoint_every: float | None = None, security=None) -> dict[str, dict]:
    from dask.distributed import Client, as_completed
    from tqdm import tqdm

    if scheduler:
        bad_address = _check_scheduler(scheduler)  # before any Client exists (see below)
        _warn_if_open(scheduler)
        try:
            client, cluster = Client(scheduler, security=security or scheduler_security()), None
        except (ValueError, OSError) as exc:
            forget_failed_client()
            if isinstance(exc, ValueError):
                raise CaseError("--scheduler", scheduler, bad_address.format(exc)) from None
            raise OSError(f"cannot reach the dask scheduler at {scheduler}: {exc}") from None
    else:
        client, cluster = _local_cluster(min(workers, len(points)))
    try:
        try:
            client.run(install_worker_handlers)
        except Exception:  # a worker that cannot take them dies of a signal as before
            pass
        where = str(Path(points_dir).resolve())  # workers elsewhere have another working directory
        futures = {client.submit(run_point, p.case, where, checkpoint_every, pure=False): p.name for p in points}
        records = {}
        bar = tqdm(as_completed(futures), total=len(futures), desc="sweep", unit="point",
                   file=sys.stderr, disable=None if progress is None else not progress)
        # a sweep run under nohup or a batch system has no terminal for the bar: it logs a line
        # per finished point instead, so its log shows how far it got
        log_lines = progress is None and bar.disable
        try:
            for k, fut in enumerate(bar, 1):
                name = futures[fut]
                records[name] = _result(fut, name)
                if log_lines:
                    r = records[name]
                    print(f"sweep: {k}/{len(futures)} points finished; {name} {r['status']} "
                          f"after {r['wall_time']:.0f} s" + (f": {r['message']}" if r["message"] else ""),
                          file=sys.stderr, flush=True)
        except interrupt.Interrupted as exc:
            bar.close()
            _stop(client, futures, records, exc, Path(where))
        return records
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_sweep(sweep, out_dir="out", *, workers: int = 2, scheduler: str | None = None,
              progress: bool | None = None, checkpoint_every: float | None = None,
              security=None) -> SweepResult:
    """Run the points of a sweep (a :class:`Sweep` or a sweep file) that are not done yet
    and write ``DIR/<sweep name>/sweep.nc``. ``progress=None``: a bar when stderr is a terminal.
    ``checkpoint_every``: each point's checkpoint interval (s; None: run_case's default).
    ``security``: a dask ``Security`` for ``scheduler`` (default: :func:`scheduler_security`).

    Before any worker starts, the sweep folder is created and proven writable, and locked
    (``.sweep.lock``: a second sweep into it is refused) until sweep.nc is written: a
    coupling.output.run_folder.OutputError otherwise. A SIGINT or SIGTERM in this process (with
    coupling.interrupt's handlers installed) has the running points checkpoint and raises
    coupling.interrupt.Interrupted, with ``points`` naming those that left a checkpoint."""
    from coupling.output.files import write_dataset

    if not isinstance(sweep, Sweep):
        sweep = load_sweep(sweep)
    if workers < 1:
        raise CaseError("--workers", workers, "must be an integer ≥ 1")
    if scheduler:
        _check_scheduler(scheduler)  # a bad option creates no folder
    run_folder.check_out_dir(out_dir)
    run_folder.ensure_folder(sweep.directory(out_dir))
    with run_folder.lock(sweep.directory(out_dir), what="sweep", name=".sweep.lock"):
        points_dir = run_folder.ensure_folder(sweep.points_dir(out_dir))
        (points_dir / STOPPING).unlink(missing_ok=True)  # left by a sweep killed while it stopped
        records = {p.name: r for p in sweep.points if (r := done_record(p, points_dir / p.name))}
        todo = [p for p in sweep.points if p.name not in records]
        if todo:
            records.update(_execute(todo, points_dir, workers, scheduler, progress, checkpoint_every, security))
        ordered = [records[p.name] for p in sweep.points]
        ds = combine(sweep, out_dir, ordered)
        write_dataset(ds, sweep.directory(out_dir) / "sweep.nc")
    return SweepResult(sweep.directory(out_dir), ds, ordered)


# --------------------------------------------------------------------------------------
# The combined Dataset
# --------------------------------------------------------------------------------------


FLAG_FILL = -1  # sweep.nc's flag variables (steady, converged) at points without a verdict


def axis_units(key: str, values) -> dict:
    """``units`` of a swept case key (UDUNITS-2, from coupling.case.schema), none for a text axis."""
    from coupling.case.schema import KEYS

    parts = key.split(".")
    spec = KEYS.get(parts[0], {}).get(parts[-1])
    if np.asarray(values).dtype.kind not in "biuf" or spec is None or spec.type not in ("float", "int", "periods"):
        return {}
    return {"units": cf.udunits(spec.unit)}


def combine(sweep: Sweep, out_dir, records: list[dict]):
    """The sweep's Dataset from the points' energy.nc files and their status records."""
    import xarray as xr

    grid = {a.dim: np.asarray(a.values) for a in sweep.axes}
    shape = tuple(len(v) for v in grid.values())
    status = np.full(shape, "", dtype=object)
    message = np.full(shape, "", dtype=object)
    state = np.full(shape, "", dtype=object)
    reason = np.full(shape, "", dtype=object)
    wall = np.full(shape, np.nan)
    pieces = []
    for point, rec in zip(sweep.points, records):
        status[point.index], message[point.index], wall[point.index] = rec["status"], rec["message"], rec["wall_time"]
        if rec["status"] != "ok":
            continue
        path = sweep.points_dir(out_dir) / point.name / "energy.nc"
        try:
            energy = xr.load_dataset(path)
        except (OSError, ValueError, RuntimeError) as exc:
            raise run_folder.OutputError(path, f"cannot read ({' '.join(str(exc).split())[:160]})") from None
        state[point.index] = cf.text(energy, "vibration_state")
        reason[point.index] = str(energy.attrs.get("share_reason", ""))
        energy = energy.drop_vars("vibration_state", errors="ignore")  # a text: kept with "" for failed points
        energy.attrs = {}
        # dims without labels (e.g. period) get integer labels, so that points with more or
        # fewer entries (a sweep over drive.analysis_periods) align and pad with NaN
        energy = energy.assign_coords({d: np.arange(n) for d, n in energy.sizes.items() if d not in energy.coords})
        pieces.append(energy.expand_dims({a.dim: grid[a.dim][[i]] for a, i in zip(sweep.axes, point.index)}))
    ds = (xr.merge(pieces, join="outer", compat="no_conflicts", combine_attrs="drop_conflicts")
          if pieces else xr.Dataset())
    ds = ds.reindex(grid) if pieces else ds.assign_coords(grid)
    dims = list(grid)
    # numpy unicode arrays (not object arrays): NetCDF4 stores them as strings, and
    # xr.load_dataset gives the same values back, "" included (tests/coupling/test_sweep.py)
    ds = ds.assign(
        status=(dims, status.astype(str), {"long_name": "point status: ok | unstable | failed | interrupted"}),
        message=(dims, message.astype(str), {"long_name": "instability diagnosis or error of a point that is not ok"}),
        vibration_state=(dims, state.astype(str), {"long_name": "vibration state (energy.nc vibration_state); '' "
                                                   "when not ok"}),
        share_reason=(dims, reason.astype(str), {"long_name": "why the point's shares are NaN (energy.nc "
                                                  "attribute share_reason); '' when defined or not ok"}),
        wall_time=(dims, wall, {"units": "s", "long_name": "wall time of the point's run (manifest wall_time.total)"}),
    )
    for a in sweep.axes:
        ds[a.dim].attrs.update(key=a.key, long_name=f"swept case key {a.key}", **axis_units(a.key, grid[a.dim]))
    for name, var in ds.data_vars.items():
        if "flag_values" in var.attrs:
            # a point that is not ok has no verdict: the flag's fill value, not a NaN in a float
            var.encoding.update(dtype=np.asarray(var.attrs["flag_values"]).dtype, _FillValue=FLAG_FILL)
        elif var.dtype.kind == "f" and np.dtype(var.encoding.get("dtype", var.dtype)).kind in "iu":
            var.encoding.pop("dtype")  # a count padded with NaN where a point is not ok: stored as a float
    ds = ds.transpose(*dims, ...)
    ds.attrs = {"sweep": sweep.name, "base": str(sweep.base), "set": "; ".join(sweep.settings),
                "points_dir": str(sweep.points_dir(out_dir))}
    return ds

"""The run folder: owned by its run (no stale files), locked, resumable after a kill or a
signal, and every I/O problem one line with its own exit status (coupling.output.run_folder,
coupling.interrupt, coupling.cli).

The scenes are test_pipeline's 60-ball bed at a few drive periods: a run takes seconds, a
subprocess a few more to import Warp.
"""

from __future__ import annotations

import errno
import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import tempfile
import time

import numpy as np
import pytest
import xarray as xr

from coupling import cli, interrupt

from coupling.output import run_folder
from coupling.case import load_case, resolve_case
from coupling.stages.dem import CHECKPOINT_NAME, load_checkpoint
from coupling.pipeline import run_case
from dem.simulation import Simulation

from tests.coupling.test_pipeline import small_case

REPO = Path(__file__).resolve().parents[2]

CASE_TOML = """
[case]
name = "{name}"
seed = 3
physics = ["dem"]
fidelity = "fast"
[particles]
material = "steel_304"
diameter = 2.0e-3
count = 60
[container]
material = "pmma"
inner_diameter = 14.0e-3
inner_height = 12.0e-3
wall_thickness = 3.0e-3
lid = true
[drive]
frequency = 100.0
gamma = 3.0
transient_periods = 1
analysis_periods = {periods}
[dem]
settle_time = 0.1
time_step_fraction = 0.2
"""


def case_file(tmp_path, name="folder", periods=2) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(CASE_TOML.format(name=name, periods=periods))
    return path


def cli_argv(*args) -> list[str]:
    return [sys.executable, "-m", "coupling.cli", *map(str, args)]


def errors(stderr: str) -> list[str]:
    assert "Traceback" not in stderr, stderr
    return [line for line in stderr.splitlines() if line.startswith("error:")]


def assert_same_outputs(a_dir: Path, b_dir: Path, names=("dem.nc", "energy.nc")):
    for name in names:
        a, b = xr.load_dataset(a_dir / name), xr.load_dataset(b_dir / name)
        assert set(a.data_vars) == set(b.data_vars), name
        for v in a.data_vars:
            if a[v].dtype.kind in "fc":
                np.testing.assert_array_equal(a[v].values, b[v].values, err_msg=f"{name}:{v}")
            else:
                assert (a[v].values == b[v].values).all(), f"{name}:{v}"


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished dem-only run's folder, to copy from."""
    out = tmp_path_factory.mktemp("finished")
    return run_case(resolve_case(small_case("done")), out, progress=False).directory


def wait_for(path: Path, proc, timeout=120.0):
    t0 = time.monotonic()
    while not path.exists():
        assert proc.poll() is None, f"the run ended (status {proc.returncode}) before {path.name} appeared"
        assert time.monotonic() - t0 < timeout, f"no {path} after {timeout} s"
        time.sleep(0.02)


# ------------------------------------------------------------------------- item 4: ownership


def test_a_dem_only_rerun_removes_what_an_earlier_run_left(finished, tmp_path):
    folder = tmp_path / "out" / "done"
    shutil.copytree(finished, folder)
    stale = ["acoustic.nc", "thermal.nc", "container.vtu", "ir_outer_surface.png", "report/summary.md",
             "report/ledger.png", ".energy.nc.abc123.tmp", "checkpoint.pkl"]
    for name in stale:
        (folder / name).parent.mkdir(exist_ok=True)
        (folder / name).write_bytes(b"from an earlier run")
    r = run_case(resolve_case(small_case("done")), tmp_path / "out", progress=False)
    left = {p.name for p in folder.iterdir()}
    assert left == {".lock", "dem.nc", "energy.nc", "frames.nc", "ke_profile.png", "manifest.json",
                    "particles.vtu", "particles.pvd", "particles"}, left
    assert r.manifest["status"] == "ok"


def test_an_unstable_rerun_keeps_only_its_own_partial_files(tmp_path):
    folder = tmp_path / "boom"
    folder.mkdir()
    for name in ("manifest.json", "energy.nc", "thermal.nc"):
        (folder / name).write_text("{}")
    c = small_case("boom", time_step_fraction=1.0)  # test_pipeline's unstable scene
    c["drive"].update(frequency=20.0, gamma=6.0)
    c["interactions"] = {"steel_304/steel_304": {"restitution": 0.1}, "steel_304/pmma": {"restitution": 0.1}}
    from dem.errors import InstabilityError
    with pytest.raises(InstabilityError):
        run_case(resolve_case(c), tmp_path, progress=False, checkpoint_every=0.0)
    assert {p.name for p in folder.iterdir()} <= {".lock", "dem.nc", "manifest.json"}
    assert json.loads((folder / "manifest.json").read_text())["status"] == "unstable"


def test_a_folder_no_run_wrote_is_refused_and_left_alone(tmp_path, capsys):
    folder = tmp_path / "folder"
    folder.mkdir()
    (folder / "thesis.tex").write_text("years of work")
    rc = cli.main(["run", str(case_file(tmp_path)), "--out", str(tmp_path)])
    assert rc == cli.EXIT_IO
    (line,) = errors(capsys.readouterr().err)
    assert line.startswith(f"error: {folder}: ") and "no graindamp run wrote" in line
    assert (folder / "thesis.tex").read_text() == "years of work"


def test_a_second_run_into_a_locked_folder_is_refused(finished, tmp_path):
    folder = tmp_path / "out" / "done"
    shutil.copytree(finished, folder)
    before = {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file() and p.name != ".lock"}
    toml = tmp_path / "done.toml"
    toml.write_text(CASE_TOML.format(name="done", periods=2))
    with run_folder.lock(folder):  # as a run in progress holds it
        r = subprocess.run(cli_argv("run", toml, "--out", tmp_path / "out"), capture_output=True,
                           text=True, cwd=REPO, timeout=300)
        with pytest.raises(run_folder.OutputError, match="another graindamp run"):
            run_case(resolve_case(small_case("done")), tmp_path / "out", progress=False)
    assert r.returncode == cli.EXIT_IO, r.stderr
    (line,) = errors(r.stderr)
    assert line.startswith(f"error: {folder}: another graindamp run is writing into this folder "
                           f"(process {os.getpid()})"), line
    # refused before it touched anything
    assert {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file() and p.name != ".lock"} == before
    # and the lock went with its holder
    assert run_case(resolve_case(small_case("done")), tmp_path / "out", progress=False).manifest["status"] == "ok"


def test_a_dead_holder_leaves_no_stale_lock(tmp_path):
    folder = tmp_path / "f"
    folder.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", "import sys, time; from coupling.output import run_folder\n"
                               f"with run_folder.lock({str(folder)!r}):\n    print('held', flush=True); time.sleep(60)"],
                              cwd=REPO, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(run_folder.OutputError, match=f"process {holder.pid}"):
            with run_folder.lock(folder):
                pass
    finally:
        holder.kill()
        holder.wait()
    with run_folder.lock(folder):  # SIGKILL released it
        pass


# --------------------------------------------------------------- resume after a kill (items 6, 7)


def test_a_run_killed_after_its_first_checkpoint_resumes_bit_identical(tmp_path):
    toml = case_file(tmp_path, "killed", periods=4)
    whole = run_case(load_case(toml), tmp_path / "whole", progress=False)
    argv = cli_argv("run", toml, "--out", tmp_path / "cut", "--checkpoint-every", "0")
    folder = tmp_path / "cut" / "killed"
    proc = subprocess.Popen(argv, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        wait_for(folder / CHECKPOINT_NAME, proc)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    assert not (folder / "energy.nc").exists()
    r = subprocess.run(argv, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["resumed_from_checkpoint"] and not whole.manifest["resumed_from_checkpoint"]
    assert not (folder / CHECKPOINT_NAME).exists()
    assert_same_outputs(whole.directory, folder)


def test_a_signal_checkpoints_at_the_end_of_the_period_and_resumes_bit_identical(tmp_path, monkeypatch):
    c = lambda: resolve_case(small_case("signalled") | {"drive": {**small_case()["drive"], "analysis_periods": 3}})
    whole = run_case(c(), tmp_path / "whole", progress=False)
    real_run = Simulation.run
    calls = {"analysis": 0}

    def signalled_run(self, n_steps, record_every=0, **kw):
        if record_every:
            calls["analysis"] += 1
            if calls["analysis"] == 2:  # Ctrl-C in the middle of the second analysis period
                os.kill(os.getpid(), signal.SIGINT)
        return real_run(self, n_steps, record_every, **kw)

    monkeypatch.setattr(Simulation, "run", signalled_run)
    before = signal.getsignal(signal.SIGINT)
    with interrupt.handlers(), pytest.raises(interrupt.Interrupted) as stop:
        # no periodic checkpoint in this run: the one found is the signal's
        run_case(c(), tmp_path / "cut", progress=False, checkpoint_every=1e9)
    folder = tmp_path / "cut" / "signalled"
    assert stop.value.signum == signal.SIGINT and stop.value.exit_status == 130
    assert stop.value.checkpoint == folder / CHECKPOINT_NAME
    saved = load_checkpoint(folder / CHECKPOINT_NAME, c())
    assert (saved["phase"], saved["done"]) == ("analysis", 2)  # the period it was in ran to its end
    assert signal.getsignal(signal.SIGINT) is before  # handlers restored
    monkeypatch.setattr(Simulation, "run", real_run)
    resumed = run_case(c(), tmp_path / "cut", progress=False)
    assert resumed.manifest["resumed_from_checkpoint"]
    assert_same_outputs(whole.directory, folder)


@pytest.mark.parametrize("signum, status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_sigint_and_sigterm_write_a_checkpoint_and_exit_128_plus_the_signal(tmp_path, signum, status):
    toml = case_file(tmp_path, "stopped", periods=30)
    folder = tmp_path / "out" / "stopped"
    proc = subprocess.Popen(cli_argv("run", toml, "--out", tmp_path / "out", "--checkpoint-every", "0"),
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(folder / CHECKPOINT_NAME, proc)
        proc.send_signal(signum)
        _, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == status, stderr
    assert "Traceback" not in stderr, stderr
    (line,) = [s for s in stderr.splitlines() if s.startswith("interrupted")]
    assert line == (f"interrupted ({signal.Signals(signum).name}): checkpoint in {folder / CHECKPOINT_NAME}; "
                    "run the same command again to resume")
    saved = load_checkpoint(folder / CHECKPOINT_NAME, load_case(toml))
    assert saved is not None and saved["phase"] in ("transient", "analysis")
    assert not (folder / "energy.nc").exists()


def test_checkpoint_every_must_be_seconds(tmp_path, capsys):
    assert cli.main(["run", str(case_file(tmp_path)), "--checkpoint-every", "-1"]) == cli.EXIT_BAD_CASE
    assert "--checkpoint-every = -1.0" in capsys.readouterr().err


# --------------------------------------------------------------------------- sweeps (item 6)

SWEEP = """
base = "tiny.toml"
[axes]
"drive.gamma" = [2, 3.5]
"""


def test_a_killed_sweep_continues_each_point_from_its_checkpoint(tmp_path, monkeypatch):
    from coupling.sweep import load_sweep, run_point, run_sweep

    (tmp_path / "tiny.toml").write_text(CASE_TOML.format(name="tiny", periods=3))
    path = tmp_path / "two.toml"
    path.write_text(SWEEP)
    sweep = load_sweep(path)
    whole = tmp_path / "whole"
    for p in sweep.points:
        assert run_point(p.case, str(whole), checkpoint_every=0.0)["status"] == "ok"

    # the first sweep: its first point finishes, its second is killed in its third analysis period
    cut = sweep.points_dir(tmp_path / "cut")
    assert run_point(sweep.points[0].case, str(cut), checkpoint_every=0.0)["status"] == "ok"
    real_run = Simulation.run
    calls = {"analysis": 0}

    def dying_run(self, n_steps, record_every=0, **kw):
        if record_every:
            calls["analysis"] += 1
            if calls["analysis"] == 3:
                raise SystemExit("the worker was killed")
        return real_run(self, n_steps, record_every, **kw)

    monkeypatch.setattr(Simulation, "run", dying_run)
    with pytest.raises(SystemExit):
        run_point(sweep.points[1].case, str(cut), checkpoint_every=0.0)
    second = cut / sweep.points[1].name
    assert (second / CHECKPOINT_NAME).exists() and not (second / "energy.nc").exists()
    monkeypatch.setattr(Simulation, "run", real_run)

    # the same sweep again, on a worker process
    again = run_sweep(path, tmp_path / "cut", workers=1, progress=False, checkpoint_every=0.0)
    assert [(r["status"], r["ran"]) for r in again.records] == [("ok", False), ("ok", True)], again.records
    assert json.loads((second / "manifest.json").read_text())["resumed_from_checkpoint"]
    for p in sweep.points:
        assert_same_outputs(whole / p.name, cut / p.name)


def test_sigint_to_a_sweep_checkpoints_its_running_points(tmp_path):
    (tmp_path / "tiny.toml").write_text(CASE_TOML.format(name="tiny", periods=40))
    path = tmp_path / "one.toml"
    path.write_text('base = "tiny.toml"\n[axes]\n"drive.gamma" = [3]\n')
    folder = tmp_path / "out" / "one" / "points" / "tiny__gamma3"
    proc = subprocess.Popen(cli_argv("sweep", path, "--out", tmp_path / "out", "--workers", "1",
                                     "--checkpoint-every", "0"),
                            cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(folder / CHECKPOINT_NAME, proc)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr, stderr
    (line,) = [s for s in stderr.splitlines() if s.startswith("interrupted")]
    assert line.startswith(f"interrupted (SIGINT): 1 point(s) checkpointed under {folder.parent}"), line
    from coupling.sweep import load_sweep
    assert load_checkpoint(folder / CHECKPOINT_NAME, load_sweep(path).points[0].case) is not None
    assert not (folder / "energy.nc").exists() and not (tmp_path / "out" / "one" / "sweep.nc").exists()


# ------------------------------------------------------------------------ I/O errors (item 8)


def run_cli(capsys, *args) -> tuple[int, str]:
    rc = cli.main([str(a) for a in args])
    (line,) = errors(capsys.readouterr().err)
    return rc, line


def test_out_is_a_file(tmp_path, capsys):
    f = tmp_path / "afile"
    f.write_text("")
    assert run_cli(capsys, "run", case_file(tmp_path), "--out", f) == (cli.EXIT_IO, f"error: {f}: is a file, not a folder")
    assert run_cli(capsys, "run", case_file(tmp_path), "--out", f / "sub") == (
        cli.EXIT_IO, f"error: {f}: is a file, not a folder")


def test_the_run_folder_is_a_file(tmp_path, capsys):
    (tmp_path / "folder").write_text("")
    assert run_cli(capsys, "run", case_file(tmp_path), "--out", tmp_path) == (
        cli.EXIT_IO, f"error: {tmp_path / 'folder'}: is a file, not a folder")


def test_an_empty_out_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, line = run_cli(capsys, "run", case_file(tmp_path), "--out", "")
    assert rc == cli.EXIT_IO and line.startswith('error: --out "": ')
    assert not (tmp_path / "folder").exists()
    rc, line = run_cli(capsys, "sweep", case_file(tmp_path), "--out", "")
    assert rc == cli.EXIT_IO and line.startswith('error: --out "": ')


def test_a_symlinked_run_folder_is_refused(finished, tmp_path, capsys):
    real = tmp_path / "elsewhere" / "folder"
    shutil.copytree(finished, real)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "folder").symlink_to(real)
    rc, line = run_cli(capsys, "run", case_file(tmp_path), "--out", tmp_path / "out")
    assert rc == cli.EXIT_IO and line.startswith(f"error: {tmp_path / 'out' / 'folder'}: is a symbolic link")
    assert sorted(p.name for p in real.iterdir()) == sorted(p.name for p in finished.iterdir())


@pytest.mark.parametrize("err", [PermissionError(errno.EACCES, "Permission denied"),
                                 OSError(errno.EROFS, "Read-only file system"),
                                 OSError(errno.ENOSPC, "No space left on device")])
def test_an_unwritable_folder_is_found_before_any_compute(tmp_path, capsys, monkeypatch, err):
    # tests run as root, whom chmod does not stop: the probe's file creation fails as it would
    folder = tmp_path / "folder"
    real_mkstemp = tempfile.mkstemp

    def mkstemp(*args, dir=None, **kw):
        if dir is not None and Path(dir) == folder:
            raise err
        return real_mkstemp(*args, dir=dir, **kw)

    def no_compute(*args, **kw):
        raise AssertionError("the DEM started in a folder that cannot take its outputs")
    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    monkeypatch.setattr("coupling.pipeline.run_dem", no_compute)
    rc, line = run_cli(capsys, "run", case_file(tmp_path), "--out", tmp_path)
    assert (rc, line) == (cli.EXIT_IO, f"error: {folder}: not writable ({err.strerror})")


def test_a_full_disk_while_writing_is_one_line(tmp_path, capsys, monkeypatch):
    def full(self, path, *args, **kw):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(xr.Dataset, "to_netcdf", full)
    rc, line = run_cli(capsys, "run", case_file(tmp_path), "--out", tmp_path)
    assert rc == cli.EXIT_IO
    assert line == f"error: {tmp_path / 'folder' / 'dem.nc'}: cannot write (No space left on device)"
    assert not [p for p in (tmp_path / "folder").iterdir() if p.name.endswith(".tmp")]  # no temporaries left


def test_netcdf_reports_a_full_disk_without_errno(tmp_path, monkeypatch):
    # netCDF4 raises RuntimeError("NetCDF: HDF error") on a full disk (seen on a 200 kB tmpfs)
    from coupling.output.files import write_dataset

    def hdf_error(self, path, *args, **kw):
        raise RuntimeError("NetCDF: HDF error")
    monkeypatch.setattr(xr.Dataset, "to_netcdf", hdf_error)
    monkeypatch.setattr(shutil, "disk_usage", lambda p: shutil._ntuple_diskusage(10 << 20, 10 << 20, 0))
    with pytest.raises(run_folder.OutputError) as e:
        write_dataset(xr.Dataset({"a": ("x", np.zeros(10))}), tmp_path / "e.nc")
    assert str(e.value).startswith(f"{tmp_path / 'e.nc'}: cannot write (No space left on device")


def test_sweep_out_is_a_file(tmp_path, capsys):
    (tmp_path / "tiny.toml").write_text(CASE_TOML.format(name="tiny", periods=2))
    (tmp_path / "two.toml").write_text(SWEEP)
    f = tmp_path / "afile"
    f.write_text("")
    assert run_cli(capsys, "sweep", tmp_path / "two.toml", "--out", f) == (
        cli.EXIT_IO, f"error: {f}: is a file, not a folder")


@pytest.mark.parametrize("damage", ["garbage", "truncated"])
def test_report_on_a_corrupt_energy_nc(finished, tmp_path, capsys, damage):
    d = tmp_path / "done"
    shutil.copytree(finished, d)
    energy = d / "energy.nc"
    energy.write_bytes(b"not netcdf at all" if damage == "garbage" else energy.read_bytes()[:2000])
    rc, line = run_cli(capsys, "report", d)
    assert rc == cli.EXIT_IO and line.startswith(f"error: {energy}: cannot read ("), line


@pytest.mark.parametrize("text", ['{"status": "ok", "case": ', "[1, 2]", "\udcff"])
def test_report_on_a_corrupt_manifest(finished, tmp_path, capsys, text):
    d = tmp_path / "done"
    shutil.copytree(finished, d)
    (d / "manifest.json").write_bytes(text.encode(errors="surrogateescape"))
    rc, line = run_cli(capsys, "report", d)
    assert rc == cli.EXIT_IO and line.startswith(f"error: {d / 'manifest.json'}: cannot read ("), line

"""`graindamp sweep`: points on dask workers, one combined Dataset, resume, bad sweep files.

The runs use a 60-ball bed in a 14 mm cup for 3 drive periods at the fast preset (as in
test_pipeline.py, at the preset's time step), so a point takes about a second once a worker
has imported the code; starting and stopping the worker processes costs more than that.
"""

from __future__ import annotations

import json
import math
import os
import sys
import types
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from coupling import cli
from coupling import sweep as sweep_mod
from coupling.cli import format_case
from coupling.sweep import load_sweep, run_point, run_sweep

REPO = Path(__file__).resolve().parents[2]

TINY = """
[case]
name = "tiny"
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
[drive]
frequency = 100.0
gamma = 3.0
transient_periods = 1
analysis_periods = 2
[dem]
settle_time = 0.1
"""

# strong damping (e = 0.1) at the largest step validation allows (1 Rayleigh time) breaks the
# dashpot's explicit stability bound in the 1 m/s impacts of a 20 Hz, Γ 6 drive
# (test_pipeline.py, docs/stability.md): the run must stop as unstable; at the fast preset's
# 0.5 Rayleigh times it runs
DAMPED = TINY.replace("frequency = 100.0\ngamma = 3.0", "frequency = 20.0\ngamma = 6.0") + """
[interactions."steel_304/steel_304"]
restitution = 0.1
[interactions."steel_304/pmma"]
restitution = 0.1
"""


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def cluster():
    """Two local worker processes shared by the tests that pass a scheduler address."""
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c.scheduler_address


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    write(d / "tiny.toml", TINY)
    path = write(d / "two.toml", """
base = "tiny.toml"
[axes]
"drive.frequency" = [100]
"drive.gamma" = [2, 3.5]
""")
    out = d / "out"
    # the default path: a LocalCluster of two single-threaded workers
    return path, out, run_sweep(path, out, workers=2, progress=False)


def test_points_are_named_from_the_base_and_their_values(swept):
    path, out, result = swept
    names = [r["name"] for r in result.records]
    assert names == ["tiny__frequency100__gamma2", "tiny__frequency100__gamma3.5"]
    assert [r["status"] for r in result.records] == ["ok", "ok"], result.records
    for name in names:
        assert (out / "two" / "points" / name / "energy.nc").is_file()


def test_combined_dataset_stacks_each_points_energy(swept):
    path, out, result = swept
    ds = xr.load_dataset(out / "two" / "sweep.nc")
    assert dict(ds.sizes)["drive_frequency"] == 1 and dict(ds.sizes)["drive_gamma"] == 2
    assert ds.drive_gamma.attrs["key"] == "drive.gamma" and ds.drive_frequency.attrs["key"] == "drive.frequency"
    np.testing.assert_array_equal(ds.drive_gamma.values, [2.0, 3.5])
    assert ds.dissipation.dims == ("drive_frequency", "drive_gamma", "mechanism", "contact")
    assert ds.input_work.dims == ("drive_frequency", "drive_gamma")
    for rec, gamma in zip(result.records, (2.0, 3.5)):
        point_dir = out / "two" / "points" / rec["name"]
        energy = xr.load_dataset(point_dir / "energy.nc")
        manifest = json.loads((point_dir / "manifest.json").read_text())
        at = ds.sel(drive_frequency=100, drive_gamma=gamma)
        assert manifest["case"]["drive"]["gamma"] == gamma
        for v in energy.data_vars:
            np.testing.assert_array_equal(at[v].values, energy[v].values, err_msg=v)
            assert at[v].attrs.get("units") == energy[v].attrs.get("units"), v
        assert str(at.status.values) == "ok" and str(at.message.values) == ""
        assert str(at.vibration_state.values) == str(energy.vibration_state.values)
        assert float(at.wall_time) == manifest["wall_time"]["total"]
    # what was returned is what was written (strings included)
    xr.testing.assert_equal(ds, result.dataset)


def test_sweep_file_follows_the_cf_rules_with_each_points_verdict(swept, tmp_path):
    """sweep.nc passes tests/coupling/cf_rules.py; swept axes carry their case key's units;
    steady is a flag per point, its fill value where a point has no verdict."""
    sys.path.insert(0, str(Path(__file__).parent))
    from cf_rules import file_problems
    from coupling.output.files import write_dataset
    from coupling.sweep import combine, load_sweep

    path, out, result = swept
    f = out / "two" / "sweep.nc"
    # the points' own files too: a run without heat and sound (test_full_case checks one with both)
    files = [f, *sorted((out / "two" / "points").glob("*/*.nc"))]
    assert len(files) == 1 + 2 * 3
    problems = [p for g in files for p in file_problems(g)]
    assert not problems, problems
    ds = xr.load_dataset(f)
    assert ds.drive_frequency.attrs["units"] == "Hz" and ds.drive_gamma.attrs["units"] == "1"
    for rec, gamma in zip(result.records, (2.0, 3.5)):
        energy = xr.load_dataset(out / "two" / "points" / rec["name"] / "energy.nc")
        assert float(ds.steady.sel(drive_frequency=100, drive_gamma=gamma)) == int(energy.steady)
    # the second point failed: no verdict there, and the file still passes
    records = [result.records[0], {**result.records[1], "status": "failed", "message": "boom"}]
    write_dataset(combine(load_sweep(path), out, records), tmp_path / "sweep.nc")
    assert not file_problems(tmp_path / "sweep.nc"), file_problems(tmp_path / "sweep.nc")
    with xr.open_dataset(tmp_path / "sweep.nc", mask_and_scale=False) as raw:
        assert raw.steady.dtype == np.int8 and int(raw.steady.values[0, 1]) == raw.steady.attrs["_FillValue"]
    failed = xr.load_dataset(tmp_path / "sweep.nc")
    assert np.isnan(failed.steady.values[0, 1]) and str(failed.vibration_state.values[0, 1]) == ""


def test_rerun_runs_nothing(swept, monkeypatch):
    path, out, first = swept
    points = out / "two" / "points"
    stamps = {p.name: (p / "manifest.json").stat().st_mtime_ns for p in points.iterdir()}

    def no_cluster(*args, **kwargs):
        raise AssertionError("a completed sweep must not start workers")
    monkeypatch.setattr(sweep_mod, "_execute", no_cluster)
    again = run_sweep(path, out, progress=False)
    assert [r["ran"] for r in again.records] == [False, False]
    assert [r["status"] for r in again.records] == ["ok", "ok"]
    assert {p.name: (p / "manifest.json").stat().st_mtime_ns for p in points.iterdir()} == stamps
    xr.testing.assert_equal(again.dataset, first.dataset)


def test_a_changed_case_is_not_done(swept):
    path, out, result = swept
    # same point names, another resolved case: the manifest's case no longer matches
    changed = write(path.parent / "two.toml.changed", path.read_text() + '[set]\n"case.seed" = 4\n')
    sweep = load_sweep(changed)
    points = out / "two" / "points"
    assert [p.name for p in sweep.points] == [r["name"] for r in result.records]
    assert all(sweep_mod.done_record(p, points / p.name) is None for p in sweep.points)
    same = load_sweep(path)
    assert all(sweep_mod.done_record(p, points / p.name)["status"] == "ok" for p in same.points)


def test_unstable_point_is_recorded_and_the_other_finishes(tmp_path, cluster, capsys):
    write(tmp_path / "damped.toml", DAMPED)
    path = write(tmp_path / "dt.toml", """
base = "damped.toml"
name = "dt"
[axes]
"dem.time_step_fraction" = [0.5, 1.0]
""")
    out = tmp_path / "out"
    rc = cli.main(["sweep", str(path), "--out", str(out), "--scheduler", cluster])
    captured = capsys.readouterr()
    printed = captured.out
    assert rc == 1
    # no terminal for a bar: one log line per finished point, the last one counting both
    finished = [line for line in captured.err.splitlines() if line.startswith("sweep: ")]
    assert len(finished) == 2 and finished[-1].startswith("sweep: 2/2 points finished"), captured.err
    assert any("unstable after" in line for line in finished)
    assert "tiny__time_step_fraction0.5" in printed and "tiny__time_step_fraction1.0" in printed
    assert "unstable" in printed and "1 of 2 points ok" in printed
    ds = xr.load_dataset(out / "dt" / "sweep.nc")
    assert ds.status.values.tolist() == ["ok", "unstable"]
    assert "time step" in str(ds.message.values[1])
    assert ds.vibration_state.values[1] == "" and ds.vibration_state.values[0] != ""
    assert math.isfinite(float(ds.input_work[0])) and math.isnan(float(ds.input_work[1]))
    assert np.isnan(ds.dissipation[1].values).all()
    # a re-run retries the point that is not ok and keeps the one that is
    again = run_sweep(path, out, scheduler=cluster, progress=False)
    assert [(r["status"], r["ran"]) for r in again.records] == [("ok", False), ("unstable", True)]


def test_a_point_that_raises_is_recorded_as_failed(tmp_path, monkeypatch):
    def run_case(case, out_dir, progress=None):
        raise OSError("disk full")
    monkeypatch.setitem(sys.modules, "coupling.pipeline", types.SimpleNamespace(run_case=run_case))
    write(tmp_path / "tiny.toml", TINY)
    sweep = load_sweep(write(tmp_path / "s.toml", 'base = "tiny.toml"\n[axes]\n"drive.gamma" = [2]\n'))
    rec = run_point(sweep.points[0].case, str(tmp_path / "points"))
    assert rec["status"] == "failed" and rec["message"] == "OSError: disk full" and rec["ran"]


def test_axis_keys_and_point_names(tmp_path):
    write(tmp_path / "tiny.toml", TINY)
    path = write(tmp_path / "s.toml", """
base = "tiny.toml"
[set]
"materials.pmma.density" = 1200.0
[axes.drive]                                  # unquoted dotted keys work too
amplitude = [1.0e-4, 2.0e-4]                  # drops the base case's drive.gamma, as --set does
[axes]
"materials.steel_304.density" = [7800, 8000]
'interactions."steel_304/pmma".restitution' = [0.5]
""")
    sweep = load_sweep(path)
    assert [a.key for a in sweep.axes] == ["drive.amplitude", "materials.steel_304.density",
                                           'interactions."steel_304/pmma".restitution']
    assert [a.dim for a in sweep.axes] == ["drive_amplitude", "materials_steel_304_density",
                                           "interactions_steel_304_pmma_restitution"]
    first = sweep.points[0]
    assert first.name == "tiny__amplitude0.0001__density7800__restitution0.5"
    assert first.case.drive.amplitude == 1.0e-4 and first.case.materials["pmma"].density == 1200.0
    assert first.case.particle_wall.restitution == 0.5
    assert [p.name for p in load_sweep(path).points] == [p.name for p in sweep.points]  # deterministic
    # two axes ending in the same key are labelled by their whole keys
    write(path, 'base = "tiny.toml"\n[axes]\n"materials.steel_304.density" = [7800]\n'
                '"materials.pmma.density" = [1190]\n')
    assert load_sweep(path).points[0].name == "tiny__materials_steel_304_density7800__materials_pmma_density1190"
    # names stay within the case-name limit, and distinct
    write(tmp_path / "tiny.toml", TINY.replace('name = "tiny"', f'name = "{"t" * 95}"'))
    write(path, 'base = "tiny.toml"\n[axes]\n"drive.gamma" = [2, 3]\n')
    names = [p.name for p in load_sweep(path).points]
    assert all(len(n) <= 100 for n in names) and len(set(names)) == 2


def assert_bad_sweep(capsys, argv, *needles):
    rc = cli.main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1, err
    for needle in needles:
        assert needle in err, err


@pytest.mark.parametrize("text, needles", [
    ('base = "tiny.toml"\nbasis = 1\n[axes]\n"drive.gamma" = [2]\n', ["basis", "unknown key"]),
    ('base = "nope.toml"\n[axes]\n"drive.gamma" = [2]\n', ["base", "nope.toml"]),
    ('[axes]\n"drive.gamma" = [2]\n', ["base", "required"]),
    ('base = "tiny.toml"\n', ["axes", "required"]),
    ('base = "tiny.toml"\n[axes]\n"drive.gamma" = []\n', ['axes."drive.gamma"', "at least one"]),
    ('base = "tiny.toml"\n[axes]\n"drive.gamma" = 2.5\n', ['axes."drive.gamma"', "list"]),
    ('base = "tiny.toml"\n[axes]\n"drive.gamma" = [2, 2.0]\n', ['axes."drive.gamma"', "repeats"]),
    ('base = "tiny.toml"\n[axes]\n"drive.gamma" = [2, -1]\n', ["drive.gamma = -1", "(0, 100]", "tiny__gamma-1"]),
    ('base = "tiny.toml"\n[axes]\n"drive.frequncy" = [20]\n', ["drive.frequncy", "unknown key"]),
    ('base = "tiny.toml"\n[set]\n"case.fidelity" = "quick"\n[axes]\n"drive.gamma" = [2]\n', ["case.fidelity", "fast"]),
    ('base = "tiny.toml"\n[axes]\n"drive.gamma" = [2\n', ["s.toml", "invalid TOML"]),
])
def test_malformed_sweep_exits_2_naming_the_key(tmp_path, capsys, text, needles):
    write(tmp_path / "tiny.toml", TINY)
    path = write(tmp_path / "s.toml", text)
    assert_bad_sweep(capsys, ["sweep", str(path), "--out", str(tmp_path / "out")], *needles)
    assert not (tmp_path / "out").exists()  # nothing ran


@pytest.mark.parametrize("kind, needle", [("fifo", "FIFO (named pipe)"), ("device", "character device"),
                                          ("directory", "is a directory"), ("big", "above the limit of 100 bytes")])
def test_base_must_be_a_small_regular_file(tmp_path, capsys, monkeypatch, kind, needle):
    """A base pointing at a FIFO must not block, /dev/zero must not fill memory: refused with
    exit 2 naming the key base and the path, before any point is resolved."""
    base = tmp_path / "base.toml"  # named as a relative path, so the sweep file is under 100 bytes
    if kind == "fifo":
        if not hasattr(os, "mkfifo"):
            pytest.skip("needs FIFOs")
        os.mkfifo(base)
    elif kind == "device":
        if not Path("/dev/zero").exists():
            pytest.skip("needs /dev/zero")
        base = Path("/dev/zero")
    elif kind == "directory":
        base.mkdir()
    else:
        write(base, TINY)
        monkeypatch.setattr(sweep_mod, "MAX_TOML_BYTES", 100)
    shown = base.name if base.parent == tmp_path else str(base)
    path = write(tmp_path / "s.toml", f'base = "{shown}"\n[axes]\n"drive.gamma" = [2]\n')
    assert_bad_sweep(capsys, ["sweep", str(path), "--out", str(tmp_path / "out")], f'base = "{shown}"', needle)
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("option, needle", [(["--workers", "0"], "--workers"),
                                            (["--scheduler", "no-port"], "--scheduler")])
def test_bad_cluster_option_exits_2(tmp_path, capsys, option, needle):
    write(tmp_path / "tiny.toml", TINY)
    path = write(tmp_path / "s.toml", 'base = "tiny.toml"\n[axes]\n"drive.gamma" = [2]\n')
    assert_bad_sweep(capsys, ["sweep", str(path), "--out", str(tmp_path / "out"), *option], needle)
    assert not (tmp_path / "out").exists()
    # the failed client must not leave dask pointed at a distributed scheduler: later NetCDF writes
    # in this process would then wait on a distributed lock
    import dask
    from dask.base import get_scheduler
    assert dask.config.get("scheduler", None) != "dask.distributed"
    assert "Client" not in type(getattr(get_scheduler(), "__self__", None)).__name__


def test_fig6_sweep_validates():
    sweep = load_sweep(REPO / "cases" / "fig6_sweep.toml")
    freqs, gammas = [20, 50, 100, 150, 200, 250, 300], [0.8, 1.2, 2.5, 6]
    assert [a.key for a in sweep.axes] == ["drive.frequency", "drive.gamma"]
    assert len(sweep.points) == len(freqs) * len(gammas)
    assert len({p.name for p in sweep.points}) == len(sweep.points)
    for p in sweep.points:
        f, g = p.values
        assert p.case.drive.frequency == f and p.case.drive.gamma == pytest.approx(g)
        assert p.case.particles.count == 17048 and p.case.name == p.name
        assert "Γ = " in format_case(p.case)  # what `graindamp check` prints, for every point


def test_fig7_sweep_validates():
    sweep = load_sweep(REPO / "cases" / "fig7_sweep.toml")
    assert [a.key for a in sweep.axes] == ["particles.diameter"]
    diameters = [p.case.particles.diameter for p in sweep.points]
    assert diameters == pytest.approx([1e-3, 2e-3, 3e-3, 4e-3, 5e-3])
    for p in sweep.points:
        ball = 7800.0 * math.pi / 6 * p.case.particles.diameter ** 3
        # N = round(M / m_ball): the placed mass is within half a ball of 557 g
        assert abs(p.case.particles.total_mass - 0.557) <= 0.5 * ball
        format_case(p.case)
    counts = [p.case.particles.count for p in sweep.points]
    assert counts == sorted(counts, reverse=True) and counts[1] == 17048

"""The DEM stage of `graindamp run` end to end, on a scene small enough for a unit test."""

import json
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from coupling.case import resolve_case
from coupling.pipeline import load_result, run_case


def small_case(name="small", **dem):
    dem.setdefault("time_step_fraction", 0.2)  # closure is second order in dt: 5e-4 here, 3e-3 at 0.5
    return {
        "case": {"name": name, "seed": 3, "physics": ["dem"], "fidelity": "fast"},
        "particles": {"material": "steel_304", "diameter": 2.0e-3, "count": 60},
        "container": {"material": "pmma", "inner_diameter": 14.0e-3, "inner_height": 12.0e-3,
                      "wall_thickness": 3.0e-3, "lid": True},
        "drive": {"frequency": 100.0, "gamma": 3.0, "transient_periods": 1, "analysis_periods": 2},
        "dem": {"settle_time": 0.1, **dem},
    }


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    return run_case(resolve_case(small_case()), out, progress=False)


def test_outputs_exist_with_units(result):
    for f in ("dem.nc", "energy.nc", "manifest.json"):
        assert (result.directory / f).exists()
    e = xr.load_dataset(result.directory / "energy.nc")
    for v in ("input_work", "input_power", "dissipation", "stored_energy_change", "closure_residual"):
        assert "units" in e[v].attrs, v
    assert list(e.dissipation.dims) == ["mechanism", "contact"]
    assert set(e.mechanism.values) == {"normal_damping", "tangential_damping", "sliding", "rolling"}
    d = xr.load_dataset(result.directory / "dem.nc")
    for v in d.data_vars:
        assert "units" in d[v].attrs, v
    m = json.loads((result.directory / "manifest.json").read_text())
    assert m["status"] == "ok" and m["seed"] == 3 and "transient" in m["wall_time"]


def test_ledger_closes_over_the_window(result):
    e = result.energy
    # PHYSICS §3: a healthy run closes to 1e-3 of the input work
    assert float(e.input_work) > 0
    assert abs(float(e.closure_residual)) <= 1e-3 * float(e.input_work)
    assert (e.dissipation.values >= 0).all()


def test_sampled_input_power_agrees_with_the_ledger(result):
    e = result.energy
    # 50 samples per period of a smooth-ish signal: a few per cent of sampling error
    assert float(e.input_power_sampled) == pytest.approx(float(e.input_power), rel=0.1)


def test_window_spans_whole_periods(result):
    d = result.dem
    period = 1 / 100.0
    span = float(d.time[-1] - d.time[0])
    assert span == pytest.approx(2 * period, rel=1e-9)


def test_same_case_same_outputs(result, tmp_path):
    again = run_case(resolve_case(small_case()), tmp_path, progress=False)
    for v in result.dem.data_vars:
        np.testing.assert_array_equal(result.dem[v].values, again.dem[v].values, err_msg=v)


def test_load_result_round_trip(result):
    r = load_result(result.directory)
    assert float(r.energy.input_work) == float(result.energy.input_work)


def test_unstable_run_exits_3_and_keeps_its_manifest(tmp_path):
    # strong damping (e = 0.1) at the largest step validation allows (1 t_R) breaks the explicit
    # stability bound of the dashpot (c dt / m* > 2) in 1 m/s impacts of softened contacts
    # (docs/stability.md): the run must then stop with a diagnosis instead of writing NaNs
    case = tmp_path / "boom.toml"
    case.write_text("""
[case]
name = "boom"
physics = ["dem"]
fidelity = "fast"
seed = 3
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
frequency = 20.0
gamma = 6.0
transient_periods = 1
analysis_periods = 2
[dem]
settle_time = 0.1
time_step_fraction = 1.0
[interactions."steel_304/steel_304"]
restitution = 0.1
[interactions."steel_304/pmma"]
restitution = 0.1
""")
    r = subprocess.run([sys.executable, "-m", "coupling.cli", "run", str(case), "--out", str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode == 3, r.stderr
    assert "Traceback" not in r.stderr
    assert "unstable" in r.stderr and "time step" in r.stderr
    m = json.loads((tmp_path / "boom" / "manifest.json").read_text())
    assert m["status"] == "unstable" and m["diagnosis"]
    assert not (tmp_path / "boom" / "energy.nc").exists()  # no books from a diverged run


def test_dem_and_heat_through_the_pipeline(tmp_path):
    c = small_case("heated")
    c["case"]["physics"] = ["dem", "thermal"]
    c["thermal"] = {"duration": 600.0, "time_step": 10.0}
    r = run_case(resolve_case(c), tmp_path, progress=False)
    assert (r.directory / "thermal.nc").exists() and (r.directory / "ir_outer_surface.png").exists()
    e = xr.load_dataset(r.directory / "energy.nc")
    for v in ("heat_stored", "heat_convected", "heat_radiated", "alpha_h_paper"):
        assert "units" in e[v].attrs, v
    generated = float(e.heat_generated)
    assert generated > 0
    # the heat model's books close to rounding (thermal.solver), whatever the DEM did
    assert abs(float(e.heat_budget_residual)) <= 1e-8 * generated
    # the DEM's per-body heat booking and its energy ledger agree at O(dt)
    window_power = float(e.dissipation.sum()) / (float(e.window_end) - float(e.window_start))
    assert float(e.heat_booked_power) == pytest.approx(window_power, rel=0.05)
    # the heat stage is driven by the dissipated part of the input work (no sound stage here)
    assert generated == pytest.approx(float(e.input_power) * 600.0, rel=1e-12)
    assert float(e.heat_source_scale) == pytest.approx(float(e.input_power) / float(e.heat_booked_power),
                                                       rel=1e-12)
    assert 0.0 < float(e.thermal_share) <= 1.0 and float(e.thermal_time_constant) > 0.0
    assert r.manifest["wall_time"]["heat"] > 0
    # the manifest says why the step run differs from the case's: lengthened to fit the records
    knobs = r.manifest["fidelity_knobs"]
    assert knobs["requested_time_step"] == r.manifest["case"]["dem"]["time_step"]
    assert knobs["requested_time_step"] <= knobs["time_step"] <= 1.05 * knobs["requested_time_step"]
    assert "lengthened" in knobs["time_step_note"]


def test_run_from_an_imported_packing(tmp_path):
    # a bed from another DEM code: columns x, y, z, radius (m), axis at x = y = 0, bottom at z = 0
    from dem.packing import lattice_positions
    from dem.model import Container
    pts = lattice_positions(40, 1.0e-3, Container(7.0e-3, 12.0e-3), seed=1)
    csv = tmp_path / "bed.csv"
    np.savetxt(csv, np.column_stack([pts, np.full(len(pts), 1.0e-3)]), delimiter=",",
               header="x,y,z,radius", comments="")
    c = small_case("imported")
    del c["particles"]["count"]
    c["particles"]["packing"] = str(csv)
    r = run_case(resolve_case(c, tmp_path), tmp_path, progress=False)
    assert r.manifest["dem"]["particles"] == 40
    assert r.manifest["settle"]["packing"] == str(csv)
    # its pairs within 2 % of touching at rest, per particle (two layers of the 14 mm cup hold 89
    # balls: the count is the whole bed's), counted here by brute force
    gap = np.linalg.norm(pts[:, None] - pts[None], axis=-1)[np.triu_indices(len(pts), 1)]
    assert r.manifest["settle"]["rest_coordination"] == pytest.approx(2 * np.sum(gap < 2.04e-3) / len(pts))
    assert float(r.energy.input_work) > 0

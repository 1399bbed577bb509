"""One small case through every stage: DEM, heat, sound with k-Wave windows, outputs, report."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from test_pipeline import small_case  # noqa: E402

from coupling.case import resolve_case
from coupling.pipeline import run_case


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    c = small_case("full")
    c["case"]["physics"] = ["dem", "thermal", "acoustic"]
    c["thermal"] = {"duration": 600.0, "time_step": 30.0}
    c["acoustic"] = {"method": "field", "field_windows": 1, "field_window": 5e-4}
    return run_case(resolve_case(c), tmp_path_factory.mktemp("full"), progress=False)


def test_every_output_is_written_and_finite_where_defined(full):
    d = full.directory
    for name in ("dem.nc", "energy.nc", "thermal.nc", "acoustic.nc", "frames.nc", "manifest.json",
                 "particles.vtu", "container.vtu", "ke_profile.png", "ir_outer_surface.png"):
        assert (d / name).exists(), name
    e = xr.load_dataset(d / "energy.nc")
    # every physics ran: the paper's ratios are defined; the distribution is, or says why not
    assert np.isfinite([float(e[v]) for v in ("loss_factor", "paper_acoustic_ratio", "paper_thermal_ratio")]).all()
    assert e.share.dims == ("form",)
    assert np.isfinite(e.share.values).all() != bool(e.attrs["share_reason"])
    assert e.acoustic_energy.dims == ("band", "path")
    a = xr.load_dataset(d / "acoustic.nc")
    assert a.attrs["method"] == "field" and "field_ratio" in a and "level_iso3744" in a
    assert np.isfinite(a.band_energy.values).all() and (a.band_energy.values >= 0).all()
    m = json.loads((d / "manifest.json").read_text())
    assert m["status"] == "ok"
    for stage in ("transient", "analysis", "acoustic", "heat"):
        assert m["wall_time"][stage] > 0 and m["cpu_time"][stage] > 0, stage


def test_paper_ratios_follow_their_definitions(full):
    e = full.energy
    sound = float(e.acoustic_energy.sum())
    q = float(e.input_energy_paper)
    assert float(e.paper_acoustic_ratio) == pytest.approx(sound / q, rel=1e-12)
    window = float(e.window_end) - float(e.window_start)
    q_run = q * 600.0 / window  # thermal.duration of the fixture
    assert float(e.paper_thermal_ratio) == pytest.approx(float(e.heat_stored_paper) / q_run, rel=1e-12)
    assert "view" not in e.dims  # the paper's ratios are not a row of the distribution


def test_report_draws_the_run(full):
    from coupling.report.summary import make_report
    paths = make_report(full.directory)
    names = {Path(p).name for p in paths}
    assert {"summary.md", "summary.html", "shares.png", "sound_spectra.png"} <= names


def test_result_carries_every_dataset_it_wrote(full):
    from coupling.pipeline import load_result
    again = load_result(full.directory)
    for name in ("dem", "energy", "acoustic", "thermal", "frames"):
        ran, loaded = getattr(full, name), getattr(again, name)
        assert ran is not None and loaded is not None, name
        assert set(ran.data_vars) == set(loaded.data_vars), name
    xr.testing.assert_equal(again.thermal, full.thermal)
    np.testing.assert_array_equal(again.acoustic.band_energy.values, full.acoustic.band_energy.values)


def test_heat_is_driven_by_the_input_less_the_radiated_sound(full):
    """The pipeline hands the sound stage's radiated power to the heat stage."""
    e = full.energy
    sound_power = float(e.acoustic_energy.sum()) / (float(e.window_end) - float(e.window_start))
    assert 0.0 < sound_power < float(e.input_power)
    assert float(e.heat_source_power) == pytest.approx(float(e.input_power) - sound_power, rel=1e-12)
    duration = float(full.thermal.duration)
    assert float(e.heat_generated) == pytest.approx(float(e.heat_source_power) * duration, rel=1e-12)
    assert 0.0 < float(e.thermal_share) <= 1.0


def test_every_netcdf_file_follows_the_cf_rules(full):
    """tests/coupling/cf_rules.py: units that parse, long names, no numbers in global
    attributes, consistent flags, a consistent UGRID mesh."""
    from cf_rules import file_problems
    files = sorted(full.directory.glob("*.nc"))
    assert {p.name for p in files} == {"dem.nc", "energy.nc", "acoustic.nc", "thermal.nc", "frames.nc"}
    problems = [p for f in files for p in file_problems(f)]
    assert not problems, problems


def test_numbers_are_scalar_variables_and_the_state_a_variable(full):
    e = xr.load_dataset(full.directory / "energy.nc")
    t = xr.load_dataset(full.directory / "thermal.nc")
    assert e.heat_air_h_inner.attrs["units"] == "W m-2 K-1" and e.heat_air_h_inner.ndim == 0
    assert float(t.air_h_inner) == float(e.heat_air_h_inner)  # thermal.nc's numbers, prefixed heat_
    assert e.window_start.attrs["units"] == "s" and float(e.window_end) > float(e.window_start)
    assert str(e.vibration_state.values) in e.vibration_state.attrs["comment"]
    assert e.steady.dtype == np.int8 and set(e.steady.attrs["flag_values"]) == {0, 1}
    assert t.ambient_temperature.attrs["units"] == "K" and float(t.ambient_temperature) == 293.15
    # a number the file already held as a variable is not written twice
    assert "heat_thermal_time_constant" not in e and "self_diffusion_m2_s" not in t


def test_the_container_field_lies_on_a_ugrid_mesh_that_tiles_the_cup(full):
    t = xr.load_dataset(full.directory / "thermal.nc")
    field = t.container_temperature_final
    assert field.attrs["location"] == "node"
    mesh = t[field.attrs["mesh"]]
    assert mesh.attrs["cf_role"] == "mesh_topology" and int(mesh.attrs["topology_dimension"]) == 2
    r, z = (t[c].values for c in mesh.attrs["node_coordinates"].split())
    faces = t[mesh.attrs["face_node_connectivity"]].values - int(t[mesh.attrs["face_node_connectivity"]].start_index)
    x, y = r[faces], z[faces]
    area = 0.5 * (x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1)
    c = full.manifest["case"]["container"]
    ri, h, w = c["inner_diameter"] / 2, c["inner_height"], c["wall_thickness"]
    section = (ri + w) * (h + 2 * w if c["lid"] else h + w) - ri * h   # the cup's r-z half section
    assert (area > 0).all()                               # counterclockwise, none degenerate
    assert area.sum() == pytest.approx(section, rel=1e-12)  # the quarters tile it, no gap, no overlap
    assert np.array_equal(np.unique(faces), np.arange(t.sizes["dof"]))  # every dof is a node

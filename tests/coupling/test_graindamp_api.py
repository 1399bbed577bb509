"""The `graindamp` import package: run_case with --set overrides, load_result, check_case."""

import json
import sys
from pathlib import Path

import pytest
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from test_pipeline import small_case  # noqa: E402

import graindamp


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    # the 60-ball DEM case of test_pipeline, Γ 3 overridden to 2.5 as `graindamp run --set` would
    out = tmp_path_factory.mktemp("api")
    return graindamp.run_case(small_case("api"), out, ["drive.gamma=2.5"], progress=False)


def test_exports():
    for name in ("run_case", "load_result", "load_case", "check_case", "Result", "CaseError",
                 "__version__"):
        assert hasattr(graindamp, name), name
    assert isinstance(graindamp.__version__, str) and graindamp.__version__


def test_override_reaches_the_run(run):
    assert run.manifest["case"]["drive"]["gamma"] == pytest.approx(2.5, rel=1e-12)
    # gamma overridden: the amplitude follows from it, A = Γ g / ω²
    omega = 2 * 3.141592653589793 * 100.0
    assert run.manifest["case"]["drive"]["amplitude"] == pytest.approx(2.5 * 9.79 / omega**2, rel=1e-12)
    assert json.loads((run.directory / "manifest.json").read_text())["case"]["drive"]["gamma"] == 2.5


def test_result_holds_what_the_run_wrote(run):
    assert isinstance(run, graindamp.Result)
    assert run.acoustic is None and run.thermal is None  # a DEM-only case writes neither file
    assert not (run.directory / "acoustic.nc").exists() and not (run.directory / "thermal.nc").exists()
    assert run.frames is not None and "frame" in run.frames.dims


def test_load_result_gives_the_same_datasets(run):
    again = graindamp.load_result(run.directory)
    for name in ("dem", "energy", "frames"):
        xr.testing.assert_equal(getattr(again, name), getattr(run, name))
    assert again.acoustic is None and again.thermal is None
    assert again.manifest == json.loads((run.directory / "manifest.json").read_text())


def test_load_result_opens_the_files_present(run, tmp_path):
    # a folder holding a thermal.nc of a run whose physics lists it, and a stale acoustic.nc
    # left by another case in the same folder: the first is opened, the second is not
    d = tmp_path / "copy"
    d.mkdir()
    for f in ("dem.nc", "energy.nc", "frames.nc"):
        (d / f).write_bytes((run.directory / f).read_bytes())
    manifest = dict(run.manifest, physics=["dem", "thermal"])
    (d / "manifest.json").write_text(json.dumps(manifest, default=str))
    heat = xr.Dataset({"heat_stored": ("time", [0.0, 1.0], {"units": "J"})}, coords={"time": [0.0, 60.0]})
    heat.to_netcdf(d / "thermal.nc")
    heat.to_netcdf(d / "acoustic.nc")
    r = graindamp.load_result(d)
    xr.testing.assert_identical(r.thermal, heat)
    assert r.acoustic is None


def test_bad_override_raises_case_error_naming_the_key():
    with pytest.raises(graindamp.CaseError) as err:
        graindamp.run_case(small_case("api_bad"), "unused", ["drive.gama=2.5"])
    assert "drive.gama" in str(err.value)
    with pytest.raises(graindamp.CaseError) as err:
        graindamp.check_case(small_case("api_bad"), ["drive.gamma=-1"])
    assert str(err.value).startswith("drive.gamma = -1")
    assert not Path("unused").exists()


def test_check_case_resolves_paths_dicts_and_cases():
    root = Path(__file__).resolve().parents[2]
    c = graindamp.check_case(root / "cases" / "quickstart.toml", "drive.gamma=2.5")
    assert isinstance(c, graindamp.Case) and c.drive.gamma == 2.5
    assert graindamp.check_case(c) is c
    assert graindamp.check_case(c, ["drive.frequency=50"]).drive.frequency == 50.0
    assert graindamp.check_case(small_case("api_dict")).particles.count == 60
    with pytest.raises(TypeError):
        graindamp.check_case(42)

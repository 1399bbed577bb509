"""Output files: written atomically, readable as the umask allows, with CF-1.10 global attributes."""

import os
import stat

import pytest
import xarray as xr

from coupling.output.files import atomic_write, write_dataset, write_json


@pytest.mark.parametrize("umask, mode", [(0o022, 0o644), (0o027, 0o640), (0o077, 0o600)])
def test_results_get_the_umask_permissions(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        write_json({"a": 1}, tmp_path / "m.json")
        write_dataset(xr.Dataset({"x": ((), 1.0)}), tmp_path / "d.nc")
    finally:
        os.umask(old)
    for name in ("m.json", "d.nc"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == mode, name


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "f.png"
    target.write_bytes(b"old")

    def fail(tmp):
        with open(tmp, "wb") as f:
            f.write(b"half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError):
        atomic_write(target, fail)
    assert target.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["f.png"]


def test_the_temporary_keeps_the_suffix(tmp_path):
    seen = []
    atomic_write(tmp_path / "a.gif", lambda tmp: (seen.append(tmp), open(tmp, "wb").close()))
    assert seen[0].endswith(".gif") and os.path.dirname(seen[0]) == str(tmp_path)


def test_netcdf_files_carry_cf_global_attributes_and_the_dataset_is_untouched(tmp_path):
    ds = xr.Dataset({"x": ((), 1.0, {"units": "J"})}, attrs={"case": "demo", "title": "my own title"})
    write_dataset(ds, tmp_path / "d.nc")
    back = xr.load_dataset(tmp_path / "d.nc")
    assert back.attrs["Conventions"] == "CF-1.10"
    assert back.attrs["title"] == "my own title"  # an attribute the Dataset has is kept
    assert back.attrs["source"].startswith("graindamp ")
    assert "written by graindamp" in back.attrs["history"] and back.attrs["references"]
    assert set(ds.attrs) == {"case", "title"}

"""The [air] section: its keys resolve, bad values exit 2 naming the key, and a run with the
drag on books it in dem.nc and energy.nc (its own term of the closure and row of the shares)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from coupling.case import CaseError, resolve_case
from coupling.case import schema as S
from coupling.pipeline import run_case
from tests.coupling.test_cli_check import QUICKSTART, assert_bad_case, graindamp
from tests.coupling.test_pipeline import small_case


def test_laws_agree_with_dem_and_the_defaults_are_the_cases_air():
    from coupling.case.materials import case_air
    from dem.air import DRAG_LAWS
    assert S.AIR_DRAG_LAWS == DRAG_LAWS
    for t in (293.15, 330.0):
        c = small_case()
        c["thermal"] = {"ambient_temperature": t}
        case = resolve_case({**c, "air": {"drag": "ergun"}})
        room = case_air(case).thermal
        assert (case.air.density, case.air.viscosity) == (room.density, room.viscosity)
    assert case.air.density == pytest.approx(1.2041 * 293.15 / 330.0, rel=1e-3)


def test_air_is_off_by_default_and_leaves_the_identity_alone():
    off = resolve_case(small_case())
    assert off.air.drag == "off"
    assert "air" not in off.identity()
    on = resolve_case({**small_case(), "air": {"drag": "ergun", "density": 1.1, "viscosity": 2e-5}})
    assert (on.air.drag, on.air.density, on.air.viscosity) == ("ergun", 1.1, 2e-5)
    assert on.identity()["air"] == {"drag": "ergun", "density": 1.1, "viscosity": 2e-5}


def test_open_cup_warns():
    c = small_case()
    c["container"]["lid"] = False
    c["drive"]["gamma"] = 0.8
    case = resolve_case({**c, "air": {"drag": "di_felice"}})
    assert any("air.drag" in w and "closed cup" in w for w in case.warnings)


@pytest.mark.parametrize("key, value, needle", [
    ("drag", "stokes", '"off", "di_felice", "ergun"'),
    ("density", 0.0, "(0, 50]"),
    ("density", -1.2, "(0, 50]"),
    ("viscosity", 0.0, "(0, 0.0001]"),
    ("viscosity", -1.8e-5, "(0, 0.0001]"),
])
def test_bad_air_values_name_the_key(key, value, needle):
    with pytest.raises(CaseError) as err:
        resolve_case({**small_case(), "air": {key: value}})
    text = str(err.value)
    assert f"air.{key}" in text and needle in text


@pytest.mark.parametrize("setting, needles", [
    ('air.drag="stokes"', ("air.drag", "stokes", "di_felice")),
    ("air.density=0", ("air.density", "(0, 50]")),
    ("air.viscosity=-1e-5", ("air.viscosity", "(0, 0.0001]")),
])
def test_check_exits_2_on_bad_air(setting, needles):
    assert_bad_case(graindamp("check", QUICKSTART, "--set", setting), *needles)


def test_run_books_the_air_drag(tmp_path):
    """60 balls at Γ 3 in a gas five times as viscous as air (so the drag is not lost in the
    residual): energy.nc's air_drag is dem.nc's column over the window, the closure subtracts it
    and stays at its usual level, and the share row is air_drag / energy_supplied."""
    c = {**small_case("air"), "air": {"drag": "di_felice", "viscosity": 1e-4}}
    r = run_case(resolve_case(c), tmp_path, progress=False)
    e = xr.load_dataset(r.directory / "energy.nc")
    d = xr.load_dataset(r.directory / "dem.nc")
    col = d.air_drag_cumulative
    assert col.attrs["units"] == "J" and e.air_drag.attrs["units"] == "J"
    assert float(e.air_drag) == pytest.approx(float(col[-1] - col[0]), rel=1e-12)
    w_in = float(e.input_work)
    print(f"air drag {float(e.air_drag):.4e} J of W_in {w_in:.4e} J; closure {float(e.closure_relative):+.2e}")
    assert 1e-3 * w_in < float(e.air_drag) < w_in
    parts = (float(e.stored_energy_change) + float(e.dissipation.sum()) + float(e.air_drag)
             + float(e.spring_stiffness_exchange.sum()) + float(e.closure_residual))
    assert parts == pytest.approx(w_in, rel=1e-12)
    # tests/coupling/test_pipeline.py's bound for this case without air
    assert abs(float(e.closure_relative)) < 1e-3
    assert "air_drag" in list(e.form.values)
    share = float(e.share.sel(form="air_drag"))
    if e.attrs["share_reason"]:
        assert math.isnan(share)
    else:
        assert share == pytest.approx(float(e.air_drag) / float(e.energy_supplied), rel=1e-12)
        assert float(e.share.sum()) == pytest.approx(1.0, rel=1e-12)
    assert np.isfinite(float(e.share_half_width.sel(form="air_drag"))) or e.attrs["share_reason"]

"""CF metadata: the rules of cf_rules.py catch each breach they name, and coupling.output.cf
and .ugrid build what they promise (numbers as variables, read back from old files too;
the container mesh's quarters)."""

import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

sys.path.insert(0, str(Path(__file__).parent))
from cf_rules import parse_units, problems  # noqa: E402

from coupling.output.cf import Number, describe_coordinates, move_numbers, number, udunits  # noqa: E402
from coupling.output.ugrid import mesh_variables, on_nodes, quarter_faces  # noqa: E402

# the units graindamp writes; each one cf-units 3.3.1 (UDUNITS-2) also parses
GOOD = ["1", "Hz", "J Hz-1 s-1", "W m-2 K-1", "m2 s-1", "K-1", "rad s-1", "degree", "m s-2", "µPa", "pW",
        "W/m2", "kg.m-3", "m^2", "m**2", "1e-3 m"]
# what UDUNITS-2 rejects too (cf-units 3.3.1), and the attribute-name spellings of the old files
BAD = ["dB re 1 pW", "dB re 20 uPa", "W_m2K", "J/kgK", "m s^-1x", "W_K", "", "furlongs"]


@pytest.mark.parametrize("units", GOOD)
def test_udunits_strings_parse(units):
    assert parse_units(units) is None


@pytest.mark.parametrize("units", BAD)
def test_what_is_no_unit_does_not_parse(units):
    assert parse_units(units) is not None


def _clean():
    return xr.Dataset(
        {"power": ((), 1.0, {"units": "W", "long_name": "p"}),
         "level": (("band",), [1.0, 2.0], {"units": "dB", "reference": "1 pW", "long_name": "L_W"}),
         "flag": ((), np.int8(1), {"long_name": "f", "flag_values": np.array([0, 1], np.int8),
                                   "flag_meanings": "no yes"}),
         "name": ((), "text", {"long_name": "a text needs no units"})},
        coords={"band": ("band", ["low", "high"], {"long_name": "frequency band"}),
                "particle": ("particle", np.arange(3), {"long_name": "particle index"})},
        attrs={"Conventions": "CF-1.10", "seed": 3, "case": "demo"})


def test_a_clean_dataset_has_no_problems():
    assert problems(_clean()) == []


@pytest.mark.parametrize("breach, expected", [
    (lambda d: d.attrs.pop("Conventions"), "Conventions"),
    (lambda d: d.power.attrs.pop("units"), "power has no units"),
    (lambda d: d.power.attrs.update(units="W_K"), "no UDUNITS-2 unit"),
    (lambda d: d.level.attrs.update(units="dB re 1 pW"), "no UDUNITS-2 unit"),
    (lambda d: d.level.attrs.pop("reference"), "dB without a reference"),
    (lambda d: d.level.attrs.update(reference="a picowatt"), "not a number and a unit"),
    (lambda d: d.band.attrs.pop("long_name"), "coordinate band has no long_name"),
    (lambda d: d.attrs.update(heat_duration=120.0), "heat_duration = 120.0 is a number"),
    (lambda d: d.attrs.update(air_h_inner_W_m2K="6.4"), "unit in its name"),
    (lambda d: d.flag.attrs.update(flag_meanings="yes"), "2 flag_values but 1 flag_meanings"),
    (lambda d: d.flag.attrs.update(flag_values=np.array([0, 2], np.int8)), "no flag value"),
    (lambda d: d.flag.attrs.update(flag_values=np.array([0, 1], np.int32)), "flag_values are int32"),
])
def test_each_breach_is_reported(breach, expected):
    d = _clean()
    breach(d)
    found = problems(d)
    assert any(expected in p for p in found), found


def _ugrid():
    from skfem import Basis, ElementQuad2, MeshQuad
    m = MeshQuad.init_tensor(np.linspace(0.0, 1.0, 3), np.linspace(0.0, 2.0, 4))
    b = Basis(m, ElementQuad2())
    return b, xr.Dataset(
        {"temperature": (("dof",), b.doflocs[0] + b.doflocs[1], on_nodes({"units": "K", "long_name": "T"})),
         **mesh_variables(b.doflocs, b.element_dofs)},
        coords={"r": ("dof", b.doflocs[0], {"units": "m", "long_name": "r"}),
                "z": ("dof", b.doflocs[1], {"units": "m", "long_name": "z"})},
        attrs={"Conventions": "CF-1.10"})


def test_quarters_of_the_q2_elements_tile_the_mesh_counterclockwise():
    b, ds = _ugrid()
    faces = quarter_faces(b.doflocs, b.element_dofs)
    x, y = b.doflocs[0][faces], b.doflocs[1][faces]
    area = 0.5 * (x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y).sum(axis=1)
    assert faces.shape == (4 * b.element_dofs.shape[1], 4)
    np.testing.assert_allclose(area, 1.0 * 2.0 / faces.shape[0], rtol=1e-12)  # equal quarters, all positive
    assert np.array_equal(np.unique(faces), np.arange(b.N))
    assert problems(ds) == []


@pytest.mark.parametrize("breach, expected", [
    (lambda d: d.container_face_nodes.values.__setitem__((0, 0), 10**6), "outside 0.."),
    (lambda d: d.container_face_nodes.attrs.update(start_index=2), "start_index 2"),
    (lambda d: d.container_mesh.attrs.update(node_coordinates="r q"), "not all variables"),
    (lambda d: d.temperature.attrs.update(location="face"), "does not match"),
    (lambda d: d.container_mesh.attrs.pop("topology_dimension"), "topology_dimension"),
])
def test_each_ugrid_breach_is_reported(breach, expected):
    _, d = _ugrid()
    breach(d)
    found = problems(d)
    assert any(expected in p for p in found), found


TABLE = {"duration": Number("s", "heat run"), "air_h_inner_W_m2K": Number("W m-2 K-1", "h", "air_h_inner"),
         "air_node": Number("1", "air node", flag="no yes")}


def test_numbers_become_scalar_variables_and_texts_stay():
    ds = xr.Dataset(attrs={"duration": 120.0, "air_h_inner_W_m2K": 6.4, "air_node": 1, "scheme": "bdf2"})
    out = move_numbers(ds, TABLE)
    assert out.attrs == {"scheme": "bdf2"} and ds.attrs["duration"] == 120.0  # the input is untouched
    assert float(out.duration) == 120.0 and out.duration.attrs == {"long_name": "heat run", "units": "s"}
    assert float(out.air_h_inner) == 6.4 and out.air_h_inner.attrs["units"] == "W m-2 K-1"
    assert out.air_node.dtype == np.int8 and out.air_node.attrs["flag_meanings"] == "no yes"
    assert out.air_node.attrs["units"] == "1"


def test_a_number_already_a_variable_is_kept_once_and_must_agree():
    ds = xr.Dataset({"duration": ((), 120.0)}, attrs={"duration": 120.0})
    assert float(move_numbers(ds, TABLE).duration) == 120.0 and not move_numbers(ds, TABLE).attrs
    with pytest.raises(ValueError, match="differs"):
        move_numbers(xr.Dataset({"duration": ((), 60.0)}, attrs={"duration": 120.0}), TABLE)


def test_number_reads_a_variable_or_an_old_files_attribute():
    assert number(xr.Dataset({"window_end": ((), 0.5)}), "window_end") == 0.5
    assert number(xr.Dataset(attrs={"window_end": 0.25}), "window_end") == 0.25
    assert number(xr.Dataset(), "window_end", None) is None
    with pytest.raises(KeyError):
        number(xr.Dataset(), "window_end")


def test_label_coordinates_get_a_long_name_and_case_units_their_udunits_spelling():
    ds = xr.Dataset(coords={"mechanism": ["sliding"], "band": ("band", ["a"], {"long_name": "mine"})})
    out = describe_coordinates(ds)
    assert out.mechanism.attrs["long_name"] == "dissipation mechanism" and out.band.attrs["long_name"] == "mine"
    assert "long_name" not in ds.mechanism.attrs
    assert [udunits(u) for u in ("", "kg/m³", "W/(m² K)", "m/s²", "Hz")] == ["1", "kg m-3", "W m-2 K-1",
                                                                          "m s-2", "Hz"]
    from coupling.case.schema import KEYS
    for key in (k for section in KEYS.values() for k in section.values()):
        assert parse_units(udunits(key.unit)) is None, (key.section, key.name, key.unit)

"""Case-file layer: derivations (N from mass, A from Γ, dt from the Rayleigh time, presets)
and strict validation (every bad input is a CaseError naming its key). No DEM compute."""

from __future__ import annotations

import copy
import json
import math
import os
import threading
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coupling.case import (
    ASSUMED_PARTICLE_STEPS_PER_S,
    STEP_FLOOR_S,
    FIDELITY_PRESETS,
    Case,
    OverrideError,
    apply_overrides,
    load_case,
    parse_override,
    read_packing,
    resolve_case,
)
from coupling.case.errors import MAX_MESSAGE_CHARS, MISSING, CaseError, CaseFileError
from coupling.case.materials import BUILTIN_MATERIALS, DEFAULT_INTERACTION, Interaction, Material

REPO = Path(__file__).resolve().parents[2]
G = 9.79  # default dem.gravity (paper)


def state_e() -> dict:
    """The CASES.md example (paper state e), as parsed TOML."""
    return {
        "case": {"name": "state_e_gas_like", "seed": 1, "physics": ["dem"], "fidelity": "standard"},
        "particles": {"material": "steel_304", "diameter": 2.0e-3, "total_mass": 0.557},
        "container": {
            "material": "pmma",
            "inner_diameter": 72.0e-3,
            "inner_height": 37.5e-3,
            "wall_thickness": 5.0e-3,
            "lid": True,
        },
        "drive": {"frequency": 100.0, "gamma": 6.0, "transient_periods": 20, "analysis_periods": 20},
        "materials": {
            "steel_304": {
                "density": 7800.0,
                "youngs_modulus": 2.06e11,
                "poisson_ratio": 0.3,
                "thermal_conductivity": 16.2,
                "heat_capacity": 500.0,
            }
        },
        "interactions": {
            "steel_304/steel_304": {"restitution": 0.92, "sliding_friction": 0.3, "rolling_friction": 0.01}
        },
        "dem": {},
        "thermal": {"duration": 7200.0, "ambient_temperature": 293.15},
        "acoustic": {"band_edges": [20.0, 20.0e3, 50.0e3]},
    }


def resolve(data, overrides=(), base_dir=None) -> Case:
    return resolve_case(data, base_dir if base_dir is not None else REPO, overrides)


def expect_error(data, key, overrides=(), base_dir=None) -> CaseError:
    with pytest.raises(CaseError) as info:
        resolve(data, overrides, base_dir)
    err = info.value
    assert err.key == key, str(err)
    assert key in str(err)
    assert "\n" not in str(err) and len(str(err)) <= MAX_MESSAGE_CHARS, str(err)
    return err


def rayleigh(radius, rho, young, nu):
    shear = young / (2 * (1 + nu))
    return math.pi * radius * math.sqrt(rho / shear) / (0.1631 * nu + 0.8766)


# ------------------------------------------------------------------ derivations --


def test_particle_count_from_total_mass_matches_paper():
    case = resolve(state_e())
    m_particle = 7800.0 * math.pi / 6 * (2.0e-3) ** 3
    expected = round(0.557 / m_particle)
    assert expected == 17048  # paper, PHYSICS.md §1
    assert case.particles.count == expected
    # total_mass is the mass of the N particles placed (within half a particle of the input)
    assert case.particles.total_mass == pytest.approx(expected * m_particle, rel=1e-12)
    assert abs(case.particles.total_mass - 0.557) <= m_particle / 2
    assert case.particles.radius == pytest.approx(1.0e-3)


def test_total_mass_follows_from_count():
    data = state_e()
    del data["particles"]["total_mass"]
    data["particles"]["count"] = 400
    case = resolve(data)
    assert case.particles.count == 400
    assert case.particles.total_mass == pytest.approx(400 * 7800.0 * math.pi / 6 * 8e-9, rel=1e-12)


def test_amplitude_from_gamma_and_back():
    case = resolve(state_e())
    omega = 2 * math.pi * 100.0
    assert case.drive.omega == pytest.approx(omega, rel=1e-15)
    assert case.drive.amplitude == pytest.approx(6.0 * G / omega**2, rel=1e-12)
    assert case.drive.period == pytest.approx(0.01)
    data = state_e()
    del data["drive"]["gamma"]
    data["drive"]["amplitude"] = 1.49e-4
    case = resolve(data)
    assert case.drive.gamma == pytest.approx(1.49e-4 * omega**2 / G, rel=1e-12)


def test_gamma_uses_case_gravity():
    case = resolve(state_e(), ["dem.gravity=9.81"])
    assert case.drive.amplitude == pytest.approx(6.0 * 9.81 / (2 * math.pi * 100) ** 2, rel=1e-12)


def test_rayleigh_time_of_2mm_steel_is_1_07_us():
    case = resolve(state_e())
    expected = rayleigh(1.0e-3, 7800.0, 2.06e11, 0.3)
    assert case.dem.rayleigh_time == pytest.approx(expected, rel=1e-12)
    assert case.dem.rayleigh_time == pytest.approx(1.07e-6, rel=0.01)  # PHYSICS.md §1, 3 digits
    # standard preset: dt = 0.2 t_R
    assert case.dem.time_step == pytest.approx(0.2 * expected, rel=1e-12)
    assert case.dem.time_step_fraction == 0.2


@pytest.mark.parametrize("fidelity", sorted(FIDELITY_PRESETS))
def test_fidelity_presets(fidelity):
    preset = FIDELITY_PRESETS[fidelity]
    case = resolve(state_e(), [f'case.fidelity="{fidelity}"'])
    assert case.fidelity == fidelity
    t_r = rayleigh(1.0e-3, 7800.0, 2.06e11 * preset["stiffness_scale"], 0.3)
    assert case.dem.stiffness_scale == preset["stiffness_scale"]
    assert case.dem.skin == preset["skin"]
    assert case.dem.skin_length == pytest.approx(preset["skin"] * 2e-3)
    assert case.dem.rayleigh_time == pytest.approx(t_r, rel=1e-12)
    assert case.dem.time_step == pytest.approx(preset["time_step_fraction"] * t_r, rel=1e-12)


def test_preset_values():
    assert FIDELITY_PRESETS["fast"] == {"time_step_fraction": 0.5, "stiffness_scale": 0.01, "skin": 0.1}
    assert FIDELITY_PRESETS["standard"] == {"time_step_fraction": 0.2, "stiffness_scale": 1.0, "skin": 0.1}
    assert FIDELITY_PRESETS["reference"] == {"time_step_fraction": 0.1, "stiffness_scale": 1.0, "skin": 0.1}


def test_fast_preset_softening_lengthens_rayleigh_time_tenfold():
    # t_R ∝ 1/sqrt(G): stiffness_scale 0.01 -> t_R × 10
    std = resolve(state_e())
    fast = resolve(state_e(), ["case.fidelity=fast"])
    assert fast.dem.rayleigh_time == pytest.approx(10 * std.dem.rayleigh_time, rel=1e-12)


def test_explicit_dem_keys_override_preset():
    data = state_e()
    data["case"]["fidelity"] = "fast"
    data["dem"] = {"stiffness_scale": 1.0, "time_step_fraction": 0.1}
    case = resolve(data)
    assert case.dem.stiffness_scale == 1.0
    assert case.dem.skin == FIDELITY_PRESETS["fast"]["skin"]
    assert case.dem.time_step == pytest.approx(0.1 * rayleigh(1e-3, 7800.0, 2.06e11, 0.3), rel=1e-12)


def test_explicit_time_step():
    case = resolve(state_e(), ["dem.time_step=1e-6"])
    assert case.dem.time_step == 1e-6
    assert case.dem.time_step_fraction == pytest.approx(1e-6 / case.dem.rayleigh_time)
    assert case.warnings == ()  # 0.94 t_R: the paper's setting


def test_time_step_bounds_warn_then_refuse():
    # docs/stability.md: softened contacts at 0.94 t_R resolve a 1 m/s impact with 3.8 steps,
    # fewer than e = 0.92 needs; above 1 t_R the case is refused
    case = resolve(state_e(), ["dem.time_step_fraction=0.94", "dem.stiffness_scale=0.01"])
    assert case.dem.time_step_fraction == 0.94
    assert any("Rayleigh" in w for w in case.warnings)
    expect_error(state_e(), "dem.time_step_fraction", ["dem.time_step_fraction=1.5"])
    expect_error(state_e(), "dem.time_step", ["dem.time_step=1.5e-6"])  # 1.4 t_R


def test_dem_defaults():
    case = resolve(state_e())
    d = case.dem
    assert (d.restitution_mapping, d.gravity, d.device, d.threads) == ("calibrated", 9.79, "cpu", "auto")
    assert d.record_rate == pytest.approx(50 * 100.0)
    assert (d.settle_time, d.settle_tolerance, d.ke_phases) == (0.3, 1e-5, (0.5,))
    assert case.thermal.duration == 7200.0 and case.thermal.time_step == 10.0
    assert case.thermal.ambient_temperature == 293.15
    assert case.acoustic.band_edges == (20.0, 20e3, 50e3)
    assert case.physics == ("dem",) and case.seed == 1 and case.source is None


def test_device_choices(monkeypatch):
    import coupling.case.resolve as case_module

    monkeypatch.setattr(case_module, "cuda_device_count", lambda: 2)
    for device in ("cpu", "cuda", "cuda:0", "cuda:1"):
        assert resolve(state_e(), [f'dem.device="{device}"']).dem.device == device
    err = expect_error(state_e(), "dem.device", ['dem.device="cuda:3"'])
    assert "2 CUDA device(s)" in str(err) and '"cuda:1"' in str(err)
    for bad in ("gpu", "cuda:", "cuda:x", "CPU"):
        expect_error(state_e(), "dem.device", [f'dem.device="{bad}"'])
    monkeypatch.setattr(case_module, "cuda_device_count", lambda: 0)
    err = expect_error(state_e(), "dem.device", ['dem.device="cuda"'])
    assert "no CUDA device" in str(err) and '"cpu"' in str(err)
    assert resolve(state_e(), ['dem.device="cpu"']).dem.device == "cpu"  # never asks Warp


def test_cuda_device_is_looked_up_with_warp():
    # the real count: where Warp finds no CUDA device a case naming one is refused before any
    # compute (it used to pass check and fail in the run), where it finds one it resolves
    import warp as wp
    from coupling.case import cuda_device_count

    assert cuda_device_count() == wp.get_cuda_device_count()
    if cuda_device_count() == 0:
        expect_error(state_e(), "dem.device", ['dem.device="cuda"'])
    else:
        assert resolve(state_e(), ['dem.device="cuda"']).dem.device == "cuda"


def test_container_mass_from_geometry():
    case = resolve(state_e())
    r, h, t = 36e-3, 37.5e-3, 5e-3
    side = math.pi * ((r + t) ** 2 - r**2) * h
    disc = math.pi * (r + t) ** 2 * t
    assert case.container.mass == pytest.approx(1190.0 * (side + 2 * disc), rel=1e-12)
    open_top = resolve(state_e(), ["container.lid=false", "drive.gamma=0.8"])
    assert open_top.container.mass == pytest.approx(1190.0 * (side + disc), rel=1e-12)
    assert open_top.warnings == ()
    assert resolve(state_e(), ["container.mass=0.25"]).container.mass == 0.25
    assert case.container.inner_radius == pytest.approx(36e-3)


def test_open_top_with_gamma_above_one_warns():
    case = resolve(state_e(), ["container.lid=false"])
    assert any("open top" in w for w in case.warnings)


def test_materials_and_interactions():
    data = state_e()
    data["materials"]["steel_304"] = {"density": 8000.0}  # override one field of a built-in
    data["materials"]["brass"] = {"density": 8500.0, "youngs_modulus": 1.0e11, "poisson_ratio": 0.34}
    data["interactions"]["pmma/steel_304"] = {"restitution": 0.6}
    case = resolve(data)
    steel = case.particle_material
    assert isinstance(steel, Material) and steel.density == 8000.0
    assert steel.youngs_modulus == BUILTIN_MATERIALS["steel_304"].youngs_modulus
    assert steel.emissivity == BUILTIN_MATERIALS["steel_304"].emissivity
    assert case.wall_material == BUILTIN_MATERIALS["pmma"]
    assert case.materials["brass"].thermal_conductivity is None
    # order-insensitive; missing fields from the defaults
    assert case.interaction("steel_304", "pmma") == case.interaction("pmma", "steel_304")
    assert case.interaction("steel_304", "pmma") == Interaction(0.6, 0.3, 0.01)
    assert case.interaction("brass", "pmma") == DEFAULT_INTERACTION
    with pytest.raises(KeyError):
        case.interaction("steel_304", "unobtainium")


def test_builtin_material_values():
    s, p = BUILTIN_MATERIALS["steel_304"], BUILTIN_MATERIALS["pmma"]
    assert (s.density, s.youngs_modulus, s.poisson_ratio) == (7800.0, 2.06e11, 0.3)
    assert (s.thermal_conductivity, s.heat_capacity, s.emissivity) == (16.2, 500.0, 0.3)
    assert (p.density, p.youngs_modulus, p.poisson_ratio) == (1190.0, 1.204e9, 0.37)
    assert (p.thermal_conductivity, p.heat_capacity, p.emissivity) == (0.19, 1420.0, 0.94)
    assert DEFAULT_INTERACTION == Interaction(0.92, 0.3, 0.01)


def test_thermal_physics_needs_thermal_material_fields():
    data = state_e()
    data["case"]["physics"] = ["dem", "thermal"]
    data["materials"]["brass"] = {"density": 8500.0, "youngs_modulus": 1.0e11, "poisson_ratio": 0.34}
    data["particles"]["material"] = "brass"
    expect_error(data, "materials.brass.thermal_conductivity")
    data["case"]["physics"] = ["thermal", "dem"]
    data["materials"]["brass"].update(thermal_conductivity=109.0, heat_capacity=380.0)
    assert resolve(data).physics == ("dem", "thermal")  # canonical order


def test_to_dict_is_json_and_complete():
    case = resolve(state_e())
    d = json.loads(json.dumps(case.to_dict(), allow_nan=False))
    assert d["particles"]["count"] == 17048
    assert d["drive"]["amplitude"] == pytest.approx(case.drive.amplitude)
    assert d["dem"]["time_step"] == pytest.approx(case.dem.time_step)
    assert d["materials"]["pmma"]["density"] == 1190.0
    assert set(d["interactions"]) == {"pmma/steel_304", "steel_304/steel_304"}
    assert d["physics"] == ["dem"] and d["warnings"] == []
    assert "raw" not in d


def test_gravity_off_needs_amplitude():
    expect_error(state_e(), "drive.gamma", ["dem.gravity=0"])
    case = resolve(state_e(), ["dem.gravity=0", "drive.amplitude=1e-4"])
    assert math.isinf(case.drive.gamma)
    json.dumps(case.to_dict(), allow_nan=False)


def test_cost_estimate():
    case = resolve(state_e())
    cost = case.cost_estimate()
    dt, t_r = case.dem.time_step, case.dem.rayleigh_time
    # driven steps at dt; settling (dem.packing) at 0.2 t_R of 100x softened contacts for up to
    # settle_time = 0.3 s, then at 0.2 t_R of the real ones for up to max(0.02, 0.2 × 0.3) s
    settle = 0.3 / (0.2 * t_r * 10) + 0.06 / (0.2 * t_r)
    assert cost["n_steps"] == pytest.approx(40 / 100.0 / dt + settle, abs=3)
    assert cost["particle_steps"] == cost["n_steps"] * 17048
    assert cost["estimated_seconds"] == pytest.approx(cost["particle_steps"] / ASSUMED_PARTICLE_STEPS_PER_S
                                                      + cost["n_steps"] * STEP_FLOOR_S)


def test_with_overrides_re_resolves():
    case = resolve(state_e())
    other = case.with_overrides(["drive.frequency=50"])
    assert other.drive.frequency == 50.0
    assert other.drive.amplitude == pytest.approx(4 * case.drive.amplitude)
    assert case.drive.frequency == 100.0


def test_case_files_in_repo_load():
    e = load_case(REPO / "cases" / "state_e_gas_like.toml")
    assert e.name == "state_e_gas_like" and e.particles.count == 17048 and e.fidelity == "standard"
    assert e.drive.gamma == 6.0 and e.drive.transient_periods == "auto" and e.drive.analysis_periods == "auto"
    assert e.source == REPO / "cases" / "state_e_gas_like.toml"
    q = load_case(REPO / "cases" / "quickstart.toml")
    assert q.name == "quickstart" and q.particles.count == 2000 and q.fidelity == "fast"
    assert q.container.lid and q.drive.frequency == 100.0 and q.drive.gamma == 6.0
    assert (q.drive.transient_periods, q.drive.analysis_periods) == ("auto", "auto")


def test_name_defaults_to_file_stem(tmp_path):
    data = state_e()
    del data["case"]["name"]
    path = tmp_path / "my-case.toml"
    path.write_text(_to_toml(data))
    assert load_case(path).name == "my-case"
    expect_error(data, "case.name")  # from a dict there is no file name to default to


def test_trailing_newline_is_not_a_safe_name():
    """Python's "$" matches before a final newline: names, devices and material keys ending
    in one must be refused, and the message must stay one line (found by the property test)."""
    data = state_e()
    data["case"]["name"] = "state_e\n"
    expect_error(data, "case.name")
    data = state_e()
    data.setdefault("dem", {})["device"] = "cpu\n"
    expect_error(data, "dem.device")
    data = state_e()
    data["materials"]["0\n"] = {}
    err = expect_error(data, 'materials."0\\n"')
    assert "\n" not in str(err)


# ------------------------------------------------------------------ overrides --


def test_parse_override_values():
    assert parse_override("drive.gamma=2.5") == (("drive", "gamma"), 2.5)
    assert parse_override("particles.material=pmma") == (("particles", "material"), "pmma")
    assert parse_override('case.physics=["dem", "thermal"]') == (("case", "physics"), ["dem", "thermal"])
    assert parse_override('interactions."steel_304/pmma".restitution = 0.5') == (
        ("interactions", "steel_304/pmma", "restitution"),
        0.5,
    )
    assert parse_override("container.lid=false") == (("container", "lid"), False)


def test_override_of_one_of_a_pair_drops_the_other():
    case = resolve(state_e(), ["drive.amplitude=1e-4", "particles.count=1000"])
    assert case.drive.amplitude == 1e-4 and case.particles.count == 1000
    # setting both of a pair in one batch is still an error
    expect_error(state_e(), "drive.gamma", ["drive.amplitude=1e-4", "drive.gamma=2"])


def test_overrides_do_not_mutate_input():
    data = state_e()
    before = copy.deepcopy(data)
    apply_overrides(data, ["drive.gamma=1", "dem.threads=4"])
    assert data == before


@pytest.mark.parametrize(
    "override",
    ["drive.gamma", "=3", "drive..gamma=1", "drive.gamma=", "drive.gamma.x=1", "[x]=1", "a b=1"],
)
def test_bad_override_is_a_case_error(override):
    with pytest.raises(OverrideError) as info:
        resolve(state_e(), [override])
    assert isinstance(info.value, CaseError)
    assert "--set" in str(info.value) and override.strip() in str(info.value)


def test_override_to_unknown_key_names_it():
    err = expect_error(state_e(), "drive.gama", ["drive.gama=2"])
    assert "gamma" in err.allowed  # lists the allowed keys


# ------------------------------------------------------------------ errors --


def _mut(path, value=MISSING):
    """A mutation of the state_e dict: set path to value, or delete it."""

    def apply(data):
        node = data
        for seg in path[:-1]:
            node = node.setdefault(seg, {})
        if value is MISSING:
            node.pop(path[-1], None)
        else:
            node[path[-1]] = value
        return data

    return apply


ERROR_CASES = [
    # unknown keys
    ("unknown key", _mut(("drive", "gama"), 6.0), "drive.gama"),
    ("unknown section", _mut(("solver",), {}), "solver"),
    ("unknown dem key", _mut(("dem", "timestep"), 1e-6), "dem.timestep"),
    ("unknown material key", _mut(("materials", "steel_304", "colour"), "grey"), "materials.steel_304.colour"),
    ("unknown interaction key", _mut(("interactions", "steel_304/steel_304", "cor"), 0.9),
     'interactions."steel_304/steel_304".cor'),
    # wrong types
    ("bool is not a number", _mut(("drive", "frequency"), True), "drive.frequency"),
    ("string is not a number", _mut(("particles", "diameter"), "2 mm"), "particles.diameter"),
    ("float is not an integer", _mut(("drive", "analysis_periods"), 20.0), "drive.analysis_periods"),
    ("section must be a table", _mut(("drive",), 5), "drive"),
    ("lid must be bool", _mut(("container", "lid"), 1), "container.lid"),
    ("physics must be a list", _mut(("case", "physics"), "dem"), "case.physics"),
    ("nan", _mut(("drive", "gamma"), float("nan")), "drive.gamma"),
    ("inf", _mut(("container", "inner_height"), float("inf")), "container.inner_height"),
    # ranges
    ("negative gamma", _mut(("drive", "gamma"), -1.0), "drive.gamma"),
    ("zero frequency", _mut(("drive", "frequency"), 0), "drive.frequency"),
    ("negative length", _mut(("container", "inner_diameter"), -0.07), "container.inner_diameter"),
    ("restitution 1", _mut(("interactions", "steel_304/steel_304", "restitution"), 1.0),
     'interactions."steel_304/steel_304".restitution'),
    ("negative friction", _mut(("interactions", "steel_304/steel_304", "sliding_friction"), -0.1),
     'interactions."steel_304/steel_304".sliding_friction'),
    ("negative periods", _mut(("drive", "transient_periods"), -1), "drive.transient_periods"),
    ("zero analysis periods", _mut(("drive", "analysis_periods"), 0), "drive.analysis_periods"),
    # "auto" periods and their [convergence] bounds
    ("auto misspelled", _mut(("drive", "transient_periods"), "Auto"), "drive.transient_periods"),
    ("auto misspelled (window)", _mut(("drive", "analysis_periods"), "automatic"), "drive.analysis_periods"),
    ("zero tolerance", _mut(("convergence", "tolerance"), 0.0), "convergence.tolerance"),
    ("tolerance 1", _mut(("convergence", "tolerance"), 1.0), "convergence.tolerance"),
    ("stored tolerance 1", _mut(("convergence", "stored_tolerance"), 1.5), "convergence.stored_tolerance"),
    ("drift tolerance 0", _mut(("convergence", "drift_tolerance"), -0.01), "convergence.drift_tolerance"),
    ("transient cap below a block test", _mut(("convergence", "max_transient_periods"), 32),
     "convergence.max_transient_periods"),
    ("window cap below a block test", _mut(("convergence", "max_analysis_periods"), 31),
     "convergence.max_analysis_periods"),
    ("unknown convergence key", _mut(("convergence", "tol"), 0.02), "convergence.tol"),
    ("negative seed", _mut(("case", "seed"), -1), "case.seed"),
    ("threads", _mut(("dem", "threads"), 65), "dem.threads"),
    ("stiffness", _mut(("dem", "stiffness_scale"), 101), "dem.stiffness_scale"),
    ("skin", _mut(("dem", "skin"), 0), "dem.skin"),
    ("negative gravity", _mut(("dem", "gravity"), -9.79), "dem.gravity"),
    ("ke phase 1", _mut(("dem", "ke_phases"), [0.25, 1.0]), "dem.ke_phases"),
    ("band edges not increasing", _mut(("acoustic", "band_edges"), [20.0, 50e3, 20e3]), "acoustic.band_edges"),
    ("band edges non-positive", _mut(("acoustic", "band_edges"), [0, 20e3]), "acoustic.band_edges"),
    ("thermal duration", _mut(("thermal", "duration"), 0.0), "thermal.duration"),
    ("ambient temperature", _mut(("thermal", "ambient_temperature"), -1.0), "thermal.ambient_temperature"),
    ("poisson ratio", _mut(("materials", "steel_304", "poisson_ratio"), 0.5), "materials.steel_304.poisson_ratio"),
    ("record rate above 1/dt", _mut(("dem", "record_rate"), 1e9), "dem.record_rate"),
    # choices
    ("physics without dem", _mut(("case", "physics"), ["thermal"]), "case.physics"),
    ("unknown physics", _mut(("case", "physics"), ["dem", "optics"]), "case.physics"),
    ("fidelity", _mut(("case", "fidelity"), "fastest"), "case.fidelity"),
    ("restitution mapping", _mut(("dem", "restitution_mapping"), "linear"), "dem.restitution_mapping"),
    ("unsafe name", _mut(("case", "name"), "../escape"), "case.name"),
    ("name with space", _mut(("case", "name"), "my case"), "case.name"),
    # either/or pairs
    ("both count and mass", _mut(("particles", "count"), 17048), "particles.count"),
    ("neither count nor mass", _mut(("particles", "total_mass")), "particles.count"),
    ("both gamma and amplitude", _mut(("drive", "amplitude"), 1.5e-4), "drive.gamma"),
    ("neither gamma nor amplitude", _mut(("drive", "gamma")), "drive.gamma"),
    # required
    ("missing section", _mut(("container",)), "container"),
    ("missing frequency", _mut(("drive", "frequency")), "drive.frequency"),
    ("missing diameter", _mut(("particles", "diameter")), "particles.diameter"),
    # materials
    ("missing material", _mut(("particles", "material"), "steel_316"), "particles.material"),
    ("missing wall material", _mut(("container", "material"), "glass"), "container.material"),
    ("new material incomplete", _mut(("materials", "glass"), {"density": 2500.0}), "materials.glass.youngs_modulus"),
    ("interaction with unknown material", _mut(("interactions", "steel_304/glass"), {"restitution": 0.5}),
     'interactions."steel_304/glass"'),
    ("interaction key not a pair", _mut(("interactions", "steel_304"), {"restitution": 0.5}), "interactions.steel_304"),
    ("interaction pair twice", _mut(("interactions", "pmma/steel_304"), {}), 'interactions."steel_304/pmma"'),
    # does not fit
    ("diameter wider than container", _mut(("particles", "diameter"), 0.08), "particles.diameter"),
    ("diameter taller than container", _mut(("container", "inner_height"), 1.5e-3), "particles.diameter"),
]


@pytest.mark.parametrize("label, mutate, key", ERROR_CASES, ids=[c[0] for c in ERROR_CASES])
def test_bad_case_raises_case_error_naming_the_key(label, mutate, key):
    data = mutate(state_e())
    if label == "interaction pair twice":
        data["interactions"]["steel_304/pmma"] = {}
    expect_error(data, key)


def test_overfull_bed_says_why_with_numbers():
    err = expect_error(state_e(), "particles.total_mass", ["particles.total_mass=1.0"])
    msg = str(err)
    assert "random close packing" in msg and "30607" in msg  # round(1.0 / m_particle)
    err = expect_error(state_e(), "particles.count", ["particles.count=40000"])
    assert "40000" in str(err)


def test_error_message_format():
    err = expect_error(state_e(), "drive.gamma", ["drive.gamma=-1.0"])
    assert str(err) == "drive.gamma = -1.0: must be in (0, 100] (reduced acceleration A ω²/g)"
    assert err.value == -1.0 and "(0, 100]" in err.allowed
    assert isinstance(err, ValueError)


# ------------------------------------------------------------------ files --


def _to_toml(data: dict) -> str:
    """Minimal TOML writer for the test dicts (tables of scalars / lists, one level of subtables)."""

    def val(v):
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, list):
            return "[" + ", ".join(val(x) for x in v) + "]"
        return repr(v)

    lines = []
    for section, table in data.items():
        scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
        subs = {k: v for k, v in table.items() if isinstance(v, dict)}
        lines.append(f"[{section}]")
        lines += [f"{k} = {val(v)}" for k, v in scalars.items()]
        for k, sub in subs.items():
            lines.append(f"[{section}.{json.dumps(k)}]")
            lines += [f"{kk} = {val(vv)}" for kk, vv in sub.items()]
    return "\n".join(lines) + "\n"


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(CaseFileError) as info:
        load_case(tmp_path / "nope.toml")
    assert "nope.toml" in str(info.value) and "no such" in str(info.value)
    bad = tmp_path / "bad.toml"
    bad.write_text("[drive]\nfrequency = = 100\n")
    with pytest.raises(CaseError) as info:
        load_case(bad)
    assert "bad.toml" in str(info.value) and "invalid TOML" in str(info.value)
    assert "\n" not in str(info.value)


def test_load_case_round_trips_through_toml(tmp_path):
    path = tmp_path / "e.toml"
    path.write_text(_to_toml(state_e()))
    from_file = load_case(path)
    from_dict = resolve(state_e())
    assert from_file.to_dict() | {"source": None} == from_dict.to_dict()


def _write_packing(path: Path, rows, header="x,y,z,radius"):
    path.write_text(header + "\n" + "\n".join(",".join(repr(v) for v in r) for r in rows) + "\n")


def packing_data(name="bed.csv"):
    data = state_e()
    del data["particles"]["total_mass"]
    del data["particles"]["diameter"]
    data["particles"]["packing"] = name
    return data


def test_packing_file_gives_count(tmp_path):
    rows = [(0.0, 0.0, 1e-3, 1e-3), (0.01, 0.0, 1e-3, 1e-3), (0.0, 0.01, 1e-3, 0.5e-3)]
    _write_packing(tmp_path / "bed.csv", rows)
    case = resolve(packing_data(), base_dir=tmp_path)
    assert case.particles.count == 3
    assert case.particles.packing == (tmp_path / "bed.csv").resolve()
    assert case.particles.diameter == pytest.approx(2 * (2.5e-3 / 3))
    assert case.particles.total_mass == pytest.approx(7800 * 4 / 3 * math.pi * (2e-9 + 0.125e-9))
    # the smallest radius sets the Rayleigh time
    assert case.dem.rayleigh_time == pytest.approx(rayleigh(0.5e-3, 7800.0, 2.06e11, 0.3), rel=1e-12)
    arr = read_packing(tmp_path / "bed.csv")
    assert arr.shape == (3, 4) and arr[2, 3] == 0.5e-3


def test_packing_errors(tmp_path):
    key = "particles.packing"
    expect_error(packing_data("missing.csv"), key, base_dir=tmp_path)
    _write_packing(tmp_path / "out.csv", [(0.0, 0.0, 1e-3, 1e-3), (0.0355, 0.0, 1e-3, 1e-3)])
    err = expect_error(packing_data("out.csv"), key, base_dir=tmp_path)
    assert "outside the container" in str(err)
    _write_packing(tmp_path / "neg.csv", [(0.0, 0.0, 1e-3, -1e-3)])
    expect_error(packing_data("neg.csv"), key, base_dir=tmp_path)
    _write_packing(tmp_path / "hdr.csv", [(0.0, 0.0, 1e-3, 1e-3)], header="x,y,z,r")
    assert "radius" in str(expect_error(packing_data("hdr.csv"), key, base_dir=tmp_path))
    (tmp_path / "txt.csv").write_text("x,y,z,radius\n0,0,0.001,abc\n")
    assert "line 2" in str(expect_error(packing_data("txt.csv"), key, base_dir=tmp_path))
    (tmp_path / "empty.csv").write_text("x,y,z,radius\n")
    expect_error(packing_data("empty.csv"), key, base_dir=tmp_path)
    _write_packing(tmp_path / "ok.csv", [(0.0, 0.0, 1e-3, 1e-3)])
    data = packing_data("ok.csv")
    data["particles"]["count"] = 1
    expect_error(data, "particles.count", base_dir=tmp_path)


def test_packing_comment_line_and_extra_column_agree_in_check_and_run(tmp_path):
    """check (resolve_case) and run (coupling.stages.dem.build) read a packing with one reader."""
    from coupling.stages.dem import build
    from dem.packing import read_packing as run_reader

    (tmp_path / "bed.csv").write_text("# exported bed, m\nid,x,y,z,radius\n1,0.0,0.0,0.001,0.001\n"
                                      "# second ball\n2,0.01,0.0,0.001,0.0005\n")
    case = resolve(packing_data(), base_dir=tmp_path)
    model, positions = build(case, case.dem.time_step)
    assert case.particles.count == model.count == 2
    assert positions.tolist() == [[0.0, 0.0, 0.001], [0.01, 0.0, 0.001]]
    assert model.radius.tolist() == [0.001, 0.0005]
    # a row with a cell more than the header has columns: both refuse it, naming the line
    (tmp_path / "wide.csv").write_text("x,y,z,radius\n0.0,0.0,0.001,0.001,7\n")
    err = expect_error(packing_data("wide.csv"), "particles.packing", base_dir=tmp_path)
    with pytest.raises(ValueError) as info:
        run_reader(tmp_path / "wide.csv")
    assert err.allowed == "line 2: 5 values, but the header names 4 columns"
    assert str(info.value).endswith(err.allowed)


def test_packing_with_a_byte_order_mark(tmp_path):
    (tmp_path / "bed.csv").write_text("x,y,z,radius\n0.0,0.0,0.001,0.001\n", encoding="utf-8-sig")
    assert resolve(packing_data(), base_dir=tmp_path).particles.count == 1


def test_packing_overlapping_balls_are_refused(tmp_path):
    key = "particles.packing"
    _write_packing(tmp_path / "half.csv", [(0.0, 0.0, 1e-3, 1e-3), (1e-3, 0.0, 1e-3, 1e-3)])
    err = expect_error(packing_data("half.csv"), key, base_dir=tmp_path)
    assert "lines 2 and 3 overlap by 1 of the smaller radius" in str(err) and "half.csv" in str(err)
    _write_packing(tmp_path / "touch.csv", [(0.0, 0.0, 1e-3, 1e-3), (2e-3 - 1e-7, 0.0, 1e-3, 1e-3)])
    assert resolve(packing_data("touch.csv"), base_dir=tmp_path).particles.count == 2  # 1e-4 R: nanometres


def test_packing_denser_than_random_close_packing_is_refused(tmp_path):
    # one ball in a cup that just holds it: 4/3 / (1.01² 2.01) = 0.650 of the volume
    _write_packing(tmp_path / "snug.csv", [(0.0, 0.0, 1e-3, 1e-3)])
    data = packing_data("snug.csv")
    data["container"].update(inner_diameter=2.02e-3, inner_height=2.01e-3)
    err = expect_error(data, "particles.packing", base_dir=tmp_path)
    assert "0.650 of the container volume" in str(err) and "≤ 0.64" in str(err)
    data["container"].update(inner_diameter=2.06e-3)  # 0.625
    assert resolve(data, base_dir=tmp_path).particles.solid_fraction == pytest.approx(
        4 / 3 / (1.03**2 * 2.01), rel=1e-12)


def test_packing_caps_count_and_size(tmp_path, monkeypatch):
    import dem.packing

    _write_packing(tmp_path / "bed.csv", [(0.0, 0.0, 1e-3, 1e-3), (0.01, 0.0, 1e-3, 1e-3), (0.02, 0.0, 1e-3, 1e-3)])
    monkeypatch.setattr(dem.packing, "MAX_PACKING_COUNT", 2)
    assert "more than 2 particles" in str(expect_error(packing_data(), "particles.packing", base_dir=tmp_path))
    monkeypatch.setattr(dem.packing, "MAX_PACKING_BYTES", 50)
    assert "above the limit of 50 bytes" in str(expect_error(packing_data(), "particles.packing", base_dir=tmp_path))


def test_packing_must_be_a_regular_file(tmp_path):
    key = "particles.packing"
    err = expect_error(packing_data(str(tmp_path)), key)
    assert err.value == str(tmp_path) and "is a directory" in str(err)
    if Path("/dev/null").exists():  # read as an empty file before; never opened now
        assert "is a character device" in str(expect_error(packing_data("/dev/null"), key))


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs FIFOs")
def test_packing_fifo_is_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "bed.csv")
    out = {}

    def check():
        try:
            resolve(packing_data(), base_dir=tmp_path)
        except CaseError as exc:
            out["error"] = exc

    worker = threading.Thread(target=check, daemon=True)
    worker.start()
    worker.join(10)
    if worker.is_alive():  # blocked in open(): a writer's open releases it
        os.close(os.open(tmp_path / "bed.csv", os.O_WRONLY | os.O_NONBLOCK))
        pytest.fail("resolving a case whose packing is a FIFO blocked")
    err = out["error"]
    assert err.key == "particles.packing" and err.value == "bed.csv" and "FIFO" in str(err) and "\n" not in str(err)


# ------------------------------------------------------------------ property --


def _paths(node, prefix=()):
    """All key paths of a nested dict (tables and leaves)."""
    out = []
    for k, v in node.items():
        out.append(prefix + (k,))
        if isinstance(v, dict):
            out += _paths(v, prefix + (k,))
    return out


BASE = state_e()
ALL_PATHS = _paths(BASE)
def _get(node, path):
    for seg in path:
        node = node[seg]
    return node


TABLE_PATHS = [()] + [p for p in ALL_PATHS if isinstance(_get(BASE, p), dict)]

scalar_values = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.integers(min_value=-3, max_value=40000),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-1.0, max_value=1.0),
    st.floats(min_value=1e-6, max_value=1e3),
    st.text(max_size=12),
    st.sampled_from(["steel_304", "pmma", "dem", "fast", "cuda:0", "edem", "a/b", "bed.csv", ""]),
)
weird_values = st.one_of(
    scalar_values,
    st.lists(scalar_values, max_size=4),
    st.dictionaries(st.text(max_size=8), scalar_values, max_size=3),
)
mutations = st.one_of(
    st.tuples(st.just("delete"), st.sampled_from(ALL_PATHS), st.none(), st.none()),
    st.tuples(st.just("set"), st.sampled_from(ALL_PATHS), st.none(), weird_values),
    st.tuples(st.just("add"), st.sampled_from(TABLE_PATHS), st.text(min_size=1, max_size=10), weird_values),
)


def _apply_mutation(data, mutation):
    kind, path, new_key, value = mutation
    parent_path = path[:-1] if kind != "add" else path
    try:
        parent = _get(data, parent_path)
    except (KeyError, TypeError):
        return  # an earlier mutation removed or replaced the parent
    if not isinstance(parent, dict):
        return
    if kind == "delete":
        parent.pop(path[-1], None)
    elif kind == "set":
        parent[path[-1]] = value
    else:
        parent[new_key] = value


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(mutations, min_size=1, max_size=4))
def test_mutated_case_loads_or_raises_case_error(muts):
    data = copy.deepcopy(BASE)
    for m in muts:
        _apply_mutation(data, m)
    try:
        case = resolve_case(data, REPO)
    except CaseError as err:
        # several independent errors come together (CaseErrors), each its own one-line message
        for e in getattr(err, "errors", [err]):
            msg = str(e)
            assert e.key and e.key in msg
            assert "\n" not in msg and len(msg) <= MAX_MESSAGE_CHARS, msg
    else:
        assert isinstance(case, Case)
        json.dumps(case.to_dict(), allow_nan=False)
        case.cost_estimate()


@settings(max_examples=100, deadline=None)
@given(st.text(max_size=30))
def test_random_override_text_never_crashes(text):
    try:
        resolve_case(state_e(), REPO, [text])
    except CaseError as err:
        assert err.key in str(err)


@pytest.mark.parametrize("f", [0.0, 1.0785583563455754e-281, 0.05])
def test_a_drive_too_slow_to_vibrate_is_refused(f):
    # hypothesis found 1e-281 Hz: ω² underflowed to zero and A = Γ g / ω² divided by it
    err = expect_error(state_e(), "drive.frequency", [f"drive.frequency={f!r}"])
    assert "≥ 0.1" in err.allowed


# ------------------------------------------------------------------ what check accepts must run --
# Each of these passed check and then crashed, hung or wrote NaN in run (hardening issue, item 9).


@pytest.mark.parametrize("override, key", [
    # E² overflowed in the Hertz contact time (an OverflowError traceback)
    ("materials.steel_304.youngs_modulus=1e300", "materials.steel_304.youngs_modulus"),
    ("materials.steel_304.youngs_modulus=1e-300", "materials.steel_304.youngs_modulus"),
    ("materials.steel_304.density=1e300", "materials.steel_304.density"),
    ("materials.steel_304.density=1e-300", "materials.steel_304.density"),
    ("dem.stiffness_scale=1e-300", "dem.stiffness_scale"),
])
def test_a_derived_quantity_that_overflows_names_the_key_that_caused_it(override, key):
    err = expect_error(state_e(), key, ["particles.count=1000", override])
    assert "overflow or vanish" in err.allowed and "finite number > 0" in err.allowed


def test_a_container_mass_from_an_absurd_density_names_the_density():
    err = expect_error(state_e(), "materials.pmma.density", ["materials.pmma.density=1e307"])
    assert "9.82e+302 kg" in str(err) and "10000 kg" in str(err)


@pytest.mark.parametrize("override, key, bound", [
    ("container.inner_diameter=10.0", "container.inner_diameter", "(0, 1]"),
    ("container.inner_height=1e308", "container.inner_height", "(0, 1]"),
    ("container.wall_thickness=0.5", "container.wall_thickness", "(0, 0.1]"),
    ("container.mass=1e300", "container.mass", "(0, 10000]"),
    ("dem.settle_time=0", "dem.settle_time", "(0, 60]"),   # the settle ran no step and crashed
    ("thermal.duration=1e9", "thermal.duration", "(0, 2.592e+06]"),
    ("thermal.ambient_temperature=1e4", "thermal.ambient_temperature", "(0, 400]"),
    ("thermal.time_step=1e-3", "thermal.time_step", "at most 1e+06 heat steps"),
    ("drive.gamma=101", "drive.gamma", "(0, 100]"),
    ("dem.gravity=1e4", "dem.gravity", "[0, 100]"),  # the settle lost balls and blamed the step
])
def test_inputs_that_size_a_run_have_finite_documented_bounds(override, key, bound):
    err = expect_error(state_e(), key, [override])
    assert bound in err.allowed


def test_a_stroke_is_bounded_like_gamma():
    # A = 1 cm at 100 Hz is Γ 403; with gravity off the peak acceleration has the same bound
    err = expect_error(state_e(), "drive.amplitude", ["drive.amplitude=0.01"])
    assert "Γ = A ω²/g = 403" in str(err) and "≤ 0.00248 m" in str(err)
    err = expect_error(state_e(), "drive.amplitude", ["drive.amplitude=0.01", "dem.gravity=0"])
    assert "A ω² = 3.95e+03 m/s²" in str(err)
    assert resolve(state_e(), ["drive.amplitude=0.002"]).drive.gamma == pytest.approx(80.6, rel=1e-3)


def test_memory_of_a_run_is_bounded_naming_its_largest_part():
    # a metre-wide cup of half-millimetre balls: a neighbour grid of 1.8e3² x 1.8e3 cells
    err = expect_error(state_e(), "container.inner_diameter",
                       ["particles.count=10", "particles.diameter=5e-4", "container.inner_diameter=1.0",
                        "container.inner_height=1.0", "container.wall_thickness=0.01", "container.mass=100.0"])
    assert "neighbour grid" in str(err) and "16 GiB cap" in str(err)
    err = expect_error(state_e(), "particles.count",
                       ["particles.count=3000000", "container.inner_diameter=0.3", "container.inner_height=0.3"])
    assert "particles" in str(err)
    expect_error(state_e(), "drive.analysis_periods", ["drive.analysis_periods=1000000"])
    expect_error(state_e(), "acoustic.segment", ['case.physics=["dem", "acoustic"]', "acoustic.segment=0.1"])
    # the paper's own bed with sound is far below the cap
    mem = resolve(state_e(), ['case.physics=["dem", "acoustic"]']).memory_estimate()
    assert 0.1 * 2**30 < mem["total"] < 0.1 * mem["cap"]


def test_band_edges_must_lie_below_the_top_the_records_resolve():
    # a band above acoustic.f_max (default 150 kHz) had no energy: NaN levels in acoustic.nc
    for edges in ("[20.0, 20e3, 200e3]", "[20.0, 150e3]"):
        err = expect_error(state_e(), "acoustic.band_edges", [f"acoustic.band_edges={edges}"])
        assert "< acoustic.f_max = 150000 Hz" in str(err)
    err = expect_error(state_e(), "acoustic.f_max", ["acoustic.band_edges=[20.0, 200e3]", "acoustic.f_max=1e5"])
    assert "(200000, 1e+06]" in str(err)
    assert resolve(state_e(), ["acoustic.band_edges=[20.0, 200e3]", "acoustic.f_max=3e5"]).acoustic.f_max == 3e5


def test_record_rate_must_resolve_the_drive():
    # 2 samples per period put the drive on the Nyquist frequency: the impedance analysis failed
    # after the whole DEM run ("harmonic 1 is at or above the Nyquist frequency")
    for rate in (100.0, 200.0, 250.0):
        err = expect_error(state_e(), "dem.record_rate", [f"dem.record_rate={rate}"])
        assert "must be in [300, " in str(err)
    assert resolve(state_e(), ["dem.record_rate=300.0"]).dem.record_rate == 300.0


def test_drive_frequency_limit_is_the_one_that_applies():
    # fast preset: dt = 5.3 us. With the default record rate 50 f the limit is 1/(50 dt) = 3756 Hz,
    # not the 1/(20 dt) = 9389 Hz the message used to state while naming dem.record_rate
    err = expect_error(state_e(), "drive.frequency", ['case.fidelity="fast"', "drive.frequency=5000"])
    assert "≤ 3756 Hz with the default dem.record_rate" in str(err) and "up to 9389 Hz" in str(err)
    err = expect_error(state_e(), "drive.frequency", ['case.fidelity="fast"', "drive.frequency=10000"])
    assert "≤ 9389 Hz" in str(err)
    # up to 9389 Hz with a record rate the drive period divides into whole steps
    case = resolve(state_e(), ['case.fidelity="fast"', "drive.frequency=9000", "dem.record_rate=1.8e5"])
    assert case.drive.frequency == 9000


def test_the_step_the_run_takes_is_what_check_validated():
    # the run fits whole steps into each record interval, lengthening dt: at 1 t_R, 2500 Hz and
    # 20 records per period it ran at 1.88 t_R, where docs/stability.md finds energy created
    from coupling.case import run_time_step
    err = expect_error(state_e(), "dem.record_rate", ['case.fidelity="fast"', "dem.time_step_fraction=1",
                                                      "drive.frequency=2500", "dem.record_rate=5e4"])
    assert "1.88 t_R" in str(err) and "≤ 1.05 t_R" in str(err)
    better = float(str(err).rsplit("dem.record_rate = ", 1)[1].split()[0])
    case = resolve(state_e(), ['case.fidelity="fast"', "dem.time_step_fraction=1", "drive.frequency=2500",
                               f"dem.record_rate={better}"])
    step, samples, every = run_time_step(2500.0, better, case.dem.time_step)
    assert step <= 1.05 * case.dem.rayleigh_time and samples * every >= 20


@pytest.mark.parametrize("fidelity", ["fast", "standard"])
def test_every_frequency_check_accepts_has_a_step_plan_within_the_bounds(fidelity):
    from coupling.case import run_time_step
    from coupling.stages.dem import step_plan
    accepted = 0
    for f in (20.0, 100.0, 300.0, 700.0, 1000.0, 1500.0, 2000.0, 3000.0, 3700.0, 5000.0, 9000.0, 3e4, 1e5):
        try:
            case = resolve(state_e(), [f'case.fidelity="{fidelity}"', f"drive.frequency={f}"])
        except CaseError as err:
            assert err.key == "drive.frequency" and "\n" not in str(err)
            continue
        accepted += 1
        plan = step_plan(case)
        assert (plan.time_step, plan.samples_per_period, plan.record_every) == \
            run_time_step(f, case.dem.record_rate, case.dem.time_step)
        assert plan.time_step <= 1.05 * case.dem.rayleigh_time
        assert plan.steps_per_period >= 20 and plan.samples_per_period >= 3
        longer = plan.time_step > 1.05 * case.dem.time_step
        assert longer == any("longer than asked" in w for w in case.warnings), (f, case.warnings)
    assert accepted >= 8


def test_a_cost_estimate_of_years_is_a_warning():
    case = resolve(state_e(), ["dem.time_step_fraction=1e-6"])
    cost = case.cost_estimate()
    assert cost["estimated_seconds_shaken"] > 365 * 86400
    assert any("years" in w and "particle-steps" in w for w in case.warnings)
    assert not any("estimated at" in w for w in resolve(state_e()).warnings)


@pytest.mark.parametrize("override", [
    "particles.total_mass=1e300",
    "particles.total_mass=1" + "0" * 300,
    "particles.total_mass=1" + "0" * 299 + ".0",
    "particles.count=1" + "0" * 300,
    "drive.gammma" + "a" * 500 + "=1",
    'case.name="' + "x" * 500 + '"',
])
def test_error_messages_stay_one_short_line(override):
    with pytest.raises(CaseError) as info:
        resolve(state_e(), [override])
    msg = str(info.value)
    assert "\n" not in msg and len(msg) <= MAX_MESSAGE_CHARS == 200, (len(msg), msg)


def test_auto_periods_resolve_to_their_ranges_and_cost_from_fewest_to_cap():
    """"auto" keeps the word; the ranges run from the fewest periods the block tests can stop at
    (1 + 2 x 4 for the transient, 8 for the window, coupling.analysis.steady) to the caps, and
    the cost estimate spans them: the most at the caps, linear in the driven periods."""
    d = state_e()
    d["drive"].update(transient_periods="auto", analysis_periods="auto")
    d["convergence"] = {"max_transient_periods": 100, "max_analysis_periods": 60, "tolerance": 0.05}
    c = resolve(d)
    assert c.drive.transient_auto and c.drive.analysis_auto
    assert c.drive.transient_range == (9, 100) and c.drive.analysis_range == (8, 60)
    assert c.convergence.tolerance == 0.05 and c.convergence.stored_tolerance == 0.05
    cost = c.cost_estimate()
    fixed = resolve(state_e(), ["drive.transient_periods=100", "drive.analysis_periods=60"]).cost_estimate()
    assert cost["drive_steps"] == fixed["drive_steps"]
    assert cost["fewest_drive_steps"] == pytest.approx(fixed["drive_steps"] * 17 / 160, rel=1e-3)
    from coupling.cli import format_case
    text = format_case(c)
    assert "auto (9..100) transient + auto (8..60) analysis periods" in text
    assert "17..160 driven periods" in text and "±5 %" in text

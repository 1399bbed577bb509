"""Case files: read, validate, resolve fidelity presets, derive N, A, dt.

A case file (TOML; the key reference is docs/cases.md, made from coupling.case.schema) is
turned into a frozen :class:`~coupling.case.model.Case` tree by :func:`load_case` (from a file)
or :func:`resolve_case` (from a dict, for tests and the Python API). Every problem is found
here, before any compute, and raised as one :class:`~coupling.case.errors.CaseError` naming
the dotted key, the value and what is allowed.

Each key's type, default and range are its :class:`~coupling.case.schema.Key`'s; this module
holds what one key cannot say (docs/cases.md lists both; docs/physics.md gives the physics):

- ``--set`` overrides are applied to the raw data before validation (coupling.case.overrides).
- ``particles.total_mass`` is converted to N = round(M / (ρ π d³/6)); the resolved
  ``particles.total_mass`` is then the mass of the N particles actually placed.
- Giving both ``dem.time_step`` and ``dem.time_step_fraction`` explicitly is an error; with
  ``dem.time_step`` the resolved fraction is dt / t_R. It must not exceed
  :data:`MAX_TIME_STEP_FRACTION` (1), and when a 1 m/s particle–particle impact lasts fewer
  steps than :func:`~coupling.case.formulas.min_steps_per_contact` of its restitution the case carries a warning
  (docs/stability.md measures both).
- The Rayleigh time (dem.model.rayleigh_time) uses the particle material (softened by ``dem.stiffness_scale``) and the
  smallest particle radius (the given diameter, or the smallest radius in a packing file).
- A packing file is read by dem.packing.load_packing, the reader ``run`` uses, whose docstring
  gives the format (header x, y, z, radius; ``#`` comment lines and extra columns allowed; at most
  2 000 000 balls and 256 MiB; a regular file only; no pair overlapping by more than 1e-3 of the
  smaller radius). Its particles must lie inside the container within 1 % of their radius
  (exported beds overlap walls by nanometres) and fill at most 0.64 (random close packing) of
  the container volume. ``particles.diameter`` is optional with a packing; it defaults to the
  mean diameter in the file.
- The default container mass is the wall material's density times the volume of the side
  wall (annulus between the inner radius R and R + t, height inner_height), the bottom disc
  and, with a lid, the lid disc (each of radius R + t, thickness t).
- ``case.seed`` is limited to [0, 2³¹ − 1] so that it fits Warp's 32-bit RNG seed.
- ``case.name`` defaults to the case file's stem.

Whatever ``check`` accepts must run: nothing may overflow, exhaust memory or run without end.

- Inputs that size a run have finite upper bounds (the constants below say why): container
  inner diameter and height ≤ 1 m, wall ≤ 0.1 m, mass ≤ 1e4 kg (given or from the geometry);
  Γ ≤ 100 (a stroke given instead may not exceed that peak acceleration); g ≤ 100 m/s²;
  0 < ``dem.settle_time`` ≤ 60 s; ``thermal.duration`` ≤ 30 days in at most 1e6 heat steps;
  ``thermal.ambient_temperature`` ≤ 400 K.
- Every derived quantity (particle and container mass, Rayleigh and Hertz times) must come out
  a finite number > 0; where it overflows or vanishes the error names the input that caused
  it (the first whose typical value, that of 2 mm steel, repairs it).
- :meth:`Case.memory_estimate` (particles, neighbour grid, dem.nc records, sound records and
  k-Wave grid) must stay below :data:`~coupling.case.formulas.MEMORY_CAP_BYTES`; the error names the key of the
  largest part. A :meth:`Case.cost_estimate` above :data:`COST_WARNING_SECONDS` for a shaken
  bed (the optimistic figure) is a warning.
- ``dem.record_rate`` lies in [3 f, 1/dt]: at 2 samples per period the drive frequency sits on
  the records' Nyquist frequency. With the default 50 f the drive frequency is then bounded by
  1/(50 dt), and the error on ``drive.frequency`` says so. The run fits a whole number of steps
  into each record interval, which lengthens its step (:func:`~coupling.case.formulas.run_time_step`,
  the arithmetic of coupling.stages.dem.step_plan); that step must stay ≤ (1 + :data:`MAX_STEP_ROUNDING`) t_R with
  at least 20 steps per period, and lengthening it by more than 5 % is a warning.
- Acoustic band edges must lie below ``acoustic.f_max`` (given or the default 150 kHz).
- ``acoustic.wall_model = "modal"`` needs a cup of at most :data:`MAX_MODAL_MODES` (1000) modes
  below ``acoustic.modal_f_max`` by the plate estimate :func:`estimated_cup_modes` (the paper's
  cup: about 210 below 20 kHz, 860 below 50 kHz); a ``modal_f_max`` at most the frequency the finest
  section mesh, edge t/4, resolves (:func:`modal_resolved_frequency`); and a wall no thinner than a section mesh of at most
  :data:`MAX_SECTION_ELEMENTS` elements holds (:func:`section_elements`). It is the default where
  the sound stage runs; a case that sets neither ``wall_model`` nor ``modal_f_max`` and whose cup
  fails these (:func:`modal_misfit`) gets ``"plate"`` instead, and :func:`wall_model_origin` says why.
- ``acoustic.wall_field = "calibrate"`` needs ``acoustic.wall_model = "modal"`` and a lid.
- ``dem.device = "cuda"`` or ``"cuda:N"`` needs that CUDA device (Warp is asked, only then).
"""

from __future__ import annotations

import functools
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path

from coupling.case.errors import MISSING, CaseError, CaseErrors, CaseFileError, format_value
from acoustic import wall_mesh
from coupling.case.formulas import (CONTACT_SPEED, MIN_SAMPLES_PER_PERIOD, MIN_STEPS_PER_DRIVE_PERIOD,
                                    RECORD_SAMPLES_PER_PERIOD, SOUND_SPEED_AIR, hertz_contact_time,
                                    min_steps_per_contact, run_time_step, sphere_volume, workable_record_rate)
from coupling.case.materials import (CaseAir, BUILTIN_MATERIALS, DEFAULT_INTERACTION, INTERACTION_FIELDS, MECHANICAL_FIELDS,
                                     Interaction, Material)
from coupling.case.model import AcousticSettings, AirSettings, Case, Container, Convergence, DemSettings, Drive, Particles, ThermalSettings, pair
from coupling.case.overrides import apply_overrides
from coupling.case.presets import ACOUSTIC_PRESETS, FIDELITY_PRESETS, SOFT_CONTACT_MAX_FREQUENCY
from coupling.case.schema import (DEFAULT_GRAVITY, DEFAULT_MODAL_F_MAX, KEYS, MAX_CONTAINER_MASS, MAX_COUNT, MAX_GAMMA,
                                  MAX_TIME_STEP_FRACTION, PHYSICS_CHOICES, SECTIONS, Table, table_errors)
from dem.files import read_regular_file
from dem.model import Elastic, rayleigh_time

__all__ = ["load_case", "resolve_case", "read_packing", "is_safe_name", "cuda_device_count", "run_time_step",
           "MAX_TIME_STEP_FRACTION"]

RANDOM_CLOSE_PACKING_LIMIT = 0.60   # max solid fraction of the container a bed may fill
# DEM time-step bounds in Rayleigh times t_R of the (softened) particle, set from the
# measurements of bench/stability.py (docs/stability.md), where the numbers are.
# Hard: above 1 t_R the explicit Hertz-dashpot update has lost the collision law (at 1.2 t_R a
# 1 m/s impact of contacts softened 100x rebounds 7.5 % off at e = 0.92 and 34 % off at 3 m/s,
# and at e = 0.3 it rebounds faster than it came: energy is created), vibrated beds diverge,
# and the beds that survive close their ledgers only to 1e-2 .. 5e-1. It is 1 and not lower so
# that the paper's 1e-6 s (0.94 t_R for 2 mm steel) stays reproducible.
# (MAX_TIME_STEP_FRACTION, coupling.case.schema)
PACKING_WALL_TOLERANCE = 0.01       # fraction of a particle's radius it may poke into a wall
# a packing file's bed may be denser than the lattice the DEM places (RANDOM_CLOSE_PACKING_LIMIT)
# but not than random close packing of equal spheres: walls only lower what a real bed reaches,
# so more means overlapping balls or the wrong container
PACKING_MAX_SOLID_FRACTION = 0.64
MAX_CASE_FILE_BYTES = 2**20  # a case file is a few kB; a bound keeps /dev/zero from filling memory
MAX_THERMAL_STEPS = 10**6
# A run fits a whole number of DEM steps into each record interval (coupling.stages.dem.step_plan),
# which lengthens the step by up to 1 / (steps per record interval): 5 % with 20 steps. Beyond
# that the case warns, and the lengthened step may not exceed the hard bound by more than this.
MAX_STEP_ROUNDING = 0.05
# acoustic.wall_model = "modal" solves every mode of the cup below acoustic.modal_f_max
# (coupling.stages.sound_modal); the paper's cup has 182 below 20 kHz and 987 below 50 kHz
# (docs/cup_modes.md; the estimate below says about 210 and 860). The cost grows as the mode count
# squared (pair kernels, Rayleigh matrices), so the count is bounded.
MODAL_F_MAX = DEFAULT_MODAL_F_MAX  # the default of acoustic.modal_f_max
MAX_MODAL_MODES = 1000
# The section mesh (acoustic.cup_modes.cup_section) has elements of edge t/m by the rule of
# acoustic.wall_mesh, which the solver uses too: 4 quadratic elements in the Kirchhoff bending half
# wavelength at modal_f_max, m ≥ 2; the finest mesh is t/4 (the paper's cup: 98 kHz).
MODAL_ELEMENTS_PER_HALF_WAVELENGTH = wall_mesh.ELEMENTS_PER_HALF_WAVELENGTH
MODAL_MAX_DIVISIONS = wall_mesh.MAX_DIVISIONS
# A thin wall makes the t/2 mesh fine everywhere: its element count grows as 1/t. 20 000 elements
# are about 250 000 dofs per harmonic (the paper's cup: 98 elements, 1485 dofs, 5 s for all
# harmonics).
MAX_SECTION_ELEMENTS = 20_000
# A cost estimate (Case.cost_estimate) above a week, even for a shaken bed, is a warning.
COST_WARNING_SECONDS = 7 * 86400.0
# what a derived-quantity error suggests instead of a value that overflows (2 mm steel)
TYPICAL = {"diameter": 2.0e-3, "density": 7800.0, "youngs_modulus": 2.06e11}

_SAFE_NAME = re.compile(r"^[A-Za-z0-9_.\-]+\Z")  # \Z: "$" would let a trailing newline through
_DEVICE = re.compile(r"^(cpu|cuda|cuda:[0-9]+)\Z")


def _long_duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "forever"
    if seconds >= 365.25 * 86400:
        return f"{seconds / (365.25 * 86400):.3g} years"
    return f"{seconds / 86400:.3g} days"


def _usable(fn, values) -> float | None:
    """fn(*values) when it is a finite number > 0; None when it overflows, vanishes or fails."""
    try:
        x = float(fn(*values))
    except (ArithmeticError, ValueError):
        return None
    return x if math.isfinite(x) and x > 0 else None


def estimated_cup_modes(material, inner_radius, inner_height, wall, lid, f_max=MODAL_F_MAX) -> float:
    """Modes of the cup's walls below ``f_max`` as a plate's over the walls' area S (bottom, side,
    lid): bending, N_B(f) = S f √3/(h c_L), and in-plane (longitudinal and shear waves, Weyl's
    count in 2D), N_P(f) = π S f² (1/c_L² + 1/c_T²), c_L = √(E/(ρ(1 − ν²))), c_T = √(G/ρ).
    The paper's cup: 213 against the 182 solved below 20 kHz, 863 against 987 below 50 kHz (in-plane
    modes are most of them there; bending alone would say 314)."""
    E, nu, rho = material.youngs_modulus, material.poisson_ratio, material.density
    c_l = math.sqrt(E / (rho * (1 - nu**2)))
    c_t = math.sqrt(E / (2 * (1 + nu) * rho))
    ro = inner_radius + wall
    area = math.pi * ro**2 * (2 if lid else 1) + 2 * math.pi * (inner_radius + wall / 2) * inner_height
    return area * f_max * math.sqrt(3) / (wall * c_l) + math.pi * area * f_max**2 * (1 / c_l**2 + 1 / c_t**2)


def modal_resolved_frequency(material, wall, divisions=MODAL_MAX_DIVISIONS) -> float:
    """The highest frequency a section mesh of edge wall/``divisions`` resolves
    (acoustic.wall_mesh.resolved_frequency; default the finest mesh)."""
    return wall_mesh.resolved_frequency(material, wall, divisions)


def modal_section_divisions(material, wall, f_max) -> int:
    """Elements m ≥ 2 through the wall of the section mesh for modes below ``f_max``, as the
    solver takes them (acoustic.wall_mesh.section_divisions)."""
    return wall_mesh.section_divisions(material, wall, f_max)


def section_elements(inner_radius, inner_height, wall, lid, divisions=2) -> int:
    """Elements of the cup's (r, z) section mesh at edge wall/``divisions``
    (acoustic.cup_modes.cup_section)."""
    h = wall / divisions
    nr = math.ceil(inner_radius / h - 1e-9) + 2
    return 2 * nr * (2 if lid else 1) + 2 * math.ceil(inner_height / h - 1e-9)


def modal_misfit(acoustic, material, inner_radius, inner_height, wall, lid) -> tuple[str, str, object, str] | None:
    """Why ``acoustic.wall_model = "modal"`` cannot take this cup, as (section, key, value, allowed
    range), or None when it can: a ``modal_f_max`` above what the finest section mesh resolves, a
    wall so thin that the section mesh has too many elements, or too many modes."""
    f_top = modal_resolved_frequency(material, wall)
    if not acoustic.modal_f_max <= f_top:
        return ("acoustic", "modal_f_max", acoustic.modal_f_max,
                f"must be in (0, {f_top:.6g}] Hz: above it the finest section mesh (edge "
                f"t/{MODAL_MAX_DIVISIONS} = {wall / MODAL_MAX_DIVISIONS:.3g} m) has fewer than "
                f"{MODAL_ELEMENTS_PER_HALF_WAVELENGTH} elements per half bending wavelength")
    m = modal_section_divisions(material, wall, acoustic.modal_f_max)
    elements = section_elements(inner_radius, inner_height, wall, lid, m)
    if not elements <= MAX_SECTION_ELEMENTS:
        t_min = wall * elements / MAX_SECTION_ELEMENTS
        return ("container", "wall_thickness", wall,
                f"must be ≥ {t_min:.3g} m with acoustic.wall_model = \"modal\": the cup's section mesh "
                f"(edge t/{m}) would need {elements} elements, at most {MAX_SECTION_ELEMENTS}")
    n = estimated_cup_modes(material, inner_radius, inner_height, wall, lid, acoustic.modal_f_max)
    if not n <= MAX_MODAL_MODES:
        return ("acoustic", "wall_model", "modal",
                f"allows at most {MAX_MODAL_MODES} modes below {acoustic.modal_f_max:g} Hz "
                f"(acoustic.modal_f_max), this cup has about {n:.0f}")
    return None


def _check_modal_size(atab, ctab, acoustic, material, inner_radius, inner_height, wall, lid):
    misfit = modal_misfit(acoustic, material, inner_radius, inner_height, wall, lid)
    if misfit is not None:
        section, key, value, why = misfit
        if key == "wall_model":
            why += ": use \"plate\", a lower acoustic.modal_f_max, a thicker wall or a smaller container"
        raise CaseError((atab if section == "acoustic" else ctab).key(key), value, why)


def wall_model_origin(case) -> str:
    """Why the case has its wall model: set in the case, the modal default, or the plate fallback
    with the reason the modal model cannot take this cup (what ``graindamp check`` prints)."""
    if "wall_model" in (case.raw.get("acoustic") or {}):
        return "set in the case"
    if case.acoustic.wall_model == "modal":
        return "the default"
    c = case.container
    misfit = modal_misfit(case.acoustic, case.wall_material, c.inner_radius, c.inner_height, c.wall_thickness, c.lid)
    if misfit is None:
        return "the default without the sound stage"
    section, key, value, why = misfit
    return (f"the default falls back to plate: the modal model cannot take this cup ({section}.{key} = "
            f"{value} {why})")


def _derived(what: str, fn, inputs) -> float:
    """``fn`` of the inputs' values, or a CaseError naming the input that makes it overflow or
    vanish: the first whose replacement by its typical value gives a usable result.
    ``inputs``: (key, value, typical value) per argument of fn."""
    values = [v for _, v, _ in inputs]
    x = _usable(fn, values)
    if x is not None:
        return x
    culprit = inputs[0]
    for i, item in enumerate(inputs):
        if _usable(fn, values[:i] + [item[2]] + values[i + 1:]) is not None:
            culprit = item
            break
    key, value, typical = culprit
    raise CaseError(key, value, f"makes the {what} overflow or vanish (it must be a finite number > 0): "
                                f"use a physical value (2 mm steel has {typical:g})")


@functools.lru_cache(maxsize=1)
def cuda_device_count() -> int:
    """CUDA devices Warp can use here (asked once per process, and only for a case that names one)."""
    from dem.warp_init import cuda_device_count as ask_warp  # Warp starts slowly: only for a case naming CUDA
    return ask_warp()


def _check_cuda_device(key, device: str):
    count = cuda_device_count()
    if count == 0:
        raise CaseError(key, device, 'no CUDA device on this machine (Warp finds none): use "cpu"')
    index = int(device.partition(":")[2] or 0)
    if index >= count:
        raise CaseError(key, device, f"this machine has {count} CUDA device(s): "
                                     f"\"cuda\" or \"cuda:0\" .. \"cuda:{count - 1}\"")


def load_case(path, overrides=()) -> Case:
    """Read a TOML case file, apply ``--set`` overrides, validate, resolve."""
    path = Path(path)
    try:
        text = read_regular_file(path, MAX_CASE_FILE_BYTES).decode("utf-8")
    except UnicodeDecodeError:
        raise CaseFileError(path, "is not UTF-8 text (a TOML case file must be)") from None
    except ValueError as exc:  # dem.files: missing, unreadable, not a regular file, too large
        reason = {"no such file": "no such case file",
                  "is a directory; only a regular file is accepted": "is a directory, not a case file"}
        raise CaseFileError(path, reason.get(str(exc), str(exc))) from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseFileError(path, f"invalid TOML: {exc}") from None
    return resolve_case(data, path.parent, overrides, source=path)


def resolve_case(data: Mapping, base_dir: Path | None = None, overrides=(), *, source: Path | None = None) -> Case:
    """Validate and resolve a case given as a dict (the parsed TOML).

    ``base_dir`` resolves relative paths (the packing file); default: the current directory.
    """
    if not isinstance(data, Mapping):
        raise CaseError("(case)", data, "a case must be a table of sections: " + ", ".join(SECTIONS))
    data = apply_overrides(data, overrides)
    errors = table_errors(data)
    if len(errors) > 1:  # one error alone is the resolver's, which says the same
        raise CaseErrors(errors)
    base_dir = Path(base_dir) if base_dir is not None else Path.cwd()
    source = Path(source) if source is not None else None
    case_table = data.get("case")
    if isinstance(case_table, Mapping) and case_table.get("fidelity") == "auto":
        return _resolve_auto(data, base_dir, source)
    return _Resolver(data, base_dir, source).resolve()


def _resolve_auto(data: Mapping, base_dir: Path, source: Path | None) -> Case:
    """fidelity "auto": resolve the scene once (standard's knobs; the model reads none of them),
    let coupling.case.auto_fidelity choose the knobs, then resolve the case with them."""
    from coupling.case import auto_fidelity

    target = Table(data.get("fidelity", MISSING), ("fidelity",), KEYS["fidelity"]).get("target_error")
    scene_case = _Resolver({**data, "case": {**data["case"], "fidelity": "standard"}}, base_dir, source).resolve()
    dem = data.get("dem") if isinstance(data.get("dem"), Mapping) else {}
    given = {k: v for k, v in (data.get("acoustic") or {}).items() if k in ("method", "grid_spacing")}
    choice = auto_fidelity.choose(
        auto_fidelity.scene_of(scene_case, given), target,
        scales=[scene_case.dem.stiffness_scale] if "stiffness_scale" in dem else auto_fidelity.SCALES,
        fractions=[dem["time_step_fraction"]] if "time_step_fraction" in dem else auto_fidelity.FRACTIONS,
        time_step=dem.get("time_step"))
    return _Resolver(data, base_dir, source, auto=choice).resolve()



# --------------------------------------------------------------------------------------
# Packing files
# --------------------------------------------------------------------------------------

def _load_packing(path: Path, key, shown=None):
    """The balls of a packing file (dem.packing.load_packing, the reader ``run`` uses too);
    raises CaseError(key, shown, ...), ``shown`` being the path as the case wrote it."""
    from dem.packing import PackingError, load_packing  # numpy and scipy: only when a case has a packing

    try:
        return load_packing(path)
    except PackingError as exc:
        raise CaseError(key, str(path) if shown is None else shown, exc.problem) from None


def read_packing(path):
    """Read a packing CSV as an (N, 4) float64 array of x, y, z, radius (m)."""
    import numpy as np

    packing = _load_packing(Path(path), "particles.packing")
    return np.column_stack([packing.positions, packing.radius])


# --------------------------------------------------------------------------------------
# The resolver
# --------------------------------------------------------------------------------------


class _Resolver:
    def __init__(self, data: dict, base_dir: Path, source: Path | None, auto=None):
        self.data = data
        self.base_dir = base_dir
        self.source = source
        self.auto = auto  # fidelity "auto": the auto_fidelity.Choice whose knobs stand in for a preset's
        self.warnings: list[str] = []

    def section(self, name, *, required=False) -> Table:
        value = self.data.get(name, MISSING)
        if value is MISSING and required:
            raise CaseError((name,), MISSING, f"required section [{name}] ({SECTIONS[name]})")
        return Table(value, (name,), KEYS[name])

    # ---------------------------------------------------------------------------------
    def resolve(self) -> Case:
        for k, v in self.data.items():
            if k not in SECTIONS:
                raise CaseError((k,), v, "unknown section; allowed sections: " + ", ".join(SECTIONS))

        name, seed, physics, fidelity = self._case()
        materials = self._materials()
        interactions = self._interactions(materials)
        ptab = self.section("particles", required=True)
        ctab = self.section("container", required=True)
        dtab = self.section("drive", required=True)
        demtab = self.section("dem")
        ttab = self.section("thermal")
        atab = self.section("acoustic")

        # -- particles (inputs) --
        pmat = ptab.get("material")
        self._known_material(ptab.key("material"), pmat, materials)
        packing_value = ptab.get("packing")
        has_packing = packing_value is not MISSING
        diameter = ptab.get("diameter", required=not has_packing)
        count = ptab.get("count")
        total_mass = ptab.get("total_mass")
        if has_packing:
            for k in ("count", "total_mass"):
                if ptab.has(k):
                    raise CaseError(ptab.key(k), ptab.data[k],
                                    "not allowed with particles.packing (the count follows from the file)")
        elif (count is MISSING) == (total_mass is MISSING):
            both = count is not MISSING
            raise CaseError(ptab.key("count"), count if both else MISSING,
                            "give exactly one of particles.count or particles.total_mass"
                            + (f" (both given; total_mass = {format_value(total_mass)})" if both else " (neither given)"))

        # -- container --
        wmat = ctab.get("material")
        self._known_material(ctab.key("material"), wmat, materials)
        inner_diameter = ctab.get("inner_diameter")
        inner_height = ctab.get("inner_height")
        wall = ctab.get("wall_thickness")
        lid = ctab.get("lid")
        given_mass = ctab.get("mass")
        inner_radius = inner_diameter / 2.0
        inner_volume = math.pi * inner_radius * inner_radius * inner_height
        if not inner_volume > 0:
            raise CaseError(ctab.key("inner_diameter"), inner_diameter, "the container is too small to hold anything")

        # -- drive --
        # below this a drive is no vibration (a 0.1 Hz Γ 1 stroke is 25 m), and f -> 0 underflows
        # ω² to zero: A = Γ g / ω² must stay finite
        frequency = dtab.get("frequency")
        gamma = dtab.get("gamma")
        amplitude = dtab.get("amplitude")
        if (gamma is MISSING) == (amplitude is MISSING):
            both = gamma is not MISSING
            raise CaseError(dtab.key("gamma"), gamma if both else MISSING,
                            "give exactly one of drive.gamma or drive.amplitude"
                            + (f" (both given; amplitude = {format_value(amplitude)})" if both else " (neither given)"))
        transient = dtab.get("transient_periods")
        analysis = dtab.get("analysis_periods")
        convergence = self._convergence()
        # the fewest periods an auto part can stop at: a period-1 response, 2 x 4 blocks
        # after the first period for the transient, 8 blocks for the window (coupling.analysis.steady)
        transient_range = ((1 + 2 * 4, convergence.max_transient_periods) if transient == "auto"
                           else (transient, transient))
        analysis_range = (8, convergence.max_analysis_periods) if analysis == "auto" else (analysis, analysis)

        # -- dem (inputs) --
        if demtab.has("time_step") and demtab.has("time_step_fraction"):
            raise CaseError(demtab.key("time_step"), demtab.data["time_step"],
                            "give either dem.time_step or dem.time_step_fraction, not both")
        preset = self.auto.dem_knobs if fidelity == "auto" else FIDELITY_PRESETS[fidelity]
        ftab = self.section("fidelity")
        ftab.get("target_error")  # checked even where unused
        if fidelity != "auto" and ftab.has("target_error"):
            self.warnings.append(f'fidelity.target_error is used only with case.fidelity = "auto" (this case: {fidelity})')
        time_step = demtab.get("time_step")
        # the bound read here, not from the key, is what bench/stability.py lifts to measure beyond it
        fraction = demtab.get("time_step_fraction", preset["time_step_fraction"], gt=0, le=MAX_TIME_STEP_FRACTION)
        stiffness_scale = demtab.get("stiffness_scale", preset["stiffness_scale"])
        skin = demtab.get("skin", preset["skin"])
        mapping = demtab.get("restitution_mapping")
        record_rate = demtab.get("record_rate", RECORD_SAMPLES_PER_PERIOD * frequency)
        gravity = demtab.get("gravity")
        device = demtab.get("device")
        if not _DEVICE.match(device):
            raise CaseError(demtab.key("device"), device, 'must be "cpu", "cuda" or "cuda:N" (N a device number)')
        if device != "cpu":
            _check_cuda_device(demtab.key("device"), device)
        threads = demtab.get("threads")
        # the settle's first phase runs while its clock is below settle_time: 0 runs no step
        settle_time = demtab.get("settle_time")
        settle_tolerance = demtab.get("settle_tolerance")
        compaction = (demtab.get("compaction"), demtab.get("compaction_taps"), demtab.get("compaction_gamma"))
        ke_phases = self._ke_phases(demtab)

        # -- thermal, acoustic --
        t_duration = ttab.get("duration")
        t_ambient = ttab.get("ambient_temperature")
        air = self._air(lid, t_ambient)
        t_step = ttab.get("time_step")
        if t_step > t_duration:
            raise CaseError(ttab.key("time_step"), t_step, f"must be ≤ thermal.duration = {t_duration:g} s")
        if t_duration / t_step > MAX_THERMAL_STEPS:
            raise CaseError(ttab.key("time_step"), t_step,
                            f"must be in [{t_duration / MAX_THERMAL_STEPS:.6g}, {t_duration:.6g}] s: at most "
                            f"{MAX_THERMAL_STEPS:.0e} heat steps over thermal.duration = {t_duration:g} s")
        band_edges = self._band_edges(atab)
        f_max = self._f_max(atab, band_edges)
        apreset = self.auto.acoustic_knobs if fidelity == "auto" else ACOUSTIC_PRESETS[fidelity]
        acoustic = AcousticSettings(
            band_edges=band_edges,
            method=atab.get("method", apreset["method"]),
            f_max=f_max,
            segment=atab.get("segment"),
            grid_spacing=atab.get("grid_spacing", apreset["grid_spacing"]),
            pml_size=atab.get("pml_size", apreset["pml_size"]),
            field_window=atab.get("field_window"),
            field_windows=atab.get("field_windows", apreset["field_windows"]),
            wall_patch=atab.get("wall_patch"),
            wall_loss_factor=atab.get("wall_loss_factor"),
            wall_model=atab.get("wall_model"),
            wall_field=atab.get("wall_field"),
            measurement_surface=atab.get("measurement_surface"),
            wall_support=atab.get("wall_support"),
            modal_f_max=atab.get("modal_f_max"),
        )

        # ---------------------------------------------------------------- derivations --
        pm = materials[pmat]
        wm = materials[wmat]
        if "thermal" in physics:
            self._require_thermal(pm, ("thermal_conductivity", "heat_capacity"))
            self._require_thermal(wm, ("thermal_conductivity", "heat_capacity", "emissivity"))

        if diameter is not MISSING:
            self._check_fits(ptab.key("diameter"), diameter, inner_diameter, inner_height)
        packing_path = None
        if has_packing:
            if not packing_value.strip() or "\x00" in packing_value:
                raise CaseError(ptab.key("packing"), packing_value, "must be the path of a CSV file")
            packing_path = Path(packing_value)
            if not packing_path.is_absolute():
                packing_path = self.base_dir / packing_path
            try:
                packing_path = packing_path.resolve()
            except (OSError, ValueError, RuntimeError):
                raise CaseError(ptab.key("packing"), packing_value, "is not a usable file path") from None
            # errors show the path as written: a resolved one is often cut short in the one line
            packing = _load_packing(packing_path, ptab.key("packing"), packing_value)
            self._check_packing_inside(packing, packing_value, ptab.key("packing"), inner_radius, inner_height)
            count = len(packing.radius)
            radii = packing.radius.tolist()
            if diameter is MISSING:
                diameter = 2.0 * math.fsum(radii) / count
            r_min = min(radii)
            self._check_fits(ptab.key("diameter"), diameter, inner_diameter, inner_height)
            total_mass = pm.density * math.fsum(4.0 / 3.0 * math.pi * r * r * r for r in radii)
            particle_volume = total_mass / pm.density
            if not particle_volume / inner_volume <= PACKING_MAX_SOLID_FRACTION:
                raise CaseError(ptab.key("packing"), packing_value,
                                f"{count} balls occupy {particle_volume:.4g} m³ = {particle_volume / inner_volume:.3f} "
                                f"of the container volume {inner_volume:.4g} m³, more than random close packing "
                                f"(solid fraction ≤ {PACKING_MAX_SOLID_FRACTION:.2f}): is the container too small "
                                "for this bed?")
        else:
            r_min = diameter / 2.0
            m_particle = _derived("particle mass", lambda rho, d: rho * sphere_volume(d),
                                  [(("materials", pmat, "density"), pm.density, TYPICAL["density"]),
                                   (ptab.key("diameter"), diameter, TYPICAL["diameter"])])
            if count is MISSING:
                n_float = total_mass / m_particle
                if not math.isfinite(n_float):
                    raise CaseError(ptab.key("total_mass"), total_mass,
                                    f"gives an impossible particle count with d = {diameter:.6g} m")
                if n_float >= MAX_COUNT + 0.5:
                    raise CaseError(ptab.key("total_mass"), total_mass,
                                    f"gives {n_float:.6g} particles of d = {diameter:.6g} m: must give at most "
                                    f"{MAX_COUNT} (≤ {MAX_COUNT * m_particle:.6g} kg)")
                count = round(n_float)
                if count < 1:
                    raise CaseError(ptab.key("total_mass"), total_mass,
                                    f"must be at least half a particle's mass ({m_particle / 2:.3g} kg for "
                                    f"d = {diameter:.6g} m of {pmat})")
                count_key = ptab.key("total_mass")
                count_value = total_mass
            else:
                count_key = ptab.key("count")
                count_value = count
            total_mass = count * m_particle
            particle_volume = count * sphere_volume(diameter)
        if not math.isfinite(total_mass):
            raise CaseError(("materials", pmat, "density"), pm.density,
                            f"makes the bed's mass overflow ({count} particles): a physical density is near "
                            f"{TYPICAL['density']:g} kg/m³")

        solid_fraction = particle_volume / inner_volume
        if not has_packing and not solid_fraction <= RANDOM_CLOSE_PACKING_LIMIT:
            raise CaseError(count_key, count_value,
                            f"{count} particles of d = {diameter * 1e3:.4g} mm fill {solid_fraction:.3g} of the "
                            f"container, above random close packing ({RANDOM_CLOSE_PACKING_LIMIT:.2f}): use fewer "
                            "particles or a larger container")

        mass = self._container_mass(ctab, given_mass, wm, inner_radius, inner_height, wall, lid)
        if not atab.has("wall_model") and ("acoustic" not in physics or (not atab.has("modal_f_max") and modal_misfit(
                acoustic, wm, inner_radius, inner_height, wall, lid) is not None)):
            # the modal default only where the sound stage runs and the cup fits the modal model; a
            # modal_f_max the case gives asks for the modal model, and is checked as such
            acoustic = replace(acoustic, wall_model="plate")
        if "acoustic" in physics and acoustic.wall_model == "modal":
            _check_modal_size(atab, ctab, acoustic, wm, inner_radius, inner_height, wall, lid)
        if acoustic.wall_field == "calibrate" and (acoustic.wall_model != "modal" or not lid):
            raise CaseError(atab.key("wall_field"), "calibrate",
                            "needs acoustic.wall_model = \"modal\" and container.lid = true (the k-Wave field "
                            f"radiates the lidded cup's modal velocity); here wall_model = \"{acoustic.wall_model}\", "
                            f"lid = {str(bool(lid)).lower()}")

        # drive
        omega = 2.0 * math.pi * frequency
        if gamma is not MISSING:
            if gravity == 0:
                raise CaseError(dtab.key("gamma"), gamma,
                                "needs dem.gravity > 0 (Γ = A ω²/g); with gravity off give drive.amplitude")
            amplitude = gamma * gravity / (omega * omega)
        else:
            gamma = self._gamma_of(dtab, amplitude, omega, gravity)
        if not lid and gamma > 1:
            self.warnings.append(
                f"container.lid = false with drive Γ = {gamma:.3g} > 1: particles can leave the open top"
            )

        # time step
        contact = [(ptab.key("diameter"), 2.0 * r_min, TYPICAL["diameter"]),
                   (("materials", pmat, "density"), pm.density, TYPICAL["density"]),
                   (("materials", pmat, "youngs_modulus"), pm.youngs_modulus, TYPICAL["youngs_modulus"]),
                   (demtab.key("stiffness_scale"), stiffness_scale, 1.0)]
        t_r = _derived("Rayleigh time", lambda d, rho, e, s: rayleigh_time(d / 2, Elastic(rho, e * s, pm.poisson_ratio)), contact)
        if time_step is not MISSING:
            fraction = time_step / t_r
            if fraction > MAX_TIME_STEP_FRACTION:
                raise CaseError(demtab.key("time_step"), time_step,
                                f"must be ≤ {MAX_TIME_STEP_FRACTION:g} t_R = {MAX_TIME_STEP_FRACTION * t_r:.3g} s, "
                                f"i.e. dt/t_R in (0, {MAX_TIME_STEP_FRACTION:g}] (this is {fraction:.3g} t_R of "
                                f"d = {2 * r_min:.3g} m {pmat}, stiffness x{stiffness_scale:g}; docs/stability.md)")
        else:
            time_step = fraction * t_r
        e_pp = interactions.get(pair(pmat, pmat), DEFAULT_INTERACTION).restitution
        t_c = _derived("contact time", lambda d, rho, e, s: hertz_contact_time(d / 2, rho, e * s, pm.poisson_ratio),
                       contact)
        needed = min_steps_per_contact(e_pp)
        if t_c / time_step < needed:
            self.warnings.append(
                f"dem time step = {fraction:.3g} Rayleigh times resolves a {CONTACT_SPEED:g} m/s particle–particle "
                f"impact with {t_c / time_step:.2g} steps, fewer than the {needed:.2g} that restitution {e_pp:g} needs "
                f"(dt ≤ {t_c / needed / t_r:.2g} t_R): expect rebounds more than 5 % off e and a looser energy "
                f"ledger (docs/stability.md; the hard limit is {MAX_TIME_STEP_FRACTION:g} t_R)"
            )
        if stiffness_scale < 1.0 and frequency > SOFT_CONTACT_MAX_FREQUENCY:
            self.warnings.append(
                f"contacts softened {1 / stiffness_scale:.3g}x at f = {frequency:g} Hz: docs/fidelity.md measured "
                f"softening good to 2 % on input power at {SOFT_CONTACT_MAX_FREQUENCY:g} Hz but 32 % off at 250 Hz "
                f"(E x0.01, Γ 1.2); use fidelity standard for numbers to trust")
        if stiffness_scale < 1.0 and "acoustic" in physics:
            self.warnings.append(
                f"contacts softened {1 / stiffness_scale:.3g}x with acoustic: the sound stage maps the softened "
                f"impacts back to Hertz durations, which on the paper's states c, d and e put the wall path's audible "
                f"power within 2 dB of standard fidelity's (docs/held_contacts.md) but is calibrated on those states only; "
                f"use fidelity standard for sound levels to quote")
        period = 1.0 / frequency
        if period < MIN_STEPS_PER_DRIVE_PERIOD * time_step:
            raise CaseError(dtab.key("frequency"), frequency,
                            f"must be ≤ {1 / (MIN_STEPS_PER_DRIVE_PERIOD * time_step):.4g} Hz: the drive period must "
                            f"span at least {MIN_STEPS_PER_DRIVE_PERIOD} DEM steps of dt = {time_step:.3g} s")
        run_step = self._check_record_rate(dtab, demtab, frequency, record_rate, time_step, t_r)
        if acoustic.method == "field":
            # k-Wave steps once per DEM sample; one DEM step lasts dt s^(2/5) of real contact time
            # (coupling.stages.sound), and the k-Wave Courant number c dt / dx may not exceed 1
            step = run_step * stiffness_scale ** 0.4
            min_dx = SOUND_SPEED_AIR * step
            if acoustic.grid_spacing < min_dx:
                raise CaseError(atab.key("grid_spacing"), acoustic.grid_spacing,
                                f"must be ≥ {min_dx:.3g} m with acoustic.method = \"field\": one DEM step is "
                                f"{step:.3g} s of contact time and k-Wave needs c dt / dx ≤ 1")

        particles = Particles(
            material=pmat,
            diameter=diameter,
            radius=diameter / 2.0,
            count=count,
            total_mass=total_mass,
            packing=packing_path,
            solid_fraction=solid_fraction,
        )
        container = Container(
            material=wmat,
            inner_diameter=inner_diameter,
            inner_radius=inner_radius,
            inner_height=inner_height,
            wall_thickness=wall,
            lid=lid,
            mass=mass,
            inner_volume=inner_volume,
        )
        drive = Drive(
            frequency=frequency,
            omega=omega,
            gamma=gamma,
            amplitude=amplitude,
            transient_periods=transient,
            analysis_periods=analysis,
            period=period,
            transient_range=transient_range,
            analysis_range=analysis_range,
        )
        dem = DemSettings(
            time_step=time_step,
            time_step_fraction=fraction,
            rayleigh_time=t_r,
            stiffness_scale=stiffness_scale,
            skin=skin,
            skin_length=skin * diameter,
            restitution_mapping=mapping,
            record_rate=record_rate,
            gravity=gravity,
            device=device,
            threads=threads,
            settle_time=settle_time,
            settle_tolerance=settle_tolerance,
            ke_phases=ke_phases,
            compaction=compaction[0],
            compaction_taps=compaction[1],
            compaction_gamma=compaction[2],
        )
        case = Case(
            name=name,
            seed=seed,
            physics=physics,
            fidelity=fidelity,
            source=self.source,
            particles=particles,
            container=container,
            drive=drive,
            materials=materials,
            interactions=interactions,
            dem=dem,
            thermal=ThermalSettings(duration=t_duration, ambient_temperature=t_ambient, time_step=t_step,
                                    element_size=ttab.get("element_size"), **self._heat_boundary(ttab, t_ambient)),
            acoustic=acoustic,
            convergence=convergence,
            auto_fidelity=self.auto.record() if fidelity == "auto" else None,
            air=air,
            warnings=tuple(self.warnings),
            base_dir=self.base_dir,
            raw=self.data,
        )
        size_key = ptab.key("packing" if has_packing else "count" if ptab.has("count") else "total_mass")
        self._check_memory(case, {
            "particles": (size_key, ptab.data.get(size_key[-1]), "use fewer particles"),
            "neighbour grid": (ctab.key("inner_diameter"), inner_diameter, "use a smaller container or larger balls"),
            "records": (dtab.key("analysis_periods") if analysis != "auto" else ("convergence", "max_analysis_periods"),
                        analysis if analysis != "auto" else convergence.max_analysis_periods,
                        "use fewer periods or a lower dem.record_rate"),
            "sound": (atab.key("segment"), acoustic.segment, "use a shorter segment or a lower acoustic.f_max"),
            "sound narrow band": (dtab.key("analysis_periods") if analysis != "auto" else ("convergence", "max_analysis_periods"),
                                  analysis if analysis != "auto" else convergence.max_analysis_periods,
                                  "use fewer periods or a lower acoustic.f_max"),
            "sound field": (atab.key("grid_spacing"), acoustic.grid_spacing, "use a coarser grid")})
        return self._with_cost_warning(case)

    @staticmethod
    def _check_memory(case: Case, keys):
        """Refuse a run whose estimated memory exceeds the cap, naming the key of its largest part."""
        mem = case.memory_estimate()
        if mem["total"] <= mem["cap"]:
            return
        part, size = max(mem["parts"].items(), key=lambda kv: kv[1])
        key, value, advice = keys[part]
        gib = 2.0**30
        raise CaseError(key, value,
                        f"the run would need ≈ {mem['total'] / gib:.3g} GiB ({part}: {size / gib:.3g} GiB), above "
                        f"the {mem['cap'] / gib:g} GiB cap (coupling.case.resolve.MEMORY_CAP_BYTES): {advice}")

    def _with_cost_warning(self, case: Case) -> Case:
        cost = case.cost_estimate()
        seconds = cost["estimated_seconds_shaken"]
        if not seconds > COST_WARNING_SECONDS:
            return case
        self.warnings.append(
            f"the DEM alone is estimated at {_long_duration(seconds)} (a shaken bed) to "
            f"{_long_duration(cost['estimated_seconds'])} (a dense one) on one core: {cost['particle_steps']:.3g} "
            "particle-steps; fewer particles, periods or a coarser fidelity would shorten it")
        return replace(case, warnings=tuple(self.warnings))

    # ---------------------------------------------------------------------------------
    def _air(self, lid: bool, t_ambient: float) -> AirSettings:
        tab = self.section("air")
        room = CaseAir(t_ambient).thermal  # the case's one air (coupling.case.materials)
        air = AirSettings(drag=tab.get("drag"), density=tab.get("density", room.density),
                          viscosity=tab.get("viscosity", room.viscosity))
        if air.drag != "off" and not lid:
            self.warnings.append("air.drag with container.lid = false: the drag takes the air to move with the "
                                 "container, which holds in a closed cup (docs/physics.md §3b)")
        return air

    # ---------------------------------------------------------------------------------
    def _convergence(self) -> Convergence:
        tab = self.section("convergence")
        return Convergence(tolerance=tab.get("tolerance"), max_transient_periods=tab.get("max_transient_periods"),
                           max_analysis_periods=tab.get("max_analysis_periods"),
                           stored_tolerance=tab.get("stored_tolerance"), drift_tolerance=tab.get("drift_tolerance"))

    # ---------------------------------------------------------------------------------
    def _case(self):
        tab = self.section("case")
        name = tab.get("name")
        if name is MISSING:
            if self.source is None:
                raise CaseError(tab.key("name"), MISSING, f"required ({KEYS['case']['name'].what})")
            name = self.source.stem
            if not is_safe_name(name):
                raise CaseError(tab.key("name"), name,
                                "defaulted from the file name, which is not a safe directory name "
                                "(letters, digits, _ - .): set case.name")
        elif not is_safe_name(name):
            raise CaseError(tab.key("name"), name,
                            "must be a safe directory name: 1–100 letters, digits, _ - . (not . or ..)")
        seed = tab.get("seed")
        physics_list = tab.get("physics")
        for item in physics_list:
            if not isinstance(item, str) or item not in PHYSICS_CHOICES:
                raise CaseError(tab.key("physics"), physics_list,
                                f"unknown physics {format_value(item)}; choose from "
                                + ", ".join(f'"{c}"' for c in PHYSICS_CHOICES))
        if len(set(physics_list)) != len(physics_list):
            raise CaseError(tab.key("physics"), physics_list, "lists a physics twice")
        if "dem" not in physics_list:
            raise CaseError(tab.key("physics"), physics_list, 'must include "dem" (heat and sound are driven by the DEM)')
        physics = tuple(p for p in PHYSICS_CHOICES if p in physics_list)
        fidelity = tab.get("fidelity")
        return name, seed, physics, fidelity

    def _materials(self) -> dict[str, Material]:
        materials = dict(BUILTIN_MATERIALS)
        table = self.data.get("materials", MISSING)
        if table is MISSING:
            return materials
        if not isinstance(table, Mapping):
            raise CaseError(("materials",), table, "must be a table of [materials.NAME] tables")
        for name, spec in table.items():
            path = ("materials", name)
            if not isinstance(name, str) or not is_safe_name(name):
                raise CaseError(path, spec, "material names must be letters, digits, _ - . (no '/')")
            tab = Table(spec, path, KEYS["materials"])
            base = BUILTIN_MATERIALS.get(name)
            new = base is None
            values = {
                "density": tab.get("density", required=new),
                "youngs_modulus": tab.get("youngs_modulus", required=new),
                "poisson_ratio": tab.get("poisson_ratio", required=new),
                "thermal_conductivity": tab.get("thermal_conductivity"),
                "heat_capacity": tab.get("heat_capacity"),
                "emissivity": tab.get("emissivity"),
            }
            merged = {}
            for k, v in values.items():
                if v is MISSING:
                    v = getattr(base, k) if base is not None else None
                merged[k] = v
            assert all(merged[k] is not None for k in MECHANICAL_FIELDS)
            materials[name] = Material(name=name, **merged)
        return materials

    def _interactions(self, materials) -> dict[tuple[str, str], Interaction]:
        out: dict[tuple[str, str], Interaction] = {}
        given_as: dict[tuple[str, str], str] = {}
        table = self.data.get("interactions", MISSING)
        if table is MISSING:
            return out
        if not isinstance(table, Mapping):
            raise CaseError(("interactions",), table, 'must be a table of [interactions."a/b"] tables')
        known = ", ".join(sorted(materials))
        for pair_key, spec in table.items():
            path = ("interactions", pair_key)
            parts = pair_key.split("/") if isinstance(pair_key, str) else []
            if len(parts) != 2 or not all(p.strip() for p in parts):
                raise CaseError(path, spec, 'interaction keys must be "a/b" material pairs, e.g. "steel_304/pmma"')
            a, b = (p.strip() for p in parts)
            for m in (a, b):
                if m not in materials:
                    raise CaseError(path, spec, f"unknown material {m!r} in the pair; known materials: {known}")
            ab = pair(a, b)
            if ab in out:
                raise CaseError(path, spec, f"the pair is given twice (also as {given_as[ab]!r})")
            tab = Table(spec, path, KEYS["interactions"])
            out[ab] = Interaction(
                restitution=tab.get("restitution"),
                sliding_friction=tab.get("sliding_friction"),
                rolling_friction=tab.get("rolling_friction"),
            )
            given_as[ab] = pair_key
        assert set(INTERACTION_FIELDS) == set(KEYS["interactions"])
        return out

    def _known_material(self, path, name, materials):
        if name not in materials:
            raise CaseError(path, name, "unknown material; known materials (built-in or [materials.NAME]): "
                            + ", ".join(sorted(materials)))

    def _heat_boundary(self, ttab, t_ambient: float) -> dict:
        """The cup's outer faces: thermal.boundary for all, each face's own key over it; the
        shaker's contact conductance (required with bottom = "shaker") and table temperature."""
        every = ttab.get("boundary")
        faces = {f: ttab.get(f, every) for f in ("bottom", "side", "top")}
        shaker = faces["bottom"] == "shaker"
        h_c = ttab.get("contact_conductance", required=shaker)
        t_table = ttab.get("shaker_temperature", t_ambient)
        if not shaker:
            for k in ("contact_conductance", "shaker_temperature"):
                if ttab.has(k):
                    self.warnings.append(f'thermal.{k} is unused: it applies with thermal.bottom = "shaker"')
            h_c = t_table = None
        return {**faces, "contact_conductance": h_c, "shaker_temperature": t_table}

    def _require_thermal(self, material: Material, names):
        for k in names:
            if getattr(material, k) is None:
                raise CaseError(("materials", material.name, k), MISSING,
                                f'required when physics includes "thermal" ({KEYS["materials"][k].what})')

    def _ke_phases(self, tab: Table) -> tuple[float, ...]:
        phases = tab.get("ke_phases")
        out = []
        for i, p in enumerate(phases):
            if isinstance(p, bool) or not isinstance(p, (int, float)) or not (0 <= p < 1):
                raise CaseError(tab.key("ke_phases"), phases,
                                f"item {i} = {format_value(p)}: each phase must be a number in [0, 1) "
                                "(fraction of a drive period)")
            out.append(float(p))
        if len(set(out)) != len(out):
            raise CaseError(tab.key("ke_phases"), phases, "phases must be distinct")
        return tuple(out)

    def _band_edges(self, tab: Table) -> tuple[float, ...]:
        edges = tab.get("band_edges")
        out = []
        for i, e in enumerate(edges):
            if isinstance(e, bool) or not isinstance(e, (int, float)):
                raise CaseError(tab.key("band_edges"), edges, f"item {i} = {format_value(e)} is not a number (Hz)")
            try:
                x = float(e)
            except OverflowError:
                x = math.inf
            if not (math.isfinite(x) and x > 0):
                raise CaseError(tab.key("band_edges"), edges, f"item {i} = {format_value(e)}: edges must be finite and > 0 Hz")
            out.append(x)
        if not out:
            raise CaseError(tab.key("band_edges"), edges, "must list at least one band edge (Hz)")
        if any(b <= a for a, b in zip(out, out[1:])):
            raise CaseError(tab.key("band_edges"), edges, "must be strictly increasing (Hz)")
        return tuple(out)

    def _container_mass(self, ctab, given, wm, inner_radius, inner_height, wall, lid) -> float:
        if given is not MISSING:
            return given

        def from_geometry(rho):
            r_out = inner_radius + wall
            wall_volume = math.pi * (r_out * r_out - inner_radius * inner_radius) * inner_height
            disc_volume = math.pi * r_out * r_out * wall
            return rho * (wall_volume + disc_volume * (2 if lid else 1))

        mass = _derived("container mass", from_geometry,
                        [(("materials", wm.name, "density"), wm.density, TYPICAL["density"])])
        if mass > MAX_CONTAINER_MASS:
            raise CaseError(("materials", wm.name, "density"), wm.density,
                            f"makes the container {mass:.3g} kg (from its geometry), above the {MAX_CONTAINER_MASS:g} kg "
                            "bound of container.mass: give container.mass, or a physical density")
        return mass

    @staticmethod
    def _gamma_of(dtab, amplitude, omega, gravity) -> float:
        """Γ of a drive given by its stroke; the stroke's peak acceleration is bounded like Γ."""
        peak = amplitude * omega * omega
        limit = MAX_GAMMA * (gravity if gravity > 0 else DEFAULT_GRAVITY)
        if not peak <= limit:
            if gravity > 0:
                what, bound = f"Γ = A ω²/g = {peak / gravity:.3g}", f"Γ ≤ {MAX_GAMMA:g}"
            else:
                what, bound = f"A ω² = {peak:.3g} m/s²", f"Γ ≤ {MAX_GAMMA:g} in g = {DEFAULT_GRAVITY:g} m/s²"
            raise CaseError(dtab.key("amplitude"), amplitude,
                            f"gives {what}: must be ≤ {limit / (omega * omega):.3g} m at f = "
                            f"{omega / (2 * math.pi):g} Hz ({bound})")
        return peak / gravity if gravity > 0 else math.inf

    def _check_record_rate(self, dtab, demtab, frequency, record_rate, time_step, t_r) -> float:
        """Refuse a record rate that does not resolve the drive, or whose whole number of steps per
        record interval lengthens the run's step beyond the hard bound; returns that step."""
        given = demtab.has("record_rate")
        low, high = MIN_SAMPLES_PER_PERIOD * frequency, 1.0 / time_step
        if given and not low <= record_rate <= high:
            raise CaseError(demtab.key("record_rate"), record_rate,
                            f"must be in [{low:.6g}, {high:.6g}] Hz: ≥ {MIN_SAMPLES_PER_PERIOD} samples per drive "
                            f"period (f = {frequency:g} Hz) and ≤ one per DEM step (dt = {time_step:.3g} s)")
        if not given and record_rate > high:
            raise CaseError(dtab.key("frequency"), frequency,
                            f"must be ≤ {high / RECORD_SAMPLES_PER_PERIOD:.4g} Hz with the default dem.record_rate = "
                            f"{RECORD_SAMPLES_PER_PERIOD} f (≤ 1/dt); up to {high / MIN_STEPS_PER_DRIVE_PERIOD:.4g} Hz "
                            f"with dem.record_rate in [{MIN_SAMPLES_PER_PERIOD} f, 1/dt]")
        step, samples, every = run_time_step(frequency, record_rate, time_step)
        key, value = (demtab.key("record_rate"), record_rate) if given else (dtab.key("frequency"), frequency)
        limit = (1.0 + MAX_STEP_ROUNDING) * MAX_TIME_STEP_FRACTION
        if samples * every < MIN_STEPS_PER_DRIVE_PERIOD or step > limit * t_r:
            better = workable_record_rate(frequency, time_step, limit * t_r)
            hint = (f"try dem.record_rate = {better:.6g} Hz" if better is not None
                    else "lower drive.frequency or the time step")
            raise CaseError(key, value,
                            f"the run's dt, fitted to {samples} records per period of {every} whole step(s), is "
                            f"{step / t_r:.3g} t_R ({samples * every} steps per period); allowed: ≤ {limit:g} t_R, "
                            f"≥ {MIN_STEPS_PER_DRIVE_PERIOD} steps; {hint}")
        if step > (1.0 + MAX_STEP_ROUNDING) * time_step:
            self.warnings.append(
                f"dem.record_rate = {record_rate:.6g} Hz spans {every} DEM step(s) per record, so the run's step is "
                f"{step:.3g} s = {step / t_r:.3g} t_R, {100 * (step / time_step - 1):.2g} % longer than asked: "
                f"a record rate of 1/(20 dt) or less keeps it within {100 * MAX_STEP_ROUNDING:g} %")
        return step

    @staticmethod
    def _f_max(tab: Table, band_edges) -> float:
        # a band above the records' top frequency has no energy to sum: its levels are undefined
        if tab.has("f_max"):
            return tab.get("f_max", gt=band_edges[-1], le=1e6)
        f_max = KEYS["acoustic"]["f_max"].default
        if band_edges[-1] >= f_max:
            raise CaseError(tab.key("band_edges"), list(band_edges),
                            f"edges must be < acoustic.f_max = {f_max:g} Hz (the top the records resolve; "
                            "acoustic.f_max may be raised to 1e6 Hz)")
        return f_max

    @staticmethod
    def _check_fits(key, diameter, inner_diameter, inner_height):
        for limit, limit_name in ((inner_diameter, "container.inner_diameter"), (inner_height, "container.inner_height")):
            if not diameter < limit:
                raise CaseError(key, diameter,
                                f"must be < {limit_name} = {limit:g} m (the particles must fit in the container)")

    def _check_packing_inside(self, packing, shown, key, inner_radius, inner_height):
        import numpy as np

        x, y, z = packing.positions.T
        r = packing.radius
        tol = PACKING_WALL_TOLERANCE * r
        out = (np.hypot(x, y) + r > inner_radius + tol) | (z - r < -tol) | (z + r > inner_height + tol)
        if out.any():
            k = int(np.argmax(out))  # the first such line, as a reader of the file meets it
            raise CaseError(key, shown,
                            f"line {packing.lines[k]}: particle at x, y, z = {x[k]:g}, {y[k]:g}, {z[k]:g} m with "
                            f"radius {r[k]:g} m lies outside the container (inner radius {inner_radius:g} m, height "
                            f"{inner_height:g} m; axis at x = y = 0, bottom at z = 0)")


def is_safe_name(name: str) -> bool:
    return bool(_SAFE_NAME.match(name)) and name not in (".", "..") and len(name) <= 100

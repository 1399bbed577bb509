"""The case-file schema: one :class:`Key` per key, and the per-key checks it drives.

:data:`KEYS` maps each section to its keys, in the order error messages list them. A key
states its type (``float``, ``int``, ``periods``: an integer or ``"auto"`` (drive periods, and
``dem.threads``), ``bool``, ``str``,
``choice``, ``list``), its default,
its range or choices, its unit and a one-line doc. :class:`Table` reads one TOML table
against those keys: it refuses unknown keys, and ``Table.get`` checks a value's type and range
and supplies the default, raising a :class:`~coupling.case.errors.CaseError` whose text names
what is allowed (``must be a number > 0 (particle diameter, m)``).

What one key cannot say stays code in :mod:`coupling.case.resolve`: either/or pairs, ranges
that depend on another key (``acoustic.f_max`` above the top band edge, ``dem.record_rate`` in
[3 f, 1/dt]), list items, the device pattern and every derived bound. Their ranges there read
the constants below. A default that is not a constant (the fidelity preset's, 50 f) is the
resolver's, and ``default_text`` says which it is. bench/case_reference.py writes
docs/cases.md from this table.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from coupling.case.errors import MISSING, CaseError, format_key
from coupling.case.materials import DEFAULT_INTERACTION

__all__ = ["Key", "KEYS", "SECTIONS", "Table", "PHYSICS_CHOICES", "FIDELITY_CHOICES", "RESTITUTION_MAPPINGS",
           "ACOUSTIC_METHODS", "WALL_MODELS", "WALL_FIELDS", "WALL_SUPPORTS", "MEASUREMENT_SURFACES", "FACE_BOUNDARIES", "BOTTOM_BOUNDARIES", "range_text",
           "check_number"]

PHYSICS_CHOICES = ("dem", "thermal", "acoustic")
FIDELITY_CHOICES = ("fast", "standard", "reference", "auto")
# "auto" (coupling.case.auto_fidelity): knobs chosen per scene for a predicted input-power error
DEFAULT_TARGET_ERROR = 0.02
RESTITUTION_MAPPINGS = ("edem", "calibrated")
ACOUSTIC_METHODS = ("analytic", "field")
WALL_MODELS = ("plate", "infinite_plate", "modal")
WALL_FIELDS = ("off", "calibrate")  # acoustic.wall_field: k-Wave calibration of the modal wall path
# acoustic.measurement_surface: ISO 3744 hemisphere over the table plane, or the free-field sphere
# (acoustic.levels.SURFACES; tests/coupling/test_sound_field.py checks the copy)
MEASUREMENT_SURFACES = ("hemisphere", "sphere")
# acoustic.wall_support: the cup's outer bottom face bolted to a rigid shaker table, or free
# (acoustic.cup_modes.SUPPORTS; tests/coupling/test_modal_case.py checks the copy)
WALL_SUPPORTS = ("clamped", "free")
DEFAULT_MODAL_F_MAX = 20e3          # Hz: the audible band (issue 17)
# outer faces of the cup: "room" natural convection + radiation, "insulated" no heat,
# "shaker" (bottom only) conduction through thermal.contact_conductance to the shaker table
FACE_BOUNDARIES = ("room", "insulated")
BOTTOM_BOUNDARIES = FACE_BOUNDARIES + ("shaker",)

DEFAULT_GRAVITY = 9.79              # m/s² (paper)
DEFAULT_WALL_THICKNESS = 5.0e-3     # m (paper does not give it; docs/physics.md §1)
MIN_DRIVE_FREQUENCY = 0.1           # Hz
MAX_SEED = 2**31 - 1                 # fits Warp's 32-bit RNG seed
MAX_COUNT = 2**31 - 1                # particle indices are 32-bit in the Warp kernels
MAX_PERIODS = 10**6
# Every input that sizes the run has a finite upper bound, so that nothing check accepts
# overflows, exhausts memory or runs without end.
# Containers of particle dampers are centimetres to decimetres; at 1 m a bed of 2 mm balls
# already needs a neighbour grid of 1e8 cells (a 10 m cup asked for 1.65 GB of it).
MAX_CONTAINER_SIZE = 1.0            # m, inner diameter and inner height
MAX_WALL_THICKNESS = 0.1            # m
MAX_CONTAINER_MASS = 1.0e4          # kg: a 1 m steel cup with 0.1 m walls weighs 4.5 t
# Electrodynamic shakers reach about 100 g; the paper spans Γ 0.8-6, the stability tests 10.
MAX_GAMMA = 100.0
# Ten times Earth's gravity, beyond any planet's surface (Jupiter's 24.8 m/s²). The settle's
# softened contacts let a 3-layer bed of 2 mm balls through the floor at 1e4 m/s² on the fast
# preset, which the DEM then (rightly for the settle, wrongly for the case) blames on the step.
MAX_GRAVITY = 100.0                 # m/s²
MAX_SETTLE_TIME = 60.0              # s: 200x the default; a bed that is not still by then never is
# Bed compaction (dem.packing, "Compaction"): the taps fall geometrically to Γ 0.4
# (dem.packing.COMPACTION_FINAL_GAMMA; tests/dem/test_compaction.py checks the copy), so the first
# may not be below it; 10 000 taps of 20 ms are 200 s of shaking, beyond any preparation.
COMPACTION_CHOICES = ("none", "taps")
MIN_COMPACTION_GAMMA = 0.4
MAX_COMPACTION_GAMMA = 10.0
MAX_COMPACTION_TAPS = 10_000
# Heat: a month of shaking in at most a million implicit steps (the default is 720 steps).
MAX_THERMAL_DURATION = 30 * 86400.0  # s
# PMMA's glass transition is 378 K: above 400 K the built-in cup would be soft.
MAX_AMBIENT_TEMPERATURE = 400.0     # K
# Contact conductances of dry to greased metal joints are 1e2-1e5 W/(m² K); at 1e6 a 5 mm PMMA
# bottom (t/k = 0.026 m² K/W) already sees the table as an ideal heat sink.
MAX_CONTACT_CONDUCTANCE = 1.0e6     # W/(m² K)
# DEM time-step bound in Rayleigh times t_R (docs/stability.md; coupling.case.resolve says why)
MAX_TIME_STEP_FRACTION = 1.0
DEFAULT_F_MAX = 150e3               # Hz
# "auto" periods. The thresholds are coupling.analysis.steady's (measured there; case, the
# lowest layer, cannot import it, so tests/coupling/test_steady.py checks the copies agree).
# The caps: the 60-ball beds measured there were steady after 13-21 periods at Γ 2-6, while at
# Γ 1 one still compacted after 300, which more shaking does not cure (a compaction step does);
# 200 analysis periods bring a per-block scatter of 14 % to ±2 %.
DEFAULT_CONVERGENCE_TOLERANCE = 0.02
DEFAULT_STORED_TOLERANCE = 0.05
DEFAULT_DRIFT_TOLERANCE = 0.02
DEFAULT_MAX_TRANSIENT = 200
DEFAULT_MAX_ANALYSIS = 200
MIN_AUTO_TRANSIENT = 33   # 1 + 2 x 4 blocks of the longest response period (4 T)
MIN_AUTO_ANALYSIS = 32    # 8 blocks of 4 T
# The interstitial air's drag (dem/air.py; its laws are dem.air.DRAG_LAWS, which
# tests/coupling/test_air_case.py checks this copy against). Density and viscosity default to
# the case's air (coupling.case.materials.case_air: dry air at thermal.ambient_temperature, 1 atm;
# 1.2041 kg/m³ and 1.813e-5 Pa s at 293.15 K). The model leaves out buoyancy and the air's
# inertia, so it holds for gases (ρ_gas ≪ ρ_ball): the bounds are those of a gas (air at 40 bar
# is 48 kg/m³; gas viscosities are 1e-5 to 5e-5 Pa s).
AIR_DRAG_LAWS = ("off", "di_felice", "ergun")
MAX_AIR_DENSITY = 50.0              # kg/m³
MAX_AIR_VISCOSITY = 1.0e-4          # Pa s


@dataclass(frozen=True)
class Key:
    """One case-file key: what it holds and what it allows."""

    section: str
    name: str
    type: str                   # float | int | periods (int or "auto") | bool | str | choice | list
    doc: str                    # one line, as error messages quote it (with the unit)
    unit: str = ""
    default: object = MISSING   # MISSING: required, optional or found by the resolver
    default_text: str = ""      # a default that is not a constant: where it comes from
    required: bool = False
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple = ()

    @property
    def what(self) -> str:
        """The text error messages quote: the doc, then the unit."""
        return f"{self.doc}, {self.unit}" if self.unit else self.doc

    @property
    def bounds(self) -> dict:
        return {k: v for k, v in (("gt", self.gt), ("ge", self.ge), ("lt", self.lt), ("le", self.le))
                if v is not None}


SECTIONS = {
    "case": "case identity and physics selection",
    "fidelity": 'what case.fidelity = "auto" aims for (coupling.case.auto_fidelity, docs/fidelity_auto.md)',
    "particles": "the granular bed",
    "container": "the cylindrical container",
    "drive": "the sinusoidal excitation",
    "materials": "material overrides and new materials",
    "interactions": "contact coefficients per material pair",
    "dem": "DEM numerical settings",
    "thermal": "heat model settings",
    "acoustic": "sound model settings",
    "air": "drag of the interstitial air on the balls (the air moves with the container)",
    "convergence": "when \"auto\" drive periods stop (coupling.analysis.steady)",
}

_PRESET = "the fidelity preset's"
_DI = DEFAULT_INTERACTION

_TABLE = (
    Key("case", "name", "str", "output directory name: letters, digits, _ - .", default_text="the case file's stem"),
    Key("case", "seed", "int", "random seed, integer", default=0, ge=0, le=MAX_SEED),
    Key("case", "physics", "list", 'list, any subset of "dem", "thermal", "acoustic" that includes "dem"',
        default=("dem",), choices=PHYSICS_CHOICES),
    Key("case", "fidelity", "choice", "fast | standard | reference | auto (chosen per scene: docs/fidelity_auto.md)",
        default="standard", choices=FIDELITY_CHOICES),
    Key("fidelity", "target_error", "float", 'predicted relative error of the input power that case.fidelity = "auto" '
        "may not exceed", default=DEFAULT_TARGET_ERROR, gt=0, lt=1),

    Key("particles", "material", "str", "particle material name", required=True),
    Key("particles", "diameter", "float", "particle diameter", "m", gt=0,
        default_text="required; with a packing, the file's mean diameter"),
    Key("particles", "count", "int", "number of particles", ge=1, le=MAX_COUNT,
        default_text="exactly one of count or total_mass (none with a packing)"),
    Key("particles", "total_mass", "float", "total particle mass", "kg", gt=0,
        default_text="exactly one of count or total_mass (none with a packing)"),
    Key("particles", "packing", "str", "CSV file of initial positions (columns x, y, z, radius in m)"),

    Key("container", "material", "str", "container wall material name", required=True),
    Key("container", "inner_diameter", "float", "inner diameter", "m", required=True, gt=0, le=MAX_CONTAINER_SIZE),
    Key("container", "inner_height", "float", "inner height", "m", required=True, gt=0, le=MAX_CONTAINER_SIZE),
    Key("container", "wall_thickness", "float", "wall, bottom and lid thickness", "m",
        default=DEFAULT_WALL_THICKNESS, gt=0, le=MAX_WALL_THICKNESS),
    Key("container", "lid", "bool", "whether the container is closed by a lid", default=True),
    Key("container", "mass", "float", "rigid-body container mass for the virtual impedance head", "kg",
        gt=0, le=MAX_CONTAINER_MASS, default_text="the wall material's density times the wall volume"),

    Key("drive", "frequency", "float", "drive frequency f", "Hz", required=True, ge=MIN_DRIVE_FREQUENCY),
    Key("drive", "gamma", "float", "reduced acceleration A ω²/g", gt=0, le=MAX_GAMMA,
        default_text="exactly one of gamma or amplitude"),
    Key("drive", "amplitude", "float", "displacement amplitude A", "m", gt=0,
        default_text="exactly one of gamma or amplitude"),
    Key("drive", "transient_periods", "periods", 'drive periods discarded before the analysis window, or "auto": '
        'until the bed is steady (coupling.analysis.steady)', required=True, ge=0, le=MAX_PERIODS),
    Key("drive", "analysis_periods", "periods", 'drive periods in the analysis window, or "auto": until the 95 % '
        'interval of the input power is within convergence.tolerance', required=True, ge=1, le=MAX_PERIODS),

    Key("materials", "density", "float", "density", "kg/m³", gt=0, default_text="built-in value; required for a new material"),
    Key("materials", "youngs_modulus", "float", "Young's modulus", "Pa", gt=0,
        default_text="built-in value; required for a new material"),
    Key("materials", "poisson_ratio", "float", "Poisson's ratio; 0 ≤ ν < 0.5", ge=0, lt=0.5,
        default_text="built-in value; required for a new material"),
    Key("materials", "thermal_conductivity", "float", "thermal conductivity", "W/(m K)", gt=0,
        default_text="built-in value; required with thermal"),
    Key("materials", "heat_capacity", "float", "specific heat capacity", "J/(kg K)", gt=0,
        default_text="built-in value; required with thermal"),
    Key("materials", "emissivity", "float", "total emissivity, 0..1", ge=0, le=1,
        default_text="built-in value; required with thermal (wall material)"),

    Key("interactions", "restitution", "float", "coefficient of restitution e", default=_DI.restitution, gt=0, lt=1),
    Key("interactions", "sliding_friction", "float", "sliding friction coefficient μs", default=_DI.sliding_friction,
        ge=0),
    Key("interactions", "rolling_friction", "float", "rolling friction coefficient μr", default=_DI.rolling_friction,
        ge=0),

    Key("dem", "time_step", "float", "DEM time step", "s", gt=0,
        default_text="time_step_fraction × the Rayleigh time (not both)"),
    Key("dem", "time_step_fraction", "float", "time step as a fraction of the Rayleigh time", gt=0,
        le=MAX_TIME_STEP_FRACTION, default_text=_PRESET),
    Key("dem", "stiffness_scale", "float", "stiffness softening factor E_sim/E", gt=0, le=100, default_text=_PRESET),
    Key("dem", "skin", "float", "neighbour-list skin as a fraction of the particle diameter", gt=0, le=1,
        default_text=_PRESET),
    Key("dem", "restitution_mapping", "choice", "edem | calibrated", default="calibrated", choices=RESTITUTION_MAPPINGS),
    Key("dem", "record_rate", "float", "time-series sampling rate", "Hz", gt=0,
        default_text="50 f; in [3 f, 1/dt]"),
    Key("dem", "gravity", "float", "gravitational acceleration g", "m/s²", default=DEFAULT_GRAVITY, ge=0,
        le=MAX_GRAVITY),
    Key("dem", "device", "str", 'Warp device: "cpu", "cuda" or "cuda:N"', default="cpu"),
    Key("dem", "threads", "periods", 'CPU threads of the DEM, or "auto": the cores this process may use '
        '(GRAINDAMP_THREADS where set; one per worker in a sweep). Any count gives the same bits', default="auto",
        ge=1, le=64),
    Key("dem", "settle_time", "float", "settling time before the drive starts", "s", default=0.3, gt=0,
        le=MAX_SETTLE_TIME),
    Key("dem", "settle_tolerance", "float", "kinetic energy per particle over m g d at which the bed counts as settled",
        default=1e-5, gt=0),
    Key("dem", "compaction", "choice", "none | taps (annealed taps after settling, then a second settle)",
        default="none", choices=COMPACTION_CHOICES),
    Key("dem", "compaction_taps", "int", "number of compaction taps (one 50 Hz sine cycle each), integer",
        default=30, ge=1, le=MAX_COMPACTION_TAPS),
    Key("dem", "compaction_gamma", "float", "Γ of the first compaction tap (the last is 0.4)", default=3.0,
        ge=MIN_COMPACTION_GAMMA, le=MAX_COMPACTION_GAMMA),
    Key("dem", "ke_phases", "list", "drive phases in [0, 1) for kinetic-energy-vs-height snapshots", default=(0.5,)),

    Key("thermal", "duration", "float", "simulated shaking time", "s", default=7200.0, gt=0, le=MAX_THERMAL_DURATION),
    Key("thermal", "ambient_temperature", "float", "room temperature", "K", default=293.15, gt=0,
        le=MAX_AMBIENT_TEMPERATURE),
    Key("thermal", "time_step", "float", "heat-model time step", "s", default=10.0, gt=0,
        default_text="≤ duration, at most 1e6 steps"),
    Key("thermal", "element_size", "float", "container FEM element size", "m", default=2.0e-3, ge=2.5e-4, le=2.0e-2),
    Key("thermal", "boundary", "choice",
        "outer faces: room (natural convection + radiation) | insulated; thermal.bottom, .side, .top override it",
        choices=FACE_BOUNDARIES, default="room"),
    Key("thermal", "bottom", "choice",
        "outer bottom: room | insulated | shaker (conduction through thermal.contact_conductance to the table)",
        choices=BOTTOM_BOUNDARIES, default_text="thermal.boundary"),
    Key("thermal", "side", "choice", "outer side wall: room | insulated", choices=FACE_BOUNDARIES,
        default_text="thermal.boundary"),
    Key("thermal", "top", "choice", "lid top (the wall's rim without a lid): room | insulated",
        choices=FACE_BOUNDARIES, default_text="thermal.boundary"),
    Key("thermal", "contact_conductance", "float", "contact conductance h_c between the cup's bottom and the shaker table",
        "W/(m² K)", gt=0, le=MAX_CONTACT_CONDUCTANCE, default_text='required with thermal.bottom = "shaker"'),
    Key("thermal", "shaker_temperature", "float", "shaker table temperature", "K", gt=0, le=MAX_AMBIENT_TEMPERATURE,
        default_text="thermal.ambient_temperature"),

    Key("acoustic", "band_edges", "list", "band edges, Hz, strictly increasing", default=(20.0, 20.0e3, 50.0e3)),
    Key("acoustic", "method", "choice",
        "analytic (incoherent sum, no field solve) | field (k-Wave windows calibrate the analytic sum)",
        choices=ACOUSTIC_METHODS, default_text=_PRESET),
    Key("acoustic", "f_max", "float", "highest frequency resolved by the source records", "Hz", le=1e6,
        default=DEFAULT_F_MAX, default_text="must lie above the top band edge"),
    Key("acoustic", "segment", "float", "length of the spectral segments the source records are cut into", "s",
        default=1e-3, ge=1e-4, le=0.1),
    Key("acoustic", "grid_spacing", "float", "k-Wave grid spacing", "m", ge=2.5e-4, le=1e-2, default_text=_PRESET),
    Key("acoustic", "pml_size", "int", "k-Wave absorbing layer, cells", ge=4, le=32, default_text=_PRESET),
    Key("acoustic", "field_window", "float", "length of each k-Wave window", "s", default=0.5e-3, ge=5e-5, le=0.1),
    Key("acoustic", "field_windows", "int", "number of k-Wave windows, spread over one drive period", ge=1, le=64,
        default_text=_PRESET),
    Key("acoustic", "wall_patch", "float", "edge of the wall patches the particle-wall forces are summed over", "m",
        default=5e-3, ge=1e-3, le=0.1),
    Key("acoustic", "wall_loss_factor", "float", "loss factor of the container wall's bending vibration",
        default=0.03, gt=0, le=1),
    Key("acoustic", "wall_model", "choice",
        "plate (finite plate: drive point + reverberant field) | infinite_plate (no reflections) | "
        "modal (the cup's modes below acoustic.modal_f_max; Rayleigh integral of lid, plate radiation efficiency of side)",
        default="modal", choices=WALL_MODELS,
        default_text="modal where the sound stage runs and the cup fits the modal model (acoustic.modal_f_max "
        "resolved by the section mesh, at most 1000 modes; `graindamp check` says which and why), else plate; "
        "docs/fidelity_wall.md measures the others against it"),
    Key("acoustic", "measurement_surface", "choice",
        "ISO 3744 surface of the field method's microphone levels: hemisphere (1 m, the 10 key positions over "
        "the rigid shaker-table plane through the cup's outer bottom face, each with its image; the standard's "
        "default) | sphere (free field, the 20 positions on 1 m about the container's centre)",
        default="hemisphere", choices=MEASUREMENT_SURFACES),
    Key("acoustic", "wall_field", "choice",
        "off | calibrate (k-Wave radiates the cup's modal velocity, once per cup, and scales the modal wall "
        "path by octave to 20 kHz; needs wall_model = modal and a lid)", default="off", choices=WALL_FIELDS),
    Key("acoustic", "wall_support", "choice", "the modal cup's support: clamped (outer bottom face bolted to a "
        "rigid shaker table) | free (no support; its rigid-body modes are left out)",
        default="clamped", choices=WALL_SUPPORTS),
    Key("acoustic", "modal_f_max", "float", "highest natural frequency of the cup's modes the modal wall model "
        "solves", "Hz", default=DEFAULT_MODAL_F_MAX, gt=0,
        default_text="20 kHz; the section mesh's edge is t/2, finer (t/m) where a higher limit needs 4 "
        "elements per half bending wavelength, at most t/4: the paper's 5 mm PMMA cup takes t/2 to 24.5 kHz, t/3 "
        "to 55 kHz (50 kHz: 987 modes, docs/cup_modes.md) and at most 98 kHz, and at most 1000 modes by the "
        "estimate"),

    Key("air", "drag", "choice", "off | di_felice | ergun (Ergun below voidage 0.8, Wen–Yu above)",
        default="off", choices=AIR_DRAG_LAWS),
    Key("air", "density", "float", "density of the interstitial gas", "kg/m³", gt=0, le=MAX_AIR_DENSITY,
        default_text="dry air at thermal.ambient_temperature, 1 atm (1.204 at 293.15 K)"),
    Key("air", "viscosity", "float", "dynamic viscosity of the interstitial gas", "Pa s", gt=0,
        le=MAX_AIR_VISCOSITY, default_text="dry air at thermal.ambient_temperature (Sutherland; 1.813e-5 at 293.15 K)"),

    Key("convergence", "tolerance", "float", '95 % half-width of the mean input power over its magnitude at which an '
        '"auto" analysis window stops', default=DEFAULT_CONVERGENCE_TOLERANCE, gt=0, lt=1),
    Key("convergence", "max_transient_periods", "int", 'most drive periods an "auto" transient runs before the run '
        'goes on, marked not steady', default=DEFAULT_MAX_TRANSIENT, ge=MIN_AUTO_TRANSIENT, le=MAX_PERIODS),
    Key("convergence", "max_analysis_periods", "int", 'most drive periods an "auto" analysis window runs before it '
        'ends, marked not converged', default=DEFAULT_MAX_ANALYSIS, ge=MIN_AUTO_ANALYSIS, le=MAX_PERIODS),
    Key("convergence", "stored_tolerance", "float", "|change of stored energy| / input work over the tested blocks "
        "below which a transient may end", default=DEFAULT_STORED_TOLERANCE, gt=0, lt=1),
    Key("convergence", "drift_tolerance", "float", "relative change of block-mean input power between the tested "
        "halves below which a transient may end", default=DEFAULT_DRIFT_TOLERANCE, gt=0, lt=1),
)

KEYS: dict[str, dict[str, Key]] = {s: {k.name: k for k in _TABLE if k.section == s} for s in SECTIONS}


# --------------------------------------------------------------------------------------
# Per-key checks
# --------------------------------------------------------------------------------------


def _num_text(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def range_text(gt=None, ge=None, lt=None, le=None) -> str:
    """``> 0``, ``≤ 1``, ``in (0, 1]``, or "" for no bound."""
    lo = (f"> {_num_text(gt)}" if gt is not None else f"≥ {_num_text(ge)}") if (gt is not None or ge is not None) else None
    hi = (f"< {_num_text(lt)}" if lt is not None else f"≤ {_num_text(le)}") if (lt is not None or le is not None) else None
    if lo and hi:
        a = "(" if gt is not None else "["
        b = ")" if lt is not None else "]"
        low = gt if gt is not None else ge
        high = lt if lt is not None else le
        return f"in {a}{_num_text(low)}, {_num_text(high)}{b}"
    return lo or hi or ""


def _in_range(x, gt=None, ge=None, lt=None, le=None) -> bool:
    return not (
        (gt is not None and not x > gt)
        or (ge is not None and not x >= ge)
        or (lt is not None and not x < lt)
        or (le is not None and not x <= le)
    )


def check_number(value, path, what: str, *, integer=False, **rng):
    """Return value as float (or int when integer=True), or raise CaseError."""
    rtext = range_text(**rng)
    kind = "an integer" if integer else "a number"
    suffix = f" ({what})" if what else ""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise CaseError(path, value, f"must be {kind}{' ' + rtext if rtext else ''}{suffix}")
    if integer:
        if not isinstance(value, int):
            raise CaseError(path, value, f"must be {kind}{' ' + rtext if rtext else ''}{suffix}")
        x = value
    else:
        try:
            x = float(value)
        except OverflowError:
            raise CaseError(path, value, f"must be a finite number{' ' + rtext if rtext else ''}{suffix}") from None
        if not math.isfinite(x):
            raise CaseError(path, value, f"must be a finite number{' ' + rtext if rtext else ''}{suffix}")
    if not _in_range(x, **rng):
        raise CaseError(path, value, f"must be {rtext}{suffix}")
    return x


class Table:
    """One TOML table read against its section's keys: unknown keys are refused, values checked."""

    def __init__(self, value, path: tuple, keys: Mapping[str, Key]):
        if value is MISSING:
            value = {}
        if not isinstance(value, Mapping):
            raise CaseError(path, value, f"must be a table ([{format_key(path)}]: {SECTIONS.get(path[-1], 'a table')})"
                            if len(path) == 1 else f"must be a table with keys: {', '.join(keys)}")
        for k in value:
            if k not in keys:
                raise CaseError(path + (k,), value[k], f"unknown key; allowed keys: {', '.join(keys)}")
        self.data = value
        self.path = path
        self.keys = keys

    def has(self, key: str) -> bool:
        return key in self.data

    def key(self, key: str) -> tuple:
        return self.path + (key,)

    def get(self, name: str, default=MISSING, *, required=None, **bounds):
        """The value of key ``name`` checked against its :class:`Key`, or ``default`` (the key's
        own when not given) when it is absent. ``bounds`` replace the key's range where the
        resolver knows a tighter one; ``required`` overrides the key's."""
        spec = self.keys[name]
        if default is MISSING:
            default = spec.default
        if name not in self.data:
            if spec.required if required is None else required:
                raise CaseError(self.key(name), MISSING, f"required ({spec.what})")
            return list(default) if spec.type == "list" and default is not MISSING else default
        v = self.data[name]
        path = self.key(name)
        if spec.type == "periods":
            if v == "auto":
                return v
            if isinstance(v, str):
                raise CaseError(path, v, f'must be an integer {range_text(**(bounds or spec.bounds))} or "auto" '
                                f"({spec.what})")
            return check_number(v, path, spec.what, integer=True, **(bounds or spec.bounds))
        if spec.type in ("float", "int"):
            return check_number(v, path, spec.what, integer=spec.type == "int", **(bounds or spec.bounds))
        if spec.type == "bool":
            if not isinstance(v, bool):
                raise CaseError(path, v, f"must be true or false ({spec.what})")
            return v
        if spec.type == "str":
            if not isinstance(v, str):
                raise CaseError(path, v, f"must be a string ({spec.what})")
            return v
        if spec.type == "choice":
            if not isinstance(v, str) or v not in spec.choices:
                raise CaseError(path, v, "must be one of " + ", ".join(f'"{c}"' for c in spec.choices))
            return v
        if not isinstance(v, (list, tuple)):
            raise CaseError(path, v, f"must be a list ({spec.what})")
        return list(v)


# sections whose tables are tables of NAME -> keys ([materials.steel], [interactions."a/b"])
NESTED_SECTIONS = ("materials", "interactions")
REQUIRED_SECTIONS = ("particles", "container", "drive")


def table_errors(data: Mapping) -> list[CaseError]:
    """Every error the key table alone can find, in file order: unknown sections and keys,
    required sections and keys that are missing, and values of the wrong type or out of their
    range. ``check`` reports them all at once; what depends on several keys (the resolver's
    cross-checks) is found after these are fixed."""
    errors: list[CaseError] = []

    def table(value, path, keys):
        if not isinstance(value, Mapping):
            try:
                Table(value, path, keys)
            except CaseError as exc:
                errors.append(exc)
            return
        unknown = [k for k in value if k not in keys]
        errors.extend(CaseError(path + (k,), value[k], f"unknown key; allowed keys: {', '.join(keys)}")
                      for k in unknown)
        t = Table({k: v for k, v in value.items() if k in keys}, path, keys)
        for k in list(value) + [k for k, spec in keys.items() if spec.required and k not in value]:
            if k in keys:
                try:
                    t.get(k)
                except CaseError as exc:
                    errors.append(exc)

    for name, value in data.items():
        if name not in SECTIONS:
            errors.append(CaseError((name,), value, "unknown section; allowed sections: " + ", ".join(SECTIONS)))
        elif name in NESTED_SECTIONS and isinstance(value, Mapping):
            for sub, spec in value.items():
                table(spec, (name, sub), KEYS[name])
        elif name not in NESTED_SECTIONS:
            table(value, (name,), KEYS[name])
    errors.extend(CaseError((name,), MISSING, f"required section [{name}] ({SECTIONS[name]})")
                  for name in REQUIRED_SECTIONS if name not in data)
    return errors

"""Case files: parse, validate strictly, resolve fidelity presets, derive N, A, dt.

A case file (TOML, see ``shared/CASES.md``) is turned into a frozen :class:`Case` tree by
:func:`load_case` (from a file) or :func:`resolve_case` (from a dict, for tests and the Python
API). Every problem is found here, before any compute, and raised as one
:class:`~coupling.case.errors.CaseError` naming the dotted key, the value and what is allowed.

Choices written down here (where CASES.md / PHYSICS.md are silent):

- ``--set`` overrides are applied to the raw data before validation. Setting one key of an
  either/or pair (``drive.gamma`` / ``drive.amplitude``, ``particles.count`` /
  ``particles.total_mass``, ``dem.time_step`` / ``dem.time_step_fraction``) drops the other
  one from the base case (unless the same override batch sets both), so a sweep over
  amplitude works on a base case that gives Γ.
- ``particles.total_mass`` is converted to N = round(M / (ρ π d³/6)); the resolved
  ``particles.total_mass`` is then the mass of the N particles actually placed.
- Giving both ``dem.time_step`` and ``dem.time_step_fraction`` explicitly is an error; with
  ``dem.time_step`` the resolved fraction is dt / t_R. It must not exceed
  :data:`MAX_TIME_STEP_FRACTION` (1), and when a 1 m/s particle–particle impact lasts fewer
  steps than :func:`min_steps_per_contact` of its restitution the case carries a warning
  (docs/stability.md measures both).
- The Rayleigh time uses the particle material (softened by ``dem.stiffness_scale``) and the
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
  k-Wave grid) must stay below :data:`MEMORY_CAP_BYTES`; the error names the key of the
  largest part. A :meth:`Case.cost_estimate` above :data:`COST_WARNING_SECONDS` for a shaken
  bed (the optimistic figure) is a warning.
- ``dem.record_rate`` lies in [3 f, 1/dt]: at 2 samples per period the drive frequency sits on
  the records' Nyquist frequency. With the default 50 f the drive frequency is then bounded by
  1/(50 dt), and the error on ``drive.frequency`` says so. The run fits a whole number of steps
  into each record interval, which lengthens its step (:func:`run_time_step`, the arithmetic of
  coupling.stages.dem.step_plan); that step must stay ≤ (1 + :data:`MAX_STEP_ROUNDING`) t_R with
  at least 20 steps per period, and lengthening it by more than 5 % is a warning.
- Acoustic band edges must lie below ``acoustic.f_max`` (given or the default 150 kHz).
- ``dem.device = "cuda"`` or ``"cuda:N"`` needs that CUDA device (Warp is asked, only then).
"""

from __future__ import annotations

import copy
import functools
import json
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, is_dataclass, replace
from pathlib import Path

from coupling.case.errors import MISSING, CaseError, CaseFileError, cap_message, format_key, format_value
from dem.files import read_regular_file
from coupling.case.materials import (
    BUILTIN_MATERIALS,
    DEFAULT_INTERACTION,
    INTERACTION_FIELDS,
    MECHANICAL_FIELDS,
    Interaction,
    Material,
)

__all__ = [
    "Case",
    "Particles",
    "Container",
    "Drive",
    "DemSettings",
    "ThermalSettings",
    "AcousticSettings",
    "OverrideError",
    "load_case",
    "resolve_case",
    "apply_overrides",
    "parse_override",
    "read_packing",
    "rayleigh_time",
    "min_steps_per_contact",
    "hertz_contact_time",
    "MAX_TIME_STEP_FRACTION",
    "FIDELITY_PRESETS",
    "ASSUMED_PARTICLE_STEPS_PER_S",
]

# --------------------------------------------------------------------------------------
# Constants and presets
# --------------------------------------------------------------------------------------

PHYSICS_CHOICES = ("dem", "thermal", "acoustic")
FIDELITY_CHOICES = ("fast", "standard", "reference")
RESTITUTION_MAPPINGS = ("edem", "calibrated")

# Fidelity presets for the DEM knobs, chosen from the measured study (bench/fidelity.py,
# docs/fidelity.md; 2000-ball bed, states b and e, errors against dt 0.1 t_R at real stiffness):
# - reference: that reference row;
# - standard: 0.2 t_R, real stiffness: within the 10-period window's statistical scatter on
#   both states (input power 1.9 % at b, 0.3 % at e), 1.7-2x faster;
# - fast: contacts softened 100x at 0.5 t_R: 22x faster, input power 1.8 %, shares 3.5
#   points, sound 11 % at e (100 Hz), but 32 % off on input power at b (250 Hz), where the
#   softened contact resonance comes near the drive: a case warns (SOFT_CONTACT_MAX_FREQUENCY).
#   On the paper's own 17k bed (docs/energy_distribution.md) its sound power level came out
#   7 dB above standard's on states c, d, e while the sound stage compressed the held wall
#   contacts with the impacts; with those kept on the real clock (coupling.stages.wall_events) the
#   wall path's audible power is within 2 dB on the recorded windows (docs/held_contacts.md). A
#   case with acoustic still warns.
# time_step_fraction: dt / t_Rayleigh; stiffness_scale: E_sim / E; skin: neighbour-list
# skin as a fraction of the particle diameter. Explicit [dem] keys override the preset.
FIDELITY_PRESETS: dict[str, dict[str, float]] = {
    "fast": {"time_step_fraction": 0.5, "stiffness_scale": 0.01, "skin": 0.1},
    "standard": {"time_step_fraction": 0.2, "stiffness_scale": 1.0, "skin": 0.1},
    "reference": {"time_step_fraction": 0.1, "stiffness_scale": 1.0, "skin": 0.1},
}
# softened contacts were measured good to 2 % on input power at 100 Hz and 32 % off at 250 Hz
SOFT_CONTACT_MAX_FREQUENCY = 100.0
MIN_DRIVE_FREQUENCY = 0.1           # Hz

# DEM throughput used by Case.cost_estimate(), one core of the 2-core development machine
# (bench/dem_throughput.py, docs/performance_dem.md, 2026-12-12): 1.5e6-2.0e6 particle-steps/s
# for a dense resting 17k lattice, the slowest scene, and 1.3e7 for the shaken 17k bed at
# 100 Hz, Γ 6. The estimate takes the dense figure (an upper bound on the time) and also gives
# the shaken-bed one (a lower bound).
ASSUMED_PARTICLE_STEPS_PER_S = 2e6
SHAKEN_PARTICLE_STEPS_PER_S = 1.3e7

# top-level keys of Case.to_dict that do not change what a run computes
IDENTITY_IGNORED = ("source", "warnings")

DEFAULT_GRAVITY = 9.79              # m/s² (paper)
DEFAULT_WALL_THICKNESS = 5.0e-3     # m (paper does not give it; PHYSICS.md §1)
RANDOM_CLOSE_PACKING_LIMIT = 0.60   # max solid fraction of the container a bed may fill
RECORD_SAMPLES_PER_PERIOD = 50      # default dem.record_rate = 50 f
MIN_STEPS_PER_DRIVE_PERIOD = 20     # a drive period must span at least this many DEM steps
# DEM time-step bounds in Rayleigh times t_R of the (softened) particle, set from the
# measurements of bench/stability.py (docs/stability.md), where the numbers are.
# Hard: above 1 t_R the explicit Hertz-dashpot update has lost the collision law (at 1.2 t_R a
# 1 m/s impact of contacts softened 100x rebounds 7.5 % off at e = 0.92 and 34 % off at 3 m/s,
# and at e = 0.3 it rebounds faster than it came: energy is created), vibrated beds diverge,
# and the beds that survive close their ledgers only to 1e-2 .. 5e-1. It is 1 and not lower so
# that the paper's 1e-6 s (0.94 t_R for 2 mm steel) stays reproducible.
MAX_TIME_STEP_FRACTION = 1.0
# Soft (a warning): the realised restitution of an impact depends only on e and the number
# of steps the contact lasts, t_c / dt (measured: a 3 m/s impact of real-stiffness 2 mm steel
# and a 0.3 m/s one of contacts softened 100x give the same errors at the same t_c / dt). So
# the soft bound is a step count for a particle–particle impact at CONTACT_SPEED: below
# MIN_STEPS_PER_CONTACT(e) the rebound is more than ~5 % off the requested e. The dashpot's
# explicit update is what fails first, so a lower e needs more steps. Points (e, steps), each
# between the largest measured step count that failed and the smallest that passed (both in
# docs/stability.md), interpolated linearly and held beyond the ends.
CONTACT_SPEED = 1.0   # m/s, a hard impact in a vibrated bed (2 A ω at 20 Hz, Γ 6 is 0.9 m/s)
MIN_STEPS_PER_CONTACT = ((0.05, 44.0), (0.1, 27.0), (0.3, 16.0), (0.5, 11.0), (0.7, 7.0), (0.92, 4.1),
                         (0.99, 3.5))
HERTZ_TIME_PREFACTOR = 2.868  # t_c = 2.868 (m*²/(R* E*² v))^(1/5) (PHYSICS §1)
SOUND_SPEED_AIR = 343.2            # m/s, acoustic.sources.AIR
PACKING_WALL_TOLERANCE = 0.01       # fraction of a particle's radius it may poke into a wall
# a packing file's bed may be denser than the lattice the DEM places (RANDOM_CLOSE_PACKING_LIMIT)
# but not than random close packing of equal spheres: walls only lower what a real bed reaches,
# so more means overlapping balls or the wrong container
PACKING_MAX_SOLID_FRACTION = 0.64
MAX_SEED = 2**31 - 1
MAX_COUNT = 2**31 - 1                # particle indices are 32-bit in the Warp kernels
MAX_PERIODS = 10**6
MAX_CASE_FILE_BYTES = 2**20  # a case file is a few kB; a bound keeps /dev/zero from filling memory

# Physical ranges: every input that sizes the run has a finite upper bound, so that nothing
# check accepts overflows, exhausts memory or runs without end.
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
# Heat: a month of shaking in at most a million implicit steps (the default is 720 steps).
MAX_THERMAL_DURATION = 30 * 86400.0  # s
MAX_THERMAL_STEPS = 10**6
# PMMA's glass transition is 378 K: above 400 K the built-in cup would be soft.
MAX_AMBIENT_TEMPERATURE = 400.0     # K
# The impedance analysis needs the drive frequency below the Nyquist frequency of the
# records: with 2 samples per period it sits on it and the run fails after the DEM.
MIN_SAMPLES_PER_PERIOD = 3
# A run fits a whole number of DEM steps into each record interval (coupling.stages.dem.step_plan),
# which lengthens the step by up to 1 / (steps per record interval): 5 % with 20 steps. Beyond
# that the case warns, and the lengthened step may not exceed the hard bound by more than this.
MAX_STEP_ROUNDING = 0.05
# Estimated memory of a run (Case.memory_estimate) must stay below this: a third of a 48 GB
# workstation, and 100x the paper's 17k bed with sound (about 0.3 GB).
MEMORY_CAP_BYTES = 16 * 2**30
# A cost estimate (Case.cost_estimate) above a week, even for a shaken bed, is a warning.
COST_WARNING_SECONDS = 7 * 86400.0
# Bytes the run holds, counted from the arrays of dem.simulation, the recorders of
# coupling.stages.dem and coupling.stages.sound, and acoustic.stream, rounded up:
MEMORY_PER_PARTICLE = 8192          # device state ~1.2 kB, ~7 pair slots of ~240 B, samples, frames
MEMORY_PER_GRID_CELL = 8            # the neighbour grid's cell start and end
MEMORY_PER_RECORD = 2048            # one row of the dem.nc series (a dict of small arrays)
MEMORY_PER_SOUND_VALUE = 36         # per particle and segment sample: float32 xyz + its FFT
MEMORY_PER_FIELD_CELL = 80          # k-Wave's ~12 float32 fields and FFT workspace
# what a derived-quantity error suggests instead of a value that overflows (2 mm steel)
TYPICAL = {"diameter": 2.0e-3, "density": 7800.0, "youngs_modulus": 2.06e11}
SOUND_CFL = 0.3                     # coupling.stages.sound.CFL
FIELD_MARGIN = 3                    # coupling.stages.sound_field.MARGIN

_SAFE_NAME = re.compile(r"^[A-Za-z0-9_.\-]+\Z")  # \Z: "$" would let a trailing newline through
_DEVICE = re.compile(r"^(cpu|cuda|cuda:[0-9]+)\Z")

_SECTIONS = {
    "case": "case identity and physics selection",
    "particles": "the granular bed",
    "container": "the cylindrical container",
    "drive": "the sinusoidal excitation",
    "materials": "material overrides and new materials",
    "interactions": "contact coefficients per material pair",
    "dem": "DEM numerical settings",
    "thermal": "heat model settings",
    "acoustic": "sound model settings",
}

_CASE_KEYS = {
    "name": "output directory name: letters, digits, _ - .",
    "seed": "random seed, integer",
    "physics": 'list, any subset of "dem", "thermal", "acoustic" that includes "dem"',
    "fidelity": "fast | standard | reference",
}
_PARTICLE_KEYS = {
    "material": "particle material name",
    "diameter": "particle diameter, m",
    "count": "number of particles",
    "total_mass": "total particle mass, kg",
    "packing": "CSV file of initial positions (columns x, y, z, radius in m)",
}
_CONTAINER_KEYS = {
    "material": "container wall material name",
    "inner_diameter": "inner diameter, m",
    "inner_height": "inner height, m",
    "wall_thickness": "wall, bottom and lid thickness, m",
    "lid": "whether the container is closed by a lid",
    "mass": "rigid-body container mass for the virtual impedance head, kg",
}
_DRIVE_KEYS = {
    "frequency": "drive frequency f, Hz",
    "gamma": "reduced acceleration A ω²/g",
    "amplitude": "displacement amplitude A, m",
    "transient_periods": "drive periods discarded before the analysis window",
    "analysis_periods": "drive periods in the analysis window",
}
_MATERIAL_KEYS = {
    "density": "density, kg/m³",
    "youngs_modulus": "Young's modulus, Pa",
    "poisson_ratio": "Poisson's ratio; 0 ≤ ν < 0.5",
    "thermal_conductivity": "thermal conductivity, W/(m K)",
    "heat_capacity": "specific heat capacity, J/(kg K)",
    "emissivity": "total emissivity, 0..1",
}
_INTERACTION_KEYS = {
    "restitution": "coefficient of restitution e",
    "sliding_friction": "sliding friction coefficient μs",
    "rolling_friction": "rolling friction coefficient μr",
}
_DEM_KEYS = {
    "time_step": "DEM time step, s",
    "time_step_fraction": "time step as a fraction of the Rayleigh time",
    "stiffness_scale": "stiffness softening factor E_sim/E",
    "skin": "neighbour-list skin as a fraction of the particle diameter",
    "restitution_mapping": "edem | calibrated",
    "record_rate": "time-series sampling rate, Hz",
    "gravity": "gravitational acceleration g, m/s²",
    "device": 'Warp device: "cpu", "cuda" or "cuda:N"',
    "threads": "CPU threads, integer 1..64",
    "settle_time": "settling time before the drive starts, s",
    "settle_tolerance": "kinetic energy per particle over m g d at which the bed counts as settled",
    "ke_phases": "drive phases in [0, 1) for kinetic-energy-vs-height snapshots",
}
_THERMAL_KEYS = {
    "duration": "simulated shaking time, s",
    "ambient_temperature": "room temperature, K",
    "time_step": "heat-model time step, s",
    "element_size": "container FEM element size, m",
}
_ACOUSTIC_KEYS = {
    "band_edges": "band edges, Hz, strictly increasing",
    "method": "analytic (incoherent sum, no field solve) | field (k-Wave windows calibrate the analytic sum)",
    "f_max": "highest frequency resolved by the source records, Hz",
    "segment": "length of the spectral segments the source records are cut into, s",
    "grid_spacing": "k-Wave grid spacing, m",
    "pml_size": "k-Wave absorbing layer, cells",
    "field_window": "length of each k-Wave window, s",
    "field_windows": "number of k-Wave windows, spread over one drive period",
    "wall_patch": "edge of the wall patches the particle-wall forces are summed over, m",
    "wall_loss_factor": "loss factor of the container wall's bending vibration",
    "wall_model": "plate (finite plate: drive point + reverberant field) | infinite_plate (no reflections)",
}
WALL_MODELS = ("plate", "infinite_plate")
ACOUSTIC_METHODS = ("analytic", "field")
# Acoustic fidelity presets, from bench/fidelity.py (docs/fidelity.md, state b): against 4 k-Wave
# windows of 0.5 ms at 1.5 mm with PML 12, the particles path is off by 400 % with the analytic
# sum alone, 32 % at a 2 mm grid, 2.4 % with 2 windows, 0.03 % with PML 8. (The wall path,
# which carries nearly all the sound that leaves a closed cup, is analytic in every preset.)
ACOUSTIC_PRESETS: dict[str, dict] = {
    "fast": {"method": "analytic", "field_windows": 1, "grid_spacing": 2.0e-3, "pml_size": 8},
    "standard": {"method": "field", "field_windows": 2, "grid_spacing": 1.5e-3, "pml_size": 8},
    "reference": {"method": "field", "field_windows": 4, "grid_spacing": 1.5e-3, "pml_size": 12},
}

# Either/or pairs: an override of one drops the other from the base case.
_EXCLUSIVE = {
    ("drive", "gamma"): ("drive", "amplitude"),
    ("drive", "amplitude"): ("drive", "gamma"),
    ("particles", "count"): ("particles", "total_mass"),
    ("particles", "total_mass"): ("particles", "count"),
    ("dem", "time_step"): ("dem", "time_step_fraction"),
    ("dem", "time_step_fraction"): ("dem", "time_step"),
}


# --------------------------------------------------------------------------------------
# Resolved case tree
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Particles:
    material: str
    diameter: float             # m (mean diameter when a packing file is polydisperse)
    radius: float               # m, diameter / 2
    count: int                  # N
    total_mass: float           # kg, mass of the N particles placed
    packing: Path | None        # absolute path of the packing CSV, or None
    solid_fraction: float       # 1, particle volume / container inner volume


@dataclass(frozen=True)
class Container:
    material: str
    inner_diameter: float       # m
    inner_radius: float         # m
    inner_height: float         # m
    wall_thickness: float       # m
    lid: bool
    mass: float                 # kg, rigid-body mass (given or from geometry)
    inner_volume: float         # m³, π R² H


@dataclass(frozen=True)
class Drive:
    frequency: float            # Hz
    omega: float                # rad/s, 2 π f
    gamma: float                # 1, A ω² / g (inf when dem.gravity = 0)
    amplitude: float            # m
    transient_periods: int
    analysis_periods: int
    period: float               # s, 1 / f

    @property
    def total_periods(self) -> int:
        return self.transient_periods + self.analysis_periods

    @property
    def duration(self) -> float:
        """Driven time, s (transient + analysis window)."""
        return self.total_periods * self.period


@dataclass(frozen=True)
class DemSettings:
    time_step: float            # s
    time_step_fraction: float   # dt / t_R
    rayleigh_time: float        # s, of the smallest particle, softened stiffness
    stiffness_scale: float      # E_sim / E
    skin: float                 # fraction of particle diameter
    skin_length: float          # m, skin × particles.diameter
    restitution_mapping: str    # edem | calibrated
    record_rate: float          # Hz
    gravity: float              # m/s²
    device: str                 # cpu | cuda | cuda:N
    threads: int
    settle_time: float          # s
    settle_tolerance: float     # KE per particle / (m g d)
    ke_phases: tuple[float, ...]


@dataclass(frozen=True)
class ThermalSettings:
    duration: float             # s
    ambient_temperature: float  # K
    time_step: float            # s
    element_size: float = 2.0e-3  # m, container FEM mesh


@dataclass(frozen=True)
class AcousticSettings:
    band_edges: tuple[float, ...]   # Hz
    method: str = "analytic"
    f_max: float = 150e3            # Hz
    segment: float = 1e-3           # s
    grid_spacing: float = 2e-3      # m
    pml_size: int = 8
    field_window: float = 0.5e-3    # s
    field_windows: int = 2
    wall_patch: float = 5e-3        # m
    wall_loss_factor: float = 0.03
    wall_model: str = "plate"


@dataclass(frozen=True)
class Case:
    """A fully validated, resolved case. Build it with :func:`load_case` / :func:`resolve_case`.

    Derived values (N, A or Γ, dt, container mass) are consistent with each other; to change
    an input, use :meth:`with_overrides` rather than ``dataclasses.replace``.
    """

    name: str
    seed: int
    physics: tuple[str, ...]
    fidelity: str
    source: Path | None
    particles: Particles
    container: Container
    drive: Drive
    materials: dict[str, Material]
    interactions: dict[tuple[str, str], Interaction]   # only the pairs the case gives
    dem: DemSettings
    thermal: ThermalSettings
    acoustic: AcousticSettings
    warnings: tuple[str, ...] = ()
    base_dir: Path | None = field(default=None, repr=False, compare=False)
    raw: dict = field(default_factory=dict, repr=False, compare=False)

    __hash__ = None  # holds dicts

    # ---- materials and interactions -------------------------------------------------
    @property
    def particle_material(self) -> Material:
        return self.materials[self.particles.material]

    @property
    def wall_material(self) -> Material:
        return self.materials[self.container.material]

    def interaction(self, a: str, b: str) -> Interaction:
        """Contact coefficients of materials a and b (order-insensitive; defaults if not given)."""
        for m in (a, b):
            if m not in self.materials:
                raise KeyError(f"unknown material {m!r}; known: {', '.join(sorted(self.materials))}")
        return self.interactions.get(_pair(a, b), DEFAULT_INTERACTION)

    @property
    def particle_particle(self) -> Interaction:
        return self.interaction(self.particles.material, self.particles.material)

    @property
    def particle_wall(self) -> Interaction:
        return self.interaction(self.particles.material, self.container.material)

    # ---- derived views ------------------------------------------------------------------
    def with_overrides(self, overrides) -> "Case":
        """Re-resolve this case from its raw input with more ``--set`` style overrides."""
        return resolve_case(self.raw, self.base_dir, overrides, source=self.source)

    def cost_estimate(self) -> dict:
        """Rough DEM cost: steps, particle-steps, and seconds at an *assumed* throughput."""
        dt = self.dem.time_step
        drive_steps = _ceil(self.drive.total_periods / self.drive.frequency / dt)
        # dem.packing settles at 0.2 t_R: first 100x softened (t_R 10x longer) for up to
        # settle_time, then at the run's stiffness for up to max(0.02, 0.1 settle_time);
        # an upper bound, and zero when the bed is cached or read from a packing file
        t_r = self.dem.rayleigh_time
        settle_steps = 0 if self.particles.packing is not None else (
            _ceil(self.dem.settle_time / (2.0 * t_r)) + _ceil(max(0.02, 0.1 * self.dem.settle_time) / (0.2 * t_r)))
        n_steps = drive_steps + settle_steps
        particle_steps = n_steps * self.particles.count
        return {
            "n_steps": n_steps,
            "settle_steps": settle_steps,
            "drive_steps": drive_steps,
            "particle_steps": particle_steps,
            "estimated_seconds": particle_steps / ASSUMED_PARTICLE_STEPS_PER_S,
            "assumed_particle_steps_per_s": ASSUMED_PARTICLE_STEPS_PER_S,
            "estimated_seconds_shaken": particle_steps / SHAKEN_PARTICLE_STEPS_PER_S,
        }

    def memory_estimate(self) -> dict:
        """Rough peak memory of the run in bytes, by part (the MEMORY_PER_* constants): the
        particles (device state, pair list, samples, frames), the neighbour grid, the dem.nc
        records and, with acoustic, the sound stage's segment of forces and the k-Wave grid."""
        p, c, d, dem, a = self.particles, self.container, self.drive, self.dem, self.acoustic
        h = p.diameter * (1.0 + dem.skin)  # cell edge (dem.simulation); the mean diameter over-counts cells
        nxy = math.ceil((2.0 * c.inner_radius + 2.0 * h) / h)
        nz = math.ceil((c.inner_height + 2.0 * h) / h)
        step, samples, _ = run_time_step(d.frequency, dem.record_rate, dem.time_step)
        parts = {
            "particles": p.count * MEMORY_PER_PARTICLE,
            "neighbour grid": nxy * nxy * nz * MEMORY_PER_GRID_CELL,
            "records": (d.analysis_periods * samples + 1) * MEMORY_PER_RECORD,
        }
        if "acoustic" in self.physics:
            sound_step = step * dem.stiffness_scale ** 0.4  # coupling.stages.sound.sample_plan
            target = 0.5 / a.f_max
            if a.method == "field":
                target = min(target, SOUND_CFL * a.grid_spacing / SOUND_SPEED_AIR)
            dt = max(1, math.floor(target / sound_step + 1e-9)) * sound_step
            parts["sound"] = p.count * max(8, round(a.segment / dt)) * MEMORY_PER_SOUND_VALUE
            if a.method == "field":  # coupling.stages.sound_field.field_grid and acoustic.stream's surface record
                half = max(c.inner_radius + c.wall_thickness, 0.5 * c.inner_height + c.wall_thickness)
                n = 2 * (a.pml_size + FIELD_MARGIN + math.ceil(half / a.grid_spacing) + 2)
                nt = max(8, round(a.field_window / dt)) + math.ceil(0.9 * n * a.grid_spacing / (SOUND_SPEED_AIR * dt)) + 8
                parts["sound field"] = n**3 * MEMORY_PER_FIELD_CELL + 48 * nt * n * n
        return {"parts": parts, "total": sum(parts.values()), "cap": MEMORY_CAP_BYTES}

    def to_dict(self) -> dict:
        """JSON-serialisable resolved case (for the run manifest). Non-finite floats -> str."""
        out = {}
        for f in fields(self):
            if f.name in ("raw", "base_dir"):
                continue
            value = getattr(self, f.name)
            if f.name == "interactions":
                pairs = dict(value)
                pairs.setdefault(_pair(self.particles.material, self.particles.material), self.particle_particle)
                pairs.setdefault(_pair(self.particles.material, self.container.material), self.particle_wall)
                value = {f"{a}/{b}": _plain(i) for (a, b), i in sorted(pairs.items())}
            out[f.name] = _plain(value)
        return out

    def identity(self) -> dict:
        """What makes two resolved cases the same run, as manifest.json stores it: ``to_dict``
        without the path the file was read from (another checkout runs the same case) and the
        warnings (derived from the rest). Checkpoints, benches and sweeps all compare this."""
        plain = json.loads(json.dumps(self.to_dict(), default=str))
        for k in IDENTITY_IGNORED:
            plain.pop(k, None)
        return plain


def _ceil(x: float):
    # beyond 1e18 steps no run ends (and an exact int of 300 digits would not divide into a float)
    return math.ceil(x) if x <= 1e18 else math.inf


def _long_duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "forever"
    if seconds >= 365.25 * 86400:
        return f"{seconds / (365.25 * 86400):.3g} years"
    return f"{seconds / 86400:.3g} days"


def _pair(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


def _plain(value):
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


# --------------------------------------------------------------------------------------
# Formulas
# --------------------------------------------------------------------------------------


def rayleigh_time(radius: float, density: float, youngs_modulus: float, poisson_ratio: float) -> float:
    """Rayleigh time t_R = π R sqrt(ρ/G) / (0.1631 ν + 0.8766), G = E / (2 (1 + ν)), s."""
    shear = youngs_modulus / (2.0 * (1.0 + poisson_ratio))
    return math.pi * radius * math.sqrt(density / shear) / (0.1631 * poisson_ratio + 0.8766)


def min_steps_per_contact(restitution: float) -> float:
    """Steps a particle–particle contact needs for a rebound within ~5 % of restitution e
    (:data:`MIN_STEPS_PER_CONTACT`)."""
    pts = MIN_STEPS_PER_CONTACT
    if restitution <= pts[0][0]:
        return pts[0][1]
    for (e0, n0), (e1, n1) in zip(pts, pts[1:]):
        if restitution <= e1:
            return n0 + (n1 - n0) * (restitution - e0) / (e1 - e0)
    return pts[-1][1]


def hertz_contact_time(radius: float, density: float, youngs_modulus: float, poisson_ratio: float,
                       speed: float = CONTACT_SPEED) -> float:
    """Elastic Hertz duration of a head-on impact of two equal spheres at relative speed v, s."""
    m_eff = 0.5 * density * 4.0 / 3.0 * math.pi * radius**3
    e_eff = youngs_modulus / (2.0 * (1.0 - poisson_ratio**2))
    return HERTZ_TIME_PREFACTOR * (m_eff**2 / (0.5 * radius * e_eff**2 * speed)) ** 0.2


def run_time_step(frequency: float, record_rate: float, time_step: float) -> tuple[float, int, int]:
    """The step a run takes, its records per drive period and DEM steps per record, as
    coupling.stages.dem.step_plan sets them: round(record_rate / f) records per period, each a whole
    number of steps no shorter than ``time_step`` (so the run's step is never shorter)."""
    period = 1.0 / frequency
    samples = max(1, int(round(record_rate * period)))
    every = max(1, int(math.floor(period / (samples * time_step))))
    return period / (samples * every), samples, every


def _workable_record_rate(frequency: float, time_step: float, max_step: float):
    """The highest record rate (a whole number of records per period, ≤ 50) whose run step is
    ≤ max_step with ≥ MIN_STEPS_PER_DRIVE_PERIOD steps per period, or None."""
    for n in range(RECORD_SAMPLES_PER_PERIOD, MIN_SAMPLES_PER_PERIOD - 1, -1):
        rate = n * frequency
        if rate * time_step > 1.0:
            continue
        step, samples, every = run_time_step(frequency, rate, time_step)
        if step <= max_step and samples * every >= MIN_STEPS_PER_DRIVE_PERIOD:
            return rate
    return None


def _usable(fn, values) -> float | None:
    """fn(*values) when it is a finite number > 0; None when it overflows, vanishes or fails."""
    try:
        x = float(fn(*values))
    except (ArithmeticError, ValueError):
        return None
    return x if math.isfinite(x) and x > 0 else None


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
def _cuda_device_count() -> int:
    """CUDA devices Warp can use here (asked once per process, and only for a case that names one)."""
    from dem.warp_init import cuda_device_count
    return cuda_device_count()


def _check_cuda_device(key, device: str):
    count = _cuda_device_count()
    if count == 0:
        raise CaseError(key, device, 'no CUDA device on this machine (Warp finds none): use "cpu"')
    index = int(device.partition(":")[2] or 0)
    if index >= count:
        raise CaseError(key, device, f"this machine has {count} CUDA device(s): "
                                     f"\"cuda\" or \"cuda:0\" .. \"cuda:{count - 1}\"")


def _sphere_volume(diameter: float) -> float:
    return math.pi / 6.0 * diameter * diameter * diameter


# --------------------------------------------------------------------------------------
# Overrides
# --------------------------------------------------------------------------------------


class OverrideError(CaseError):
    """A malformed ``--set`` override; ``str(err)`` is ``--set "<text>": <problem>``."""

    def __init__(self, text, problem: str):
        super().__init__("--set", text, problem)

    def __str__(self) -> str:
        return cap_message(f"--set {format_value(self.value)}: {self.allowed}")

    def __reduce__(self):
        return (type(self), (self.value, self.allowed))


_OVERRIDE_HELP = 'expected "dotted.key=value" with a TOML value, e.g. drive.gamma=2.5 or case.fidelity=fast'


def parse_override(text) -> tuple[tuple[str, ...], object]:
    """Parse ``"dotted.key=value"``: the key as a TOML dotted key, the value as a TOML value
    (falling back to the bare string when it is not valid TOML, so ``particles.material=pmma``
    works). Raises :class:`OverrideError`."""
    if not isinstance(text, str):
        raise OverrideError(text, _OVERRIDE_HELP)
    if "=" not in text:
        raise OverrideError(text, f"no '=': {_OVERRIDE_HELP}")
    key_text, _, raw = text.partition("=")
    key_text, raw = key_text.strip(), raw.strip()
    if not key_text:
        raise OverrideError(text, f"empty key: {_OVERRIDE_HELP}")
    if any(c in key_text for c in "\r\n#[]"):
        raise OverrideError(text, f"the key is not a dotted TOML key: {_OVERRIDE_HELP}")
    try:
        parsed = tomllib.loads(f"{key_text} = 0")
    except tomllib.TOMLDecodeError:
        raise OverrideError(text, f"the key is not a dotted TOML key: {_OVERRIDE_HELP}") from None
    path: list[str] = []
    node = parsed
    while isinstance(node, dict):
        if len(node) != 1:
            raise OverrideError(text, f"the key is not a single dotted key: {_OVERRIDE_HELP}")
        (k, node), = node.items()
        path.append(k)
    if node != 0 or isinstance(node, bool):
        raise OverrideError(text, f"the key is not a dotted TOML key: {_OVERRIDE_HELP}")
    if not raw:
        raise OverrideError(text, f"empty value: {_OVERRIDE_HELP}")
    value: object = raw
    if "\n" not in raw and "\r" not in raw:
        try:
            doc = tomllib.loads(f"v = {raw}")
        except tomllib.TOMLDecodeError:
            pass
        else:
            if set(doc) == {"v"}:
                value = doc["v"]
    return tuple(path), value


def apply_overrides(data: Mapping, overrides) -> dict:
    """Return a deep copy of ``data`` with ``--set`` overrides applied (see module docstring)."""
    if isinstance(overrides, str):
        overrides = [overrides]
    out = copy.deepcopy(dict(data))
    parsed = [(text, *parse_override(text)) for text in (overrides or ())]
    set_paths = {path for _, path, _ in parsed}
    for text, path, value in parsed:
        node = out
        for depth, seg in enumerate(path[:-1]):
            child = node.get(seg, MISSING)
            if child is MISSING:
                child = node[seg] = {}
            elif not isinstance(child, dict):
                if isinstance(child, Mapping):
                    child = node[seg] = dict(child)
                else:
                    raise OverrideError(
                        text,
                        f"{format_key(path[: depth + 1])} is {format_value(child)}, not a table, "
                        f"so {format_key(path)} cannot be set",
                    )
            node = child
        node[path[-1]] = value
        partner = _EXCLUSIVE.get(path)
        if partner is not None and partner not in set_paths:
            section = out.get(partner[0])
            if isinstance(section, dict):
                section.pop(partner[1], None)
    return out


# --------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------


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
        raise CaseError("(case)", data, "a case must be a table of sections: " + ", ".join(_SECTIONS))
    data = apply_overrides(data, overrides)
    base_dir = Path(base_dir) if base_dir is not None else Path.cwd()
    source = Path(source) if source is not None else None
    return _Resolver(data, base_dir, source).resolve()


# --------------------------------------------------------------------------------------
# Validation helpers
# --------------------------------------------------------------------------------------


def _num_text(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def _range_text(gt=None, ge=None, lt=None, le=None) -> str:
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


def _check_number(value, path, what: str, *, integer=False, **rng):
    """Return value as float (or int when integer=True), or raise CaseError."""
    rtext = _range_text(**rng)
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


class _Table:
    """One TOML table: rejects unknown keys and reads typed, range-checked values."""

    def __init__(self, value, path: tuple, keys: Mapping[str, str]):
        if value is MISSING:
            value = {}
        if not isinstance(value, Mapping):
            raise CaseError(path, value, f"must be a table ([{format_key(path)}]: {_SECTIONS.get(path[-1], 'a table')})"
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

    def _get(self, key, default, required):
        if key in self.data:
            return self.data[key]
        if required:
            raise CaseError(self.key(key), MISSING, f"required ({self.keys[key]})")
        return default

    def number(self, key, default=MISSING, *, required=False, **rng):
        v = self._get(key, MISSING, required)
        if v is MISSING:
            return default
        return _check_number(v, self.key(key), self.keys[key], **rng)

    def integer(self, key, default=MISSING, *, required=False, **rng):
        v = self._get(key, MISSING, required)
        if v is MISSING:
            return default
        return _check_number(v, self.key(key), self.keys[key], integer=True, **rng)

    def boolean(self, key, default=MISSING, *, required=False):
        v = self._get(key, MISSING, required)
        if v is MISSING:
            return default
        if not isinstance(v, bool):
            raise CaseError(self.key(key), v, f"must be true or false ({self.keys[key]})")
        return v

    def string(self, key, default=MISSING, *, required=False):
        v = self._get(key, MISSING, required)
        if v is MISSING:
            return default
        if not isinstance(v, str):
            raise CaseError(self.key(key), v, f"must be a string ({self.keys[key]})")
        return v

    def choice(self, key, choices, default=MISSING, *, required=False):
        v = self._get(key, MISSING, required)
        if v is MISSING:
            return default
        if not isinstance(v, str) or v not in choices:
            raise CaseError(self.key(key), v, "must be one of " + ", ".join(f'"{c}"' for c in choices))
        return v

    def list(self, key, default=MISSING, *, required=False):
        v = self._get(key, MISSING, required)
        if v is MISSING:
            return default
        if not isinstance(v, (list, tuple)):
            raise CaseError(self.key(key), v, f"must be a list ({self.keys[key]})")
        return list(v)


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
    def __init__(self, data: dict, base_dir: Path, source: Path | None):
        self.data = data
        self.base_dir = base_dir
        self.source = source
        self.warnings: list[str] = []

    def section(self, name, keys, *, required=False) -> _Table:
        value = self.data.get(name, MISSING)
        if value is MISSING and required:
            raise CaseError((name,), MISSING, f"required section [{name}] ({_SECTIONS[name]})")
        return _Table(value, (name,), keys)

    # ---------------------------------------------------------------------------------
    def resolve(self) -> Case:
        for k, v in self.data.items():
            if k not in _SECTIONS:
                raise CaseError((k,), v, "unknown section; allowed sections: " + ", ".join(_SECTIONS))

        name, seed, physics, fidelity = self._case()
        materials = self._materials()
        interactions = self._interactions(materials)
        ptab = self.section("particles", _PARTICLE_KEYS, required=True)
        ctab = self.section("container", _CONTAINER_KEYS, required=True)
        dtab = self.section("drive", _DRIVE_KEYS, required=True)
        demtab = self.section("dem", _DEM_KEYS)
        ttab = self.section("thermal", _THERMAL_KEYS)
        atab = self.section("acoustic", _ACOUSTIC_KEYS)

        # -- particles (inputs) --
        pmat = ptab.string("material", required=True)
        self._known_material(ptab.key("material"), pmat, materials)
        packing_value = ptab.string("packing")
        has_packing = packing_value is not MISSING
        diameter = ptab.number("diameter", required=not has_packing, gt=0)
        count = ptab.integer("count", ge=1, le=MAX_COUNT)
        total_mass = ptab.number("total_mass", gt=0)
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
        wmat = ctab.string("material", required=True)
        self._known_material(ctab.key("material"), wmat, materials)
        inner_diameter = ctab.number("inner_diameter", required=True, gt=0, le=MAX_CONTAINER_SIZE)
        inner_height = ctab.number("inner_height", required=True, gt=0, le=MAX_CONTAINER_SIZE)
        wall = ctab.number("wall_thickness", DEFAULT_WALL_THICKNESS, gt=0, le=MAX_WALL_THICKNESS)
        lid = ctab.boolean("lid", True)
        given_mass = ctab.number("mass", gt=0, le=MAX_CONTAINER_MASS)
        inner_radius = inner_diameter / 2.0
        inner_volume = math.pi * inner_radius * inner_radius * inner_height
        if not inner_volume > 0:
            raise CaseError(ctab.key("inner_diameter"), inner_diameter, "the container is too small to hold anything")

        # -- drive --
        # below this a drive is no vibration (a 0.1 Hz Γ 1 stroke is 25 m), and f -> 0 underflows
        # ω² to zero: A = Γ g / ω² must stay finite
        frequency = dtab.number("frequency", required=True, ge=MIN_DRIVE_FREQUENCY)
        gamma = dtab.number("gamma", gt=0, le=MAX_GAMMA)
        amplitude = dtab.number("amplitude", gt=0)
        if (gamma is MISSING) == (amplitude is MISSING):
            both = gamma is not MISSING
            raise CaseError(dtab.key("gamma"), gamma if both else MISSING,
                            "give exactly one of drive.gamma or drive.amplitude"
                            + (f" (both given; amplitude = {format_value(amplitude)})" if both else " (neither given)"))
        transient = dtab.integer("transient_periods", required=True, ge=0, le=MAX_PERIODS)
        analysis = dtab.integer("analysis_periods", required=True, ge=1, le=MAX_PERIODS)

        # -- dem (inputs) --
        if demtab.has("time_step") and demtab.has("time_step_fraction"):
            raise CaseError(demtab.key("time_step"), demtab.data["time_step"],
                            "give either dem.time_step or dem.time_step_fraction, not both")
        preset = FIDELITY_PRESETS[fidelity]
        time_step = demtab.number("time_step", gt=0)
        fraction = demtab.number("time_step_fraction", preset["time_step_fraction"], gt=0, le=MAX_TIME_STEP_FRACTION)
        stiffness_scale = demtab.number("stiffness_scale", preset["stiffness_scale"], gt=0, le=100)
        skin = demtab.number("skin", preset["skin"], gt=0, le=1)
        mapping = demtab.choice("restitution_mapping", RESTITUTION_MAPPINGS, "calibrated")
        record_rate = demtab.number("record_rate", RECORD_SAMPLES_PER_PERIOD * frequency, gt=0)
        gravity = demtab.number("gravity", DEFAULT_GRAVITY, ge=0, le=MAX_GRAVITY)
        device = demtab.string("device", "cpu")
        if not _DEVICE.match(device):
            raise CaseError(demtab.key("device"), device, 'must be "cpu", "cuda" or "cuda:N" (N a device number)')
        if device != "cpu":
            _check_cuda_device(demtab.key("device"), device)
        threads = demtab.integer("threads", 1, ge=1, le=64)
        # the settle's first phase runs while its clock is below settle_time: 0 runs no step
        settle_time = demtab.number("settle_time", 0.3, gt=0, le=MAX_SETTLE_TIME)
        settle_tolerance = demtab.number("settle_tolerance", 1e-5, gt=0)
        ke_phases = self._ke_phases(demtab)

        # -- thermal, acoustic --
        t_duration = ttab.number("duration", 7200.0, gt=0, le=MAX_THERMAL_DURATION)
        t_ambient = ttab.number("ambient_temperature", 293.15, gt=0, le=MAX_AMBIENT_TEMPERATURE)
        t_step = ttab.number("time_step", 10.0, gt=0)
        if t_step > t_duration:
            raise CaseError(ttab.key("time_step"), t_step, f"must be ≤ thermal.duration = {t_duration:g} s")
        if t_duration / t_step > MAX_THERMAL_STEPS:
            raise CaseError(ttab.key("time_step"), t_step,
                            f"must be in [{t_duration / MAX_THERMAL_STEPS:.6g}, {t_duration:.6g}] s: at most "
                            f"{MAX_THERMAL_STEPS:.0e} heat steps over thermal.duration = {t_duration:g} s")
        band_edges = self._band_edges(atab)
        f_max = self._f_max(atab, band_edges)
        apreset = ACOUSTIC_PRESETS[fidelity]
        acoustic = AcousticSettings(
            band_edges=band_edges,
            method=atab.choice("method", ACOUSTIC_METHODS, apreset["method"]),
            f_max=f_max,
            segment=atab.number("segment", 1e-3, ge=1e-4, le=0.1),
            grid_spacing=atab.number("grid_spacing", apreset["grid_spacing"], ge=2.5e-4, le=1e-2),
            pml_size=atab.integer("pml_size", apreset["pml_size"], ge=4, le=32),
            field_window=atab.number("field_window", 0.5e-3, ge=5e-5, le=0.1),
            field_windows=atab.integer("field_windows", apreset["field_windows"], ge=1, le=64),
            wall_patch=atab.number("wall_patch", 5e-3, ge=1e-3, le=0.1),
            wall_loss_factor=atab.number("wall_loss_factor", 0.03, gt=0, le=1),
            wall_model=atab.choice("wall_model", WALL_MODELS, "plate"),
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
            m_particle = _derived("particle mass", lambda rho, d: rho * _sphere_volume(d),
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
            particle_volume = count * _sphere_volume(diameter)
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
        t_r = _derived("Rayleigh time", lambda d, rho, e, s: rayleigh_time(d / 2, rho, e * s, pm.poisson_ratio), contact)
        if time_step is not MISSING:
            fraction = time_step / t_r
            if fraction > MAX_TIME_STEP_FRACTION:
                raise CaseError(demtab.key("time_step"), time_step,
                                f"must be ≤ {MAX_TIME_STEP_FRACTION:g} t_R = {MAX_TIME_STEP_FRACTION * t_r:.3g} s, "
                                f"i.e. dt/t_R in (0, {MAX_TIME_STEP_FRACTION:g}] (this is {fraction:.3g} t_R of "
                                f"d = {2 * r_min:.3g} m {pmat}, stiffness x{stiffness_scale:g}; docs/stability.md)")
        else:
            time_step = fraction * t_r
        e_pp = interactions.get(_pair(pmat, pmat), DEFAULT_INTERACTION).restitution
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
                                    element_size=ttab.number("element_size", 2.0e-3, ge=2.5e-4, le=2.0e-2)),
            acoustic=acoustic,
            warnings=tuple(self.warnings),
            base_dir=self.base_dir,
            raw=self.data,
        )
        size_key = ptab.key("packing" if has_packing else "count" if ptab.has("count") else "total_mass")
        self._check_memory(case, {
            "particles": (size_key, ptab.data.get(size_key[-1]), "use fewer particles"),
            "neighbour grid": (ctab.key("inner_diameter"), inner_diameter, "use a smaller container or larger balls"),
            "records": (dtab.key("analysis_periods"), analysis, "use fewer periods or a lower dem.record_rate"),
            "sound": (atab.key("segment"), acoustic.segment, "use a shorter segment or a lower acoustic.f_max"),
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
    def _case(self):
        tab = self.section("case", _CASE_KEYS)
        name = tab.string("name")
        if name is MISSING:
            if self.source is None:
                raise CaseError(tab.key("name"), MISSING, f"required ({_CASE_KEYS['name']})")
            name = self.source.stem
            if not _is_safe_name(name):
                raise CaseError(tab.key("name"), name,
                                "defaulted from the file name, which is not a safe directory name "
                                "(letters, digits, _ - .): set case.name")
        elif not _is_safe_name(name):
            raise CaseError(tab.key("name"), name,
                            "must be a safe directory name: 1–100 letters, digits, _ - . (not . or ..)")
        seed = tab.integer("seed", 0, ge=0, le=MAX_SEED)
        physics_list = tab.list("physics", ["dem"])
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
        fidelity = tab.choice("fidelity", FIDELITY_CHOICES, "standard")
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
            if not isinstance(name, str) or not _is_safe_name(name):
                raise CaseError(path, spec, "material names must be letters, digits, _ - . (no '/')")
            tab = _Table(spec, path, _MATERIAL_KEYS)
            base = BUILTIN_MATERIALS.get(name)
            new = base is None
            values = {
                "density": tab.number("density", required=new, gt=0),
                "youngs_modulus": tab.number("youngs_modulus", required=new, gt=0),
                "poisson_ratio": tab.number("poisson_ratio", required=new, ge=0, lt=0.5),
                "thermal_conductivity": tab.number("thermal_conductivity", gt=0),
                "heat_capacity": tab.number("heat_capacity", gt=0),
                "emissivity": tab.number("emissivity", ge=0, le=1),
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
            pair = _pair(a, b)
            if pair in out:
                raise CaseError(path, spec, f"the pair is given twice (also as {given_as[pair]!r})")
            tab = _Table(spec, path, _INTERACTION_KEYS)
            d = DEFAULT_INTERACTION
            out[pair] = Interaction(
                restitution=tab.number("restitution", d.restitution, gt=0, lt=1),
                sliding_friction=tab.number("sliding_friction", d.sliding_friction, ge=0),
                rolling_friction=tab.number("rolling_friction", d.rolling_friction, ge=0),
            )
            given_as[pair] = pair_key
        assert set(INTERACTION_FIELDS) == set(_INTERACTION_KEYS)
        return out

    def _known_material(self, path, name, materials):
        if name not in materials:
            raise CaseError(path, name, "unknown material; known materials (built-in or [materials.NAME]): "
                            + ", ".join(sorted(materials)))

    def _require_thermal(self, material: Material, names):
        for k in names:
            if getattr(material, k) is None:
                raise CaseError(("materials", material.name, k), MISSING,
                                f'required when physics includes "thermal" ({_MATERIAL_KEYS[k]})')

    def _ke_phases(self, tab: _Table) -> tuple[float, ...]:
        phases = tab.list("ke_phases", [0.5])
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

    def _band_edges(self, tab: _Table) -> tuple[float, ...]:
        edges = tab.list("band_edges", [20.0, 20.0e3, 50.0e3])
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
            better = _workable_record_rate(frequency, time_step, limit * t_r)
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
    def _f_max(tab: _Table, band_edges) -> float:
        # a band above the records' top frequency has no energy to sum: its levels are undefined
        if tab.has("f_max"):
            return tab.number("f_max", gt=band_edges[-1], le=1e6)
        f_max = 150e3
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


def _is_safe_name(name: str) -> bool:
    return bool(_SAFE_NAME.match(name)) and name not in (".", "..") and len(name) <= 100

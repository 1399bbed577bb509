"""The resolved case: frozen dataclasses, one per section, and :class:`Case`.

Build a :class:`Case` with :func:`coupling.case.load_case` or :func:`coupling.case.resolve_case`:
its derived values (N, A or Γ, dt, container mass) are consistent with each other. Its methods
give the materials and contact coefficients per pair, the cost and memory estimates
(:mod:`coupling.case.formulas`), and the plain dict a run manifest stores.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path

from coupling.case import schema as S
from coupling.case.formulas import dem_cost, run_memory
from coupling.case.materials import DEFAULT_INTERACTION, Interaction, Material

__all__ = ["Case", "Particles", "Container", "Drive", "Convergence", "DemSettings", "ThermalSettings", "AcousticSettings",
           "AirSettings",
           "IDENTITY_IGNORED", "identity_of", "pair", "plain"]

# top-level keys of Case.to_dict that do not change what a run computes
IDENTITY_IGNORED = ("source", "warnings", "auto_fidelity")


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
    transient_periods: int | str    # a count, or "auto": until steady (coupling.analysis.steady)
    analysis_periods: int | str     # a count, or "auto": until the input power's interval is narrow enough
    period: float               # s, 1 / f
    # (fewest, most) periods of each part: the count twice, or for "auto" the fewest the
    # block tests can stop at (a period-1 response) and the convergence cap
    transient_range: tuple[int, int] = (0, 0)
    analysis_range: tuple[int, int] = (1, 1)

    @property
    def transient_auto(self) -> bool:
        return self.transient_periods == "auto"

    @property
    def analysis_auto(self) -> bool:
        return self.analysis_periods == "auto"

    @property
    def total_periods(self) -> int:
        """Driven periods, transient + analysis window (the most, for "auto")."""
        return self.transient_range[1] + self.analysis_range[1]

    @property
    def fewest_periods(self) -> int:
        """Driven periods at the least ("auto" parts stopping as early as they can)."""
        return self.transient_range[0] + self.analysis_range[0]

    @property
    def duration(self) -> float:
        """Driven time, s (transient + analysis window; the most, for "auto")."""
        return self.total_periods * self.period


@dataclass(frozen=True)
class Convergence:
    """When "auto" drive periods stop ([convergence]; coupling.analysis.steady)."""

    tolerance: float = S.DEFAULT_CONVERGENCE_TOLERANCE    # 95 % half-width of <P_in> over |<P_in>|
    max_transient_periods: int = S.DEFAULT_MAX_TRANSIENT
    max_analysis_periods: int = S.DEFAULT_MAX_ANALYSIS
    stored_tolerance: float = S.DEFAULT_STORED_TOLERANCE  # |ΔE_stored| / W_in over the tested blocks
    drift_tolerance: float = S.DEFAULT_DRIFT_TOLERANCE    # relative drift of block-mean power between the halves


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
    threads: int | str          # a count, or "auto" (coupling.stages.dem.run_threads)
    settle_time: float          # s
    settle_tolerance: float     # KE per particle / (m g d)
    ke_phases: tuple[float, ...]
    compaction: str = "none"    # none | taps (dem.packing.Compaction)
    compaction_taps: int = 30
    compaction_gamma: float = 3.0   # Γ of the first tap


@dataclass(frozen=True)
class ThermalSettings:
    duration: float             # s
    ambient_temperature: float  # K
    time_step: float            # s
    element_size: float = 2.0e-3  # m, container FEM mesh
    # outer faces (coupling.case.schema FACE_BOUNDARIES, BOTTOM_BOUNDARIES)
    bottom: str = "room"
    side: str = "room"
    top: str = "room"
    contact_conductance: float | None = None  # W/(m² K), bottom–table, with bottom = "shaker"
    shaker_temperature: float | None = None   # K, the table; None: ambient_temperature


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
    wall_field: str = "off"         # off | calibrate (coupling.stages.sound_wall_field)
    measurement_surface: str = "hemisphere"  # ISO 3744: hemisphere over the table | sphere (free field)
    wall_support: str = "clamped"   # acoustic.wall_model = "modal": clamped | free
    modal_f_max: float = 20e3       # Hz, highest mode of the modal wall model (schema.DEFAULT_MODAL_F_MAX)


@dataclass(frozen=True)
class AirSettings:
    """The interstitial air's drag (dem/air.py); ``drag = "off"``: vacuum, as without the section."""

    drag: str = "off"           # off | di_felice | ergun
    density: float = 1.2041     # kg/m³; resolved: the case's air at thermal.ambient_temperature
    viscosity: float = 1.813e-5  # Pa s; likewise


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
    convergence: Convergence = field(default_factory=Convergence)
    # fidelity "auto": what coupling.case.auto_fidelity chose and why (derived, like the warnings)
    auto_fidelity: dict | None = None
    air: AirSettings = field(default_factory=AirSettings)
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
        return self.interactions.get(pair(a, b), DEFAULT_INTERACTION)

    @property
    def particle_particle(self) -> Interaction:
        return self.interaction(self.particles.material, self.particles.material)

    @property
    def particle_wall(self) -> Interaction:
        return self.interaction(self.particles.material, self.container.material)

    # ---- derived views ------------------------------------------------------------------
    def with_overrides(self, overrides) -> "Case":
        """Re-resolve this case from its raw input with more ``--set`` style overrides."""
        from coupling.case.resolve import resolve_case  # resolve builds Case: a module-level import is a cycle

        return resolve_case(self.raw, self.base_dir, overrides, source=self.source)

    def cost_estimate(self) -> dict:
        """Rough DEM cost: steps, particle-steps, and seconds at an *assumed* throughput
        (:func:`coupling.case.formulas.dem_cost`)."""
        return dem_cost(self)

    def memory_estimate(self) -> dict:
        """Rough peak memory of the run in bytes, by part, and the cap
        (:func:`coupling.case.formulas.run_memory`)."""
        return run_memory(self)

    def to_dict(self) -> dict:
        """JSON-serialisable resolved case (for the run manifest). Non-finite floats -> str."""
        out = {}
        for f in fields(self):
            if f.name in ("raw", "base_dir"):
                continue
            value = getattr(self, f.name)
            if f.name == "interactions":
                pairs = dict(value)
                pairs.setdefault(pair(self.particles.material, self.particles.material), self.particle_particle)
                pairs.setdefault(pair(self.particles.material, self.container.material), self.particle_wall)
                value = {f"{a}/{b}": plain(i) for (a, b), i in sorted(pairs.items())}
            out[f.name] = plain(value)
        return out

    def identity(self) -> dict:
        """What makes two resolved cases the same run, as manifest.json stores it: ``to_dict``
        without the path the file was read from (another checkout runs the same case) and the
        warnings (derived from the rest). Checkpoints, benches and sweeps all compare this."""
        return identity_of(json.loads(json.dumps(self.to_dict(), default=str)))


# acoustic keys added after runs were recorded: at their dataclass defaults a run is the one it was
_ACOUSTIC_IDENTITY_DEFAULTS = ("wall_field", "wall_support", "modal_f_max", "measurement_surface")


def identity_of(recorded: dict) -> dict:
    """A recorded case (``Case.to_dict``, as manifest.json stores it) as ``Case.identity`` sees
    it: without the IDENTITY_IGNORED keys, without an air section whose drag is off (a run
    in vacuum is the run it was before the air section existed), and without these acoustic keys
    at their defaults: ``wall_field`` off, the modal wall model's support and mode limit (a run
    recorded before those keys existed solved the clamped cup to 20 kHz), and the measurement
    surface (it changes only the field method's microphone levels, which no bench keeps); and
    without ``dem.threads``, which changes no bit of a run (tests/dem/test_step_paths.py), so a
    run resumes or is recognised on a machine with another core count."""
    plain = {k: v for k, v in recorded.items() if k not in IDENTITY_IGNORED}
    dem = plain.get("dem")
    if isinstance(dem, dict) and "threads" in dem:
        plain["dem"] = {k: v for k, v in dem.items() if k != "threads"}
    air = plain.get("air")
    if isinstance(air, dict) and air.get("drag", "off") == "off":
        plain.pop("air")
    acoustic = plain.get("acoustic")
    if isinstance(acoustic, dict):
        fields = AcousticSettings.__dataclass_fields__
        plain["acoustic"] = {k: v for k, v in acoustic.items()
                             if not (k in _ACOUSTIC_IDENTITY_DEFAULTS and v == fields[k].default)}
    return plain


def pair(a: str, b: str) -> tuple[str, str]:
    return (a, b) if a <= b else (b, a)


def plain(value):
    if is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value

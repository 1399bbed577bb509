"""The heat stage: from a DEM analysis window to hours of heat (docs/physics.md §5 and §7).

Plain functions. The DEM gives a :class:`HeatWindow` (K position snapshots in the container
frame, the per-body heat it booked, the input power, and the sound power radiated over the
window when the sound stage ran); :func:`heat_sources` scales the booking to the dissipated
work; :func:`build_heat_model` turns it into
a :mod:`thermal` network (particles, one interior air node under a lid, the PMMA cup) and
:func:`run_heat` integrates it for ``case.thermal.duration`` seconds and reads the virtual
thermometers. This module is the only place that knows both the case (``coupling.case.resolve``)
and the heat package; ``thermal`` itself sees arrays only.

Choices, with their reasons
---------------------------
**Links from snapshots, averaged.** In every snapshot, particle pairs with surface gap
``s < gap_cutoff · min(R_i, R_j)`` (default 0.1 R) are linked with overlap
δ = R_i + R_j − |x_i − x_j| (δ ≤ 0 a gap): contacts and the near neighbours whose gas gap
still conducts (:func:`thermal.conductance.particle_particle_conductance`: solid spot +
lens-integral gas gap with rarefaction + spreading). Pairs further apart get 0 in that
snapshot, and each pair's conductance is the plain mean over the K snapshots, so a pair in
contact in half of them gets half the conductance: the time average of a link that is on a
fraction of the time. The cutoff is a knob (``gap_cutoff``): a pair at a 0.1 R gap still
conducts 28 % of a touching pair, and the fluid-layer model would link pairs out to 0.8 R.
Measured on a settled 17 048-ball bed, the 0.1 R cutoff keeps 85 % of Σ H ℓ² (the network's
conductivity) of a 0.5 R cutoff (7.1 against 11.1 neighbours per ball); after 2 h of the
paper's case 0.4 R lowers the probe rise by 3 % and costs 30 % more time.
Walls likewise from the distances to the bottom (z), the side (R − r) and the lid (H − z)
with :func:`~thermal.conductance.particle_wall_conductance`; each wall link attaches at its
conductance-weighted mean contact point on the inner face, (r, 0), (R, z) or (r, H).

**Softening: the equal-force rule** (:data:`thermal.conductance.SOFTENING_RULES`): the DEM's
overlap with E*_sim = stiffness_scale · E*_real is turned into the real contact radius
a_real = a_sim (E*_sim/E*_real)^{1/3}. A time average over many periods is carried by the
enduring contacts of the dense bed, whose force is set by the statics (weight, drive
inertia) and not by the stiffness; the µs impacts for which the equal-velocity rule
(exponent 1/5) holds conduct negligible heat. (The gas gap, which carries most of the heat
of 2 mm balls in air, depends on a only logarithmically.)

**Air.** Particles exposed to the head space or in flight exchange heat with air as a sphere
in stagnant air, Nu = 2 (:func:`~thermal.conductance.particle_air_conductance`), weighted by
their exposure: per snapshot, the upper half of a particle counts as open if no particle
with a surface gap below one radius lies within 60° of the upward vertical and the lid is
further than a radius, the lower half likewise downwards and the bottom; exposure is the mean over
the snapshots (0 … 1): ½ for the top layer of a resting bed, 1 for a particle in flight.
The one-radius reach keeps the interior of a dilated bed (gaps open by a fraction of a radius
in the flight phase, the bed lifted off the bottom) covered: its air is pore air, which is
the gas gap of the contact links, not the head space.

Under a lid (``case.container.lid``), the air in the cup is not at room temperature. It is
one network node (capacity ρ_air c_v V_air, V_air = cup volume − particle volume, c_v as the
cup is closed; ~0.1 J/K against ~280 J/K of steel, so it only routes heat), linked to the
particles by their particle–air conductances and to the inner faces it wets — the lid and
the side wall above the bed surface z_s — with a coefficient

    h_in = Nu k_air / (L/2),   L = clip(H − z_s, 2 R, H),   Nu = 1

conduction across the half of the head-space layer between the lumped air and the wall. The
layer is heated from below; its Rayleigh number g β ΔT L³/(ν α) is ~120 ΔT/K for the 10 mm
head space above the paper's settled bed, below the 1708 onset of Rayleigh–Bénard
convection for ΔT < 14 K, so Nu = 1 (still air), h_in ≈ 5 W/(m² K). A taller head space
(the experiment's 80 mm cup) would convect: the Rayleigh number per kelvin is reported
(``head_space_rayleigh_per_K``) so that the assumption can be checked.
The bed surface z_s is the mean
over the snapshots of the 95th percentile of z + R (robust to a few per cent of particles in
flight). The face is discretised in rings (lid) and bands (side wall), each a link at its
mid-point with conductance h_in × its area. Heat that crosses the air so reaches the cup,
never the room directly. Without a lid there is no air node: the particle–air links go to
the room (ambient links; booked with the convected heat).

**Mixing.** Self-diffusion from the window, D_self = ⟨|Δr|²⟩/(6 Δt) between the first and
the last snapshot (container frame), after removing the bed's collective motion, which is
not mixing: the mean displacement (the bed's centre of mass rides at a different height in
different phases) and a uniform vertical dilation Δz ∝ (z − z̄) (the bed breathes with the
drive). It enters as :func:`thermal.network.mixing_conductance` on the averaged neighbour
links, each weighted by the fraction of snapshots in which the pair is linked, with the
coordination Z_i = Σ_j fraction_ij, so the network's mixing conductivity is ρ_b c D_self.
Cap: a bed cannot mix further than its own extent in one window, so D is capped at
D_max = 2 Σ_c Var(x_c) / (6 Δt), the value for a bed fully scrambled within the window (MSD of
two independent draws of the positions); the estimate is a lower bound there and the bed is
well mixed on heat time scales either way. Zero D (a bed at rest): no mixing links at all.

**Sources: the steady dissipation.** The heat run lasts hours, so its sources must be the
dissipation of the steady state, which is the input power less the sound radiated to the
room: P_heat = P_in − P_sound, P_in the window's ledger input power, P_sound the acoustic
stage's radiated energy over the window / the window's duration (0 without the sound stage).
The window's heat booking (Σ particle_power + Σ wall_power, the mean over the window) also
contains energy a relaxing bed releases (or a compacting one absorbs): driven for 2 h and
divided by the input, it gave state b a thermal share of 135 %. So the booking keeps only its
split between the bodies: each particle's and each wall contact's power is multiplied by
``heat_source_scale`` = P_heat / booked (:func:`heat_sources`), and the heat generated equals
the dissipated part of the input work. A scale far from 1 says the window was not steady.
With P_in ≤ 0, P_heat ≤ 0 or nothing booked there are no sources, the thermal share is NaN,
and ``HeatSources.reason`` (energy.nc ``thermal_share`` attribute ``reason``) says why.
``particle_power`` goes to its particle; ``wall_power`` (the wall's effusivity share of the
particle–wall dissipation) as point loads of the container FEM
(:meth:`thermal.container.ContainerModel.point_load`) at the particle's time-mean contact
points: bottom (r̄_i, 0), side (R, z̄_i), lid (r̄_i, H).

**Outer boundaries** (:func:`outer_exchange`, ``case.thermal``): per outer face (``bottom``,
``side``, ``top``, which is the lid's top or, without a lid, the wall's rim; each defaults to
``boundary``) "room": natural convection and radiation (ε of the wall material), the
default; "insulated": no heat crosses it; and for the bottom "shaker": the cup stands on the
shaker's table, conduction h_c (T − T_table) through ``contact_conductance`` h_c to a table
at ``shaker_temperature`` (default the room's), without convection or radiation there
(:class:`thermal.container.SurfaceExchange`).

**Solver.** :class:`thermal.solver.ThermalSolver`, BDF2 with ``case.thermal.time_step`` (the
last step shortened to end at ``duration``), the container from the case geometry and wall
material, the outer boundaries above. Gas
properties at the ambient temperature. Nodes: the particles numbered by geometric nested
dissection (:func:`thermal.ordering.fill_reducing_order`), then the air node; ``ThermalSolver(ordering="NATURAL")``
factorises in that order (2.5–3× faster factorisations than SuperLU's minimum degree on the
paper's bed); the surface linearisation is renewed when a face coefficient drifts 15 %
(``relinearise_tol``; the solver's 5 % gives the same temperatures to 4e-8 K with twice the
factorisations).

**Thermometers** (paper, "Thermal energy consumption test"): two probes in the bed, inside
(axis, mid-height) and bottom (axis, one radius above the bottom layer), each the mean of
the four particles nearest to its point at their time-mean positions
(:func:`thermal.instruments.bed_probes`); the infrared map of the outer side wall at the end
(:func:`thermal.instruments.ir_image`), and the lid-open view of the bed top that the
paper's camera saw (:func:`thermal.instruments.bed_top_image`). Time series every
``sample_every`` seconds (default 60 s), the container's whole field among them
(``container_temperature``, time × dof: container.pvd's frames).

**Heat books** (energy.nc variables; J unless said): ``heat_generated`` = P_heat × duration
(the scaled sources; ``heat_source_power`` P_heat in W, ``heat_booked_power`` the window's raw
Σ in W, ``heat_source_scale``); ``heat_stored`` = Σ C ΔT over particles, air node and
container from the solver; ``heat_convected`` (outer faces' natural convection, plus the open
bed surface's air links without a lid), ``heat_radiated`` and ``heat_conducted`` (to the
shaker table) from the solver's budget, which closes to rounding; ``heat_budget_residual`` =
generated − stored − convected − radiated − conducted.
``thermal_share`` = heat_stored / heat_generated (units 1): the part of the heat generated
that is still in the damper at the end of the duration, so at most 1 (it is 1 to the budget
residual when every face is insulated); NaN without sources. ``thermal_time_constant`` (s) =
C / G at the end state (:meth:`thermal.solver.ThermalSolver.time_constant`): C the total heat
capacity (particles, air node, ∫ρc dV of the cup), G the total conductance to the
surroundings, Σ over outer faces of A (h_conv + h_rad + h_c) with h_conv the natural-convection
coefficient at the face's mean excess, h_rad = εσ(T̄² + T∞²)(T̄ + T∞) the secant radiation
coefficient, h_c the shaker contact, plus the open bed surface's air links. A lumped damper
with a constant G rises as (P/G)(1 − e^{−t/τ}): with the cup on the table and the other faces
insulated a fit of the stored heat finds τ to 1.2e-3 (tests/coupling/test_heat_share.py); in
room air, where G grows with the rise, a fit over 5.8 τ of a lumped cup found τ 5.7 % shorter
(tests/thermal/test_boundaries.py). τ counts only the outer conductance: on a 63-ball bed of
real steel in a 14 mm PMMA cup (τ = 360 s) a fit of the probes' mean rise gives +1.7 %, one of
the stored heat +44 % (the bed's weak links to the wall add a slower part). For a lumped
damper the share after a duration T is (τ/T)(1 − e^{−T/τ}): it says how long the damper holds
its heat, not how the bed dissipates (that is P_heat). ``heat_stored_paper``: the paper's Q_H "by testing the temperature change of the
granular assemblies" (eq. 36 and the test section: IR camera + two probes), here
C_bed ΔT̄_probes + C_cup ΔT̄_IR: bed heat capacity (Σ m c) times the rise of the probes'
mean, plus the cup's heat capacity (∫ρc dV of the FEM body, not ``container.mass``, which is
the rigid mass for the impedance head and may include fixtures) times the rise of the mean
of the outer-side IR map. The paper's camera looked at the bed top with the lid opened; that
view's mean is in thermal.nc (``ir_bed_top_mean``) but Q_H uses the outer wall, which is
where the cup's share of the heat shows. ``heat_input_energy`` = P_in × duration;
``alpha_h_paper`` = heat_stored_paper / heat_input_energy (the paper's eq. 36 ratio, with Q
the input energy of the heat run, P_in the window's ledger input power: a ratio, not the
thermal share); ``alpha_h_budget`` = (stored + convected + radiated + conducted) /
heat_input_energy (= 1 − P_sound/P_in to the residual, when there are sources).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field

import numpy as np
import xarray as xr
from scipy.spatial import cKDTree

from coupling.case.materials import case_air
from coupling.output import scalars, ugrid
from coupling.output.cf import move_numbers
from dem.ledger import BOTTOM, LID, SIDE, WALLS
from thermal.air import Air
from thermal.conductance import (effective_modulus,
                                 particle_air_conductance, particle_particle_conductance,
                                 particle_wall_conductance)
from thermal.container import ContainerGeometry, ContainerModel, Solid, SurfaceExchange
from thermal.instruments import Probes, ThermalRecorder, bed_probes, bed_top_image, ir_image
from thermal.network import (AmbientLinks, Links, ParticleNetwork, WallLinks,
                             mixing_conductance)
from thermal.ordering import fill_reducing_order
from thermal.solver import ThermalSolver

__all__ = [
    "HeatWindow",
    "HeatSources",
    "heat_sources",
    "PairLinks",
    "WallContacts",
    "SelfDiffusion",
    "InteriorAir",
    "HeatModel",
    "HeatResult",
    "GAP_CUTOFF",
    "SOFTENING_RULE",
    "snapshot_pairs",
    "pair_links",
    "wall_contacts",
    "air_exposure",
    "self_diffusion",
    "interior_air",
    "build_heat_model",
    "outer_exchange",
    "bed_surface_height",
    "run_heat",
    "WALL_FACES",
]

GAP_CUTOFF = 0.1                    # link pairs with surface gap < 0.1 min(R_i, R_j)
SOFTENING_RULE = "equal_force"      # see the module docstring (thermal.conductance.SOFTENING_RULES)
SAMPLE_EVERY = 60.0                 # s, thermometer sampling interval
BED_SURFACE_QUANTILE = 0.95         # bed surface: this quantile of z + R, mean over snapshots
HEAD_SPACE_NUSSELT = 1.0            # still air in the head space (Ra < 1708), see docstring
AIR_FACE_SEGMENTS = 16              # rings on the lid, bands on the wetted side wall
RELINEARISE_TOL = 0.15              # solver default 0.05: same T to 4e-8 K, half the factorisations
MIN_EXPOSURE = 1e-6                 # exposures below this get no air link
WALL_FACES = WALLS                         # order of HeatWindow.wall_power's columns (the DEM's)
OUTER_FACE_OF = {"bottom": "outer_bottom", "side": "outer_side", "top": "outer_top"}  # case key -> FEM face


def _f64(x) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(x, dtype=np.float64))


# ------------------------------------------------------------------------ inputs

@dataclass(frozen=True)
class HeatWindow:
    """What the heat stage takes from the DEM analysis window (SI units)."""

    positions: np.ndarray      # (K, N, 3) m, K snapshots, container frame: axis at x=y=0, bottom at z=0
    times: np.ndarray          # (K,) s
    radius: np.ndarray         # (N,) m
    particle_power: np.ndarray  # (N,) W, heat booked to each particle, mean over the window
    wall_power: np.ndarray     # (N, 3) W, heat booked to the wall at each particle's contacts
                               # with bottom, side, lid (the wall's share)
    input_power: float         # W, mean input power of the window (ledger)
    stiffness_scale: float     # E_sim / E_real of the DEM
    acoustic_power: float = 0.0  # W, sound radiated to the room over the window / its duration

    def __post_init__(self):
        x = _f64(self.positions)
        if x.ndim == 2:
            x = x[None]
        if x.ndim != 3 or x.shape[2] != 3 or x.shape[0] < 1 or x.shape[1] < 1:
            raise ValueError(f"HeatWindow.positions: shape {x.shape}, must be (K, N, 3) with K, N >= 1")
        k, n, _ = x.shape
        t = _f64(self.times).ravel()
        if t.shape != (k,):
            raise ValueError(f"HeatWindow.times: {t.size} entries for {k} snapshots")
        if k > 1 and np.any(np.diff(t) <= 0.0):
            raise ValueError("HeatWindow.times: must increase strictly")
        def shaped(name, shape):
            a = np.asarray(getattr(self, name), float)
            try:
                return _f64(np.broadcast_to(a, shape))
            except ValueError:
                raise ValueError(f"HeatWindow.{name}: shape {a.shape}, must be {shape} "
                                 f"(or broadcast to it)") from None

        r = shaped("radius", (n,))
        p = shaped("particle_power", (n,))
        w = shaped("wall_power", (n, 3))
        for name, a in (("positions", x), ("times", t), ("radius", r), ("particle_power", p),
                        ("wall_power", w)):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"HeatWindow.{name}: must be finite")
        if np.any(r <= 0.0):
            raise ValueError("HeatWindow.radius: must be > 0 m")
        if not math.isfinite(float(self.input_power)):
            raise ValueError(f"HeatWindow.input_power = {self.input_power}: must be finite (W)")
        if not (float(self.stiffness_scale) > 0.0 and math.isfinite(float(self.stiffness_scale))):
            raise ValueError(f"HeatWindow.stiffness_scale = {self.stiffness_scale}: must be > 0")
        if not (float(self.acoustic_power) >= 0.0 and math.isfinite(float(self.acoustic_power))):
            raise ValueError(f"HeatWindow.acoustic_power = {self.acoustic_power}: must be finite and >= 0 W")
        for name, a in (("positions", x), ("times", t), ("radius", r), ("particle_power", p),
                        ("wall_power", w)):
            object.__setattr__(self, name, a)
        object.__setattr__(self, "input_power", float(self.input_power))
        object.__setattr__(self, "stiffness_scale", float(self.stiffness_scale))
        object.__setattr__(self, "acoustic_power", float(self.acoustic_power))

    @property
    def n(self) -> int:
        return self.positions.shape[1]

    @property
    def k(self) -> int:
        return self.positions.shape[0]

    @property
    def span(self) -> float:
        """Δt between the first and the last snapshot, s."""
        return float(self.times[-1] - self.times[0])

    @property
    def mean_positions(self) -> np.ndarray:
        """(N, 3) time-mean positions over the snapshots, m."""
        return self.positions.mean(axis=0)

    @property
    def booked_power(self) -> float:
        """Σ particle_power + Σ wall_power: the heat rate the DEM booked, W."""
        return float(self.particle_power.sum() + self.wall_power.sum())


# ------------------------------------------------------------------------ sources

@dataclass(frozen=True)
class HeatSources:
    """The heat run's sources (W): the window's per-body booking scaled to the dissipated part
    of the input work (module docstring, **Sources**). ``scale`` = dissipated / booked;
    ``reason`` says why there are none (then every source is 0 and ``scale`` is NaN), else "".
    """

    particle_power: np.ndarray   # (N,) W
    wall_power: np.ndarray       # (N, 3) W
    booked_power: float          # W, Σ of the window's booking
    dissipated_power: float      # W, input_power − acoustic_power
    scale: float
    reason: str = ""

    @property
    def total(self) -> float:
        return float(self.particle_power.sum() + self.wall_power.sum())


def heat_sources(window: HeatWindow) -> HeatSources:
    """Scale the window's per-body heat booking so that it sums to the input power less the
    radiated sound; none (with the reason) where that is not positive or nothing was booked."""
    booked = window.booked_power
    dissipated = window.input_power - window.acoustic_power
    reason = ""
    if not window.input_power > 0.0:
        reason = (f"input power {window.input_power:.6g} W <= 0: the window did no work on the bed, "
                  "so there is no steady dissipation to heat with")
    elif not dissipated > 0.0:
        reason = (f"radiated sound {window.acoustic_power:.6g} W >= input power {window.input_power:.6g} W: "
                  "nothing left to dissipate")
    elif not booked > 0.0:
        reason = f"the window booked no heat ({booked:.6g} W): no split between the bodies to scale"
    if reason:
        return HeatSources(np.zeros(window.n), np.zeros((window.n, 3)), booked, dissipated, math.nan, reason)
    scale = dissipated / booked
    return HeatSources(window.particle_power * scale, window.wall_power * scale, booked, dissipated, scale)


# ------------------------------------------------------------------------ links

@dataclass(frozen=True)
class PairLinks:
    """Particle pairs linked in at least one snapshot, with snapshot-averaged conductances.

    ``conductance`` = ``solid`` + ``gas`` (W/K), means over all K snapshots (0 where the
    pair is beyond the cutoff); ``fraction`` the fraction of snapshots in which it is linked,
    ``contact_fraction`` in which it overlaps; ``distance`` the mean centre distance over the
    snapshots in which it is linked (m). ``neighbours`` (K, N): links per particle per snapshot."""

    i: np.ndarray
    j: np.ndarray
    conductance: np.ndarray
    solid: np.ndarray
    gas: np.ndarray
    fraction: np.ndarray
    contact_fraction: np.ndarray
    distance: np.ndarray
    neighbours: np.ndarray

    def __len__(self) -> int:
        return self.i.size


@dataclass(frozen=True)
class WallContacts:
    """Particle–wall links (snapshot-averaged, W/K) with their contact points (m) on the
    inner faces; ``face`` indexes :data:`WALL_FACES`. ``touching`` (K, N, 3): whether the
    particle was within the cutoff of bottom, side, lid in each snapshot."""

    particle: np.ndarray
    face: np.ndarray
    r: np.ndarray
    z: np.ndarray
    conductance: np.ndarray
    solid: np.ndarray
    gas: np.ndarray
    fraction: np.ndarray
    touching: np.ndarray

    def __len__(self) -> int:
        return self.particle.size


def _moduli(case, stiffness_scale: float):
    pm, wm = case.particle_material, case.wall_material
    e_pp = float(effective_modulus(pm.youngs_modulus, pm.poisson_ratio,
                                   pm.youngs_modulus, pm.poisson_ratio))
    e_pw = float(effective_modulus(pm.youngs_modulus, pm.poisson_ratio,
                                   wm.youngs_modulus, wm.poisson_ratio))
    return e_pp, e_pw


def _snapshot_pairs(x: np.ndarray, radius: np.ndarray, gap_cutoff: float):
    """Pairs (i < j) with surface gap < gap_cutoff min(R_i, R_j): i, j, centre distance."""
    reach = 2.0 * float(radius.max()) * (1.0 + gap_cutoff)
    p = cKDTree(x).query_pairs(reach, output_type="ndarray")
    if p.size == 0:
        e = np.zeros(0, np.int64)
        return e, e, np.zeros(0)
    i, j = p[:, 0].astype(np.int64), p[:, 1].astype(np.int64)
    swap = i > j
    i, j = np.where(swap, j, i), np.where(swap, i, j)
    dist = np.linalg.norm(x[i] - x[j], axis=1)
    gap = dist - radius[i] - radius[j]
    keep = gap < gap_cutoff * np.minimum(radius[i], radius[j])
    return i[keep], j[keep], dist[keep]


def snapshot_pairs(window: HeatWindow, gap_cutoff: float = GAP_CUTOFF) -> list:
    """Per snapshot: (i, j, centre distance) of the pairs within the link cutoff."""
    return [_snapshot_pairs(x, window.radius, gap_cutoff) for x in window.positions]


def pair_links(window: HeatWindow, case, *, gap_cutoff: float = GAP_CUTOFF,
               rule: str = SOFTENING_RULE, air: Air | None = None,
               pairs: list | None = None) -> PairLinks:
    """Particle–particle conductances averaged over the window's snapshots (see module doc);
    ``pairs``: :func:`snapshot_pairs` if already computed."""
    air = air if air is not None else case_air(case).thermal
    n, radius = window.n, window.radius
    k_p = case.particle_material.thermal_conductivity
    e_real, _ = _moduli(case, window.stiffness_scale)
    e_sim = window.stiffness_scale * e_real
    keys, hs, hg, dist, touch = [], [], [], [], []
    neighbours = np.zeros((window.k, n), np.int64)
    if pairs is None:
        pairs = snapshot_pairs(window, gap_cutoff)
    for s in range(window.k):
        i, j, d = pairs[s]
        if i.size:
            cc = particle_particle_conductance(radius[i], radius[j], radius[i] + radius[j] - d,
                                               k_p, k_p, air, e_sim=e_sim, e_real=e_real,
                                               rule=rule)
            keys.append(i * n + j)
            hs.append(cc.solid)
            hg.append(cc.gas)
            dist.append(d)
            touch.append((radius[i] + radius[j] - d) > 0.0)
            neighbours[s] = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    if not keys:
        e, z = np.zeros(0, np.int64), np.zeros(0)
        return PairLinks(e, e, z, z, z, z, z, z, neighbours)
    keys = np.concatenate(keys)
    uniq, inv = np.unique(keys, return_inverse=True)
    m = uniq.size
    kk = float(window.k)
    count = np.bincount(inv, minlength=m).astype(float)
    solid = np.bincount(inv, weights=np.concatenate(hs), minlength=m) / kk
    gas = np.bincount(inv, weights=np.concatenate(hg), minlength=m) / kk
    contact = np.bincount(inv, weights=np.concatenate(touch).astype(float), minlength=m) / kk
    mean_d = np.bincount(inv, weights=np.concatenate(dist), minlength=m) / count
    return PairLinks(i=uniq // n, j=uniq % n, conductance=solid + gas, solid=solid, gas=gas,
                     fraction=count / kk, contact_fraction=contact, distance=mean_d,
                     neighbours=neighbours)


def _wall_overlaps(x: np.ndarray, radius: np.ndarray, case) -> np.ndarray:
    """(N, 3) overlaps with bottom, side, lid (m; negative: gap; -inf: no lid)."""
    c = case.container
    rr = np.hypot(x[:, 0], x[:, 1])
    out = np.empty((x.shape[0], 3))
    out[:, BOTTOM] = radius - x[:, 2]
    out[:, SIDE] = rr + radius - c.inner_radius
    out[:, LID] = x[:, 2] + radius - c.inner_height if c.lid else -np.inf
    return out


def wall_contacts(window: HeatWindow, case, *, gap_cutoff: float = GAP_CUTOFF,
                  rule: str = SOFTENING_RULE, air: Air | None = None) -> WallContacts:
    """Particle–wall conductances averaged over the snapshots, with their mean contact
    points on the inner faces (conductance-weighted)."""
    air = air if air is not None else case_air(case).thermal
    c = case.container
    n, radius = window.n, window.radius
    k_p = case.particle_material.thermal_conductivity
    k_w = case.wall_material.thermal_conductivity
    _, e_real = _moduli(case, window.stiffness_scale)
    e_sim = window.stiffness_scale * e_real
    touching = np.zeros((window.k, n, 3), bool)
    h_s = np.zeros((n, 3))
    h_g = np.zeros((n, 3))
    wr = np.zeros((n, 3))        # Σ H × contact coordinate along the face
    for s in range(window.k):
        x = window.positions[s]
        ov = _wall_overlaps(x, radius, case)
        near = ov > -gap_cutoff * radius[:, None]
        touching[s] = near
        p, f = np.nonzero(near)
        if p.size == 0:
            continue
        cc = particle_wall_conductance(radius[p], ov[p, f], k_p, k_w, air, e_sim=e_sim,
                                       e_real=e_real, rule=rule)
        h = cc.total
        rr = np.minimum(np.hypot(x[p, 0], x[p, 1]), c.inner_radius)
        zz = np.clip(x[p, 2], 0.0, c.inner_height)
        coord = np.where(f == SIDE, zz, rr)       # along the face: z on the side, r otherwise
        np.add.at(h_s, (p, f), cc.solid)
        np.add.at(h_g, (p, f), cc.gas)
        np.add.at(wr, (p, f), h * coord)
    kk = float(window.k)
    frac = touching.mean(axis=0)
    p, f = np.nonzero(frac > 0.0)
    tot = h_s[p, f] + h_g[p, f]
    coord = np.where(tot > 0.0, wr[p, f] / np.where(tot > 0.0, tot, 1.0), 0.0)
    r = np.where(f == SIDE, c.inner_radius, coord)
    z = np.where(f == BOTTOM, 0.0, np.where(f == SIDE, coord, c.inner_height))
    return WallContacts(particle=p.astype(np.int64), face=f.astype(np.int64), r=r, z=z,
                        conductance=tot / kk, solid=h_s[p, f] / kk, gas=h_g[p, f] / kk,
                        fraction=frac[p, f], touching=touching)


def air_exposure(window: HeatWindow, case, *, gap_cutoff: float = GAP_CUTOFF,
                 pairs: list | None = None) -> np.ndarray:
    """Fraction (0…1) of each particle's surface open to the head space or in flight, mean
    over the snapshots. Per snapshot, the upper half of particle i is covered if a particle j
    with a surface gap below R_i lies within 60° of the upward vertical (z_j − z_i > ½ the
    centre distance), or the lid is closer than R_i; the lower half likewise downwards and the
    bottom. Each open half counts ½.

    ``pairs`` (:func:`snapshot_pairs`) only speed it up: a particle covered by a linked
    neighbour needs no wider search."""
    n, radius = window.n, window.radius
    out = np.zeros(n)
    reach = 3.0 * float(radius.max())
    for s in range(window.k):
        x = window.positions[s]
        i, j, d = pairs[s] if pairs is not None else _snapshot_pairs(x, radius, gap_cutoff)
        dz = x[j, 2] - x[i, 2]
        j_up, j_down = dz > 0.5 * d, -dz > 0.5 * d        # j above i, j below i
        wall = _wall_overlaps(x, radius, case) > -radius[:, None]     # wall gap < R_i
        up_cov = wall[:, 2].copy()
        down_cov = wall[:, 0].copy()
        up_cov[i[j_up]] = True
        up_cov[j[j_down]] = True
        down_cov[i[j_down]] = True
        down_cov[j[j_up]] = True
        cand = np.nonzero(~up_cov | ~down_cov)[0]
        if cand.size:
            m = cKDTree(x[cand]).sparse_distance_matrix(cKDTree(x), reach, output_type="ndarray")
            ci, cj, dist = cand[m["i"]], m["j"], m["v"]
            near = (ci != cj) & (dist < 2.0 * radius[ci] + radius[cj])     # gap < R_i
            dzc = x[cj, 2] - x[ci, 2]
            up_cov[ci[near & (dzc > 0.5 * dist)]] = True
            down_cov[ci[near & (-dzc > 0.5 * dist)]] = True
        out += 0.5 * ~up_cov + 0.5 * ~down_cov
    return out / window.k


@dataclass(frozen=True)
class SelfDiffusion:
    """Self-diffusion estimate of the window (m²/s)."""

    d_self: float          # ⟨|Δr − collective|²⟩ / (6 Δt), as measured
    d_max: float           # cap: a bed fully scrambled within the window
    d_used: float          # min(d_self, d_max): what the mixing links get
    msd: float             # m², mean squared displacement after removing collective motion
    span: float            # s, Δt between the first and last snapshot


def self_diffusion(window: HeatWindow) -> SelfDiffusion:
    """D_self = ⟨|Δr|²⟩/(6 Δt) between the first and the last snapshot, after removing the
    mean displacement and a uniform vertical dilation (module docstring); capped at
    2 Σ Var(x)/(6 Δt). One snapshot, or a zero span: 0."""
    span = window.span
    x0, x1 = window.positions[0], window.positions[-1]
    if window.k < 2 or not span > 0.0:
        return SelfDiffusion(0.0, 0.0, 0.0, 0.0, span)
    dr = x1 - x0
    dr = dr - dr.mean(axis=0)
    z = x0[:, 2] - x0[:, 2].mean()
    var_z = float(z @ z)
    if var_z > 0.0:
        dr[:, 2] -= (float(z @ dr[:, 2]) / var_z) * z
    msd = float(np.mean(np.sum(dr * dr, axis=1)))
    d_self = msd / (6.0 * span)
    xm = window.mean_positions
    d_max = 2.0 * float(np.sum(xm.var(axis=0))) / (6.0 * span)
    return SelfDiffusion(d_self, d_max, min(d_self, d_max), msd, span)


@dataclass(frozen=True)
class InteriorAir:
    """The lumped air of a closed cup: capacity (J/K), the inner-face points it wets (m) and
    their conductances (W/K), the head-space coefficient (W/(m² K)) and geometry (m)."""

    capacity: float
    volume: float
    r: np.ndarray
    z: np.ndarray
    conductance: np.ndarray
    h_inner: float
    bed_surface: float
    layer: float
    rayleigh_per_kelvin: float

    @property
    def wetted_area(self) -> float:
        return float(self.conductance.sum() / self.h_inner) if self.h_inner > 0 else 0.0


def bed_surface_height(window: HeatWindow) -> float:
    """Bed surface z_s: mean over the snapshots of the 95th percentile of z + R, m."""
    top = window.positions[:, :, 2] + window.radius[None, :]
    return float(np.mean(np.quantile(top, BED_SURFACE_QUANTILE, axis=1)))


def interior_air(case, window: HeatWindow, air: Air | None = None,
                 segments: int = AIR_FACE_SEGMENTS) -> InteriorAir:
    """The closed cup's air node (module docstring)."""
    air = air if air is not None else case_air(case).thermal
    c = case.container
    R, H = c.inner_radius, c.inner_height
    v_part = float(np.sum(4.0 / 3.0 * math.pi * window.radius**3))
    v_in = math.pi * R * R * H
    volume = max(v_in - v_part, 1e-3 * v_in)
    c_v = air.heat_capacity / air.gamma
    z_s = min(max(bed_surface_height(window), 0.0), H)
    layer = min(max(H - z_s, 2.0 * float(window.radius.mean())), H)
    h_in = HEAD_SPACE_NUSSELT * air.conductivity / (0.5 * layer)
    ra = (case.dem.gravity if case.dem.gravity > 0 else 9.79) * air.expansion * layer**3 / (
        air.kinematic_viscosity * air.diffusivity)
    edges = np.sqrt(np.linspace(0.0, R * R, segments + 1))     # equal-area rings
    r_lid = 0.5 * (edges[1:] + edges[:-1])
    a_lid = math.pi * np.diff(edges**2)
    rr, zz, aa = [r_lid], [np.full(segments, H)], [a_lid]
    if H - z_s > 0.0:
        zb = np.linspace(z_s, H, segments + 1)
        rr.append(np.full(segments, R))
        zz.append(0.5 * (zb[1:] + zb[:-1]))
        aa.append(2.0 * math.pi * R * np.diff(zb))
    r, z, a = np.concatenate(rr), np.concatenate(zz), np.concatenate(aa)
    return InteriorAir(capacity=air.density * c_v * volume, volume=volume, r=r, z=z,
                       conductance=h_in * a, h_inner=h_in, bed_surface=z_s, layer=layer,
                       rayleigh_per_kelvin=ra)


# ------------------------------------------------------------------------ the model

@dataclass
class HeatModel:
    """Everything the solver needs, and what it was built from (for inspection and tests).

    ``network``, ``wall_links`` and ``particle_source`` are in the solver's node numbering:
    particle p is node ``node_of_particle[p]`` (a fill-reducing order,
    :func:`thermal.ordering.fill_reducing_order`), the air node (only under a lid) is node N. Everything else
    is indexed by particle."""

    network: ParticleNetwork
    container: ContainerModel
    wall_links: WallLinks                # particle–wall links, then air-node links
    particle_source: np.ndarray          # W per network node (solver numbering)
    wall_source: np.ndarray              # W per container dof
    n_particles: int
    air_node: int | None                 # node index of the air node, None without a lid
    node_of_particle: np.ndarray         # (N,) solver node of each particle
    pairs: PairLinks
    walls: WallContacts
    mixing: np.ndarray                   # W/K, mixing conductance on each pair (0 if D = 0)
    diffusion: SelfDiffusion
    exposure: np.ndarray                 # (N,) 1
    air_conductance: np.ndarray          # (N,) W/K, particle–air links (0 where unexposed)
    air: InteriorAir | None
    probes: Probes
    particle_capacity: np.ndarray        # (N,) J/K
    mean_positions: np.ndarray           # (N, 3) m
    final_positions: np.ndarray          # (N, 3) m, last snapshot
    sources: HeatSources | None = None   # what particle_source and wall_source were made from
    gap_cutoff: float = GAP_CUTOFF       # link cutoff used, fraction of the smaller radius
    rule: str = SOFTENING_RULE           # softening rule used
    timings: dict = field(default_factory=dict)

    @property
    def n_mixing_links(self) -> int:
        return int(np.count_nonzero(self.mixing))

    @property
    def bed_heat_capacity(self) -> float:
        return float(self.particle_capacity.sum())


def _container(case, element_size: float, wall_elements: int) -> ContainerModel:
    c, wm = case.container, case.wall_material
    for name in ("thermal_conductivity", "density", "heat_capacity", "emissivity"):
        if getattr(wm, name) is None:
            raise ValueError(f"materials.{wm.name}.{name}: required by the heat stage")
    geom = ContainerGeometry(inner_radius=c.inner_radius, inner_height=c.inner_height,
                             wall_thickness=c.wall_thickness, lid=c.lid)
    solid = Solid(conductivity=wm.thermal_conductivity, density=wm.density,
                  heat_capacity=wm.heat_capacity, emissivity=wm.emissivity)
    return ContainerModel(geom, solid, element_size=element_size, wall_elements=wall_elements,
                          exchange=outer_exchange(case.thermal))


def outer_exchange(th) -> dict:
    """The case's outer boundaries (``thermal.bottom``, ``.side``, ``.top``) as
    :class:`thermal.container.SurfaceExchange` per outer face; "room" faces keep the model's
    default (natural convection + radiation)."""
    out = {}
    for key, face in OUTER_FACE_OF.items():
        kind = getattr(th, key)
        if kind == "insulated":
            out[face] = SurfaceExchange(None, 0.0)
        elif kind == "shaker":
            out[face] = SurfaceExchange(None, 0.0, contact=th.contact_conductance,
                                        contact_temperature=th.shaker_temperature)
    return out


def _wall_source(case, window: HeatWindow, container: ContainerModel,
                 w: np.ndarray | None = None) -> np.ndarray:
    """Point loads (W per dof) of the wall heat ``w`` ((N, 3) W; default the window's)."""
    c = case.container
    w = window.wall_power if w is None else w
    if not c.lid and np.any(window.wall_power[:, LID] != 0.0):
        raise ValueError("HeatWindow.wall_power[:, 2] (lid): must be 0 when container.lid = false")
    xm = window.mean_positions
    rr = np.minimum(np.hypot(xm[:, 0], xm[:, 1]), c.inner_radius)
    zz = np.clip(xm[:, 2], 0.0, c.inner_height)
    # the DEM books heat per wall (dem.ledger.WALLS); the container model takes points (r, z)
    # and finds its own face (thermal.container.INNER_FACES, another order): each DEM wall's
    # points lie on the face of the same name
    points = {BOTTOM: (rr, np.zeros(window.n)),                  # inner_bottom
              SIDE: (np.full(window.n, c.inner_radius), zz),     # inner_side
              LID: (rr, np.full(window.n, c.inner_height))}      # inner_lid
    load = np.zeros(container.n)
    for f in sorted(points):  # in WALLS order: the floating-point sum depends on it
        pts_r, pts_z = points[f]
        nz = np.nonzero(w[:, f])[0]
        if nz.size:
            load += container.point_load(pts_r[nz], pts_z[nz], w[nz, f])
    return load


def build_heat_model(case, window: HeatWindow, *, gap_cutoff: float = GAP_CUTOFF,
                     rule: str = SOFTENING_RULE, element_size: float = 2.0e-3,
                     wall_elements: int = 3) -> HeatModel:
    """Network, container, links and sources for the heat run (module docstring)."""
    if window.n != case.particles.count:
        # a packing file may make them differ only if the case was resolved otherwise
        raise ValueError(f"HeatWindow has {window.n} particles, the case {case.particles.count}")
    pm = case.particle_material
    for name in ("thermal_conductivity", "density", "heat_capacity"):
        if getattr(pm, name) is None:
            raise ValueError(f"materials.{pm.name}.{name}: required by the heat stage")
    t0 = _time.perf_counter()
    air = case_air(case).thermal
    n = window.n
    cap = pm.density * 4.0 / 3.0 * math.pi * window.radius**3 * pm.heat_capacity
    near = snapshot_pairs(window, gap_cutoff)
    pairs = pair_links(window, case, gap_cutoff=gap_cutoff, rule=rule, air=air, pairs=near)
    walls = wall_contacts(window, case, gap_cutoff=gap_cutoff, rule=rule, air=air)
    exposure = air_exposure(window, case, gap_cutoff=gap_cutoff, pairs=near)
    diffusion = self_diffusion(window)

    # mixing on the averaged neighbour links, weighted by the fraction of snapshots linked
    if diffusion.d_used > 0.0 and len(pairs):
        z_w = (np.bincount(pairs.i, weights=pairs.fraction, minlength=n)
               + np.bincount(pairs.j, weights=pairs.fraction, minlength=n))
        mixing = pairs.fraction * mixing_conductance(pairs.i, pairs.j, pairs.distance, cap,
                                                     diffusion.d_used, z=np.maximum(z_w, 1e-300))
    else:
        mixing = np.zeros(len(pairs))

    h_air = exposure * particle_air_conductance(2.0 * window.radius, air)
    exposed = np.nonzero(exposure > MIN_EXPOSURE)[0]
    # solver numbering: particles in a fill-reducing order, then the air node
    order = fill_reducing_order(window.mean_positions, pairs.i, pairs.j)
    node_of = np.empty(n, np.int64)
    node_of[order] = np.arange(n)
    t_links = _time.perf_counter() - t0
    links = Links(node_of[pairs.i], node_of[pairs.j], pairs.conductance + mixing)
    wl_p, wl_r, wl_z, wl_h = [node_of[walls.particle]], [walls.r], [walls.z], [walls.conductance]
    if case.container.lid:
        head = interior_air(case, window, air)
        air_node = n
        capacity = np.concatenate([cap[order], [head.capacity]])
        links = links + Links(node_of[exposed], np.full(exposed.size, air_node), h_air[exposed])
        network = ParticleNetwork(capacity, links)
        wl_p.append(np.full(head.r.size, air_node))
        wl_r.append(head.r)
        wl_z.append(head.z)
        wl_h.append(head.conductance)
    else:
        head, air_node = None, None
        network = ParticleNetwork(cap[order], links,
                                  AmbientLinks(node_of[exposed], h_air[exposed]))
    wall_links = WallLinks(np.concatenate(wl_p), np.concatenate(wl_r), np.concatenate(wl_z),
                           np.concatenate(wl_h))
    t1 = _time.perf_counter()
    container = _container(case, element_size, wall_elements)
    sources = heat_sources(window)
    source = sources.particle_power[order]
    if air_node is not None:
        source = np.concatenate([source, [0.0]])
    wall_source = _wall_source(case, window, container, sources.wall_power)
    xm = window.mean_positions
    probes = bed_probes(xm, float(window.radius.mean()))
    t_cont = _time.perf_counter() - t1
    return HeatModel(network=network, container=container, wall_links=wall_links,
                     particle_source=source, wall_source=wall_source, n_particles=n,
                     air_node=air_node, node_of_particle=node_of, pairs=pairs, walls=walls,
                     mixing=mixing,
                     diffusion=diffusion, exposure=exposure, air_conductance=h_air, air=head,
                     probes=probes, particle_capacity=cap, mean_positions=xm,
                     final_positions=window.positions[-1].copy(), sources=sources,
                     gap_cutoff=gap_cutoff,
                     rule=rule, timings={"links": t_links, "container": t_cont})


# ------------------------------------------------------------------------ the run

@dataclass
class HeatResult:
    """thermal.nc (``thermal``: its numbers as scalar variables, coupling.output.scalars.THERMAL;
    the container's field on a UGRID mesh, coupling.output.ugrid), the energy.nc variables
    (``energy``: name → (dims, data, attrs)), definitions and diagnostics (``attrs``, by the
    names they had as attributes), the final IR map of the outer side
    (``ir_image``, for a PNG) and the model it ran (``model``)."""

    thermal: xr.Dataset
    energy: dict
    attrs: dict
    ir_image: xr.DataArray
    model: HeatModel

    @property
    def final_particle_temperature(self) -> np.ndarray:
        return self.thermal["particle_temperature_final"].values

    def energy_dataset(self) -> xr.Dataset:
        """The energy variables as a Dataset (to merge into energy.nc)."""
        return xr.Dataset({k: (d, v, a) for k, (d, v, a) in self.energy.items()})


def _var(dims, data, units, long_name, **extra):
    return (dims, data, {"units": units, "long_name": long_name, **extra})


def run_heat(case, window: HeatWindow, *, progress=None, sample_every: float = SAMPLE_EVERY,
             model: HeatModel | None = None, relinearise_tol: float = RELINEARISE_TOL,
             ordered: bool = True, **build) -> HeatResult:
    """Build the heat model from the window and integrate ``case.thermal.duration`` seconds.

    ``progress``: optional callable ``progress("heat", step, n_steps, time)`` after every
    step (the pipeline's per-stage bars). ``model``: a prebuilt :func:`build_heat_model`
    (else one is built with the keyword arguments ``build``: gap_cutoff, rule,
    element_size, wall_elements). ``relinearise_tol``: the solver's surface-coefficient
    drift that triggers a refactorisation. ``ordered``: factorise in the model's
    nested-dissection order (``ThermalSolver(ordering="NATURAL")``), else let SuperLU re-order."""
    wall0 = _time.perf_counter()
    if model is None:
        model = build_heat_model(case, window, **build)
    th = case.thermal
    t_inf = th.ambient_temperature
    t1 = _time.perf_counter()
    # the model numbers its nodes by nested dissection: factorising in that order has 15 %
    # less fill than SuperLU's minimum degree and is 2.5-3x faster on the paper's bed
    solver = ThermalSolver(model.network, model.container, model.wall_links,
                           ambient_temperature=t_inf, particle_source=model.particle_source,
                           wall_source=model.wall_source, scheme="bdf2", relinearise_tol=relinearise_tol,
                           air=case_air(case).thermal, ordering="NATURAL" if ordered else "MMD_AT_PLUS_A")
    t_setup = _time.perf_counter() - t1
    recorder = ThermalRecorder(sample_every, probes=model.probes, ir=False,
                               particles=model.node_of_particle, air_node=model.air_node,
                               container_field=True)
    on_step = None if progress is None else (lambda s, k, n: progress("heat", k, n, s.time))
    t2 = _time.perf_counter()
    solver.run(th.duration, th.time_step, recorders=[recorder], on_step=on_step)
    recorder(solver, force=True)
    t_solve = _time.perf_counter() - t2
    t3 = _time.perf_counter()
    thermal, energy, attrs, ir = _outputs(case, window, model, solver, recorder)
    t_out = _time.perf_counter() - t3
    attrs.update({
        "time_links_s": model.timings.get("links", math.nan),
        "time_container_s": model.timings.get("container", math.nan),
        "time_setup_s": t_setup, "time_solve_s": t_solve, "time_outputs_s": t_out,
        "time_total_s": _time.perf_counter() - wall0,
    })
    return HeatResult(thermal=thermal, energy=energy, attrs=attrs, ir_image=ir, model=model)


def _outputs(case, window, model: HeatModel, solver: ThermalSolver, recorder: ThermalRecorder):
    th = case.thermal
    t_inf = th.ambient_temperature
    m = model
    rows = recorder.rows
    col = lambda k: np.array([r[k] for r in rows])
    t = solver.T
    tp = t[m.node_of_particle]
    tc = t[solver.n_particles:]
    c = m.container
    duration = float(solver.time)

    # ---------------------------------------------------------------- books
    b = solver.budget
    theta = solver.theta - solver.theta0
    stored_particles = float(m.particle_capacity @ theta[m.node_of_particle])
    stored_air = float(m.network.capacity[m.air_node] * theta[m.air_node]) \
        if m.air_node is not None else 0.0
    stored_container = b.stored_container
    stored = b.stored
    src = m.sources if m.sources is not None else heat_sources(window)
    p_total = src.total
    generated = p_total * duration
    convected_container = b.convected
    convected_bed = b.ambient                 # open bed surface to the room (0 under a lid)
    convected = convected_container + convected_bed
    radiated = b.radiated
    conducted = b.conducted                   # to the shaker table (0 unless bottom = "shaker")
    residual = generated - stored - convected - radiated - conducted
    share = stored / generated if generated > 0.0 else math.nan
    share_reason = src.reason or ("" if generated > 0.0 else "no heat generated")
    conductance = solver.outer_conductance()
    g_total = float(sum(conductance.values()))
    tau = solver.time_constant()
    ir = ir_image(c, solver.theta[solver.n_particles:])   # from the excess: exact at zero
    ir_rise = float(ir.values.mean())                      # (the start is at T∞)
    ir = ir.copy(data=ir.values + t_inf)
    probe_rise = float(np.mean(m.probes.read(theta[m.node_of_particle])))
    c_bed = m.bed_heat_capacity
    c_cup = c.heat_capacity_total
    paper_bed = c_bed * probe_rise
    paper_cup = c_cup * ir_rise
    paper = paper_bed + paper_cup
    q_in = window.input_power * duration
    alpha_paper = paper / q_in if q_in > 0 else math.nan
    alpha_budget = (stored + convected + radiated + conducted) / q_in if q_in > 0 else math.nan
    scale = max(abs(generated), abs(stored), abs(convected) + abs(radiated) + abs(conducted), 1e-300)

    def e(units, long_name, definition):
        return {"units": units, "long_name": long_name, "definition": definition}

    energy = {
        "heat_generated": ((), generated, e("J", "heat put into the heat model by the sources",
                                            "(input_power - radiated sound power) x thermal duration: the "
                                            "window's per-body booking scaled by heat_source_scale")),
        "heat_source_power": ((), p_total, e("W", "heat rate of the sources",
                                             "input_power (ledger) - acoustic power radiated over the window; "
                                             "0 when that or input_power is <= 0")),
        "heat_booked_power": ((), src.booked_power, e("W", "heat rate the DEM window booked to the bodies",
                                                      "sum particle_power + sum wall_power, window mean")),
        "heat_source_scale": ((), src.scale, e("1", "source scale: heat_source_power / heat_booked_power",
                                               "far from 1: the window released or absorbed stored energy "
                                               "(not steady); NaN without sources")),
        "thermal_share": ((), share, {**e("1", "thermal share: heat still stored at the end of the heat run "
                                           "over the heat generated",
                                           "heat_stored / heat_generated (<= 1); NaN without sources"),
                                      "reason": share_reason}),
        "thermal_time_constant": ((), tau, e("s", "thermal time constant of the damper at the end of the heat run",
                                             "total heat capacity / total outer conductance (natural convection + "
                                             "secant radiation + shaker contact + open-surface air links); "
                                             "inf when insulated")),
        "heat_stored": ((), stored, e("J", "heat stored (particles + interior air + container)",
                                      "sum C (T_end - T_start) over every node and FEM dof (solver)")),
        "heat_stored_particles": ((), stored_particles, e("J", "heat stored in the particles",
                                                          "sum m_i c (T_i,end - T_i,start)")),
        "heat_stored_air": ((), stored_air, e("J", "heat stored in the interior air node",
                                              "rho_air c_v V_air (T_air,end - T_start); 0 without a lid")),
        "heat_stored_container": ((), stored_container, e("J", "heat stored in the container",
                                                          "integral rho c (T_end - T_start) dV (FEM)")),
        "heat_convected": ((), convected, e("J", "heat convected to the room",
                                            "natural convection from the outer faces + (open lid) the bed "
                                            "surface's particle-air links to the room (solver budget)")),
        "heat_convected_container": ((), convected_container, e("J", "heat convected by the container's outer faces",
                                                                "natural convection, solver budget")),
        "heat_convected_bed_surface": ((), convected_bed, e("J", "heat from the open bed surface to the room",
                                                            "particle-air links to ambient; 0 under a lid")),
        "heat_radiated": ((), radiated, e("J", "heat radiated to the room",
                                          "eps sigma (T^4 - T_inf^4) over the outer faces, solver budget")),
        "heat_conducted": ((), conducted, e("J", "heat conducted to the shaker table",
                                            "h_c (T - T_table) over the outer bottom, solver budget; "
                                            "0 unless thermal.bottom = shaker")),
        "heat_budget_residual": ((), residual, e("J", "heat budget residual",
                                                 "heat_generated - heat_stored - heat_convected - heat_radiated "
                                                 "- heat_conducted")),
        "heat_stored_paper": ((), paper, e("J", "heat stored as the paper measures it (Q_H)",
                                           "C_bed x (mean probe rise) + C_container x (mean rise of the "
                                           "outer-side IR map); C_bed = sum m c, C_container = FEM integral rho c dV")),
        "heat_stored_paper_bed": ((), paper_bed, e("J", "paper Q_H, bed part", "C_bed x mean probe rise")),
        "heat_stored_paper_container": ((), paper_cup, e("J", "paper Q_H, container part",
                                                         "C_container x mean rise of the outer-side IR map")),
        "heat_input_energy": ((), q_in, e("J", "input energy over the heat run",
                                          "input_power (window ledger) x thermal duration")),
        "alpha_h_paper": ((), alpha_paper, e("1", "thermal share, paper method (eq. 36)",
                                             "heat_stored_paper / heat_input_energy")),
        "alpha_h_budget": ((), alpha_budget, e("1", "whole heat budget over the input energy of the heat run",
                                               "(heat_stored + heat_convected + heat_radiated + heat_conducted) "
                                               "/ heat_input_energy")),
    }

    # ---------------------------------------------------------------- thermal.nc
    d = m.diffusion
    probe_names = m.probes.names
    variables = {
        "particle_temperature_mean": _var(("time",), col("tp_mean"), "K", "mean particle temperature"),
        "particle_temperature_max": _var(("time",), col("tp_max"), "K", "highest particle temperature"),
        "particle_temperature_min": _var(("time",), col("tp_min"), "K", "lowest particle temperature"),
        "probe_temperature": _var(("time", "probe"), np.array([r["probes"] for r in rows]), "K",
                                  "virtual probe temperature (mean of the 4 particles nearest to the probe point)"),
        "container_temperature_mean": _var(("time",), col("tc_mean"), "K",
                                           "heat-capacity weighted mean container temperature"),
        "outer_surface_temperature_mean": _var(("time",), col("outer_mean"), "K",
                                               "area-weighted mean temperature of the container's outer faces"),
        "ir_surface_temperature_mean": _var(("time",), col("side_mean"), "K",
                                            "area-weighted mean temperature of the outer side wall (IR camera field)"),
        "heat_source": _var(("time",), col("q_source"), "J", "cumulative heat put in by the sources"),
        "heat_stored": _var(("time",), col("q_stored"), "J", "heat stored since the start (whole system)"),
        "heat_convected": _var(("time",), col("q_convected") + col("q_ambient"), "J",
                               "cumulative heat convected to the room (outer faces + open bed surface)"),
        "heat_radiated": _var(("time",), col("q_radiated"), "J", "cumulative heat radiated to the room"),
        "heat_conducted": _var(("time",), col("q_conducted"), "J",
                               "cumulative heat conducted to the shaker table"),
        "power_convected": _var(("time",), col("p_convected") + col("p_ambient"), "W", "convected power"),
        "power_radiated": _var(("time",), col("p_radiated"), "W", "radiated power"),
        "power_conducted": _var(("time",), col("p_conducted"), "W", "power conducted to the shaker table"),
        "power_bed_to_wall": _var(("time",), col("p_bed_to_wall"), "W",
                                  "power from the particles (and interior air) into the container"),
        "particle_temperature_final": _var(("particle",), tp.copy(), "K", "particle temperature at the end"),
        "particle_position": _var(("particle", "component"), m.mean_positions, "m",
                                  "time-mean particle position over the DEM window (container frame)"),
        "particle_source": _var(("particle",), src.particle_power, "W",
                                "heat source of each particle (the window's booking x heat_source_scale)"),
        "particle_air_exposure": _var(("particle",), m.exposure, "1",
                                      "fraction of the particle's surface open to the head space or in flight"),
        "container_temperature_final": (("dof",), tc.copy(), ugrid.on_nodes(
            {"units": "K", "long_name": "container temperature at the FEM nodes at the end"})),
        # every sample of the field (121 x 861 doubles, 0.8 MB, for the paper's cup over 2 h):
        # container.pvd's frames; its last row is container_temperature_final, bit for bit
        "container_temperature": (("time", "dof"), np.stack([r["container"] for r in rows]), ugrid.on_nodes(
            {"units": "K", "long_name": "container temperature at the FEM nodes"})),
        **ugrid.mesh_variables(c.doflocs, c.basis.element_dofs),
        "ir_outer_side": (ir.dims, ir.values, dict(ir.attrs)),
        "self_diffusion": _var((), d.d_self, "m2 s-1", "particle self-diffusion coefficient of the DEM window",
                               definition="<|dr - collective|^2>/(6 dt), first to last snapshot"),
        "self_diffusion_used": _var((), d.d_used, "m2 s-1", "self-diffusion coefficient of the mixing links",
                                    definition="min(self_diffusion, 2 sum Var(x)/(6 dt))"),
    }
    if m.air_node is not None:
        variables["air_temperature"] = _var(("time",), col("air"), "K", "interior air temperature (closed lid)")
    top = bed_top_image(m.final_positions, window.radius, tp)
    variables["ir_bed_top"] = (("y", "x"), top.values, dict(top.attrs))
    variables["ir_bed_top_mean"] = _var((), float(np.nanmean(top.values)), "K",
                                        "mean of the lid-open bed-top view (paper's IR camera)")
    coords = {
        "time": ("time", col("time"), {"units": "s", "long_name": "time since the heat run started"}),
        "probe": ("probe", probe_names, {"long_name": "probe name"}),
        "probe_point": (("probe", "component"), m.probes.points, {"units": "m", "long_name": "probe position"}),
        "particle": ("particle", np.arange(m.n_particles), {"long_name": "particle index"}),
        "component": ("component", ["x", "y", "z"]),
        "height": ir["height"].variable, "angle": ir["angle"].variable,
        "y": top["y"].variable, "x": top["x"].variable,
        "r": ("dof", c.doflocs[0], {"units": "m", "long_name": "radius of the FEM node"}),
        "z": ("dof", c.doflocs[1], {"units": "m", "long_name": "height of the FEM node"}),
    }
    attrs = {
        "ambient_temperature": t_inf, "duration": duration, "time_step": th.time_step,
        "scheme": "bdf2", "softening_rule": m.rule,
        "stiffness_scale": window.stiffness_scale,
        "gap_cutoff": m.gap_cutoff, "snapshots": window.k, "window_span_s": window.span,
        "particles": m.n_particles, "pair_links": len(m.pairs), "wall_contact_links": len(m.walls),
        "mixing_links": m.n_mixing_links, "air_links": int(np.count_nonzero(m.exposure > MIN_EXPOSURE)),
        "air_node": int(m.air_node is not None),
        "self_diffusion_m2_s": d.d_self, "self_diffusion_cap_m2_s": d.d_max,
        "self_diffusion_used_m2_s": d.d_used,
        "mixing_conductivity_W_mK": float(d.d_used * c_bed / max(
            math.pi * case.container.inner_radius**2 * bed_surface_height(window), 1e-300)),
        "mean_coordination": float(2.0 * m.pairs.fraction.sum() / m.n_particles),
        "mean_contact_coordination": float(2.0 * m.pairs.contact_fraction.sum() / m.n_particles),
        "bed_heat_capacity_J_K": c_bed, "container_heat_capacity_J_K": c_cup,
        "container_dofs": int(c.n), "unknowns": int(solver.n),
        "factorizations": int(solver.n_factorizations),
        "heat_budget_relative_residual": abs(residual) / scale,
        "solver_relative_residual": float(b.relative_residual),
        "input_power_W": window.input_power, "source_power_W": p_total,
        "acoustic_power_W": window.acoustic_power, "booked_power_W": src.booked_power,
        "source_scale": src.scale, "thermal_share_reason": share_reason,
        "thermal_time_constant_s": tau, "heat_capacity_total_J_K": solver.heat_capacity,
        "outer_conductance_W_K": g_total,
        **{f"outer_conductance_{k}_W_K": v for k, v in conductance.items()},
        "boundary_bottom": th.bottom, "boundary_side": th.side, "boundary_top": th.top,
        **({"contact_conductance_W_m2K": th.contact_conductance,
            "shaker_temperature_K": th.shaker_temperature} if th.bottom == "shaker" else {}),
        "alpha_h_paper_definition": "heat_stored_paper / (input_power x duration), paper eq. 36 with Q the input energy",
        "alpha_h_budget_definition": "(heat_stored + heat_convected + heat_radiated + heat_conducted) / "
                                     "(input_power x duration)",
        "thermal_share_definition": "heat_stored / heat_generated, heat_generated = (input_power - "
                                    "radiated sound power) x duration",
        "heat_stored_paper_definition": "bed heat capacity x mean probe rise + container heat capacity x "
                                        "mean rise of the outer-side IR map (paper: IR camera + two probes)",
    }
    if m.air is not None:
        attrs.update({"air_capacity_J_K": m.air.capacity, "air_volume_m3": m.air.volume,
                      "air_h_inner_W_m2K": m.air.h_inner, "air_wetted_area_m2": m.air.wetted_area,
                      "bed_surface_m": m.air.bed_surface, "head_space_m": m.air.layer,
                      "head_space_rayleigh_per_K": m.air.rayleigh_per_kelvin})
    thermal = move_numbers(xr.Dataset(variables, coords=coords,
                                      attrs={k: v for k, v in attrs.items()
                                             if not k.endswith("_definition")} | {
                                          "description": "graindamp heat stage (coupling.stages.heat)"}),
                           scalars.THERMAL)
    return thermal, energy, attrs, ir

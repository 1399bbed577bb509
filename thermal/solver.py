"""Implicit long-time solver for particles + container: one sparse SPD system.

Unknowns: the excess temperatures θ = T − T∞ of [particles (N), container FEM dofs], K.
With the capacity matrix M = diag(C) ⊕ M_c, the conduction operator K (network Laplacian +
ambient links ⊕ FEM conduction, plus the particle–wall couplings) and the outer-face
exchange F_surface, the semi-discrete system is

    M dθ/dt = −K θ − F_surface(θ) + Q_sources

Time schemes, both A- and L-stable (BDF2's roots → 0 as λΔt → ∞), so Δt = 600 s on a PMMA
wall with t²/α ≈ 230 s damps rather than rings:

* backward Euler:  M (θ¹ − θ⁰)/Δt = F(θ¹)
* BDF2:            M (3θ¹ − 4θ⁰ + θ⁻¹)/(2Δt) = F(θ¹), started with one backward-Euler
  step, and restarted with one after every change of sources, links or Δt.

BDF2 is not monotone for large λΔt: at Δt = 600 s a transient overshoots by ~1 % of the
rise (measured, tests/thermal/test_solver.py); BE never does. The biquadratic wall under
point loads can dip below T∞ by ~3e-4 of the rise at Δt = 1 s (a spatial, not a temporal,
effect: mass lumping does not remove it); none at Δt ≥ 10 s.

The matrix γM/Δt + K + S (γ = 1 or 3/2) is symmetric positive definite; it is factorised
once (SuperLU, symmetric mode, minimum degree on AᵀA+A) and the factors are reused for
every step while links, Δt and the surface linearisation are unchanged (the BE start-up
factor is kept too, so a change of sources alone costs no factorisation).

Nonlinear surfaces, linearised per step without refactorising
-------------------------------------------------------------
Radiation εσ(T⁴ − T∞⁴) and natural convection h(ΔT̄)(T − T∞) are evaluated at a
linearisation point T* every step: F(T) ≈ F(T*) + J̃ (T − T*), where T* = Tⁿ for BE and
the second-order extrapolation 2Tⁿ − Tⁿ⁻¹ for BDF2 (so T¹ − T* = O(Δt²) and BDF2 keeps
its order). Only the right-hand side carries F(T*); the matrix carries J̃ = h_ref + 4εσT_ref³
with a reference state frozen at the last refactorisation. When a face's coefficient
drifts by more than ``relinearise_tol`` (default 5 %) from the frozen one, J̃ is renewed and
the matrix refactorised (a typical 2 h heating run refactorises about ten times). A
stale J̃ costs neither order nor stability: the error term is
(J − J̃)(T¹ − T*) = O(Δt²) per step, and the iteration is stable for any Δt while
0 < J < 2J̃ (J/J̃ ≤ 1.25 for h ∝ ΔT^{1/4}, ≈ 1 ± tol for radiation).

Contact with a body at a fixed temperature (the shaker table) is linear and constant:
h_c M_f on the matrix and h_c (T_c − T∞) 1ᵀM_f on the right-hand side of the face, booked as
``conducted`` (positive out of the cup).

Thermal time constant
---------------------
:meth:`ThermalSolver.time_constant` is τ = C / G at the current temperatures: C the total heat
capacity (1ᵀM1: Σ C of the network nodes plus ∫ρc dV of the container), G the total
conductance to the surroundings, :meth:`ThermalSolver.outer_conductance`: per outer face
A (h_conv(ΔT̄) + h_rad + h_c) with the face's area-mean excess ΔT̄, the secant radiation
coefficient h_rad = εσ(T̄² + T∞²)(T̄ + T∞) (so that A h_rad ΔT̄ = εσA(T̄⁴ − T∞⁴); 4εσT∞³ at
ΔT̄ = 0), and the ambient links' Σ H. For a body that is isothermal and whose G does not
change, the excess rises as (P/G)(1 − e^{−t/τ}); with internal resistance or a G that grows
with the excess (natural convection) it is an estimate of the time to equilibrium.

Energy budget that closes
-------------------------
Summing the scheme over all nodes, the internal conduction cancels exactly (every row of
K's conduction part sums to zero; the wall couplings conserve because the shape functions
sum to one), so 1ᵀM(T¹ − T⁰) equals a weighted sum of the global powers P_c (sources,
convection, radiation, ambient links) at the new level. For BE the weight is Δt. For
BDF2, 1ᵀM(T¹ − T⁰) = ⅔ Δt P¹ + ⅓ 1ᵀM(T⁰ − T⁻¹), so each component's heat per step
is booked by the same recursion e_c¹ = ⅔ Δt P_c¹ + ⅓ e_c⁰ (e_c = Δt P_c on a BE step). The
components then add up to the stored heat Σ C ΔT + ∫ρc ΔT dV computed from the
temperatures, to rounding and the direct solver's residual (1e-12 or better), and each
e_c is a second-order quadrature of ∫P_c dt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu
from skfem import asm

from .air import Air, STEFAN_BOLTZMANN
from .container import ContainerModel, radiation, radiation_load
from .errors import ThermalInstability
from .convection import natural_convection_coefficient
from .network import ParticleNetwork, WallLinks

__all__ = ["EnergyBudget", "ThermalSolver", "SCHEMES", "wall_coupling"]

SCHEMES = ("be", "bdf2")
COMPONENTS = ("source", "convected", "radiated", "ambient", "conducted")
# W/(m² K): drift below relinearise_tol × this never refactorises (a face whose natural
# convection starts from h = 0 with no radiation would otherwise refactorise every step)
COEF_FLOOR = 0.5


@dataclass
class EnergyBudget:
    """Cumulative heat since the start, J. ``stored`` is from the temperatures."""

    source: float = 0.0           # put in by the particle and wall sources
    convected: float = 0.0        # to the room by convection from the outer faces
    radiated: float = 0.0         # to the room by radiation from the outer faces
    ambient: float = 0.0          # to ambient through the ambient links (particle–air)
    conducted: float = 0.0        # to bodies in contact with the outer faces (shaker table)
    stored_particles: float = 0.0
    stored_container: float = 0.0

    @property
    def stored(self) -> float:
        return self.stored_particles + self.stored_container

    @property
    def lost(self) -> float:
        return self.convected + self.radiated + self.ambient + self.conducted

    @property
    def residual(self) -> float:
        """source − lost − stored: zero to rounding."""
        return self.source - self.lost - self.stored

    @property
    def relative_residual(self) -> float:
        scale = max(abs(self.source), abs(self.stored), abs(self.lost), 1e-300)
        return abs(self.residual) / scale

    def as_dict(self) -> dict:
        return {"source": self.source, "convected": self.convected,
                "radiated": self.radiated, "ambient": self.ambient,
                "conducted": self.conducted, "stored": self.stored, "stored_particles": self.stored_particles,
                "stored_container": self.stored_container, "residual": self.residual}


def wall_coupling(n_particles: int, container: ContainerModel, links: WallLinks,
                  method: str = "shape") -> sp.csr_matrix:
    """Conductance block of particle–wall links in the monolithic ordering
    [particles, container dofs]: Σ_l H_l b_l b_lᵀ with b_l = e_p − φ(x_l) (W/K)."""
    n = n_particles + container.n
    nl = len(links)
    if nl == 0:
        return sp.csr_matrix((n, n))
    p = container.coupling_matrix(links.r, links.z, method).tocoo()
    rows = np.concatenate([np.arange(nl), p.row])
    cols = np.concatenate([links.particle, n_particles + p.col])
    vals = np.concatenate([np.ones(nl), -p.data])
    b = sp.csr_matrix((vals, (rows, cols)), shape=(nl, n))
    return (b.T @ sp.diags(links.conductance) @ b).tocsr()


@dataclass
class _Face:
    name: str
    basis: object
    mass: sp.csr_matrix          # container-space face mass ∫uv 2πr ds
    mrow: np.ndarray             # 1ᵀ M_f
    area: float
    convection: object           # float | "natural" | None
    emissivity: float
    orientation: str
    length: float
    contact: float = 0.0          # W/(m² K), to a body at a fixed temperature
    contact_excess: float = 0.0   # K, that body's T_c − T∞
    h_ref: float = 0.0
    t_ref: np.ndarray | None = None
    coef_ref: float = -1.0
    rad_matrix: sp.csr_matrix | None = None
    rad_row: np.ndarray | None = None


class ThermalSolver:
    """Particles + container, integrated implicitly; see the module docstring.

    Parameters
    ----------
    network : ParticleNetwork
        capacities (J/K), particle links, ambient (particle–air) links.
    container : ContainerModel or None
        the FEM cup; None for a network alone.
    wall_links : WallLinks or None
        particle → inner-face point links (W/K).
    ambient_temperature : float
        room temperature T∞, K (also the ambient links' temperature).
    initial_temperature : float or array
        scalar, or a full vector [particles, container dofs]; default T∞.
    particle_source, wall_source : arrays
        heat sources, W per particle and W per container dof
        (:meth:`ContainerModel.point_load`).
    scheme : "bdf2" (default) or "be".
    relinearise_tol : float
        relative drift of a face's exchange coefficient that triggers a refactorisation.
    """

    def __init__(self, network: ParticleNetwork, container: ContainerModel | None = None,
                 wall_links: WallLinks | None = None, *, ambient_temperature: float = 293.15,
                 initial_temperature=None, particle_source=None, wall_source=None,
                 scheme: str = "bdf2", relinearise_tol: float = 0.05,
                 coupling_method: str = "shape", air: Air | None = None,
                 ordering: str = "MMD_AT_PLUS_A"):
        if scheme not in SCHEMES:
            raise ValueError(f"scheme = {scheme!r}: must be one of {SCHEMES}")
        if not (ambient_temperature > 0.0 and math.isfinite(ambient_temperature)):
            raise ValueError(f"ambient_temperature = {ambient_temperature}: must be > 0 K")
        if not relinearise_tol > 0.0:
            raise ValueError(f"relinearise_tol = {relinearise_tol}: must be > 0")
        self.scheme = scheme
        # SuperLU column ordering; "NATURAL" when the caller has numbered the nodes with a
        # fill-reducing order of its own (coupling.stages.heat uses nested dissection)
        self.ordering = ordering
        self.relinearise_tol = float(relinearise_tol)
        self.ambient_temperature = float(ambient_temperature)
        self.air = air if air is not None else Air(temperature=self.ambient_temperature)
        self.container = container
        self.coupling_method = coupling_method
        self.n_particles = network.n
        self.n_container = container.n if container is not None else 0
        self.n = self.n_particles + self.n_container
        self.n_factorizations = 0
        self._faces: list[_Face] = []
        if container is not None:
            for name, ex in container.exchange.items():
                if ex.insulated:
                    continue
                mf = container.face_mass(name)
                t_c = self.ambient_temperature if ex.contact_temperature is None \
                    else ex.contact_temperature
                self._faces.append(_Face(
                    name=name, basis=container.facet_basis[name], mass=mf,
                    mrow=np.asarray(mf.sum(axis=0)).ravel(), area=container.face_area(name),
                    convection=ex.convection, emissivity=float(ex.emissivity or 0.0),
                    orientation=ex.orientation, length=ex.length, contact=float(ex.contact),
                    contact_excess=float(t_c) - self.ambient_temperature))
        self.set_links(network, wall_links)
        self.particle_source = np.zeros(self.n_particles)
        self.wall_source = np.zeros(self.n_container)
        self.set_sources(particle_source, wall_source)
        t0 = self.ambient_temperature if initial_temperature is None else initial_temperature
        t0 = np.array(np.broadcast_to(np.asarray(t0, float), (self.n,)), dtype=float)
        # the unknown is the excess temperature θ = T − T∞ (see container.radiation_load)
        self.theta = t0 - self.ambient_temperature
        self.theta0 = self.theta.copy()
        self._theta_prev = None
        self.time = 0.0
        self._dt_prev = None
        self._restart = True
        self._e_prev = dict.fromkeys(COMPONENTS, 0.0)
        self.budget = EnergyBudget()
        self.power = dict.fromkeys(COMPONENTS + ("bed_to_wall",), 0.0)

    # ------------------------------------------------------------ configuration
    def set_links(self, network: ParticleNetwork | None = None,
                  wall_links: WallLinks | None = None) -> None:
        """Replace the network (capacities, links, ambient links) and/or the wall links;
        rebuilds the operator, drops the factorisations, restarts BDF2 with a BE step."""
        if network is not None:
            if getattr(self, "network", None) is not None and network.n != self.n_particles:
                raise ValueError(f"network.n = {network.n}: must stay {self.n_particles}")
            self.network = network
        if wall_links is not None or not hasattr(self, "wall_links"):
            self.wall_links = wall_links if wall_links is not None else WallLinks.empty()
        if len(self.wall_links) and self.container is None:
            raise ValueError("wall_links given without a container")
        if len(self.wall_links) and self.wall_links.particle.max() >= self.n_particles:
            raise ValueError("wall_links.particle: indices must be < number of particles")
        net = self.network
        amb = net.ambient_diagonal()
        self._amb = amb
        blocks_k = [net.laplacian() + sp.diags(amb)]
        blocks_m = [sp.diags(net.capacity)]
        if self.container is not None:
            blocks_k.append(self.container.stiffness)
            blocks_m.append(self.container.mass)
        k = sp.block_diag(blocks_k, format="csr")
        if self.container is not None and len(self.wall_links):
            k = k + wall_coupling(self.n_particles, self.container, self.wall_links,
                                  self.coupling_method)
            p = self.container.coupling_matrix(self.wall_links.r, self.wall_links.z,
                                               self.coupling_method)
            self._wall_probe = p.tocsr()
        else:
            self._wall_probe = None
        self.K = k.tocsr()
        self.M = sp.block_diag(blocks_m, format="csr")
        self._mrow = np.asarray(self.M.sum(axis=0)).ravel()
        self._factors = {}
        self._restart = True

    def set_sources(self, particle=None, wall=None) -> None:
        """Replace heat sources (W per particle; W per container dof). Restarts BDF2 with a
        BE step (a jump in the source is a kink in T(t)); keeps the factorisations."""
        if particle is not None:
            p = np.asarray(particle, float)
            self.particle_source = np.array(np.broadcast_to(p, (self.n_particles,)))
        if wall is not None:
            if self.container is None:
                raise ValueError("wall source given without a container")
            w = np.asarray(wall, float)
            self.wall_source = np.array(np.broadcast_to(w, (self.n_container,)))
        self._restart = True

    # ------------------------------------------------------------ views
    @property
    def T(self) -> np.ndarray:
        """Temperatures [particles, container dofs], K."""
        return self.theta + self.ambient_temperature

    @property
    def T0(self) -> np.ndarray:
        """Temperatures at the start, K."""
        return self.theta0 + self.ambient_temperature

    @property
    def particle_temperature(self) -> np.ndarray:
        return self.T[: self.n_particles]

    @property
    def container_temperature(self) -> np.ndarray:
        return self.T[self.n_particles:]

    # ------------------------------------------------------------ surfaces
    def _h_conv(self, face: _Face, thc: np.ndarray) -> float:
        """Convection coefficient of a face at container excess temperatures thc."""
        if face.convection is None:
            return 0.0
        if isinstance(face.convection, str):
            dtm = float(face.mrow @ thc) / face.area
            return natural_convection_coefficient(dtm, face.orientation, face.length, self.air)
        return float(face.convection)

    def _h_rad(self, face: _Face, thc: np.ndarray) -> float:
        if not face.emissivity:
            return 0.0
        tm = float(face.mrow @ thc) / face.area + self.ambient_temperature
        return 4.0 * face.emissivity * STEFAN_BOLTZMANN * tm**3

    def _refresh(self, h_star: list[float], thc: np.ndarray) -> None:
        for face, h in zip(self._faces, h_star):
            face.h_ref = h
            face.t_ref = thc + self.ambient_temperature
            face.coef_ref = h + self._h_rad(face, thc)
        self._rebuild_surface_matrix()

    def _rebuild_surface_matrix(self) -> None:
        for face in self._faces:
            if face.emissivity:
                tr = face.basis.interpolate(face.t_ref)
                face.rad_matrix = sp.csr_matrix(asm_radiation(face, tr))
                face.rad_row = np.asarray(face.rad_matrix.sum(axis=0)).ravel()
        s = sp.csr_matrix((self.n_container, self.n_container))
        for face in self._faces:
            s = s + (face.h_ref + face.contact) * face.mass
            if face.rad_matrix is not None:
                s = s + face.rad_matrix
        self._S = sp.block_diag([sp.csr_matrix((self.n_particles, self.n_particles)), s],
                                format="csr")
        self._factors = {}

    def _factor(self, gamma: float, dt: float):
        key = (gamma, dt)
        lu = self._factors.get(key)
        if lu is None:
            a = (gamma / dt) * self.M + self.K
            if self._faces:
                a = a + self._S
            lu = splu(a.tocsc(), permc_spec=self.ordering, diag_pivot_thresh=0.0,
                      options={"SymmetricMode": True})
            self._factors[key] = lu
            self.n_factorizations += 1
        return lu

    # ------------------------------------------------------------ stepping
    def step(self, dt: float) -> None:
        """Advance by dt (s)."""
        dt = float(dt)
        if not (dt > 0.0 and math.isfinite(dt)):
            raise ValueError(f"dt = {dt}: must be > 0 s")
        bdf2 = (self.scheme == "bdf2" and not self._restart and self._theta_prev is not None
                and self._dt_prev == dt)
        th = self.theta
        th_star = 2.0 * th - self._theta_prev if bdf2 else th      # linearisation point
        npart = self.n_particles
        t_inf = self.ambient_temperature
        thc_star = th_star[npart:]
        if self._faces:
            h_star = [self._h_conv(f, thc_star) for f in self._faces]
            stale = [f.coef_ref < 0.0 or abs(h + self._h_rad(f, thc_star) - f.coef_ref)
                     > self.relinearise_tol * max(f.coef_ref, COEF_FLOOR)
                     for f, h in zip(self._faces, h_star)]
            if any(stale):
                self._refresh(h_star, thc_star)
        gamma = 1.5 if bdf2 else 1.0
        lu = self._factor(gamma, dt)
        if bdf2:
            rhs = self.M @ ((2.0 * th - 0.5 * self._theta_prev) / dt)
        else:
            rhs = self.M @ (th / dt)
        rhs[:npart] += self.particle_source
        surf_loads = []
        if self.n_container:
            rc = self.wall_source.copy()
            for f, h in zip(self._faces, h_star if self._faces else ()):
                # convection h*(θ*) θ* + h_ref (θ − θ*): the matrix holds h_ref θ
                b_conv = (f.h_ref - h) * (f.mass @ thc_star)
                b_rad = None
                if f.emissivity:
                    b_rad = np.asarray(asm_radiation_load(
                        f, f.basis.interpolate(f.t_ref), f.basis.interpolate(thc_star), t_inf))
                    rc += b_rad
                rc += b_conv
                if f.contact:
                    rc += (f.contact * f.contact_excess) * f.mrow
                surf_loads.append((b_conv, b_rad))
            rhs[npart:] += rc
        th_new = lu.solve(rhs)

        # powers at the new level (W), then heat per step by the scheme's own weights
        thc_new = th_new[npart:]
        p = {"source": float(self.particle_source.sum() + self.wall_source.sum()),
             "ambient": float(self._amb @ th_new[:npart]),
             "convected": 0.0, "radiated": 0.0, "conducted": 0.0}
        for f, (b_conv, b_rad) in zip(self._faces, surf_loads):
            p["convected"] += f.h_ref * float(f.mrow @ thc_new) - float(b_conv.sum())
            if b_rad is not None:
                p["radiated"] += float(f.rad_row @ thc_new) - float(b_rad.sum())
            if f.contact:
                p["conducted"] += f.contact * (float(f.mrow @ thc_new) - f.contact_excess * f.area)
        if self._wall_probe is not None:
            dtw = th_new[self.wall_links.particle] - self._wall_probe @ thc_new
            p["bed_to_wall"] = float(self.wall_links.conductance @ dtw)
        else:
            p["bed_to_wall"] = 0.0
        self.power = p
        for c in COMPONENTS:
            e = (2.0 / 3.0) * dt * p[c] + self._e_prev[c] / 3.0 if bdf2 else dt * p[c]
            self._e_prev[c] = e
            setattr(self.budget, c, getattr(self.budget, c) + e)
        self._theta_prev = th
        self.theta = th_new
        self.time += dt
        self._dt_prev = dt
        self._restart = False
        d = self._mrow * (th_new - self.theta0)
        self.budget.stored_particles = float(d[:npart].sum())
        self.budget.stored_container = float(d[npart:].sum())

    def run(self, duration: float, dt: float, recorders=(), progress: bool = False,
            on_step=None) -> None:
        """Advance by ``duration`` (s) with steps ``dt`` (s; the last one shortened if
        needed). Callbacks take the solver first: each recorder is called as
        ``recorder(self)`` before the first step and after each step, then
        ``on_step(self, k, n_steps)`` after step k of n_steps. A non-finite temperature
        stops the run with :class:`thermal.errors.ThermalInstability`."""
        if not duration >= 0.0:
            raise ValueError(f"duration = {duration}: must be >= 0 s")
        n = int(math.floor(duration / dt + 1e-9))
        rest = duration - n * dt
        steps = [dt] * n + ([rest] if rest > 1e-9 * max(dt, 1.0) else [])
        for rec in recorders:
            rec(self)
        it = steps
        if progress:
            from tqdm import tqdm
            it = tqdm(steps, desc="heat", unit="step")
        for k, h in enumerate(it, start=1):
            self.step(h)
            if not np.all(np.isfinite(self.theta)):
                raise ThermalInstability(
                    f"heat solver: non-finite temperature at t = {self.time:.6g} s (step {k})",
                    time=self.time, step=k)
            for rec in recorders:
                rec(self)
            if on_step is not None:
                on_step(self, k, len(steps))

    # ------------------------------------------------------------ time constant
    @property
    def heat_capacity(self) -> float:
        """Total heat capacity 1ᵀM1 (network nodes + container), J/K."""
        return float(self._mrow.sum())

    def outer_conductance(self) -> dict:
        """Conductance to the surroundings at the current temperatures, W/K: per outer face
        that exchanges heat A (h_conv + h_rad + h_c) (module docstring), and ``"ambient"``,
        the ambient links' Σ H."""
        t_inf = self.ambient_temperature
        thc = self.theta[self.n_particles:]
        out = {}
        for f in self._faces:
            t = float(f.mrow @ thc) / f.area + t_inf
            h_rad = f.emissivity * STEFAN_BOLTZMANN * (t * t + t_inf * t_inf) * (t + t_inf)
            out[f.name] = f.area * (self._h_conv(f, thc) + h_rad + f.contact)
        out["ambient"] = float(self._amb.sum())
        return out

    def time_constant(self) -> float:
        """τ = C / G at the current temperatures, s (module docstring); inf when nothing
        leaves (every face insulated, no ambient links)."""
        g = sum(self.outer_conductance().values())
        return self.heat_capacity / g if g > 0.0 else math.inf

    # ------------------------------------------------------------ checkpoints
    def state(self) -> dict:
        """Everything needed to resume (with the same network, container and sources)."""
        return {"theta": self.theta.copy(), "theta0": self.theta0.copy(),
                "theta_prev": None if self._theta_prev is None else self._theta_prev.copy(),
                "time": self.time, "dt_prev": self._dt_prev, "restart": self._restart,
                "e_prev": dict(self._e_prev), "budget": self.budget.as_dict(),
                "faces": {f.name: (f.h_ref, None if f.t_ref is None else f.t_ref.copy(),
                                   f.coef_ref) for f in self._faces}}

    def restore(self, state: dict) -> None:
        """Resume from :meth:`state` (the factorisations are rebuilt on demand)."""
        self.theta = np.array(state["theta"], float)
        self.theta0 = np.array(state["theta0"], float)
        tp = state["theta_prev"]
        self._theta_prev = None if tp is None else np.array(tp, float)
        self.time = float(state["time"])
        self._dt_prev = state["dt_prev"]
        self._restart = bool(state["restart"])
        self._e_prev = dict.fromkeys(COMPONENTS, 0.0) | dict(state["e_prev"])
        b = state["budget"]
        self.budget = EnergyBudget(source=b["source"], convected=b["convected"],
                                   radiated=b["radiated"], ambient=b["ambient"],
                                   conducted=b.get("conducted", 0.0),
                                   stored_particles=b["stored_particles"],
                                   stored_container=b["stored_container"])
        faces = state.get("faces", {})
        if self._faces and all(f.name in faces and faces[f.name][1] is not None
                               for f in self._faces):
            # the frozen surface linearisation is part of the state: same matrix, same steps
            for f in self._faces:
                f.h_ref, t_ref, f.coef_ref = faces[f.name]
                f.t_ref = np.array(t_ref, float)
            self._rebuild_surface_matrix()
        else:
            for f in self._faces:      # re-linearise on the next step
                f.coef_ref = -1.0


def asm_radiation(face: _Face, t_ref):
    """Matrix of the linearised radiation of a face about T_ref."""
    return asm(radiation, face.basis, eps=face.emissivity, t_ref=t_ref)


def asm_radiation_load(face: _Face, t_ref, theta_lin, t_inf: float):
    """Known part of the linearised radiation of a face (matrix at T_ref, point θ_lin)."""
    return asm(radiation_load, face.basis, eps=face.emissivity, t_ref=t_ref,
               theta_lin=theta_lin, t_inf=t_inf)

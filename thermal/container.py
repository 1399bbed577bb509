"""The container as an axisymmetric finite-element body (scikit-fem, r–z plane).

Geometry (z = 0 at the inner face of the bottom, r = 0 on the axis)::

    z
    ^   +-------------------------+      lid disc: 0 ≤ r ≤ R + t,  H ≤ z ≤ H + t_l
    |   |          lid            |
    |   +-------------------+-----+  z = H      inner_lid (r < R, z = H)
    |      cavity (bed)     |side |             inner_side (r = R, 0 < z < H)
    |                       |wall |             outer_side (r = R + t)
    |   +-------------------+-----+  z = 0      inner_bottom (r < R, z = 0)
    |   |        bottom           |
    |   +-------------------------+  z = −t_b   outer_bottom; outer_top at z = H + t_l
    +--------------------------------> r
        0                   R    R+t

One continuous PMMA body (the lid is taken as bonded to the wall: no contact resistance
at the rim, an open point), meshed with quadrilaterals on a tensor grid that has grid
lines at r = R, z = 0 and z = H; biquadratic Lagrange elements (ElementQuad2). Without a
lid (``lid=False``) the wall's top rim is ``outer_top``.

Forms, one per physical term, each with the axisymmetric weight 2πr (a ring of radius r):

* :data:`conduction`      ∫ k ∇u·∇v 2πr dA
* :data:`heat_capacity`   ∫ ρc u v 2πr dA                       (consistent mass matrix)
* :data:`convection`      ∫ h u v 2πr ds  on an outer face       (Newton cooling)
* :data:`convection_load` ∫ h T∞ v 2πr ds
* :data:`radiation`       ∫ 4εσ T_ref³ u v 2πr ds                (tangent of εσT⁴ at T_ref)
* :data:`radiation_load`  ∫ [4εσ T_ref³ θ_lin − εσ(T_lin⁴ − T∞⁴)] v 2πr ds
* :data:`heat_flux`       ∫ q v 2πr ds                           (a prescribed flux)

A face in contact with another body at a fixed temperature T_c (the cup's bottom on the
shaker table) exchanges h_c (T − T_c) through a contact conductance h_c (W/(m² K),
:attr:`SurfaceExchange.contact`): the convection forms with h = h_c, whose known part is
h_c (T_c − T∞) v for the excess unknown below. A face with neither convection, radiation
nor contact is insulated.

The solver's unknown is the excess temperature θ = T − T∞ (a few K rather than ~300 K, so
rounding in long runs is a hundred times smaller); the loads above are written for it.

Radiation εσ(T⁴ − T∞⁴) to the room is linearised about the current temperature:
εσT⁴ ≈ εσT_lin⁴ + 4εσT_ref³ (T − T_lin); with T_ref = T_lin this is the tangent (Newton)
linearisation, whose error is 6εσT²(T − T_lin)², i.e. O(Δt²) per step when T_lin is the
previous step. :mod:`thermal.solver` keeps T_ref frozen between re-factorisations and moves
T_lin every step (a predictor), see there. Natural convection uses a per-face h(ΔT̄)
from :mod:`thermal.convection` in the same way.

Particles attach to the inner faces through the shape functions: a link of conductance H
from particle p to the point x on an inner face adds H (T_p − Σ_a φ_a(x) T_a)² / 2 to the
dissipation functional, i.e. the rank-one block H [1, −φᵀ]ᵀ[1, −φᵀ], which keeps the system
symmetric positive definite and conserves heat because Σ_a φ_a = 1. In the axisymmetric
model a contact at any angle is smeared over the ring through its (r, z); the angle-resolved
field is not modelled (the ring average is what the wall's heat budget needs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from skfem import (Basis, BilinearForm, ElementQuad2, FacetBasis, LinearForm, MeshQuad, asm)
from skfem.helpers import dot, grad

from .air import STEFAN_BOLTZMANN

__all__ = [
    "ContainerGeometry",
    "Solid",
    "PMMA",
    "SurfaceExchange",
    "ContainerModel",
    "INNER_FACES",
    "OUTER_FACES",
    "conduction",
    "heat_capacity",
    "convection",
    "convection_load",
    "radiation",
    "radiation_load",
    "heat_flux",
    "container_mesh",
]

INNER_FACES = ("inner_side", "inner_bottom", "inner_lid")
OUTER_FACES = ("outer_side", "outer_bottom", "outer_top")
TWO_PI = 2.0 * math.pi


# ---------------------------------------------------------------- forms (one per term)

@BilinearForm
def conduction(u, v, w):
    """Fourier conduction, k ∇u·∇v, axisymmetric."""
    return w.k * dot(grad(u), grad(v)) * TWO_PI * w.x[0]


@BilinearForm
def heat_capacity(u, v, w):
    """Heat capacity ρc u v (consistent mass), axisymmetric."""
    return w.rho_c * u * v * TWO_PI * w.x[0]


@BilinearForm
def convection(u, v, w):
    """Newton cooling h u v on a face (h = 1 gives the face mass matrix)."""
    return w.h * u * v * TWO_PI * w.x[0]


@LinearForm
def convection_load(v, w):
    """Newton cooling's ambient part h T∞ v on a face."""
    return w.h * w.t_inf * v * TWO_PI * w.x[0]


@BilinearForm
def radiation(u, v, w):
    """Linearised radiation 4εσT_ref³ u v on a face."""
    return 4.0 * w.eps * STEFAN_BOLTZMANN * w.t_ref**3 * u * v * TWO_PI * w.x[0]


@LinearForm
def radiation_load(v, w):
    """Linearised radiation's known part [4εσT_ref³ θ_lin − εσ(T_lin⁴ − T∞⁴)] v on a face,
    for the excess-temperature unknown θ = T − T∞ (``w.theta_lin`` = T_lin − T∞);
    T⁴ − T∞⁴ = θ (2T∞ + θ)((T∞ + θ)² + T∞²) is evaluated without cancellation."""
    sig = w.eps * STEFAN_BOLTZMANN
    th, t_inf = w.theta_lin, w.t_inf
    quartic = th * (2.0 * t_inf + th) * ((t_inf + th) ** 2 + t_inf**2)
    return (4.0 * sig * w.t_ref**3 * th - sig * quartic) * v * TWO_PI * w.x[0]


@LinearForm
def heat_flux(v, w):
    """A prescribed flux q (W/m², into the body) on a face."""
    return w.q * v * TWO_PI * w.x[0]


# ---------------------------------------------------------------- inputs

@dataclass(frozen=True)
class ContainerGeometry:
    """Cup dimensions (m). Bottom and lid thickness default to the wall thickness."""

    inner_radius: float = 0.036
    inner_height: float = 0.0375
    wall_thickness: float = 0.005
    bottom_thickness: float | None = None
    lid_thickness: float | None = None
    lid: bool = True

    def __post_init__(self):
        if self.bottom_thickness is None:
            object.__setattr__(self, "bottom_thickness", self.wall_thickness)
        if self.lid_thickness is None:
            object.__setattr__(self, "lid_thickness", self.wall_thickness)
        for name in ("inner_radius", "inner_height", "wall_thickness", "bottom_thickness",
                     "lid_thickness"):
            val = getattr(self, name)
            if not (val > 0.0 and math.isfinite(val)):
                raise ValueError(f"ContainerGeometry.{name} = {val}: must be > 0 m")

    @property
    def outer_radius(self) -> float:
        return self.inner_radius + self.wall_thickness

    @property
    def z_min(self) -> float:
        return -self.bottom_thickness

    @property
    def z_max(self) -> float:
        return self.inner_height + (self.lid_thickness if self.lid else 0.0)

    @property
    def outer_height(self) -> float:
        return self.z_max - self.z_min


@dataclass(frozen=True)
class Solid:
    """Thermal properties of the container material."""

    conductivity: float        # W/(m K)
    density: float             # kg/m³
    heat_capacity: float       # J/(kg K)
    emissivity: float          # 1

    @property
    def diffusivity(self) -> float:
        return self.conductivity / (self.density * self.heat_capacity)


# Default of standalone use only (tests, examples): a run's container gets the case's wall
# material from coupling.case.materials. ρ from the paper; k, c, ε handbook values.
PMMA = Solid(conductivity=0.19, density=1190.0, heat_capacity=1420.0, emissivity=0.94)


@dataclass(frozen=True)
class SurfaceExchange:
    """Heat exchange of one outer face with its surroundings.

    ``convection``: ``"natural"`` (correlation, :mod:`thermal.convection`), a constant h
    in W/(m² K), or ``None`` (no convection). ``emissivity``: ``None`` takes the
    material's, 0 switches radiation off. ``orientation`` and ``length`` of the natural
    convection correlation default from the face. ``contact``: conductance h_c (W/(m² K))
    to a body in contact at ``contact_temperature`` (K; ``None``: the room's T∞), e.g. the
    shaker table under the bottom; 0 for none. ``SurfaceExchange(None, 0.0)`` insulates."""

    convection: float | str | None = "natural"
    emissivity: float | None = None
    orientation: str | None = None
    length: float | None = None
    contact: float = 0.0
    contact_temperature: float | None = None

    def __post_init__(self):
        if not (self.contact >= 0.0 and math.isfinite(self.contact)):
            raise ValueError(f"SurfaceExchange.contact = {self.contact}: must be >= 0 W/(m2 K)")
        t = self.contact_temperature
        if t is not None and not (t > 0.0 and math.isfinite(t)):
            raise ValueError(f"SurfaceExchange.contact_temperature = {t}: must be > 0 K")

    @property
    def insulated(self) -> bool:
        """No convection, no radiation, no contact: no heat crosses the face."""
        return self.convection is None and not self.emissivity and not self.contact


def container_mesh(geometry: ContainerGeometry, element_size: float = 2.0e-3,
                   wall_elements: int = 3) -> MeshQuad:
    """Quadrilateral r–z mesh of the cup with the named inner and outer boundaries."""
    g = geometry
    if not element_size > 0.0:
        raise ValueError(f"element_size = {element_size}: must be > 0 m")
    if int(wall_elements) < 1:
        raise ValueError(f"wall_elements = {wall_elements}: must be >= 1")

    def seg(a, b, n=None):
        n = max(int(math.ceil((b - a) / element_size - 1e-9)), 1) if n is None else int(n)
        return np.linspace(a, b, n + 1)

    r_nodes = np.unique(np.concatenate([seg(0.0, g.inner_radius),
                                        seg(g.inner_radius, g.outer_radius, wall_elements)]))
    z_parts = [seg(g.z_min, 0.0, wall_elements), seg(0.0, g.inner_height)]
    if g.lid:
        z_parts.append(seg(g.inner_height, g.z_max, wall_elements))
    z_nodes = np.unique(np.concatenate(z_parts))
    mesh = MeshQuad.init_tensor(r_nodes, z_nodes)
    centre = mesh.p[:, mesh.t].mean(axis=1)
    cavity = (centre[0] < g.inner_radius) & (centre[1] > 0.0) & (centre[1] < g.inner_height)
    mesh = mesh.remove_elements(np.nonzero(cavity)[0])
    tol = 1e-9 * max(g.outer_radius, g.outer_height)
    R, H = g.inner_radius, g.inner_height

    def near(a, b):
        return np.abs(a - b) < tol

    bounds = {
        "inner_side": lambda x: near(x[0], R) & (x[1] > 0.0) & (x[1] < H),
        "inner_bottom": lambda x: near(x[1], 0.0) & (x[0] < R),
        "outer_side": lambda x: near(x[0], g.outer_radius),
        "outer_bottom": lambda x: near(x[1], g.z_min),
        "axis": lambda x: near(x[0], 0.0),
    }
    if g.lid:
        bounds["inner_lid"] = lambda x: near(x[1], H) & (x[0] < R)
        bounds["outer_top"] = lambda x: near(x[1], g.z_max)
    else:
        bounds["outer_top"] = lambda x: near(x[1], H) & (x[0] > R)
    return mesh.with_boundaries(bounds)


class ContainerModel:
    """Assembled axisymmetric FEM model of the cup.

    Parameters: ``geometry`` (:class:`ContainerGeometry`), ``material`` (:class:`Solid`,
    default PMMA), ``element_size`` (m, default 2 mm), ``wall_elements`` (elements across
    each wall thickness, default 3), ``exchange``: per outer face a
    :class:`SurfaceExchange` (defaults: natural convection + radiation on all three
    outer faces; ``SurfaceExchange(None, 0.0)`` insulates a face,
    ``SurfaceExchange(None, 0.0, contact=h_c, contact_temperature=T_c)`` puts it on a body
    at T_c, e.g. a bottom on the shaker's table)."""

    def __init__(self, geometry: ContainerGeometry = ContainerGeometry(),
                 material: Solid = PMMA, element_size: float = 2.0e-3,
                 wall_elements: int = 3, exchange: dict | None = None,
                 mesh: MeshQuad | None = None, intorder: int = 6):
        self.geometry = geometry
        self.material = material
        self.mesh = container_mesh(geometry, element_size, wall_elements) if mesh is None \
            else mesh
        self.basis = Basis(self.mesh, ElementQuad2(), intorder=intorder)
        self.facet_basis = {name: FacetBasis(self.mesh, ElementQuad2(), facets=facets,
                                             intorder=intorder)
                            for name, facets in self.mesh.boundaries.items()
                            if len(facets) and name != "axis"}
        m = material
        self.stiffness = asm(conduction, self.basis, k=m.conductivity).tocsr()
        self.mass = asm(heat_capacity, self.basis, rho_c=m.density * m.heat_capacity).tocsr()
        self._face_mass = {}
        g = geometry
        defaults = {
            "outer_side": SurfaceExchange(orientation="vertical", length=g.outer_height),
            "outer_top": SurfaceExchange(orientation="up", length=g.outer_radius / 2.0),
            "outer_bottom": SurfaceExchange(orientation="down", length=g.outer_radius / 2.0),
        }
        exchange = dict(exchange or {})
        unknown = set(exchange) - set(OUTER_FACES)
        if unknown:
            raise ValueError(f"exchange: unknown faces {sorted(unknown)}; "
                             f"allowed {list(OUTER_FACES)}")
        self.exchange = {}
        for face, base in defaults.items():
            ex = exchange.get(face, base)
            ex = replace(ex,
                         orientation=ex.orientation or base.orientation,
                         length=ex.length or base.length,
                         emissivity=m.emissivity if ex.emissivity is None else ex.emissivity)
            if face in self.facet_basis:
                self.exchange[face] = ex

    # ------------------------------------------------------------ sizes and integrals
    @property
    def n(self) -> int:
        """Number of degrees of freedom (temperatures at the Q2 nodes)."""
        return self.basis.N

    @property
    def doflocs(self) -> np.ndarray:
        """(2, n) r, z of each degree of freedom, m."""
        return self.basis.doflocs

    def face_mass(self, face: str) -> sp.csr_matrix:
        """∫ u v 2πr ds on a named face (m²); 1ᵀ M_f 1 is the face area."""
        if face not in self._face_mass:
            self._face_mass[face] = asm(convection, self.facet_basis[face], h=1.0).tocsr()
        return self._face_mass[face]

    def face_area(self, face: str) -> float:
        """Area of a named face, m² (exact for the annuli, discs and cylinders here)."""
        return float(self.face_mass(face).sum())

    @property
    def volume(self) -> float:
        """Volume of the body, m³."""
        return float(self.mass.sum()) / (self.material.density * self.material.heat_capacity)

    @property
    def heat_capacity_total(self) -> float:
        """∫ ρc dV, J/K."""
        return float(self.mass.sum())

    def mean_face_temperature(self, face: str, temperature: np.ndarray) -> float:
        """Area-averaged temperature of a face, K."""
        mf = self.face_mass(face)
        return float(mf.sum(axis=0).A1 @ temperature) / self.face_area(face)

    # ------------------------------------------------------------ points on faces
    def project_to_inner_faces(self, r, z):
        """Project points (r, z) onto the nearest inner face; returns (r, z, face index
        into :data:`INNER_FACES`)."""
        g = self.geometry
        r = np.asarray(r, float).ravel()
        z = np.asarray(z, float).ravel()
        R, H = g.inner_radius, g.inner_height
        rc = np.clip(r, 0.0, R)
        zc = np.clip(z, 0.0, H)
        d_side = np.hypot(r - R, z - zc)
        d_bot = np.hypot(r - rc, z)
        d_lid = np.hypot(r - rc, z - H) if g.lid else np.full_like(r, np.inf)
        face = np.argmin(np.vstack([d_side, d_bot, d_lid]), axis=0)
        rp = np.where(face == 0, R, rc)
        zp = np.where(face == 0, zc, np.where(face == 1, 0.0, H))
        return rp, zp, face

    def _inside(self, r, z, face):
        """Move face points a hair into the solid so that the element finder sees them."""
        eps = 1e-10 * max(self.geometry.outer_radius, self.geometry.outer_height)
        r = np.where(face == 0, r + eps, np.maximum(r, eps))
        z = np.where(face == 1, z - eps, np.where(face == 2, z + eps, z))
        return r, z

    def coupling_matrix(self, r, z, method: str = "shape") -> sp.csr_matrix:
        """(n_points × n) matrix P with P @ T the wall temperature at the contact points.

        Points are first projected onto the nearest inner face. ``method="shape"``
        interpolates with the face element's shape functions (rows sum to 1),
        ``"nearest"`` picks the nearest degree of freedom on the inner faces."""
        rp, zp, face = self.project_to_inner_faces(r, z)
        n_pts = rp.size
        if n_pts == 0:
            return sp.csr_matrix((0, self.n))
        if method == "shape":
            ri, zi = self._inside(rp, zp, face)
            return self.basis.probes(np.vstack([ri, zi])).tocsr()
        if method == "nearest":
            from scipy.spatial import cKDTree
            facets = np.concatenate([self.mesh.boundaries[f] for f in INNER_FACES
                                     if f in self.mesh.boundaries])
            dofs = np.unique(self.basis.get_dofs(facets).flatten())
            tree = cKDTree(self.doflocs[:, dofs].T)
            _, k = tree.query(np.vstack([rp, zp]).T)
            return sp.csr_matrix((np.ones(n_pts), (np.arange(n_pts), dofs[k])),
                                 shape=(n_pts, self.n))
        raise ValueError(f"method = {method!r}: must be 'shape' or 'nearest'")

    def point_load(self, r, z, power, method: str = "shape") -> np.ndarray:
        """Load vector (W per dof) of point heat sources ``power`` (W) at inner-face points,
        e.g. the wall's effusivity share of the particle–wall dissipation."""
        p = self.coupling_matrix(r, z, method)
        return np.asarray(p.T @ np.broadcast_to(np.asarray(power, float), (p.shape[0],)))

    def temperature_at(self, temperature: np.ndarray, r, z) -> np.ndarray:
        """Container temperature (K) at points (r, z) inside or on the body."""
        r = np.asarray(r, float).ravel()
        z = np.asarray(z, float).ravel()
        g = self.geometry
        eps = 1e-10 * max(g.outer_radius, g.outer_height)
        r = np.clip(r, eps, g.outer_radius - eps)
        z = np.clip(z, g.z_min + eps, g.z_max - eps)
        return self.basis.probes(np.vstack([r, z])) @ temperature

"""The particle heat network: one temperature per particle, links with conductances.

Plain inputs only (NumPy arrays and small dataclasses); the coupling turns DEM output
into them. Units: capacities J/K, conductances W/K, powers W, temperatures K.

Each particle i has a heat capacity C_i = m_i c_i (one temperature per particle is right
while the Biot number is tiny: for a 2 mm steel ball with H ~ 1e-3 W/K per contact,
Bi ~ H/(k R) ~ 0.06 over all contacts). Links (i, j, H) between particles assemble into the
symmetric, positive semi-definite graph Laplacian

    L = Σ_links H (e_i − e_j)(e_i − e_j)ᵀ

whose rows sum to zero, so internal conduction moves heat but never creates it. Links to
the ambient air (particle–air, :func:`thermal.conductance.particle_air_conductance`) are
(i, H) pairs to the fixed ambient temperature; links to the container are
:class:`WallLinks` and are assembled by :mod:`thermal.solver` with the container's shape
functions. An enclosed air volume or any other lumped body can be added as an extra node
(a capacity and links), the network does not care what a node is.

Effusivity split of contact heat (docs/physics.md §5)
------------------------------------------------
An impact or a slip lasts µs, far shorter than diffusion across the spot, so both bodies
see a semi-infinite solid suddenly heated at a common surface. The fraction that goes into
body i is its share of the effusivity e = √(k ρ c) (Carslaw & Jaeger 1959, §2.9: two
semi-infinite solids in perfect contact with a surface source):

    share_i = e_i / (e_i + e_j)

Steel (16.2 W/(m K), 7800 kg/m³, 500 J/(kg K)): e = 7.95e3 J/(m² K s^½); PMMA (0.19,
1190, 1420): e = 5.67e2, so steel keeps 0.933 of a steel–PMMA contact's heat. Steel–steel
is ½ each.

Mixing by self-diffusion
------------------------
A vibrated bed mixes: particles random-walk with a self-diffusion coefficient D (m²/s,
from the DEM window). Carrying their heat with them, they add an effective conductivity
k_mix = ρ_b c D (ρ_b = φ ρ_s the bulk density, so ρ_b c is the bed's heat capacity per
volume). On the network this is an extra conductance on each neighbour link,

    H_mix,ij = 6 D C̄_ij / (Z̄_ij ℓ_ij²)

with ℓ the centre distance, C̄ the harmonic mean capacity and Z̄ the mean coordination of
the two ends: a random walk hopping to each of Z neighbours at rate ν has D = Z ν ℓ²/6,
and a hop exchanges heat at rate C ν. The network's effective conductivity
k = (1/(3V)) Σ H ℓ² then equals (ΣC/V) D = ρ_b c D exactly for uniform Z and ℓ; on a cubic
lattice the links reproduce the finite-difference diffusion equation (tested). The choice
of links over remapping temperatures along DEM displacements: the heat model runs on
time-averaged inputs for hours; links keep the operator constant (one factorisation) and
symmetric, and are exact in the diffusive limit, which holds on the heat model's time
scales (seconds and more, against DEM correlation times of ms).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

__all__ = [
    "Links",
    "AmbientLinks",
    "WallLinks",
    "ParticleNetwork",
    "conductance_matrix",
    "effusivity",
    "effusivity_share",
    "split_contact_power",
    "mixing_conductance",
    "coordination",
]


def _ints(x) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(x, dtype=np.int64).ravel())


def _floats(x, n=None) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64)
    if n is not None:
        a = np.broadcast_to(a, (n,))
    return np.ascontiguousarray(a.ravel())


@dataclass(frozen=True)
class Links:
    """Undirected links between nodes: arrays i, j (int) and conductance (W/K)."""

    i: np.ndarray
    j: np.ndarray
    conductance: np.ndarray

    def __post_init__(self):
        i, j = _ints(self.i), _ints(self.j)
        if i.shape != j.shape:
            raise ValueError(f"Links: i has {i.size} entries, j has {j.size}")
        h = _floats(self.conductance, i.size)
        if np.any(~np.isfinite(h)) or np.any(h < 0.0):
            raise ValueError("Links.conductance: must be finite and >= 0 W/K")
        if np.any(i == j):
            raise ValueError("Links: a link joins a node to itself (i == j)")
        object.__setattr__(self, "i", i)
        object.__setattr__(self, "j", j)
        object.__setattr__(self, "conductance", h)

    @classmethod
    def empty(cls) -> "Links":
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))

    def __len__(self) -> int:
        return self.i.size

    def __add__(self, other: "Links") -> "Links":
        return Links(np.concatenate([self.i, other.i]), np.concatenate([self.j, other.j]),
                     np.concatenate([self.conductance, other.conductance]))


@dataclass(frozen=True)
class AmbientLinks:
    """Links from nodes ``index`` to the fixed ambient temperature, conductance W/K."""

    index: np.ndarray
    conductance: np.ndarray

    def __post_init__(self):
        idx = _ints(self.index)
        h = _floats(self.conductance, idx.size)
        if np.any(~np.isfinite(h)) or np.any(h < 0.0):
            raise ValueError("AmbientLinks.conductance: must be finite and >= 0 W/K")
        object.__setattr__(self, "index", idx)
        object.__setattr__(self, "conductance", h)

    @classmethod
    def empty(cls) -> "AmbientLinks":
        return cls(np.zeros(0, np.int64), np.zeros(0))


@dataclass(frozen=True)
class WallLinks:
    """Particle–container links: particle index, contact point (r, z) on an inner face of
    the container (m, axisymmetric coordinates), conductance (W/K)."""

    particle: np.ndarray
    r: np.ndarray
    z: np.ndarray
    conductance: np.ndarray

    def __post_init__(self):
        p = _ints(self.particle)
        n = p.size
        h = _floats(self.conductance, n)
        if np.any(~np.isfinite(h)) or np.any(h < 0.0):
            raise ValueError("WallLinks.conductance: must be finite and >= 0 W/K")
        object.__setattr__(self, "particle", p)
        object.__setattr__(self, "r", _floats(self.r, n))
        object.__setattr__(self, "z", _floats(self.z, n))
        object.__setattr__(self, "conductance", h)

    @classmethod
    def empty(cls) -> "WallLinks":
        z = np.zeros(0)
        return cls(np.zeros(0, np.int64), z, z, z)

    def __len__(self) -> int:
        return self.particle.size


@dataclass(frozen=True)
class ParticleNetwork:
    """Nodes with capacities (J/K) and the links between them and to ambient."""

    capacity: np.ndarray
    links: Links = field(default_factory=Links.empty)
    ambient: AmbientLinks = field(default_factory=AmbientLinks.empty)

    def __post_init__(self):
        c = _floats(self.capacity)
        if c.size == 0 or np.any(~np.isfinite(c)) or np.any(c <= 0.0):
            raise ValueError("ParticleNetwork.capacity: must be a non-empty array of > 0 J/K")
        object.__setattr__(self, "capacity", c)
        n = c.size
        for name, idx in (("links.i", self.links.i), ("links.j", self.links.j),
                          ("ambient.index", self.ambient.index)):
            if idx.size and (idx.min() < 0 or idx.max() >= n):
                raise ValueError(f"ParticleNetwork.{name}: indices must be in [0, {n})")

    @property
    def n(self) -> int:
        return self.capacity.size

    def laplacian(self) -> sp.csr_matrix:
        """Conductance matrix of the internal links (W/K)."""
        return conductance_matrix(self.n, self.links)

    def ambient_diagonal(self) -> np.ndarray:
        """Σ of ambient conductances per node (W/K)."""
        return np.bincount(self.ambient.index, weights=self.ambient.conductance,
                           minlength=self.n)


def conductance_matrix(n: int, links: Links) -> sp.csr_matrix:
    """Symmetric graph Laplacian Σ H (e_i − e_j)(e_i − e_j)ᵀ, n × n, W/K (duplicates add)."""
    i, j, h = links.i, links.j, links.conductance
    rows = np.concatenate([i, j, i, j])
    cols = np.concatenate([i, j, j, i])
    vals = np.concatenate([h, h, -h, -h])
    return sp.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()


def effusivity(conductivity, density, heat_capacity) -> np.ndarray:
    """Thermal effusivity e = √(k ρ c), J/(m² K s^½)."""
    return np.sqrt(np.asarray(conductivity, float) * np.asarray(density, float)
                   * np.asarray(heat_capacity, float))


def effusivity_share(e_i, e_j) -> np.ndarray:
    """Fraction of a contact's dissipated power that goes into body i: e_i/(e_i + e_j)."""
    e_i, e_j = np.asarray(e_i, float), np.asarray(e_j, float)
    return e_i / (e_i + e_j)


def split_contact_power(n: int, i, j, power, e_i, e_j) -> np.ndarray:
    """Per-node heat source (W, length n) from contacts (i, j) dissipating ``power`` (W),
    split by effusivity. Use j = −1 for a wall contact: the wall's share is dropped here
    (give it to the container with :meth:`thermal.container.ContainerModel.point_load`)."""
    i, j = _ints(i), _ints(j)
    p = _floats(power, i.size)
    share = _floats(effusivity_share(e_i, e_j), i.size)
    out = np.bincount(i, weights=p * share, minlength=n)
    inner = j >= 0
    out += np.bincount(j[inner], weights=(p * (1.0 - share))[inner], minlength=n)
    return out


def coordination(n: int, links: Links) -> np.ndarray:
    """Number of links at each node."""
    return np.bincount(links.i, minlength=n) + np.bincount(links.j, minlength=n)


def mixing_conductance(i, j, distance, capacity, d_self, z=None) -> np.ndarray:
    """Conductance (W/K) that mimics self-diffusion D (m²/s, scalar or per node) on the
    neighbour links (i, j) of centre distance ``distance`` (m): 6 D C̄ / (Z̄ ℓ²).

    ``capacity`` is per node (J/K); ``z`` the coordination per node (default: counted from
    the links given)."""
    i, j = _ints(i), _ints(j)
    cap = _floats(capacity)
    n = cap.size
    ell = _floats(distance, i.size)
    if z is None:
        z = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    z = _floats(z, n)
    d = _floats(d_self, n) if np.ndim(d_self) else np.full(n, float(d_self))
    c_bar = 2.0 * cap[i] * cap[j] / (cap[i] + cap[j])
    z_bar = 0.5 * (z[i] + z[j])
    d_bar = 0.5 * (d[i] + d[j])
    return 6.0 * d_bar * c_bar / (z_bar * ell * ell)

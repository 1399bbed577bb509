"""The free vibration modes of the cup: bottom disc, cylindrical side wall and optional lid.

The cup (:class:`Cup`) is one solid of one isotropic material (:class:`acoustic.axisym_elastic.Solid`)
and one wall thickness t: the bottom disc r ≤ R + t, −t ≤ z ≤ 0, the side wall R ≤ r ≤ R + t,
0 ≤ z ≤ H and, with a lid, the disc r ≤ R + t, H ≤ z ≤ H + t. The lid is bonded to the side
wall (the same solid, no joint). R and H are the inner radius and height, so the balls see the
inner faces z = 0, r = R and z = H.

Supports (``support``): ``"clamped"``, the outer bottom face z = −t bolted to a rigid shaker
table (u = 0 there; the table's rigid drive motion is not a mode), and ``"free"``, whose six
rigid-body modes (translation along and rotation about z at n = 0, each a single mode; the
lateral translation and the tilt at n = 1, each a pair) come out near 0 Hz and are recognised
(below 1e-3 of √(E/ρ)/(2π(R + t))) and excluded; :attr:`CupModes.rigid_modes` counts them.

Every harmonic n = 0, 1, 2, … is solved on the (r, z) section (:mod:`acoustic.axisym_elastic`)
for all modes below ``f_max`` (default 20 kHz), on quadrilaterals of edge t/m (:func:`section_divisions`:
m ≥ 2, and at least acoustic.wall_mesh.ELEMENTS_PER_HALF_WAVELENGTH per Kirchhoff bending half wavelength at
``f_max``: t/2 to 24.5 kHz on the paper's 5 mm PMMA cup, t/3 to 50 kHz), until, from n = 2 on, a harmonic has none below
the limit and its lowest frequency is above its predecessor's. The result (:class:`CupModes`)
lists 3D modes: an n = 0 mode once, an n ≥ 1 mode twice, as its cos nθ orientation
(u_r, u_θ, u_z) = (U cos nθ, V sin nθ, W cos nθ) and its sin nθ orientation
(U sin nθ, −V cos nθ, W sin nθ), each normalized to unit modal mass ∫ ρ |φ|² dV = 1, so that a
point force F at x drives mode k with the generalized force F·φ_k(x)
(:meth:`CupModes.shapes_at`, any points in the solid, the inner faces included), and the outer
surface moves normal to itself by :meth:`CupModes.normal_displacement`.

:func:`cup_modes` caches a solve on disk, keyed by a hash of geometry, material, support,
frequency limit and mesh size: an ``.npz`` of plain arrays, read with ``allow_pickle=False``,
written atomically; an unreadable or mismatching file is recomputed and replaced.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from skfem import Basis, ElementQuad2, MeshQuad

from .wall_mesh import section_divisions
from .axisym_elastic import (Solid, axis_constraints, constraint_map, harmonic_matrices,
                             harmonic_parts, mass_matrix, modes_below, section_basis, section_mesh)

__all__ = ["Cup", "CupModes", "SUPPORTS", "cup_modes", "solve_cup_modes", "cup_section", "section_divisions"]

SUPPORTS = ("clamped", "free")
CACHE_VERSION = 1
RIGID_FRACTION = 1e-3
PARTS = ("bottom", "side", "lid")


def default_mesh_size(cup: "Cup", solid: Solid, f_max: float) -> float:
    """The section mesh's edge for modes below ``f_max``: t / :func:`section_divisions`."""
    return cup.wall_thickness / section_divisions(solid, cup.wall_thickness, f_max)


@dataclass(frozen=True)
class Cup:
    """Inner radius R, inner height H, wall thickness t (m; bottom, side and lid alike) and
    whether a lid closes it."""

    inner_radius: float
    inner_height: float
    wall_thickness: float
    lid: bool = True

    @property
    def outer_radius(self) -> float:
        return self.inner_radius + self.wall_thickness

    def part(self, r, z):
        """0 bottom, 1 side, 2 lid for points (r, z) of the section."""
        return np.where(z < 0, 0, np.where(z > self.inner_height, 2, 1))

    def outer_faces(self):
        """The outer surface as (name, (r0, z0), (r1, z1), (n_r, n_z)) segments of the section:
        the bottom's underside, the side's outside, and the lid's top face (with a lid) or the
        rim and the inner faces (without: the inside of an open cup is outside air)."""
        R, H, t, Ro = self.inner_radius, self.inner_height, self.wall_thickness, self.outer_radius
        faces = [("bottom", (0.0, -t), (Ro, -t), (0.0, -1.0)),
                 ("side", (Ro, -t), (Ro, H + t if self.lid else H), (1.0, 0.0))]
        if self.lid:
            faces.append(("lid", (0.0, H + t), (Ro, H + t), (0.0, 1.0)))
        else:
            faces += [("rim", (R, H), (Ro, H), (0.0, 1.0)),
                      ("inner side", (R, 0.0), (R, H), (-1.0, 0.0)),
                      ("inner bottom", (0.0, 0.0), (R, 0.0), (0.0, 1.0))]
        return faces


def _edges(a: float, b: float, h: float, at_least: int = 1) -> np.ndarray:
    return np.linspace(a, b, max(at_least, int(np.ceil((b - a) / h - 1e-9))) + 1)


def cup_section(cup: Cup, mesh_size: float) -> MeshQuad:
    """The (r, z) section of ``cup`` in quadrilaterals of edge at most ``mesh_size``, at least
    two through the wall."""
    R, H, t = cup.inner_radius, cup.inner_height, cup.wall_thickness
    r = np.concatenate([_edges(0, R, mesh_size), _edges(R, R + t, mesh_size, 2)[1:]])
    z = np.concatenate([_edges(-t, 0, mesh_size, 2), _edges(0, H, mesh_size)[1:]])
    if cup.lid:
        z = np.concatenate([z, _edges(H, H + t, mesh_size, 2)[1:]])
    return section_mesh(r, z, lambda rc, zc: (zc < 0) | (zc > H) | (rc > R))


@dataclass
class CupModes:
    """The modes of a cup below ``f_max``, as 3D modes sorted by frequency (see the module doc).

    ``frequency`` (Hz), ``harmonic`` n, ``orientation`` (0: cos nθ, 1: sin nθ) and ``section``
    (column of ``shapes``) per 3D mode; ``shapes`` (ndofs × section modes) are the (U, V, W) dof
    vectors of the section modes, unit modal mass in 3D. ``solve_seconds`` and ``harmonic_seconds``
    are the cost of the solve that made them (a cache hit keeps the original's)."""

    cup: Cup
    solid: Solid
    support: str
    f_max: float
    mesh_size: float
    mesh: MeshQuad
    shapes: np.ndarray
    section_frequency: np.ndarray
    section_harmonic: np.ndarray
    rigid_modes: int
    solve_seconds: float
    harmonic_seconds: np.ndarray
    from_cache: bool = False
    frequency: np.ndarray = field(init=False)
    harmonic: np.ndarray = field(init=False)
    orientation: np.ndarray = field(init=False)
    section: np.ndarray = field(init=False)

    def __post_init__(self):
        n = self.section_harmonic
        sec = np.concatenate([np.arange(n.size), np.flatnonzero(n > 0)])
        ori = np.concatenate([np.zeros(n.size, int), np.ones(int((n > 0).sum()), int)])
        order = np.lexsort((ori, sec, self.section_frequency[sec]))
        self.section, self.orientation = sec[order], ori[order]
        self.frequency = self.section_frequency[self.section]
        self.harmonic = n[self.section]
        self._basis = section_basis(self.mesh)
        self._scalar = Basis(self.mesh, ElementQuad2(), intorder=5)

    @property
    def ndofs(self) -> int:
        return self._basis.N

    def section_values(self, r, z) -> np.ndarray:
        """(U, V, W) of every section mode at section points (r, z): (section modes, 3, P)."""
        P = self._scalar.probes(np.vstack([np.ravel(r), np.ravel(z)]).astype(float))
        return np.stack([(P @ self.shapes[idx]).T for idx in self._basis.split_indices()], axis=1)

    def shapes_at(self, r, theta, z) -> np.ndarray:
        """Every 3D mode's displacement (u_r, u_θ, u_z) at points (r, θ, z): (modes, 3, P)."""
        theta = np.ravel(theta).astype(float)
        s = self.section_values(r, z)[self.section]
        nth = self.harmonic[:, None] * theta[None, :]
        c, sn = np.cos(nth), np.sin(nth)
        cos_type = self.orientation[:, None] == 0
        radial = np.where(cos_type, c, sn)
        tangential = np.where(self.harmonic[:, None] == 0, 1.0, np.where(cos_type, sn, -c))
        return s * np.stack([radial, tangential, radial], axis=1)

    def normal_displacement(self, r, theta, z, normal) -> np.ndarray:
        """Every mode's displacement along a section normal (n_r, n_z) (a surface of revolution
        has no θ component) at points (r, θ, z): (modes, P). The velocity of mode k at
        amplitude q_k is iω_k q_k times it."""
        u = self.shapes_at(r, theta, z)
        return normal[0] * u[:, 0] + normal[1] * u[:, 2]

    def energy_shares(self) -> tuple[np.ndarray, np.ndarray]:
        """Kinetic energy shares of each section mode by part (bottom, side, lid) and by
        component (U, V, W): two arrays (section modes, 3)."""
        mesh, basis = self.mesh, self._basis
        centre = mesh.p[:, mesh.t].mean(axis=1)
        part = self.cup.part(centre[0], centre[1])
        by_part = []
        for k in range(3):
            idx = np.flatnonzero(part == k)
            if idx.size == 0:
                by_part.append(np.zeros(self.shapes.shape[1]))
                continue
            Mk = mass_matrix(section_basis(mesh, elements=idx), self.solid)
            by_part.append(np.einsum("ij,ij->j", self.shapes, Mk @ self.shapes))
        M = mass_matrix(basis, self.solid)
        by_comp = []
        for idx in basis.split_indices():
            x = np.zeros_like(self.shapes)
            x[idx] = self.shapes[idx]
            by_comp.append(np.einsum("ij,ij->j", x, M @ x))
        by_part, by_comp = np.array(by_part).T, np.array(by_comp).T
        return (by_part / by_part.sum(1, keepdims=True), by_comp / by_comp.sum(1, keepdims=True))

    def labels(self) -> list[str]:
        """A short name per section mode: the part holding most of its kinetic energy and how
        it moves there (flexural / in-plane for the discs; radial, axial, tangential for the
        side; torsional for an n = 0 mode moving along θ)."""
        parts, comps = self.energy_shares()
        out = []
        for n, p, c in zip(self.section_harmonic, parts, comps):
            k, d = int(np.argmax(p)), int(np.argmax(c))
            if n == 0 and d == 1:
                motion = "torsional"
            elif k == 1:
                motion = ("radial", "tangential", "axial")[d]
            else:
                motion = "flexural" if d == 2 else "in-plane"
            out.append(f"{PARTS[k]} {motion} ({100 * p[k]:.0f} % of kinetic energy)")
        return out


def solve_cup_modes(cup: Cup, solid: Solid, support: str = "clamped", f_max: float = 20e3,
                    mesh_size: float | None = None) -> CupModes:
    """The modes of ``cup`` below ``f_max`` (Hz) on a section mesh of ``mesh_size`` (m; default
    :func:`default_mesh_size`), without the cache."""
    if support not in SUPPORTS:
        raise ValueError(f"support must be one of {SUPPORTS}, got {support!r}")
    if mesh_size is None:
        mesh_size = default_mesh_size(cup, solid, f_max)
    start = time.perf_counter()
    mesh = cup_section(cup, mesh_size)
    basis = section_basis(mesh)
    clamped = np.empty(0, int)
    if support == "clamped":
        clamped = np.flatnonzero(np.isclose(basis.doflocs[1], -cup.wall_thickness,
                                            rtol=0, atol=1e-9 * cup.wall_thickness))
    f_rigid = RIGID_FRACTION * np.sqrt(solid.youngs_modulus / solid.density) / (2 * np.pi * cup.outer_radius)
    freqs, harmonics, vectors, seconds = [], [], [], []
    parts = harmonic_parts(basis, solid)
    rigid, n, previous_lowest, first = 0, 0, -np.inf, 12
    while True:
        t0 = time.perf_counter()
        K, M = harmonic_matrices(basis, solid, n, parts)
        fixed, slaves = axis_constraints(basis, n)
        T = constraint_map(basis.N, np.concatenate([fixed, clamped]), slaves)
        f, x = modes_below(K, M, T, f_max, first=first)
        first = max(6, int((f < f_max).sum()) + 4)
        is_rigid = f < f_rigid
        rigid += int(is_rigid.sum()) * (1 if n == 0 else 2)
        elastic = ~is_rigid
        lowest = f[elastic][0] if elastic.any() else np.inf
        keep = elastic & (f < f_max)
        # unit modal mass in 3D: the θ integral of cos² or sin² is π (2π at n = 0)
        x = x[:, keep] / np.sqrt(2 * np.pi if n == 0 else np.pi)
        freqs.append(f[keep]), vectors.append(x), harmonics.append(np.full(keep.sum(), n))
        seconds.append(time.perf_counter() - t0)
        if n >= 2 and not keep.any() and lowest > previous_lowest:
            break
        previous_lowest = lowest
        n += 1
    return CupModes(cup=cup, solid=solid, support=support, f_max=f_max, mesh_size=mesh_size,
                    mesh=mesh, shapes=np.hstack(vectors), section_frequency=np.concatenate(freqs),
                    section_harmonic=np.concatenate(harmonics), rigid_modes=rigid,
                    solve_seconds=time.perf_counter() - start, harmonic_seconds=np.array(seconds))


def _key(cup: Cup, solid: Solid, support: str, f_max: float, mesh_size: float) -> str:
    inputs = {"version": CACHE_VERSION, "cup": asdict(cup), "solid": asdict(solid),
              "support": support, "f_max": float(f_max), "mesh_size": float(mesh_size)}
    return hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()


def _load(path: Path, key: str, cup, solid, support, f_max, mesh_size) -> CupModes | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) != key:
                return None
            modes = CupModes(cup=cup, solid=solid, support=support, f_max=f_max,
                             mesh_size=mesh_size, mesh=MeshQuad(data["p"], data["t"]),
                             shapes=data["shapes"], section_frequency=data["section_frequency"],
                             section_harmonic=data["section_harmonic"],
                             rigid_modes=int(data["rigid_modes"]),
                             solve_seconds=float(data["solve_seconds"]),
                             harmonic_seconds=data["harmonic_seconds"], from_cache=True)
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None
    shapes_ok = (modes.shapes.shape == (modes.ndofs, modes.section_frequency.size)
                 and modes.section_harmonic.shape == modes.section_frequency.shape
                 and np.isfinite(modes.shapes).all())
    return modes if shapes_ok else None


def _save(path: Path, key: str, modes: CupModes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, key=np.array(key), p=modes.mesh.p, t=modes.mesh.t, shapes=modes.shapes,
                     section_frequency=modes.section_frequency,
                     section_harmonic=modes.section_harmonic,
                     rigid_modes=np.array(modes.rigid_modes),
                     solve_seconds=np.array(modes.solve_seconds),
                     harmonic_seconds=modes.harmonic_seconds)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def cup_modes(cup: Cup, solid: Solid, support: str = "clamped", f_max: float = 20e3,
              mesh_size: float | None = None, cache_dir: str | os.PathLike | None = None) -> CupModes:
    """:func:`solve_cup_modes`, read from ``cache_dir`` when it holds this solve, else solved
    and written there (no cache without a ``cache_dir``). The key holds the mesh size, default
    or not, so a solve on another mesh is another file."""
    if mesh_size is None:
        mesh_size = default_mesh_size(cup, solid, f_max)
    if cache_dir is None:
        return solve_cup_modes(cup, solid, support, f_max, mesh_size)
    key = _key(cup, solid, support, f_max, mesh_size)
    path = Path(cache_dir).expanduser() / f"cup_modes_{key[:24]}.npz"
    if path.exists():
        cached = _load(path, key, cup, solid, support, f_max, mesh_size)
        if cached is not None:
            return cached
    modes = solve_cup_modes(cup, solid, support, f_max, mesh_size)
    _save(path, key, modes)
    return modes

"""The cup's modes from a 3D solid mesh: the cross-check of the axisymmetric solve.

The cup of :class:`acoustic.cup_modes.Cup` (same solid, supports and lid) is meshed in
quadratic tetrahedra with curved edges (:func:`cup_mesh_3d`): a plan-view triangulation of the
disc r ≤ R + t (Delaunay inside the inner circle r = R, a structured annulus from R to R + t
with the same points on every ring), extruded through the section's z levels (the whole disc
in the bottom and the lid, the annulus in the side wall), every prism cut into three tetrahedra
by the rule that makes neighbouring cuts agree (each quadrilateral face's diagonal starts at its
lower-numbered vertex). The edge nodes lie at their edge's midpoint in (r, φ, z), so the
circles are circles, not polygons. :func:`cup_frequencies_3d` solves linear elasticity with
ElementTetP2 for the frequencies below a limit, rigid modes of a free cup excluded as in
:mod:`acoustic.cup_modes`. Every n ≥ 1 axisymmetric mode appears here as a near-degenerate pair.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.spatial import Delaunay
from skfem import Basis, BilinearForm, ElementTetP2, ElementVector, MeshTet, MeshTet2
from skfem.helpers import ddot, dot, sym_grad, trace

from .axisym_elastic import Solid, constraint_map, modes_below
from .cup_modes import RIGID_FRACTION, SUPPORTS, Cup, _edges

__all__ = ["cup_mesh_3d", "cup_frequencies_3d"]

DISC_LAYERS = 2


def _plan(cup: Cup, h: float):
    """Plan-view points (r, φ), triangles and whether each triangle is in the annulus."""
    R, Ro = cup.inner_radius, cup.outer_radius
    rings = _edges(0, R, h)[1:]
    n_wall = max(12, int(np.ceil(2 * np.pi * R / h)))
    r, phi = [0.0], [0.0]
    for i, ri in enumerate(rings[:-1]):
        m = max(6, int(np.ceil(2 * np.pi * ri / h)))
        r += [ri] * m
        phi += list((np.arange(m) + 0.5 * (i % 2)) * 2 * np.pi / m)
    wall_rings = _edges(R, Ro, h, 2)
    start = len(r)
    for ri in wall_rings:
        r += [ri] * n_wall
        phi += list(np.arange(n_wall) * 2 * np.pi / n_wall)
    r, phi = np.array(r), np.array(phi)
    inner = np.arange(start + n_wall)
    disc = Delaunay(np.column_stack([r[inner] * np.cos(phi[inner]), r[inner] * np.sin(phi[inner])]))
    tris = [disc.simplices]
    j = np.arange(n_wall)
    for k in range(len(wall_rings) - 1):
        a, b = start + k * n_wall + j, start + k * n_wall + (j + 1) % n_wall
        c, d = a + n_wall, b + n_wall
        tris += [np.column_stack([a, b, d]), np.column_stack([a, d, c])]
    annulus = np.concatenate([np.zeros(len(disc.simplices), bool),
                              np.ones(2 * n_wall * (len(wall_rings) - 1), bool)])
    return r, phi, np.vstack(tris), annulus


def cup_mesh_3d(cup: Cup, mesh_size: float) -> MeshTet2:
    """Quadratic tetrahedra of the cup, edges at most about ``mesh_size``, at least two
    through the wall."""
    H, t = cup.inner_height, cup.wall_thickness
    r, phi, tris, annulus = _plan(cup, mesh_size)
    z = np.concatenate([_edges(-t, 0, mesh_size, DISC_LAYERS), _edges(0, H, mesh_size)[1:]])
    if cup.lid:
        z = np.concatenate([z, _edges(H, H + t, mesh_size, DISC_LAYERS)[1:]])
    n2 = r.size
    tets = []
    tri = np.sort(tris, axis=1)
    for k in range(z.size - 1):
        zc = 0.5 * (z[k] + z[k + 1])
        layer = tri if (zc < 0 or zc > H) else tri[annulus]
        a, b, c = (layer[:, i] + k * n2 for i in range(3))
        A, B, C = a + n2, b + n2, c + n2
        tets += [np.column_stack(v) for v in ((a, b, c, C), (a, b, B, C), (a, A, B, C))]
    tets = np.vstack(tets)
    used, tets = np.unique(tets, return_inverse=True)
    tets = tets.reshape(-1, 4)
    rr, pp, zz = r[used % n2], phi[used % n2], z[used // n2]
    mesh = MeshTet(np.vstack([rr * np.cos(pp), rr * np.sin(pp), zz]), tets.T)
    # edge nodes at the (r, φ, z) midpoint: on the rings and the wall's circles they stay on the circle
    i, j = mesh.edges
    dphi = np.angle(np.exp(1j * (pp[j] - pp[i])))
    rm, pm, zm = 0.5 * (rr[i] + rr[j]), pp[i] + 0.5 * dphi, 0.5 * (zz[i] + zz[j])
    mid = np.vstack([rm * np.cos(pm), rm * np.sin(pm), zm])
    axis = (rr[i] == 0) | (rr[j] == 0)
    mid[:, axis] = 0.5 * (mesh.p[:, i[axis]] + mesh.p[:, j[axis]])
    return MeshTet2(np.hstack([mesh.p, mid]), mesh.t, sort_t=False)


def cup_frequencies_3d(cup: Cup, solid: Solid, support: str = "clamped", f_max: float = 20e3,
                       mesh_size: float | None = None):
    """The cup's frequencies below ``f_max`` (Hz, ascending, each 3D mode once) from the 3D
    mesh, the number of rigid modes excluded, and the number of dofs."""
    if support not in SUPPORTS:
        raise ValueError(f"support must be one of {SUPPORTS}, got {support!r}")
    mesh_size = cup.wall_thickness / 2 if mesh_size is None else mesh_size
    mesh = cup_mesh_3d(cup, mesh_size)
    basis = Basis(mesh, ElementVector(ElementTetP2()), intorder=3)
    lam, mu = solid.lame
    rho = solid.density

    @BilinearForm
    def stiffness(u, v, w):
        eu, ev = sym_grad(u), sym_grad(v)
        return lam * trace(eu) * trace(ev) + 2 * mu * ddot(eu, ev)

    @BilinearForm
    def mass(u, v, w):
        return rho * dot(u, v)

    K, M = stiffness.assemble(basis).tocsr(), mass.assemble(basis).tocsr()
    fixed = np.empty(0, int)
    if support == "clamped":
        fixed = np.flatnonzero(np.isclose(basis.doflocs[2], -cup.wall_thickness, rtol=0,
                                          atol=1e-9 * cup.wall_thickness))
    T = constraint_map(basis.N, fixed) if fixed.size else sp.identity(basis.N, format="csr")
    f, _ = modes_below(K, M, T, f_max, first=10)
    f_rigid = RIGID_FRACTION * np.sqrt(solid.youngs_modulus / solid.density) / (2 * np.pi * cup.outer_radius)
    rigid = f < f_rigid
    return f[~rigid & (f < f_max)], int(rigid.sum()), basis.N

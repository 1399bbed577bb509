"""Free vibration of an axisymmetric elastic solid, one circumferential harmonic at a time.

A solid of revolution about the z axis, of one isotropic material (:class:`Solid`), is meshed
in its (r, z) section (:func:`section_mesh`: rectangles of a tensor grid, 9-node quadratic
quadrilaterals, ``ElementQuad2``). Its displacement, for harmonic n, is

    u_r = U(r, z) cos nθ,   u_θ = V(r, z) sin nθ,   u_z = W(r, z) cos nθ

(n = 0: u_θ = V(r, z), which holds the torsional modes as well). The other family, the same
rotated by π/(2n), has the same frequencies, so each n ≥ 1 mode is a degenerate pair in 3D.
The strains in cylindrical coordinates (θ dependence dropped: it integrates to π, or 2π for
n = 0, in stiffness and mass alike) are

    ε_rr = U_r,  ε_θθ = (U + nV)/r,  ε_zz = W_z,  γ_rz = U_z + W_r,
    γ_rθ = V_r − (nU + V)/r,  γ_θz = V_z − nW/r,

and the stiffness and mass are ∫ σ(u):ε(v) r dr dz and ∫ ρ u·v r dr dz (:func:`harmonic_matrices`).
Where the section touches the axis (a disc), the displacement must be single-valued and the
strains finite at r = 0: n = 0: U = V = 0; n = 1: W = 0, U + V = 0 (a lateral translation of
the axis, u_x = U = −V); n ≥ 2: U = V = W = 0 (:func:`axis_constraints`). Constraints enter as a
sparse map from free coordinates to the dofs (:func:`constraint_map`), and the generalized
eigenproblem K φ = ω² M φ is solved by shift-invert Lanczos for every mode below a frequency
limit (:func:`modes_below`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, eigsh, splu
from skfem import Basis, BilinearForm, ElementQuad2, ElementVector, MeshQuad

__all__ = ["Solid", "section_mesh", "section_basis", "harmonic_parts", "harmonic_matrices", "mass_matrix", "axis_constraints",
           "constraint_map", "modes_below"]


@dataclass(frozen=True)
class Solid:
    """An isotropic linear-elastic material: Young's modulus E (Pa), Poisson's ratio ν, density ρ (kg/m³)."""

    youngs_modulus: float
    poisson_ratio: float
    density: float

    @property
    def lame(self) -> tuple[float, float]:
        E, nu = self.youngs_modulus, self.poisson_ratio
        return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def section_mesh(r_edges, z_edges, keep) -> MeshQuad:
    """Quadrilaterals of the tensor grid ``r_edges`` × ``z_edges`` whose centres (r, z) satisfy
    ``keep(r, z)`` (vectorized)."""
    mesh = MeshQuad.init_tensor(np.asarray(r_edges, float), np.asarray(z_edges, float))
    centre = mesh.p[:, mesh.t].mean(axis=1)
    drop = np.flatnonzero(~keep(centre[0], centre[1]))
    return mesh.remove_elements(drop) if drop.size else mesh


def section_basis(mesh: MeshQuad, elements=None) -> Basis:
    """(U, V, W) on ``mesh``, quadratic; quadrature exact for the mass (degree 5 per direction
    with the radius factor)."""
    return Basis(mesh, ElementVector(ElementQuad2(), 3), intorder=5, elements=elements)


def _strains(u, r):
    """The harmonic-independent and the per-n parts of the strain: ε = ε_a + n ε_b."""
    U, V, W = u[0], u[1], u[2]
    (Ur, Uz), (Vr, Vz), (Wr, Wz) = u.grad
    zero = 0 * U
    return ((Ur, U / r, Wz, Uz + Wr, Vr - V / r, Vz),
            (zero, V / r, zero, zero, -U / r, -W / r))


def _energy(a, b, lam, mu):
    return (lam * (a[0] + a[1] + a[2]) * (b[0] + b[1] + b[2])
            + 2 * mu * (a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
            + mu * (a[3] * b[3] + a[4] * b[4] + a[5] * b[5]))


def harmonic_parts(basis: Basis, solid: Solid):
    """(A, B, C, M), CSR, with the stiffness of harmonic n K(n) = A + n (B + Bᵀ) + n² C and M
    the mass, per radian of θ-integral: assembled once for every n."""
    lam, mu = solid.lame

    def form(i, j):
        @BilinearForm
        def part(u, v, w):
            return _energy(_strains(u, w.x[0])[i], _strains(v, w.x[0])[j], lam, mu) * w.x[0]
        return part.assemble(basis).tocsr()

    return form(0, 0), form(1, 0), form(1, 1), mass_matrix(basis, solid)


def mass_matrix(basis: Basis, solid: Solid):
    """∫ ρ u·v r dr dz (CSR), per radian of θ-integral."""
    rho = solid.density

    @BilinearForm
    def mass(u, v, w):
        return rho * (u[0] * v[0] + u[1] * v[1]
                      + u[2] * v[2]) * w.x[0]

    return mass.assemble(basis).tocsr()


def harmonic_matrices(basis: Basis, solid: Solid, n: int, parts=None):
    """Stiffness and mass (CSR) of harmonic ``n`` on ``basis``, per radian of θ-integral
    (``parts``: :func:`harmonic_parts` of the same basis and solid, to reuse)."""
    A, B, C, M = harmonic_parts(basis, solid) if parts is None else parts
    return (A + n * (B + B.T) + n * n * C).tocsr(), M


def axis_constraints(basis: Basis, n: int, tol: float = 1e-12):
    """Regularity on the axis r = 0 for harmonic ``n``: (dofs set to zero, pairs (u, v) with
    dof v = −dof u)."""
    on_axis = np.abs(basis.doflocs[0]) <= tol
    U, V, W = (idx[on_axis[idx]] for idx in basis.split_indices())
    if n == 0:
        return np.concatenate([U, V]), np.empty((0, 2), int)
    if n == 1:
        # U and V dofs of one node share its location; pair them by position
        order_u = np.lexsort(basis.doflocs[:, U])
        order_v = np.lexsort(basis.doflocs[:, V])
        return W, np.column_stack([U[order_u], V[order_v]])
    return np.concatenate([U, V, W]), np.empty((0, 2), int)


def constraint_map(ndofs: int, fixed, slaves=np.empty((0, 2), int)):
    """Sparse T (ndofs × nfree) with dofs = T q: ``fixed`` dofs zero, ``slaves`` (u, v) rows
    give dof v = −dof u; every other dof is a free coordinate."""
    fixed = np.unique(np.asarray(fixed, int))
    slaves = np.asarray(slaves, int).reshape(-1, 2)
    dependent = np.union1d(fixed, slaves[:, 1])
    free = np.setdiff1d(np.arange(ndofs), dependent)
    column = np.full(ndofs, -1)
    column[free] = np.arange(free.size)
    rows = np.concatenate([free, slaves[:, 1]])
    cols = np.concatenate([column[free], column[slaves[:, 0]]])
    vals = np.concatenate([np.ones(free.size), -np.ones(len(slaves))])
    keep = cols >= 0
    return sp.csr_matrix((vals[keep], (rows[keep], cols[keep])), shape=(ndofs, free.size))


def modes_below(K, M, T, f_max: float, first: int = 12, sigma: float | None = None):
    """The eigenpairs of T'KT q = ω² T'MT q from the lowest up to at least the first with
    ω/2π ≥ ``f_max`` (Hz) (or all, for a small system): frequencies (Hz, ascending; negative
    round-off of rigid modes kept as −|f|) and dof vectors (columns, M-normalized per radian).
    Asks Lanczos for ``first`` modes and doubles until one lies at or above the limit. ``sigma`` (rad²/s²) is the shift; the default, slightly negative, also serves a
    free solid whose K is singular."""
    Kr = (T.T @ K @ T).tocsc()
    Mr = (T.T @ M @ T).tocsc()
    size = Kr.shape[0]
    if sigma is None:
        sigma = -(2 * np.pi * 1e-3 * f_max) ** 2
    k = min(first, size - 2)
    # a symmetric fill-reducing ordering: about half the fill of SuperLU's default on 3D meshes
    lu = splu((Kr - sigma * Mr).tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})
    shifted_inverse = LinearOperator(Kr.shape, matvec=lu.solve, dtype=float)
    while True:
        w2, q = eigsh(Kr, k=k, M=Mr, sigma=sigma, which="LM", OPinv=shifted_inverse)
        order = np.argsort(w2)
        w2, q = w2[order], q[:, order]
        f = np.sign(w2) * np.sqrt(np.abs(w2)) / (2 * np.pi)
        if f[-1] >= f_max or k >= size - 2:
            break
        k = min(2 * k, size - 2)
    x = T @ q
    x /= np.sqrt(np.einsum("ij,ij->j", x, M @ x))
    return f, x

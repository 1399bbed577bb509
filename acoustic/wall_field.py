"""k-Wave field of a rigid body whose surface moves: a velocity source on a voxelised body.

The body is a set of grid cells (``solid``, an (n, n, n) bool array), in air everywhere (one
density, one sound speed: a density contrast large enough to make the body opaque makes the
pseudospectral solver unstable, measured: NaN at 10³, growth at 10²). Instead the body is
imposed on the fields at every step:

* **Velocity.** k-Wave keeps u_a on the staggered node x_i + ½dx e_a. Every node with a solid
  cell on at least one side is a body node (:func:`body_nodes`); after each velocity update its
  u_a is overwritten (a Dirichlet velocity source, what k-Wave's ``u_mode = "dirichlet"`` does)
  by the a-component of the wall's velocity vector v_n n at the nearest point of the true surface
  (the caller's). The nodes on the staircase between solid and air cells carry the surface
  motion: the staircase faces along a cover the projected area |n_a| dS of a surface element,
  so their volume flux is Σ_a v_n n_a · n_a dS = v_n dS. The nodes inside carry the same
  velocity continued inward along the normal, so that u has no jump at the surface for the
  spectral derivatives to ring on (with the inside held at rest, a breathing sphere of 4 cells
  radiated 8-14 % too much, measured).
* **Pressure.** The density of each solid cell is overwritten by its value at the cell's
  mirror image across the surface (:func:`mirror_stencil`, trilinear from air cells), the
  rigid-wall image: the pressure is even across the wall, its gradient there is carried by
  the imposed velocity, and the air inside a hollow body (filled solid here) does not exist.

Measured (tests/acoustic/test_wall_field.py, docs/wall_radiation.md): a breathing sphere of 6
cells radiates within 0.9 % of the analytic power at 11 points per wavelength or more, a baffled
piston of 5 cells within 1.1 %; both fall below it as the grid coarsens (the piston 2.5 % low at
8.6, 5.2 % at 5.7 points per wavelength): a body needs a finer grid than the free field's 3.

Timing: after step n (0-based) ``sim.u`` holds u((n + ½)dt), so sample n of a node's signal
is the wall velocity at (n + ½)dt.

The closed recording surface of :class:`acoustic.field.SurfaceRecorder` measures the radiated
energy; a body may cross it only where its velocity normal to the crossing face is nil (a
rigid baffle), and that face is then left out (:func:`baffled_energy`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy import ndimage

from .field import FieldGrid, FieldResult, make_simulation, step_field

__all__ = ["BodyNodes", "body_nodes", "mirror_stencil", "node_signals", "run_body_field", "baffled_energy"]


@dataclass(frozen=True)
class BodyNodes:
    """The staggered velocity nodes of a voxelised body: ``axis`` (F,) of the node's velocity
    component, ``cell`` (F,) flat C-order index i of the node x_i + ½dx e_axis, ``position``
    (F, 3) of the node (m, from the grid centre) and ``surface`` (F,): air on one side."""

    axis: np.ndarray
    cell: np.ndarray
    position: np.ndarray
    surface: np.ndarray

    @property
    def count(self) -> int:
        return int(self.axis.size)


def body_nodes(grid: FieldGrid, solid: np.ndarray) -> BodyNodes:
    """Every staggered velocity node with a solid cell on at least one side (module doc)."""
    solid = np.asarray(solid, dtype=bool)
    n = grid.n
    if solid.shape != (n, n, n):
        raise ValueError(f"solid has shape {solid.shape}, the grid is {(n, n, n)}")
    axes, cells, pos, surf = [], [], [], []
    for a in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[a], hi[a] = slice(0, n - 1), slice(1, n)  # no node across the periodic wrap
        here, there = solid[tuple(lo)], solid[tuple(hi)]
        idx = np.nonzero(here | there)
        axes.append(np.full(idx[0].size, a))
        cells.append(np.ravel_multi_index(idx, (n, n, n)))
        p = np.stack([grid.coords(i) for i in idx], axis=1)
        p[:, a] += 0.5 * grid.dx
        pos.append(p)
        surf.append(here[idx] != there[idx])
    return BodyNodes(np.concatenate(axes), np.concatenate(cells), np.concatenate(pos), np.concatenate(surf))


def mirror_stencil(solid: np.ndarray):
    """(cells, indices, weights): for every solid cell (flat index), the air cells (B, 8) and
    trilinear weights (B, 8) of its mirror point x' = 2 x_s − x, x_s half a cell short of the
    nearest air cell along the line to it (exact for a flat face along a grid plane)."""
    solid = np.asarray(solid, dtype=bool)
    shape = np.array(solid.shape)
    _, inds = ndimage.distance_transform_edt(solid, return_indices=True)
    b = np.array(np.nonzero(solid), dtype=float)
    a = inds[:, solid].astype(float)
    d = a - b
    m = 2 * a - d / np.linalg.norm(d, axis=0, keepdims=True) - b
    lo = np.floor(m).astype(int)
    fr = m - lo
    idx, w = [], []
    for corner in range(8):
        off = np.array([(corner >> k) & 1 for k in range(3)])[:, None]
        c = np.clip(lo + off, 0, shape[:, None] - 1)
        wk = np.prod(np.where(off == 1, fr, 1 - fr), axis=0)
        idx.append(np.ravel_multi_index(tuple(c), solid.shape))
        w.append(np.where(solid[tuple(c)], 0.0, wk))  # only air cells hold a field to mirror
    idx, w = np.stack(idx, axis=1), np.stack(w, axis=1)
    total = w.sum(axis=1)
    none = total <= 0  # a mirror point among solid cells only: take the nearest air cell
    idx[none, 0] = np.ravel_multi_index(tuple(a[:, none].astype(int)), solid.shape)
    w[none, 0], total[none] = 1.0, 1.0
    return np.flatnonzero(solid.ravel()), idx, w / total[:, None]


def node_signals(nodes: BodyNodes, normal: np.ndarray, v_n: np.ndarray) -> np.ndarray:
    """u_a on the body nodes (F, samples): the a-component v_n n_a of the wall velocity, for the
    outward unit ``normal`` (F, 3) at each node's nearest surface point and the normal velocity
    ``v_n`` (F, samples) there, sampled at (n + ½)dt."""
    normal = np.asarray(normal, dtype=float)
    return np.asarray(v_n, dtype=float) * normal[np.arange(nodes.count), nodes.axis][:, None]


def run_body_field(grid: FieldGrid, solid: np.ndarray, nodes: BodyNodes, u_nodes: np.ndarray, *,
                   record_surface: bool = True, dtype=np.float32, fft_workers: int | None = None,
                   on_step: Callable | None = None) -> FieldResult:
    """Run k-Wave for ``grid.nt`` steps with the body ``solid`` imposed (module doc), its nodes
    held at ``u_nodes`` (F, samples; at rest after the last sample)."""
    u_nodes = np.asarray(u_nodes, dtype=dtype)
    if u_nodes.shape[0] != nodes.count:
        raise ValueError(f"u_nodes has {u_nodes.shape[0]} rows, the body has {nodes.count} nodes")
    sim = make_simulation(grid, None, dtype=dtype, fft_workers=fft_workers, record_center=False)
    rows = [np.flatnonzero(nodes.axis == a) for a in range(3)]
    samples = u_nodes.shape[1]

    def hold(a):
        cells, rest = nodes.cell[rows[a]], np.zeros(rows[a].size, dtype=dtype)

        def op(t, field):
            # the solver hands over a fresh contiguous array each step, so in place is safe
            field.reshape(-1)[cells] = u_nodes[rows[a], t] if t < samples else rest
            return field

        return op

    cells, idx, w = mirror_stencil(solid)
    w = w.astype(dtype)

    def mirror(t, field):
        flat = field.reshape(-1)
        flat[cells] = np.einsum("bk,bk->b", flat[idx], w)
        return field

    sim._source_u_ops = [hold(a) for a in range(3)]
    sim._source_p_ops = [mirror] * 3  # each density split is mirrored alike: p = c² Σ ρ_i
    return step_field(sim, grid, record_surface=record_surface, dtype=dtype, on_step=on_step)


def baffled_energy(result: FieldResult, faces=((2, -1),)) -> FieldResult:
    """The same record with the recording faces ``faces`` ((axis, side) pairs) left out: their
    normal velocity set to nil, for a rigid baffle that crosses them."""
    s = result.surface
    un = [np.zeros_like(u) if f in set(faces) else u for u, f in zip(s.un, s.faces)]
    surface = type(s)(p=s.p, un=un, dS=s.dS, faces=s.faces)
    return FieldResult(grid=result.grid, surface=surface, extra=result.extra)

"""k-Wave field with sources supplied one step at a time, for a DEM in lockstep.

:func:`run_field_streamed` is :func:`acoustic.field.run_field` (same solver, same
grid, same closed-surface recorder, :class:`~acoustic.field.SurfaceRecorder`), except
that the sources are not (sources × steps) arrays: before step n it calls
``sources_at(n)``, which returns that step's sources only, a :class:`StepSources`
(or None for none).  Nothing but the surface record grows with nt.

Sources of one step
-------------------
``cells`` are flat C-order indices into the (n, n, n) grid (``np.ravel_multi_index(idx,
(n,)*3)``); a cell may appear several times, and its entries add.

* ``force`` (k, 3), N on the fluid: component a acts at the staggered velocity node
  ``cell + ½ e_a`` (where k-Wave keeps u_a), as :class:`~acoustic.field.PointForce`
  does: ``ρ₀ ∂u/∂t = F δ(x)``, i.e. ``u_a += F_a dt/(ρ₀ dx³)`` per step (k-Wave's
  additive velocity source ``s·2c₀dt/dx`` with ``s = F/(2ρ₀c₀dx²)``).
* ``q`` (k,), m³/s, volume-velocity rate at the cell centre, a mass source
  ``∂ρ/∂t = ρ₀ q δ(x)``: ``ρ += ρ₀ q dt/dx³`` per step (k-Wave's ``s·2dt/(c₀dx)``,
  summed over its three split densities, with ``s = ρ₀c₀q/(2dx²)``).  It is added to
  the x-split density only: the three splits differ only inside the PML, where no
  source may be, so this saves two injections.

Timing: sample n of a force enters the velocity update u((n−½)dt) → u((n+½)dt),
centred on t = n dt; sample n of q enters ρ(n dt) → ρ((n+1)dt).  With the default
two-tap injection (below) both are delayed by half a step more.

Injection, chosen by measurement
--------------------------------
k-Wave's own additive source multiplies the source by ``source_kappa = cos(c|k|dt/2)``
in k-space (one FFT pair per injected field per step).  Leapfrog injection of a point
source without it radiates ``1/cos²(ωdt/2)`` times the analytic energy: on the
radiating shell |k| = ω/c the discrete resonance has residue ``1/cos(ωdt/2)`` times the
continuous one.  Measured on the 48³ grid of tests/acoustic/test_field_power.py
(ppw 3 at 80 kHz, cfl 0.3), radiated energy through the closed surface / analytic:

====================================  ==============  ==============
injection                             Ricker 20 kHz   Ricker 40 kHz
====================================  ==============  ==============
unfiltered (one cell as is; not kept) 1.0068          1.0310
``kappa``: k-Wave's cos(c|k|dt/2)     0.9990          0.9992
``average`` (default): ½(s_n+s_{n−1}) 0.9990          0.9992
====================================  ==============  ==============

(same numbers for a monopole to 4e-4).  The two-tap average ``½(s_n + s_{n−1})`` has
the response ``cos(ωdt/2) e^{iωdt/2}``: on the radiating shell it is k-Wave's filter
times a half-step delay, so it radiates the same energy (measured equal to 2e-5) at no
FFT cost; it differs from ``kappa`` only in the non-radiating near field of the cell.
``kappa`` reproduces :func:`~acoustic.field.run_field` with ``compensate=False``
(surface energy equal to 2e-7).  Note that ``run_field``'s default
``compensate=True`` pre-filters by 1/cos(ωdt/2) and so radiates like the unfiltered
row (+0.7 % and +3.1 % here).

Memory: the solver's fields (about 12 grid-sized arrays), one grid-sized buffer for
``kappa``, this step's and the previous step's sources, and the surface record
(``12 · nt · m²`` values of ``dtype``, m the face width in cells); the solver's own
centre sensor records one step only.  Nothing else depends on nt.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .field import FieldGrid, FieldResult, make_simulation, step_field

__all__ = ["StepSources", "run_field_streamed", "INJECTIONS"]

INJECTIONS = ("average", "kappa")


@dataclass
class StepSources:
    """Sources of one step: ``cells`` (k,) flat C-order indices; ``force`` (k, 3) N on the
    fluid at the staggered nodes ``cell + ½e_a``; ``q`` (k,) volume-velocity rate, m³/s."""

    cells: np.ndarray
    force: np.ndarray | None = None
    q: np.ndarray | None = None

    def __post_init__(self):
        self.cells = np.asarray(self.cells, dtype=np.int64).reshape(-1)
        k = self.cells.size
        if self.force is not None:
            self.force = np.asarray(self.force, dtype=float)
            if self.force.shape != (k, 3):
                raise ValueError(f"StepSources.force: shape {self.force.shape}, need ({k}, 3) for {k} cells")
        if self.q is not None:
            self.q = np.asarray(self.q, dtype=float).reshape(-1)
            if self.q.size != k:
                raise ValueError(f"StepSources.q: {self.q.size} values for {k} cells")

    @staticmethod
    def concat(parts, weights=None) -> "StepSources | None":
        """One StepSources holding all ``parts`` (None entries skipped), each scaled by its weight."""
        weights = [1.0] * len(parts) if weights is None else weights
        items = [(p, w) for p, w in zip(parts, weights) if p is not None]
        if not items:
            return None
        cells = np.concatenate([p.cells for p, _ in items])
        force = q = None
        if any(p.force is not None for p, _ in items):
            force = np.concatenate([w * p.force if p.force is not None else np.zeros((p.cells.size, 3)) for p, w in items])
        if any(p.q is not None for p, _ in items):
            q = np.concatenate([w * p.q if p.q is not None else np.zeros(p.cells.size) for p, w in items])
        return StepSources(cells, force, q)


def _check_cells(grid: FieldGrid, cells: np.ndarray, inside_surface: bool, n: int) -> None:
    if cells.size == 0:
        return
    size = grid.n**3
    if cells.min() < 0 or cells.max() >= size:
        raise ValueError(f"sources_at({n}).cells: indices in [{cells.min()}, {cells.max()}], grid has {size} cells")
    if inside_surface:
        idx = np.stack(np.unravel_index(cells, (grid.n,) * 3))
        # the force on a cell's +½ node must be inside too, hence strictly between the faces
        if idx.min() <= grid.surface_lo or idx.max() >= grid.surface_hi:
            raise ValueError(f"sources_at({n}).cells: index range [{idx.min()}, {idx.max()}] per axis, must lie "
                             f"strictly between the recording faces {grid.surface_lo} and {grid.surface_hi} "
                             "for their energy to be recorded")


def run_field_streamed(grid: FieldGrid, sources_at: Callable[[int], StepSources | None], *, record_surface: bool = True,
                       dtype=np.float32, fft_workers: int | None = None, injection: str = "average",
                       on_step: Callable | None = None) -> FieldResult:
    """Run k-Wave for ``grid.nt`` steps, calling ``sources_at(n)`` before step n.

    ``injection``: ``"average"`` (default, no extra FFTs) or ``"kappa"`` (k-Wave's
    k-space source filter, one FFT pair per step for each of u_x, u_y, u_z and ρ that
    has a source); both radiate the analytic energy (module doc).  ``on_step(sim, n)``
    is called after each step.  Sources must lie strictly inside the recording surface
    when it is recorded.
    """
    if injection not in INJECTIONS:
        raise ValueError(f"injection = {injection!r}: must be one of {INJECTIONS}")
    g, med = grid, grid.medium
    sim = make_simulation(g, None, dtype=dtype, fft_workers=fft_workers, record_center=False)
    shape = (g.n,) * 3
    u_scale = g.dt / (med.rho * g.dx**3)
    rho_scale = med.rho * g.dt / g.dx**3
    buf = np.zeros(g.n**3, dtype=dtype) if injection == "kappa" else None
    now: list = [None]  # the sources of the step being taken, read by the operators below

    def inject(field, cells, vals):
        if buf is not None:
            buf[:] = 0
            np.add.at(buf, cells, vals.astype(dtype))
            return field + sim._diff(buf.reshape(shape), sim.source_kappa)
        # the solver hands over a fresh contiguous array each step, so in place is safe
        np.add.at(field.reshape(-1), cells, vals.astype(dtype))
        return field

    def u_op(axis):
        def op(t, field):
            s = now[0]
            if s is None or s.force is None:
                return field
            f = s.force[:, axis]
            return inject(field, s.cells, f * u_scale) if np.any(f) else field

        return op

    def rho_op(t, field):
        s = now[0]
        if s is None or s.q is None or not np.any(s.q):
            return field
        return inject(field, s.cells, s.q * rho_scale)

    def keep(t, field):
        return field

    sim._source_u_ops = [u_op(a) for a in range(3)]
    sim._source_p_ops = [rho_op, keep, keep]

    prev = [None]

    def next_sources(n):
        s = sources_at(n)
        if s is not None:
            _check_cells(g, s.cells, record_surface, n)
        now[0] = StepSources.concat([s, prev[0]], [0.5, 0.5]) if injection == "average" else s
        prev[0] = s

    return step_field(sim, g, record_surface=record_surface, dtype=dtype, on_step=on_step, before_step=next_sources)

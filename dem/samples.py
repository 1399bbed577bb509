"""What a DEM run hands its readers: ``Sample`` (a recorded step) and ``ForceSample`` (contact forces).

Both are frozen: a reader may keep one, but it may not change it for the next reader. The
arrays themselves are not copied (freezing binds the fields, not their contents): a reader
that edits an array copies it first. Per-wall axes are in ``dem.ledger.WALLS`` order, ledger
columns are named in ``dem.ledger``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Sample:
    """Synchronised state of one recorded step, particles in their original order (N rows)."""

    time: float                    # s
    container_z: float             # container displacement z_c(t), m
    container_v: float             # container velocity, m s-1
    container_a: float             # container acceleration, m s-2
    x: np.ndarray                  # (N, 3) positions, lab frame, m
    v: np.ndarray                  # (N, 3) velocities, lab frame, m s-1
    w: np.ndarray                  # (N, 3) spins, rad s-1
    kinetic_translational: float   # sum of m |v|² / 2, J
    kinetic_rotational: float      # sum of I |ω|² / 2, J
    potential: float               # sum of m g z, J
    elastic: float                 # elastic energy of all contacts (normal + tangential), J
    # (N, NLEDGER) cumulative per-particle ledger rows: work of the dissipative forces on each
    # particle, frame-dependent (see dem/kernels.py); only their sum over particles is a dissipation
    ledger_particle: np.ndarray
    ledger: np.ndarray             # (NLEDGER,) the ledger summed over particles, J (impulses N s)
    wall_force_on_particles: np.ndarray  # (N, 3 walls, 3) force of each wall on each particle, N
    # (N, 3) contact force on each particle, N: the other particles' plus the walls' (not the
    # air's drag, not gravity); less the walls' it is the particles' force on each particle
    contact_force: np.ndarray
    bed_force: np.ndarray          # (3,) force of the bed on the container (all walls), N
    bed_force_by_wall: np.ndarray  # (3 walls, 3) force of the bed on each wall, N
    pp_contacts: int               # particle-particle contacts in touch
    pw_contacts: int               # particle-wall contacts in touch
    # with heat booking only (else None): cumulative heat booked to each particle (N,), and to
    # the wall at each particle's contacts (N, 3 walls), J, booked at each force evaluation
    heat_particle: np.ndarray | None = None
    heat_wall: np.ndarray | None = None


@dataclass(frozen=True)
class ForceSample:
    """Contact forces at one force evaluation, in the DEM's internal (cell-sorted) row order.

    The arrays are views of buffers the next step overwrites: use them at once. Row order
    does not matter to what they feed (sums per grid cell or wall patch); ``ids`` maps rows
    to original particle indices.
    """

    time: float             # s
    container_z: float      # container displacement z_c(t), m
    x: np.ndarray           # (N, 3) positions, lab frame, m
    force: np.ndarray       # (N, 3) total contact force on each particle, N
    wall_force: np.ndarray  # (N, 3 walls, 3) force of each wall on each particle, N
    radius: np.ndarray      # (N,) m
    mass: np.ndarray        # (N,) kg
    ids: np.ndarray         # (N,) original index of each row
    # (N,) bit k set where wall k (dem.ledger.WALLS order) touches the particle at this force
    # evaluation: every row with a non-zero wall_force has one (None: not given)
    walls_touched: np.ndarray | None = None

"""The cup's outer surface as a k-Wave source: its modal normal velocity radiated into air.

The lidded cup (:class:`acoustic.cup_modes.Cup`) is voxelised as one solid body, the cylinder
r ≤ R + t, −t ≤ z ≤ H + t (:func:`cup_body`): its outer surface (the bottom's underside, the side
and the lid's top) is what radiates, and the air inside the cup does not reach the outside
(the body is imposed as :mod:`acoustic.wall_field` describes: opaque, rigid where it does not
move). Each body node takes the velocity of the nearest point of the outer surface, the
modal normal velocity of :func:`acoustic.modal_response.normal_velocity` there.

The drive is periodic (:func:`periodic_cup_field`): force spectra at the harmonics of a
period T (bins of 1/T) give the velocity of every node at those harmonics, which is
synthesised on the k-Wave time grid (sample n at (n + ½)dt, N steps per period) and repeated;
the field is run for ``periods`` periods and the last is recorded, the steady state of the
segment repeated forever. That is what :class:`acoustic.modal_response.ModalWallResponse` with
``kernel = "point"`` computes analytically for a segment of the same N samples, dt apart, so
the two compare bin by bin.

From the last period come the radiated energy per bin (closed recording surface, free field)
and, by Kirchhoff-Helmholtz extrapolation, the pressure spectra at any microphones.

An open cup (no lid) radiates from its inner faces and its opening too; it is not modelled here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cup_modes import Cup, CupModes
from .field import FieldGrid, FieldResult, SurfaceRecord
from .modal_response import ContactPoints, normal_velocity
from .power import kirchhoff_helmholtz
from .wall_field import BodyNodes, body_nodes, node_signals, run_body_field

__all__ = ["cup_grid", "cup_body", "nearest_outer_point", "CupField", "periodic_cup_field"]


def cup_grid(cup: Cup, dx: float, dt: float, nt: int, pml_size: int = 8, margin: int = 3, medium=None) -> FieldGrid:
    """Cubic grid about the cup's centre (r = 0, z = H/2) with the cup two cells inside the
    recording surface."""
    half = max(cup.outer_radius, 0.5 * cup.inner_height + cup.wall_thickness)
    n = 2 * (pml_size + margin + int(np.ceil(half / dx)) + 2)
    kw = {} if medium is None else {"medium": medium}
    return FieldGrid(n=n, dx=dx, dt=dt, nt=nt, pml_size=pml_size, margin=margin, **kw)


def _cup_frame(grid: FieldGrid, cup: Cup, position: np.ndarray) -> np.ndarray:
    """Grid positions (from the grid centre) in the cup's frame (z = 0 on the inner bottom)."""
    return position + np.array([0.0, 0.0, 0.5 * cup.inner_height])


def cup_body(grid: FieldGrid, cup: Cup) -> np.ndarray:
    """Solid cells of the lidded cup: centres with r ≤ R + t and −t ≤ z ≤ H + t."""
    if not cup.lid:
        raise ValueError("container.lid = false: the k-Wave wall field models a lidded cup only "
                         "(an open cup radiates from its inside and opening too)")
    x, y, z = (g.ravel() for g in np.meshgrid(*(grid.coords(np.arange(grid.n)),) * 3, indexing="ij"))
    p = _cup_frame(grid, cup, np.stack([x, y, z], axis=1))
    t = cup.wall_thickness
    inside = (np.hypot(p[:, 0], p[:, 1]) <= cup.outer_radius) & (p[:, 2] >= -t) & (p[:, 2] <= cup.inner_height + t)
    return inside.reshape((grid.n,) * 3)


def nearest_outer_point(cup: Cup, points: np.ndarray):
    """The nearest point of the outer surface (bottom underside, side, lid top) to each point
    (cup frame, m): (ContactPoints with the section normal (n_r, n_z), Cartesian normals (P, 3))."""
    t, H, Ro = cup.wall_thickness, cup.inner_height, cup.outer_radius
    r = np.hypot(points[:, 0], points[:, 1])
    theta = np.arctan2(points[:, 1], points[:, 0])
    z = points[:, 2]
    to_side, to_bottom, to_lid = Ro - r, z + t, H + t - z  # > 0 inside
    gap = np.stack([to_bottom, to_side, to_lid], axis=1)
    face = np.argmin(gap, axis=1)  # inside: the nearest face; outside: the one it is beyond most
    rs = np.where(face == 1, Ro, np.minimum(r, Ro))
    zs = np.where(face == 0, -t, np.where(face == 2, H + t, np.clip(z, -t, H + t)))
    n_sec = np.where(face[:, None] == 1, [1.0, 0.0], np.where(face[:, None] == 0, [0.0, -1.0], [0.0, 1.0]))
    cart = np.stack([n_sec[:, 0] * np.cos(theta), n_sec[:, 0] * np.sin(theta), n_sec[:, 1]], axis=1)
    return ContactPoints(rs, theta, zs, n_sec), cart


@dataclass
class CupField:
    """One period of the steady field: ``result`` (its surface record holds the last period
    only), the harmonics ``freq`` (Hz) of the period, the radiated energy per period and bin
    ``energy`` (J, closed surface), and ``nodes`` the body's velocity nodes."""

    result: FieldResult
    freq: np.ndarray
    energy: np.ndarray
    nodes: BodyNodes
    samples: int

    def microphone_spectra(self, points) -> np.ndarray:
        """P (Pa s, dt × DFT over the period) at the harmonics, (points, bins), by
        Kirchhoff-Helmholtz from the recording surface (points from the grid centre, m)."""
        _, P = kirchhoff_helmholtz(self.result, points, nfft=self.samples)
        return P


def periodic_cup_field(grid: FieldGrid, cup: Cup, modes: CupModes, force_points: ContactPoints, spectra,
                       eta: float, periods: int = 3, fft_workers: int | None = None) -> CupField:
    """The steady field of the cup driven by force spectra (bins of the period, × points, N s;
    the DFT × dt of one period of ``grid.nt // periods`` samples) at ``force_points``."""
    samples = grid.nt // periods
    freq = np.fft.rfftfreq(samples, grid.dt)
    spectra = np.asarray(spectra)
    if spectra.shape[0] != freq.size:
        raise ValueError(f"spectra have {spectra.shape[0]} bins, a period of {samples} samples has {freq.size}")
    solid = cup_body(grid, cup)
    nodes = body_nodes(grid, solid)
    at, normal = nearest_outer_point(cup, _cup_frame(grid, cup, nodes.position))
    # v_n(ω) at the nodes' surface points, half a step later (sample n is at (n + ½)dt)
    V = normal_velocity(modes, force_points, spectra, freq, eta, at)
    V *= np.exp(1j * 2 * np.pi * freq * grid.dt / 2)[:, None]
    v = np.fft.irfft(V.T, samples, axis=1) / grid.dt
    u = node_signals(nodes, normal, np.tile(v, (1, periods)))
    res = run_body_field(grid, solid, nodes, u, fft_workers=fft_workers)
    s = res.surface
    last = slice(periods * samples - samples, periods * samples)
    surface = SurfaceRecord(p=[p[last] for p in s.p], un=[un[last] for un in s.un], dS=s.dS, faces=s.faces)
    one = FieldResult(grid=grid, surface=surface, extra=res.extra)
    f, _, bins = one.cross_spectrum(nfft=samples)
    return CupField(result=one, freq=f, energy=bins, nodes=nodes, samples=samples)

"""k-Wave 3-D field in air (Python backend), sources, and a closed recording surface.

The solver is k-wave-python 0.6.2's ``Simulation`` (k-space pseudospectral,
staggered grid, leapfrog), imported offline through :mod:`acoustic.kwave_offline`
with multithreaded scipy FFTs.  We drive it step by step (``sim.step()``) and read
its fields directly, so that we record only what we need: p and the normal particle
velocity on the six faces of a box a few cells inside the PML.

Grid: ``dx = c / (f_top · ppw)`` (points per wavelength at the top band edge; the
k-space scheme is exact in time for a homogeneous medium, so ppw ≥ 2 resolves
f_top, ppw = 3 is a safe default), ``dt = cfl · dx / c``.  The PML (``pml_size``
cells, absorption ``pml_alpha`` Np/cell) sits *inside* the ``n`` cells.

Staggering (checked in kspace_solver.Simulation.step): after step n (0-based),
``sim.p`` holds p((n+1)dt) on the cell centres x_i and ``sim.u[a]`` holds
u_a((n+½)dt) at x_i + dx_a/2.  The face recorder interpolates u_a to the face
(x_i) with the band-limited half-cell shift along a (the 1-D row of k-Wave's own
``exp(−ik dx/2)`` unstagger operator), and the spectra shift u by +dt/2 in time
(factor e^{+iω dt/2}) before forming Re(P U*).

Sources (point, on the grid):

* :class:`PointMonopole`: volume velocity Q(t) (m³/s) at one cell, a mass source
  ``∂ρ/∂t = ρ₀ Q δ(x)``.  k-Wave's additive pressure source adds
  ``s · 2dt/(c₀ dx)`` to ρ per step, hence ``s = ρ₀ c₀ Q / (2 dx²)``.
* :class:`PointForce`: force F(t) (N) on the fluid along one axis at one staggered
  velocity node, ``ρ₀ ∂u/∂t = F δ(x)``; k-Wave's additive velocity source adds
  ``s · 2c₀dt/dx`` per step, hence ``s = F / (2 ρ₀ c₀ dx²)``.
* A dipole as two opposite monopoles: :func:`monopole_pair`.

Radiated energy through the surface: ``E = ∫dt ∮ p u·n dS``, and per band from the
one-sided cross-spectral density ``dE/df = 2 Re(P U*)`` summed over the surface.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Callable, Sequence

import numpy as np

from .kwave_offline import import_kwave
from .sources import AIR, DEFAULT_BAND_EDGES, Air

__all__ = [
    "FieldGrid",
    "grid_for",
    "PointMonopole",
    "PointForce",
    "monopole_pair",
    "SurfaceRecord",
    "SurfaceRecorder",
    "make_simulation",
    "FieldResult",
    "run_field",
    "compensate_source_kappa",
    "bins_to_bands",
    "monopole_energy_spectrum",
    "force_energy_spectrum",
]


#: Largest Courant number c·dt/dx a grid may have. The k-space scheme is exact in time for
#: the homogeneous interior at any step, but with the PML it is not: measured with a 20 kHz
#: burst on a 32³ grid at ppw 3 (bench/stability.py, docs/stability.md) the radiated energy
#: is within 2 % of the analytic one from cfl 0.3 to 1.0 and the box is quiet once the burst
#: has left (1e-4 of the peak at 1.0), but from 1.05 the PML stops absorbing (0.94 of the
#: energy at 1.05, 0.5 at 1.1, negative from 1.15: k-Wave's k-space operator sinc(c|k|dt/2)
#: of the grid's corner wavenumbers reaches zero at cfl = 2/√3 = 1.155).
CFL_MAX = 1.0


@dataclass(frozen=True)
class FieldGrid:
    """Cubic grid, time axis and PML (SI)."""

    n: int  #: cells per axis, PML included
    dx: float  #: m
    dt: float  #: s
    nt: int  #: steps
    pml_size: int = 8  #: cells; 0 = periodic box
    pml_alpha: float = 2.0  #: Np per cell
    margin: int = 3  #: cells between the PML and the recording surface
    medium: Air = AIR

    def __post_init__(self):
        cfl = self.cfl
        # 1e-9: grid_for(cfl=CFL_MAX) must not be refused for the rounding of dt = cfl dx / c
        if not (cfl > 0.0 and cfl <= CFL_MAX * (1.0 + 1e-9)):
            raise ValueError(f"acoustic time step dt = {self.dt:.4g} s gives cfl = c dt/dx = {cfl:.4g} "
                             f"(dx = {self.dx:.4g} m, c = {self.medium.c:g} m/s): cfl must be in (0, {CFL_MAX:g}]; "
                             "above it the k-Wave PML stops absorbing and the field is wrong (docs/stability.md)")

    @property
    def cfl(self) -> float:
        """Courant number c·dt/dx."""
        return self.medium.c * self.dt / self.dx

    @property
    def center(self) -> int:
        return self.n // 2

    @property
    def surface_lo(self) -> int:
        return self.pml_size + self.margin

    @property
    def surface_hi(self) -> int:
        return self.n - 1 - self.pml_size - self.margin

    def coords(self, idx) -> np.ndarray:
        """Position (m) of a cell index relative to the centre cell."""
        return (np.asarray(idx, dtype=float) - self.center) * self.dx


def grid_for(f_top: float, n: int = 48, ppw: float = 3.0, cfl: float = 0.3, duration: float | None = None,
             nt: int | None = None, pml_size: int = 8, pml_alpha: float = 2.0, margin: int = 3,
             medium: Air = AIR) -> FieldGrid:
    """Grid with ``ppw`` points per wavelength at ``f_top`` (Hz) and ``dt = cfl·dx/c``."""
    if f_top <= 0 or ppw < 2:
        raise ValueError(f"f_top = {f_top}, ppw = {ppw}: need f_top > 0 and ppw >= 2 (Nyquist)")
    if not cfl > 0:
        raise ValueError(f"cfl = {cfl}: must be in (0, {CFL_MAX:g}] (dt = cfl dx / c)")
    dx = medium.c / (f_top * ppw)
    dt = cfl * dx / medium.c
    if nt is None:
        if duration is None:
            raise ValueError("give nt or duration")
        nt = int(np.ceil(duration / dt))
    if n - 2 * (pml_size + margin) < 4:
        raise ValueError(f"n = {n} too small for pml_size = {pml_size} and margin = {margin}")
    return FieldGrid(n=n, dx=dx, dt=dt, nt=nt, pml_size=pml_size, pml_alpha=pml_alpha, margin=margin, medium=medium)


@dataclass
class PointMonopole:
    """Volume velocity ``q`` (m³/s, sampled at the steps) injected at cell ``index``."""

    index: tuple
    q: np.ndarray


@dataclass
class PointForce:
    """Force ``f`` (N on the fluid, per step) along ``axis`` (0, 1, 2) at the staggered
    node ``index + ½ e_axis``."""

    index: tuple
    f: np.ndarray
    axis: int = 2


def monopole_pair(center, q, axis=2, half_sep=1):
    """Two opposite monopoles ±half_sep cells from ``center`` along ``axis``: a dipole of
    moment Q·d (d = 2·half_sep·dx), equivalent far below the grid Nyquist to a point force
    F = ρ₀ d dQ/dt (∂ρ/∂t source pair ↔ force dipole)."""
    c = np.asarray(center, dtype=int)
    e = np.zeros(3, dtype=int)
    e[axis] = half_sep
    return [PointMonopole(tuple(c + e), np.asarray(q)), PointMonopole(tuple(c - e), -np.asarray(q))]


def _half_cell_weights(n: int, dx: float, i0: int) -> np.ndarray:
    """w_j with u(x_{i0}) = Σ_j w_j u(x_j + dx/2): row of k-Wave's unstagger operator."""
    k = 2 * np.pi * np.fft.fftfreq(n, d=dx)
    h = np.real(np.fft.ifft(np.exp(-1j * k * dx / 2)))
    return h[(i0 - np.arange(n)) % n]


def _trap_weights(m: int) -> np.ndarray:
    w = np.ones(m)
    w[0] = w[-1] = 0.5
    return w


@dataclass
class SurfaceRecord:
    """p and outward normal velocity on the six faces (each (nt, m, m)), face weights dS."""

    p: list
    un: list
    dS: np.ndarray  #: (m, m) trapezoid area weights, m²
    faces: list  #: (axis, side) with side = -1 (lo) or +1 (hi)


@dataclass
class FieldResult:
    grid: FieldGrid
    surface: SurfaceRecord | None
    extra: dict = field(default_factory=dict)

    # -- spectra ----------------------------------------------------------
    def cross_spectrum(self, nfft: int | None = None, df: float = 100.0, chunk: int = 256):
        """(freq, dE/df, bin energies): one-sided surface-integrated 2·Re(P U*) (J/Hz and J),
        u shifted by +dt/2.  Zero padding to ``nfft`` (default: bins of at most ``df`` Hz,
        so that band edges split the spectrum to a fraction of a bin)."""
        g, s = self.grid, self.surface
        nt = s.p[0].shape[0]
        if nfft is None:
            nfft = int(2 ** np.ceil(np.log2(max(2 * nt, 1.0 / (g.dt * df)))))
        freq = np.fft.rfftfreq(nfft, g.dt)
        shift = np.exp(1j * 2 * np.pi * freq * g.dt / 2)
        total = np.zeros(freq.size)
        for p, un in zip(s.p, s.un):
            pf = p.reshape(nt, -1)
            uf = un.reshape(nt, -1)
            w = s.dS.ravel()
            for j in range(0, pf.shape[1], chunk):
                P = np.fft.rfft(pf[:, j : j + chunk].astype(float), nfft, axis=0)
                U = np.fft.rfft(uf[:, j : j + chunk].astype(float), nfft, axis=0) * shift[:, None]
                total += np.real(P * np.conj(U)) @ w[j : j + chunk]
        c = np.full(freq.size, 2.0)
        c[0] = 1.0
        if nfft % 2 == 0:
            c[-1] = 1.0
        # bin energies: dt/nfft · c_k Re(P U*);  density = bin / df, df = 1/(nfft dt)
        bins = g.dt / nfft * c * total
        return freq, bins * nfft * g.dt, bins

    def energy(self) -> float:
        """Radiated energy ∫dt∮p u·n dS (J), from the spectrum (time-aligned)."""
        return float(np.sum(self.cross_spectrum()[2]))

    def energy_time_domain(self) -> float:
        """Same, summed in time with u interpolated to the p times by averaging (check only)."""
        g, s = self.grid, self.surface
        e = 0.0
        for p, un in zip(s.p, s.un):
            u_al = 0.5 * (un + np.concatenate([un[1:], un[-1:]], axis=0))
            e += float(np.einsum("tij,tij,ij->", p, u_al, s.dS)) * g.dt
        return e

    def band_energies(self, edges: Sequence[float] = DEFAULT_BAND_EDGES) -> np.ndarray:
        """Energy per band (J): sum of spectral bins with f in [edge_k, edge_{k+1})."""
        freq, _, bins = self.cross_spectrum()
        idx = np.searchsorted(np.asarray(edges, dtype=float), freq, side="right")
        return np.bincount(idx, weights=bins, minlength=len(edges) + 1)


def compensate_source_kappa(sig, dt, floor=0.5):
    """Pre-filter a source signal by 1/cos(ω dt/2) (floored at ``floor``).

    k-Wave's additive sources are filtered in k-space by ``source_kappa =
    cos(c|k|dt/2)``. That filter is what makes a leapfrog point source radiate the
    analytic energy: without it the discrete resonance radiates 1/cos²(ω dt/2) too much
    (acoustic/stream.py measures both: 0.999 of the analytic energy with the filter, 1.031
    for a 40 kHz pulse without). Pre-filtering by this function undoes k-Wave's filter and
    so brings that error back; it is kept for the periodic-box test, whose leapfrog energy
    ½ρ₀u² + p p'/(2ρ₀c²) reads cos²(ω dt/2) times the physical energy.
    """
    sig = np.asarray(sig, dtype=float)
    n = sig.shape[-1]
    nfft = 2 * n
    w = 2 * np.pi * np.fft.rfftfreq(nfft, dt)
    S = np.fft.rfft(sig, nfft, axis=-1) / np.maximum(np.cos(w * dt / 2), floor)
    return np.fft.irfft(S, nfft, axis=-1)[..., :n]


def make_simulation(grid: FieldGrid, source=None, *, dtype=np.float32, fft_workers: int | None = None,
                    record_center: bool = True, density=None):
    """k-Wave ``Simulation`` on ``grid`` (air, PML inside), set up, not stepped.

    ``density``: None (homogeneous air) or an (n, n, n) array of ρ₀ (kg/m³); the sound speed is
    the air's everywhere, so the k-space correction stays exact away from density jumps.

    ``source``: a k-Wave source namespace (None: no sources; the caller may replace the
    solver's source operators after setup).  The solver insists on a sensor; it is one
    cell at the centre, recording every step when ``record_center`` (the old behaviour
    of :func:`run_field`) or only the last one, so that its buffer does not grow with nt.
    """
    kw = import_kwave()
    g, med = grid, grid.medium
    N = (g.n,) * 3
    kgrid = kw.kWaveGrid(list(N), [g.dx] * 3)
    kgrid.setTime(g.nt, g.dt)
    medium = SimpleNamespace(sound_speed=med.c, density=med.rho if density is None else density)
    sensor = SimpleNamespace(mask=np.zeros(N, dtype=bool), record=("p",))
    sensor.mask[g.center, g.center, g.center] = True
    if not record_center:
        sensor.record_start_index = g.nt  # 1-based: only the last step
    sim = kw.Simulation(kgrid, medium, source if source is not None else SimpleNamespace(), sensor, device="cpu",
                        pml_size=(g.pml_size,) * 3, pml_alpha=(g.pml_alpha if g.pml_size else 0.0,) * 3, quiet=True,
                        dtype=dtype, fft_workers=fft_workers)
    sim.setup()
    return sim


class SurfaceRecorder:
    """Records p and the outward normal velocity on the six faces of the closed surface.

    After step n (0-based) ``sim.p`` is p((n+1)dt) on the cell centres and ``sim.u[a]``
    is u_a((n+½)dt) at x + dx_a/2; u_a is shifted half a cell to the face with the
    band-limited weights of k-Wave's unstagger operator (the time shift is applied in
    :meth:`FieldResult.cross_spectrum`).  Memory: 12 arrays of (nt, m, m), m the face
    width in cells, preallocated at construction.
    """

    def __init__(self, grid: FieldGrid, nt: int, dtype=np.float32):
        g = grid
        self.lo, self.hi = g.surface_lo, g.surface_hi
        m = self.hi - self.lo + 1
        self.sl = slice(self.lo, self.hi + 1)
        faces = [(a, side) for a in range(3) for side in (-1, 1)]
        self.weights = {(a, side): _half_cell_weights(g.n, g.dx, self.lo if side < 0 else self.hi).astype(dtype)
                        for a, side in faces}
        tw = _trap_weights(m)
        self.surface = SurfaceRecord(p=[np.zeros((nt, m, m), dtype=dtype) for _ in faces],
                                     un=[np.zeros((nt, m, m), dtype=dtype) for _ in faces],
                                     dS=np.outer(tw, tw) * g.dx**2, faces=faces)

    def record(self, sim, n: int) -> None:
        surf, sl = self.surface, self.sl
        for f_i, (a, side) in enumerate(surf.faces):
            i0 = self.lo if side < 0 else self.hi
            w = self.weights[(a, side)]
            if a == 0:
                surf.p[f_i][n] = sim.p[i0, sl, sl]
                surf.un[f_i][n] = side * np.tensordot(w, sim.u[0][:, sl, sl], axes=(0, 0))
            elif a == 1:
                surf.p[f_i][n] = sim.p[sl, i0, sl]
                surf.un[f_i][n] = side * np.tensordot(w, sim.u[1][sl, :, sl], axes=(0, 1))
            else:
                surf.p[f_i][n] = sim.p[sl, sl, i0]
                surf.un[f_i][n] = side * np.tensordot(sim.u[2][sl, sl, :], w, axes=(2, 0))


def run_field(grid: FieldGrid, sources: Sequence, *, record_surface: bool = True, dtype=np.float32,
              on_step: Callable | None = None, fft_workers: int | None = None,
              compensate: bool = False) -> FieldResult:
    """Run k-Wave for ``grid.nt`` steps with the given point sources; record the surface.

    ``on_step(sim, n)`` is called after each step (e.g. to accumulate energies).
    ``compensate``: pre-filter source signals by :func:`compensate_source_kappa`. Off (the
    default), k-Wave's source filter makes the radiated energy that of the given Q(t) / F(t)
    (0.999 measured); on, it is 1/cos²(ωdt/2) larger, which only the leapfrog energy of the
    periodic-box test wants.
    """
    g, med = grid, grid.medium
    N = (g.n,) * 3
    src = SimpleNamespace()
    mono = [s for s in sources if isinstance(s, PointMonopole)]
    forces = [s for s in sources if isinstance(s, PointForce)]
    bad = [s for s in sources if not isinstance(s, (PointMonopole, PointForce))]
    if bad:
        raise TypeError(f"unknown source type(s): {[type(b).__name__ for b in bad]}")

    def pad(sig):
        out = np.zeros(g.nt)
        sig = np.asarray(sig, dtype=float)[: g.nt]
        out[: sig.size] = sig
        return compensate_source_kappa(out, g.dt) if compensate else out

    if mono:
        mask = np.zeros(N, dtype=bool)
        rows = {}
        for s in mono:
            mask[s.index] = True
            rows[np.ravel_multi_index(s.index, N)] = rows.get(np.ravel_multi_index(s.index, N), 0) + pad(s.q)
        order = np.flatnonzero(mask.ravel())  # C order, as the solver indexes the mask
        src.p_mask = mask
        src.p = np.stack([rows[i] for i in order]) * (med.rho * med.c / (2 * g.dx**2))
        src.p_mode = "additive"
    if forces:
        mask = np.zeros(N, dtype=bool)
        for s in forces:
            mask[s.index] = True
        order = np.flatnonzero(mask.ravel())
        sig = {a: {i: np.zeros(g.nt) for i in order} for a in range(3)}
        for s in forces:
            sig[s.axis][np.ravel_multi_index(s.index, N)] += pad(s.f)
        src.u_mask = mask
        for a, name in enumerate(("ux", "uy", "uz")):
            arr = np.stack([sig[a][i] for i in order]) / (2 * med.rho * med.c * g.dx**2)
            if np.any(arr):
                setattr(src, name, arr)
        src.u_mode = "additive"

    sim = make_simulation(g, src, dtype=dtype, fft_workers=fft_workers)
    return step_field(sim, g, record_surface=record_surface, dtype=dtype, on_step=on_step)


def step_field(sim, grid: FieldGrid, *, record_surface: bool, dtype, on_step: Callable | None = None,
               before_step: Callable | None = None) -> FieldResult:
    """Step ``sim`` ``grid.nt`` times, recording the surface after each step when asked;
    ``before_step(n)`` and ``on_step(sim, n)`` run before and after step n."""
    recorder = SurfaceRecorder(grid, grid.nt, dtype) if record_surface else None
    for n in range(grid.nt):
        if before_step is not None:
            before_step(n)
        sim.step()
        if recorder is not None:
            recorder.record(sim, n)
        if on_step is not None:
            on_step(sim, n)
    return FieldResult(grid=grid, surface=recorder.surface if recorder is not None else None, extra={"sim": sim})


# ---------------------------------------------------------------------------
# Analytic references for the point sources
# ---------------------------------------------------------------------------


def _one_sided(sig, dt, nfft):
    freq = np.fft.rfftfreq(nfft, dt)
    return freq, np.fft.rfft(sig, nfft) * dt


def _derivative_bins(sig, dt, nfft):
    """(freq, ∫ẋ² dt per one-sided bin): 2 ω²|X(f)|² df (DC and Nyquist once); zero-padded to
    bins of 100 Hz or finer unless ``nfft`` is given."""
    sig = np.asarray(sig, dtype=float)
    nfft = int(2 ** np.ceil(np.log2(max(4 * sig.size, 1.0 / (dt * 100.0))))) if nfft is None else nfft
    freq, X = _one_sided(sig, dt, nfft)
    c = np.full(freq.size, 2.0)
    c[0] = c[-1] = 1.0
    return freq, c * (2 * np.pi * freq) ** 2 * np.abs(X) ** 2 / (nfft * dt)


def monopole_energy_spectrum(q, dt, medium: Air = AIR, nfft: int | None = None):
    """(freq, bin energies) of a free-field point monopole with volume velocity q(t):
    W = ρ₀ Q̇²/(4πc)  →  E = ρ₀/(4πc) ∫Q̇² dt, per bin 2 ω²|Q(f)|² df ρ₀/(4πc)."""
    freq, bins = _derivative_bins(q, dt, nfft)
    return freq, medium.rho / (4 * np.pi * medium.c) * bins


def force_energy_spectrum(fsig, dt, medium: Air = AIR, nfft: int | None = None):
    """(freq, bin energies) of a free-field point force: W = Ḟ²/(12π ρ₀ c³)."""
    freq, bins = _derivative_bins(fsig, dt, nfft)
    return freq, bins / (12 * np.pi * medium.rho * medium.c**3)


def bins_to_bands(freq, bins, edges: Sequence[float] = DEFAULT_BAND_EDGES) -> np.ndarray:
    """Sum bin energies into bands split at ``edges``."""
    idx = np.searchsorted(np.asarray(edges, dtype=float), freq, side="right")
    return np.bincount(idx, weights=bins, minlength=len(edges) + 1)

"""Structure-borne (wall) path on an infinite thin plate, and its radiation through k-Wave.

Physics (docs/physics.md §6: what an outside microphone hears is mostly the wall, driven by
the particle–wall contact forces).  A thin plate (bending stiffness B = E h³/(12(1−ν²)),
mass per area m'' = ρh, :class:`acoustic.fastpath.Plate`) with hysteretic loss factor η
(complex stiffness B' = B(1 − iη), convention e^{-iωt}) driven by a point force F:

    B'∇⁴w − ω² m'' w = F δ(x),      k_b⁴ = ω² m''/B'  (principal root, Im k_b ≥ 0),

    w(r) = (i F/(8 B' k_b²)) [H₀⁽¹⁾(k_b r) + (2i/π) K₀(k_b r)],   v = −iω w,

(Cremer, Heckl & Petersson, *Structure-borne Sound*, §4.3), hence
``v(r) = Y' F [H₀⁽¹⁾(k_b r) + (2i/π)K₀(k_b r)]`` with ``Y' = 1/(8 sqrt(B' m''))``: at
r = 0 the bracket is 1 (the logarithms of Y₀ and K₀ cancel) and v/F is the point
mobility of :func:`acoustic.fastpath.plate_mobility` (for η = 0), independent of ω.
η is ``plate.eta``; ``Plate(eta=0)`` is the undamped plate.  Without damping the
supersonic free wave of an infinite plate radiates without bound; with it, its power
decays as e^{−2 Im(k_b) r} on top of the spreading, Im k_b ≈ η k_b/4.

The radiated energy of that infinite plate (light fluid, baffled, per side) is the
wavenumber integral, exact for the model:

    W(|F|) = (ρ₀ c k/4π) ∫₀^k |ṽ(κ)|² κ dκ / sqrt(k² − κ²),   ṽ(κ) = −iωF/(B'(κ⁴ − k_b⁴)),

(:func:`infinite_plate_radiated_energy_spectrum`; dE/df = 4 W(|F(ω)|) as in
:mod:`acoustic.fastpath`).  Far below coincidence it is fastpath's drive-point term
ρ₀|F|²/(4πc m''²).  Above coincidence it equals fastpath's *reverberant* term
ρ₀cσP/(ωηm'') alone, with σ = 1/sqrt(1 − f_c/f) (measured from 2 f_c to 10 f_c: within
0.5 % for η ≤ 0.1, 2.3 % for η = 0.5); fastpath's total (drive + reverberant) counts the
drive-point term a second time there (+5 % at 2 f_c, +36 % at 10 f_c for η = 0.03).

Wall velocity from contact forces (:func:`surface_velocity`): FFT of each patch's
normal force, ``V_j(ω) = Σ_k G(|x_j − x_k|, ω) F_k(ω)``, inverse FFT.  Distances are
straight lines, not geodesics on the wall: the model is a flat infinite plate anyway.
On a cup of radius R chord and arc differ by < 1 % for arcs below R/2; beyond, the
phase error grows (chord/arc = 2/π across the cup), one of the errors of treating a
curved lightly damped shell as a flat infinite plate that this model accepts.  G depends on ω and r only through
x = |k_b| r on the ray arg(k_b r) = arctan(η)/4, so it is tabulated once per plate
(step 1e-3 in x up to 50, linear interpolation; Hankel's asymptotic series beyond):
relative error < 1e-6, and a few tens of ns per (point, patch, frequency) instead of
1 µs for the complex Bessel functions.

Radiation through k-Wave (:func:`plate_sheet`): the outer wall surface moving with
normal velocity v radiates, if flat and baffled, exactly what a free-space sheet of
monopoles of volume velocity ``2 v dS`` radiates into that half-space (image
principle, the Rayleigh integral); the sheet radiates the same into the other half, so
the energy through a closed surface around it is twice the wall's: multiply by
``PlateSheet.energy_factor = 0.5``.  A one-sided Huygens sheet (monopoles v dS plus
normal forces p dS) would need the surface pressure p, which is not known before the
field is solved; the local plane-wave guess p = ρ₀c v is wrong by the radiation
efficiency k/sqrt(k² − k_b²) of the free wave (unbounded at f_c).  Measured on the
patch of tests/acoustic/test_plate.py (35 × 35 cells, point force at the centre,
η = 0.5, 2–3 f_c): the monopole sheet, halved, gives 0.974 of the infinite-plate
energy (the patch misses 0.8–3.4 % of the damped free wave) and splits exactly 1:1
between the half-spaces; the Huygens sheet with p = ρ₀c v sends 10 % of its energy
backwards and 0.65 of the infinite-plate energy forwards.  On a curved closed wall
the halving is an approximation: the inward half crosses the container and leaves on
the far side, interfering with the outward field there.  The factor applies to the
sheet's energy alone, so run the wall path in a field run of its own.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy import integrate, special

from .fastpath import Plate
from .field import FieldGrid
from .sources import AIR, Air
from .stream import StepSources

__all__ = [
    "bending_wavenumber",
    "plate_green_velocity",
    "infinite_plate_radiated_energy_spectrum",
    "surface_velocity",
    "PlateSheet",
    "plate_sheet",
]


def _b_complex(plate: Plate) -> complex:
    return plate.B * (1.0 - 1j * plate.eta)


def bending_wavenumber(omega, plate: Plate):
    """k_b (1/m), complex: k_b⁴ = ω² m''/(B(1 − iη)), the root with Re, Im ≥ 0."""
    w = np.abs(np.asarray(omega, dtype=float))
    return np.sqrt(w) * (plate.m2 / _b_complex(plate)) ** 0.25


def _point_mobility(plate: Plate) -> complex:
    return 1.0 / (8.0 * np.sqrt(_b_complex(plate) * plate.m2))


def _bracket(z):
    """H₀⁽¹⁾(z) + (2i/π) K₀(z); 1 at z = 0."""
    z = np.asarray(z, dtype=complex)
    out = np.ones(z.shape, dtype=complex)
    nz = z != 0
    out[nz] = special.hankel1(0, z[nz]) + (2j / np.pi) * special.kv(0, z[nz])
    return out


def plate_green_velocity(r, omega, plate: Plate):
    """Normal velocity (m/s) at distance ``r`` (m) per unit point force (N) at angular
    frequency ``omega`` (rad/s), convention e^{-iωt}; broadcasts r against omega."""
    r = np.asarray(r, dtype=float)
    return _point_mobility(plate) * _bracket(bending_wavenumber(omega, plate) * r)


_TABLE_STEP = 1e-3
_TABLE_MAX = 50.0  # beyond, the asymptotic series below is accurate to 1e-9 and K₀ < 1e-22


@lru_cache(maxsize=8)
def _bracket_table(eta: float):
    """bracket(x e^{iφ}) at x = 0, h, 2h, … (φ = arctan(η)/4) and its forward differences."""
    e = np.exp(1j * np.arctan(eta) / 4)
    b = _bracket(np.arange(0.0, _TABLE_MAX + 2 * _TABLE_STEP, _TABLE_STEP) * e)
    return b[:-1].copy(), np.diff(b), e


def _bracket_fast(x, eta: float):
    """bracket(x e^{iφ}) for real x ≥ 0: linear interpolation on the uniform table (error
    h²/8 |b''| ≈ 1.3e-7 |b|, since b oscillates on the scale 1) up to x = 50, Hankel's
    asymptotic series beyond."""
    b0, db, e = _bracket_table(float(eta))
    x = np.asarray(x, dtype=float)
    u = x * (1.0 / _TABLE_STEP)
    i = np.minimum(u.astype(np.intp), b0.size - 1)
    out = b0[i] + (u - i) * db[i]
    far = x > _TABLE_MAX
    if np.any(far):
        zf = x[far] * e
        iz = 1j / zf
        # H₀⁽¹⁾(z) ~ sqrt(2/(πz)) e^{i(z−π/4)} Σ i^k a_k z^{-k}, a_k(ν=0) = 1, −1/8, 9/128, −75/1024, 3675/32768
        series = 1 - iz / 8 + 9 * iz**2 / 128 - 75 * iz**3 / 1024 + 3675 * iz**4 / 32768
        out[far] = np.sqrt(2 / (np.pi * zf)) * np.exp(1j * (zf - np.pi / 4)) * series
    return out


def infinite_plate_radiated_energy_spectrum(freq, force_spectrum, plate: Plate, medium: Air = AIR, sides=1):
    """dE/df (J/Hz) radiated by an infinite damped plate driven by a point force of one-sided
    spectrum |F(ω)| (N·s), per side (module doc: wavenumber integral, light fluid)."""
    f = np.atleast_1d(np.asarray(freq, dtype=float))
    F2 = np.abs(np.broadcast_to(np.asarray(force_spectrum), f.shape)) ** 2
    Bc = _b_complex(plate)
    out = np.zeros(f.size)
    for i in np.flatnonzero((f > 0) & (F2 > 0)):
        w = 2 * np.pi * f[i]
        k = w / medium.c
        kb4 = w**2 * plate.m2 / Bc
        # κ = k sqrt(1 − u²): κ dκ/sqrt(k² − κ²) = k du; the free-wave pole κ ≈ Re k_b lies inside when f > f_c
        s2 = np.sqrt(abs(kb4)) / k**2
        pts = [np.sqrt(1 - s2)] if s2 < 1 else None
        val, _ = integrate.quad(lambda u: 1.0 / abs(k**4 * (1 - u * u) ** 2 - kb4) ** 2, 0.0, 1.0, points=pts,
                                limit=400, epsabs=0.0, epsrel=1e-10)
        out[i] = 4 * medium.rho * medium.c * k**2 / (4 * np.pi) * w**2 / abs(Bc) ** 2 * val * F2[i]
    return sides * out


def surface_velocity(points, patch_positions, patch_forces_t, dt, plate: Plate, *, patch_normals=None, nfft=None,
                     max_elements: int = 2**18):
    """Normal wall velocity (m/s), shape (M, nt), at ``points`` (M, 3) (m) from contact forces.

    ``patch_forces_t``: (K, nt) normal force (N) on the wall at ``patch_positions`` (K, 3),
    positive along the wall's outward normal, sampled every ``dt`` (s); or (K, nt, 3)
    force vectors with ``patch_normals`` (K, 3) (unit outward normals) to project on.  The
    result is the velocity along the outward normal at each point (a force along +n pushes
    the drive point along +n), at the same ``dt``.  Distances are straight lines (module
    doc).  ``nfft`` (default: next power of two ≥ 2 nt) sets the circular wrap: responses
    later than nfft − nt steps after the end fold back.  Memory: the result, the force
    spectra (K, nfft/2) and blocks of at most ``max_elements`` (point, patch, frequency)
    triples or (point, frequency) pairs, ~100 bytes each in temporaries.
    """
    x_pts = np.atleast_2d(np.asarray(points, dtype=float))
    x_src = np.atleast_2d(np.asarray(patch_positions, dtype=float))
    F = np.asarray(patch_forces_t, dtype=float)
    if F.ndim == 1:
        F = F[None, :]
    if F.ndim == 3:
        if patch_normals is None:
            raise ValueError("patch_forces_t has shape (K, nt, 3): give patch_normals (K, 3) to take the normal component")
        nrm = np.asarray(patch_normals, dtype=float)
        F = np.einsum("ktc,kc->kt", F, nrm / np.linalg.norm(nrm, axis=1, keepdims=True))
    K, nt = F.shape
    if x_src.shape != (K, 3) or x_pts.shape[1] != 3:
        raise ValueError(f"patch_positions {x_src.shape} and points {x_pts.shape}: need ({K}, 3) and (M, 3)")
    nfft = int(2 ** np.ceil(np.log2(max(2 * nt, 2)))) if nfft is None else int(nfft)
    if nfft < nt:
        raise ValueError(f"nfft = {nfft} < nt = {nt}")
    Fw = np.fft.rfft(F, nfft, axis=1)
    omega = 2 * np.pi * np.fft.rfftfreq(nfft, dt)
    kb_abs = np.abs(bending_wavenumber(omega, plate))
    # numpy's transform is ∫x e^{-iωt}: the e^{+iωt} convention, so the e^{-iωt} Green's function enters conjugated
    y = np.conj(_point_mobility(plate))
    M, nf = x_pts.shape[0], omega.size
    out = np.empty((M, nt))
    mc = int(max(1, min(M, max_elements // max(K, 1), max_elements // nf)))
    fc = int(max(1, min(nf, max_elements // (mc * K))))
    for m0 in range(0, M, mc):
        r = np.linalg.norm(x_pts[m0 : m0 + mc, None, :] - x_src[None, :, :], axis=2)  # (mc, K)
        V = np.empty((r.shape[0], nf), dtype=complex)
        for f0 in range(0, nf, fc):
            b = np.conj(_bracket_fast(r[:, :, None] * kb_abs[None, None, f0 : f0 + fc], plate.eta))
            V[:, f0 : f0 + fc] = np.einsum("mkf,kf->mf", b, Fw[:, f0 : f0 + fc])
        V *= y
        # A constant η is not causal at ω = 0 (Y' complex there); the real transform keeps Re, made explicit
        V[:, 0] = V[:, 0].real
        out[m0 : m0 + mc] = np.fft.irfft(V, nfft, axis=1)[:, :nt]
    return out


@dataclass
class PlateSheet:
    """Monopole sheet standing in for a radiating wall, usable as ``sources_at`` of
    :func:`acoustic.stream.run_field_streamed`.

    ``cells`` (M,) flat C-order grid indices; ``q`` (M, nt) volume-velocity rates
    2 v dS (m³/s), one column per step.  The sheet radiates to both sides: multiply the
    energy through the closed surface by ``energy_factor`` (0.5) for the wall's one side.
    """

    cells: np.ndarray
    q: np.ndarray
    energy_factor: float = 0.5

    def __call__(self, n: int) -> StepSources | None:
        if n >= self.q.shape[1]:
            return None
        return StepSources(self.cells, q=self.q[:, n])


def plate_sheet(grid: FieldGrid, points, velocity, dS) -> PlateSheet:
    """Sheet of monopoles ``2 v dS`` at the grid cells nearest to ``points`` (M, 3).

    ``points`` in m relative to the centre cell (as :meth:`FieldGrid.coords`);
    ``velocity`` (M, nt) normal wall velocity (m/s) sampled at ``grid.dt`` (e.g. from
    :func:`surface_velocity` with forces sampled at ``grid.dt``); ``dS`` (m², scalar or
    (M,)) the wall area each point stands for.  Points sharing a cell add.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    v = np.atleast_2d(np.asarray(velocity, dtype=float))
    if v.shape[0] != pts.shape[0]:
        raise ValueError(f"velocity has {v.shape[0]} rows for {pts.shape[0]} points")
    idx = np.rint(pts / grid.dx).astype(int) + grid.center
    if idx.min() < 0 or idx.max() >= grid.n:
        raise ValueError(f"plate_sheet: points map to cell indices [{idx.min()}, {idx.max()}], grid has {grid.n} per axis")
    cells = np.ravel_multi_index(tuple(idx.T), (grid.n,) * 3)
    dS = np.broadcast_to(np.asarray(dS, dtype=float), (pts.shape[0],))
    return PlateSheet(cells=cells, q=2.0 * v * dS[:, None])

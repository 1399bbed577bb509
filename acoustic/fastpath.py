"""Analytic fast path: radiated sound energy by band without a field solve.

Three pieces, all closed-form and vectorised over collisions:

1. **Particle path (direct)**: each collision's balls are rigid-sphere dipoles
   (:mod:`acoustic.sources`, eq. (4)); collisions are mutually incoherent (random
   times and orientations), so their energy spectra add.
2. **Wall path (structure-borne)**: a wall patch of a thin plate driven by contact
   forces.  Drive-point mobility of an infinite thin plate
   ``Y = 1/(8 sqrt(B m''))``, B = E h³/(12(1 − ν²)), m'' = ρ h (Cremer, Heckl &
   Petersson, *Structure-borne Sound*, 3rd ed., §4.3 / Table 4.7).  Radiated energy
   per side = (near-field of the drive point) + (reverberant bending field):

   * drive-point term, per side, below coincidence (above it the free bending wave's
     radiation is the reverberant term; adding both counted it twice): the net volume
     velocity of the plate's response is Q = F/(−iωm''), a baffled monopole, so
     ``W = ρ₀ |F|²/(4π c m''²)`` for amplitude |F| (Cremer–Heckl: ρ₀F²_rms/(2πc m''²));
   * reverberant field: input power ``P = ½|F|² Re Y``; in a patch of area S with
     loss factor η (SEA power balance) ``ω η m'' S ⟨v²⟩ = P``; it radiates
     ``W = ρ₀ c S σ(f) ⟨v²⟩`` per side, with σ(f) the radiation efficiency of a
     finite baffled plate: Maidanik (1962) as written in EN 12354-1 Annex B
     (edge modes δ₁, corner modes δ₂ below coincidence; 1/sqrt(1 − f_c/f) above),
     capped near f_c by σ_c = 0.45 sqrt(U/λ_c) (Beranek & Vér, *Noise and
     Vibration Control Engineering*, 1992, ch. 9).  Coincidence
     ``f_c = c²/(2π) sqrt(m''/B)``.  **The constants above are quoted from those
     texts from memory; check them against the printed formulas before relying on
     the reverberant term quantitatively.**
3. **Transmission of the interior field through the wall**: field-incidence mass
   law with coincidence (Sharp 1978, as in Beranek & Vér ch. 9):
   ``TL = 20 lg(m'' f) − 47`` dB for f ≤ f_c/2,
   ``TL = 20 lg(m'' f) − 47 + 10 lg(2ηf/(πf_c))`` dB for f ≥ f_c, linear in lg f between
   (the constant is 20 lg(π/ρ₀c) − 5.5 dB ≈ −47.9 dB for air at 20 °C; textbooks round it to −47).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .sources import AIR, DEFAULT_BAND_EDGES, Air, band_energies, collision_energy_spectrum, half_sine_spectrum

__all__ = [
    "Plate",
    "frequency_grid",
    "collision_band_energies",
    "force_history_spectrum",
    "plate_mobility",
    "coincidence_frequency",
    "plate_radiation_efficiency",
    "plate_radiated_energy_spectrum",
    "mass_law_tl",
    "transmitted_energy_spectrum",
]


def frequency_grid(f_max=500e3, n=4001, f_min=1.0):
    """Uniform one-sided frequency grid (Hz) for spectra; fine enough for μs pulses."""
    return np.linspace(f_min, f_max, n)


def collision_band_energies(impulse, duration, radius, mass, *, n_balls=2, freq=None,
                            edges=DEFAULT_BAND_EDGES, medium: Air = AIR, chunk=2048, return_spectrum=False):
    """Incoherent sum over collisions of the radiated energy per band (J).

    Each collision is a half-sine force pulse of ``impulse`` (N·s) and ``duration``
    (s) acting on ``n_balls`` balls of ``radius`` (m) and ``mass`` (kg) (arrays of one
    length, or scalars).  Returns energies per band (len(edges)+1), and optionally
    (freq, total dE/df).
    """
    J, T, a, m = np.broadcast_arrays(*(np.atleast_1d(np.asarray(x, dtype=float)) for x in (impulse, duration, radius, mass)))
    freq = frequency_grid() if freq is None else np.asarray(freq, dtype=float)
    total = np.zeros_like(freq)
    for s in range(0, J.size, chunk):
        sl = slice(s, s + chunk)
        F = half_sine_spectrum(freq, J[sl], T[sl])  # (n, nf)
        w = 2 * np.pi * freq
        from .sources import sphere_radiation_resistance

        R = sphere_radiation_resistance(w[None, :], a[sl, None], medium)
        total += np.sum(n_balls * 2.0 * R * F**2 / (m[sl, None] ** 2 * w[None, :] ** 2), axis=0)
    bands = band_energies(freq, total, edges)
    return (bands, freq, total) if return_spectrum else bands


def force_history_spectrum(force, dt, nfft=None):
    """One-sided |F(ω)| (N·s) and frequencies (Hz) of sampled force histories (last axis time)."""
    force = np.asarray(force, dtype=float)
    n = force.shape[-1]
    nfft = int(2 ** np.ceil(np.log2(max(4 * n, 64)))) if nfft is None else nfft
    return np.fft.rfftfreq(nfft, dt), np.abs(np.fft.rfft(force, nfft, axis=-1)) * dt


# ---------------------------------------------------------------------------
# Wall path
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Plate:
    """Thin homogeneous plate (wall patch), SI.  Defaults, for standalone use: 5 mm PMMA with
    the handbook E = 3.2 GPa; a run's walls get the case's wall material from coupling
    (coupling.stages.sound.wall_plate)."""

    E: float = 3.2e9
    nu: float = 0.37
    rho: float = 1190.0
    h: float = 5e-3
    eta: float = 0.03  #: loss factor
    lx: float = 0.1  #: patch size, m
    ly: float = 0.1

    @property
    def B(self) -> float:
        return self.E * self.h**3 / (12 * (1 - self.nu**2))

    @property
    def m2(self) -> float:
        return self.rho * self.h


def plate_mobility(plate: Plate) -> float:
    """Drive-point mobility of an infinite thin plate, Y = 1/(8 sqrt(B m'')) (m/(N·s)), real."""
    return 1.0 / (8.0 * np.sqrt(plate.B * plate.m2))


def coincidence_frequency(plate: Plate, medium: Air = AIR) -> float:
    """f_c = c²/(2π) sqrt(m''/B) (Hz)."""
    return medium.c**2 / (2 * np.pi) * np.sqrt(plate.m2 / plate.B)


def plate_radiation_efficiency(freq, plate: Plate, medium: Air = AIR):
    """Radiation efficiency σ(f) of the baffled finite patch (per side), see module doc."""
    f = np.asarray(freq, dtype=float)
    fc = coincidence_frequency(plate, medium)
    c = medium.c
    l1, l2 = plate.lx, plate.ly
    S, U = l1 * l2, 2 * (l1 + l2)
    lam_c = c / fc
    sig_cap = 0.45 * np.sqrt(U / lam_c)
    out = np.empty_like(f)
    above = f >= fc
    with np.errstate(divide="ignore", invalid="ignore"):
        out[above] = 1.0 / np.sqrt(1.0 - fc / f[above])
        lam = np.sqrt(f[~above] / fc)
        d1 = ((1 - lam**2) * np.log((1 + lam) / (1 - lam)) + 2 * lam) / (4 * np.pi**2 * (1 - lam**2) ** 1.5)
        d2 = np.where(f[~above] < fc / 2, 8 * c**2 * (1 - 2 * lam**2) / (fc**2 * np.pi**4 * S * lam * np.sqrt(1 - lam**2)), 0.0)
        out[~above] = U * c * d1 / (S * fc) + d2
    f11 = c**2 / (4 * fc) * (1 / l1**2 + 1 / l2**2)
    low = f < f11
    out[low] = np.minimum(out[low], 4 * S * (f[low] / c) ** 2)  # below the first mode: σ₂ = 4S(f/c)²
    return np.minimum(out, max(sig_cap, 1.0) if np.any(above) else sig_cap)


def plate_radiated_energy_spectrum(freq, force_spectrum, plate: Plate, medium: Air = AIR, sides=1):
    """dE/df (J/Hz) radiated by the patch driven by a force with one-sided |F(ω)| (N·s).

    Transient version of the powers in the module doc: |F|² → |F(ω)|², and
    (1/π)∫dω = 2∫df.  Returns (total, drive_point_term, reverberant_term).
    """
    f = np.asarray(freq, dtype=float)
    w = 2 * np.pi * f
    F2 = np.abs(np.asarray(force_spectrum)) ** 2
    # power for amplitude |F|:  W = ρ₀|F|²/(4πc m''²);  energy density dE/dω = 2W(|F(ω)|)/π → dE/df = 4 W
    drive = 4.0 * medium.rho * F2 / (4 * np.pi * medium.c * plate.m2**2)
    S = plate.lx * plate.ly
    with np.errstate(divide="ignore", invalid="ignore"):
        v2 = np.where(w > 0, 0.5 * F2 * plate_mobility(plate) / (w * plate.eta * plate.m2 * S), 0.0)
    rev = 4.0 * medium.rho * medium.c * S * plate_radiation_efficiency(f, plate, medium) * v2
    # above coincidence the free bending wave radiates all the drive point puts in: the exact
    # infinite-plate energy equals the reverberant term alone there (to 0.5 % for eta <= 0.1,
    # acoustic/plate.py), so the drive-point term counts only below f_c
    drive = np.where(f < coincidence_frequency(plate, medium), drive, 0.0)
    return sides * (drive + rev), sides * drive, sides * rev


def mass_law_tl(freq, plate: Plate, medium: Air = AIR):
    """Field-incidence mass-law transmission loss with coincidence (dB), Sharp (1978)."""
    f = np.asarray(freq, dtype=float)
    fc = coincidence_frequency(plate, medium)
    rho_c_ref = 1.204 * 343.2
    const = 20 * np.log10(np.pi / rho_c_ref) - 5.5  # 20lg(πm''f/ρc) − 5.5 dB field incidence ≈ −47.3
    tl_mass = 20 * np.log10(plate.m2 * f) + const + 20 * np.log10(rho_c_ref / (medium.rho * medium.c))
    tl_above = tl_mass + 10 * np.log10(2 * plate.eta * f / (np.pi * fc))
    tl_at_half = 20 * np.log10(plate.m2 * fc / 2) + const + 20 * np.log10(rho_c_ref / (medium.rho * medium.c))
    tl_at_fc = 20 * np.log10(plate.m2 * fc) + const + 10 * np.log10(2 * plate.eta / np.pi) + 20 * np.log10(rho_c_ref / (medium.rho * medium.c))
    mid = (f > fc / 2) & (f < fc)
    out = np.where(f <= fc / 2, tl_mass, tl_above)
    frac = np.log10(f[mid] / (fc / 2)) / np.log10(2.0)
    out[mid] = tl_at_half + frac * (tl_at_fc - tl_at_half)
    return out


def transmitted_energy_spectrum(freq, dE_df_interior, plate: Plate, medium: Air = AIR):
    """Interior energy spectrum times the transmission coefficient τ = 10^(−TL/10)."""
    return np.asarray(dE_df_interior) * 10 ** (-mass_law_tl(freq, plate, medium) / 10)

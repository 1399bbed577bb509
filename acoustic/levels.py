"""What an acoustician reads off a power spectrum: one-third-octave bands, A-weighting, L_WA.

Pure functions on NumPy arrays (no DEM, no case).

- **One-third-octave bands** are the base-10 bands of IEC 61260-1: exact mid-band frequencies
  f_m = 1000 · G^(k/3) Hz with G = 10^(3/10), band edges f_m · G^(∓1/6). They are named by
  their nominal frequencies (20, 25, 31.5, … 20 000 Hz, then 25 k, 31.5 k, … for ultrasound),
  which are the exact values rounded as the standard does.
- **A-weighting** is the closed form of IEC 61672-1 (annex E), normalised to 0 dB at 1 kHz;
  it matches the standard's tabulated weights to their 0.1 dB rounding.
- **Band power** integrates a one-sided power spectral density (W/Hz) over each band with
  ``acoustic.sources.band_energies`` (trapezoid on the grid split exactly at the edges).
  A band narrower than the spectrum's frequency spacing is not resolved by it: its value
  would be an interpolation between two bins, so it is NaN and flagged.
- **L_WA** is 10 lg(∫ S(f) 10^(A(f)/10) df / 1 pW) over the audible range, integrated on the
  spectrum's own grid (not band by band), so it does not depend on the bands being resolved.
- **ISO 3744 measurement surfaces** (:func:`iso3744_microphones`, :func:`iso3744_power`): the
  standard's default, a hemisphere of radius r over a reflecting plane (its 10 key positions,
  centre on the plane), or, as an option, the free-field sphere of 20 positions. Over the plane
  the pressure at a microphone is that of the source and of its image across the rigid plane,
  P(x) = P_free(x) + P_free(x'), x' the microphone mirrored across the plane (the source's own
  scattering of its image's sound is left out); the power is S ⟨|p|²⟩/(ρc), S = 2πr² or 4πr².
"""

from __future__ import annotations

import numpy as np

from acoustic.power import iso3744_positions
from acoustic.sources import AIR, Air, band_energies

__all__ = ["BASE10_RATIO", "third_octave_bands", "nominal_frequency", "a_weighting_db",
           "band_powers", "weighted_power", "level_db", "SURFACES", "iso3744_microphones", "iso3744_power"]

SURFACES = ("hemisphere", "sphere")   # ISO 3744: over a reflecting plane (default), free field

BASE10_RATIO = 10.0 ** 0.3         # G: an octave in the base-10 system (IEC 61260-1)
AUDIBLE = (20.0, 20.0e3)           # Hz: the band L_WA is taken over

# IEC 61260-1 nominal mid-band frequencies for one decade (the R10 series); other decades
# are these times a power of ten
_NOMINAL_DECADE = (10.0, 12.5, 16.0, 20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0)

# IEC 61672-1 annex E: the poles of the A-weighting filter (Hz) and its 1 kHz normalisation
_F1, _F2, _F3, _F4 = 20.598997, 107.65265, 737.86223, 12194.217
_A1000 = -2.000                    # dB: the unnormalised response at 1 kHz


def _index_range(f_low: float, f_high: float) -> range:
    """Band indices k (f_m = 1000 G^(k/3)) whose mid-band frequency lies in [f_low, f_high],
    with a little tolerance so that 20 Hz and 20 kHz (exact 19.95 and 19 953) are included."""
    to_k = lambda f: 3.0 * np.log10(f / 1000.0) / 0.3
    return range(int(np.ceil(to_k(f_low) - 0.1)), int(np.floor(to_k(f_high) + 0.1)) + 1)


def nominal_frequency(k: int) -> float:
    """Nominal mid-band frequency (Hz) of base-10 band k (k = 0 is 1 kHz)."""
    decade, step = divmod(int(k), 10)
    return _NOMINAL_DECADE[step] * 10.0 ** (decade + 2)


def third_octave_bands(f_low: float = AUDIBLE[0], f_high: float = AUDIBLE[1]) -> dict:
    """The base-10 one-third-octave bands with mid-band frequencies in [f_low, f_high].

    Returns arrays ``nominal``, ``centre`` (exact f_m), ``lower`` and ``upper`` edges (Hz)."""
    if not 0 < f_low <= f_high:
        raise ValueError(f"need 0 < f_low <= f_high (got {f_low}, {f_high})")
    k = np.array(list(_index_range(f_low, f_high)), dtype=int)
    centre = 1000.0 * BASE10_RATIO ** (k / 3.0)
    return {"nominal": np.array([nominal_frequency(i) for i in k]), "centre": centre,
            "lower": centre * BASE10_RATIO ** (-1.0 / 6.0), "upper": centre * BASE10_RATIO ** (1.0 / 6.0)}


def a_weighting_db(frequency) -> np.ndarray:
    """A-weighting (dB) at ``frequency`` (Hz), IEC 61672-1 closed form; -inf at 0 Hz."""
    f = np.asarray(frequency, dtype=float)
    f2 = f * f
    with np.errstate(divide="ignore"):
        ra = (_F4**2 * f2 * f2) / ((f2 + _F1**2) * np.sqrt((f2 + _F2**2) * (f2 + _F3**2)) * (f2 + _F4**2))
        return 20.0 * np.log10(ra) - _A1000


def band_powers(frequency, psd, lower, upper) -> tuple[np.ndarray, np.ndarray]:
    """(power, resolved) per band [lower, upper) from a one-sided PSD on ``frequency``.

    ``psd`` may have leading dimensions (paths); frequency is its last axis. A band narrower
    than the grid spacing, or outside the grid, is not resolved and its power is NaN."""
    f = np.asarray(frequency, dtype=float)
    y = np.asarray(psd, dtype=float)
    lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    df = float(np.max(np.diff(f))) if f.size > 1 else np.inf
    resolved = ((hi - lo) >= df) & (lo >= f[0]) & (hi <= f[-1]) if f.size else np.zeros(lo.shape, bool)
    power = np.full(y.shape[:-1] + lo.shape, np.nan)
    for i in np.nonzero(resolved)[0]:
        power[..., i] = band_energies(f, y, [lo[i], hi[i]])[..., 1]
    return power, resolved


def weighted_power(frequency, psd, f_low: float = AUDIBLE[0], f_high: float = AUDIBLE[1]) -> np.ndarray:
    """∫ S(f) 10^(A(f)/10) df over [f_low, f_high] (W), on the spectrum's own grid."""
    f = np.asarray(frequency, dtype=float)
    y = np.asarray(psd, dtype=float)
    grid = np.union1d(f[(f > f_low) & (f < f_high)], [f_low, f_high])
    yi = np.apply_along_axis(lambda row: np.interp(grid, f, row), -1, y) if y.ndim > 1 else np.interp(grid, f, y)
    w = 10.0 ** (a_weighting_db(grid) / 10.0)
    return np.trapezoid(yi * w, grid, axis=-1)


def level_db(power, reference: float) -> np.ndarray:
    """10 lg(power / reference); -inf for zero power, NaN stays NaN."""
    p = np.asarray(power, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return 10.0 * np.log10(p / reference)


def iso3744_microphones(radius: float = 1.0, centre=(0.0, 0.0, 0.0), surface: str = "hemisphere"):
    """(microphones, images) (n, 3), m. ``"hemisphere"``: the 10 key positions over the reflecting
    plane z = centre[2], and their mirror images across it, where the free field is to be added;
    ``"sphere"``: the 20 free-field positions about ``centre``, images None."""
    if surface not in SURFACES:
        raise ValueError(f"surface = {surface!r}: must be one of {SURFACES}")
    centre = np.asarray(centre, dtype=float)
    if surface == "sphere":
        return iso3744_positions(radius, n=20, center=centre), None
    mics = iso3744_positions(radius, n=10, center=centre)
    images = mics.copy()
    images[:, 2] = 2 * centre[2] - mics[:, 2]
    return mics, images


def iso3744_power(mean_square, radius: float = 1.0, surface: str = "hemisphere", medium: Air = AIR):
    """S ⟨p²⟩/(ρc) over the microphones (first axis of ``mean_square``: Pa², or Pa² s for energy):
    S = 2πr² over the plane, 4πr² for the free-field sphere."""
    if surface not in SURFACES:
        raise ValueError(f"surface = {surface!r}: must be one of {SURFACES}")
    area = (2.0 if surface == "hemisphere" else 4.0) * np.pi * radius**2
    return area * np.mean(np.asarray(mean_square, dtype=float), axis=0) / (medium.rho * medium.c)

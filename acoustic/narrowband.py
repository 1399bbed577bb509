"""Narrow-band spectra of a whole record: the lines of a periodic drive and their levels.

Pure functions on NumPy arrays (no DEM, no case).

The spectrum is the exact periodogram of the record (``scipy.signal.periodogram``, rectangular
window, no detrending, ``scaling="spectrum"``): the one-sided mean square of the signal per bin,
in the signal's units squared. Its bins are 1/T apart for a record of length T, and they sum
to the record's mean square exactly (Parseval), DC included. A record of n whole drive periods
puts the k-th harmonic of the drive exactly on bin k·n, where a rectangular window has no
leakage: each harmonic is one bin holding its mean square (A²/2 for amplitude A), and the
resolution is f_drive/n, so n ≥ 4 periods resolve a quarter of the drive frequency. A Welch
average over shorter segments would be smoother but coarser; the lines are what an
acoustician reads off this spectrum, so the record is taken whole.
"""

from __future__ import annotations

import numpy as np
import scipy.signal

__all__ = ["narrowband_mean_square", "narrowband_top"]


def narrowband_mean_square(x, dt: float, axis: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(frequency in Hz, one-sided mean square per bin) of the record ``x`` sampled every ``dt`` s.

    ``x`` may hold several signals; ``axis`` is its time axis, and the bins replace it."""
    x = np.asarray(x, dtype=float)
    if not dt > 0:
        raise ValueError(f"need a sample interval > 0 (got {dt})")
    if x.shape[axis] < 2:
        raise ValueError("a narrow-band spectrum needs a record of at least 2 samples")
    return scipy.signal.periodogram(x, fs=1.0 / dt, window="boxcar", detrend=False,
                                    return_onesided=True, scaling="spectrum", axis=axis)


def narrowband_top(drive_frequency: float, f_nyquist: float, harmonics: int = 50,
                   f_min: float = 2.0e3) -> float:
    """The highest frequency a narrow-band output keeps (Hz): ``harmonics`` drive harmonics, and
    at least ``f_min`` (the second bin of the 1 ms segment spectra is 1 kHz), below the Nyquist
    frequency of the record."""
    return float(min(f_nyquist, max(harmonics * max(drive_frequency, 0.0), f_min)))

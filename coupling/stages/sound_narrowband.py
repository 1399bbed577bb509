"""acoustic.nc's narrow-band wall-force spectrum: the drive's harmonics, in dB re 1 N.

The sound stage's spectra are taken over segments of ``acoustic.segment`` (1 ms: 1 kHz bins),
which cannot show the harmonics of a 25-150 Hz drive. Here the total normal force of the balls
on each wall (coupling.stages.sound.SoundRecorder.wall_load, every force sample of the analysis
window) is transformed whole (acoustic.narrowband): bins of f_drive / n for a window of n drive
periods, each harmonic on its own bin.

The force is the one the DEM felt, on the DEM clock. The drive runs on the real clock, so its
harmonics and the slow loads (the bed's weight, its drive-rate reaction) are where they are in
the real cup; with softened contacts (dem.stiffness_scale < 1) the impacts last s^(-2/5) times
longer than Hertz impacts, so the spectrum's impact content falls off at a lower frequency than
a real bed's. The output stops at acoustic.narrowband.narrowband_top (50 harmonics, at least
2 kHz); ``wall_force_rms`` is the whole record's, so the bins kept and the rest sum to its square.
The sound power the same record radiates, bin by bin, is coupling.stages.sound_narrowband_power's.
"""

from __future__ import annotations

import numpy as np

from acoustic.levels import level_db
from acoustic.narrowband import narrowband_mean_square, narrowband_top
from dem.ledger import WALLS

FORCE_REFERENCE = "1 N"


def narrowband_variables(load: np.ndarray | None, dt: float, drive_frequency: float) -> tuple[dict, dict]:
    """(variables, coordinates): ``wall_force_level`` (wall, narrowband_frequency) and
    ``wall_force_rms`` (wall). Both empty when there is no record (fewer than 2 samples, or a
    recorder restored from a checkpoint that did not keep one)."""
    if load is None or load.shape[0] < 2:
        return {}, {}
    f, ms = narrowband_mean_square(load, dt, axis=0)          # (bins, wall)
    top = narrowband_top(drive_frequency, 0.5 / dt)
    keep = f <= top * (1 + 1e-12)
    with np.errstate(invalid="ignore"):
        level = np.where(ms[keep] > 0, level_db(ms[keep], 1.0), np.nan).T
    df = float(f[1] - f[0])
    periods = load.shape[0] * dt * drive_frequency
    coords = {
        "narrowband_frequency": ("narrowband_frequency", f[keep], {
            "units": "Hz", "long_name": "frequency of the narrow-band bins (periodogram of the whole analysis window)"}),
        "wall": ("wall", list(WALLS), {"long_name": "container wall"}),
    }
    variables = {
        "wall_force_level": (("wall", "narrowband_frequency"), level, {
            "units": "dB", "reference": FORCE_REFERENCE,
            "long_name": "narrow-band level of the balls' total normal force on the wall, 10 lg(mean square "
                         "force in the bin / 1 N^2), one-sided periodogram of the analysis window (DEM clock)",
            "resolution": df, "drive_frequency": float(drive_frequency), "drive_periods": float(periods),
            "comment": "bin k n holds the drive's k-th harmonic for a window of n whole periods; the bins sum "
                       "to the mean square (DC included); NaN where a wall carried no force"}),
        "wall_force_rms": (("wall",), np.sqrt(ms.sum(axis=0)), {
            "units": "N", "long_name": "rms of the balls' total normal force on the wall over the analysis "
                                       "window, its mean included, all frequencies of the record"}),
    }
    return variables, coords

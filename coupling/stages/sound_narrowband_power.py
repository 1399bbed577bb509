"""acoustic.nc's narrow-band radiated sound power: each wall's total normal force through the run's
wall model, bin by bin of the whole analysis window (the drive's harmonics).

The record is the one of coupling.stages.sound_narrowband (``SoundRecorder.wall_load``: the balls'
total normal force on bottom, side and lid at every force sample, on the DEM clock), transformed
whole: bins of f_drive/n for n periods, kept to acoustic.narrowband.narrowband_top. Only the total
per wall is kept, not where on the wall it acts, so each wall model gets it by a route of its own:

* ``plate`` and ``infinite_plate``: the total force F as one point force. Both models' transfer
  per unit force does not depend on where the force acts, so the radiated power in a bin is
  P = T(f) F_rms² with T(f) the model's power per N² of mean-square force at the bin's frequency
  (:func:`plate_transfer`: the finite plate's drive point and reverberant field, or the infinite
  plate's wavenumber integral, times the stiffness-controlled factor below the wall's first mode,
  as ``SoundRecorder.wall_spectra`` does). That is the model's answer for a load coherent over a
  span shorter than half a bending wavelength (at the low harmonics the bed lands as a block),
  and, in expectation, for impacts at independent points (E|ΣF|² = Σ E|F|²). A load coherent over
  more than half a bending wavelength drives the bending field less than one point force of the
  same total, so above :func:`coherent_below` (half a bending wavelength across the wall's plate)
  the route overstates such a load. The segment spectra of the sound stage take the 5 mm patches
  as incoherent, which understates a coherent load by up to the number of pressed patches.
* ``modal``: the total force of each wall spread as the window's mean normal-force distribution
  over that wall's patches, with the mean moments that put it where it acts within each patch
  (:func:`mean_load_coupling`); the three walls' forces drive the cup's modes together, phases
  kept. The bins are taken as a periodic steady state (acoustic.modal_response ``kernel="point"``:
  the record repeated forever), radiated as the modal model radiates (the flat faces' Rayleigh
  integral, the side's plate efficiency; with ``acoustic.wall_field = "calibrate"`` its k-Wave
  factors). Its rows are the radiating faces (the forces on every wall drive the same modes; the
  clamped bottom's underside does not move). The bins are taken in blocks (MODAL_BLOCK_BYTES) with
  the Rayleigh matrices splined (RAYLEIGH_STEP), so memory stays bounded for a long record. It
  holds while the force's distribution over a wall keeps its mean shape (a held bed pressing and
  releasing as a block); impacts at moving points are put at the mean one, and the friction forces
  in the walls' planes are not in the record, so they are left out.

Each wall radiates its model's power from both faces, as in the sound stage's ledger: the outer face
into the room, the inner face into the cup, of which the share the diffuse interior balance sends
out (mass-law transmission, the open top) reaches the room too (:func:`interior_escape`), so the
bins and band_power's wall path count the same sound. The particles path (about 2e-6 of the
radiated sound) is not in the narrow band. The drive's rigid-body motion is no source: the plate models radiate the force, and the clamped
modal cup has no rigid-body mode (a free cup's are excluded). With acoustic.method = "field" the
k-Wave windows' wall-path ratio of each case band multiplies its bins, as in third_octave_power.
"""

from __future__ import annotations

import numpy as np

from acoustic.fastpath import Plate, plate_radiated_energy_spectrum
from acoustic.levels import level_db
from acoustic.narrowband import narrowband_top
from acoustic.plate import bending_wavenumber, infinite_plate_radiated_energy_spectrum
from acoustic.power import P_REF_W
from acoustic.sources import AIR, Air
from acoustic.walls import stiffness_controlled
from dem.ledger import WALLS

__all__ = ["plate_transfer", "coherent_below", "interior_escape", "mean_load_coupling", "modal_bin_power", "narrowband_power_variables"]


def plate_transfer(freq, plate: Plate, f1: float, model: str = "plate", medium: Air = AIR) -> np.ndarray:
    """Power (W) one wall radiates outwards per N² of mean-square point force at ``freq`` (Hz):
    the plate model's energy density (J/Hz per (N s)² of one-sided |F(ω)|²) is 4 W(|F|) for a
    harmonic of amplitude |F| = √2 F_rms, so T = ½ dE/df(|F(ω)| = 1 N s), times the
    stiffness-controlled factor below the wall's first mode ``f1``."""
    f = np.atleast_1d(np.asarray(freq, dtype=float))
    one = np.ones_like(f)
    with np.errstate(divide="ignore", invalid="ignore"):
        if model == "plate":
            e = plate_radiated_energy_spectrum(f, one, plate, medium)[0]
        elif model == "infinite_plate":
            e = infinite_plate_radiated_energy_spectrum(f, one, plate, medium)
        else:
            raise ValueError(f"plate_transfer: model must be plate or infinite_plate, got {model!r}")
    return np.where(f > 0, 0.5 * e * stiffness_controlled(f, f1), 0.0)


def coherent_below(plate: Plate) -> float:
    """Frequency (Hz) at which half a bending wavelength spans the plate's longer edge: below it a
    load over the plate is compact for its bending field, and its total acts as one point force."""
    span = max(plate.lx, plate.ly)
    kb1 = abs(bending_wavenumber(2 * np.pi, plate))  # k_b ∝ √ω
    return float((np.pi / span / kb1) ** 2)


def mean_load_coupling(coupling, column_sum, patches) -> np.ndarray:
    """Generalized force on each mode per N of each wall's total normal force (modes, 3 walls): the
    columns of ``coupling`` (modes × WallPatches' five columns per patch) weighted by the window's
    sums of the normal-force and moment columns ``column_sum``, over the wall's normal-force sum.
    A wall without contacts gets zeros."""
    coupling = np.asarray(coupling, dtype=float)
    s = np.asarray(column_sum, dtype=float)
    n = patches.count
    out = np.zeros((coupling.shape[0], len(WALLS)))
    for w in range(len(WALLS)):
        idx = np.flatnonzero(patches.wall_of[:n] == w)
        total = s[idx].sum()
        if idx.size == 0 or total == 0.0:
            continue
        mom = np.concatenate([3 * n + 2 * idx, 3 * n + 2 * idx + 1])
        out[:, w] = (coupling[:, idx] @ s[idx] + coupling[:, mom] @ s[mom]) / total
    return out


# the modal route's arrays per block of bins (the point kernel, complex, and the radiating flat
# faces' Rayleigh weights, at most 32 bytes a bin and mode pair, with their temporaries): blocks of
# about this many bytes
MODAL_BLOCK_BYTES = 64 * 2**20
# the flat faces' Rayleigh matrices vary on the scale c/(2π × the outer diameter): they are splined
# through points this fraction of c/diameter apart (|Δ(k D)| ≈ 0.3), 4 to the octave, instead of an
# integral at every bin (acoustic.modal_response.ModalWallResponse's rayleigh_step; 0: every bin)
RAYLEIGH_STEP = 0.05


def modal_bin_power(modes, coupling, spectra, duration: float, eta: float, plates, medium: Air,
                    calibration=None) -> np.ndarray:
    """Power (W) radiated by bottom, side and lid in each bin (3, bins) by the modal model, for
    force spectra ``spectra`` (bins 0, 1/T, 2/T, ..., record columns; N s: Δt × the DFT of a
    record of ``duration`` T) whose generalized forces per unit entry are ``coupling`` (modes ×
    columns), as a periodic steady state: the bins are those of a segment of 2 bins − 1 samples
    T/(2 bins − 1) apart (no Nyquist bin), its point kernel gives dE/df per segment, and
    P = dE/df Δf / T. Taken in blocks of bins of about MODAL_BLOCK_BYTES."""
    from acoustic.modal_response import ModalWallResponse
    from coupling.stages.sound_modal import modal_wall_spectra

    spectra = np.asarray(spectra)
    nb = spectra.shape[0]
    n = 2 * nb - 1
    freq = np.arange(nb) / duration
    step = RAYLEIGH_STEP * medium.c / (2 * modes.cup.outer_radius) if RAYLEIGH_STEP else None
    _, size = np.unique(np.stack([modes.harmonic, modes.orientation]), axis=1, return_counts=True)
    pairs = int(np.sum(size * (size + 1) // 2))  # modes of one harmonic and orientation couple
    block = max(64, int(MODAL_BLOCK_BYTES // (80 * max(pairs, 1))))
    out = np.zeros((len(WALLS), nb))
    for b0 in range(0, nb, block):
        sl = slice(b0, min(nb, b0 + block))
        resp = ModalWallResponse(modes, None, n, duration / n, eta, kernel="point", medium=medium,
                                 coupling=coupling, rayleigh_step=step, freq=freq[sl])
        resp.add_spectra(spectra[sl])
        out[:, sl] = modal_wall_spectra(resp, plates, medium)
    if calibration is not None:
        out = out * calibration.factor(freq)
    return out / duration**2


def interior_escape(case, rec, freq) -> np.ndarray:
    """Share of a wall's inner-face sound that leaves the cup (through the walls and the open top),
    by the sound stage's diffuse interior balance (coupling.stages.sound_ledger): each wall
    radiates its model's power from both faces, so what the room hears is (1 + this) times it."""
    from coupling.stages.sound import WALL_ABSORPTION, wall_plate
    from coupling.stages.sound_ledger import interior_shares_at

    shares, _ = interior_shares_at(case, rec, np.asarray(freq, dtype=float), wall_plate(case), case.container.lid,
                                   WALL_ABSORPTION)
    return shares["transmitted_bottom"] + shares["transmitted_side"] + shares["transmitted_lid"] + shares["opening"]


def _bin_powers(case, rec, f, X, ms, duration):
    """(power (3, bins), attributes) of the run's wall model on the kept bins."""
    model = rec.wall_model
    if model == "modal":
        from coupling.stages.sound_modal import case_cup_modes
        if rec.modal is None:
            return None, {}
        C = mean_load_coupling(rec.modal.coupling, rec.column_sum, rec.patches)
        cal = rec.wall_calibration
        P = modal_bin_power(case_cup_modes(case), C, X, duration, case.acoustic.wall_loss_factor, rec.plates,
                            rec.medium, cal)
        return P, {"route": "each wall's total normal force spread as the window's mean normal-force distribution "
                            "over its patches (with the mean moments within each patch), the three walls driving "
                            "the cup's modes together as a periodic steady state",
                   "trust": "holds while each wall's force keeps its mean distribution (a bed pressing as a block, "
                            "the low harmonics); impacts at moving points are put at the mean one, and the friction "
                            "forces in the walls' planes are left out"}
    P = np.stack([plate_transfer(f, rec.plates[w], rec.mode_frequency[w], model, rec.medium) * ms[:, w]
                  for w in range(len(WALLS))])
    limits = ", ".join(f"{w} {coherent_below(p):.3g} Hz" for w, p in zip(WALLS, rec.plates))
    first = ", ".join(f"{w} {f1:.3g} Hz" for w, f1 in zip(WALLS, rec.mode_frequency))
    return P, {"route": "each wall's total normal force as one point force on its plate: the model's power per "
                        "unit mean-square force at the bin's frequency times the bin's mean-square force",
               "trust": "the model's answer for a load coherent over less than half a bending wavelength and, in "
                        "expectation, for impacts at independent points; it overstates a load coherent over more, "
                        f"which half a bending wavelength spans from ({limits}) on; below the walls' first bending "
                        f"modes ({first}) the model is its (f/f1)^4 stiffness-controlled estimate"}


def narrowband_power_variables(case, rec, ratio=None) -> dict:
    """``narrowband_power`` (wall, narrowband_frequency) and ``narrowband_power_total``
    (narrowband_frequency) in W, and their levels in dB re 1 pW, on the bins of
    coupling.stages.sound_narrowband; empty without a record of two samples or more (as there).
    ``ratio`` (path, band): the k-Wave windows' calibration of the case bands."""
    load = rec.wall_load
    if load.shape[0] < 2:
        return {}
    dt = rec.load_dt
    N = load.shape[0]
    duration = N * dt
    f = np.fft.rfftfreq(N, dt)
    keep = f <= narrowband_top(case.drive.frequency, 0.5 / dt) * (1 + 1e-12)
    f = f[keep]
    X = np.fft.rfft(load, axis=0)[keep] * dt                  # (bins, wall), N s
    weight = np.full(f.size, 2.0)
    weight[0] = 1.0
    if N % 2 == 0 and keep.sum() == N // 2 + 1:
        weight[-1] = 1.0
    ms = weight[:, None] * np.abs(X) ** 2 / duration**2      # the periodogram's mean square per bin, N²
    P, about = _bin_powers(case, rec, f, X, ms, duration)
    if P is None:
        return {}
    P = P * (1.0 + interior_escape(case, rec, f))[None, :]
    if not case.container.lid:
        P[2] = 0.0
    if ratio is not None:
        band_of = np.searchsorted(np.asarray(case.acoustic.band_edges, dtype=float), f, side="right")
        P = P * np.asarray(ratio)[1, band_of][None, :]
    total = P.sum(axis=0)
    lv = lambda p: np.where(p > 0, level_db(np.where(p > 0, p, 1.0), P_REF_W), np.nan)
    common = {"wall_model": rec.wall_model, "route": about["route"], "comment": about["trust"] + "; bins hold "
              "power per bin (not per Hz), f/n apart for n whole drive periods, the k-th harmonic on bin k n; the "
              "force on the DEM clock (softened impacts fall off at a lower frequency than Hertz ones)",
              "drive_frequency": float(case.drive.frequency), "resolution": float(f[1] - f[0]) if f.size > 1 else 0.0}
    name = "radiated sound power in the narrow-band bin from the wall's total normal force, through the run's wall model"
    return {
        "narrowband_power": (("wall", "narrowband_frequency"), P, {
            "units": "W", "long_name": name + ", per radiating wall", **common}),
        "narrowband_power_total": (("narrowband_frequency",), total, {
            "units": "W", "long_name": name + ", all walls", **common}),
        "narrowband_power_level": (("wall", "narrowband_frequency"), lv(P), {
            "units": "dB", "reference": "1 pW", "long_name": "narrow-band sound power level per wall, "
            "10 lg(W_bin / 1 pW); NaN where the bin radiates nothing", **common}),
        "narrowband_power_level_total": (("narrowband_frequency",), lv(total), {
            "units": "dB", "reference": "1 pW", "long_name": "narrow-band sound power level, all walls, "
            "10 lg(W_bin / 1 pW); NaN where the bin radiates nothing", **common}),
    }

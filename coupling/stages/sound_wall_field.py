"""k-Wave calibration of the modal wall path (``acoustic.wall_field = "calibrate"``).

The modal path radiates the cup's outer-surface velocity analytically (coupling.stages.sound_modal:
baffled Rayleigh integral for the flat faces, the side plate's radiation efficiency for the side).
Here, once per cup, k-Wave radiates the same modal velocity (acoustic.cup_field: the lidded cup as a
rigid voxel body, its surface driven by the modal normal velocity) and the ratio of the two, per
octave band, scales the modal wall spectrum:

* forcing: force spectra of unit magnitude and random phases (seed 0) at every wall patch centre of
  the sound recorder, along the patch normals, at the harmonics of a :data:`PERIOD` period up to
  :data:`~coupling.case.resolve.MODAL_F_MAX` (bins of 1 kHz): many contacts without a preferred
  place, as a bed gives;
* both sides are the periodic steady state (acoustic.modal_response with kernel "point"), bin by bin;
* grid: :data:`PPW` points per wavelength at MODAL_F_MAX, Courant number 0.5, two periods, the
  second recorded;
* ratio per octave band (1, 2, 4, 8 and 16 kHz, the last one ending at MODAL_F_MAX), applied to
  every frequency of its octave; below the first octave the first octave's ratio, above
  MODAL_F_MAX 1 (the modal path has only the tails of its modes there).

The ratio depends on what drives the cup (docs/wall_radiation.md measures it for two forcings),
so it is a calibration of the fast path's radiation model for a diffuse forcing, not an exact
correction of a run. The result is cached like the modes: an ``.npz`` in
$GRAINDAMP_CACHE/wall_field (else ~/.cache/graindamp/wall_field) keyed by a hash of the cup,
its wall material and loss factor, the air and the grid; cost: bench/wall_radiation.py.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

from acoustic.cup_field import cup_grid, periodic_cup_field
from acoustic.cup_modes import Cup
from acoustic.modal_response import ContactPoints, ModalWallResponse, radiated_energy
from coupling.case.resolve import MODAL_F_MAX
from coupling.stages.sound_modal import case_cup_modes, patch_points

PERIOD = 1e-3  # s: the harmonics are 1 kHz apart, as the sound stage's default segment
PPW = 7.0      # points per wavelength at MODAL_F_MAX: the references are 2.5 % low at 8.6, 5.2 % at 5.7 (docs/wall_radiation.md)
CFL = 0.5
OCTAVES = ((707.0, 1414.0), (1414.0, 2828.0), (2828.0, 5657.0), (5657.0, 11314.0), (11314.0, MODAL_F_MAX))
CACHE_VERSION = 1


@dataclass(frozen=True)
class WallFieldCalibration:
    """k-Wave / analytic energy of the modal wall path per octave of :data:`OCTAVES`; the two
    energies (J per period), the grid cells per axis and the cost of the k-Wave run (s)."""

    ratio: np.ndarray
    field_energy: np.ndarray
    analytic_energy: np.ndarray
    grid_n: int
    seconds: float
    from_cache: bool = False

    def factor(self, freq) -> np.ndarray:
        """The ratio at each frequency (Hz): its octave's; the first octave's below; 1 above
        MODAL_F_MAX or where an octave radiated nothing."""
        f = np.asarray(freq, dtype=float)
        ratio = np.where(np.isfinite(self.ratio) & (self.ratio > 0), self.ratio, 1.0)
        out = np.ones_like(f)
        for (lo, hi), r in zip(OCTAVES, ratio):
            out[(f >= lo) & (f < hi)] = r
        out[f < OCTAVES[0][0]] = ratio[0]
        return out


def cache_dir() -> Path:
    return Path(os.environ.get("GRAINDAMP_CACHE", Path.home() / ".cache" / "graindamp")) / "wall_field"


def _key(case, dx: float) -> str:
    c, wm, air = case.container, case.wall_material, case_air_of(case)
    blob = json.dumps({"v": CACHE_VERSION, "cup": [c.inner_radius, c.inner_height, c.wall_thickness, c.lid],
                       "wall": [wm.youngs_modulus, wm.poisson_ratio, wm.density, case.acoustic.wall_loss_factor],
                       "air": [air.rho, air.c], "patch": case.acoustic.wall_patch, "dx": dx, "period": PERIOD,
                       "f_max": MODAL_F_MAX, "cfl": CFL, "support": case.acoustic.wall_support,
                       "modal_f_max": case.acoustic.modal_f_max}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


def _normal_columns(points: ContactPoints, count: int) -> ContactPoints:
    return ContactPoints(*(getattr(points, f.name)[:count] for f in fields(ContactPoints)))


def case_air_of(case):
    from coupling.case.materials import case_air

    return case_air(case).acoustic


def calibration_grid(case, dx: float | None = None):
    """(cup, grid, samples per period) of the calibration's k-Wave run: two periods of
    ``samples`` steps on cells of ``dx`` (default PPW points per wavelength at MODAL_F_MAX)."""
    c = case.container
    cup = Cup(c.inner_radius, c.inner_height, c.wall_thickness, c.lid)
    air = case_air_of(case)
    dx = air.c / (PPW * MODAL_F_MAX) if dx is None else dx
    samples = int(round(PERIOD * air.c / (CFL * dx)))
    return cup, cup_grid(cup, dx, PERIOD / samples, 2 * samples, medium=air), samples


def compute_calibration(case, patches, dx: float | None = None) -> WallFieldCalibration:
    """Run the calibration (module doc) for the case's cup and the recorder's ``patches``."""
    from coupling.stages.sound import wall_plate
    from acoustic.walls import cup_plates

    c = case.container
    air = case_air_of(case)
    eta = case.acoustic.wall_loss_factor
    modes = case_cup_modes(case)
    cup, grid, samples = calibration_grid(case, dx)
    dt = grid.dt
    # the normal columns only: the calibration forces each patch along its normal, as measured
    # in docs/wall_radiation.md (the in-plane columns follow them in patch_points)
    points = _normal_columns(patch_points(patches), patches.count)
    freq = np.fft.rfftfreq(samples, dt)
    phase = np.random.default_rng(0).random((freq.size, points.r.size))
    spectra = np.exp(2j * np.pi * phase) * ((freq > 0) & (freq <= MODAL_F_MAX))[:, None]
    t0 = time.perf_counter()
    field = periodic_cup_field(grid, cup, modes, points, spectra, eta, periods=2)
    seconds = time.perf_counter() - t0
    resp = ModalWallResponse(modes, points, samples, dt, eta, kernel="point", medium=air)
    resp.add_spectra(spectra)
    side = radiated_energy(resp.freq, resp.velocity_energy, resp.faces, resp.face_area,
                           {"side": cup_plates(c.inner_radius, c.inner_height, wall_plate(case))[1]}, air)[0]
    analytic = (side + sum(resp.rayleigh_energy[resp.faces.index(w)] for w in ("bottom", "lid"))) / PERIOD
    octave = lambda x: np.array([x[(freq >= lo) & (freq < hi)].sum() for lo, hi in OCTAVES])
    fe, ae = octave(field.energy), octave(analytic)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(ae > 0, fe / ae, np.nan)
    return WallFieldCalibration(ratio, fe, ae, grid.n, seconds)


def wall_field_calibration(case, patches) -> WallFieldCalibration:
    """The cached calibration of the case's cup, computed (and cached) when missing."""
    dx = case_air_of(case).c / (PPW * MODAL_F_MAX)
    path = cache_dir() / f"wall_field_{_key(case, dx)}.npz"
    try:
        with np.load(path, allow_pickle=False) as z:
            return WallFieldCalibration(z["ratio"], z["field_energy"], z["analytic_energy"], int(z["grid_n"]),
                                        float(z["seconds"]), from_cache=True)
    except (OSError, KeyError, ValueError):
        pass
    cal = compute_calibration(case, patches, dx)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz")
    os.close(fd)
    np.savez(tmp, ratio=cal.ratio, field_energy=cal.field_energy, analytic_energy=cal.analytic_energy,
             grid_n=cal.grid_n, seconds=cal.seconds)
    os.replace(tmp, path)
    return cal


def calibration_variables(cal: WallFieldCalibration) -> tuple[dict, dict]:
    """acoustic.nc's record of the calibration: the ratio per octave and the octaves' edges."""
    edges = np.array(OCTAVES)
    variables = {"wall_field_ratio": (("wall_octave",), cal.ratio, {
        "units": "1", "long_name": "k-Wave / analytic radiated energy of the modal wall path per octave "
        "(acoustic.wall_field = calibrate; scales the wall path)", "grid_cells_per_axis": cal.grid_n,
        "kwave_seconds": cal.seconds})}
    coords = {"wall_octave": (("wall_octave",), np.sqrt(edges[:, 0] * edges[:, 1]).round(),
                              {"units": "Hz", "long_name": "centre of the calibration's octave band"}),
              "wall_octave_edges": (("wall_octave", "bounds"), edges,
                                    {"units": "Hz", "long_name": "edges of the calibration's octave band"})}
    return variables, coords

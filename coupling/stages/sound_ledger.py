"""Sound generated and sound radiated: where the sound stage's energy goes, by band and path.

The sound recorder (coupling.stages.sound) holds, for the analysis window, the energy spectra of
the two paths' sources; this module books them (docs/physics.md §6.8):

* **particles**: the balls' rigid-sphere dipoles (every contact force on a ball: ball-ball and
  ball-wall impacts) radiate into the air inside the cup, ``SoundRecorder.particles``;
* **wall**: each wall, driven by the balls' normal forces, radiates from both faces as much as
  its plate model gives per side (``SoundRecorder.wall_spectra``): the outer face straight into
  the room (``direct``), the inner face into the cup. A bottom blocked by the shaker table
  (``bottom="blocked"``) has no outer face in the air: its share goes to the table.

Generated = interior + direct. The interior sound of both paths splits over the sinks of a diffuse
interior field (acoustic.interior): transmission through each wall by the wall's mass law, the
open top without a lid, absorption by the inner faces (α_w = ``WALL_ABSORPTION``) and by the
balls' boundary layers. Radiated = direct + transmitted + opening; the rest is absorbed (in the
bed, in the cup, or, through a blocked bottom, in the shaker table). So for every band and path
generated = radiated + absorbed_bed + absorbed_cup + shaker_table exactly.

``sound_ledger`` takes the case's wall and lid, or a variant of them (the wall's plate, lid on
or off, bottom free or blocked) on the same recorded forces: bench/sound_paths.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from acoustic.fastpath import Plate, mass_law_tl
from acoustic.interior import boundary_layer_absorption, interior_shares
from acoustic.sources import band_energies
from coupling.case.materials import case_air

# the interior sound's fates as acoustic.nc gives them (acoustic.interior.FATES, the three walls'
# transmission in one, a blocked bottom's in shaker_table)
FATES = ["transmitted", "opening", "absorbed_bed", "absorbed_cup", "shaker_table"]
ABSORBED = ["absorbed_bed", "absorbed_cup", "shaker_table"]
BOTTOMS = ("free", "blocked")


@dataclass
class SoundLedger:
    """Energy spectra (J/Hz over the window) by path (particles, wall), on ``freq`` (Hz)."""

    freq: np.ndarray
    interior: np.ndarray    # (path, f) into the air inside the cup
    direct: np.ndarray      # (path, f) from the walls' outer faces into the room
    fates: dict             # FATES -> (path, f), summing to ``interior``
    description: str

    @property
    def generated(self) -> np.ndarray:
        return self.interior + self.direct

    @property
    def radiated(self) -> np.ndarray:
        return self.direct + self.fates["transmitted"] + self.fates["opening"]

    @property
    def absorbed(self) -> np.ndarray:
        return sum(self.fates[k] for k in ABSORBED)

    def bands(self, edges) -> dict:
        """Band energies (path, band), J: generated, interior, direct, radiated, absorbed and each fate."""
        b = lambda s: band_energies(self.freq, s, edges)
        return {"generated": b(self.generated), "interior": b(self.interior), "direct": b(self.direct),
                "radiated": b(self.radiated), "absorbed": b(self.absorbed),
                **{k: b(v) for k, v in self.fates.items()}}


def sound_ledger(case, rec, window: float, *, wall: Plate | None = None, lid: bool | None = None,
                 bottom: str = "free", wall_absorption: float | None = None) -> SoundLedger:
    """The ledger of ``rec`` (a flushed SoundRecorder) over ``window`` s, with the case's wall
    plate and lid unless ``wall`` / ``lid`` say otherwise (module docstring)."""
    from coupling.stages.sound import WALL_ABSORPTION, wall_plate

    if bottom not in BOTTOMS:
        raise ValueError(f"bottom = {bottom!r}: must be one of {BOTTOMS}")
    alpha_w = WALL_ABSORPTION if wall_absorption is None else wall_absorption
    c = case.container
    lid = c.lid if lid is None else lid
    plate = wall_plate(case) if wall is None else wall
    freq = rec.freq
    n = freq.size
    scale_p = window / rec.duration if rec.duration > 0 else 0.0
    scale_w = window / rec.wall_duration if rec.wall_duration > 0 else 0.0
    per_wall = rec.wall_spectra(rec.wall_model, wall=wall) * scale_w  # (bottom, side, lid) per face
    if not lid:
        per_wall[2] = 0.0  # no lid to drive (a case with a lid may have had balls on it)
    outer = per_wall.copy()
    if bottom == "blocked":
        outer[0] = 0.0
    interior = np.stack([rec.particles * scale_p, per_wall.sum(axis=0)])
    direct = np.stack([np.zeros(n), outer.sum(axis=0)])
    shares, ball_surface = interior_shares_at(case, rec, freq, plate, lid, alpha_w)
    through = shares["transmitted_side"] + shares["transmitted_lid"]
    table = np.zeros(n)
    if bottom == "blocked":
        table = shares["transmitted_bottom"]
    else:
        through = through + shares["transmitted_bottom"]
    fates = {"transmitted": interior * through, "opening": interior * shares["opening"],
             "absorbed_bed": interior * shares["absorbed_bed"], "absorbed_cup": interior * shares["absorbed_cup"],
             "shaker_table": interior * table}
    description = (f"diffuse interior field (acoustic.interior): wall mass-law transmission, "
                   f"{'a lid' if lid else 'an open top (alpha 1)'}, inner-face absorption alpha {alpha_w:g}, "
                   f"boundary-layer absorption of {ball_surface:.4g} m2 of ball surface; the walls radiate "
                   f"from both faces, the bottom's outer face {'into the shaker table' if bottom == 'blocked' else 'into the room'}")
    return SoundLedger(freq, interior, direct, fates, description)


def interior_shares_at(case, rec, freq, plate: Plate, lid: bool, alpha_w: float):
    """(acoustic.interior's shares of the interior sound at ``freq`` (Hz), the balls' surface in m²)
    for the cup of ``case`` with wall ``plate`` and ``lid``, the balls of ``rec``."""
    # the wall's mass law on the same 1 Hz floor the transmission has always had
    tau = 10 ** (-mass_law_tl(np.maximum(freq, 1.0), plate, rec.medium) / 10)
    c = case.container
    R, H = c.inner_radius, c.inner_height
    disc = math.pi * R**2
    gas = case_air(case).thermal
    ball_surface = float(np.sum(4 * math.pi * rec.radius**2)) if rec.radius is not None else 0.0
    alpha_bed = boundary_layer_absorption(freq, rec.medium, viscosity=gas.viscosity, prandtl=gas.prandtl,
                                          gamma=gas.gamma)
    shares = interior_shares(tau, (disc, 2 * math.pi * R * H, disc if lid else 0.0), alpha_w,
                             alpha_bed * ball_surface, opening_area=0.0 if lid else disc)
    return shares, ball_surface


def ledger_variables(ledger: SoundLedger, edges, window: float, ratio=None) -> tuple[dict, dict]:
    """acoustic.nc's ledger variables (band, path) and its ``fate`` coordinate. ``ratio``
    (path, band): the k-Wave calibration, applied to every entry of a band and path alike."""
    b = ledger.bands(edges)
    if ratio is not None:
        b = {k: v * np.asarray(ratio) for k, v in b.items()}
    var = lambda data, units, name, **kw: (("band", "path"), np.asarray(data).T, {"units": units, "long_name": name, **kw})
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio_rg = np.where(b["generated"] > 0, b["radiated"] / b["generated"], np.nan)
    fates = np.stack([b[k] for k in FATES], axis=-1)  # (path, band, fate)
    variables = {
        "generated_energy": var(b["generated"], "J", "acoustic energy generated into the air over the analysis "
                                "window, before the wall: the balls' dipoles into the cup's air (particles), "
                                "both faces of the walls (wall)"),
        "generated_power": var(b["generated"] / window, "W", "mean acoustic power generated into the air"),
        "generated_energy_interior": var(b["interior"], "J", "acoustic energy generated into the air inside the "
                                         "cup over the analysis window (the source energy of the interior field)"),
        "radiated_to_generated": var(ratio_rg, "1", "band_energy / generated_energy: the part of the sound "
                                     "generated that reaches the room"),
        "absorbed_energy": var(b["absorbed"], "J", "sound generated that does not reach the room: absorbed in "
                               "the bed and the cup interior, or passed to the shaker table (blocked bottom)"),
        "interior_energy_fate": (("band", "path", "fate"), fates.transpose(1, 0, 2), {
            "units": "J", "long_name": "where the sound generated inside the cup goes, over the analysis window "
            "(sums over fate to generated_energy_interior)", "model": ledger.description}),
    }
    coords = {"fate": ("fate", FATES, {"long_name": "fate of the interior sound: transmitted through the walls "
                                       "to the room, out of the open top, absorbed by the balls' boundary layers, "
                                       "absorbed by the cup's inner faces, into the shaker table"})}
    return variables, coords

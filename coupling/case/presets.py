"""Fidelity presets: the DEM and acoustic knobs that ``case.fidelity`` sets together.

Explicit ``[dem]`` and ``[acoustic]`` keys override a preset's value. The numbers come from
the measured study of bench/fidelity.py (docs/fidelity.md); docs/cases.md shows them as a table.
``case.fidelity = "auto"`` has no fixed knobs: coupling.case.auto_fidelity chooses them per scene
and takes the skin and sound knobs of the nearest preset here.
"""

from __future__ import annotations

__all__ = ["FIDELITY_PRESETS", "ACOUSTIC_PRESETS", "SOFT_CONTACT_MAX_FREQUENCY"]

# Fidelity presets for the DEM knobs, chosen from the measured study (bench/fidelity.py,
# docs/fidelity.md; 2000-ball bed, states b and e, errors against dt 0.1 t_R at real stiffness):
# - reference: that reference row;
# - standard: 0.2 t_R, real stiffness: input power 0.06 % (b) and 0.56 % (e) from the
#   reference, within the 10-period window's statistical scatter (seed rows: 0.4 %, 0.58 %),
#   1.6-1.9x faster (docs/fidelity.md regenerated 2026-12-17 at 1ae0f0c);
# - fast: contacts softened 100x at 0.5 t_R: 14x faster at e (100 Hz) with input power 0.87 %
#   off, but 31 % off at b (250 Hz, 7.9x faster), where the softened contact resonance comes
#   near the drive: a case warns (SOFT_CONTACT_MAX_FREQUENCY).
#   On the paper's own 17k bed (docs/energy_distribution.md) its sound power level came out
#   7 dB above standard's on states c, d, e while the sound stage compressed the held wall
#   contacts with the impacts; with those kept on the real clock (coupling.stages.wall_events) the
#   wall path's audible power is within 2 dB on the recorded windows (docs/held_contacts.md). A
#   case with acoustic still warns.
# time_step_fraction: dt / t_Rayleigh; stiffness_scale: E_sim / E; skin: neighbour-list
# skin as a fraction of the particle diameter. Explicit [dem] keys override the preset.
FIDELITY_PRESETS: dict[str, dict[str, float]] = {
    "fast": {"time_step_fraction": 0.5, "stiffness_scale": 0.01, "skin": 0.1},
    "standard": {"time_step_fraction": 0.2, "stiffness_scale": 1.0, "skin": 0.1},
    "reference": {"time_step_fraction": 0.1, "stiffness_scale": 1.0, "skin": 0.1},
}
# softened contacts were measured good to 2 % on input power at 100 Hz and 32 % off at 250 Hz
SOFT_CONTACT_MAX_FREQUENCY = 100.0

# Acoustic fidelity presets, from bench/fidelity.py (docs/fidelity.md, state b): against 4 k-Wave
# windows of 0.5 ms at 1.5 mm with PML 12, the particles path is off by 400 % with the analytic
# sum alone, 32 % at a 2 mm grid, 2.4 % with 2 windows, 0.03 % with PML 8. (The wall path,
# which carries nearly all the sound that leaves a closed cup, is analytic in every preset.)
ACOUSTIC_PRESETS: dict[str, dict] = {
    "fast": {"method": "analytic", "field_windows": 1, "grid_spacing": 2.0e-3, "pml_size": 8},
    "standard": {"method": "field", "field_windows": 2, "grid_spacing": 1.5e-3, "pml_size": 8},
    "reference": {"method": "field", "field_windows": 4, "grid_spacing": 1.5e-3, "pml_size": 12},
}


"""Vibration states (docs/physics.md §8): measured quantities and the classifier.

The paper names five states from kinetic-energy profiles at t = 0.5 T and high-speed video.
graindamp labels a run from quantities it measures over the analysis window:

- ``flight_fraction``: the fraction of record intervals in which the bottom wall received no
  impulse at all, i.e. the fraction of the period the bed is out of contact with the bottom;
- ``temperature_ratio``: the mean granular temperature T_g = <|v - <v>|²>/3 over the squared
  peak container speed (A ω)²: agitation relative to the drive;
- ``lift``: the peak-to-peak excursion of the bed's centre of mass relative to the container
  bottom, in particle diameters: how far the bed as a whole moves in the cup;
- ``coordination``: the mean number of particle–particle contacts per particle.

The thresholds live in ``classify`` with the reason for each.
"""

from __future__ import annotations

import numpy as np


def state_metrics(dem, energy, case) -> dict:
    """The classifier's inputs from dem.nc and energy.nc of one run."""
    d = case.drive
    n = case.particles.count
    bed_mass = case.particles.total_mass
    g = case.dem.gravity
    bottom = dem.bed_force_mean.sel(wall="bottom").values[1:]
    flight = float(np.mean(bottom == 0.0)) if bottom.size else float("nan")
    tg = float(dem.granular_temperature.mean())
    aw = d.amplitude * d.omega
    z_cm = dem.potential_energy.values / (bed_mass * g) if g > 0 else np.zeros(dem.sizes["time"])
    rel = z_cm - dem.container_z.values
    lift = float((rel.max() - rel.min()) / case.particles.diameter)
    coord = float(2.0 * dem.contacts.sel(contact="particle_particle").mean() / n)
    return {"frequency": float(d.frequency), "gamma": float(d.gamma), "flight_fraction": flight,
            "temperature_ratio": tg / aw**2 if aw > 0 else float("nan"), "granular_temperature": tg,
            "lift": lift, "coordination": coord}


# Thresholds, with the reason for each. They were placed after measuring the paper's five
# points at the fast fidelity (docs/vibration_states.md), so the five labels are a
# calibration, not yet a prediction. Margins there: temperature 0.00076 (a) vs 0.056 (d);
# lift 0.036 (b) vs 0.126 (c); flight 0.49 (d) vs 0.078 (e); coordination 0.77 (e) vs 0.94 (d)
# and 1.00 (c), the thinnest (x1.2). Re-check on standard-fidelity runs.
SOLID_TEMPERATURE = 0.01  # agitation under 1 % of the drive's kinetic-energy scale: the bed moves as a block
MICRO_LIFT = 0.05  # the bed's centre of mass moves less than 5 % of a diameter in the cup: no collective motion
STRONG_FLIGHT = 0.3  # out of contact with the bottom for 30 % of the period: the bed bounces as a whole
GAS_COORDINATION = 0.9  # fewer than one contact per particle at an instant: binary collisions, a granular gas


STATES = ("solid-like", "micro-vibration", "strong", "gas-like", "intermediate")  # what classify returns


def classify(m: dict) -> str:
    """Label a run from ``state_metrics``: solid-like, micro-vibration, strong, gas-like or intermediate."""
    if m["temperature_ratio"] < SOLID_TEMPERATURE and m["flight_fraction"] == 0.0:
        return "solid-like"
    if m["lift"] < MICRO_LIFT:
        return "micro-vibration"
    if m["flight_fraction"] > STRONG_FLIGHT:
        return "strong"
    if m["coordination"] < GAS_COORDINATION:
        return "gas-like"
    return "intermediate"

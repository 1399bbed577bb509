"""The air inside a closed or open cup as a diffuse sound field: where the sound made inside goes.

Energy balance of a steady diffuse field (Kuttruff, *Room Acoustics*, the diffuse-field chapter): with
energy density w, every surface element dS takes the power (c w / 4) α dS, so a source power P
splits over the sinks in proportion to their absorption areas A_k,

    P_k = P A_k / Σ_j A_j ,

band by band (the shares depend on frequency only through the A_k). The sinks
(:func:`interior_shares`):

* ``transmitted``: each wall of area S_i passes τ S_i to the outside, τ = 10^(−TL/10) with the
  field-incidence mass law of :func:`acoustic.fastpath.mass_law_tl` (the wall path's plate);
* ``opening``: a cup without a lid loses its open top, area π R², with α = 1;
* ``absorbed_cup``: the inner faces absorb α_w S_i (a wall absorption coefficient, one number);
* ``absorbed_bed``: the balls' surfaces absorb by their viscous and thermal boundary layers,
  :func:`boundary_layer_absorption` over the bed's total surface N 4π a².

Assumptions: the interior field is diffuse (above the cavity's first modes, a few kHz for the
paper's cup; below it the cup is a small pressure chamber and the balance is an estimate); every
surface sees the same energy density (the bed's inside included: its pores are open to the
head space); absorption in the air's volume is neglected; the balls' surfaces are smooth and
rigid on the boundary-layer scale (δ ≈ 10 µm at 50 kHz against mm balls).
"""

from __future__ import annotations

import math

import numpy as np

from .sources import AIR, Air

__all__ = ["FATES", "boundary_layer_absorption", "interior_shares"]

#: where the interior sound goes, the keys of :func:`interior_shares`
FATES = ("transmitted_bottom", "transmitted_side", "transmitted_lid", "opening", "absorbed_cup", "absorbed_bed")

# air at 20 °C (thermal.air.Air gives the same at the case's temperature; coupling passes it)
AIR_VISCOSITY = 1.81e-5  # Pa s
AIR_PRANDTL = 0.71
AIR_GAMMA = 1.4


def boundary_layer_absorption(freq, medium: Air = AIR, viscosity=AIR_VISCOSITY, prandtl=AIR_PRANDTL,
                              gamma=AIR_GAMMA):
    """Diffuse-field absorption coefficient of a smooth rigid surface by its viscous and thermal
    boundary layers, α = 4k(2δ_v/3 + (γ − 1)δ_t), δ_v = √(2μ/(ρω)), δ_t = δ_v/√Pr.

    A plane wave at incidence θ on a rigid wall loses α(θ) = 2k(δ_v sin²θ + (γ − 1)δ_t)/cosθ to
    the layers (viscous: ρωδ_v|u_t|²/4 per area with u_t = 2p sinθ/(ρc); thermal:
    (γ − 1)ωδ_t|2p|²/(4ρc²)); Paris's average ∫α(θ) sin2θ dθ gives the form above, which in
    air at 20 °C is the 1.8e-4 √(f/Hz) Kuttruff (*Room Acoustics*) gives for a smooth rigid wall.
    Valid while α ≪ 1."""
    f = np.asarray(freq, dtype=float)
    w = 2 * math.pi * f
    with np.errstate(divide="ignore", invalid="ignore"):
        dv = np.where(w > 0, np.sqrt(2 * viscosity / (medium.rho * np.where(w > 0, w, 1.0))), 0.0)
    dt = dv / math.sqrt(prandtl)
    return 4 * (w / medium.c) * (2 * dv / 3 + (gamma - 1) * dt)


def interior_shares(tau, wall_areas, wall_absorption, bed_absorption_area, opening_area=0.0) -> dict:
    """Share of the interior sound power each sink takes, per frequency (keys :data:`FATES`).

    ``tau``: the walls' transmission coefficient (frequencies,) or (3, frequencies) for bottom,
    side, lid; ``wall_areas``: the inner faces' areas (bottom, side, lid; the lid 0 without one,
    m²); ``wall_absorption``: α_w; ``bed_absorption_area``: (frequencies,) m², the balls'
    surface times their absorption coefficient; ``opening_area``: m², α = 1. The shares sum to 1.
    """
    areas = np.asarray(wall_areas, dtype=float)
    bed = np.asarray(bed_absorption_area, dtype=float)
    tau = np.broadcast_to(np.asarray(tau, dtype=float), (3,) + bed.shape)
    sinks = {f"transmitted_{w}": tau[i] * areas[i] for i, w in enumerate(("bottom", "side", "lid"))}
    sinks["opening"] = np.full(bed.shape, float(opening_area))
    sinks["absorbed_cup"] = np.full(bed.shape, wall_absorption * areas.sum())
    sinks["absorbed_bed"] = bed
    total = sum(sinks.values())
    return {k: sinks[k] / total for k in FATES}

"""Contact conductances (W/K) between particles, walls and air: plain functions of geometry.

All functions take NumPy arrays (or floats) that broadcast against each other and return
float64 arrays. A wall is body j with ``radius_j = np.inf``. Overlap δ > 0 is a contact,
δ ≤ 0 a gap of width −δ between near neighbours (the gas still conducts).

Solid spot (Batchelor & O'Brien 1977, *Proc. R. Soc. Lond. A* 355, 313–333)
---------------------------------------------------------------------------
Two half-spaces joined by an isothermal circular spot of radius a each add a constriction
resistance 1/(4 a k) (Carslaw & Jaeger 1959, §8.2), so in series

    H_s = 1 / (1/(4 a k_i) + 1/(4 a k_j)) = 4 a k_i k_j / (k_i + k_j)

which is 2 a k for like bodies. The same formula is the particle–wall solid link: the PMMA
constriction 1/(4 a k_w) is the second term of the series (for steel on PMMA it is 99 % of
the resistance).

Contact radius and stiffness softening
--------------------------------------
Hertz (Johnson, *Contact Mechanics*, 1985, eqs. 4.22–4.23): a = (3 F R* / (4 E*))^{1/3} and
δ = a²/R*, so a = √(R* δ). A DEM with softened modulus E*_sim < E*_real overestimates
the overlap; the real contact radius follows from what the softening leaves unchanged:

* ``"equal_force"`` (default): an enduring contact carries the load the statics impose
  (weight of the column above it, the drive's inertial load), whatever the stiffness.
  At equal F, a ∝ E*^{-1/3}, so a_real = a_sim (E*_sim/E*_real)^{1/3}.
* ``"equal_velocity"``: an impact keeps its approach speed v. Hertz impact:
  δ_max = (15 m* v² / (16 E* √R*))^{2/5} (Johnson §11.4), so a_max ∝ E*^{-1/5} and
  a_real = a_sim (E*_sim/E*_real)^{1/5}. This is the factor docs/physics.md §5 quotes
  (Morris, Pannala, Ma & Hrenya 2016, *AIChE J.* 62, 4526; Zhou, Yu & Zulli 2010,
  *Powder Technol.* 197, 102). Note the impact duration also scales, t_c ∝ E*^{-2/5}:
  a time average of an impact's conductance needs that factor too (see
  :func:`impact_duration_ratio`), which the coupling applies to its duty fraction.

Why equal force is the default: the heat network takes conductances averaged over a DEM
window of many periods, and that average is carried by enduring contacts (a damper bed is
dense; even the gas-like state keeps a dense bottom layer), whose radius is set by the
force. A µs impact conducts negligible heat. The gas gap, which carries most of the heat,
depends on a only logarithmically, so the choice moves the total by a few per cent.
When the DEM gives the contact force, :func:`contact_radius_from_force` with the *real*
modulus needs no correction at all.

Gas gap near the contact (lens integral)
----------------------------------------
After Rong & Horio (1999, 2nd Int. Conf. CFD in the Minerals and Process Industries,
CSIRO, Melbourne, 443–446) and Zhou, Yu & Zulli (2009, *AIChE J.* 55, 868–884): in the
annulus between the contact radius a and a cutoff radius r_c, heat crosses the air gap
s(r) between the two undeformed surfaces along lines parallel to the contact axis, with the
Smoluchowski temperature jump g at each wall (:attr:`thermal.air.Air.jump_distance`):

    H_g = ∫_a^{r_c} k_g 2π r dr / (max(s(r), 0) + 2 g)

    s(r) = (R_i − √(R_i² − r²)) + (R_j − √(R_j² − r²)) − δ

Inside the geometric intersection radius (s ≤ 0, the Hertz flattening) the gap is zero and
only the jump resists (a flat disc term π k_g (r_int² − a²)/(2g)). The rarefaction keeps the
integral finite even for a point contact. Cutoff: the fluid-layer rule of Rong & Horio and
Zhou et al. — each particle owns an air shell of thickness ε R (ε = 0.4), and r_c is the
radius of the circle where the two shells (or the shell and the plane) intersect, capped at
the smaller radius. For equal spheres that is 0.98 R, where the gap is already 1.6 R; the
integral grows only as the log of the cutoff, so ε = 0.3–0.5 changes H_g by < 3 %.
A coupling that knows each contact's Voronoi face may pass ``cutoff_radius`` instead.

Quadrature: with t = ln(s + 2g) the integrand becomes smooth and bounded,
dH = 2π k_g [1/√(R_i² − r²) + 1/√(R_j² − r²)]^{-1} dt, with r(s) explicit (see
:func:`_radius_at_sag`), so a fixed Gauss–Legendre rule (24 points) gives ~1e-10 relative
accuracy and the function stays vectorised over 10⁵ contacts.

Series spreading of the gas path
--------------------------------
The gas footprint (radius ~0.3–0.6 R) is small against the bodies but not against the
PMMA's low conductivity: the heat that crosses the gap must still spread into the wall.
The gas path is the gap in series with the spreading resistances of both bodies, each
modelled as a uniform-flux disc of radius b on a half-space, R = 8/(3π² k b) (Yovanovich
1976, area-averaged temperature), with b chosen so that the disc has the same mean r² as
the gap conductance distribution (b² = 2 ⟨r²⟩; b ≈ 0.45 R). For a steel pair this takes
~5 % off the gas link; for a 2 mm steel ball on PMMA (k = 0.19 W/(m K)) the spreading
resistance (3.0e3 K/W) is 3.5 times the gap's own (8.6e2 K/W), so the wall gas link drops
from 1.17e-3 to 2.6e-4 W/K. This is an approximation (the real flux is peaked at the axis,
which a uniform disc understates); it is the largest modelling uncertainty of the wall links. The axisymmetric container FEM smears each
contact over a ring, so this 3-D spreading is sub-grid there and belongs in the link.

Particle–air
------------
A sphere in stagnant air: Nu = h d / k = 2 (conduction limit; Ranz & Marshall 1952 at
Re → 0), so H = h π d² = 2 π k d.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .air import Air

__all__ = [
    "SOFTENING_RULES",
    "DEFAULT_SOFTENING_RULE",
    "ContactConductance",
    "effective_radius",
    "effective_modulus",
    "hertz_contact_radius",
    "contact_radius_from_force",
    "softening_factor",
    "impact_duration_ratio",
    "real_contact_radius",
    "solid_spot_conductance",
    "fluid_layer_cutoff",
    "gap_width",
    "gas_gap_conductance",
    "gas_gap_footprint",
    "spreading_resistance_uniform_disc",
    "contact_conductance",
    "particle_particle_conductance",
    "particle_wall_conductance",
    "particle_air_conductance",
]

SOFTENING_RULES = {"equal_force": 1.0 / 3.0, "equal_velocity": 1.0 / 5.0}
DEFAULT_SOFTENING_RULE = "equal_force"
FLUID_LAYER = 0.4          # ε, Rong & Horio (1999), Zhou, Yu & Zulli (2009)
GAUSS_POINTS = 24


def _f(x) -> np.ndarray:
    return np.asarray(x, dtype=np.float64)


def effective_radius(radius_i, radius_j) -> np.ndarray:
    """R* = 1/(1/R_i + 1/R_j), m; R_j = inf for a wall."""
    return 1.0 / (1.0 / _f(radius_i) + 1.0 / _f(radius_j))


def effective_modulus(e_i, nu_i, e_j, nu_j) -> np.ndarray:
    """E* = 1/((1 − ν_i²)/E_i + (1 − ν_j²)/E_j), Pa (docs/physics.md §2)."""
    return 1.0 / ((1.0 - _f(nu_i) ** 2) / _f(e_i) + (1.0 - _f(nu_j) ** 2) / _f(e_j))


def hertz_contact_radius(overlap, r_eff) -> np.ndarray:
    """Hertz contact radius a = √(R* δ), m (0 for δ ≤ 0)."""
    return np.sqrt(_f(r_eff) * np.maximum(_f(overlap), 0.0))


def contact_radius_from_force(force, r_eff, e_eff) -> np.ndarray:
    """Hertz a = (3 F R* / (4 E*))^{1/3}, m, with the *real* E* (no softening correction)."""
    return np.cbrt(3.0 * np.maximum(_f(force), 0.0) * _f(r_eff) / (4.0 * _f(e_eff)))


def softening_factor(e_sim, e_real, rule: str = DEFAULT_SOFTENING_RULE) -> np.ndarray:
    """a_real / a_sim = (E*_sim / E*_real)^p, p = 1/3 (equal force) or 1/5 (equal velocity)."""
    if rule not in SOFTENING_RULES:
        raise ValueError(f"softening rule = {rule!r}: must be one of {sorted(SOFTENING_RULES)}")
    return (_f(e_sim) / _f(e_real)) ** SOFTENING_RULES[rule]


def impact_duration_ratio(e_sim, e_real) -> np.ndarray:
    """t_c,real / t_c,sim = (E*_sim/E*_real)^{2/5} for a Hertz impact at equal velocity."""
    return (_f(e_sim) / _f(e_real)) ** 0.4


def real_contact_radius(overlap_sim, r_eff, e_sim=None, e_real=None,
                        rule: str = DEFAULT_SOFTENING_RULE) -> np.ndarray:
    """Contact radius a real body would have, from a (possibly softened) DEM overlap, m."""
    a = hertz_contact_radius(overlap_sim, r_eff)
    if e_sim is None or e_real is None:
        return a
    return a * softening_factor(e_sim, e_real, rule)


def solid_spot_conductance(a, k_i, k_j) -> np.ndarray:
    """Batchelor & O'Brien (1977): H_s = 4 a k_i k_j / (k_i + k_j), W/K."""
    k_i, k_j = _f(k_i), _f(k_j)
    return 4.0 * _f(a) * k_i * k_j / (k_i + k_j)


def _sag(r2, radius):
    """R − √(R² − r²) written without cancellation; 0 for R = inf."""
    radius = _f(radius)
    return r2 / (radius + np.sqrt(np.maximum(radius * radius - r2, 0.0)))


def gap_width(r, radius_i, radius_j, overlap) -> np.ndarray:
    """Axial air gap s(r) between the undeformed surfaces at distance r from the axis, m
    (negative inside the geometric intersection)."""
    r2 = _f(r) ** 2
    return _sag(r2, radius_i) + _sag(r2, radius_j) - _f(overlap)


def _radius_at_sag(total_sag, radius_i, kappa_j):
    """r² and the sag u of body i where the two sags add up to S = s + δ.

    u (2R_i − u) = v (2R_j − v) = r² with u + v = S gives
    u = S (2 − S κ_j) / (2 (R_i κ_j + 1 − S κ_j)), κ_j = 1/R_j (0 for a plane)."""
    s = total_sag
    u = s * (2.0 - s * kappa_j) / (2.0 * (radius_i * kappa_j + 1.0 - s * kappa_j))
    return u * (2.0 * radius_i - u), u


def fluid_layer_cutoff(radius_i, radius_j, overlap, layer: float = FLUID_LAYER) -> np.ndarray:
    """Radius where the air shells of thickness ε R around both bodies intersect, m
    (Rong & Horio 1999; for a wall: where the particle's shell meets the plane), capped
    at the smaller radius (also when one shell holds the other)."""
    ri, rj, d = np.broadcast_arrays(_f(radius_i), _f(radius_j), _f(overlap))
    rho_i = (1.0 + layer) * ri
    wall = ~np.isfinite(rj)
    with np.errstate(invalid="ignore", divide="ignore"):
        dist = ri + np.where(wall, 0.0, rj) - d         # centre–centre (or centre–plane)
        rho_j = (1.0 + layer) * np.where(wall, 1.0, rj)
        x = np.where(wall, dist, (dist**2 + rho_i**2 - rho_j**2) / (2.0 * dist))
        rc2 = rho_i**2 - x**2
        # the lens of the two shells reaches its widest at their intersection circle only
        # if that circle lies between the two centres; otherwise (a much larger neighbour,
        # up to shells that hold one another) it spans a whole hemisphere: cap at the radius
        behind = ~wall & ((x <= 0.0) | (x >= dist))
    rc = np.where(behind, np.inf, np.sqrt(np.maximum(rc2, 0.0)))
    return np.minimum(rc, np.minimum(ri, rj))


def _gauss(n: int):
    x, w = np.polynomial.legendre.leggauss(n)
    return x, w


def _gap_integrals(radius_i, radius_j, overlap, a, jump, cutoff, n_gauss):
    """(∫ dA/(s+2g), ∫ r² dA/(s+2g)) over a ≤ r ≤ r_c, dA = 2π r dr (conductance per k_g)."""
    ri, rj, d, a, g, rc = np.broadcast_arrays(
        _f(radius_i), _f(radius_j), _f(overlap), _f(a), _f(jump), _f(cutoff))
    kj = 1.0 / rj
    two_g = 2.0 * g
    # geometric intersection radius (s = 0), 0 when the bodies do not overlap
    rint2 = np.where(d > 0.0, _radius_at_sag(np.maximum(d, 0.0), ri, kj)[0], 0.0)
    rint2 = np.minimum(rint2, rc * rc)
    a2 = np.minimum(a * a, rc * rc)
    flat = np.pi * np.maximum(rint2 - a2, 0.0) / two_g
    flat2 = np.pi * np.maximum(rint2**2 - a2**2, 0.0) / (2.0 * two_g)
    r_start = np.sqrt(np.maximum(a2, rint2))
    s0 = np.maximum(gap_width(r_start, ri, rj, d), 0.0)
    s1 = np.maximum(gap_width(rc, ri, rj, d), s0)
    t0 = np.log(s0 + two_g)
    t1 = np.log(s1 + two_g)
    x, w = _gauss(n_gauss)
    half = 0.5 * (t1 - t0)
    t = 0.5 * (t1 + t0)[..., None] + half[..., None] * x        # (..., n)
    big_s = np.maximum(np.exp(t) - two_g[..., None], 0.0) + d[..., None]
    r2, u = _radius_at_sag(big_s, ri[..., None], kj[..., None])
    v = big_s - u
    with np.errstate(divide="ignore"):
        inv_a = 1.0 / np.sqrt(np.maximum(ri[..., None] ** 2 - r2, 0.0))
    # 1/√(R_j² − r²) = κ_j / (1 − κ_j v) since √(R_j² − r²) = R_j − v
    inv_b = kj[..., None] / np.maximum(1.0 - kj[..., None] * v, 1e-300)
    weight = 1.0 / (inv_a + inv_b)                              # r / (ds/dr)
    weight = np.where(np.isfinite(weight), weight, 0.0)
    log_part = 2.0 * np.pi * half * np.sum(w * weight, axis=-1)
    log_part2 = 2.0 * np.pi * half * np.sum(w * weight * r2, axis=-1)
    return flat + log_part, flat2 + log_part2


def gas_gap_conductance(radius_i, radius_j, overlap, a, k_gas, jump, cutoff=None,
                        layer: float = FLUID_LAYER, n_gauss: int = GAUSS_POINTS) -> np.ndarray:
    """Lens integral H_g = ∫_a^{r_c} k_g 2πr dr / (max(s, 0) + 2g), W/K.

    ``jump`` is the temperature-jump distance g at one wall (m); ``cutoff`` the outer
    radius r_c (m), by default :func:`fluid_layer_cutoff` with ``layer``."""
    if cutoff is None:
        cutoff = fluid_layer_cutoff(radius_i, radius_j, overlap, layer)
    i0, _ = _gap_integrals(radius_i, radius_j, overlap, a, jump, cutoff, n_gauss)
    return _f(k_gas) * i0


def gas_gap_footprint(radius_i, radius_j, overlap, a, jump, cutoff=None,
                      layer: float = FLUID_LAYER, n_gauss: int = GAUSS_POINTS) -> np.ndarray:
    """Radius b of the uniform-flux disc with the same ⟨r²⟩ as the gap conductance, m."""
    if cutoff is None:
        cutoff = fluid_layer_cutoff(radius_i, radius_j, overlap, layer)
    i0, i2 = _gap_integrals(radius_i, radius_j, overlap, a, jump, cutoff, n_gauss)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(i0 > 0.0, np.sqrt(2.0 * i2 / i0), 0.0)


def spreading_resistance_uniform_disc(b, k) -> np.ndarray:
    """Area-averaged spreading resistance of a uniform-flux disc of radius b on a
    half-space of conductivity k: 8/(3π² k b), K/W (Yovanovich 1976); 0 for k = inf."""
    b, k = _f(b), _f(k)
    with np.errstate(divide="ignore"):
        return np.where(np.isfinite(k), 8.0 / (3.0 * np.pi**2 * k * b), 0.0)


class ContactConductance(NamedTuple):
    """Conductances of one or many contacts, W/K."""

    solid: np.ndarray      # solid spot (Batchelor & O'Brien)
    gas: np.ndarray        # gas gap with rarefaction, in series with spreading in both bodies
    contact_radius: np.ndarray   # m, real (softening-corrected) Hertz radius

    @property
    def total(self) -> np.ndarray:
        return self.solid + self.gas


def contact_conductance(radius_i, radius_j, overlap, k_i, k_j, air: Air = Air(), *,
                        e_sim=None, e_real=None, rule: str = DEFAULT_SOFTENING_RULE,
                        contact_radius=None, cutoff=None, layer: float = FLUID_LAYER,
                        spreading: bool = True) -> ContactConductance:
    """Solid spot + gas gap conductance of a contact (W/K); body j is a wall if R_j = inf.

    ``overlap`` is the DEM overlap (m, softened if e_sim < e_real; δ ≤ 0 a gap). The real
    contact radius comes from ``contact_radius`` if given (e.g. from the force), else from
    the overlap with the softening ``rule``. The gas gap uses the real overlap a²/R*."""
    ri, rj, d = _f(radius_i), _f(radius_j), _f(overlap)
    r_eff = effective_radius(ri, rj)
    if contact_radius is None:
        a = real_contact_radius(d, r_eff, e_sim, e_real, rule)
    else:
        a = np.maximum(_f(contact_radius), 0.0)
    d_real = np.where(d > 0.0, a * a / r_eff, d)
    solid = solid_spot_conductance(a, k_i, k_j)
    if cutoff is None:
        cutoff = fluid_layer_cutoff(ri, rj, d_real, layer)
    g = air.jump_distance
    i0, i2 = _gap_integrals(ri, rj, d_real, a, g, cutoff, GAUSS_POINTS)
    gap = air.conductivity * i0
    if spreading:
        with np.errstate(invalid="ignore", divide="ignore"):
            b = np.where(i0 > 0.0, np.sqrt(2.0 * i2 / np.where(i0 > 0, i0, 1.0)), 1.0)
            res = (1.0 / gap + spreading_resistance_uniform_disc(b, k_i)
                   + spreading_resistance_uniform_disc(b, k_j))
            gas = np.where(gap > 0.0, 1.0 / res, 0.0)
    else:
        gas = gap
    return ContactConductance(solid=np.asarray(solid, float), gas=np.asarray(gas, float),
                              contact_radius=np.asarray(a, float))


def particle_particle_conductance(radius_i, radius_j, overlap, k_i, k_j, air: Air = Air(),
                                  **kw) -> ContactConductance:
    """Particle–particle contact (see :func:`contact_conductance`)."""
    return contact_conductance(radius_i, radius_j, overlap, k_i, k_j, air, **kw)


def particle_wall_conductance(radius, overlap, k_particle, k_wall, air: Air = Air(),
                              **kw) -> ContactConductance:
    """Sphere on a plane wall: solid spot with the wall constriction 1/(4 a k_w) in series,
    gas gap in series with the spreading into the wall (and the particle)."""
    return contact_conductance(radius, np.inf, overlap, k_particle, k_wall, air, **kw)


def particle_air_conductance(diameter, air: Air = Air(), nusselt: float = 2.0) -> np.ndarray:
    """Sphere in stagnant air, H = Nu k π d (Nu = 2: h = 2k/d), W/K."""
    return nusselt * air.conductivity * np.pi * _f(diameter)

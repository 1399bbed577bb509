"""Natural-convection coefficients of the container's outer faces in still room air.

h = Nu k / L with Ra = g β |ΔT| L³ / (ν α), air properties at the film temperature
T_f = T∞ + ΔT/2 (:class:`thermal.air.Air`). ΔT = T_surface − T∞ is the face's
area-averaged excess temperature, so h is one number per face and per time step
(:mod:`thermal.solver` re-evaluates it every step and keeps its factorisation while h
drifts less than a tolerance; see there).

* ``"vertical"`` (the side wall, L = its outer height): Churchill & Chu (1975),
  *Int. J. Heat Mass Transfer* 18, 1323, all Ra:
  Nu = {0.825 + 0.387 Ra^{1/6} / [1 + (0.492/Pr)^{9/16}]^{8/27}}².
  A vertical cylinder behaves as a plate when D/L ≥ 35/Gr^{1/4} (Bergman et al. 2011,
  eq. 9.33). The 82 mm × 48 mm cup at ΔT = 5 K has Gr ≈ 8e4, so the limit is 2.1 against
  D/L = 1.7: curvature adds a few per cent (Cebeci 1974), neglected here.
* ``"up"`` (upper surface of a hot plate: the lid's top face; L = A/P = D/4):
  Lloyd & Moran (1974), Nu = 0.54 Ra^{1/4} (10⁴ ≤ Ra ≤ 10⁷), 0.15 Ra^{1/3} (10⁷–10¹¹).
* ``"down"`` (lower surface of a hot plate: the bottom face; L = D/4):
  Nu = 0.52 Ra^{1/5} (10⁴ ≤ Ra ≤ 10⁹; Bergman, Lavine, Incropera & DeWitt 2011,
  *Fundamentals of Heat and Mass Transfer*, 7th ed., eq. 9.32).

A face colder than the room swaps ``up`` and ``down`` (the flow pattern of a cold upper
face is that of a hot lower face). For the lid (L = 20.5 mm), Ra < 10⁴ below ΔT ≈ 11 K:
the power laws are used below their range (the laminar boundary-layer exponent continues;
documented extrapolation). As ΔT → 0 the horizontal h → 0 like ΔT^{1/4} (or ΔT^{1/5}),
the vertical one tends to Churchill–Chu's 0.825² k/L ≈ 0.37 W/(m² K). Typical values at
ΔT = 5 K (side L = 47.5 mm, lid and bottom L = 20.5 mm): side 4.3, lid top 5.5, bottom
3.5 W/(m² K); radiation (ε = 0.94, 4εσT³ at 296 K) adds 5.5: comparable, as docs/physics.md says.
"""

from __future__ import annotations

import numpy as np

from .air import Air, GRAVITY

__all__ = ["ORIENTATIONS", "rayleigh_number", "nusselt_natural", "natural_convection_coefficient"]

ORIENTATIONS = ("vertical", "up", "down")


def rayleigh_number(delta_t, length, air: Air = Air(), gravity: float = GRAVITY) -> np.ndarray:
    """Ra = g β |ΔT| L³ / (ν α) with air at the film temperature."""
    dt = np.abs(np.asarray(delta_t, float))
    film = air.at(air.temperature + 0.5 * float(np.mean(delta_t)))
    return gravity * film.expansion * dt * length**3 / (film.kinematic_viscosity * film.diffusivity)


def nusselt_natural(rayleigh, orientation: str, prandtl: float) -> np.ndarray:
    """Mean Nusselt number of a face (see module docstring for the correlations)."""
    ra = np.maximum(np.asarray(rayleigh, float), 0.0)
    if orientation == "vertical":
        psi = (1.0 + (0.492 / prandtl) ** (9.0 / 16.0)) ** (8.0 / 27.0)
        return (0.825 + 0.387 * ra ** (1.0 / 6.0) / psi) ** 2
    if orientation == "up":
        return np.where(ra <= 1e7, 0.54 * ra**0.25, 0.15 * ra ** (1.0 / 3.0))
    if orientation == "down":
        return 0.52 * ra**0.2
    raise ValueError(f"orientation = {orientation!r}: must be one of {ORIENTATIONS}")


def natural_convection_coefficient(delta_t: float, orientation: str, length: float,
                                   air: Air = Air(), gravity: float = GRAVITY) -> float:
    """h (W/(m² K)) of a face with excess temperature ΔT = T_s − T∞ (K) and length L (m);
    ``air`` is the room air (its temperature is T∞)."""
    delta_t = float(delta_t)
    if orientation not in ORIENTATIONS:
        raise ValueError(f"orientation = {orientation!r}: must be one of {ORIENTATIONS}")
    if delta_t < 0.0 and orientation != "vertical":
        orientation = "down" if orientation == "up" else "up"
    film = air.at(air.temperature + 0.5 * delta_t)
    ra = rayleigh_number(delta_t, length, air, gravity)
    nu = nusselt_natural(ra, orientation, film.prandtl)
    return float(nu * film.conductivity / length)

"""The cup's section mesh against the highest mode it must hold (math only, so that a case
check can ask without importing the finite-element code).

Quadratic elements of edge t/m through a wall of thickness t: 4 of them in the Kirchhoff
bending half wavelength π/k keep a mode within about 1 % (docs/cup_modes.md: on the paper's cup
t/3, 4.2 per half wavelength at 50 kHz, is within 0.3 % of t/6; t/2, 2.8, within 1.1 %), with
k⁴ = 12 ω² / (c_L² t²) and c_L = √(E / (ρ (1 − ν²))). The finest mesh is t/4: beyond it the
section's dofs and the Rayleigh quadrature of the flat faces grow as m². ``material`` is
anything with ``youngs_modulus``, ``density`` and ``poisson_ratio``.
"""

from __future__ import annotations

import math

ELEMENTS_PER_HALF_WAVELENGTH = 4
MAX_DIVISIONS = 4


def _plate_speed(material) -> float:
    return math.sqrt(material.youngs_modulus / (material.density * (1 - material.poisson_ratio ** 2)))


def section_divisions(material, wall_thickness: float, f_max: float) -> int:
    """Elements m through the wall, at least 2, so that the bending half wavelength at ``f_max``
    spans at least ELEMENTS_PER_HALF_WAVELENGTH of them. (The thick wall's real bending wave is
    somewhat shorter than Kirchhoff's at 50 kHz; the measured mesh error includes that.)"""
    k = (12.0 * (2 * math.pi * f_max) ** 2 / (_plate_speed(material) * wall_thickness) ** 2) ** 0.25
    return max(2, math.ceil(ELEMENTS_PER_HALF_WAVELENGTH * wall_thickness * k / math.pi - 1e-9))


def resolved_frequency(material, wall_thickness: float, divisions: int = MAX_DIVISIONS) -> float:
    """The highest frequency whose bending half wavelength spans ELEMENTS_PER_HALF_WAVELENGTH
    elements of edge t/``divisions``: λ_B/2 = π/k = 4 t/m, so f = π c_L t / (2 √12 (4 t/m)²)."""
    half = ELEMENTS_PER_HALF_WAVELENGTH * wall_thickness / divisions
    return math.pi * _plate_speed(material) * wall_thickness / (2 * math.sqrt(12) * half ** 2)

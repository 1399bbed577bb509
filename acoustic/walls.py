"""The walls of a cylindrical cup as radiating plates, and where that model holds.

Each wall of the cup (bottom, side, lid) is a thin plate of the cup's wall material and
thickness (:class:`acoustic.fastpath.Plate`) with the area of that wall: the discs as squares
of the same area, the side as the unrolled cylinder (:func:`cup_plates`). The plate models
hold above a wall's first bending mode (:func:`wall_mode_frequencies`): a disc clamped at the
side wall, f = 10.22/(2π R²) √(B/m''), and the cylinder's ring frequency c_L/(2π R), with
c_L = √(E/(ρ(1 − ν²))) (about 2.0 and 4.8 kHz for a 5 mm PMMA cup of 36 mm radius). Below it
the wall is stiffness-controlled (:func:`stiffness_controlled`): its volume velocity, and so
its radiated power, falls as (f/f1)⁴ against the plate models.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .fastpath import Plate

__all__ = ["cup_plates", "wall_mode_frequencies", "stiffness_controlled"]


def cup_plates(inner_radius: float, inner_height: float, wall: Plate) -> list[Plate]:
    """Bottom, side and lid as plates of ``wall``'s material, thickness and loss factor, each
    of its wall's area (m): discs as squares of the same area, the side unrolled."""
    side = math.sqrt(math.pi) * inner_radius  # square of the disc's area
    return [dataclasses.replace(wall, lx=side, ly=side),
            dataclasses.replace(wall, lx=2 * math.pi * inner_radius, ly=inner_height),
            dataclasses.replace(wall, lx=side, ly=side)]


def wall_mode_frequencies(inner_radius: float, wall: Plate) -> np.ndarray:
    """Lowest bending frequency of bottom, side and lid (Hz) of a cup of ``inner_radius`` (m)
    with walls ``wall`` (material and thickness; the patch size is not used)."""
    R = inner_radius
    disc = 10.22 / (2 * math.pi * R**2) * math.sqrt(wall.B / (wall.rho * wall.h))
    ring = math.sqrt(wall.E / (wall.rho * (1 - wall.nu**2))) / (2 * math.pi * R)
    return np.array([disc, ring, disc])


def stiffness_controlled(freq, f1):
    """Factor (f/f1)⁴/(1 + (f/f1)⁴) on a plate model's radiated power below the first
    bending mode f1 (Hz), where the wall moves quasi-statically; → 1 above it."""
    x4 = (np.asarray(freq, dtype=float) / f1) ** 4
    return x4 / (1.0 + x4)

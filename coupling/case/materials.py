"""Built-in materials and contact-interaction defaults (values from the paper, PHYSICS.md §1).

A case file may override single fields of a built-in material (``[materials.steel_304]``),
define new materials (all mechanical fields required), and give per-pair interaction
coefficients (``[interactions."steel_304/pmma"]``); any pair it does not give uses
:data:`DEFAULT_INTERACTION`.

Thermal fields are ``None`` for a user material that does not give them; the case layer
requires them only when the ``thermal`` physics is on and the material is used.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

__all__ = [
    "Material",
    "Interaction",
    "BUILTIN_MATERIALS",
    "DEFAULT_INTERACTION",
    "MECHANICAL_FIELDS",
    "THERMAL_FIELDS",
    "MATERIAL_FIELDS",
    "INTERACTION_FIELDS",
]


@dataclass(frozen=True)
class Material:
    """Bulk properties of one material (SI units)."""

    name: str
    density: float                       # kg/m³
    youngs_modulus: float                # Pa (real value; the DEM may soften it by dem.stiffness_scale)
    poisson_ratio: float                 # 1
    thermal_conductivity: float | None = None   # W/(m K)
    heat_capacity: float | None = None          # J/(kg K), specific
    emissivity: float | None = None             # 1, total hemispherical (radiation to the room)

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + ν)), Pa."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Interaction:
    """Contact coefficients of one material pair (order-insensitive)."""

    restitution: float          # 1, coefficient of restitution e, 0 < e < 1
    sliding_friction: float     # 1, Coulomb μs
    rolling_friction: float     # 1, μr (EDEM type A constant directional torque)

    def to_dict(self) -> dict:
        return asdict(self)


MECHANICAL_FIELDS = ("density", "youngs_modulus", "poisson_ratio")
THERMAL_FIELDS = ("thermal_conductivity", "heat_capacity", "emissivity")
MATERIAL_FIELDS = MECHANICAL_FIELDS + THERMAL_FIELDS
INTERACTION_FIELDS = ("restitution", "sliding_friction", "rolling_friction")

BUILTIN_MATERIALS: dict[str, Material] = {
    # 304 stainless steel (paper: ρ, E, ν; conductivity and heat capacity: handbook values)
    "steel_304": Material(
        name="steel_304",
        density=7800.0,
        youngs_modulus=2.06e11,
        poisson_ratio=0.3,
        thermal_conductivity=16.2,
        heat_capacity=500.0,
        emissivity=0.3,
    ),
    # PMMA (paper: ρ, E, ν; thermal values: handbook)
    "pmma": Material(
        name="pmma",
        density=1190.0,
        youngs_modulus=1.204e9,
        poisson_ratio=0.37,
        thermal_conductivity=0.19,
        heat_capacity=1420.0,
        emissivity=0.94,
    ),
}

# Paper: same for particle–particle and particle–wall unless a case says otherwise.
DEFAULT_INTERACTION = Interaction(restitution=0.92, sliding_friction=0.3, rolling_friction=0.01)

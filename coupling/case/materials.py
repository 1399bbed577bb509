"""Built-in materials and contact-interaction defaults (values from the paper, docs/physics.md §1).

A case file may override single fields of a built-in material (``[materials.steel_304]``),
define new materials (all mechanical fields required), and give per-pair interaction
coefficients (``[interactions."steel_304/pmma"]``); any pair it does not give uses
:data:`DEFAULT_INTERACTION`.

Thermal fields are ``None`` for a user material that does not give them; the case layer
requires them only when the ``thermal`` physics is on and the material is used.

The room air is here too (:func:`case_air`): one :class:`CaseAir` at the case's
``thermal.ambient_temperature``, which hands ``thermal`` its gas (:class:`thermal.air.Air`)
and ``acoustic`` its propagation medium (:class:`acoustic.sources.Air`). The medium is the
20 °C reference (ρ₀ = 1.204 kg/m³, c = 343.2 m/s) carried to the ambient temperature as an
ideal gas at fixed pressure, ρ₀ ∝ 1/T and c ∝ √T; the reference values are kept, rather than
ρ₀ and c from the thermal gas's R_s T (1.2041 kg/m³, 343.24 m/s at 20 °C), so that a
20 °C case radiates the same sound to the last bit as before the air had one home.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from acoustic.sources import Air as AcousticMedium
from thermal.air import Air as ThermalAir

__all__ = [
    "Material",
    "Interaction",
    "BUILTIN_MATERIALS",
    "DEFAULT_INTERACTION",
    "MECHANICAL_FIELDS",
    "THERMAL_FIELDS",
    "MATERIAL_FIELDS",
    "INTERACTION_FIELDS",
    "CaseAir",
    "case_air",
    "REFERENCE_AIR",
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


# the acoustic medium's reference state: 20 °C, 101 325 Pa
REFERENCE_AIR = {"temperature": 293.15, "density": 1.204, "sound_speed": 343.2}   # K, kg/m³, m/s


@dataclass(frozen=True)
class CaseAir:
    """The room air of a case at ``temperature`` (K), as each physics package takes it."""

    temperature: float

    @property
    def thermal(self) -> ThermalAir:
        """Gas properties for conduction, convection and the air node."""
        return ThermalAir(temperature=self.temperature)

    @property
    def acoustic(self) -> AcousticMedium:
        """Propagation medium: the 20 °C reference as an ideal gas at this temperature."""
        ratio = self.temperature / REFERENCE_AIR["temperature"]
        return AcousticMedium(rho=REFERENCE_AIR["density"] / ratio,
                              c=REFERENCE_AIR["sound_speed"] * math.sqrt(ratio))


def case_air(case) -> CaseAir:
    """The air of a resolved case: at its ``thermal.ambient_temperature``."""
    return CaseAir(float(case.thermal.ambient_temperature))

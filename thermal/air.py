"""Properties of dry air at room conditions (SI units), for gap conduction and convection.

Ideal gas with Sutherland laws for viscosity and conductivity (White, *Viscous Fluid Flow*,
3rd ed., Table 1-2 and 1-3: μ₀ = 1.716e-5 Pa s, S_μ = 110.4 K; k₀ = 0.0241 W/(m K),
S_k = 194 K, both at T₀ = 273.15 K). At 293.15 K and 101 325 Pa this gives
μ = 1.813e-5 Pa s, k = 0.02570 W/(m K), Pr = 0.710, λ = 0.0651 µm.

Mean free path (kinetic theory, hard-sphere gas, Chapman & Cowling):

    λ = (μ / p) · sqrt(π R_s T / 2)

which is the form that links λ to the measured viscosity (no molecular diameter needed).

Temperature-jump (Smoluchowski) distance at one wall, with thermal accommodation
coefficient α_T (Kennard, *Kinetic Theory of Gases*, 1938, eq. 292b):

    g = (2 − α_T)/α_T · 2γ/(γ + 1) · λ / Pr

For air on metal or polymer surfaces α_T ≈ 0.8–0.9 (Song & Yovanovich 1987); with the
default α_T = 0.9, g = 2.01 λ = 0.131 µm at 293 K. A gap of width s between two walls
conducts like a continuum gap of width s + 2g.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Air", "STEFAN_BOLTZMANN", "GRAVITY"]

STEFAN_BOLTZMANN = 5.670374419e-8   # W/(m² K⁴), CODATA 2018
GRAVITY = 9.79                      # m/s², the paper's value (docs/physics.md §1)


@dataclass(frozen=True)
class Air:
    """Dry air at temperature ``temperature`` (K) and pressure ``pressure`` (Pa)."""

    temperature: float = 293.15            # K
    pressure: float = 101325.0             # Pa
    gas_constant: float = 287.05           # J/(kg K), specific
    heat_capacity: float = 1006.0          # J/(kg K), c_p
    gamma: float = 1.4                     # 1, c_p/c_v
    accommodation: float = 0.9             # 1, thermal accommodation coefficient α_T

    def __post_init__(self):
        if not self.temperature > 0.0:
            raise ValueError(f"Air.temperature = {self.temperature}: must be > 0 K")
        if not self.pressure > 0.0:
            raise ValueError(f"Air.pressure = {self.pressure}: must be > 0 Pa")
        if not 0.0 < self.accommodation <= 1.0:
            raise ValueError(f"Air.accommodation = {self.accommodation}: must be in (0, 1]")

    @property
    def viscosity(self) -> float:
        """Dynamic viscosity μ, Pa s (Sutherland)."""
        t0, s = 273.15, 110.4
        return 1.716e-5 * (self.temperature / t0) ** 1.5 * (t0 + s) / (self.temperature + s)

    @property
    def conductivity(self) -> float:
        """Thermal conductivity k, W/(m K) (Sutherland form)."""
        t0, s = 273.15, 194.0
        return 0.0241 * (self.temperature / t0) ** 1.5 * (t0 + s) / (self.temperature + s)

    @property
    def density(self) -> float:
        """ρ = p / (R_s T), kg/m³."""
        return self.pressure / (self.gas_constant * self.temperature)

    @property
    def kinematic_viscosity(self) -> float:
        """ν = μ/ρ, m²/s."""
        return self.viscosity / self.density

    @property
    def diffusivity(self) -> float:
        """Thermal diffusivity α = k/(ρ c_p), m²/s."""
        return self.conductivity / (self.density * self.heat_capacity)

    @property
    def prandtl(self) -> float:
        """Pr = μ c_p / k, 1."""
        return self.viscosity * self.heat_capacity / self.conductivity

    @property
    def expansion(self) -> float:
        """Volumetric expansion coefficient β = 1/T (ideal gas), 1/K."""
        return 1.0 / self.temperature

    @property
    def mean_free_path(self) -> float:
        """λ = (μ/p) sqrt(π R_s T / 2), m."""
        return self.viscosity / self.pressure * math.sqrt(
            math.pi * self.gas_constant * self.temperature / 2.0)

    @property
    def jump_distance(self) -> float:
        """Temperature-jump distance g at one wall, m (Kennard 1938)."""
        a = self.accommodation
        return ((2.0 - a) / a) * (2.0 * self.gamma / (self.gamma + 1.0)) \
            * self.mean_free_path / self.prandtl

    def at(self, temperature: float) -> "Air":
        """The same air at another temperature (film temperature for convection)."""
        return Air(temperature=temperature, pressure=self.pressure,
                   gas_constant=self.gas_constant, heat_capacity=self.heat_capacity,
                   gamma=self.gamma, accommodation=self.accommodation)

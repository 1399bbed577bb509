"""Static description of a DEM scene (what does not change during a run).

Plain inputs only: SI floats and NumPy arrays. ``coupling`` builds these from a case file;
tests build them directly.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from .restitution import damping_ratio


@dataclass(frozen=True)
class Elastic:
    """Mechanical properties of a body material."""

    density: float  # kg/m^3
    youngs_modulus: float  # Pa
    poisson_ratio: float  # 1

    @property
    def shear_modulus(self) -> float:
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


@dataclass(frozen=True)
class Friction:
    """Interaction parameters of a material pair."""

    restitution: float
    sliding_friction: float
    rolling_friction: float


@dataclass(frozen=True)
class Container:
    """Closed (or open-top) cylinder: axis along z through x = y = 0, bottom at z = z_c(t)."""

    inner_radius: float  # m
    inner_height: float  # m
    lid: bool = True


@dataclass(frozen=True)
class Drive:
    """Prescribed container motion z_c(t) = A sin(omega t)."""

    frequency: float = 0.0  # Hz
    amplitude: float = 0.0  # m

    @property
    def omega(self) -> float:
        return 2.0 * math.pi * self.frequency

    def position(self, t: float) -> float:
        return self.amplitude * math.sin(self.omega * t)

    def velocity(self, t: float) -> float:
        return self.amplitude * self.omega * math.cos(self.omega * t)

    def acceleration(self, t: float) -> float:
        return -self.amplitude * self.omega**2 * math.sin(self.omega * t)


@dataclass(frozen=True)
class PairLaw:
    """Effective contact parameters of one contact class (particle–particle or –wall)."""

    e_eff: float  # E*, Pa
    g_eff: float  # G*, Pa
    beta: float  # damping ratio (<= 0)
    mu_s: float
    mu_r: float


def effective_moduli(a: Elastic, b: Elastic | None, stiffness_scale: float) -> tuple[float, float]:
    """E* and G* of a pair (docs/physics.md §2, with the corrected sign in 1/G*), softened by scale."""
    inv_e = (1.0 - a.poisson_ratio**2) / a.youngs_modulus
    inv_g = (2.0 - a.poisson_ratio) / a.shear_modulus
    if b is not None:
        inv_e += (1.0 - b.poisson_ratio**2) / b.youngs_modulus
        inv_g += (2.0 - b.poisson_ratio) / b.shear_modulus
    return stiffness_scale / inv_e, stiffness_scale / inv_g


def pair_law(a: Elastic, b: Elastic, friction: Friction, stiffness_scale: float, mapping: str) -> PairLaw:
    e_eff, g_eff = effective_moduli(a, b, stiffness_scale)
    return PairLaw(e_eff, g_eff, damping_ratio(friction.restitution, mapping),
                   friction.sliding_friction, friction.rolling_friction)


def rayleigh_time(radius: float, material: Elastic, stiffness_scale: float = 1.0) -> float:
    """Rayleigh-wave time of a sphere, the usual DEM time-step scale."""
    nu = material.poisson_ratio
    g = material.shear_modulus * stiffness_scale
    return math.pi * radius * math.sqrt(material.density / g) / (0.1631 * nu + 0.8766)


@dataclass(frozen=True)
class Model:
    """Everything static about a run."""

    radius: np.ndarray  # (N,) m
    particle: Elastic
    wall: Elastic
    pp: PairLaw
    pw: PairLaw
    container: Container
    drive: Drive
    time_step: float  # s
    gravity: float = 9.79  # m/s^2, acting along -z
    skin: float = 2.0e-4  # m, Verlet skin
    stiffness_scale: float = 1.0
    device: str = "cpu"
    threads: int = 1
    # per-body heat booking (for the heat model): off costs nothing (kernels built without it)
    heat: bool = False
    heat_share_pp: float = 0.5  # share of a particle–particle contact's heat to its first body
    heat_share_pw: float = 0.5  # share of a particle–wall contact's heat to the particle
    # drag of the interstitial air, moving with the container (dem/air.py): "off" costs nothing
    air_drag: str = "off"  # off | di_felice | ergun
    air_density: float = 1.204  # kg/m^3
    air_viscosity: float = 1.81e-5  # Pa s

    @property
    def count(self) -> int:
        return int(self.radius.shape[0])

    @property
    def mass(self) -> np.ndarray:
        return self.particle.density * (4.0 / 3.0) * np.pi * self.radius**3

    @property
    def inertia(self) -> np.ndarray:
        return 0.4 * self.mass * self.radius**2


def build_model(radius, particle: Elastic, wall: Elastic, pp: Friction, pw: Friction,
                container: Container, drive: Drive, time_step: float, *, gravity: float = 9.79,
                skin: float | None = None, stiffness_scale: float = 1.0,
                restitution_mapping: str = "calibrated", device: str = "cpu",
                threads: int = 1, heat: bool = False, heat_share_pp: float = 0.5,
                heat_share_pw: float = 0.5, air_drag: str = "off", air_density: float = 1.204,
                air_viscosity: float = 1.81e-5) -> Model:
    """Model from material data; skin defaults to 0.1 mean particle diameters."""
    radius = np.ascontiguousarray(np.atleast_1d(np.asarray(radius, dtype=np.float64)))
    if skin is None:
        skin = 0.2 * float(radius.mean()) if radius.size else 2.0e-4
    return Model(
        radius=radius, particle=particle, wall=wall,
        pp=pair_law(particle, particle, pp, stiffness_scale, restitution_mapping),
        pw=pair_law(particle, wall, pw, stiffness_scale, restitution_mapping),
        container=container, drive=drive, time_step=float(time_step), gravity=float(gravity),
        skin=float(skin), stiffness_scale=float(stiffness_scale), device=device, threads=int(threads),
        heat=bool(heat), heat_share_pp=float(heat_share_pp), heat_share_pw=float(heat_share_pw),
        air_drag=str(air_drag), air_density=float(air_density), air_viscosity=float(air_viscosity),
    )

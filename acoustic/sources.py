"""Collision sound sources: an accelerating rigid sphere as an acoustic dipole.

Physics (docs/physics.md §6)
-----------------------
A rigid sphere of radius ``a`` translating with velocity ``U(t)`` along a unit axis
``e`` in a fluid (ρ₀, c) radiates, in the frequency domain (convention
``x(t) = Re[X e^{-iωt}]``, ``k = ω/c``), the exact field

    p(r, θ, ω) = iωρ₀ U(ω) cosθ · h₁(kr) / (k h₁'(ka)),                      (1)

with ``h₁ = h₁⁽¹⁾`` the spherical Hankel function of order 1,
``h₁(x) = -e^{ix}(x + i)/x²`` and ``h₁'(x) = -i e^{ix}(x² + 2ix - 2)/x³``
(Morse & Ingard, *Theoretical Acoustics*, 1968, §7.2; Pierce, *Acoustics*, ch. 4,
"oscillating rigid sphere").  For ``ka ≪ 1`` and ``kr ≫ 1`` this is the dipole far
field of docs/physics.md §6,

    p = ρ₀ a³ cosθ Ȧ(t − r/c) / (2 c r),                                      (2)

i.e. a point force on the fluid ``F_d = 2πρ₀a³A`` (the displaced mass times 3/2,
added mass included), whose exact point-dipole field is
``p = cosθ/(4π) [Ḟ_d(τ)/(c r) + F_d(τ)/r²]``, τ = t − r/c.

Radiated power (exact, time average for amplitude |U|):

    W = ½ R_rad |U|²,  R_rad = ρ₀ c S σ(ka),  S = 4πa²,
    σ(ka) = (ka)⁴ / (3 (4 + (ka)⁴))                                           (3)

(from (1): |h₁'(x)|² = (x⁴ + 4)/x⁶; Morse & Ingard §7.2 radiation resistance of
a translating sphere).  For ``ka ≪ 1``: ``W = (π/6) ρ₀ c a² (ka)⁴ |U|²``, the
same as integrating the intensity of (2): ``W(t) = π ρ₀ a⁶ Ȧ²/(3c³)``.

Energy of a transient (Parseval, one-sided spectrum): with ``U(ω) = ∫u e^{iωt}dt``,

    E = (1/π) ∫₀^∞ R_rad(ω) |U(ω)|² dω = (1/π) ∫₀^∞ R_rad(ω) |A(ω)|²/ω² dω.     (4)

Collision force ``F(t)`` on a ball of mass ``m`` gives ``A = F/m``.  A ball–ball
impact has two balls accelerating in opposite directions; by default the two are
counted as independent dipoles (energies add); ``pair="coherent"`` multiplies by
the interference factor of two opposite point dipoles 2a apart on their common
axis (neglects multiple scattering between the balls).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "Air",
    "AIR",
    "DEFAULT_BAND_EDGES",
    "BAND_NAMES",
    "sphere_radiation_efficiency",
    "sphere_radiation_resistance",
    "sphere_pressure_exact",
    "dipole_far_field_pressure",
    "point_force_pressure",
    "acceleration_from_force",
    "collision_energy_spectrum",
    "band_energies",
    "HertzImpact",
    "hertz_impact",
    "hertz_force_pulse",
    "half_sine_spectrum",
]

#: Band edges (Hz) separating the four reporting bands of docs/physics.md §6.
DEFAULT_BAND_EDGES = (20.0, 20e3, 50e3)
BAND_NAMES = ("infrasound", "audible", "near_ultrasound", "ultrasound")


@dataclass(frozen=True)
class Air:
    """Propagation medium (SI)."""

    rho: float = 1.204  #: density, kg/m³ (20 °C)
    c: float = 343.2  #: sound speed, m/s


AIR = Air()


# ---------------------------------------------------------------------------
# Rigid sphere
# ---------------------------------------------------------------------------


def sphere_radiation_efficiency(ka):
    """σ(ka) = (ka)⁴ / (3(4 + (ka)⁴)) of a translating rigid sphere, eq. (3)."""
    x4 = np.asarray(ka, dtype=float) ** 4
    return x4 / (3.0 * (4.0 + x4))


def sphere_radiation_resistance(omega, a, medium: Air = AIR):
    """R_rad(ω) = ρ₀ c 4πa² σ(ka) in N·s/m (force on the sphere per unit velocity, real part)."""
    ka = np.asarray(omega, dtype=float) * a / medium.c
    return medium.rho * medium.c * 4.0 * np.pi * a**2 * sphere_radiation_efficiency(ka)


def _h1(x):
    return -np.exp(1j * x) * (x + 1j) / x**2


def _dh1(x):
    return -1j * np.exp(1j * x) * (x**2 + 2j * x - 2.0) / x**3


def sphere_pressure_exact(omega, U, a, r, cos_theta, medium: Air = AIR):
    """Exact complex pressure (1) of a rigid sphere translating with complex velocity ``U(ω)``.

    Convention e^{-iωt}; ``r >= a``.  Arrays broadcast.
    """
    omega = np.asarray(omega, dtype=float)
    k = omega / medium.c
    return 1j * omega * medium.rho * U * cos_theta * _h1(k * r) / (k * _dh1(k * a))


def dipole_far_field_pressure(t, accel, a, points, axis=(0.0, 0.0, 1.0), center=(0.0, 0.0, 0.0),
                              medium: Air = AIR, near_field=False):
    """Pressure p(t) at ``points`` of a small sphere with acceleration history ``accel``.

    ``t``: uniform times (s), ``accel``: A(t) (m/s², along ``axis``), ``points``: (n, 3) m.
    Far field (2): p = ρ₀a³cosθ Ȧ(t − r/c)/(2cr); with ``near_field=True`` the exact
    point-dipole field of F_d = 2πρ₀a³A adds the 1/r² term ρ₀a³cosθ A(τ)/(2r²).
    The retarded signal is evaluated by band-limited (FFT) delay of the sampled A(t),
    with zero padding, so Ȧ is differentiated spectrally.  Returns (n, len(t)).
    """
    t = np.asarray(t, dtype=float)
    accel = np.asarray(accel, dtype=float)
    dt = t[1] - t[0]
    pts = np.atleast_2d(np.asarray(points, dtype=float)) - np.asarray(center, dtype=float)
    e = np.asarray(axis, dtype=float)
    e = e / np.linalg.norm(e)
    r = np.linalg.norm(pts, axis=1)
    cos_t = pts @ e / r
    n = len(t)
    nfft = int(2 ** np.ceil(np.log2(2 * n + r.max() / medium.c / dt + 8)))
    spec = np.fft.rfft(accel, nfft)
    w = 2 * np.pi * np.fft.rfftfreq(nfft, dt)
    delay = np.exp(-1j * w[None, :] * r[:, None] / medium.c)  # numpy FFT: e^{-iωt} forward
    d_spec = 1j * w[None, :] * spec[None, :] * delay  # Ȧ(t - r/c)
    adot_ret = np.fft.irfft(d_spec, nfft)[:, :n]
    p = medium.rho * a**3 * cos_t[:, None] * adot_ret / (2 * medium.c * r[:, None])
    if near_field:
        a_ret = np.fft.irfft(spec[None, :] * delay, nfft)[:, :n]
        p = p + medium.rho * a**3 * cos_t[:, None] * a_ret / (2 * r[:, None] ** 2)
    return p


def point_force_pressure(omega, F, r, cos_theta, medium: Air = AIR):
    """Exact complex pressure of a point force F(ω) on the fluid (e^{-iωt}), θ from the force axis:
    p = −∇·(F e^{ikr}/(4πr)) = cosθ F e^{ikr} (1/r² − ik/r) / (4π);
    far field −ikF ↔ Ḟ/c, so p → cosθ Ḟ(t − r/c)/(4πcr).
    """
    k = np.asarray(omega, dtype=float) / medium.c
    return cos_theta * F * np.exp(1j * k * r) * (1.0 / r**2 - 1j * k / r) / (4 * np.pi)


def acceleration_from_force(force, mass):
    """Ball acceleration A = F/m (rigid-body; the sphere is not deformed acoustically)."""
    return np.asarray(force, dtype=float) / mass


# ---------------------------------------------------------------------------
# Energy spectrum of one collision
# ---------------------------------------------------------------------------


def _pair_factor(ka):
    """Energy factor of two opposite point dipoles 2a apart on their axis, relative to
    two incoherent ones: (3/2)∫₋₁¹ sin²(ka μ) μ² dμ ... normalised so → (6/5)(ka)² at small ka."""
    b = 2.0 * np.asarray(ka, dtype=float)
    b = np.where(b < 1e-6, 1e-6, b)
    int_cos = 2 * (np.sin(b) / b + 2 * np.cos(b) / b**2 - 2 * np.sin(b) / b**3)  # ∫ μ² cos(bμ)
    int_sin2 = 1.0 / 3.0 - 0.5 * int_cos  # ∫ μ² sin²(bμ/2) dμ over [-1, 1]
    return 4 * int_sin2 / (4.0 / 3.0)


def collision_energy_spectrum(freq, force_spectrum, mass, radius, medium: Air = AIR, n_balls=1, pair="incoherent"):
    """Radiated energy spectral density dE/df (J/Hz) of one collision, eq. (4).

    ``force_spectrum``: |F(ω)| (N·s) on the one-sided frequency grid ``freq`` (Hz),
    F(ω) = ∫F(t)e^{iωt}dt.  Each ball of ``mass``/``radius`` (scalars or length
    ``n_balls`` sequences) radiates R_rad |F/m|²/ω² (dE/dω = that / π; dE/df = 2× that).
    ``pair="coherent"`` (two equal balls only) applies the opposite-dipole interference.
    """
    freq = np.asarray(freq, dtype=float)
    w = 2 * np.pi * freq
    masses = np.broadcast_to(np.atleast_1d(mass), (n_balls,))
    radii = np.broadcast_to(np.atleast_1d(radius), (n_balls,))
    F2 = np.abs(np.asarray(force_spectrum)) ** 2
    with np.errstate(divide="ignore", invalid="ignore"):
        dE = np.zeros_like(freq)
        for m, a in zip(masses, radii):
            dE = dE + sphere_radiation_resistance(w, a, medium) * F2 / (m**2 * w**2)
    dE = np.where(w > 0, dE, 0.0) * 2.0  # dE/df = 2π · (1/π) · ... = 2 R|U|²
    if pair == "coherent":
        if n_balls != 2:
            raise ValueError("pair='coherent' needs n_balls=2 (a ball–ball impact)")
        dE = dE * _pair_factor(w * radii[0] / medium.c)
    elif pair != "incoherent":
        raise ValueError(f"pair = {pair!r}: must be 'incoherent' or 'coherent'")
    return dE


def band_energies(freq, dE_df, edges=DEFAULT_BAND_EDGES):
    """Integrate a one-sided energy density dE/df over bands split at ``edges`` (Hz).

    Trapezoid rule on the given grid, with the grid split exactly at each edge by
    linear interpolation.  Returns an array of len(edges)+1 energies (J); the last
    dimension of ``dE_df`` is frequency.
    """
    freq = np.asarray(freq, dtype=float)
    y = np.asarray(dE_df, dtype=float)
    edges = np.asarray(edges, dtype=float)
    if np.any(np.diff(edges) <= 0):
        raise ValueError(f"band edges {edges.tolist()} must be strictly increasing")
    seg = 0.5 * (y[..., 1:] + y[..., :-1]) * np.diff(freq)
    cum = np.concatenate([np.zeros(y.shape[:-1] + (1,)), np.cumsum(seg, axis=-1)], axis=-1)

    def cum_at(e):  # exact integral of the piecewise-linear interpolant up to e
        e = min(max(e, freq[0]), freq[-1])
        i = int(np.clip(np.searchsorted(freq, e, side="right") - 1, 0, len(freq) - 2))
        w = (e - freq[i]) / (freq[i + 1] - freq[i])
        y_e = y[..., i] + w * (y[..., i + 1] - y[..., i])
        return cum[..., i] + 0.5 * (y[..., i] + y_e) * (e - freq[i])

    c = [cum[..., 0]] + [cum_at(float(e)) for e in edges] + [cum[..., -1]]
    return np.stack([c[k + 1] - c[k] for k in range(len(c) - 1)], axis=-1)


# ---------------------------------------------------------------------------
# Hertz impact pulse (test helper and fast-path input)
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class HertzImpact:
    """Elastic Hertz impact of two spheres (Johnson, *Contact Mechanics*, §11.4)."""

    m_eff: float  #: reduced mass, kg
    r_eff: float  #: effective radius, m
    e_eff: float  #: effective modulus E*, Pa
    v: float  #: approach speed, m/s
    delta_max: float  #: maximum overlap, m
    f_max: float  #: peak force, N
    t_c: float  #: contact duration, s
    impulse: float  #: 2 m* v (elastic), N·s


def hertz_impact(v, radius1, rho1, E1, nu1, radius2=None, rho2=None, E2=None, nu2=None) -> HertzImpact:
    """Hertz impact parameters; a second body defaults to a copy of the first; ``radius2=np.inf``
    with ``rho2=np.inf`` is a flat rigid-mass wall of modulus E2."""
    radius2 = radius1 if radius2 is None else radius2
    rho2 = rho1 if rho2 is None else rho2
    E2 = E1 if E2 is None else E2
    nu2 = nu1 if nu2 is None else nu2
    m1 = rho1 * 4 / 3 * np.pi * radius1**3
    m2 = rho2 * 4 / 3 * np.pi * radius2**3 if np.isfinite(radius2) and np.isfinite(rho2) else np.inf
    m_eff = 1.0 / (1.0 / m1 + (0.0 if np.isinf(m2) else 1.0 / m2))
    r_eff = 1.0 / (1.0 / radius1 + (0.0 if np.isinf(radius2) else 1.0 / radius2))
    e_eff = 1.0 / ((1 - nu1**2) / E1 + (1 - nu2**2) / E2)
    k = 4.0 / 3.0 * e_eff * np.sqrt(r_eff)
    delta_max = (15.0 * m_eff * v**2 / (16.0 * e_eff * np.sqrt(r_eff))) ** 0.4
    f_max = k * delta_max**1.5
    t_c = 2.9432 * delta_max / v  # Johnson (11.24): 2.94 δ_max / v
    return HertzImpact(m_eff, r_eff, e_eff, v, delta_max, f_max, t_c, 2.0 * m_eff * v)


_HERTZ_SHAPE: tuple | None = None


def _hertz_shape():
    """Exact Hertz force shape F/F_max against t/t_c (dimensionless ODE x'' = -(5/4) x^{3/2},
    x(0) = 0, x'(0) = 1, x = δ/δ_max, s = t v/δ_max), solved once and cached."""
    global _HERTZ_SHAPE
    if _HERTZ_SHAPE is None:
        from scipy.integrate import solve_ivp

        def rhs(s, y):
            return [y[1], -1.25 * max(y[0], 0.0) ** 1.5]

        def end(s, y):
            return y[0]

        end.terminal, end.direction = True, -1
        sol = solve_ivp(rhs, (0, 5), [0.0, 1.0], events=end, dense_output=True, rtol=1e-11, atol=1e-13,
                        first_step=1e-6, max_step=1e-3)
        s_end = float(sol.t_events[0][0])
        u = np.linspace(0.0, 1.0, 4001)
        x = np.clip(sol.sol(u * s_end)[0], 0.0, None)
        _HERTZ_SHAPE = (u, x**1.5, s_end)
    return _HERTZ_SHAPE


def hertz_force_pulse(t, impact: HertzImpact, t0=0.0, shape="hertz"):
    """Contact force F(t) (N) of an elastic Hertz impact starting at ``t0``.

    ``shape="hertz"``: the exact Hertz history (ODE solution, impulse = 2m*v to 1e-4);
    ``"sine15"``: the common approximation F_max sin(πτ)^{3/2} (impulse 2.4 % high);
    ``"half_sine"``: a half sine of duration t_c with the exact impulse 2m*v.
    """
    s = np.clip((np.asarray(t, dtype=float) - t0) / impact.t_c, 0.0, 1.0)
    if shape == "hertz":
        u, fshape, _ = _hertz_shape()
        return impact.f_max * np.interp(s, u, fshape)
    base = np.sin(np.pi * s)
    if shape == "sine15":
        return impact.f_max * base**1.5
    if shape == "half_sine":
        return impact.impulse * np.pi / (2 * impact.t_c) * base
    raise ValueError(f"shape = {shape!r}: must be 'hertz', 'sine15' or 'half_sine'")


def half_sine_spectrum(freq, impulse, duration):
    """|F(ω)| of a half-sine force pulse of impulse J and duration T:
    |F| = J |cos(ωT/2)| / |1 − (ωT/π)²| (removable singularity at ωT = π, value Jπ/4)."""
    w = 2 * np.pi * np.asarray(freq, dtype=float)
    J = np.asarray(impulse, dtype=float)[..., None] if np.ndim(impulse) else impulse
    T = np.asarray(duration, dtype=float)[..., None] if np.ndim(duration) else duration
    x = w * T / np.pi
    den = 1.0 - x**2
    near = np.abs(den) < 1e-6
    with np.errstate(divide="ignore", invalid="ignore"):
        val = np.abs(np.cos(w * T / 2) / np.where(near, 1.0, den))
    return J * np.where(near, np.pi / 4, val)

"""Tangential and rolling friction (PHYSICS §2) against rigid-body mechanics.

A 2 mm steel sphere (R, m, I = 2/5 m R²) on the PMMA bottom of the container. Signs: the
sphere moves along +x on a floor with normal +z; the friction force at the contact point
(−R e_z) points along −x and its torque (−R e_z) × (−F e_x) = +R F e_y, so the spin it
builds is ω_y > 0, the same sense as rolling along +x (v_x = +R ω_y).

Oblique impact, Coulomb sliding throughout (rigid-body impulse, normal impulse
J_n = m (1 + e) v_n):
    J_t = μ J_n  →  Δv_t = μ (1 + e) v_n,   Δω_y = J_t R / I = 5 Δv_t / (2 R).
The slip speed at the contact point u = v_t − R ω_y falls by Δv_t + R Δω_y = (1 + m R²/I) Δv_t
= 3.5 μ (1 + e) v_n, so sliding lasts through the whole impact iff
    tan θ = v_t / v_n > 3.5 μ (1 + e).
Rolling: EDEM type A torque τ = −μ_r F_n R ω̂. Rolling without slip on a floor, taking moments
about the contact point: (I + m R²) α = −μ_r m g R, so a = −μ_r m g R² / (I + m R²) = −(5/7) μ_r g.
"""

import functools
import math

import numpy as np
import pytest
from scipy.special import beta as beta_fn

from dem.model import Container, Drive, Elastic, Friction, build_model
from dem.simulation import Simulation

STEEL = Elastic(density=7800.0, youngs_modulus=2.06e11, poisson_ratio=0.3)
PMMA = Elastic(density=1190.0, youngs_modulus=1.204e9, poisson_ratio=0.37)
R = 1.0e-3
MASS = STEEL.density * 4.0 / 3.0 * math.pi * R**3
INERTIA = 0.4 * MASS * R**2
CONTAINER = Container(inner_radius=0.036, inner_height=0.0375, lid=True)
MU_S = 0.3
E_STAR = 1.0 / ((1 - STEEL.poisson_ratio**2) / STEEL.youngs_modulus
                + (1 - PMMA.poisson_ratio**2) / PMMA.youngs_modulus)
G_STAR = 1.0 / ((2 - STEEL.poisson_ratio) / STEEL.shear_modulus
                + (2 - PMMA.poisson_ratio) / PMMA.shear_modulus)
HERTZ_PREFACTOR = 2.0 * 0.4 * beta_fn(0.4, 0.5) * (15.0 / 16.0) ** 0.4  # 2.868


def wall_contact_time(v: float) -> float:
    return HERTZ_PREFACTOR * (MASS**2 / (R * E_STAR**2 * v)) ** 0.2


@functools.lru_cache(maxsize=None)
def oblique_impact(tan_theta: float, e: float, v_n: float = 0.5) -> dict:
    """Sphere hitting the bottom at normal speed v_n and tangential speed tan θ · v_n, no spin,
    gravity off, rolling friction off (its torque would add μ_r/μ_s ≈ 3 % to the spin)."""
    tc = wall_contact_time(v_n)
    dt = tc / 300.0  # resolves the pulse: the normal restitution is exact to ~1e-4
    fr = Friction(restitution=e, sliding_friction=MU_S, rolling_friction=0.0)
    model = build_model([R], STEEL, PMMA, fr, fr, CONTAINER, Drive(0.0, 0.0), dt, gravity=0.0)
    v_t = tan_theta * v_n
    sim = Simulation(model, [[0.0, 0.0, R + 5.3 * v_n * dt]], [[v_t, 0.0, -v_n]], [[0.0, 0.0, 0.0]])
    sim.step(record=True)
    first = sim.sample()
    ratio = 0.0  # largest |F_t| / F_n of the bottom wall over the impact
    for _ in range(int(2.0 * tc / dt) + 20):
        sim.step(record=True)
        s = sim.sample()
        f = s.wall_force_on_particles[0, 0]
        if f[2] > 0.0:
            ratio = max(ratio, math.hypot(f[0], f[1]) / f[2])
    assert s.pw_contacts == 0 and s.v[0, 2] > 0, "the sphere has not left the wall"
    return {"first": first, "last": s, "v_t0": v_t, "max_ft_over_fn": ratio}


def mechanical_energy(s: dict) -> float:
    return s.kinetic_translational + s.kinetic_rotational + s.potential + s.elastic


# tan θ = 5 against the sliding-throughout threshold 3.5 μ (1 + e) = 1.58 (e = 0.5) and 2.02
# (e = 0.92): a margin of 2.5–3 for the short stick phases that tangential compliance adds
SLIDING_TAN = 5.0


@pytest.mark.parametrize("e", [0.92, 0.5])
def test_sliding_impact_matches_rigid_body_impulse(e):
    v_n = 0.5
    assert SLIDING_TAN > 3.5 * MU_S * (1 + e)
    r = oblique_impact(SLIDING_TAN, e, v_n)
    s = r["last"]
    dv_t = MU_S * (1 + e) * v_n
    spin = 5.0 * dv_t / (2.0 * R)
    measured_dv = r["v_t0"] - s.v[0, 0]
    print(f"e={e}: Δv_t {measured_dv:.5f} (rigid {dv_t:.5f}), ω_y {s.w[0, 1]:.3f} "
          f"(rigid {spin:.3f}) rad/s, max |F_t|/F_n {r['max_ft_over_fn']:.3f}")
    # rtol=0.02 on the *change* Δv_t (stricter than on the rebound v_t = v_t0 − Δv_t): the
    # impulse ratio is μ_s exactly if the contact slides throughout; compliance adds stick
    # phases of a few steps at touch-down and lift-off
    assert measured_dv == pytest.approx(dv_t, rel=0.02)
    # rtol=0.02: plus the lever arm R − δ instead of R (δ_max/R = 0.7 % at 0.5 m/s on PMMA)
    assert s.w[0, 1] == pytest.approx(spin, rel=0.02)
    assert s.v[0, 2] == pytest.approx(e * v_n, rel=1e-3)  # calibrated e, dt = t_c/300


@pytest.mark.parametrize("e", [0.92, 0.5])
def test_tangential_force_never_exceeds_coulomb_limit(e):
    """PHYSICS §2: |F_t| ≤ μ_s |F_n| — for the force the wall actually applies (spring plus
    dashpot), at every step of a sliding impact."""
    r = oblique_impact(SLIDING_TAN, e)
    print(f"e={e}: max |F_t|/F_n = {r['max_ft_over_fn']:.4f} (μ_s = {MU_S})")
    assert r["max_ft_over_fn"] <= MU_S * (1 + 1e-9)  # rounding of the cap only


# tan θ = 0.3 < 3.5 μ (1 + e) = 1.575 at e = 0.5: a rigid sphere would end up rolling
STICK_TAN, STICK_E = 0.3, 0.5


def test_sticking_impact_loses_less_tangential_speed_than_sliding():
    """Below the sliding threshold the contact sticks part of the time, so the tangential
    impulse is below μ_s J_n: 0 < Δv_t < μ_s (1 + e) v_n (friction slows the sphere, by less
    than pure sliding would; pure sliding would here reverse v_t)."""
    v_n = 0.5
    r = oblique_impact(STICK_TAN, STICK_E, v_n)
    v_t = r["last"].v[0, 0]
    dv_sliding = MU_S * (1 + STICK_E) * v_n
    print(f"stick: v_t0 {r['v_t0']:.4f}, rebound v_t {v_t:.5f}, pure-sliding rebound "
          f"{r['v_t0'] - dv_sliding:.4f}, rigid rolling 5/7 v_t0 = {5 / 7 * r['v_t0']:.4f}")
    assert 0.0 < r["v_t0"] - v_t < dv_sliding


def test_sticking_impact_ledger_closes():
    r = oblique_impact(STICK_TAN, STICK_E)
    a, b = r["first"], r["last"]
    lost = mechanical_energy(a) - mechanical_energy(b)
    # dissipation plus the spring-stiffness exchange (ledger columns 9, 10)
    booked = float(np.sum(b.ledger[:8] - a.ledger[:8]) + np.sum(b.ledger[9:11] - a.ledger[9:11]))
    residual = lost - booked  # no input work: the container is at rest
    print(f"stick: energy lost {lost:.4e} J, booked {booked:.4e} J, residual/E0 "
          f"{residual / mechanical_energy(a):+.2e}, ledger {b.ledger[:8]}")
    # 1e-3 of the impact energy: PHYSICS §3's healthy-run bound; at dt = t_c/300 the
    # integrator's own share (Hertz quadrature) is ~1e-5
    assert abs(residual) <= 1e-3 * mechanical_energy(a)


@pytest.mark.parametrize("tan_theta,e", [(STICK_TAN, STICK_E), (SLIDING_TAN, 0.5)])
def test_impact_dissipation_by_mechanism_is_non_negative(tan_theta, e):
    """PHYSICS §3: each mechanism accumulates non-negative work (D_slip = |F_cap| |slip|)."""
    b = oblique_impact(tan_theta, e)["last"]
    print(f"tanθ={tan_theta} e={e}: ledger {b.ledger[:8]}")
    assert (b.ledger[:8] >= 0.0).all()


def test_rolling_sphere_decelerates_at_rolling_friction_rate():
    g, mu_r, v0 = 9.79, 0.05, 0.05
    a = 5.0 / 7.0 * mu_r * g
    t_stop = v0 / a
    # rest overlap: m g = 4/3 E* √R δ^{3/2}; starting there avoids a normal bounce
    delta = (3.0 * MASS * g / (4.0 * E_STAR * math.sqrt(R))) ** (2.0 / 3.0)
    # dt = 5 µs: the sphere–PMMA tangential spring (with the spin coupled) oscillates with
    # a ~180 µs period, the normal one ~290 µs; 35+ steps per period
    dt = 5.0e-6
    fr = Friction(restitution=0.92, sliding_friction=MU_S, rolling_friction=mu_r)
    model = build_model([R], STEEL, PMMA, fr, fr, CONTAINER, Drive(0.0, 0.0), dt, gravity=g)
    sim = Simulation(model, [[0.0, 0.0, R - delta]], [[v0, 0.0, 0.0]], [[0.0, v0 / R, 0.0]])
    t, v, w = [], [], []

    def keep(s):
        t.append(s.time)
        v.append(s.v[0].copy())
        w.append(s.w[0].copy())

    sim.run(int(1.15 * t_stop / dt), record_every=5, on_sample=keep)
    t, v, w = np.array(t), np.array(v), np.array(w)
    # fit after 10 ms (the tangential spring loads to m a within ~1 ms, damped by e = 0.92)
    # and before 0.8 t_stop
    sel = (t > 0.01) & (t < 0.8 * t_stop)
    slope = np.polyfit(t[sel], v[sel, 0], 1)[0]
    # recoil of the tangential spring when rolling stops: spring energy F²/(2 S_t) into the
    # lightest mode, m (I/(I + m R²)) = 2/7 m; an upper bound on the speed left after the stop
    s_t = 8.0 * G_STAR * math.sqrt(R * delta)
    f_t = MASS * a
    v_recoil = f_t / math.sqrt(s_t * 2.0 / 7.0 * MASS)
    final = np.abs(v[t > 1.05 * t_stop, 0]).max()
    print(f"rolling: slope {slope:.6f} m/s² vs −(5/7) μ_r g = {-a:.6f} ({slope / -a - 1:+.2e}); "
          f"min ω_y {w[:, 1].min():.3e} rad/s; final |v_x| {final:.2e} (recoil bound {v_recoil:.2e})")
    # rtol=0.02: the only modelled departures are the lever arm (δ/R = 3e-5) and the
    # tangential spring's oscillation, which a 120 ms fit averages out
    assert slope == pytest.approx(-a, rel=0.02)
    # regularised rolling torque: it stops the spin, never reverses it
    assert (w[:, 1] >= 0.0).all()
    assert final <= v_recoil

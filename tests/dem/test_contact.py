"""Normal contact law (PHYSICS §2): Hertz contact time and realised restitution.

Every expected value is computed here from the formula: the Hertz contact time from
t_c = 2 (δ_max / v) ∫_0^1 dx / sqrt(1 − x^{5/2}) (= 2.868 (m*²/(R* E*² v))^{1/5}) and the
restitution of the continuous law from ``dem.restitution.realised_restitution`` (an ODE
integration independent of the kernels). Gravity is off, so after the contact the relative
velocity is constant and the rebound speed can be read at any later step.

Two bodies: "pp" is a head-on impact of two 2 mm steel spheres (R* = R/2, m* = m/2,
E* steel–steel), "pw" a sphere falling onto the PMMA bottom of the container (R* = R,
m* = m, E* steel–PMMA).
"""

import math

import numpy as np
import pytest
from scipy.special import beta as beta_fn

from dem.model import Container, Drive, Elastic, Friction, build_model
from dem.restitution import edem_beta, realised_restitution
from dem.simulation import Simulation

STEEL = Elastic(density=7800.0, youngs_modulus=2.06e11, poisson_ratio=0.3)
PMMA = Elastic(density=1190.0, youngs_modulus=1.204e9, poisson_ratio=0.37)
R = 1.0e-3  # m, 2 mm spheres
MASS = STEEL.density * 4.0 / 3.0 * math.pi * R**3
# wide container: a head-on pair in its middle touches no wall
CONTAINER = Container(inner_radius=0.036, inner_height=0.0375, lid=True)

# t_c = 2 δ_max/v · ∫0^1 (1 − x^{5/2})^{-1/2} dx with δ_max = (15 m* v² / (16 E* √R*))^{2/5};
# the integral is (2/5) B(2/5, 1/2), so the prefactor is 2 (2/5) B(2/5,1/2) (15/16)^{2/5} = 2.868
HERTZ_PREFACTOR = 2.0 * 0.4 * beta_fn(0.4, 0.5) * (15.0 / 16.0) ** 0.4


def e_star(a: Elastic, b: Elastic) -> float:
    return 1.0 / ((1.0 - a.poisson_ratio**2) / a.youngs_modulus
                  + (1.0 - b.poisson_ratio**2) / b.youngs_modulus)


def hertz_time(kind: str, v: float) -> float:
    """Elastic Hertz contact time of the pp or pw impact at relative impact speed v."""
    if kind == "pp":
        m_eff, r_eff, e_eff = MASS / 2.0, R / 2.0, e_star(STEEL, STEEL)
    else:
        m_eff, r_eff, e_eff = MASS, R, e_star(STEEL, PMMA)
    return HERTZ_PREFACTOR * (m_eff**2 / (r_eff * e_eff**2 * v)) ** 0.2


def impact(kind: str, e: float, v: float, dt: float, mapping: str = "calibrated",
           phase: float = 0.3) -> dict:
    """One normal impact at relative speed v; returns contact duration and restitution.

    ``phase`` (in steps) sets where the first touch falls between two steps. The duration is
    taken between the zero crossings of the overlap, interpolated linearly between steps
    (the overlap grows and shrinks like v t at both ends).
    """
    fr = Friction(restitution=e, sliding_friction=0.3, rolling_friction=0.01)
    model = build_model([R, R] if kind == "pp" else [R], STEEL, PMMA, fr, fr, CONTAINER,
                        Drive(0.0, 0.0), dt, gravity=0.0, restitution_mapping=mapping)
    gap = v * dt * (5.0 + phase)  # first touch after ~5 steps
    zc = 0.5 * CONTAINER.inner_height
    if kind == "pp":
        x = np.array([[-R - gap / 2, 0.0, zc], [R + gap / 2, 0.0, zc]])
        u = np.array([[v / 2, 0.0, 0.0], [-v / 2, 0.0, 0.0]])
    else:
        x = np.array([[0.0, 0.0, R + gap]])
        u = np.array([[0.0, 0.0, -v]])
    sim = Simulation(model, x, u, np.zeros_like(x))
    times, overlap, vrel = [], [], []
    max_steps = int(10 * hertz_time(kind, v) / dt) + 50
    for _ in range(max_steps):
        sim.step(record=True)
        s = sim.sample()
        if kind == "pp":
            d = 2 * R - (s.x[1, 0] - s.x[0, 0])
            w = s.v[0, 0] - s.v[1, 0]  # approach speed along the line of centres
        else:
            d = R - (s.x[0, 2] - s.container_z)
            w = -s.v[0, 2]
        times.append(s.time)
        overlap.append(d)
        vrel.append(w)
        if len(overlap) > 3 and overlap[-1] < 0 and overlap[-2] < 0 and max(overlap) > 0:
            break
    else:
        raise AssertionError("the bodies never separated")
    t, d = np.array(times), np.array(overlap)
    inside = np.flatnonzero(d > 0)
    a, b = inside[0], inside[-1]
    t_on = t[a - 1] + (t[a] - t[a - 1]) * (-d[a - 1]) / (d[a] - d[a - 1])
    t_off = t[b] + (t[b + 1] - t[b]) * d[b] / (d[b] - d[b + 1])
    return {"duration": t_off - t_on, "restitution": -vrel[-1] / vrel[0], "steps": b - a + 1}


@pytest.mark.parametrize("kind", ["pp", "pw"])
def test_hertz_contact_time_matches_analytic(kind):
    v = 1.0
    tc = hertz_time(kind, v)
    r = impact(kind, e=0.999, v=v, dt=tc / 300.0)
    print(f"{kind}: t_c analytic {tc:.4e} s, measured {r['duration']:.4e} s, "
          f"ratio {r['duration'] / tc:.5f}")
    # rtol=0.01: dt = t_c/300 with interpolated crossings resolves the pulse to ~1e-4;
    # e = 0.999 damping lengthens the contact by O(1 − e) ~ 1e-3
    assert r["duration"] == pytest.approx(tc, rel=0.01)


@pytest.mark.parametrize("kind", ["pp", "pw"])
@pytest.mark.parametrize("e", [0.5, 0.92])
def test_calibrated_restitution_is_realised(kind, e):
    v = 1.0
    r = impact(kind, e=e, v=v, dt=hertz_time(kind, v) / 300.0, mapping="calibrated")
    print(f"{kind} e={e}: realised {r['restitution']:.6f}")
    # rtol=0.01: the calibrated beta inverts the continuous law exactly (brentq, 1e-13);
    # at dt = t_c/300 the velocity-Verlet error on the rebound speed is ~1e-4
    assert r["restitution"] == pytest.approx(e, rel=0.01)


EDEM_TABLE = [0.1, 0.3, 0.5, 0.7, 0.92, 0.99]


@pytest.mark.parametrize("kind", ["pp", "pw"])
def test_edem_mapping_error_is_the_laws_not_the_integrators(kind):
    """With beta = ln e/sqrt(ln²e + π²) the Hertz law does not realise e (Tsuji et al. 1992);
    the DEM must reproduce the *continuous* law's answer, so the error is documented as the
    mapping's, not the time integration's."""
    v = 1.0
    dt = hertz_time(kind, v) / 300.0
    rows = []
    for e in EDEM_TABLE:
        measured = impact(kind, e=e, v=v, dt=dt, mapping="edem")["restitution"]
        continuous = realised_restitution(edem_beta(e))
        rows.append((e, continuous, measured, measured / continuous - 1.0))
    print(f"\n{kind}: requested  continuous-law  DEM  DEM/continuous-1  continuous/requested-1")
    for e, c, m, err in rows:
        print(f"   {e:5.2f}   {c:.5f}   {m:.5f}   {err:+.2e}   {c / e - 1:+.3f}")
    for e, c, m, err in rows:
        # rtol=0.005: dt = t_c/300 (of the elastic contact; damped contacts are longer, so
        # better resolved) leaves ~3e-4 at e = 0.1 where the clipped force ends the contact
        assert m == pytest.approx(c, rel=0.005), (e, c, m)


# impact phases: where the first touch falls between two steps changes the discrete answer
PAPER_PHASES = np.linspace(0.0, 1.0, 12, endpoint=False)
# bound set after measuring (max |error| over the phases was 2.1 % for 12 phases, 6 steps per
# contact): 3 % leaves room for other speeds' phase luck without hiding a regression to the
# ~10 % of an unresolved (2–3 steps) contact
PAPER_DT_BOUND = 0.03


def test_restitution_error_at_paper_time_step():
    """dt = 1e-6 s (the paper's) resolves a 1 m/s steel–steel impact with ~6 steps."""
    e, v, dt = 0.92, 1.0, 1.0e-6
    tc = hertz_time("pp", v)
    errors = []
    for phase in PAPER_PHASES:
        r = impact("pp", e=e, v=v, dt=dt, mapping="calibrated", phase=float(phase))
        errors.append(r["restitution"] / e - 1.0)
    errors = np.array(errors)
    print(f"\npaper dt: t_c = {tc:.3e} s = {tc / dt:.1f} steps; e_realised/e - 1 over phases: "
          + " ".join(f"{x:+.4f}" for x in errors)
          + f"; max |err| = {np.abs(errors).max():.4f}, mean = {errors.mean():+.4f}")
    assert np.abs(errors).max() < PAPER_DT_BOUND

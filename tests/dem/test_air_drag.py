"""The interstitial air's drag (dem/air.py) against answers computed here, independently.

- A lone ball falling through still air reaches the terminal velocity of Stokes' law (Re 0.005)
  and of the Schiller–Naumann drag (Re 36 and 144), solved here with scipy, within 2 %.
- A packed column (a body-centred lattice at voidage 0.40, balls moving through still air,
  i.e. air forced through the bed at the superficial velocity ε V) gives the Ergun pressure
  gradient within 5 % with the ``ergun`` law, and Di Felice's own prediction within 5 % with
  ``di_felice`` (which at this voidage and Re lies below Ergun: printed, not asserted).
- The ledger: with no contacts, the AIR_DRAG column equals the sampled ∫ F·(v_air − v) dt of
  the drag law written here in NumPy, the input work is the drag's work with the air, and
  kinetic energy closes on both; in a vibrated bed with contacts, the closure residual stays
  within the usual 1e-3 of the input work with the drag taking a large share.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from dem import ledger as L
from dem.model import Container, Drive, Elastic, Friction, build_model, rayleigh_time
from dem.simulation import Simulation

PMMA = Elastic(density=1190.0, youngs_modulus=1.204e9, poisson_ratio=0.37)
STEEL = Elastic(density=7800.0, youngs_modulus=2.06e11, poisson_ratio=0.3)
FR = Friction(restitution=0.7, sliding_friction=0.3, rolling_friction=0.01)
RHO_AIR, MU_AIR = 1.204, 1.81e-5
G = 9.79


def schiller_naumann_force(d, slip, rho=RHO_AIR, mu=MU_AIR):
    re = rho * d * slip / mu
    return 3.0 * math.pi * mu * d * slip * (1.0 + 0.15 * re**0.687)


def fall(law, d, density, height, periods_of_tau):
    """Terminal velocity of a ball dropped from rest near the lid, run for a number of τ = v_t/g."""
    r = 0.5 * d
    mass = density * math.pi * d**3 / 6.0
    v_t = brentq(lambda v: schiller_naumann_force(d, v) - mass * G, 1e-12, 100.0)
    tau = v_t / G
    # no contact ever forms: the step need only resolve the drag's relaxation time (< τ)
    dt = tau / 50.0
    model = build_model([r], Elastic(density, 1e9, 0.3), PMMA, FR, FR, Container(max(20 * r, 5e-3), height),
                        Drive(), dt, gravity=G, skin=4 * r, air_drag=law)
    sim = Simulation(model, [[0.0, 0.0, height - 2 * r]])
    sim.run(int(periods_of_tau * 50) - 1)
    sim.step(record=True)
    s = sim.sample()
    assert s.x[0, 2] > 2 * r, "the ball must still be falling"
    return -s.v[0, 2], v_t, sim.packing_fraction()[0]


@pytest.mark.parametrize("law", ["di_felice", "ergun"])
def test_stokes_terminal_velocity(law):
    d, density = 1.0e-5, 2500.0
    v, _, phi = fall(law, d, density, 2e-4, 10)
    stokes = density * G * d**2 / (18.0 * MU_AIR)
    re = RHO_AIR * d * stokes / MU_AIR
    print(f"{law}: Stokes v_t {stokes:.6g} m/s (Re {re:.3g}), simulated {v:.6g}, ratio {v / stokes:.5f}, φ {phi:.2e}")
    assert re < 0.01
    assert v == pytest.approx(stokes, rel=0.02)


@pytest.mark.parametrize("law", ["di_felice", "ergun"])
@pytest.mark.parametrize("d, density, height", [(1e-3, 50.0, 0.45), (2e-3, 50.0, 0.9)])
def test_schiller_naumann_terminal_velocity(law, d, density, height):
    v, v_t, phi = fall(law, d, density, height, 8)
    re = RHO_AIR * d * v_t / MU_AIR
    print(f"{law}: d {d} m, Re {re:.1f}: Schiller–Naumann v_t {v_t:.6g} m/s, simulated {v:.6g}, "
          f"ratio {v / v_t:.5f}, φ {phi:.2e}")
    assert 10 < re < 500
    assert v == pytest.approx(v_t, rel=0.02)


# ---------------------------------------------------------------- packed column
R = 1.0e-3
D = 2 * R
BCC_PHI = 0.60  # voidage 0.40: a random dense packing's, where Ergun was fitted
A_BCC = (2 * (4.0 / 3.0) * math.pi * R**3 / BCC_PHI) ** (1.0 / 3.0)  # cubic cell; nearest balls 2.085 R apart
V_COLUMN = 0.3  # m/s through still air: superficial 0.12 m/s, Re 16


def ergun_gradient(eps, u):
    return 150.0 * MU_AIR * (1 - eps) ** 2 * u / (eps**3 * D**2) + 1.75 * RHO_AIR * (1 - eps) * u**2 / (eps**3 * D)


def di_felice_gradient(eps, u):
    """Di Felice's fluid–particle force per unit bed volume: n f_d / ε (the drag plus the part
    of the pressure gradient that holds the air against it), his voidage function on the
    Schiller–Naumann single-ball drag at the superficial velocity u."""
    re = RHO_AIR * D * u / MU_AIR
    chi = 3.7 - 0.65 * math.exp(-0.5 * (1.5 - math.log10(re)) ** 2)
    f_d = schiller_naumann_force(D, u) * eps ** (-chi)
    n = (1 - eps) / (math.pi * D**3 / 6)
    return n * f_d / eps


def column(law, threads=1):
    """Mean force on the balls deep inside a bcc block moving down at V_COLUMN, per unit volume.

    The skin makes the list's cell the lattice's cubic cell, so the packing-fraction grid is
    commensurate with the lattice (dem/air.py: its estimate is then exact)."""
    cells = 11
    ax = (np.arange(cells) - (cells - 1) / 2) * A_BCC
    X, Y, Z = np.meshgrid(ax, ax, ax, indexing="ij")
    corner = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    x = np.concatenate([corner, corner + 0.5 * A_BCC]) + [0.0, 0.0, 0.03]
    heavy = Elastic(1e7, 1e9, 0.3)  # the drag changes the velocity by 1e-9 over the steps
    model = build_model(np.full(len(x), R), heavy, PMMA, FR, FR, Container(0.025, 0.06), Drive(), 1e-6,
                        gravity=0.0, skin=A_BCC - D, air_drag=law, threads=threads)
    v0 = np.zeros_like(x)
    v0[:, 2] = -V_COLUMN
    sim = Simulation(model, x, v0)
    sim.step(record=True)
    a = sim.sample()
    phi = sim.packing_fraction()
    sim.run(9)
    sim.step(record=True)
    b = sim.sample()
    assert b.pp_contacts == 0 and b.pw_contacts == 0
    force = model.mass[:, None] * (b.v - a.v) / (b.time - a.time)
    # 4 cells (two node spacings, the estimate's reach) inside the block's faces, the
    # estimate sees only the lattice
    inner = np.all(np.abs(x - [0.0, 0.0, 0.03]) <= 1.01 * A_BCC, axis=1)
    assert inner.sum() >= 27 + 8
    assert np.allclose(force[inner, :2], 0.0, atol=1e-12 * np.abs(force[inner, 2]).max())
    n = 2 / A_BCC**3
    return n * float(force[inner, 2].mean()), phi[inner], b


def test_packed_column_gives_the_ergun_pressure_drop():
    eps = 1 - BCC_PHI
    u = eps * V_COLUMN
    grad, phi, _ = column("ergun")
    expected = ergun_gradient(eps, u)
    print(f"ergun: φ estimated {phi.min():.5f}..{phi.max():.5f} (lattice {BCC_PHI}); dp/dz {grad:.5g} Pa/m, "
          f"Ergun {expected:.5g}, ratio {grad / expected:.4f}, Re {RHO_AIR * D * u / MU_AIR:.1f}")
    assert phi == pytest.approx(BCC_PHI, rel=5e-3)
    assert grad == pytest.approx(expected, rel=0.05)


def test_packed_column_gives_di_felices_prediction():
    eps = 1 - BCC_PHI
    u = eps * V_COLUMN
    grad, _, _ = column("di_felice")
    expected = di_felice_gradient(eps, u)
    print(f"di_felice: dp/dz {grad:.5g} Pa/m, Di Felice {expected:.5g}, ratio {grad / expected:.4f}; "
          f"Di Felice / Ergun at ε {eps:.2f}, Re {RHO_AIR * D * u / MU_AIR:.1f}: "
          f"{expected / ergun_gradient(eps, u):.3f}")
    assert grad == pytest.approx(expected, rel=0.05)


def test_threads_give_the_same_bits_with_air():
    """2662 balls: the particle kernel is split over two threads (per-step launches instead of
    the fused kernel), which must not change a bit of the drag or its books."""
    one, two = column("di_felice")[2], column("di_felice", threads=2)[2]
    assert len(one.x) >= 2048
    for key in ("x", "v", "ledger_particle"):
        assert np.array_equal(getattr(one, key), getattr(two, key)), key
    assert one.ledger[L.AIR_DRAG] > 0


# ---------------------------------------------------------------- ledger
def test_air_drag_column_is_the_work_of_the_drag_relative_to_the_air():
    """Three lone balls in a container shaken at 100 Hz, no gravity: the air (moving with the
    container) drags them. Sampled every step, ∫ F(v_air − v) · (v_air − v) dt from the
    Schiller–Naumann law in NumPy matches AIR_DRAG; the rest of the drag's work is the input
    work, and ΔKE = W_in − D_air."""
    omega = 2 * math.pi * 100.0
    drive = Drive(100.0, 0.5 / omega)  # container peak speed 0.5 m/s
    mu = 100 * MU_AIR  # a viscous gas, so the balls move visibly in two periods
    dt = 1e-5
    # 10 mm apart and from the walls: beyond the packing-fraction grid's reach (2 x 4.4 mm)
    x = np.array([[0.0, 0.0, 0.015], [0.01, 0.0, 0.012], [-0.005, 0.009, 0.018]])
    model = build_model(np.full(3, R), STEEL, PMMA, FR, FR, Container(0.025, 0.03), drive, dt, gravity=0.0,
                        air_drag="di_felice", air_viscosity=mu)
    sim = Simulation(model, x)
    samples, phi = [], []
    sim.run(2000, record_every=1, on_sample=lambda s: (samples.append(s), phi.append(sim.packing_fraction())))
    assert all(s.pw_contacts == 0 and s.pp_contacts == 0 for s in samples)
    assert np.max(phi) < 1e-12, "lone balls read no packing"
    t = np.array([s.time for s in samples])
    w = np.array([[0.0, 0.0, s.container_v] - s.v for s in samples])  # slip v_air − v, (time, ball, 3)
    slip = np.linalg.norm(w, axis=2)
    re = RHO_AIR * D * slip / mu
    f = (3 * math.pi * mu * D * (1 + 0.15 * re**0.687))[..., None] * w  # lone balls: φ = 0
    power = np.einsum("tij,tij->t", f, w)
    expected = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t)))
    first, last = samples[0], samples[-1]
    booked = last.ledger[L.AIR_DRAG] - first.ledger[L.AIR_DRAG]
    w_in = last.ledger[L.INPUT_WORK] - first.ledger[L.INPUT_WORK]
    d_ke = last.kinetic_translational - first.kinetic_translational
    print(f"air drag booked {booked:.6e} J, integrated {expected:.6e} J, ratio {booked / expected:.6f}; "
          f"W_in {w_in:.4e} J, ΔKE {d_ke:.4e} J, closure {w_in - booked - d_ke:+.2e} J")
    assert booked > 0 and expected > 0
    assert booked == pytest.approx(expected, rel=1e-4)
    assert w_in - booked - d_ke == pytest.approx(0.0, abs=1e-9 * abs(w_in))
    others = np.delete(last.ledger, [L.AIR_DRAG, L.INPUT_WORK])
    assert not np.any(others)


def test_vibrated_bed_closes_with_air_drag():
    """80 balls at Γ 3, 100 Hz (tests/dem/test_ledger.py's bed) in a gas 200x as viscous as air,
    so that the drag takes a large part of the input work: the residual is within 1e-3 of it."""
    from tests.dem.test_ledger import (BED_FREQ, BED_GAMMA, BED_N, BED_SCALE, PAPER_FRICTION, SMALL, lattice)
    omega = 2.0 * math.pi * BED_FREQ
    drive = Drive(frequency=BED_FREQ, amplitude=BED_GAMMA * G / omega**2)
    dt = 0.1 * rayleigh_time(R, STEEL, BED_SCALE)
    model = build_model(np.full(BED_N, R), STEEL, PMMA, PAPER_FRICTION, PAPER_FRICTION, SMALL, drive, dt,
                        gravity=G, stiffness_scale=BED_SCALE, air_drag="ergun", air_viscosity=200 * MU_AIR)
    x = lattice(BED_N, SMALL)
    v = np.random.default_rng(7).normal(0.0, 0.02, x.shape)
    sim = Simulation(model, x, v, np.zeros_like(x))
    n = int(round(1.0 / (BED_FREQ * sim.dt)))
    sim.run(n - 1)
    sim.step(record=True)
    a = sim.sample()
    sim.run(2 * n - 1)
    sim.step(record=True)
    b = sim.sample()
    stored = lambda s: s.kinetic_translational + s.kinetic_rotational + s.potential + s.elastic
    d = b.ledger - a.ledger
    d_in = d[L.INPUT_WORK]
    sinks = float(d[L.DISSIPATION].sum() + d[L.SPRING_EXCHANGE].sum() + d[L.AIR_DRAG])
    residual = d_in - (stored(b) - stored(a)) - sinks
    print(f"vibrated bed with air: ΔW_in {d_in:.4e} J, air drag {d[L.AIR_DRAG]:.4e} J "
          f"({d[L.AIR_DRAG] / d_in:.1%}), contacts {d[L.DISSIPATION].sum():.4e} J, residual {residual:+.2e} J "
          f"({residual / d_in:+.1e}); pp/pw contacts {b.pp_contacts}/{b.pw_contacts}")
    assert d_in > 0 and b.pp_contacts > 0
    assert d[L.AIR_DRAG] > 0.05 * d_in, "the test needs the drag to matter"
    assert abs(residual) <= 1e-3 * d_in

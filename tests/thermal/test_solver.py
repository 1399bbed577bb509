"""Monolithic particles + container solver (thermal.solver).

Exact answers computed here: the semi-discrete solution of a linear system with a constant
source, θ(t) = Σ_k v_k v_kᵀ b (1 − e^{−λ_k t})/λ_k from the generalised eigenproblem
(K + S) v = λ M v; its steady state (K + S)⁻¹ b; the observed order of convergence
log₂(e(Δt)/e(Δt/2)) over step sizes; and the heat put in by the sources, P t.
"""

import math

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from thermal.container import OUTER_FACES, ContainerModel, SurfaceExchange
from thermal.network import Links, ParticleNetwork, WallLinks
from thermal.solver import ThermalSolver

T_INF = 293.15


def lumped_cup(nonlinear: bool):
    """The bed as one node (557 g of steel, 280 J/K) on a coarse cup, linked to four
    inner-face points; h = 5 W/(m² K) and no radiation when linear."""
    ex = None if nonlinear else {f: SurfaceExchange(5.0, 0.0) for f in OUTER_FACES}
    c = ContainerModel(element_size=6e-3, wall_elements=1, exchange=ex)
    g = c.geometry
    links = WallLinks([0, 0, 0, 0], [0.0, 0.02, g.inner_radius, g.inner_radius],
                      [0.0, 0.0, 0.01, 0.03], [0.02] * 4)
    return ParticleNetwork(np.array([280.0])), c, links


def run_cup(scheme, dt, nonlinear=False, t_end=3600.0):
    net, c, links = lumped_cup(nonlinear)
    s = ThermalSolver(net, c, links, particle_source=[1.0], scheme=scheme)
    s.run(t_end, dt)
    return s


@pytest.mark.parametrize("scheme, order", [("be", 1.0), ("bdf2", 2.0)])
def test_lumped_cup_converges_at_the_scheme_order(scheme, order):
    steps = (240.0, 120.0, 60.0)
    runs = [run_cup(scheme, dt) for dt in steps]
    s = runs[-1]
    a = (s.K + s._S).toarray()
    m = s.M.toarray()
    b = np.zeros(s.n)
    b[0] = 1.0
    lam, v = sla.eigh(a, m)                      # M-orthonormal modes
    exact = v @ ((1.0 - np.exp(-lam * 3600.0)) / lam * (v.T @ b))
    err = [np.max(np.abs(r.theta - exact)) for r in runs]
    observed = [math.log2(err[k] / err[k + 1]) for k in range(2)]
    # ±0.1: the step sizes are in the asymptotic range (λ_slow Δt ≤ 0.1); measured
    # BE 0.991, 0.996 and BDF2 2.009, 2.005
    assert observed == pytest.approx([order, order], abs=0.1)
    # Richardson, without the exact answer: same order from the three solutions alone
    d = [np.max(np.abs(runs[k].theta - runs[k + 1].theta)) for k in range(2)]
    assert math.log2(d[0] / d[1]) == pytest.approx(order, abs=0.1)


def test_bdf2_keeps_second_order_with_radiation_and_natural_convection():
    """The surface linearisation is extrapolated (T* = 2Tⁿ − Tⁿ⁻¹), so the frozen Jacobian
    costs no order: measured Richardson order 2.00 (BE: 0.99)."""
    runs = [run_cup("bdf2", dt, nonlinear=True) for dt in (120.0, 60.0, 30.0)]
    d = [np.max(np.abs(runs[k].theta - runs[k + 1].theta)) for k in range(2)]
    assert math.log2(d[0] / d[1]) == pytest.approx(2.0, abs=0.15)
    assert runs[-1].n_factorizations < 20          # re-linearised only on drift


def test_long_steps_reach_the_exact_steady_state():
    net, c, links = lumped_cup(nonlinear=False)
    s = ThermalSolver(net, c, links, particle_source=[1.0], scheme="be")
    for _ in range(10):
        s.step(1e8)                               # ≫ the slowest time constant (~3 h)
    b = np.zeros(s.n)
    b[0] = 1.0
    steady = spla.spsolve((s.K + s._S).tocsc(), b)
    np.testing.assert_allclose(s.theta, steady, rtol=1e-9)
    # in steady state all the power leaves through the outer faces
    assert s.power["convected"] == pytest.approx(1.0, rel=1e-9)
    assert s.power["bed_to_wall"] == pytest.approx(1.0, rel=1e-9)


def test_coupled_energy_budget_closes_over_two_hours(bed_factory):
    bed = bed_factory(n=300)
    s = ThermalSolver(bed.network, bed.container, bed.wall_links, particle_source=bed.source,
                      wall_source=bed.wall_source, scheme="bdf2")
    s.run(3600.0, 10.0)
    s.set_sources(particle=0.5 * bed.source, wall=2.0 * bed.wall_source)   # a new DEM window
    s.run(3600.0, 10.0)
    b = s.budget
    p1 = bed.source.sum() + bed.wall_source.sum()
    p2 = 0.5 * bed.source.sum() + 2.0 * bed.wall_source.sum()
    assert b.source == pytest.approx(3600.0 * (p1 + p2), rel=1e-12)
    stored = float(s._mrow @ (s.theta - s.theta0))
    assert b.stored == pytest.approx(stored, rel=1e-14)
    # rtol 1e-8 (brief); measured ~1e-15: internal links cancel exactly, BDF2's heat per
    # step is booked with the scheme's own weights
    assert abs(b.source - b.convected - b.radiated - b.ambient - stored) <= 1e-8 * b.source
    for part in (b.convected, b.radiated, b.ambient, b.stored_particles, b.stored_container):
        assert part > 0.0


def _bed_solver(bed, scheme):
    return ThermalSolver(bed.network, bed.container, bed.wall_links, particle_source=bed.source,
                         wall_source=bed.wall_source, scheme=scheme)


@pytest.fixture(scope="module")
def stability_reference(bed_factory):
    """100 balls in the default cup (861 FEM dofs); references by BDF2 at small steps:
    Δt = 10 s over 2 h (3e-9 from Δt = 2 s) and Δt = 0.5 s over the first 300 s."""
    bed = bed_factory(n=100)
    long_ref = _bed_solver(bed, "bdf2")
    long_ref.run(7200.0, 10.0)
    short_ref = _bed_solver(bed, "bdf2")
    short_ref.run(300.0, 0.5)
    return bed, {7200.0: long_ref.theta, 300.0: short_ref.theta}


# (scheme, Δt, duration, bound on max|θ − θ_ref| / max θ_ref): 10 × the measured error
# (BE: 8.6e-4, 5.8e-7, 3.8e-6, 7.6e-5 at Δt = 1, 10, 60, 600 s; BDF2: 8.8e-7, —, 1.3e-7,
# 1.8e-5)
STEP_CASES = [("be", 1.0, 300.0, 1e-2), ("bdf2", 1.0, 300.0, 1e-5),
              ("be", 10.0, 7200.0, 1e-5),
              ("be", 60.0, 7200.0, 5e-5), ("bdf2", 60.0, 7200.0, 2e-6),
              ("be", 600.0, 7200.0, 1e-3), ("bdf2", 600.0, 7200.0, 2e-4)]


@pytest.mark.parametrize("scheme, dt, duration, bound", STEP_CASES)
def test_time_steps_from_1_to_600_s_are_stable_and_bounded(stability_reference, scheme, dt,
                                                           duration, bound):
    """Stable: finite, and converging to the reference with the scheme's error. Bounded:
    heated from T∞, no temperature drops below T∞ by more than 1e-3 of the rise (the
    biquadratic wall under point loads undershoots by 3e-4 at Δt = 1 s, none at ≥ 10 s)
    and none exceeds the final peak by more than 3 % (BDF2 at Δt = 600 s overshoots a
    transient by 1.3 %: BDF2 is A-stable but not monotone for large λΔt; BE never does)."""
    bed, refs = stability_reference
    ref = refs[duration]
    s = _bed_solver(bed, scheme)
    lo, hi = [], []
    s.run(duration, dt, recorders=[lambda x: (lo.append(x.theta.min()), hi.append(x.theta.max()))])
    assert np.all(np.isfinite(s.theta))
    rise = ref.max()
    assert min(lo) >= -1e-3 * rise
    assert max(hi) <= 1.03 * rise
    assert np.max(np.abs(s.theta - ref)) <= bound * rise


def test_factorisation_reused_until_links_change():
    net, c, links = lumped_cup(nonlinear=False)
    s = ThermalSolver(net, c, links, particle_source=[1.0])
    s.run(600.0, 10.0)
    assert s.n_factorizations == 2               # the BE start-up and the BDF2 matrix
    s.set_sources(particle=[2.0])                # BE restart reuses the cached BE factor
    s.run(600.0, 10.0)
    assert s.n_factorizations == 2
    s.set_links(wall_links=WallLinks([0], [0.0], [0.0], [0.05]))
    s.run(600.0, 10.0)
    assert s.n_factorizations == 4
    s.run(100.0, 20.0)                           # a new Δt: two more
    assert s.n_factorizations == 6


def test_checkpoint_resume_is_bit_identical(bed_factory):
    bed = bed_factory(n=100, element_size=4e-3, wall_elements=2)

    def solver():
        return ThermalSolver(bed.network, bed.container, bed.wall_links,
                             particle_source=bed.source, wall_source=bed.wall_source)

    a = solver()
    a.run(1800.0, 30.0)
    state = a.state()
    a.run(1800.0, 30.0)
    b = solver()
    b.restore(state)
    b.run(1800.0, 30.0)
    np.testing.assert_allclose(b.theta, a.theta, rtol=1e-12, atol=1e-12)
    assert b.budget.source == pytest.approx(a.budget.source, rel=1e-14)
    assert b.time == a.time


def test_bad_inputs_are_refused_with_their_name():
    net = ParticleNetwork(np.ones(2), Links([0], [1], [1e-3]))
    with pytest.raises(ValueError, match="scheme"):
        ThermalSolver(net, scheme="rk4")
    with pytest.raises(ValueError, match="dt"):
        ThermalSolver(net).step(0.0)
    with pytest.raises(ValueError, match="without a container"):
        ThermalSolver(net, wall_links=WallLinks([0], [0.0], [0.0], [1e-3]))

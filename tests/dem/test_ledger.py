"""Energy ledger and bookkeeping of whole runs (PHYSICS §3).

Closure over a window [a, b] from the two end samples:
    residual = ΔW_in − ΔE_kin(trans + rot) − ΔE_pot − ΔE_el − ΔΣD − ΔX,
with ΔΣD the sum of the eight dissipation columns and ΔX the energy the tangential springs
absorb through the change of their stiffness with the overlap (ledger columns 9, 10). PHYSICS §3: a healthy run has
|residual| / ΔW_in ≤ 1e-3, and every mechanism accumulates non-negative work.
"""

import functools
import math

import numpy as np
import pytest

from dem.model import Container, Drive, Elastic, Friction, build_model, rayleigh_time
from dem.simulation import Simulation

STEEL = Elastic(density=7800.0, youngs_modulus=2.06e11, poisson_ratio=0.3)
PMMA = Elastic(density=1190.0, youngs_modulus=1.204e9, poisson_ratio=0.37)
R = 1.0e-3
G = 9.79
MASS = STEEL.density * 4.0 / 3.0 * math.pi * R**3
SMALL = Container(inner_radius=6.0e-3, inner_height=12.0e-3, lid=True)
PAPER_FRICTION = Friction(restitution=0.92, sliding_friction=0.3, rolling_friction=0.01)


def lattice(count: int, container: Container, gap: float = 0.1e-3) -> np.ndarray:
    """Square layers (spacing 2R + gap) stacked in each other's hollows, bottom first.

    Neighbouring layers are shifted by half a cell in x and y and sit 2R + gap/2 apart along
    the diagonal, so the bed falls only a fraction of the gap and does not collapse.
    """
    s = 2.0 * R + gap
    dz = math.sqrt((2.0 * R + 0.5 * gap) ** 2 - 0.5 * s * s)
    rmax = container.inner_radius - R - 0.5 * gap
    grid = np.arange(-container.inner_radius, container.inner_radius + s, s)
    pts, z, layer = [], R + 0.5 * gap, 0
    while len(pts) < count:
        assert z < container.inner_height - R, "container too small for the lattice"
        off = 0.5 * s * (layer % 2)
        for x in grid + off:
            for y in grid + off:
                if math.hypot(x, y) <= rmax:
                    pts.append((x, y, z))
        z += dz
        layer += 1
    return np.array(pts[:count])


def total_energy(s: dict) -> float:
    """Stored energies plus everything dissipated so far, plus the spring-stiffness exchange."""
    return (s.kinetic_translational + s.kinetic_rotational + s.potential + s.elastic
            + float(np.sum(s.ledger[:8])) + float(np.sum(s.ledger[9:11])))


def closure(a: dict, b: dict) -> tuple[float, float]:
    """(ΔW_in, residual) between two samples."""
    d_in = float(b.ledger[8] - a.ledger[8])
    return d_in, d_in - (total_energy(b) - total_energy(a))


# ---------------------------------------------------------------- vibrated bed
BED_N = 80
BED_SCALE = 0.01  # contacts softened 100x: dt = 0.1 t_R is 10x the paper's
BED_FREQ, BED_GAMMA = 100.0, 3.0


def vibrated_bed(threads: int = 1):
    omega = 2.0 * math.pi * BED_FREQ
    drive = Drive(frequency=BED_FREQ, amplitude=BED_GAMMA * G / omega**2)
    dt = 0.1 * rayleigh_time(R, STEEL, BED_SCALE)
    model = build_model(np.full(BED_N, R), STEEL, PMMA, PAPER_FRICTION, PAPER_FRICTION, SMALL,
                        drive, dt, gravity=G, stiffness_scale=BED_SCALE, threads=threads)
    x = lattice(BED_N, SMALL)
    rng = np.random.default_rng(7)
    v = rng.normal(0.0, 0.02, x.shape)  # break the lattice's symmetry
    return Simulation(model, x, v, np.zeros_like(x))


def steps_per_period(sim) -> int:
    return int(round(1.0 / (BED_FREQ * sim.dt)))


@functools.lru_cache(maxsize=None)
def vibrated_window() -> tuple[dict, dict]:
    """Samples at the ends of a 2-period window after a 1-period transient."""
    sim = vibrated_bed()
    n = steps_per_period(sim)
    sim.run(n - 1)
    sim.step(record=True)
    a = sim.sample()
    sim.run(2 * n - 1)
    sim.step(record=True)
    return a, sim.sample()


def test_vibrated_bed_ledger_closes():
    a, b = vibrated_window()
    d_in, residual = closure(a, b)
    print(f"vibrated bed: ΔW_in {d_in:.4e} J over {b.time - a.time:.4f} s, residual "
          f"{residual:+.3e} J, ratio {residual / d_in:+.2e}; ΔD by column "
          f"{np.array2string(b.ledger[:8] - a.ledger[:8], precision=3)}; "
          f"pp/pw contacts {b.pp_contacts}/{b.pw_contacts}")
    assert d_in > 0.0, "a driven bed takes energy in over two periods"
    # PHYSICS §3 healthy-run bound
    assert abs(residual) <= 1e-3 * d_in


def test_vibrated_bed_dissipation_is_non_negative_by_mechanism():
    _, b = vibrated_window()
    total = b.ledger[:8]
    print(f"vibrated bed cumulative ledger {total}")
    # every mechanism books non-negative work in total (PHYSICS §3). Per-particle rows are
    # the work on each body, which depends on the frame; the heat model's per-body split
    # of each contact's dissipation is booked separately.
    assert (total >= 0.0).all()


def test_run_is_deterministic():
    """Same inputs, same bits: positions, velocities, spins and the per-particle ledger."""
    out = []
    for _ in range(2):
        sim = vibrated_bed()
        sim.run(steps_per_period(sim) // 2)
        sim.step(record=True)
        out.append((sim.sample(), sim.rebuilds))
    (s1, r1), (s2, r2) = out
    assert s1.ledger[0] > 0 and s1.ledger[4] > 0 and r1 > 1, \
        "the check needs particle and wall contacts and list rebuilds"
    assert r1 == r2
    for key in ("x", "v", "w", "ledger_particle", "wall_force_on_particles"):
        assert np.array_equal(getattr(s1, key), getattr(s2, key)), key


def test_two_threads_give_identical_bits():
    """Ranges of >= 2048 pairs / particles are split over threads; each pair writes its own
    slot, so the split must not change a bit (2100 particles, both kernels split)."""
    container = Container(inner_radius=0.036, inner_height=0.0375, lid=True)
    s = 2.02e-3  # simple cubic: each particle within the skin of its 6 neighbours
    axis = np.arange(-container.inner_radius + R, container.inner_radius - R, s)
    X, Y, Z = np.meshgrid(axis, axis, np.arange(R + 1e-5, container.inner_height - R, s),
                          indexing="ij")
    x = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    x = x[np.hypot(x[:, 0], x[:, 1]) < container.inner_radius - R - 1e-5][:2100]
    rng = np.random.default_rng(3)
    v, w = rng.normal(0.0, 0.2, x.shape), rng.normal(0.0, 50.0, x.shape)
    omega = 2 * math.pi * 100.0
    drive = Drive(100.0, 3.0 * G / omega**2)
    out = []
    for threads in (1, 2):
        model = build_model(np.full(len(x), R), STEEL, PMMA, PAPER_FRICTION, PAPER_FRICTION,
                            container, drive, 0.1 * rayleigh_time(R, STEEL, 0.01), gravity=G,
                            stiffness_scale=0.01, threads=threads)
        sim = Simulation(model, x, v, w)
        sim.run(1000)
        sim.step(record=True)
        out.append((sim.sample(), sim.npairs))
    (s1, p1), (s2, p2) = out
    assert len(x) >= 2048 and p1 >= 2048 and s1.pp_contacts > 0
    for key in ("x", "v", "w", "ledger_particle", "wall_force_on_particles"):
        assert np.array_equal(getattr(s1, key), getattr(s2, key)), key


# ---------------------------------------------------------------- settled bed
def test_settled_bed_weighs_its_weight():
    """At rest the walls carry the bed: mean Σ_walls bed_force_z = −N m g (the bed pushes the
    container down; bed_force is the force on the container)."""
    n = 40
    scale = 1e-4  # soft contacts settle in fewer steps; statics do not depend on stiffness
    dt = 0.1 * rayleigh_time(R, STEEL, scale)
    fr = Friction(restitution=0.3, sliding_friction=0.3, rolling_friction=0.01)
    model = build_model(np.full(n, R), STEEL, PMMA, fr, fr, SMALL, Drive(0.0, 0.0), dt,
                        gravity=G, stiffness_scale=scale)
    sim = Simulation(model, lattice(n, SMALL))
    sim.run(int(0.15 / dt))  # 150 ms: the bed falls < 0.1 mm, rearranges and comes to rest
    forces, by_wall = [], []

    def keep(s):
        forces.append(s.bed_force[2])
        by_wall.append(s.bed_force_by_wall[:, 2])

    sim.run(int(5e-3 / dt), record_every=10, on_sample=keep)
    weight = n * MASS * G
    mean = float(np.mean(forces))
    by_wall = np.mean(by_wall, axis=0)
    print(f"settled bed: mean bed force z / (N m g) = {mean / weight:+.6f}; by wall "
          f"(bottom, side, lid) {by_wall / weight}")
    assert np.sum(by_wall) == pytest.approx(mean, rel=1e-12)
    # rtol=1e-3 (PHYSICS-level bound from the brief): Newton's third law is exact; what is
    # left is the centre-of-mass acceleration of a bed not quite at rest, averaged over 5 ms
    # (after 150 ms the kinetic energy is ~1e-14 N m g d and the mismatch ~1e-9)
    assert mean == pytest.approx(-weight, rel=1e-3)


# ---------------------------------------------------------------- sliding block
@pytest.mark.parametrize("dt", [1.0e-6, 1.0e-7])
def test_sliding_dissipation_equals_friction_work(dt):
    """A sphere sliding on the bottom (resting overlap, no spin) for 2 ms: the energy lost is
    μ_s m g × slip distance (the sliding friction's work); the ledger must book that, no more
    (PHYSICS §3: D_slip = |F_cap| |slip increment|)."""
    mu = 0.3
    e_star = 1.0 / ((1 - STEEL.poisson_ratio**2) / STEEL.youngs_modulus
                    + (1 - PMMA.poisson_ratio**2) / PMMA.youngs_modulus)
    delta = (3.0 * MASS * G / (4.0 * e_star * math.sqrt(R))) ** (2.0 / 3.0)
    fr = Friction(restitution=0.5, sliding_friction=mu, rolling_friction=0.0)
    model = build_model([R], STEEL, PMMA, fr, fr, SMALL, Drive(0.0, 0.0), dt, gravity=G)
    sim = Simulation(model, [[0.0, 0.0, R - delta]], [[0.1, 0.0, 0.0]], [[0.0, 0.0, 0.0]])
    sim.step(record=True)
    a = sim.sample()
    sim.run(int(2e-3 / dt) - 1)
    sim.step(record=True)
    b = sim.sample()
    mech = lambda s: (s.kinetic_translational + s.kinetic_rotational + s.potential
                      + s.elastic)
    lost = mech(a) - mech(b)
    # slip distance = ∫ (v_x − R ω_y) dt; both change linearly while sliding (constant force)
    T = b.time - a.time
    slip = (0.5 * (a.v[0, 0] + b.v[0, 0]) - R * 0.5 * (a.w[0, 1] + b.w[0, 1])) * T
    work = mu * MASS * G * slip
    booked = float(np.sum(b.ledger[:8] - a.ledger[:8]))
    print(f"sliding dt={dt:g}: energy lost {lost:.5e} J, μ m g·slip {work:.5e} J, booked "
          f"{booked:.5e} J (booked/lost {booked / lost:.4f})")
    assert b.pw_contacts == 1 and b.v[0, 0] - R * b.w[0, 1] > 0, "still sliding"
    # rtol=1e-3: the friction force is constant (μ m g), so the mechanics is exact to rounding
    assert lost == pytest.approx(work, rel=1e-3)
    # rtol=1e-3: PHYSICS §3 closure bound
    assert booked == pytest.approx(lost, rel=1e-3)

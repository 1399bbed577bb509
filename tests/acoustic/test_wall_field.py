"""k-Wave velocity source on a voxelised rigid body (acoustic.wall_field) against analytic radiation.

Grids are 40³-44³ with 1 mm cells, a pulse peaking at 30 kHz; the bands compared run to 30 kHz,
11 points per wavelength or more, where the body's staircase is resolved (the module doc gives
the measured loss on coarser grids). The analytic answers are taken for the body the grid holds:
the sphere of the voxel body's volume, the disc of the voxel piston's area.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import j1

from acoustic import field as F
from acoustic import wall_field as W

DX = 1e-3
CFL = 0.5
EDGES = np.array([5e3, 10e3, 20e3, 30e3])


def _pulse(dt, f_peak=30e3, amp=1e-3):
    """Derivative of a Gaussian (zero mean: the wall comes back), sampled at (n + ½)dt."""
    tau = 2 / (2 * np.pi * f_peak)
    t0 = 4 * tau
    t = (np.arange(int(2 * t0 / dt) + 1) + 0.5) * dt
    return amp * (-(t - t0) / tau) * np.exp(-(((t - t0) / tau) ** 2))


def _grid(n, v):
    dt = CFL * DX / F.AIR.c
    probe = F.FieldGrid(n=n, dx=DX, dt=dt, nt=1)
    reach = 2 * np.sqrt(3) * (probe.surface_hi - probe.center) * DX  # out of the box, corner to corner
    return F.FieldGrid(n=n, dx=DX, dt=dt, nt=v.size + int(reach / (F.AIR.c * dt)) + 20)


def _bands(res, v, resistance):
    """(field, analytic) energy per band of EDGES: ∫ R(f) |V(f)|² on the field's own bins."""
    freq, _, bins = res.cross_spectrum()
    nfft = 2 * (freq.size - 1)
    V = np.fft.rfft(v, nfft) * res.grid.dt
    weight = np.full(freq.size, 2.0)
    weight[0] = weight[-1] = 1.0
    analytic = weight * np.abs(V) ** 2 * freq[1] * resistance(freq)
    return F.bins_to_bands(freq, bins, EDGES)[1:-1], F.bins_to_bands(freq, analytic, EDGES)[1:-1]


def _cells(g):
    return [g.coords(i) for i in np.indices((g.n,) * 3)]


def test_breathing_sphere_radiates_like_the_rigid_sphere():
    """W = ½ ρc 4πa² |v|² (ka)²/(1 + (ka)²) for a rigid sphere breathing at amplitude v, here per
    band for a pulse, ka = 0.55 to 3.3 (a = 6 cells)."""
    v = _pulse(CFL * DX / F.AIR.c)
    g = _grid(44, v)
    x, y, z = _cells(g)
    solid = np.sqrt(x**2 + y**2 + z**2) <= 6 * DX
    nodes = W.body_nodes(g, solid)
    normal = nodes.position / np.linalg.norm(nodes.position, axis=1)[:, None]
    res = W.run_body_field(g, solid, nodes, W.node_signals(nodes, normal, np.tile(v, (nodes.count, 1))))
    a = (3 * solid.sum() / (4 * np.pi)) ** (1 / 3) * DX
    rc = F.AIR.rho * F.AIR.c

    def rigid(f):
        ka = 2 * np.pi * f * a / F.AIR.c
        return rc * 4 * np.pi * a**2 * ka**2 / (1 + ka**2)

    field, analytic = _bands(res, v, rigid)
    # measured 1.009, 1.005, 1.002: the 3 % of the brief
    np.testing.assert_allclose(field / analytic, 1.0, rtol=0.03)
    # the test can tell an opaque body from a transparent one: a monopole shell in free air (its
    # inside air) radiates j0(ka)² (1 + (ka)²) times the rigid sphere, 0.45 to 0.98 in the top band
    ka = 2 * np.pi * np.linspace(20e3, 30e3, 11) * a / F.AIR.c
    shell = np.mean(np.sinc(ka / np.pi) ** 2 * (1 + ka**2))
    assert abs(field[-1] / analytic[-1] - shell) > 0.1


def test_baffled_piston_radiates_morse_power():
    """A circular piston of radius a in a rigid baffle: R = ρc πa² [1 − J₁(2ka)/(ka)] (Morse), per
    band, ka = 0.46 to 2.8 (a = 5 cells); the baffle is a solid slab across the grid."""
    v = _pulse(CFL * DX / F.AIR.c)
    g = _grid(40, v)
    x, y, _ = _cells(g)
    solid = np.zeros((g.n,) * 3, dtype=bool)
    solid[:, :, : g.surface_lo + 2] = True  # the recording box's lower face lies in the baffle
    nodes = W.body_nodes(g, solid)
    r2 = nodes.position[:, 0] ** 2 + nodes.position[:, 1] ** 2
    piston = (nodes.axis == 2) & (r2 <= (5 * DX) ** 2)
    normal = np.tile([0.0, 0.0, 1.0], (nodes.count, 1))
    u = W.node_signals(nodes, normal, np.outer(piston.astype(float), v))
    res = W.baffled_energy(W.run_body_field(g, solid, nodes, u))
    a = np.sqrt((piston & nodes.surface).sum() / np.pi) * DX

    def morse(f):
        ka = np.maximum(2 * np.pi * f * a / F.AIR.c, 1e-12)
        return F.AIR.rho * F.AIR.c * np.pi * a**2 * (1 - j1(2 * ka) / ka)

    field, analytic = _bands(res, v, morse)
    # measured 1.011, 1.005, 0.999: the 5 % of the brief
    np.testing.assert_allclose(field / analytic, 1.0, rtol=0.05)


def test_body_checks_its_inputs():
    g = F.FieldGrid(n=24, dx=DX, dt=CFL * DX / F.AIR.c, nt=2, pml_size=4)
    with pytest.raises(ValueError, match="shape"):
        W.body_nodes(g, np.zeros((8, 8, 8), bool))
    solid = np.zeros((24,) * 3, bool)
    solid[10:14, 10:14, 10:14] = True
    nodes = W.body_nodes(g, solid)
    with pytest.raises(ValueError, match="rows"):
        W.run_body_field(g, solid, nodes, np.zeros((nodes.count + 1, 2)))


def test_cup_body_and_its_nearest_outer_points():
    """The voxel cup holds the solid cylinder's volume, and each point maps to the nearest of the
    bottom's underside, the side and the lid's top, with that face's outward normal."""
    from acoustic.cup_field import cup_body, cup_grid, nearest_outer_point
    from acoustic.cup_modes import Cup

    cup = Cup(0.036, 0.0375, 0.005, lid=True)
    g = cup_grid(cup, 2.5e-3, 1e-6, 1)
    solid = cup_body(g, cup)
    volume = np.pi * cup.outer_radius**2 * (cup.inner_height + 2 * cup.wall_thickness)
    assert solid.sum() * g.dx**3 == pytest.approx(volume, rel=0.03)  # staircase of 2.5 mm cells
    pts = np.array([[0.0, 0.0, 0.040],     # under the lid's top (z = 42.5 mm)
                    [0.0, 0.0, -0.004],    # above the bottom's underside (z = -5 mm)
                    [0.0, 0.039, 0.020],   # inside the side (r = 41 mm)
                    [0.050, 0.0, 0.020],   # outside the side: onto it
                    [0.0, 0.0, 0.060]])    # above the lid: onto it
    at, normal = nearest_outer_point(cup, pts)
    np.testing.assert_allclose(at.z, [0.0425, -0.005, 0.020, 0.020, 0.0425], atol=1e-12)
    np.testing.assert_allclose(at.r, [0.0, 0.0, 0.041, 0.041, 0.0], atol=1e-12)
    np.testing.assert_allclose(normal, [[0, 0, 1], [0, 0, -1], [0, 1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-12)
    with pytest.raises(ValueError, match="container.lid"):
        cup_body(g, Cup(0.036, 0.0375, 0.005, lid=False))

"""The cup's modes (acoustic.cup_modes, acoustic.axisym_elastic, acoustic.cup_modes_3d) against
thin-plate, thin-ring and thin-shell answers, a 3D solve of the same cup, and the cache's contract.

Material: the project's PMMA (coupling/case/materials.py: E = 1.204 GPa, ν = 0.37, ρ = 1190)."""

import math
import os
import time

import numpy as np
import pytest

from acoustic.axisym_elastic import (Solid, axis_constraints, constraint_map, harmonic_parts,
                                     harmonic_matrices, mass_matrix, modes_below, section_basis,
                                     section_mesh)
from acoustic.cup_modes import Cup, cup_modes, section_divisions, solve_cup_modes
from acoustic.cup_modes_3d import cup_frequencies_3d

PMMA = Solid(youngs_modulus=1.204e9, poisson_ratio=0.37, density=1190.0)
E, NU, RHO = PMMA.youngs_modulus, PMMA.poisson_ratio, PMMA.density


def _harmonic_modes(basis, n, f_max, fixed=np.empty(0, int)):
    K, M = harmonic_matrices(basis, PMMA, n)
    axis_fixed, slaves = axis_constraints(basis, n)
    T = constraint_map(basis.N, np.concatenate([axis_fixed, fixed]), slaves)
    f, x = modes_below(K, M, T, f_max, first=6)
    return f[f < f_max], x[:, f < f_max], M


def _component_shares(basis, M, x):
    shares = []
    for idx in basis.split_indices():
        y = np.zeros_like(x)
        y[idx] = x[idx]
        shares.append(np.einsum("ij,ij->j", y, M @ y))
    return np.array(shares) / np.sum(shares, axis=0)


def test_clamped_disc_matches_leissa():
    """A disc alone (the same axisymmetric solver, section r ≤ a, 0 ≤ z ≤ h, every node of the
    rim r = a fixed) against the Kirchhoff clamped plate (Leissa, NASA SP-160, Table 2.1):
    ω = λ²/a² √(D/(ρh)). a/h = 50 keeps the shear and rotary inertia the 3D solid includes below
    0.3 % (measured: a 50 × 2 mesh gives 10.225, 21.256, 34.824, 39.699, 50.876); the 25 × 1
    quadratic mesh used here is within 0.3 % of those."""
    a, h = 0.05, 0.001
    basis = section_basis(section_mesh(np.linspace(0, a, 26), np.linspace(0, h, 2),
                                       lambda r, z: r >= 0))
    D = E * h**3 / (12 * (1 - NU**2))
    unit = math.sqrt(D / (RHO * h)) / a**2 / (2 * math.pi)        # Hz per λ²
    rim = np.flatnonzero(np.isclose(basis.doflocs[0], a))
    found = sorted((f / unit, n) for n in range(4)
                   for f in _harmonic_modes(basis, n, 60 * unit, rim)[0])
    leissa = [(10.2158, 0), (21.260, 1), (34.877, 2), (39.771, 0), (51.04, 3)]
    assert [n for _, n in found[:5]] == [n for _, n in leissa]
    np.testing.assert_allclose([l for l, _ in found[:5]], [l for l, _ in leissa], rtol=0.01)


def _ring_section(Rm, t, b):
    return section_basis(section_mesh(np.linspace(Rm - t / 2, Rm + t / 2, 3),
                                      np.linspace(0, b, 3), lambda r, z: r > 0))


def test_free_thin_ring_breathing_and_n2():
    """A free thin ring (square section t = b = 1 mm, mean radius 50 mm): breathing at
    √(E/ρ)/(2π R) (free faces: the hoop stress is uniaxial) and the in-plane inextensional n = 2
    mode ω = n(n² − 1)/√(n² + 1) √(EI/(m R⁴)), I = b t³/12, m = ρ b t, within 2 %; the thin-ring
    corrections are of order (t/R)² = 4e-4."""
    Rm, t, b = 0.05, 0.001, 0.001
    basis = _ring_section(Rm, t, b)
    ring = math.sqrt(E / RHO) / (2 * math.pi * Rm)
    f, x, M = _harmonic_modes(basis, 0, 1.5 * ring)
    radial = _component_shares(basis, M, x)[0] > 0.9
    assert radial.sum() == 1
    assert f[radial][0] == pytest.approx(ring, rel=0.02)
    n = 2
    inextensional = n * (n**2 - 1) / math.sqrt(n**2 + 1) * math.sqrt(
        E * b * t**3 / 12 / (RHO * b * t * Rm**4)) / (2 * math.pi)
    f, x, M = _harmonic_modes(basis, n, 3 * inextensional)
    in_plane = _component_shares(basis, M, x)[2] < 0.1
    assert f[in_plane][0] == pytest.approx(inextensional, rel=0.02)


def test_long_free_shell_breathing_and_n2():
    """An infinitely long free shell (mean radius 50 mm, t = 1 mm), as a slice whose faces slide
    (u_z = 0 on z = 0 and z = L: the z-independent modes of the infinite shell are then exact):
    the Donnell/Flügge breathing mode at the ring frequency c_L/(2π R), c_L = √(E/(ρ(1 − ν²))),
    and the n = 2 inextensional mode ω = n(n² − 1)/√(n² + 1) √(D/(ρ t R⁴)),
    D = E t³/(12(1 − ν²)), within 2 %."""
    Rm, t = 0.05, 0.001
    basis = _ring_section(Rm, t, t)
    ends = basis.split_indices()[2][np.isclose(basis.doflocs[1, basis.split_indices()[2]], 0)
                                    | np.isclose(basis.doflocs[1, basis.split_indices()[2]], t)]
    c_L = math.sqrt(E / (RHO * (1 - NU**2)))
    ring = c_L / (2 * math.pi * Rm)
    f, x, M = _harmonic_modes(basis, 0, 1.5 * ring, ends)
    radial = _component_shares(basis, M, x)[0] > 0.9
    assert radial.sum() == 1
    assert f[radial][0] == pytest.approx(ring, rel=0.02)
    n = 2
    D = E * t**3 / (12 * (1 - NU**2))
    inextensional = n * (n**2 - 1) / math.sqrt(n**2 + 1) * math.sqrt(
        D / (RHO * t * Rm**4)) / (2 * math.pi)
    f, _, _ = _harmonic_modes(basis, n, 3 * inextensional, ends)
    assert f[0] == pytest.approx(inextensional, rel=0.02)


def _lamb_a0(k, t):
    """The exact Rayleigh–Lamb antisymmetric (flexural, A0) frequency (Hz) of a free plate of
    thickness t at wavenumber k, below the shear speed (both partial waves evanescent):
    (k² + Q²)² tanh(P t/2) = 4 k² P Q tanh(Q t/2), P² = k² − ω²/c_L², Q² = k² − ω²/c_T²."""
    lam, mu = PMMA.lame
    cl, ct = math.sqrt((lam + 2 * mu) / RHO), math.sqrt(mu / RHO)

    def F(w):
        P, Q = math.sqrt(k * k - (w / cl) ** 2), math.sqrt(k * k - (w / ct) ** 2)
        return (k * k + Q * Q) ** 2 * math.tanh(P * t / 2) - 4 * k * k * P * Q * math.tanh(Q * t / 2)

    from scipy.optimize import brentq
    w = np.linspace(1e-3, 1 - 1e-6, 2000) * k * ct
    v = np.array([F(x) for x in w])
    i = np.flatnonzero(np.sign(v[:-1]) != np.sign(v[1:]))[0]
    return brentq(F, w[i], w[i + 1], xtol=1e-12) / (2 * math.pi)


def test_flexural_wave_at_50_khz_in_the_papers_wall_matches_rayleigh_lamb():
    """Above 20 kHz the 5 mm PMMA wall is thick for its bending waves (kt ≈ 3 at 50 kHz), so the
    answer is exact elasticity, not thin-plate theory: a ring of the paper's wall (t = 5 mm, mean
    radius 200 mm) in plane strain (u_z = 0), harmonic n = 130, on the section mesh the mode solve
    picks for modes to 50 kHz (t/3), has its lowest mode within 0.5 % of the Rayleigh–Lamb A0
    frequency at k = n/R (measured: +0.17 %; t/2 is +0.8 % at n = 140, t/6 +0.01 %; R = 400 mm at
    n = 180, the same k, moves it by 0.01 %, so the ring's curvature is negligible here).
    Kirchhoff's plate would put this wave at 105 kHz."""
    t, Rm, n = 5e-3, 0.2, 130
    m = section_divisions(PMMA, t, 50e3)
    assert m == 3
    basis = section_basis(section_mesh(np.linspace(Rm - t / 2, Rm + t / 2, m + 1),
                                       np.linspace(0, t / m, 2), lambda r, z: r > 0))
    f, _, _ = _harmonic_modes(basis, n, 60e3, basis.split_indices()[2])
    exact = _lamb_a0(n / Rm, t)
    assert 45e3 < exact < 55e3
    assert f[0] == pytest.approx(exact, rel=0.005)
    kirchhoff = math.sqrt(E * t**2 / (12 * RHO * (1 - NU**2))) * (n / Rm) ** 2 / (2 * math.pi)
    assert kirchhoff > 2 * exact


def test_section_mesh_refines_with_the_mode_limit():
    """t/2 while 4 elements span the Kirchhoff bending half wavelength π/k at the limit
    (k⁴ = 12 ω²/(c_L² t²)), finer above: the paper's wall takes t/2 to 24.5 kHz and t/3 at 50 kHz;
    the default mesh of a solve is that edge."""
    t = 5e-3
    c_l = math.sqrt(E / (RHO * (1 - NU**2)))
    half = lambda f: math.pi / (12 * (2 * math.pi * f) ** 2 / (c_l * t) ** 2) ** 0.25
    for f in (5e3, 20e3, 24e3, 30e3, 50e3, 90e3):
        m = section_divisions(PMMA, t, f)
        assert half(f) / (t / m) >= 4 and (m == 2 or half(f) / (t / (m - 1)) < 4)
    assert [section_divisions(PMMA, t, f) for f in (20e3, 24e3, 25e3, 50e3)] == [2, 2, 3, 3]
    small = solve_cup_modes(SMALL, PMMA, "clamped", 1e3)
    assert small.mesh_size == SMALL.wall_thickness / 2


SMALL = Cup(inner_radius=0.008, inner_height=0.008, wall_thickness=0.004, lid=True)


def test_clamped_cup_has_no_zero_mode_and_free_cup_six():
    """Bolted to the table the cup has no rigid mode; free it has exactly six (two at n = 0,
    two pairs at n = 1), excluded, and its first elastic mode is well above them."""
    f_scale = math.sqrt(E / RHO) / (2 * math.pi * SMALL.outer_radius)
    clamped = solve_cup_modes(SMALL, PMMA, "clamped", f_max=40e3, mesh_size=0.002)
    assert clamped.rigid_modes == 0
    assert clamped.frequency[0] > 0.05 * f_scale
    free = solve_cup_modes(SMALL, PMMA, "free", f_max=40e3, mesh_size=0.002)
    assert free.rigid_modes == 6
    assert free.frequency[0] > 0.05 * f_scale
    assert np.all(np.diff(free.frequency) >= 0)


def test_modes_have_unit_modal_mass_and_vanish_on_the_clamped_face():
    """∫ρ|φ|² dV over the 3D cup, by a midpoint rule on (r, θ, z) through shapes_at, is 1 for the
    first modes (cos and sin orientations, n = 0 and n ≥ 1); φ = 0 on the clamped face; the two
    orientations of a pair are orthogonal."""
    modes = solve_cup_modes(SMALL, PMMA, "clamped", f_max=25e3, mesh_size=0.002)
    R, H, t, Ro = SMALL.inner_radius, SMALL.inner_height, SMALL.wall_thickness, SMALL.outer_radius
    nr, nz, nth = 60, 40, 48
    theta = (np.arange(nth) + 0.5) * 2 * np.pi / nth
    pieces = [(0, Ro, -t, 0), (R, Ro, 0, H), (0, Ro, H, H + t)]
    gram = 0
    for r0, r1, z0, z1 in pieces:
        r = r0 + (np.arange(nr) + 0.5) * (r1 - r0) / nr
        z = z0 + (np.arange(nz) + 0.5) * (z1 - z0) / nz
        rr, zz, tt = np.meshgrid(r, z, theta, indexing="ij")
        u = modes.shapes_at(rr.ravel(), tt.ravel(), zz.ravel())
        w = RHO * rr.ravel() * (r1 - r0) / nr * (z1 - z0) / nz * 2 * np.pi / nth
        gram = gram + np.einsum("ikp,jkp,p->ij", u, u, w)
    k = min(8, modes.frequency.size)
    np.testing.assert_allclose(np.diag(gram)[:k], 1.0, rtol=5e-3)
    off = gram[:k, :k] - np.diag(np.diag(gram[:k, :k]))
    assert np.abs(off).max() < 5e-3
    face = modes.shapes_at(np.linspace(0, Ro, 7), np.linspace(0, 3, 7), np.full(7, -t))
    assert np.abs(face).max() < 1e-12


def test_3d_solve_agrees_with_axisymmetric_modes():
    """The 3D quadratic-tetrahedron solve of the small cup (lid on, bottom clamped; h = 2 mm, two
    elements through the wall, 18 750 dofs) against the axisymmetric solve (t/4 mesh): every mode
    below 16 kHz (five distinct modes, n ≥ 1 pairs counted twice: n = 1, 0, 0, 2, 1), the same
    count, each 3D frequency above the axisymmetric one (a conforming 3D mesh is stiffer) and
    within 1.5 %. Measured: +0.65, +0.11, +1.18, +0.55, +0.39 %; the 1.18 % one is the lid's
    umbrella mode (n = 0), resolved by the 3D mesh's plan spacing; it falls to 0.95 % with a
    third layer through the discs (24 066 dofs), which takes longer than this test's budget."""
    axisym = solve_cup_modes(SMALL, PMMA, "clamped", f_max=16e3, mesh_size=0.001)
    f3, rigid, ndofs = cup_frequencies_3d(SMALL, PMMA, "clamped", f_max=16e3, mesh_size=0.002)
    assert rigid == 0
    assert f3.size == axisym.frequency.size == 8
    assert np.all(f3 > axisym.frequency * (1 - 1e-3))
    np.testing.assert_allclose(f3, axisym.frequency, rtol=0.015)
    # the pairs are pairs in 3D too: the mesh does not split them by more than 1e-4
    pairs = axisym.harmonic > 0
    split = np.abs(f3[1:] - f3[:-1]) / f3[1:]
    assert np.sum(split < 1e-4) == pairs.sum() // 2


def test_cache_reads_the_second_call_and_recomputes_a_bad_file(tmp_path):
    """A second call is read from disk (no solve) and equal to the first; a corrupted file, and
    one holding a pickled object that would run code when unpickled, are recomputed, never
    executed, and replaced by a good file."""
    cup = Cup(0.008, 0.008, 0.004, lid=False)
    first = cup_modes(cup, PMMA, "free", f_max=30e3, mesh_size=0.004, cache_dir=tmp_path)
    assert not first.from_cache
    files = list(tmp_path.glob("*.npz"))
    assert len(files) == 1 and not list(tmp_path.glob("*.tmp"))
    start = time.perf_counter()
    second = cup_modes(cup, PMMA, "free", f_max=30e3, mesh_size=0.004, cache_dir=tmp_path)
    assert second.from_cache and time.perf_counter() - start < first.solve_seconds
    np.testing.assert_array_equal(second.frequency, first.frequency)
    np.testing.assert_array_equal(second.shapes, first.shapes)
    assert second.rigid_modes == first.rigid_modes == 6
    other = cup_modes(cup, PMMA, "clamped", f_max=30e3, mesh_size=0.004, cache_dir=tmp_path)
    assert not other.from_cache and len(list(tmp_path.glob("*.npz"))) == 2

    files[0].write_bytes(b"PK\x03\x04 not a zip at all")
    again = cup_modes(cup, PMMA, "free", f_max=30e3, mesh_size=0.004, cache_dir=tmp_path)
    assert not again.from_cache
    np.testing.assert_allclose(again.frequency, first.frequency, rtol=1e-10)

    marker = tmp_path / "executed"

    class Payload:
        def __reduce__(self):
            return (os.mkdir, (str(marker),))

    with open(files[0], "wb") as fh:
        np.savez(fh, key=np.array(["x"], dtype=object), shapes=np.array([Payload()], dtype=object))
    evil = cup_modes(cup, PMMA, "free", f_max=30e3, mesh_size=0.004, cache_dir=tmp_path)
    assert not marker.exists()
    assert not evil.from_cache
    np.testing.assert_allclose(evil.frequency, first.frequency, rtol=1e-10)
    assert cup_modes(cup, PMMA, "free", f_max=30e3, mesh_size=0.004, cache_dir=tmp_path).from_cache


def test_unknown_support_is_refused():
    with pytest.raises(ValueError, match="support"):
        solve_cup_modes(SMALL, PMMA, "glued")

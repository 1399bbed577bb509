"""The cup's modal response (acoustic.modal_response) against analytic answers.

One small clamped cup with a lid (radius and height 12 mm, 3 mm PMMA walls) is solved once, to
20 kHz: 26 modes, about 2.5 s. Its 5954 Hz mode is the lid's n = 0 flexural mode, which peaks at
the lid's centre; the next n = 0 mode moving the centre is at 13.3 kHz.
"""

import math

import numpy as np
import pytest

from acoustic.axisym_elastic import Solid
from acoustic.cup_modes import Cup, solve_cup_modes
from acoustic.fastpath import Plate, plate_radiation_efficiency
from acoustic.modal_response import (ContactPoints, ModalWallResponse, normal_velocity, radiated_energy,
                                     receptance, velocity_kernel)
from acoustic.sources import AIR

PMMA = Solid(1.204e9, 0.37, 1190.0)
CUP = Cup(inner_radius=0.012, inner_height=0.012, wall_thickness=0.003, lid=True)
LID_CENTRE = ContactPoints(np.array([0.0]), np.array([0.0]), np.array([CUP.inner_height]), np.array([[0.0, 1.0]]))


@pytest.fixture(scope="module")
def modes():
    return solve_cup_modes(CUP, PMMA, "clamped", f_max=20e3, mesh_size=0.0015)


def lid_mode(modes):
    k = int(np.flatnonzero((modes.harmonic == 0) & (modes.frequency > 5e3))[0])
    assert modes.frequency[k] == pytest.approx(5954, rel=0.01)
    return k


def harmonic_record(f0, amplitude, cycles=20, n=256):
    """cos(2π f0 t) over exactly ``cycles`` periods in n samples: all of it in one DFT bin."""
    dt = cycles / (n * f0)
    t = np.arange(n) * dt
    return dt, amplitude * np.cos(2 * math.pi * f0 * t), cycles


def harmonic_response(modes, push, at, f0, amplitude, eta):
    """A force ``amplitude`` cos 2π f0 t at ``push`` through the modes (point kernel): the complex
    amplitude U of the velocity-integrated displacement at ``at`` along its direction, u(t) =
    Re(U e^{iωt}); with ω, the response (for its modal energies) and the record's length (s)."""
    dt, force, b = harmonic_record(f0, amplitude)
    n = force.size
    resp = ModalWallResponse(modes, push, n, dt, eta, kernel="point")
    spectra = np.fft.rfft(force)[:, None] * dt
    resp.add_spectra(spectra)
    v = normal_velocity(modes, push, spectra, resp.freq, eta, at)[b, 0]
    w = 2 * math.pi * f0
    return 2 * v / (1j * w * n * dt), w, resp, n * dt


def test_point_force_on_an_antinode_drives_a_single_degree_of_freedom_oscillator(modes):
    """A harmonic force F cos ωt at the lid's centre, at the lid mode's resonance (η = 0.01): the
    drive point moves as one oscillator of mass 1/φ_k(x)² (unit modal mass) and stiffness ω_k²
    times it, within 0.5 %; the mode's time-averaged kinetic energy is ω²|q_k|²/4."""
    k, eta, F = lid_mode(modes), 0.01, 0.2
    fk = modes.frequency[k]
    u_amplitude, w, resp, length = harmonic_response(modes, LID_CENTRE, LID_CENTRE, fk, F, eta)
    phi = float(modes.shapes_at(np.array([0.0]), np.array([0.0]), np.array([CUP.inner_height]))[k, 2, 0])
    m_eff = 1 / phi**2
    sdof = F / (m_eff * (w**2 * (1 + 1j * eta) - w**2))
    assert abs(u_amplitude / sdof - 1) < 5e-3
    q = F * phi / (w**2 * (1 + 1j * eta) - w**2)
    mean_ke = resp.kinetic_energy[k].sum() / length ** 2   # Σ_b S Δf over the record's length
    assert mean_ke == pytest.approx(0.25 * w**2 * abs(q) ** 2, rel=1e-9)


def test_a_force_on_a_node_does_not_excite_the_mode(modes):
    """On the axis a force along z cannot move an n ≥ 1 mode; a radial force on the side at
    θ = π/(2n) cannot move the cos nθ orientation of harmonic n, and moves the sin one."""
    resp = ModalWallResponse(modes, LID_CENTRE, 64, 1e-5, 0.03)
    rng = np.random.default_rng(3)
    resp.add_segment(rng.normal(size=(64, 1)))
    ke = resp.kinetic_energy.sum(axis=1)
    assert ke[modes.harmonic == 0].max() > 0
    assert ke[modes.harmonic >= 1].max() < 1e-20 * ke.max()
    for n in (1, 2, 3):
        side = ContactPoints(np.array([CUP.inner_radius]), np.array([math.pi / (2 * n)]),
                             np.array([0.6 * CUP.inner_height]), np.array([[1.0, 0.0]]))
        resp = ModalWallResponse(modes, side, 64, 1e-5, 0.03)
        resp.add_segment(rng.normal(size=(64, 1)))
        ke = resp.kinetic_energy.sum(axis=1)
        cos_n = (modes.harmonic == n) & (modes.orientation == 0)
        sin_n = (modes.harmonic == n) & (modes.orientation == 1)
        assert ke[cos_n].max() < 1e-20 * ke.max()
        assert ke[sin_n].max() > 1e-6 * ke.max()


def test_injected_power_equals_the_modes_hysteretic_dissipation(modes):
    """Steady state under F cos ωt at a side point, radial and at an angle, between modes (many
    respond, η = 0.03): the time-averaged input power ½ Re(F̄ V(x)) equals the modes' dissipation
    Σ_k ½ η ω_k² ω |q_k|² = Σ_k 2 η (ω_k²/ω) ⟨T_k⟩, ⟨T_k⟩ each mode's mean kinetic energy, to 1 %."""
    eta, F, f0 = 0.03, 0.5, 12.1e3
    dt, force, b = harmonic_record(f0, F)
    n = force.size
    pt = ContactPoints(np.array([CUP.inner_radius]), np.array([0.7]), np.array([0.4 * CUP.inner_height]),
                       np.array([[1.0, 0.0]]))
    resp = ModalWallResponse(modes, pt, n, dt, eta, kernel="point")
    spectra = np.fft.rfft(force)[:, None] * dt
    resp.add_spectra(spectra)
    v_amplitude = 2 * normal_velocity(modes, pt, spectra, resp.freq, eta, pt)[b, 0] / (n * dt)
    p_in = 0.5 * (F * v_amplitude).real
    w, wk = 2 * math.pi * f0, 2 * math.pi * modes.frequency
    mean_ke = resp.kinetic_energy.sum(axis=1) / (n * dt) ** 2
    dissipated = (2 * eta * wk**2 / w * mean_ke).sum()
    assert (mean_ke > 1e-3 * mean_ke.max()).sum() >= 5
    assert p_in > 0
    assert dissipated == pytest.approx(p_in, rel=0.01)


def test_bin_averaged_kernel_integrates_the_resonance_exactly():
    """Summed over the bins to 1000 f_k, the bin kernel of one mode integrates to
    2∫ω²|H|² df = Re√(1+iη)/(2ηω_k) (the closed form by residues; the tail above is 2e-5 of it),
    although one bin is 1000 times wider than the peak; and a cross term ω² H_j H̄_k weighted by a
    bin's hat function matches a fine trapezoid rule."""
    fk, eta, df = 5.0e3, 0.005, 1.0e3
    n = 2000
    dt = 1 / (n * df)
    kern = velocity_kernel(n, dt, [fk, 6.2e3], eta, [0, 0], [0, 1])
    wk = 2 * math.pi * fk
    exact = (np.sqrt(1 + 1j * eta)).real / (2 * eta * wk)
    assert kern[:, 0].real.sum() * df == pytest.approx(exact, rel=1e-3)
    assert np.abs(kern[:, 0].imag).max() < 1e-9 * np.abs(kern[:, 0]).max()
    for b in (5, 6, 7):
        f = np.linspace((b - 1) * df, (b + 1) * df, 400001)
        H = receptance(f, [fk, 6.2e3], eta)
        y = (1 - np.abs(f / df - b)) * (2 * math.pi * f) ** 2 * H[:, 0] * np.conj(H[:, 1])
        fine = 2 * np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(f)) / df
        assert kern[b, 1] == pytest.approx(fine, rel=1e-4)


def test_face_mean_square_velocity_is_the_surface_average_of_v_n(modes):
    """Random forces at random inner points: the lid's and side's accumulated ⟨v_n²⟩ equal the
    mean of w_b|v_n(ω_b, x)|² over a fine (r, θ) grid on the face (point kernel, midpoint rule in
    r, z and θ, 0.5 %); the clamped bottom face does not move."""
    rng = np.random.default_rng(7)
    P, n, dt, eta = 5, 64, 8e-6, 0.03
    z = np.array([0.0, 0.3, 0.8, 1.0, 1.0]) * CUP.inner_height
    r = np.array([0.5, 1.0, 1.0, 0.2, 0.7]) * CUP.inner_radius
    normal = np.array([[0.0, -1.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])
    pts = ContactPoints(r, rng.uniform(0, 2 * math.pi, P), z, normal)
    resp = ModalWallResponse(modes, pts, n, dt, eta, kernel="point")
    forces = rng.normal(size=(n, P))
    spectra = np.fft.rfft(forces, axis=0) * dt
    resp.add_spectra(spectra)
    weight = np.full(resp.freq.size, 2.0)
    weight[[0, -1]] = 1.0
    Ro, H, t = CUP.outer_radius, CUP.inner_height, CUP.wall_thickness
    m, nt = 80, 64
    th = (np.arange(nt) + 0.5) * 2 * math.pi / nt
    rr = (np.arange(m) + 0.5) * Ro / m
    R_, T_ = np.meshgrid(rr, th, indexing="ij")
    lid = ContactPoints(R_.ravel(), T_.ravel(), np.full(R_.size, H + t), np.tile([0.0, 1.0], (R_.size, 1)))
    v = normal_velocity(modes, pts, spectra, resp.freq, eta, lid)
    lid_ms = (weight[:, None] * np.abs(v) ** 2 * R_.ravel()[None, :]).sum(axis=1) / R_.ravel().sum()
    zz = -t + (np.arange(m) + 0.5) * (H + 2 * t) / m
    Z_, T_ = np.meshgrid(zz, th, indexing="ij")
    side = ContactPoints(np.full(Z_.size, Ro), T_.ravel(), Z_.ravel(), np.tile([1.0, 0.0], (Z_.size, 1)))
    v = normal_velocity(modes, pts, spectra, resp.freq, eta, side)
    side_ms = (weight[:, None] * np.abs(v) ** 2).mean(axis=1)
    faces = resp.faces
    np.testing.assert_allclose(resp.velocity_energy[faces.index("lid")], lid_ms, rtol=5e-3)
    np.testing.assert_allclose(resp.velocity_energy[faces.index("side")], side_ms, rtol=5e-3)
    assert resp.face_area[faces.index("lid")] == pytest.approx(math.pi * Ro**2, rel=1e-12)
    assert resp.velocity_energy[faces.index("bottom")].max() < 1e-20 * side_ms.max()
    plate = Plate(E=PMMA.youngs_modulus, nu=PMMA.poisson_ratio, rho=PMMA.density, h=t, lx=0.02, ly=0.02)
    rad = radiated_energy(resp.freq, resp.velocity_energy, faces, resp.face_area, {"lid": plate}, AIR)
    sigma = plate_radiation_efficiency(np.maximum(resp.freq, 1e-9), plate, AIR)
    np.testing.assert_allclose(rad[0], AIR.rho * AIR.c * math.pi * Ro**2 * sigma * lid_ms, rtol=5e-3)


def _disc_quadrature(a, edges=8, order=8):
    x, w = np.polynomial.legendre.leggauss(order)
    e = np.linspace(0, a, edges + 1)
    r = ((e[:-1, None] + e[1:, None]) / 2 + (np.diff(e)[:, None] / 2) * x[None, :]).ravel()
    return r, ((np.diff(e)[:, None] / 2) * w[None, :]).ravel() * r


def test_rayleigh_matrix_of_a_piston_and_of_a_rocking_disc():
    """A uniform baffled piston of radius a: R = ρcS(1 − J₁(2ka)/(ka)) (Morse & Ingard) to 1e-6
    from ka = 0.07 to 29; a rocking disc ψ = (r/a) cos θ against a direct double sum of
    sinc(k|x − x'|) on a polar midpoint grid (its own error about 1e-3), within 0.3 %; cos and
    different harmonics do not couple."""
    from scipy.special import j1
    from acoustic.rayleigh import disc_radiation_matrices

    a = 0.04
    r, w = _disc_quadrature(a)
    freq = np.array([100.0, 3000.0, 20000.0, 40000.0])
    R = disc_radiation_matrices(r, w, np.vstack([np.ones_like(r), r / a]), np.array([0, 1]), freq, AIR)
    k = 2 * math.pi * freq / AIR.c
    piston = AIR.rho * AIR.c * math.pi * a**2 * (1 - j1(2 * k * a) / (k * a))
    np.testing.assert_allclose(R[:, 0, 0], piston, rtol=1e-6)
    assert np.all(R[:, 0, 1] == 0)
    nr, nt = 30, 48
    rr, th = (np.arange(nr) + 0.5) * a / nr, (np.arange(nt) + 0.5) * 2 * math.pi / nt
    Rg, Tg = np.meshgrid(rr, th, indexing="ij")
    X, Y = (Rg * np.cos(Tg)).ravel(), (Rg * np.sin(Tg)).ravel()
    dA = (Rg * (a / nr) * (2 * math.pi / nt)).ravel()
    psi = (Rg / a * np.cos(Tg)).ravel() * dA
    D = np.hypot(X[:, None] - X[None, :], Y[:, None] - Y[None, :])
    for b in range(3):
        direct = AIR.rho * AIR.c * k[b] ** 2 / (2 * math.pi) * (psi @ np.sinc(k[b] * D / math.pi) @ psi)
        assert R[b, 1, 1] == pytest.approx(direct, rel=3e-3)


def test_lid_rayleigh_energy_is_the_double_integral_of_its_modal_velocity(modes):
    """Random forces at inner points: the lid's accumulated Rayleigh energy equals
    w_b (ρck²/2π) ∫∫ Re(V(x)V̄(x')) sinc(k|x − x'|) dS dS' over a polar grid of the lid's top,
    V from the modal sum at each point (point kernel), within 0.5 % (0.03-0.13 % measured), at
    the three bins where the lid radiates most."""
    rng = np.random.default_rng(11)
    P, n, dt, eta = 4, 64, 8e-6, 0.03
    pts = ContactPoints(np.array([0.3, 0.9, 1.0, 1.0]) * CUP.inner_radius, rng.uniform(0, 2 * math.pi, P),
                        np.array([1.0, 1.0, 0.5, 0.9]) * CUP.inner_height,
                        np.array([[0.0, 1.0], [0.0, 1.0], [1.0, 0.0], [1.0, 0.0]]))
    resp = ModalWallResponse(modes, pts, n, dt, eta, kernel="point", medium=AIR)
    spectra = np.fft.rfft(rng.normal(size=(n, P)), axis=0) * dt
    resp.add_spectra(spectra)
    lid = resp.faces.index("lid")
    Ro, top = CUP.outer_radius, CUP.inner_height + CUP.wall_thickness
    nr, nt = 24, 48
    rr, th = (np.arange(nr) + 0.5) * Ro / nr, (np.arange(nt) + 0.5) * 2 * math.pi / nt
    Rg, Tg = np.meshgrid(rr, th, indexing="ij")
    grid = ContactPoints(Rg.ravel(), Tg.ravel(), np.full(Rg.size, top), np.tile([0.0, 1.0], (Rg.size, 1)))
    dA = (Rg * (Ro / nr) * (2 * math.pi / nt)).ravel()
    X, Y = Rg.ravel() * np.cos(Tg.ravel()), Rg.ravel() * np.sin(Tg.ravel())
    D = np.hypot(X[:, None] - X[None, :], Y[:, None] - Y[None, :])
    assert resp.freq[-1] > 2 * modes.frequency.max()  # the top bins use σ = 1
    bins = np.argsort(resp.rayleigh_energy[lid])[::-1][:3]
    V = normal_velocity(modes, pts, spectra[bins], resp.freq[bins], eta, grid) * dA[None, :]
    for i, b in enumerate(bins):
        k = 2 * math.pi * resp.freq[b] / AIR.c
        direct = 2 * AIR.rho * AIR.c * k**2 / (2 * math.pi) * (np.conj(V[i]) @ np.sinc(k * D / math.pi) @ V[i]).real
        assert resp.rayleigh_energy[lid, b] == pytest.approx(direct, rel=5e-3)
    assert resp.rayleigh_energy[resp.faces.index("side")].max() == 0
    assert resp.rayleigh_energy[resp.faces.index("bottom")].max() < 1e-20 * resp.rayleigh_energy[lid].max()


def _direct_rayleigh_energy(modes, face_name, Q, n, dt, eta, freq):
    """dE/df of one flat face by the direct build: every pair j ≤ k of 3D modes,
    disc_radiation_matrices one bin at a time below RAYLEIGH_TOP × the highest mode, ρc S C_jk
    above, orientations kept apart, with the bin kernel; and the face's area."""
    from acoustic.modal_response import RAYLEIGH_TOP, _face_points, face_gram
    from acoustic.rayleigh import disc_radiation_matrices

    face = [f for f in modes.cup.outer_faces() if f[0] == face_name][0]
    r, z, w = _face_points(modes, face)
    sv = modes.section_values(r, z)
    psi = (face[3][0] * sv[:, 0] + face[3][1] * sv[:, 2])[modes.section]
    gram, area = face_gram(modes, face)
    j, k = np.triu_indices(modes.frequency.size)
    qq = (Q[:, j] * np.conj(Q[:, k]) * velocity_kernel(n, dt, modes.frequency, eta, j, k)).real
    qq *= np.where(j == k, 1.0, 2.0)[None, :] * (modes.orientation[j] == modes.orientation[k])[None, :]
    direct = np.zeros(freq.size)
    low = freq <= RAYLEIGH_TOP * modes.frequency.max()
    assert 5 < low.sum() < freq.size
    for b in np.flatnonzero(low):
        R = disc_radiation_matrices(r, w, psi, modes.harmonic, freq[b:b + 1], AIR)[0]
        direct[b] = qq[b] @ R[j, k]
    direct[~low] = qq[~low] @ (AIR.rho * AIR.c * gram[j, k])
    return direct, area


def test_fast_rayleigh_build_gives_the_energy_of_the_direct_per_bin_build(modes, monkeypatch):
    """The response's Rayleigh weights (per-harmonic blocks between section modes, kept for the
    lid and the bins below RAYLEIGH_TOP only) against the direct build (_direct_rayleigh_energy:
    every pair of 3D modes, acoustic.rayleigh.disc_radiation_matrices one bin at a time on the
    same radial points) with the sound stage's bin kernel: the lid's rayleigh_energy agrees bin by
    bin within 1e-9 (measured 1.1e-15); the cup's bottom is clamped, so none is kept for it; a
    segment of odd length keeps the same. The same record fed as a segment (transformed before
    its projection), one bin at a time through the accumulation, gives the same energies within
    1e-12."""
    import acoustic.modal_response as mr

    rng = np.random.default_rng(3)
    P, dt, eta = 4, 8e-6, 0.03
    pts = ContactPoints(np.array([0.3, 0.9, 0.6, 1.0]) * CUP.inner_radius, rng.uniform(0, 2 * math.pi, P),
                        np.array([1.0, 1.0, 1.0, 0.5]) * CUP.inner_height,
                        np.array([[0.0, 1.0], [0.0, 1.0], [0.0, 1.0], [1.0, 0.0]]))
    for n in (64, 63):
        resp = ModalWallResponse(modes, pts, n, dt, eta, kernel="bin", medium=AIR)
        forces = rng.normal(size=(n, P))
        spectra = np.fft.rfft(forces, axis=0) * dt
        resp.add_spectra(spectra)
        with monkeypatch.context() as m:
            m.setattr(mr, "ACCUMULATE_BYTES", 1)
            one = ModalWallResponse(modes, pts, n, dt, eta, kernel="bin", medium=AIR)
            one.add_segment(forces)
        for name in ("rayleigh_energy", "velocity_energy", "kinetic_energy"):
            np.testing.assert_allclose(getattr(one, name), getattr(resp, name), rtol=1e-12,
                                       atol=1e-12 * np.abs(getattr(resp, name)).max())
        direct, area = _direct_rayleigh_energy(modes, "lid", resp.generalized_forces(spectra), n, dt, eta, resp.freq)
        lid = resp.faces.index("lid")
        assert area == pytest.approx(resp.face_area[lid], rel=1e-12)
        np.testing.assert_allclose(resp.rayleigh_energy[lid][1:], direct[1:], rtol=1e-9, atol=0)
        assert resp.rayleigh_energy[lid][0] == direct[0] == 0.0
        assert resp.rayleigh_energy[resp.faces.index("bottom")].max() == 0.0
        assert list(resp._ray_faces) == [lid]


def test_fast_rayleigh_build_of_a_free_cup_gives_both_discs_the_direct_energy():
    """A free cup (its bottom moves): forces on the bottom and the lid; the bottom's and the lid's
    rayleigh_energy against the direct build within 1e-9 (measured 1.3e-15)."""
    free = solve_cup_modes(CUP, PMMA, "free", f_max=20e3, mesh_size=0.0015)
    rng = np.random.default_rng(4)
    P, n, dt, eta = 4, 64, 8e-6, 0.03
    pts = ContactPoints(np.array([0.2, 0.8, 0.4, 0.9]) * CUP.inner_radius, rng.uniform(0, 2 * math.pi, P),
                        np.array([0.0, 0.0, 1.0, 1.0]) * CUP.inner_height,
                        np.array([[0.0, -1.0], [0.0, -1.0], [0.0, 1.0], [0.0, 1.0]]))
    resp = ModalWallResponse(free, pts, n, dt, eta, kernel="bin", medium=AIR)
    spectra = np.fft.rfft(rng.normal(size=(n, P)), axis=0) * dt
    resp.add_spectra(spectra)
    assert list(resp._ray_faces) == [resp.faces.index("bottom"), resp.faces.index("lid")]
    for face in ("bottom", "lid"):
        direct, _ = _direct_rayleigh_energy(free, face, resp.generalized_forces(spectra), n, dt, eta, resp.freq)
        np.testing.assert_allclose(resp.rayleigh_energy[resp.faces.index(face)][1:], direct[1:], rtol=1e-9, atol=0)


def torsional_mode(modes):
    """The first n = 0 mode whose kinetic energy is all along θ (a pure twist of the cup)."""
    _, comps = modes.energy_shares()
    sec = int(np.flatnonzero((modes.section_harmonic == 0) & (comps[:, 1] > 0.999))[0])
    return int(np.flatnonzero(modes.section == sec)[0])


def test_an_in_plane_force_drives_a_twisting_mode_through_its_projection(modes):
    """A harmonic force on the side's inner face, in the face's plane at 30° from the
    circumferential direction, at the first torsional mode's resonance (η = 0.01): the drive point
    moves along θ as one oscillator of mass 1/φ_θ(x)² driven by F cos 30° (the axial part cannot
    twist it, and the n = 0 modes it does drive have no θ motion): the part in quadrature with the
    force within 0.5 %. The n ≥ 1 modes also move the point along θ, off resonance and so nearly
    in phase with the force (measured: an in-phase part 4 % of the resonant one, for which the
    quadrature part is η² small). The mode's kinetic energy is ω²|q|²/4 with q = F cos 30° φ_θ H
    to 1e-9."""
    k, eta, F, a = torsional_mode(modes), 0.01, 0.2, math.radians(30)
    fk = modes.frequency[k]
    where = (np.array([CUP.inner_radius]), np.array([0.4]), np.array([0.5 * CUP.inner_height]))
    push = ContactPoints(*where, np.array([[0.0, math.cos(a), math.sin(a)]]))
    along_theta = ContactPoints(*where, np.array([[0.0, 1.0, 0.0]]))
    u_amplitude, w, resp, length = harmonic_response(modes, push, along_theta, fk, F, eta)
    phi = modes.shapes_at(*where)[k, :, 0]
    assert np.abs(phi[[0, 2]]).max() < 1e-12 * abs(phi[1])
    sdof = F * math.cos(a) * phi[1] ** 2 / (w**2 * (1 + 1j * eta) - w**2)
    assert abs(u_amplitude.imag / sdof.imag - 1) < 5e-3
    q = F * math.cos(a) * phi[1] / (w**2 * (1 + 1j * eta) - w**2)
    assert resp.kinetic_energy[k].sum() / length ** 2 == pytest.approx(0.25 * w**2 * abs(q) ** 2, rel=1e-9)


def test_an_in_plane_force_cannot_drive_a_mode_that_moves_only_normal_to_the_face_there(modes):
    """At the lid's centre every n = 0 mode moves along z only (the axis): a force in the lid's
    plane (along x) drives none of them, and drives the n = 1 modes; on the side, a radial or
    axial force cannot twist the cup (the torsional mode moves only along θ)."""
    rng = np.random.default_rng(5)
    x_dir = ContactPoints(np.array([0.0]), np.array([0.0]), np.array([CUP.inner_height]), np.array([[1.0, 0.0, 0.0]]))
    resp = ModalWallResponse(modes, x_dir, 64, 1e-5, 0.03)
    resp.add_segment(rng.normal(size=(64, 1)))
    ke = resp.kinetic_energy.sum(axis=1)
    assert ke[modes.harmonic == 1].max() > 0
    assert ke[modes.harmonic != 1].max() < 1e-20 * ke.max()
    k = torsional_mode(modes)
    for e in ([1.0, 0.0, 0.0], [0.0, 0.0, 1.0]):
        side = ContactPoints(np.array([CUP.inner_radius]), np.array([0.4]), np.array([0.5 * CUP.inner_height]),
                             np.array([e]))
        resp = ModalWallResponse(modes, side, 64, 1e-5, 0.03)
        resp.add_segment(rng.normal(size=(64, 1)))
        ke = resp.kinetic_energy.sum(axis=1)
        assert ke[k] < 1e-20 * ke.max()

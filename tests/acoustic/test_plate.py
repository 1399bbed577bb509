"""Wall path on an infinite thin plate: Green's function, wall velocity, radiation through k-Wave.

Analytic checks of the Green's function are exact to rounding or to a stated
finite-difference order; the one field run (56³, ~10 s on two cores) radiates a
monopole sheet of a damped plate patch and compares with the infinite-plate energy.
"""

from __future__ import annotations

import numpy as np
import pytest

from acoustic import fastpath as FP
from acoustic import field as F
from acoustic import plate as PL
from acoustic.stream import run_field_streamed

PMMA = FP.Plate()  # 5 mm PMMA, η = 0.03
OMEGA = 2 * np.pi * np.array([200.0, 3e3, 20e3, 80e3])


def test_green_function_at_the_drive_point_is_the_point_mobility():
    undamped = FP.Plate(eta=0.0)
    y = FP.plate_mobility(undamped)  # 1/(8 sqrt(B m''))
    np.testing.assert_allclose(PL.plate_green_velocity(0.0, OMEGA, undamped), y, rtol=1e-14)
    # r → 0: the logarithms of Y₀ and K₀ cancel; the bracket is 1 + O((kr)² ln kr)
    r = 1e-6 / np.abs(PL.bending_wavenumber(OMEGA, undamped))
    np.testing.assert_allclose(PL.plate_green_velocity(r, OMEGA, undamped), y, rtol=1e-9)
    # damped: 1/(8 sqrt(B(1 − iη) m'')), |.| within η²/4 of the undamped value
    y_d = PL.plate_green_velocity(0.0, OMEGA, PMMA)
    np.testing.assert_allclose(y_d, FP.plate_mobility(PMMA) / np.sqrt(1 - 1j * PMMA.eta), rtol=1e-14)


@pytest.mark.parametrize("eta", [0.0, 0.03])
def test_green_function_satisfies_the_plate_equation_away_from_the_origin(eta):
    pl = FP.Plate(eta=eta)
    w_ang = OMEGA[2]
    kb = PL.bending_wavenumber(w_ang, pl)
    h = 0.01 / abs(kb)
    r = np.arange(0.3 / abs(kb), 15 / abs(kb), h)
    w = PL.plate_green_velocity(r, w_ang, pl) / (-1j * w_ang)  # displacement per unit force

    def lap(f, r):  # radial Laplacian f'' + f'/r, central differences
        return (f[2:] - 2 * f[1:-1] + f[:-2]) / h**2 + (f[2:] - f[:-2]) / (2 * h * r[1:-1])

    bih = lap(lap(w, r), r[1:-1])
    wc = w[2:-2]
    resid = pl.B * (1 - 1j * eta) * bih - w_ang**2 * pl.m2 * wc
    # second-order differences at 100 points per 1/k_b: O((k_b h)²) = 1e-4 of each term (measured 3.5e-5)
    assert np.max(np.abs(resid)) / np.max(np.abs(w_ang**2 * pl.m2 * wc)) < 1e-3


def test_power_into_the_plate_leaves_as_a_cylindrical_bending_wave():
    # Undamped: ½|F|² Re(v(0)/F) must be carried out by the far field, 2πr·c_g·½m''|v|², c_g = 2ω/k_b,
    # and |v|² ∝ 1/r there (the r^{-1/2} decay); both ends come from the Green's function.
    pl = FP.Plate(eta=0.0)
    for w_ang in OMEGA:
        kb = abs(PL.bending_wavenumber(w_ang, pl))
        p_in = 0.5 * PL.plate_green_velocity(0.0, w_ang, pl).real
        r = np.array([40.0, 400.0]) / kb
        v2 = np.abs(PL.plate_green_velocity(r, w_ang, pl)) ** 2
        p_out = 2 * np.pi * r * (2 * w_ang / kb) * 0.5 * pl.m2 * v2
        # the far-field form holds to |H₀|²'s next term, 1/(8 (kr)²) = 8e-5 at kr = 40 (measured −7.8e-5)
        np.testing.assert_allclose(p_out, p_in, rtol=2e-4)


@pytest.mark.parametrize("eta", [0.0, 0.03, 0.5])
def test_tabulated_green_function_matches_the_bessel_functions(eta):
    x = np.concatenate([np.linspace(0, 0.05, 501), np.random.default_rng(1).uniform(0, 300, 20000)])
    e = np.exp(1j * np.arctan(eta) / 4)
    exact = PL._bracket(x * e)
    # linear interpolation at step 1e-3 (x ≤ 50), five-term Hankel series beyond: measured 5.9e-7
    np.testing.assert_allclose(PL._bracket_fast(x, eta), exact, rtol=2e-6)


def _gaussian(t, t0, sigma, amp=1.0):
    return amp * np.exp(-0.5 * ((t - t0) / sigma) ** 2)


def test_drive_point_velocity_is_mobility_times_force():
    pl = FP.Plate(eta=0.0)  # frequency-flat, real mobility
    dt, nt = 1e-6, 400
    t = np.arange(nt) * dt
    f = _gaussian(t, 100e-6, 10e-6, amp=2.0)
    patch = np.array([[0.01, -0.02, 0.0]])
    v = PL.surface_velocity(patch, patch, f[None, :], dt, pl)
    np.testing.assert_allclose(v[0], FP.plate_mobility(pl) * f, rtol=0, atol=1e-12 * FP.plate_mobility(pl) * f.max())
    # force vectors: only the component along the patch normal drives the plate
    nrm = np.array([[0.0, 0.6, 0.8]])
    vec = f[None, :, None] * (2.0 * nrm + np.array([[1.0, 0.0, 0.0]]))[:, None, :]  # F·n = 2f, plus a tangential f
    v2 = PL.surface_velocity(patch, patch, vec, dt, pl, patch_normals=nrm)
    np.testing.assert_allclose(v2, 2.0 * v, rtol=0, atol=1e-12 * np.abs(v).max())


def test_surface_velocity_sums_the_green_function_over_patches_and_is_causal():
    pl = PMMA
    dt, nt = 1e-6, 512
    t = np.arange(nt) * dt
    rng = np.random.default_rng(7)
    patches = rng.uniform(-0.02, 0.02, size=(3, 3))
    forces = np.stack([_gaussian(t, t0, 8e-6) for t0 in (60e-6, 90e-6, 120e-6)])
    points = np.array([[0.0, 0.0, 0.0], [0.03, 0.01, 0.0], [0.09, -0.08, 0.02]])  # the last one is beyond x = 50
    v = PL.surface_velocity(points, patches, forces, dt, pl, max_elements=700)  # forces several blocks
    # reference: the same sum with the Bessel functions, numpy's e^{+iωt} transform ⇒ conjugate G
    nfft = 1024
    omega = 2 * np.pi * np.fft.rfftfreq(nfft, dt)
    r = np.linalg.norm(points[:, None] - patches[None], axis=2)
    G = np.conj(PL.plate_green_velocity(r[:, :, None], omega[None, None, :], pl))
    G[:, :, 0] = G[:, :, 0].real
    ref = np.fft.irfft(np.einsum("mkf,kf->mf", G, np.fft.rfft(forces, nfft, axis=1)), nfft, axis=1)[:, :nt]
    np.testing.assert_allclose(v, ref, rtol=0, atol=3e-6 * np.abs(ref).max())  # the table's 2e-6
    assert r.max() * np.abs(PL.bending_wavenumber(omega[-1], pl)) > 50  # the asymptotic branch is exercised
    # A single pulse seen 4 cm away arrives after it is applied: ≪ 1e-3 of the energy before (dispersive
    # thin-plate waves have unbounded group velocity, but this pulse has nothing above ~60 kHz)
    one = PL.surface_velocity(np.array([[0.04, 0.0, 0.0]]), np.zeros((1, 3)), forces[:1], dt, pl)[0]
    before = t < 60e-6 - 4 * 8e-6
    assert np.sum(one[before] ** 2) < 1e-3 * np.sum(one**2)


def test_infinite_plate_energy_is_the_drive_point_term_below_and_the_free_wave_term_above_coincidence():
    for eta in (0.01, 0.03, 0.1):
        pl = FP.Plate(eta=eta, lx=1.0, ly=1.0)  # a large patch: fastpath's σ cap stays above 1/sqrt(1 − f_c/f)
        fc = FP.coincidence_frequency(pl)
        low = fc * np.array([1e-3, 1e-2])
        exact = PL.infinite_plate_radiated_energy_spectrum(low, 1.0, pl)
        _, drive, _ = FP.plate_radiated_energy_spectrum(low, 1.0, pl)
        # ρ₀|F|²/(4πc m''²); the next term is O((f/f_c)²): measured 1e-4 at f_c/100, 1e-6 at f_c/1000
        np.testing.assert_allclose(exact, drive, rtol=2e-4)
        high = fc * np.array([2.0, 3.0, 5.0, 10.0])
        exact = PL.infinite_plate_radiated_energy_spectrum(high, 1.0, pl)
        _, _, rev = FP.plate_radiated_energy_spectrum(high, 1.0, pl)
        # the free bending wave's ρ₀cσP/(ωηm''), σ = 1/sqrt(1 − f_c/f): measured within 0.5 % for η ≤ 0.1
        np.testing.assert_allclose(exact, rev, rtol=0.01)


def _ricker_like(t, f_peak, amp):
    tau = 2.0 / (2 * np.pi * f_peak)
    t0 = 4 * tau
    return amp * (-(t - t0) / tau) * np.exp(-(((t - t0) / tau) ** 2)), 2 * t0


def test_kwave_radiation_of_a_plate_patch_matches_the_infinite_plate_above_coincidence():
    # η = 0.5 so that the free wave decays within the 35-cell patch the grid can hold; the plate is
    # PMMA thinned to f_c = 12 kHz so that 2–3 f_c is resolved at ppw ≥ 3.75 (grid top 3.75 f_c at ppw 3).
    eta = 0.5
    base = FP.Plate(eta=eta, lx=1.0, ly=1.0)
    pl = FP.Plate(eta=eta, h=base.h * FP.coincidence_frequency(base) / 12e3, lx=1.0, ly=1.0)
    fc = FP.coincidence_frequency(pl)
    g = F.grid_for(3.75 * fc, n=56, ppw=3, nt=250, pml_size=6, margin=2)
    half = (g.surface_hi - g.surface_lo) // 2 - 2  # 17: patch cells strictly inside the surface
    t = np.arange(g.nt) * g.dt
    force, t_end = _ricker_like(t, 2.5 * fc, 1.0)  # zero mean: no net volume injected at DC
    # the window covers the pulse and the travel from a patch corner to the far corners of the surface
    assert t_end + np.sqrt(2 * (2 * half) ** 2 + half**2) * g.dx / g.medium.c < g.nt * g.dt
    idx = np.arange(g.center - half, g.center + half + 1)
    X, Y = np.meshgrid(idx, idx, indexing="ij")
    pts = np.stack([g.coords(X.ravel()), g.coords(Y.ravel()), np.zeros(X.size)], axis=1)
    v = PL.surface_velocity(pts, np.zeros((1, 3)), force[None, :], g.dt, pl)
    sheet = PL.plate_sheet(g, pts, v, g.dx**2)
    res = run_field_streamed(g, sheet)
    freq, _, bins = res.cross_spectrum()
    num = sheet.energy_factor * bins
    df = freq[1] - freq[0]
    Fw = np.abs(np.fft.rfft(force, int(round(1 / (df * g.dt))))[: freq.size]) * g.dt
    band = (freq >= 2 * fc) & (freq < 3 * fc)
    num, freq, Fw = num[band], freq[band], Fw[band]
    exact = PL.infinite_plate_radiated_energy_spectrum(freq, Fw, pl) * df
    _, _, rev = FP.plate_radiated_energy_spectrum(freq, Fw, pl)
    # Finite patch: the damped free wave carries e^{−2 Im(k_b) r} of its power past radius r, so the patch
    # (inscribed radius R, circumscribed √2 R) misses between these two fractions of the energy.
    kb_im = PL.bending_wavenumber(2 * np.pi * freq, pl).imag
    R = (half + 0.5) * g.dx
    miss_max = np.sum(exact * np.exp(-2 * kb_im * R)) / exact.sum()  # 3.4 %
    miss_min = np.sum(exact * np.exp(-2 * kb_im * np.sqrt(2) * R)) / exact.sum()  # 0.8 %
    ratio = num.sum() / exact.sum()  # measured 0.974
    grid_err = 0.01  # point sources on this kind of grid: 1e-3 (test_stream); sheet sampling at ≥ 6 cells per λ_b
    assert 1 - miss_max - grid_err < ratio < 1 - miss_min + grid_err
    # fastpath's free-wave (reverberant) term: the same, within its 2.3 % of the exact integral at η = 0.5, 2 f_c
    ratio_fp = num.sum() / (rev.sum() * df)  # measured 0.964
    assert 1 - miss_max - grid_err - 0.025 < ratio_fp < 1 - miss_min + grid_err

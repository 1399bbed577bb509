"""k-Wave field, closed-surface power, lossless box and Kirchhoff–Helmholtz extrapolation.

Grids are small (32³–48³) so the module runs in ~25 s on two cores; the spectra are
kept well below the grid's top frequency (ppw = 3 at 80 kHz) so the k-space scheme is
accurate, and every tolerance says what sets it.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from acoustic import field as F
from acoustic import power as PW


def _ricker_like(t, f_peak, amp):
    """Zero-mean source: derivative of a Gaussian; its ω²|S|² peaks at f_peak."""
    tau = 2.0 / (2 * np.pi * f_peak)
    t0 = 4 * tau
    return amp * (-(t - t0) / tau) * np.exp(-(((t - t0) / tau) ** 2)), 2 * t0


@pytest.fixture(scope="module")
def open_grid():
    return F.grid_for(80e3, n=48, ppw=3, duration=260e-6)  # surface at 12 cells, window covers the pulse + corner travel


@pytest.fixture(scope="module")
def monopole_run(open_grid):
    g = open_grid
    t = np.arange(g.nt) * g.dt
    q, _ = _ricker_like(t, 20e3, 1e-6)  # straddles 20 kHz: ~45 % of the energy below
    res = F.run_field(g, [F.PointMonopole((g.center,) * 3, q)])
    return g, q, res


def test_monopole_closed_surface_energy_matches_analytic(monopole_run):
    g, q, res = monopole_run
    freq, bins = F.monopole_energy_spectrum(q, g.dt)  # E = ρ₀/(4πc) ∫Q̇² dt
    ratio = res.energy() / bins.sum()
    # measured +0.7 %: surface 12 cells from source, PML 8 cells at 3 cells distance; 5 % is the brief's bound
    assert ratio == pytest.approx(1.0, rel=0.05)


def test_monopole_fraction_below_20kHz_matches_analytic(monopole_run):
    g, q, res = monopole_run
    freq, bins = F.monopole_energy_spectrum(q, g.dt)
    ana = F.bins_to_bands(freq, bins)
    num = res.band_energies()
    frac_a = ana[:2].sum() / ana.sum()
    frac_n = num[:2].sum() / num.sum()
    assert 0.3 < frac_a < 0.6  # the source really straddles the edge
    # 100 Hz bins (zero padding) put the edge within 0.05 % of the energy; grid resolves 80 kHz at ppw 3
    assert frac_n == pytest.approx(frac_a, rel=0.01)


def test_point_force_closed_surface_energy_matches_analytic(open_grid):
    g = open_grid
    t = np.arange(g.nt) * g.dt
    f, _ = _ricker_like(t, 20e3, 1e-3)
    res = F.run_field(g, [F.PointForce((g.center,) * 3, f, axis=2)])
    freq, bins = F.force_energy_spectrum(f, g.dt)  # W = Ḟ²/(12πρ₀c³)
    assert res.energy() == pytest.approx(bins.sum(), rel=0.05)  # same discretisation budget as the monopole
    ana, num = F.bins_to_bands(freq, bins), res.band_energies()
    assert num[:2].sum() / num.sum() == pytest.approx(ana[:2].sum() / ana.sum(), rel=0.01)


def test_lossless_periodic_box_conserves_energy_and_equals_source_work():
    # No PML: periodic box. Leapfrog invariant E^{n+½} = ½[ρ₀|u^{n+½}|² + p^n p^{n+1}/(ρ₀c²)] dV.
    g = F.grid_for(80e3, n=32, ppw=3, nt=400, pml_size=0, margin=0)
    t = np.arange(g.nt) * g.dt
    q, t_end = _ricker_like(t, 30e3, 1e-6)
    q[t > t_end] = 0.0
    n_src = int(np.ceil(t_end / g.dt)) + 4  # the compensation filter spreads the signal by a few steps
    rho, c, dV = g.medium.rho, g.medium.c, g.dx**3
    energies, prev = [], {}

    def on_step(sim, n):
        if "p" in prev:
            ke = 0.5 * rho * sum(float(np.sum(u * u)) for u in sim.u)
            pe = 0.5 * float(np.sum(prev["p"] * sim.p)) / (rho * c * c)
            energies.append((ke + pe) * dV)
        prev["p"] = sim.p.copy()

    # the leapfrog invariant reads cos²(ωdt/2) times the physical energy, which the 1/cos(ωdt/2)
    # pre-filter cancels (compensate=True); the closed-surface tests measure the physical energy
    F.run_field(g, [F.PointMonopole((16, 16, 16), q)], record_surface=False, dtype=np.float64, on_step=on_step,
                compensate=True)
    after = np.array(energies[n_src:])
    assert len(after) > 250
    assert (after.max() - after.min()) / after.mean() <= 1e-6  # float64 leapfrog: exact invariant up to rounding
    # The source ends (≈85 µs) before its first periodic image arrives (L/c ≈ 134 µs), so its work is the
    # free-field radiated energy ρ₀/(4πc)∫Q̇²dt; 2 % is the brief's bound (measured agreement ~1e-11).
    freq, bins = F.monopole_energy_spectrum(q, g.dt)
    assert after.mean() == pytest.approx(bins.sum(), rel=0.02)


def test_kirchhoff_helmholtz_reproduces_monopole_at_ten_surface_distances(monopole_run):
    g, q, res = monopole_run
    d = (g.surface_hi - g.center) * g.dx
    r = 10 * d
    pts = np.array([[r, 0, 0], [0, 0, -r], [r / np.sqrt(3)] * 3])
    nfft = 1024
    freq, P = PW.kirchhoff_helmholtz(res, pts, f_max=80e3, nfft=nfft)
    Q = np.fft.rfft(q, nfft)[: freq.size] * g.dt
    rr = np.linalg.norm(pts, axis=1)
    p_exact = g.medium.rho * (1j * 2 * np.pi * freq) * Q / (4 * np.pi * rr[:, None])  # |p| = ρ₀|Q̇|/(4πr)
    ratio = (np.abs(P) ** 2).sum(axis=1) / (np.abs(p_exact) ** 2).sum(axis=1)
    # trapezoid surface quadrature at 3 ppw and PML reflections: measured within 1.5 %; brief's bound 10 %
    np.testing.assert_allclose(ratio, 1.0, rtol=0.10)


def test_iso3744_positions_are_on_the_sphere():
    for n in (10, 20):
        pts = PW.iso3744_positions(1.0, n)
        assert pts.shape == (n, 3)
        np.testing.assert_allclose(np.linalg.norm(pts, axis=1), 1.0, rtol=1e-12)
    assert np.all(PW.iso3744_positions(1.0, 10)[:, 2] > 0)  # hemisphere over the reflecting plane
    assert PW.sound_power_level(1e-12) == pytest.approx(0.0)
    assert PW.sound_power_level(1e-2) == pytest.approx(100.0)


def test_kwave_step_timing_report(capsys):
    """Report (not assert) one k-Wave step at 64³ and 128³; targets 35 ms and 500 ms."""
    out = {}
    for n, steps in ((64, 6), (128, 3)):
        g = F.grid_for(80e3, n=n, ppw=3, nt=steps + 1)
        t0 = time.perf_counter()
        times = []

        def on_step(sim, k, _t=[time.perf_counter()]):
            now = time.perf_counter()
            times.append(now - _t[0])
            _t[0] = now

        F.run_field(g, [F.PointMonopole((g.center,) * 3, np.ones(1) * 1e-9)], record_surface=False, on_step=on_step)
        out[n] = float(np.median(times[1:]))
        if time.perf_counter() - t0 > 10:
            break
    with capsys.disabled():
        print("\nk-Wave step (float32, python backend): " + ", ".join(f"{n}^3: {1e3 * s:.1f} ms" for n, s in out.items()))
    assert out[64] > 0

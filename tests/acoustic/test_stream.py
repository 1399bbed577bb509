"""Streamed k-Wave sources (one step at a time): energy, scaling, superposition, memory.

Same 48³ grid as tests/acoustic/test_field_power.py (ppw 3 at 80 kHz, surface 12 cells
from the centre); spectra kept well below the grid's top frequency.  Four field runs
of ~5 s each on two cores; the superposition and memory checks use 24³ grids.
"""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from acoustic import field as F
from acoustic.stream import StepSources, run_field_streamed


def _ricker_like(t, f_peak, amp):
    """Zero-mean source: derivative of a Gaussian; its ω²|S|² peaks at f_peak."""
    tau = 2.0 / (2 * np.pi * f_peak)
    t0 = 4 * tau
    return amp * (-(t - t0) / tau) * np.exp(-(((t - t0) / tau) ** 2))


R_PROBE = 10  # cells from the source cell, along z, inside the recording surface (12)


@pytest.fixture(scope="module")
def grid():
    return F.grid_for(80e3, n=48, ppw=3, duration=260e-6)


def _centre_cell(g):
    return int(np.ravel_multi_index((g.center,) * 3, (g.n,) * 3))


def _probe_run(g, sources_at, **kw):
    probe = (g.center, g.center, g.center + R_PROBE)
    p = []
    res = run_field_streamed(g, sources_at, on_step=lambda sim, n: p.append(float(sim.p[probe])), **kw)
    return res, np.array(p)


@pytest.fixture(scope="module")
def force_run(grid):
    g = grid
    f = _ricker_like(np.arange(g.nt) * g.dt, 20e3, 1e-3)  # straddles 20 kHz
    cell = np.array([_centre_cell(g)])
    res, p = _probe_run(g, lambda n: StepSources(cell, force=[[0.0, 0.0, f[n]]]))
    return g, f, res, p


@pytest.fixture(scope="module")
def monopole_run(grid):
    g = grid
    q = _ricker_like(np.arange(g.nt) * g.dt, 20e3, 1e-6)
    cell = np.array([_centre_cell(g)])
    res, p = _probe_run(g, lambda n: StepSources(cell, q=[q[n]]))
    return g, q, res, p


def _band_split(freq, bins):
    b = F.bins_to_bands(freq, bins)
    return b[:2].sum() / b.sum()


def test_streamed_point_force_energy_and_band_split_match_analytic(force_run):
    g, f, res, _ = force_run
    freq, bins = F.force_energy_spectrum(f, g.dt)  # W = Ḟ²/(12πρ₀c³)
    # measured 0.9990: the two-tap injection radiates k-Wave's filtered (exact) energy; 5 % is the brief's bound
    assert res.energy() == pytest.approx(bins.sum(), rel=0.05)
    frac_a = _band_split(freq, bins)
    assert 0.3 < frac_a < 0.6  # the pulse really straddles the 20 kHz edge
    # measured −8e-4: 100 Hz bins put the edge within 0.05 % of the energy; PML leakage at low f the rest
    assert _band_split(*res.cross_spectrum()[::2]) == pytest.approx(frac_a, rel=0.01)


def test_streamed_monopole_energy_and_band_split_match_analytic(monopole_run):
    g, q, res, _ = monopole_run
    freq, bins = F.monopole_energy_spectrum(q, g.dt)  # E = ρ₀/(4πc) ∫Q̇² dt
    assert res.energy() == pytest.approx(bins.sum(), rel=0.05)  # measured 0.9994
    assert _band_split(*res.cross_spectrum()[::2]) == pytest.approx(_band_split(freq, bins), rel=0.01)


def _band_power(sig, dt, f_lo, f_hi, nfft=4096):
    freq = np.fft.rfftfreq(nfft, dt)
    S = np.fft.rfft(sig, nfft)
    sel = (freq >= f_lo) & (freq < f_hi)
    return freq[sel], S[sel]


def test_streamed_sources_give_the_free_field_pressure_at_a_probe(force_run, monopole_run):
    # Independent of the closed-surface integral: |p| at one point against the analytic point sources.
    g, f, _, p_f = force_run
    _, q, _, p_q = monopole_run
    rho, c = g.medium.rho, g.medium.c
    lo, hi = 10e3, 50e3
    freq, Pn = _band_power(p_f, g.dt, lo, hi)
    w = 2 * np.pi * freq
    _, Fw = _band_power(f, g.dt, lo, hi)
    r = (R_PROBE - 0.5) * g.dx  # the force acts on the staggered node centre + ½ e_z
    Pa = Fw * (1 / r**2 - 1j * w / (c * r)) / (4 * np.pi)  # on-axis point force, cos θ = 1
    # the window includes PML reflections and the force's cell-sized near field: measured 0.987 (monopole 0.997); 5 %
    assert np.sum(np.abs(Pn) ** 2) / np.sum(np.abs(Pa) ** 2) == pytest.approx(1.0, rel=0.05)
    freq, Pn = _band_power(p_q, g.dt, lo, hi)
    _, Qw = _band_power(q, g.dt, lo, hi)
    Pa = rho * 2 * np.pi * freq * Qw / (4 * np.pi * R_PROBE * g.dx)  # |p| = ρ₀|Q̇|/(4πr)
    assert np.sum(np.abs(Pn) ** 2) / np.sum(np.abs(Pa) ** 2) == pytest.approx(1.0, rel=0.05)


def test_streamed_force_equals_run_field_point_force_with_the_same_filter(grid, force_run):
    g, f, res_avg, _ = force_run
    c = (g.center,) * 3
    ref = F.run_field(g, [F.PointForce(c, f, axis=2)], compensate=False)  # k-Wave's source_kappa filter, no pre-filter
    cell = np.array([_centre_cell(g)])
    kap = run_field_streamed(g, lambda n: StepSources(cell, force=[[0.0, 0.0, f[n]]]), injection="kappa")
    # identical arithmetic but for the order of float32 additions: measured 2e-7
    assert kap.energy() == pytest.approx(ref.energy(), rel=1e-5)
    # two-tap average = the same filter on the radiating shell, a different near field: measured 2e-5
    assert res_avg.energy() == pytest.approx(ref.energy(), rel=1e-4)


def test_sources_in_the_same_cell_add():
    g = F.grid_for(80e3, n=24, ppw=3, nt=12, pml_size=4, margin=2)
    c = np.ravel_multi_index((12, 11, 13), (g.n,) * 3)
    rng = np.random.default_rng(3)
    f1, f2 = rng.normal(size=(g.nt, 3)), rng.normal(size=(g.nt, 3))
    q1, q2 = rng.normal(size=g.nt) * 1e-6, rng.normal(size=g.nt) * 1e-6
    for injection in ("average", "kappa"):
        split = run_field_streamed(g, lambda n: StepSources([c, c], [f1[n], f2[n]], [q1[n], q2[n]]), record_surface=False,
                                   dtype=np.float64, injection=injection).extra["sim"]
        summed = run_field_streamed(g, lambda n: StepSources([c], [f1[n] + f2[n]], [q1[n] + q2[n]]), record_surface=False,
                                    dtype=np.float64, injection=injection).extra["sim"]
        scale = np.abs(summed.p).max()
        assert scale > 0
        np.testing.assert_allclose(split.p, summed.p, rtol=0, atol=1e-12 * scale)  # linear solver: rounding only
        for a in range(3):
            np.testing.assert_allclose(split.u[a], summed.u[a], rtol=0, atol=1e-12 * np.abs(summed.u[a]).max())


def _peak_bytes(g, record_surface):
    cell = int(np.ravel_multi_index((g.center,) * 3, (g.n,) * 3))
    sig = np.sin(np.arange(g.nt) * 0.3)  # the caller's own signal, allocated before tracing starts
    tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    res = run_field_streamed(g, lambda n: StepSources([cell], [[0.0, 0.0, sig[n]]], [1e-9 * sig[n]]),
                             record_surface=record_surface)
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    del res
    return peak


def test_memory_does_not_grow_with_nt_beyond_the_surface_record():
    g_short = F.grid_for(80e3, n=24, ppw=3, nt=10, pml_size=4, margin=2)
    g_long = F.grid_for(80e3, n=24, ppw=3, nt=160, pml_size=4, margin=2)
    grid_array = g_short.n**3 * 4  # one float32 field, 55 kB
    # Without the surface: anything kept per step (one field, or a dense source row) would add ≥ 150 × 55 kB
    growth = _peak_bytes(g_long, False) - _peak_bytes(g_short, False)
    assert growth < grid_array
    # With it: exactly the 12 (nt, m, m) float32 face arrays grow
    m = g_short.surface_hi - g_short.surface_lo + 1
    expected = 12 * (g_long.nt - g_short.nt) * m * m * 4
    growth = _peak_bytes(g_long, True) - _peak_bytes(g_short, True)
    assert abs(growth - expected) < grid_array


def test_sources_outside_the_recording_surface_are_refused():
    g = F.grid_for(80e3, n=24, ppw=3, nt=4, pml_size=4, margin=2)
    on_face = np.ravel_multi_index((g.surface_hi, 12, 12), (g.n,) * 3)
    with pytest.raises(ValueError, match="strictly between the recording faces"):
        run_field_streamed(g, lambda n: StepSources([on_face], q=[1e-9]))
    with pytest.raises(ValueError, match="need \\(1, 3\\)"):
        StepSources([0], force=[1.0, 2.0, 3.0])

"""acoustic.levels against the standards' tables and closed-form band integrals."""

import numpy as np
import pytest
from scipy import integrate

from acoustic.levels import (BASE10_RATIO, a_weighting_db, band_powers, level_db, third_octave_bands,
                             weighted_power)

# IEC 61672-1:2013 Table 3, A-weighting (dB) at the nominal one-third-octave frequencies 10 Hz-20 kHz,
# tabulated to 0.1 dB (the standard computes them at the exact base-10 mid-band frequencies)
IEC_61672_A = {10: -70.4, 12.5: -63.4, 16: -56.7, 20: -50.5, 25: -44.7, 31.5: -39.4, 40: -34.6, 50: -30.2,
               63: -26.2, 80: -22.5, 100: -19.1, 125: -16.1, 160: -13.4, 200: -10.9, 250: -8.6, 315: -6.6,
               400: -4.8, 500: -3.2, 630: -1.9, 800: -0.8, 1000: 0.0, 1250: 0.6, 1600: 1.0, 2000: 1.2,
               2500: 1.3, 3150: 1.2, 4000: 1.0, 5000: 0.5, 6300: -0.1, 8000: -1.1, 10000: -2.5,
               12500: -4.3, 16000: -6.6, 20000: -9.3}


def test_a_weighting_matches_the_iec_61672_table_to_its_rounding():
    b = third_octave_bands(10.0, 20e3)
    assert list(b["nominal"]) == list(IEC_61672_A)
    got = a_weighting_db(b["centre"])
    want = np.array(list(IEC_61672_A.values()))
    np.testing.assert_allclose(got, want, atol=0.051)  # half the 0.1 dB step, and the half-way -13.35 at 160 Hz
    assert a_weighting_db(1000.0) == pytest.approx(0.0, abs=1e-3)


def test_third_octave_bands_are_the_base_10_series_and_tile_the_axis():
    b = third_octave_bands(20.0, 50e3)
    assert b["nominal"][0] == 20.0 and b["nominal"][-1] == 50e3 and b["nominal"].size == 35
    np.testing.assert_allclose(b["upper"][:-1], b["lower"][1:], rtol=1e-12)   # contiguous
    np.testing.assert_allclose(b["upper"] / b["lower"], BASE10_RATIO ** (1 / 3), rtol=1e-12)
    np.testing.assert_allclose(np.sqrt(b["upper"] * b["lower"]), b["centre"], rtol=1e-12)
    # nominal values round the exact ones by at most the standard's 2 % (31.5 for 31.62, ...)
    assert np.max(np.abs(b["nominal"] / b["centre"] - 1)) < 0.03


def test_band_power_of_white_and_pink_noise():
    f = np.linspace(0.0, 60e3, 60001)                  # 1 Hz bins
    b = third_octave_bands(100.0, 20e3)
    white, ok = band_powers(f, np.full((2, f.size), 2e-6), b["lower"], b["upper"])
    assert ok.all()
    np.testing.assert_allclose(white, np.broadcast_to(2e-6 * (b["upper"] - b["lower"]), white.shape), rtol=1e-9)
    # pink noise, S = c/f: the same power in every band, c ln(G^(1/3)); trapezoid error < 1e-4 at 1 Hz bins
    pink, _ = band_powers(f[1:], 1e-3 / f[1:], b["lower"], b["upper"])
    np.testing.assert_allclose(pink, 1e-3 * np.log(BASE10_RATIO ** (1 / 3)), rtol=2e-4)


def test_bands_narrower_than_a_bin_are_not_resolved():
    f = np.arange(0.0, 50e3 + 1, 1000.0)               # the sound stage's 1 ms segments: 1 kHz bins
    b = third_octave_bands(20.0, 40e3)
    p, ok = band_powers(f, np.ones(f.size), b["lower"], b["upper"])
    assert not ok[b["upper"] - b["lower"] < 1000.0].any() and np.isnan(p[~ok]).all()
    assert ok[b["nominal"] >= 5000.0].all()           # 5 kHz band: 1.16 kHz wide


def test_a_weighted_power_of_white_noise_and_of_a_tone():
    f = np.linspace(0.0, 30e3, 30001)
    got = weighted_power(f, np.full(f.size, 1e-9))
    want = integrate.quad(lambda x: 1e-9 * 10 ** (a_weighting_db(x) / 10), 20.0, 20e3, limit=200)[0]
    assert got == pytest.approx(want, rel=1e-5)
    # a narrow line at 1 kHz keeps its level; at 100 Hz it loses the 19.1 dB of the table
    for f0, drop in ((1000.0, 0.0), (100.0, -19.1)):
        s = np.where(np.abs(f - f0) < 0.5, 1e-6, 0.0)
        lin = np.trapezoid(s, f)
        assert level_db(weighted_power(f, s), 1e-12) - level_db(lin, 1e-12) == pytest.approx(drop, abs=0.06)


def _monopole(points, source, k, q=1e-5):
    """Free-field pressure amplitude of a monopole of volume velocity amplitude q (m³/s)."""
    from acoustic.sources import AIR

    r = np.linalg.norm(points - source, axis=1)
    return 1j * k * AIR.c * AIR.rho * q * np.exp(-1j * k * r) / (4 * np.pi * r)


@pytest.mark.parametrize("kh", [0.05, 0.5, 1.0, 1.5])
def test_iso3744_hemisphere_over_a_rigid_floor_gives_the_image_source_power(kh):
    """A monopole at height h over a rigid plane radiates W0 (1 + sin 2kh / 2kh) into the half
    space (W0 its free-field power): +3 dB as kh -> 0, the interference pattern above."""
    from acoustic.levels import iso3744_microphones, iso3744_power
    from acoustic.sources import AIR

    h = 0.01 if kh < 0.1 else 0.1
    k, q = kh / h, 1e-5
    source = np.array([0.0, 0.0, h])
    w0 = AIR.rho * AIR.c * k**2 * q**2 / (8 * np.pi)
    mics, images = iso3744_microphones(1.0, (0.0, 0.0, 0.0), "hemisphere")
    np.testing.assert_allclose(images[:, 2], -mics[:, 2])
    p = _monopole(mics, source, k, q) + _monopole(images, source, k, q)
    w = iso3744_power(np.abs(p) ** 2 / 2, 1.0, "hemisphere")
    exact = w0 * (1 + np.sin(2 * kh) / (2 * kh))
    # the 10 key positions sample the lobes: measured within 0.011 dB to kh = 1.5
    assert 10 * np.log10(w / exact) == pytest.approx(0.0, abs=0.1)
    if kh < 0.1:
        assert 10 * np.log10(w / w0) == pytest.approx(10 * np.log10(2.0), abs=0.02)
        free, none = iso3744_microphones(1.0, (0.0, 0.0, 0.0), "sphere")
        assert none is None and free.shape == (20, 3)
        # free field: the 20 positions give W0 (measured 1 + 3e-5)
        assert iso3744_power(np.abs(_monopole(free, source, k, q)) ** 2 / 2, 1.0, "sphere") == pytest.approx(w0, rel=1e-3)


def test_iso3744_surface_names_are_checked():
    from acoustic.levels import iso3744_microphones, iso3744_power

    with pytest.raises(ValueError, match="surface"):
        iso3744_microphones(1.0, surface="box")
    with pytest.raises(ValueError, match="surface"):
        iso3744_power(np.ones(10), surface="box")

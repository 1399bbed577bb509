"""acoustic.nc's one-third-octave levels and L_WA (coupling.stages.sound.acoustician_variables)."""

import numpy as np
import pytest

from acoustic.levels import a_weighting_db, third_octave_bands
from coupling.stages.sound import acoustician_variables


def _v(d, name):
    return np.asarray(d[name][1])


def test_third_octaves_carry_the_field_calibration_and_sum_to_the_spectrum():
    f = np.arange(0.0, 60e3 + 1, 500.0)                        # 2 ms segments: 500 Hz bins
    psd = np.stack([np.full(f.size, 1e-12), 1e-10 / (1 + f / 5e3)])   # W/Hz, particles and wall path
    edges = [20.0, 20e3, 50e3]
    ratio = np.array([[1.0, 0.5, 2.0, 1.0], [1.0, 1.0, 1.0, 1.0]])   # (path, band), as k-Wave gives it
    d = acoustician_variables(psd, f, edges, ratio)
    p, ok = _v(d, "third_octave_power"), _v(d, "third_octave_resolved").astype(bool)
    b = third_octave_bands(20.0, 60e3)
    assert np.array_equal(d["third_octave"][1], b["nominal"])
    assert not ok[b["upper"] - b["lower"] < 500.0].any() and np.isnan(p[:, ~ok]).all()
    # a flat particles-path PSD scaled by 0.5 below 20 kHz and 2 between 20 and 50 kHz
    inside = ok & (b["upper"] <= 20e3)
    np.testing.assert_allclose(p[0, inside], 0.5e-12 * (b["upper"] - b["lower"])[inside], rtol=1e-9)
    ultra = ok & (b["lower"] >= 20e3) & (b["upper"] <= 50e3)
    np.testing.assert_allclose(p[0, ultra], 2e-12 * (b["upper"] - b["lower"])[ultra], rtol=1e-9)
    level = _v(d, "third_octave_level")
    np.testing.assert_allclose(level[:, ok], 10 * np.log10(p[:, ok] / 1e-12), rtol=1e-12)
    np.testing.assert_allclose(_v(d, "third_octave_level_a")[:, ok],
                               level[:, ok] + a_weighting_db(b["centre"][ok]), rtol=1e-12)


def test_l_wa_of_a_flat_spectrum_against_quadrature():
    from scipy import integrate
    f = np.linspace(0.0, 30e3, 3001)
    psd = np.stack([np.full(f.size, 1e-12), np.zeros(f.size)])
    d = acoustician_variables(psd, f, [20.0, 20e3])
    want = 10 * np.log10(integrate.quad(lambda x: 1e-12 * 10 ** (a_weighting_db(x) / 10), 20, 20e3,
                                        limit=200)[0] / 1e-12)
    assert float(_v(d, "sound_power_level_a")[0]) == pytest.approx(want, abs=1e-3)
    assert float(_v(d, "sound_power_level_a_total")) == pytest.approx(want, abs=1e-3)
    assert _v(d, "sound_power_level_a")[1] == -np.inf        # a silent path: no level, not an error

"""acoustic.narrowband: the whole-record periodogram against a tone's known amplitude and Parseval."""

import numpy as np
import pytest

from acoustic.narrowband import narrowband_mean_square, narrowband_top

F_DRIVE = 25.0  # Hz: the lowest drive frequency of the paper's states


def tone_record(periods=8, harmonic=3, amplitude=0.7, mean=0.4, samples_per_period=400, noise=0.0, seed=0):
    dt = 1.0 / (F_DRIVE * samples_per_period)
    t = np.arange(periods * samples_per_period) * dt
    x = mean + amplitude * np.sin(2 * np.pi * harmonic * F_DRIVE * t + 0.3)
    return x + noise * np.random.default_rng(seed).standard_normal(t.size), dt


def test_a_drive_harmonic_is_one_bin_holding_its_mean_square():
    x, dt = tone_record()
    f, ms = narrowband_mean_square(x, dt)
    df = f[1] - f[0]
    # 8 whole periods: bins of f/8, at most the f/4 that shows a period-doubled response
    assert df == pytest.approx(F_DRIVE / 8, rel=1e-12) and df <= F_DRIVE / 4
    k = int(np.argmax(ms[1:])) + 1
    assert k == 3 * 8 and f[k] == pytest.approx(3 * F_DRIVE, rel=1e-12)
    assert ms[k] == pytest.approx(0.7**2 / 2, rel=1e-9)       # A^2/2
    assert ms[0] == pytest.approx(0.4**2, rel=1e-9)            # the mean, squared, in the DC bin
    others = np.delete(ms, [0, k])
    assert others.max() < 1e-20                                 # whole periods: no leakage
    assert 10 * np.log10(ms[k]) == pytest.approx(20 * np.log10(0.7 / np.sqrt(2)), abs=1e-6)


def test_the_bins_sum_to_the_broadband_mean_square():
    x, dt = tone_record(noise=0.3, harmonic=5)
    f, ms = narrowband_mean_square(x, dt)
    # Parseval, DC and Nyquist bins included: exact, well inside the 1 % asked of band sums
    assert ms.sum() == pytest.approx(np.mean(x**2), rel=1e-12)
    # several records along an axis at once: the same spectra
    f2, ms2 = narrowband_mean_square(np.stack([x, 2 * x], axis=1), dt, axis=0)
    np.testing.assert_allclose(ms2[:, 0], ms, rtol=1e-12)
    np.testing.assert_allclose(ms2[:, 1], 4 * ms, rtol=1e-12)


def test_top_and_bad_input():
    assert narrowband_top(100.0, 1e5) == 5000.0      # 50 harmonics
    assert narrowband_top(25.0, 1e5) == 2000.0       # at least 2 kHz
    assert narrowband_top(100.0, 3000.0) == 3000.0   # never above the Nyquist frequency
    with pytest.raises(ValueError, match="sample interval"):
        narrowband_mean_square([1.0, 2.0], 0.0)
    with pytest.raises(ValueError, match="at least 2 samples"):
        narrowband_mean_square([1.0], 1e-3)

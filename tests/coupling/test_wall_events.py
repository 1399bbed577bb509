"""Softened wall contacts (coupling.stages.wall_events): impacts compressed back to the Hertz clock,
held contacts kept on the real one, against hand-built force histories and a shaken ball."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coupling.stages.wall_events import WallImpactSeparator

C = 0.01 ** 0.4  # the fast preset's compression


def stream(sep, samples):
    """Push (keys, patches, forces) per DEM sample; return every output sample in order."""
    out = []
    for keys, patches, forces in samples:
        sep.push(keys, patches, forces)
        out += sep.segments()
    rest, valid = sep.finish()
    out += rest
    return np.vstack(out)


def held_sine(n, f0=2.0, f1=1.0, period=300.0):
    return lambda k: f0 + f1 * math.sin(2 * math.pi * k / period)


def test_a_held_contact_stays_on_the_real_clock():
    force = held_sine(1200)
    sep = WallImpactSeparator(3, C, max_samples=10, segment_samples=64)
    # open when the record begins (start unknown, so never an impact) and held throughout
    out = stream(sep, [([5], [1], [force(k)]) for k in range(1200)])
    n = int((1199 - 1) / C)  # output samples inside the pushed record
    t = np.arange(n) * C     # output sample times in DEM samples: the same clock
    # linear interpolation between DEM samples: error at most h^2/8 max|F''|, h = 1 sample
    bound = (2 * math.pi / 300.0) ** 2 / 8
    assert np.abs(out[:n, 1] - np.array([force(x) for x in t])).max() <= bound
    assert sep.held_contacts == 1 and sep.impacts == 0
    assert not out[:, [0, 2]].any()


def test_a_contact_that_starts_inside_the_record_and_lasts_is_held_from_its_start():
    force = held_sine(1200)
    samples = [([], [], [])] * 50 + [([9], [2], [force(k)]) for k in range(50, 1200)]
    sep = WallImpactSeparator(3, C, max_samples=10, segment_samples=64)
    out = stream(sep, samples)
    # no compressed copy of its first samples: the output integral is the input integral
    assert out[:, 2].sum() * C == pytest.approx(sum(force(k) for k in range(50, 1200)), rel=2e-3)
    first = np.flatnonzero(out[:, 2])[0]
    assert abs(first * C - 49) <= 1  # it rises on the real clock, from the sample before its start
    assert sep.held_contacts == 1 and sep.impacts == 0


def test_an_impact_is_compressed_with_its_impulse_kept():
    pulse = [0.3, 1.0, 1.4, 1.0, 0.3]
    samples = [([], [], [])] * 100 + [([4], [0], [p]) for p in pulse] + [([], [], [])] * 200
    sep = WallImpactSeparator(2, C, max_samples=10, segment_samples=32)
    out = stream(sep, samples)
    start = round(100 / C)
    np.testing.assert_allclose(out[start:start + 5, 0], np.array(pulse) / C, rtol=1e-12)
    assert out[:, 0].sum() * C == pytest.approx(sum(pulse), rel=1e-12)  # impulse in DEM sample units
    assert np.count_nonzero(out[:, 0]) == 5 and sep.impacts == 1


def test_the_output_does_not_depend_on_the_segment_length():
    rng = np.random.default_rng(4)
    force = held_sine(900)
    samples = []
    for k in range(900):
        keys, patches, forces = [1], [0], [force(k)]
        if rng.random() < 0.05:  # short impacts at random on patch 1, some overlapping
            keys.append(100 + k), patches.append(1), forces.append(rng.random())
        samples.append((keys, patches, forces))
    # make every impact last 3 samples
    for k in range(len(samples) - 3):
        for key, p, f in zip(*samples[k]):
            if key >= 100 and key == 100 + k:
                for j in (1, 2):
                    samples[k + j][0].append(key), samples[k + j][1].append(p), samples[k + j][2].append(f)
    a = stream(WallImpactSeparator(2, C, max_samples=6, segment_samples=7), samples)
    b = stream(WallImpactSeparator(2, C, max_samples=6, segment_samples=256), samples)
    n = min(len(a), len(b))
    np.testing.assert_allclose(a[:n], b[:n], rtol=0, atol=1e-12)
    assert not a[n:].any() and not b[n:].any()


def test_compression_must_soften():
    with pytest.raises(ValueError, match="compression"):
        WallImpactSeparator(1, 1.0, max_samples=3, segment_samples=8)


def test_a_landing_that_stays_is_split_into_a_compressed_pulse_and_a_held_load():
    from coupling.stages.wall_events import split_landing

    # a ball lands (a half-sine peak of 3 N over 8 samples), rings down to its 1 N load and stays
    landing = [3.0 * math.sin(math.pi * (j + 1) / 9) for j in range(4)]
    history = landing + [2.4, 1.6, 1.0, 1.05, 1.1] + [1.1] * 40
    pulse, load = split_landing(np.array(history))
    assert len(pulse) == 7                       # through the peak down to the first minimum
    assert pulse[0] == pytest.approx(history[0]) and pulse[-1] == 0.0
    np.testing.assert_allclose(load[:7], np.linspace(0.0, 1.0, 7), atol=1e-15)
    np.testing.assert_allclose(load[7:], history[7:])
    np.testing.assert_allclose(np.concatenate([pulse, np.zeros(len(history) - 7)]) + load, history)

    samples = [([], [], [])] * 30 + [([3], [1], [f]) for f in history] + [([], [], [])] * 40
    sep = WallImpactSeparator(2, C, max_samples=12, segment_samples=16)
    out = stream(sep, samples)
    assert sep.held_contacts == 1 and sep.impacts == 0
    # the pulse sits compressed at the contact's start, the load follows on the real clock, and
    # together they keep the contact's impulse
    start = round(30 / C)
    t = (start + np.arange(7)) * C  # those output samples' times, in DEM samples
    held = np.interp(t, 30 + np.arange(len(load)), load, left=0.0)
    np.testing.assert_allclose(out[start:start + 7, 1], pulse / C + held, rtol=1e-12, atol=1e-12)
    assert out[:, 1].sum() * C == pytest.approx(sum(history), rel=5e-3)

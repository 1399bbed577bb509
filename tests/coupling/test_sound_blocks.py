"""The sound recorder's block path against its one-sample-at-a-time path: the same numbers, bit for bit.

``WallImpactSeparator.push_block`` against ``push`` on a synthetic contact stream built to hold
every case the separator tells apart (impacts, held contacts with and without a landing, contacts
open when the record begins or at its end, several contacts on one patch at once), and
``SoundRecorder`` with ``block`` > 1 against ``block = 1`` on a shaken bed of 60 balls, where the
DEM reorders its rows at every neighbour-list rebuild: the acoustic.nc dataset must be identical.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from coupling.stages.wall_events import WallImpactSeparator

C = 0.01 ** 0.4  # the fast preset's compression
PATCHES = 7


def contact_stream(seed: int, samples: int = 1500, keys: int = 40):
    """Per DEM sample (keys, patches, forces): each key switches between absent and present runs
    of random lengths (short ones are impacts, long ones held), on a few patches shared by all."""
    rng = np.random.default_rng(seed)
    state = {k: (bool(rng.random() < 0.5), int(rng.integers(1, 30))) for k in range(keys)}
    home = {k: int(rng.integers(PATCHES)) for k in range(keys)}
    out = []
    for s in range(samples):
        ks, ps, fs = [], [], []
        for k in rng.permutation(keys).tolist():  # a sample's own order changes from sample to sample
            on, left = state[k]
            if on:
                ks.append(k)
                ps.append(home[k] if rng.random() < 0.9 else int(rng.integers(PATCHES)))  # sliding across
                fs.append(float(rng.random() * (1 + s % 7)))
            left -= 1
            if left <= 0:
                on = not on
                left = int(rng.integers(1, 40 if on else 15))
            state[k] = (on, left)
        out.append((ks, ps, fs))
    return out


def per_sample(stream, **kw):
    sep = WallImpactSeparator(PATCHES, C, **kw)
    segs = []
    for x in stream:
        sep.push(*x)
        segs += sep.segments()
    rest, valid = sep.finish()
    return sep, np.vstack(segs + rest), valid


def in_blocks(stream, sizes, **kw):
    sep = WallImpactSeparator(PATCHES, C, **kw)
    segs, i = [], 0
    while i < len(stream):
        chunk = stream[i:i + next(sizes)]
        sample = np.concatenate([np.full(len(c[0]), j) for j, c in enumerate(chunk)]).astype(int)
        flat = [sum((c[m] for c in chunk), []) for m in range(3)]
        sep.push_block(sample, *flat, len(chunk))
        segs += sep.segments()
        i += len(chunk)
    rest, valid = sep.finish()
    return sep, np.vstack(segs + rest), valid


@pytest.mark.parametrize("kw", [dict(max_samples=10, segment_samples=64),
                                dict(max_samples=3, segment_samples=50, split_landings=False)])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_block_push_gives_the_per_sample_segments_bit_for_bit(seed, kw):
    stream = contact_stream(seed)
    # the stream exercises what could go wrong: many contacts pressing one patch at once (the
    # order of their additions sets the last bits), and both kinds of contact
    per_cell = np.bincount([s * PATCHES + p for s, (_, ps, _) in enumerate(stream) for p in ps])
    assert per_cell.max() >= 8
    ref, want, valid = per_sample(stream, **kw)
    assert ref.impacts > 100 and ref.held_contacts > 100
    rng = np.random.default_rng(seed + 10)
    sizes = iter(lambda: int(rng.integers(1, 90)), None)  # blocks of 1 to 89 samples, at random
    got_sep, got, got_valid = in_blocks(stream, sizes, **kw)
    assert got.shape == want.shape and got_valid == valid
    assert np.array_equal(got, want)
    assert (got_sep.impacts, got_sep.held_contacts) == (ref.impacts, ref.held_contacts)


@pytest.mark.parametrize("wall_model", ["plate", "modal"])
def test_the_block_recorder_writes_the_per_sample_acoustic_dataset(wall_model):
    sys.path.insert(0, str(Path(__file__).parent))
    from test_pipeline import small_case
    from coupling.case import resolve_case
    from coupling.stages.dem import run_dem, step_plan
    from coupling.stages.sound import SoundRecorder, acoustic_dataset

    c = small_case("blocks")
    c["case"]["physics"] = ["dem", "acoustic"]
    c["drive"].update(transient_periods=1, analysis_periods=1)  # Γ 3: balls resting on the bottom, others landing
    c["acoustic"] = {"wall_model": wall_model}
    case = resolve_case(c)
    dt = step_plan(case).time_step
    recs = [SoundRecorder(case, dt, block=b) for b in (1, 64, 7)]

    def both(f):
        for r in recs:
            r(f)

    dem = run_dem(case, on_forces=both, force_every=recs[0].plan.every)
    assert dem.sim.rebuilds > 2  # the rows were reordered inside blocks
    window = dem.sim.time  # any window: the same for all
    sets = []
    for r in recs:
        r.flush()
        sets.append(acoustic_dataset(case, r, window, {}))
    ref = recs[0]
    assert ref.segments > 1 and ref.separator.impacts > 0 and ref.separator.held_contacts > 0
    assert ref.particles.sum() > 0 and ref.wall_f2.sum() > 0
    for r, ds in zip(recs[1:], sets[1:]):
        assert np.array_equal(r.particles, ref.particles) and np.array_equal(r.wall_f2, ref.wall_f2)
        assert np.array_equal(r.column_sum, ref.column_sum)  # the narrow band's mean force distribution
        xr.testing.assert_identical(ds, sets[0])

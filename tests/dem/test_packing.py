"""Beds from the settled-bed cache (dem.packing).

A bed is keyed by everything that shapes it, its settling tolerance and time budget included,
and a bed that never came to rest is not stored.
"""

import numpy as np

from dem.model import Container, Drive, Elastic, Friction, build_model, rayleigh_time
from dem.packing import bed_key, settled_bed

R = 1.0e-3
STEEL = Elastic(7800.0, 2.06e11, 0.3)
PMMA = Elastic(1190.0, 1.204e9, 0.37)


# ---------------------------------------------------------------- settled-bed cache
def small_model(n=20, scale=0.01):
    fr = Friction(0.92, 0.3, 0.01)
    return build_model(np.full(n, R), STEEL, PMMA, fr, fr, Container(4e-3, 0.02, False), Drive(0.0, 0.0),
                       0.2 * rayleigh_time(R, STEEL, scale), stiffness_scale=scale)


def test_bed_key_includes_settle_tolerance_and_time():
    m = small_model()
    keys = {bed_key(m, 1, tolerance=1e-5, max_time=0.5), bed_key(m, 1, tolerance=1e-5, max_time=1e-3),
            bed_key(m, 1, tolerance=1e-4, max_time=0.5), bed_key(m, 2, tolerance=1e-5, max_time=0.5)}
    assert len(keys) == 4
    assert bed_key(m, 1, tolerance=1e-5, max_time=0.5) == bed_key(small_model(), 1, tolerance=1e-5, max_time=0.5)


def test_a_bed_stopped_before_rest_is_neither_stored_nor_reused(tmp_path):
    """Settled for 1 ms the bed is not quiescent: the run that made it gets it (its report
    says so) but the cache stays empty, and a default settle does its own, which is stored
    and then reused. (A 1 ms bed reused by a default run was 3.3 % off in input power.)"""
    m = small_model()
    x_short, short = settled_bed(m, 1, cache_dir=tmp_path, max_time=1e-3)
    assert short["quiescent"] is False and short["cached"] is None
    assert list(tmp_path.iterdir()) == []
    x_full, full = settled_bed(m, 1, cache_dir=tmp_path)
    assert full["quiescent"] is True and full["cached"] is None  # settled anew, not the 1 ms bed
    assert full["soft"]["time"] > 10 * short["soft"]["time"]
    assert not np.array_equal(x_full, x_short)
    stored = list(tmp_path.glob("*.npz"))
    assert len(stored) == 1
    x_again, again = settled_bed(m, 1, cache_dir=tmp_path)
    assert again["cached"] == str(stored[0])
    np.testing.assert_array_equal(x_again, x_full)

"""dem.force_rows: a force sample's rows into a float32 record, against the NumPy formula it replaces."""

import numpy as np
import pytest

from dem.force_rows import RowWriter


def sample(rng, n):
    force = rng.standard_normal((n, 3)) * 10.0 ** rng.uniform(-8, 2, (n, 1))  # many decades, as in a bed
    force[rng.random(n) < 0.3] = 0.0  # balls in flight
    mass = rng.uniform(1e-6, 1e-4, n)
    ids = rng.permutation(n).astype(np.int32)  # the DEM's cell-sorted row order
    return force, mass, ids


def test_rows_are_the_numpy_bits_in_particle_order():
    rng = np.random.default_rng(7)
    n, c = 1000, 0.01 ** 0.4
    out = np.zeros((5, n, 3), dtype=np.float32)
    want = np.zeros_like(out)
    write = RowWriter(out)
    for row in (0, 3, 4):
        force, mass, ids = sample(rng, n)
        write(row, force, mass, ids, c)
        want[row, ids] = force / (mass[:, None] * c)
    assert np.array_equal(out.view(np.uint32), want.view(np.uint32))  # bits, signed zeros included
    assert not out[[1, 2]].any()  # the other rows untouched


def test_the_same_arrays_rewritten_in_place_are_read_anew():
    # the DEM hands out views of buffers each step overwrites: the writer keeps their aliases
    rng = np.random.default_rng(8)
    n = 200
    force, mass, ids = sample(rng, n)
    out = np.zeros((2, n, 3), dtype=np.float32)
    write = RowWriter(out)
    write(0, force, mass, ids, 1.0)
    force[:] = rng.standard_normal((n, 3))
    ids[:] = rng.permutation(n)
    write(1, force, mass, ids, 1.0)
    want = np.zeros_like(out[1])
    want[ids] = force / mass[:, None]
    assert np.array_equal(out[1], want)


def test_a_record_buffer_must_be_float32_rows_of_three():
    with pytest.raises(ValueError):
        RowWriter(np.zeros((4, 10, 3)))
    with pytest.raises(ValueError):
        RowWriter(np.zeros((4, 10, 3), dtype=np.float32)[:, ::2])

"""Force samples into a record: each particle's contact force over a scaled mass, as float32 rows.

A recorder that keeps the contact accelerations of every particle at every force sample (the
sound stage: coupling.stages.sound) writes N x 3 numbers per sample. In NumPy that is a
division, a cast and a scatter by particle index, ~10 ns per number; :func:`scaled_rows` does
it in one Warp kernel on the CPU, straight into the record's buffer, in original particle order:

    out[row, ids[i], :] = float32(force[i] / (mass[i] * scale))

with the division in float64, as ``force / (mass[:, None] * scale)`` then a float32 cast gives
in NumPy, so the numbers are the same bits. It only reads the sample (ForceSample's arrays, or
any NumPy arrays of those shapes): the DEM's state is not touched.
"""

from __future__ import annotations

import numpy as np
import warp as wp

from . import warp_init

wp.set_module_options({"enable_backward": False})


@wp.kernel
def _scaled_rows(force: wp.array2d(dtype=wp.float64), mass: wp.array(dtype=wp.float64),
                 ids: wp.array(dtype=wp.int32), scale: wp.float64, at: wp.array(dtype=wp.int32),
                 out: wp.array3d(dtype=wp.float32)):
    i = wp.tid()
    row = at[0]
    m = mass[i] * scale
    p = ids[i]
    for k in range(3):
        out[row, p, k] = wp.float32(force[i, k] / m)


class RowWriter:
    """Writes rows of ``out`` (a C-contiguous float32 NumPy array, (rows, N, 3)) on the CPU."""

    def __init__(self, out: np.ndarray):
        if out.dtype != np.float32 or out.ndim != 3 or out.shape[2] != 3 or not out.flags.c_contiguous:
            raise ValueError("out must be a C-contiguous float32 array of shape (rows, N, 3)")
        warp_init.init("cpu")
        self.out_np = out
        self.out = wp.array(out, dtype=wp.float32, device="cpu", copy=False)
        self._wrapped = {}  # name -> (NumPy array, its Warp alias): the DEM's views last until a rebuild
        # the row goes through an array the host writes in place, so the launch's arguments stay
        # the same from sample to sample and it is packed once (dem.simulation._replay: a plain
        # wp.launch costs more than the kernel for a small bed)
        self._at = wp.zeros(1, dtype=wp.int32, device="cpu")
        self._at_view = self._at.numpy()
        self._cmd, self._key = None, None

    def _alias(self, name, a, convert):
        hit = self._wrapped.get(name)
        if hit is None or hit[0] is not a:
            hit = self._wrapped[name] = (a, convert(a))
        return hit[1]

    def __call__(self, row: int, force: np.ndarray, mass: np.ndarray, ids: np.ndarray, scale: float):
        """out[row, ids[i]] = float32(force[i] / (mass[i] * scale)) for every row i of the sample."""
        n = len(ids)
        as_wp = lambda dtype, shape: (lambda a: wp.array(np.ascontiguousarray(np.asarray(a, dtype=dtype).reshape(shape)),
                                                        device="cpu", copy=False))
        f = self._alias("force", force, as_wp(np.float64, (n, 3)))
        m = self._alias("mass", mass, as_wp(np.float64, (n,)))
        i = self._alias("ids", ids, as_wp(np.int32, (n,)))
        key = (f, m, i, float(scale))
        if self._cmd is None or any(a is not b for a, b in zip(key[:3], self._key[:3])) or key[3] != self._key[3]:
            from .simulation import _replay
            self._cmd = _replay(wp.launch(_scaled_rows, n, inputs=[f, m, i, float(scale), self._at, self.out],
                                          device="cpu", record_cmd=True))
            self._key = key
        self._at_view[0] = row
        self._cmd.launch()

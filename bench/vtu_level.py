"""The ParaView frame writer at zlib level 6 (meshio's default) and 1 (coupling.output.vtu): time and size.

For each frames.nc given (a run folder's), every frame is written as ``particles.pvd`` writes
it, at both levels, in 3 interleaved rounds: the least CPU time of a round and the files' total
size per level, and whether the files read back to the same point data.

Usage: python bench/vtu_level.py out/.../frames.nc [more frames.nc]
"""

from __future__ import annotations

import os
from pathlib import Path
import sys
import tempfile
import time

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import meshio  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from coupling.output import vtu  # noqa: E402


def main(paths):
    for src in paths:
        frames = xr.load_dataset(src)
        nf = frames.sizes.get("frame", 1)
        d = tempfile.mkdtemp()
        res = {}
        for _ in range(3):
            for level in (6, 1):
                t, size = time.process_time(), 0
                for k in range(nf):
                    p = vtu._write(vtu._frame_mesh(frames, k), os.path.join(d, f"l{level}_{k}.vtu"), level=level)
                    size += os.path.getsize(p)
                res.setdefault(level, []).append((time.process_time() - t, size))
        same = True
        for k in range(nf):
            a, b = (meshio.read(os.path.join(d, f"l{lv}_{k}.vtu")) for lv in (6, 1))
            same &= np.array_equal(a.points, b.points) and all(
                np.array_equal(a.point_data[key], b.point_data[key]) for key in a.point_data)
        print(f"{src}: {nf} frames of {frames.sizes['particle']} particles; " + "; ".join(
            f"level {lv}: {min(r[0] for r in v):.3f} s CPU, {v[0][1] / 1e6:.2f} MB" for lv, v in res.items())
            + f"; same point data: {same}")


if __name__ == "__main__":
    main(sys.argv[1:])

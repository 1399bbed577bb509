"""The DEM kernels build for a GPU (sm_90, the H100/H200 class) with Warp's bundled NVRTC.

No GPU is needed: the modules are generated and compiled ahead of time to CUBINs, which
catches CPU-only constructs in the kernels. Running them on a GPU is not checked here.
Skipped where this Warp build has no CUDA compiler.
"""

import pytest
import warp as wp

from dem import air as AIR, kernels as K, neighbors as NB, simulation as S

ARCH = 90


@pytest.mark.skipif(ARCH not in wp.get_cuda_supported_archs(), reason="no NVRTC for sm_90 in this Warp build")
def test_every_dem_module_compiles_for_sm90(tmp_path):
    modules = [k.module for heat in (False, True) for k in K.step_kernels(heat)]
    modules += [k.module for k in K.step_kernels(False, True)]  # with the air's drag
    modules += [NB.build_pairs.module, S._iota.module, AIR.packing_fraction.module]
    for m in modules:
        files = wp.compile_aot_module(m, arch=ARCH, module_dir=tmp_path)
        assert files and all(f.suffix == ".cubin" and f.stat().st_size > 0 for f in files), m.name

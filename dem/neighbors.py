"""Verlet neighbour list: cell binning, particles sorted by cell, a half pair list with a skin.

The list is rebuilt when any particle has moved more than half the skin since the last build
(the particle kernel raises a flag; a look-ahead term lets a GPU check the flag only every few
steps). At each rebuild the particles are re-ordered by cell so that neighbours sit close in
memory, and the tangential spring of every pair that survives is carried over from the old list.
"""

import warp as wp

# nothing here is differentiated: skipping the adjoints halves compile time. Unrolled, the
# 3 x 3 x 3 cell loops of build_pairs made 27 copies of its search (380 kB of C++, most of
# the compiling a first run does); rolled (53 kB) they run in the same order, the same bits
wp.set_module_options({"enable_backward": False, "max_unroll": 1})

ZERO = wp.constant(wp.float64(0.0))


@wp.kernel
def cell_keys(x: wp.array(dtype=wp.vec3d), origin: wp.vec3d, inv_h: wp.float64, dims: wp.vec3i,
              keys: wp.array(dtype=wp.int32), vals: wp.array(dtype=wp.int32)):
    i = wp.tid()
    q = (x[i] - origin) * inv_h
    # clamping never separates true neighbours: it only merges far cells at the domain edge
    cx = wp.clamp(int(wp.floor(q[0])), 0, dims[0] - 1)
    cy = wp.clamp(int(wp.floor(q[1])), 0, dims[1] - 1)
    cz = wp.clamp(int(wp.floor(q[2])), 0, dims[2] - 1)
    keys[i] = (cz * dims[1] + cy) * dims[0] + cx
    vals[i] = i


@wp.kernel
def cell_bounds(keys: wp.array(dtype=wp.int32), n: int, start: wp.array(dtype=wp.int32),
                end: wp.array(dtype=wp.int32)):
    k = wp.tid()
    c = keys[k]
    if k == 0:
        start[c] = k
    elif keys[k - 1] != c:
        start[c] = k
    if k == n - 1:
        end[c] = k + 1
    elif keys[k + 1] != c:
        end[c] = k + 1


@wp.kernel
def gather_vec3(src: wp.array(dtype=wp.vec3d), perm: wp.array(dtype=wp.int32), dst: wp.array(dtype=wp.vec3d)):
    k = wp.tid()
    dst[k] = src[perm[k]]


@wp.kernel
def gather_f64(src: wp.array(dtype=wp.float64), perm: wp.array(dtype=wp.int32), dst: wp.array(dtype=wp.float64)):
    k = wp.tid()
    dst[k] = src[perm[k]]


@wp.kernel
def gather_i32(src: wp.array(dtype=wp.int32), perm: wp.array(dtype=wp.int32), dst: wp.array(dtype=wp.int32)):
    k = wp.tid()
    dst[k] = src[perm[k]]


@wp.kernel
def gather_rows_vec4(src: wp.array2d(dtype=wp.vec4d), perm: wp.array(dtype=wp.int32),
                     dst: wp.array2d(dtype=wp.vec4d)):
    k, c = wp.tid()
    dst[k, c] = src[perm[k], c]


@wp.kernel
def gather_rows_f64(src: wp.array2d(dtype=wp.float64), perm: wp.array(dtype=wp.int32),
                    dst: wp.array2d(dtype=wp.float64)):
    k, c = wp.tid()
    dst[k, c] = src[perm[k], c]


@wp.func
def cell_of(key: int, dims: wp.vec3i) -> wp.vec3i:
    cx = key % dims[0]
    r = key // dims[0]
    return wp.vec3i(cx, r % dims[1], r // dims[1])


@wp.kernel
def build_pairs(x: wp.array(dtype=wp.vec3d), radius: wp.array(dtype=wp.float64),
                keys: wp.array(dtype=wp.int32), cstart: wp.array(dtype=wp.int32),
                cend: wp.array(dtype=wp.int32), dims: wp.vec3i, skin: wp.float64, fill: int,
                counts: wp.array(dtype=wp.int32), starts: wp.array(dtype=wp.int32),
                pair_i: wp.array(dtype=wp.int32), pair_j: wp.array(dtype=wp.int32),
                perm: wp.array(dtype=wp.int32), old_start: wp.array(dtype=wp.int32),
                old_j: wp.array(dtype=wp.int32), old_hist: wp.array(dtype=wp.vec4d),
                hist: wp.array(dtype=wp.vec4d)):
    """Count (fill == 0) or write (fill == 1) the pairs (a, b > a) within contact + skin.

    When writing, the spring history of (a, b) is looked up in the old list, which (displacement and stiffness) is a CSR
    by the old index of the first body: ``perm`` maps new to old indices.
    """
    a = wp.tid()
    xa = x[a]
    ra = radius[a]
    c = cell_of(keys[a], dims)
    out = int(0)
    if fill != 0:
        out = starts[a]
    for dz in range(-1, 2):
        cz = c[2] + dz
        if cz < 0 or cz >= dims[2]:
            continue
        for dy in range(-1, 2):
            cy = c[1] + dy
            if cy < 0 or cy >= dims[1]:
                continue
            for dx in range(-1, 2):
                cx = c[0] + dx
                if cx < 0 or cx >= dims[0]:
                    continue
                cell = (cz * dims[1] + cy) * dims[0] + cx
                for b in range(cstart[cell], cend[cell]):
                    if b <= a:
                        continue
                    d = x[b] - xa
                    cut = ra + radius[b] + skin
                    if wp.dot(d, d) < cut * cut:
                        if fill != 0:
                            pair_i[out] = a
                            pair_j[out] = b
                            oa = perm[a]
                            ob = perm[b]
                            lo = wp.min(oa, ob)
                            hi = wp.max(oa, ob)
                            h = wp.vec4d()
                            for q in range(old_start[lo], old_start[lo + 1]):
                                if old_j[q] == hi:
                                    h = old_hist[q]
                                    # the old pair stored (lo, hi); flip the displacement (not
                                    # the stiffness) if the roles swapped
                                    if oa != lo:
                                        h = wp.vec4d(-h[0], -h[1], -h[2], h[3])
                            hist[out] = h
                        out += 1
    if fill == 0:
        counts[a] = out


@wp.kernel
def csr_bounds(keys: wp.array(dtype=wp.int32), n_keys: int, start: wp.array(dtype=wp.int32)):
    """start[c] = first index k with keys[k] >= c, for sorted keys (start has n_cells+1 slots)."""
    k = wp.tid()
    c = keys[k]
    prev = int(-1)
    if k > 0:
        prev = keys[k - 1]
    for q in range(prev + 1, c + 1):
        start[q] = k
    if k == n_keys - 1:
        for q in range(c + 1, start.shape[0]):
            start[q] = n_keys

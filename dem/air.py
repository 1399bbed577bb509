"""Drag of the interstitial air on the balls (docs/physics.md §3b), written as Warp functions.

The air moves with the container as a rigid body (closed cup, incompressible air, no flow of
its own): its velocity is the container's, v_c(t) e_z. A ball moving at v relative to it
feels the drag of a packed or dilute bed at the local voidage ε = 1 − φ:

``di_felice``  F = 3π μ d (1 + 0.15 Re^0.687) ε^(−χ) w   (Re < 1000; Cd = 0.44 above)
               χ = 3.7 − 0.65 exp(−(1.5 − log10 Re)² / 2)
``ergun``      ε < 0.8: F = (π d³ / 6) [150 μ (1 − ε) / (ε² d²) + 1.75 ρ |w| / (ε d)] w  (Ergun)
               ε ≥ 0.8: F = 3π μ d (1 + 0.15 Re^0.687) ε^(−3.65) w                  (Wen–Yu)

with w = v_air − v the slip, d the ball's diameter, Re = ρ d ε |w| / μ the Reynolds number of
the superficial slip ε |w|. Both are the *whole* force of the air on a ball: the drag of the
correlations (Di Felice's f_d, Gidaspow's β) divided by ε, which adds the part of the
pressure gradient that holds the air against that drag (ε ∇p = n f_d) and that acts on the
ball's volume too; so a fixed bed's forces sum to the Ergun pressure drop, and ε → 1 gives
the single ball's Schiller–Naumann drag (Di Felice's own single-ball Cd, Dallavalle's, is
4 % off Stokes; Schiller–Naumann is used instead). Buoyancy (ρ_air / ρ_ball ≈ 5e-4 for
glass) is left out.

The local packing fraction φ is estimated at each neighbour-list rebuild on a coarse grid of
nodes every ``NODE_CELLS`` list cells (spacing L = 2h ≈ 2.2 d, h = 2 r_max + skin), by
cloud-in-cell weights both ways (``node_volumes``, then ``packing_fraction``):

    φ_full(x_i) = Σ_n w_n(x_i) S_n / Σ_n w_n(x_i) M_n,   S_n = Σ_b w_n(x_b) V_b,

w_n the trilinear tent of node n, M_n the tent's volume inside the region the ball centres
are counted in (the container inset by half the mean radius, ``WALL_INSET``), so a bed against
a wall reads about as in the bulk.
Ball i's own volume is in φ_full with the weight s_i = V_i Σ_n w_n² / Σ_n w_n M_n (0.015 in the
bulk); the estimate keeps of it what a hard-sphere fluid's structure keeps at long
wavelengths, S(0) = (1 − φ)⁴ / (1 + 2φ)² (Carnahan–Starling: 1 for a lone ball, 0.005 in a
dense bed) at the other balls' φ_full − s_i: φ = φ_full − s_i S(φ_full − s_i). A lone ball
reads 0; a lattice commensurate with the grid
reads its packing fraction exactly; the free surface of a bed is smeared over about L. Between
rebuilds no ball moves more than half the skin, so φ lags the bed by less than that. Both
kernels gather (no atomics), so the sums are the same on any device.
"""

import math

import warp as wp

wp.set_module_options({"enable_backward": False, "max_unroll": 1})

DRAG_LAWS = ("off", "di_felice", "ergun")
OFF, DI_FELICE, ERGUN = range(3)

# φ is capped where a voidage law would divide by nothing: beyond a face-centred crystal's
# 0.74 no sphere packing goes, so the cap only bounds the estimate's overshoot
MAX_PACKING_FRACTION = 0.74
# Gidaspow's switch from Ergun to Wen–Yu
WEN_YU_VOIDAGE = 0.8
# the coarse grid's node spacing, in neighbour-list cells, and the quadrature points per
# direction of a node's reach (even: the tent's kink falls on a line of the midpoint grid)
NODE_CELLS = 2
QUAD = 16
# The region ball centres are counted in: the cup inset by this many mean radii. A layer of
# balls against a flat wall spans from the wall to half a layer spacing beyond its centres, so
# counting from r/2 makes it read as the bulk (a stacked bed of 22 layers at φ 0.672: bottom
# layer 0.686, mid-depth 0.665; inset by r, the bottom layer read 0.772)
WALL_INSET = 0.5
NQ = wp.constant(QUAD)
QUAD_STEP = wp.constant(wp.float64(2.0 / QUAD))  # (Warp's float64() of an int constant retypes it)

ZERO = wp.constant(wp.float64(0.0))
ONE = wp.constant(wp.float64(1.0))
PI = wp.constant(wp.float64(math.pi))
INV_LN10 = wp.constant(wp.float64(1.0 / math.log(10.0)))


@wp.struct
class Air:
    law: int                # DI_FELICE or ERGUN
    density: wp.float64     # kg/m³
    viscosity: wp.float64   # Pa s


def air_params(law: str, density: float, viscosity: float) -> Air:
    a = Air()
    a.law = DRAG_LAWS.index(law)
    a.density = float(density)
    a.viscosity = float(viscosity)
    return a


@wp.func
def schiller_naumann(re: wp.float64, ln_re: wp.float64) -> wp.float64:
    """Cd Re / 24 of a single sphere (Schiller–Naumann; Newton's Cd = 0.44 above Re 1000)."""
    if re < wp.float64(1000.0):
        return ONE + wp.float64(0.15) * wp.exp(wp.float64(0.687) * ln_re)
    return wp.float64(0.44 / 24.0) * re


@wp.func
def air_force(w: wp.vec3d, d: wp.float64, phi: wp.float64, air: Air) -> wp.vec3d:
    """Force of the air on a ball of diameter d at slip w = v_air − v and packing fraction φ."""
    s = wp.length(w)
    if s == ZERO:
        return wp.vec3d(ZERO, ZERO, ZERO)
    eps = ONE - wp.min(phi, wp.float64(MAX_PACKING_FRACTION))
    mu = air.viscosity
    re = air.density * d * eps * s / mu
    ln_re = wp.log(re)  # one logarithm serves every power of Re (a fifth of the step's cost less)
    stokes = wp.float64(3.0) * PI * mu * d
    if air.law == DI_FELICE:
        lg = wp.float64(1.5) - ln_re * INV_LN10
        chi = wp.float64(3.7) - wp.float64(0.65) * wp.exp(wp.float64(-0.5) * lg * lg)
        return (stokes * schiller_naumann(re, ln_re) * wp.exp(-chi * wp.log(eps))) * w
    if eps < wp.float64(WEN_YU_VOIDAGE):
        vol = PI * d * d * d / wp.float64(6.0)
        return (vol * (wp.float64(150.0) * mu * (ONE - eps) / (eps * eps * d * d)
                       + wp.float64(1.75) * air.density * s / (eps * d))) * w
    return (stokes * schiller_naumann(re, ln_re) * wp.pow(eps, wp.float64(-3.65))) * w


@wp.func
def tent_cdf(u: wp.float64, L: wp.float64) -> wp.float64:
    # ∫_{-L}^{u} (1 − |t| / L) dt for |u| ≤ L
    if u <= ZERO:
        return wp.float64(0.5) * (L + u) * (L + u) / L
    return L - wp.float64(0.5) * (L - u) * (L - u) / L


@wp.func
def tent_mass(lo: wp.float64, hi: wp.float64, L: wp.float64) -> wp.float64:
    """∫ (1 − |u| / L)+ du over [lo, hi] (u from the node)."""
    a = wp.clamp(lo, -L, L)
    b = wp.clamp(hi, -L, L)
    if b <= a:
        return ZERO
    return tent_cdf(b, L) - tent_cdf(a, L)


@wp.func
def node_of(q: wp.float64, n: int) -> int:
    return wp.clamp(int(wp.floor(q)), 0, n - 2)


@wp.kernel
def node_reach_xy(origin: wp.vec3d, h: wp.float64, nc: int, nodes: wp.vec3i, rc: wp.float64, inset: wp.float64,
                  reach_xy: wp.array(dtype=wp.float64)):
    """Area of each node column's tent inside the counted region's cross-section (a disc of
    radius rc − inset), in quadrature cells: the midpoint rule on a grid whose lines hold the tent's kinks (exact
    away from the side wall). The grid's x and y do not move with the container, so the
    simulation computes these once."""
    k = wp.tid()
    ix = k % nodes[0]
    iy = k // nodes[0]
    L = wp.float64(nc) * h
    cx = origin[0] + L * wp.float64(ix)
    cy = origin[1] + L * wp.float64(iy)
    rin2 = (rc - inset) * (rc - inset)
    step = QUAD_STEP * L
    mxy = ZERO
    for qy in range(NQ):
        uy = -L + (wp.float64(qy) + wp.float64(0.5)) * step
        for qx in range(NQ):
            ux = -L + (wp.float64(qx) + wp.float64(0.5)) * step
            px = cx + ux
            py = cy + uy
            if px * px + py * py < rin2:
                mxy += (ONE - wp.abs(ux) / L) * (ONE - wp.abs(uy) / L)
    reach_xy[k] = mxy  # in units of the quadrature cell, step²


@wp.kernel
def node_volumes(x: wp.array(dtype=wp.vec3d), radius: wp.array(dtype=wp.float64),
                 cstart: wp.array(dtype=wp.int32), cend: wp.array(dtype=wp.int32), dims: wp.vec3i,
                 origin: wp.vec3d, h: wp.float64, nc: int, nodes: wp.vec3i, z_bottom: wp.float64,
                 height: wp.float64, lid: int, inset: wp.float64, reach_xy: wp.array(dtype=wp.float64),
                 solid: wp.array(dtype=wp.float64), reach: wp.array(dtype=wp.float64)):
    """Each node's tent-weighted ball volume (``solid``) and the tent's volume inside the region
    ball centres are counted in (``reach``: the container inset by ``inset``; its cross-section
    part from ``node_reach_xy``, its height part exact).

    A node gathers from the fine cells under its tent (no atomics: the same sums on any device).
    """
    k = wp.tid()
    ix = k % nodes[0]
    r = k // nodes[0]
    iy = r % nodes[1]
    iz = r // nodes[1]
    L = wp.float64(nc) * h
    node = origin + L * wp.vec3d(wp.float64(ix), wp.float64(iy), wp.float64(iz))
    total = ZERO
    for cz in range(wp.max(nc * (iz - 1), 0), wp.min(nc * (iz + 1), dims[2])):
        for cy in range(wp.max(nc * (iy - 1), 0), wp.min(nc * (iy + 1), dims[1])):
            for cx in range(wp.max(nc * (ix - 1), 0), wp.min(nc * (ix + 1), dims[0])):
                cell = (cz * dims[1] + cy) * dims[0] + cx
                for b in range(cstart[cell], cend[cell]):
                    u = (x[b] - node) / L
                    w = (wp.max(ONE - wp.abs(u[0]), ZERO) * wp.max(ONE - wp.abs(u[1]), ZERO)
                         * wp.max(ONE - wp.abs(u[2]), ZERO))
                    rb = radius[b]
                    total += w * rb * rb * rb
    solid[k] = wp.float64(4.0 / 3.0 * math.pi) * total
    top = z_bottom + wp.float64(1.0e30)
    if lid != 0:
        top = z_bottom + height - inset
    mz = tent_mass(z_bottom + inset - node[2], top - node[2], L)
    step = QUAD_STEP * L
    reach[k] = mz * reach_xy[iy * nodes[0] + ix] * step * step


@wp.kernel
def packing_fraction(x: wp.array(dtype=wp.vec3d), radius: wp.array(dtype=wp.float64),
                     origin: wp.vec3d, h: wp.float64, nc: int, nodes: wp.vec3i,
                     solid: wp.array(dtype=wp.float64), reach: wp.array(dtype=wp.float64),
                     phi: wp.array(dtype=wp.float64)):
    """φ of each ball from the 8 nodes around it, less its own part times S(φ) (module docstring)."""
    a = wp.tid()
    xa = x[a]
    ra = radius[a]
    L = wp.float64(nc) * h
    q = (xa - origin) / L
    i0 = node_of(q[0], nodes[0])
    j0 = node_of(q[1], nodes[1])
    k0 = node_of(q[2], nodes[2])
    num = ZERO
    den = ZERO
    own = ZERO
    for dk in range(2):
        for dj in range(2):
            for di in range(2):
                wx = wp.max(ONE - wp.abs(q[0] - wp.float64(i0 + di)), ZERO)
                wy = wp.max(ONE - wp.abs(q[1] - wp.float64(j0 + dj)), ZERO)
                wz = wp.max(ONE - wp.abs(q[2] - wp.float64(k0 + dk)), ZERO)
                w = wx * wy * wz
                n = ((k0 + dk) * nodes[1] + (j0 + dj)) * nodes[0] + (i0 + di)
                num += w * solid[n]
                den += w * reach[n]
                own += w * w
    den = wp.max(den, wp.float64(1e-3) * L * L * L)
    full = num / den
    self_part = wp.float64(4.0 / 3.0 * math.pi) * ra * ra * ra * own / den
    # hard spheres' S(0) (Carnahan–Starling) at the others' packing fraction: 1 for a lone ball
    # (which then reads exactly 0), ~0.005 in a dense bed
    others = wp.max(full - self_part, ZERO)
    s0 = wp.pow(ONE - others, wp.float64(4.0)) / ((ONE + wp.float64(2.0) * others) * (ONE + wp.float64(2.0) * others))
    phi[a] = wp.max(full - self_part * s0, ZERO)

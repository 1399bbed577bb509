"""Warp kernels of a DEM step: a pair kernel, a particle kernel, and both fused over many steps.

Step k (positions x_k, half-step velocities v_{k-1/2}, predicted velocities v*_k):

1. ``pair_forces``: every pair of the Verlet list computes its contact at x_k with the
   predicted velocities (damping) and the half-step velocities (tangential spring increment,
   exactly the relative displacement since the last force evaluation). It writes the force
   components into its pair slot; no atomics, so the result is deterministic on any device and
   ranges of pairs can run on different CPU threads.
2. ``particle_update``: every particle computes its wall contacts, gathers its pair slots
   (as first and as second body), completes the velocity-Verlet kick to v_k, kicks again to
   v_{k+1/2}, drifts to x_{k+1} and predicts v*_{k+1}.

Both are written once, as ``pair_body`` and ``particle_body`` (Warp functions), and launched
two ways: ``pair_forces`` and ``particle_update`` take one step over a range of pairs or
particles (on a GPU one item per thread; on the CPU one launch per range, whose one task loops
over the range, since a CPU launch of one task per item spends as much again on the per-task
entry as on the items: ranges run on several CPU threads); ``advance`` runs on one thread and
takes whole steps, all pairs then all particles, until it has done the steps asked for or a
step asks for a neighbour-list rebuild. Per launch, a small kernel costs less than Python
takes to launch it, so on one CPU thread the steps between two records go in one launch. What
changes from step to step (the first-step flag, the record bits, the steps to take, the
container's position and velocity) is read from the control array ``ctrl`` (``CTRL_*``) and
the drive table, one row per step, which the host fills; the launches' packed arguments then
stay the same until the list is rebuilt.

Energy ledger (docs/physics.md §3). Each half kick changes the kinetic energy by exactly
F · (v_before + v_after)/2 · dt/2, which is linear in F, so the work of each force component is
booked with the mid-kick velocities and the books balance to rounding for every non-elastic
mechanism. Elastic energies are state functions (Hertz and the tangential spring), so what
remains in the closure residual is the integrator's quadrature error on the Hertz force and
the tangential spring's stiffness changes, which is what a user should see.

Ledger columns (per particle, cumulative) are named in dem/ledger.py. The wall impulses
(``WALL_IMPULSE``) are booked so that differences between records give the record-interval
mean force, which does not alias impacts.

The per-particle rows of the particle–particle dissipation columns are the work done *on each particle* by the
dissipative forces of its particle–particle contacts; their sum over particles is the total
dissipation, but a single row depends on the frame (it is not the contact's dissipation
attributed to that body, which the heat model needs and which is booked per contact).
"""

import functools

import warp as wp

# no kernel here is differentiated: skipping the adjoints halves the generated code and compile time
wp.set_module_options({"enable_backward": False})

from .air import Air, air_force
from .contact import (damping_coefficient, hertz_energy, hertz_normal, normal_stiffness,
                      rotate_history, tangential_stiffness)
from .ledger import (AIR_DRAG, BOTTOM, EXCHANGE_PP, EXCHANGE_PW, IMPULSE_BOTTOM, IMPULSE_LID, IMPULSE_SIDE,
                     INPUT_WORK, LID, NLEDGER, PP_NORMAL_DAMPING, PP_ROLLING, PP_SLIDING,
                     PP_TANGENTIAL_DAMPING, PW_NORMAL_DAMPING, PW_ROLLING, PW_SLIDING,
                     PW_TANGENTIAL_DAMPING, SIDE)

# the ``record`` argument of both kernels: bits that say what a step writes for the host
RECORD_SAMPLE = 1  # energies, synchronised velocities and the ledger of a full sample
RECORD_FORCES = 2  # contact forces and positions only (dem.ForceSample)

# slots of the int32 control array the host writes before a launch (the kernels' packed
# arguments then never change between rebuilds) and the fused kernel answers in
CTRL_STEPS = 0   # steps the fused kernel may take
CTRL_FIRST = 1   # 1 before the very first step (no kick to finish)
CTRL_RECORD = 2  # RECORD_* bits of the step (of the fused kernel's last step)
CTRL_ROW = 3     # row of the drive table holding this (the first) step
CTRL_DONE = 4    # steps the fused kernel took
NCTRL = 5
# columns of the drive table, one row per step: the container bottom's position, its velocity
# and its mean velocity over the step before, computed by the host as dem.model.Drive does
DRIVE_Z, DRIVE_V, DRIVE_V_HALF = 0, 1, 2

# per-pair record written by pair_forces and gathered by particle_update, one 112-byte row
# per pair so that a gather reads one contiguous record instead of a slot in each of five
# arrays. It holds only what the gathers cannot form themselves: the rolling torque is
# mu_r F_n and a body's lever arm its radius less half the overlap, which each gather
# computes as the pair did (the same operations, the same bits). Fewer bytes read twice per
# contact: ~4 % on the dense 17k lattice against the 128-byte record (bench/kernel_ab.py); the
# store itself is a few % of the pair kernel (docs/performance_dem_profile.md). Measured and
# dropped (rates against this layout, dense 17k lattice, bench/kernel_ab.py and
# bench/kernel_split_ab.py): a 152-byte record holding the gathers' sums as the pair forms them,
# the second body's copy written in its gather order (0.80x; the scattered stores cost the pair
# kernel more than the contiguous reads saved), or a 160-byte one in pair order read through
# j_pairs (0.97x); the fused kernel running each particle's pairs just before its update, with
# the first body's sums kept in registers (0.92x) or re-read (0.98x); R* and m* stored per pair
# at the rebuild (1.0x). The slots (a vector slot or the first of three):
PAIR_F_N = 0        # normal force F_n = F_ne + F_nd
PAIR_F_ND = 1       # normal damping force F_nd
PAIR_SLIP = 2       # sliding dissipation of the step
PAIR_EXCHANGE = 3   # spring stiffness exchange of the step
PAIR_N = 4          # 4..6 contact normal n
PAIR_F_T = 7        # 7..9 tangential force F_t = F_spring + F_dashpot
PAIR_F_TD = 10      # 10..12 tangential dashpot force
PAIR_DELTA = 13     # overlap delta: body b's lever arm is r_b - delta / 2
PAIR_REC = 14
pair_vec = wp.types.vector(length=PAIR_REC, dtype=wp.float64)
ZERO = wp.constant(wp.float64(0.0))
HALF = wp.constant(wp.float64(0.5))
ONE = wp.constant(wp.float64(1.0))


@wp.struct
class Law:
    e_eff: wp.float64
    g_eff: wp.float64
    beta: wp.float64
    mu_s: wp.float64
    mu_r: wp.float64
    ct_ratio: wp.float64  # c_t / c_n = sqrt(S_t / S_n) = sqrt(4 G* / E*), the same at any overlap


@wp.struct
class Contact:
    f_ne: wp.float64  # elastic normal force (>= 0)
    f_nd: wp.float64  # normal damping force (along n), clipped so f_ne + f_nd >= 0
    f_ts: wp.vec3d  # tangential spring force (after the Coulomb cap)
    f_td: wp.vec3d  # tangential damping force (zero while sliding)
    spring: wp.vec4d  # tangential spring: displacement (x, y, z) and the stiffness S_t it was loaded at
    slip: wp.float64  # energy dissipated by Coulomb sliding this step
    exchange: wp.float64  # energy absorbed by the spring through the change of S_t (not dissipation)


@wp.func
def contact_law(delta: wp.float64, n: wp.vec3d, v_pred: wp.vec3d, v_half: wp.vec3d,
                spring: wp.vec4d, r_eff: wp.float64, m_eff: wp.float64, law: Law,
                dt: wp.float64) -> Contact:
    """Hertz–Mindlin with viscous damping and a Coulomb cap (docs/physics.md §2).

    The cap bounds the whole tangential force, |F_spring + F_dashpot| <= μ_s F_n:
    - if the trial spring alone exceeds the cap, the contact slides: the spring is shortened
      along its own direction to the cap and the dashpot is off;
    - if only the dashpot pushes the total past the cap, the dashpot force is scaled down
      until the total equals the cap (the spring keeps its trial length, so it is never
      lengthened by the cap and the sliding column never gains energy from it).

    Sliding dissipation booked: the spring's work over the step (trapezoid in the force, as
    the velocity-Verlet kicks see it) minus its energy change, less the part caused by the
    change of S_t with the overlap at fixed spring length, which is returned separately
    as ``exchange`` (an energy the Mindlin spring gains or loses without work, not a
    dissipation). With this split a sticking spring books exactly zero sliding.
    ``spring`` holds the spring displacement and the stiffness of the previous step, so the
    force it applied then is -S_old δ_old.
    """
    c = Contact()
    sn = normal_stiffness(delta, r_eff, law.e_eff)
    fne = hertz_normal(delta, r_eff, law.e_eff)
    vn = wp.dot(v_pred, n)
    cn = damping_coefficient(law.beta, sn, m_eff)
    fnd = -cn * vn
    if fne + fnd < ZERO:
        fnd = -fne
    fn = fne + fnd
    st = tangential_stiffness(delta, r_eff, law.g_eff)
    hist = wp.vec3d(spring[0], spring[1], spring[2])
    s_old = spring[3]
    h = rotate_history(hist, n)
    ds = (v_half - wp.dot(v_half, n) * n) * dt
    h_trial = h + ds
    vt = v_pred - vn * n
    ftd = -(cn * law.ct_ratio) * vt
    cap = law.mu_s * fn
    cap2 = cap * cap
    h_len2 = wp.dot(h_trial, h_trial)
    h_new = h_trial
    fs2 = st * st * h_len2
    if fs2 > cap2:
        h_new = h_trial * (cap / (st * wp.sqrt(h_len2)))
        ftd = wp.vec3d(ZERO, ZERO, ZERO)
    else:
        fs_t = -st * h_trial
        tot = fs_t + ftd
        if wp.dot(tot, tot) > cap2:
            a = wp.dot(ftd, ftd)
            b = wp.dot(fs_t, ftd)
            lam = (-b + wp.sqrt(wp.max(b * b - a * (fs2 - cap2), ZERO))) / a
            ftd = ftd * lam
    f_new = -st * h_new
    f_old = -s_old * hist
    remainder = -HALF * wp.dot(f_old + f_new, ds) - HALF * (st * wp.dot(h_new, h_new) - s_old * wp.dot(hist, hist))
    exchange = -HALF * (st - s_old) * wp.dot(h, h_trial)
    slip = remainder - exchange
    c.f_ne = fne
    c.f_nd = fnd
    c.f_ts = f_new
    c.f_td = ftd
    c.spring = wp.vec4d(h_new[0], h_new[1], h_new[2], st)
    c.slip = slip
    c.exchange = exchange
    return c


ledger_vec = wp.types.vector(length=NLEDGER, dtype=wp.float64)


@wp.func
def kick_ledger(hdt: wp.float64, v_mid: wp.vec3d, w_mid: wp.vec3d, e_roll: wp.float64,
                share_pp: wp.float64, f_nd_pp: wp.vec3d, f_td_pp: wp.vec3d, t_td_pp: wp.vec3d,
                f_nd_pw: wp.vec3d, f_td_pw: wp.vec3d, t_td_pw: wp.vec3d, f_wall: wp.vec3d,
                v_wall: wp.vec3d) -> ledger_vec:
    """Ledger increments of one half kick: minus the work of each dissipative component.

    For wall contacts the work is taken relative to the moving wall, and the wall's own share
    is the input work.
    """
    b = ledger_vec()
    v_rel = v_mid - v_wall
    b[PP_NORMAL_DAMPING] = -hdt * wp.dot(f_nd_pp, v_mid)
    b[PP_TANGENTIAL_DAMPING] = -hdt * (wp.dot(f_td_pp, v_mid) + wp.dot(t_td_pp, w_mid))
    b[PP_ROLLING] = share_pp * e_roll
    b[PW_NORMAL_DAMPING] = -hdt * wp.dot(f_nd_pw, v_rel)
    b[PW_TANGENTIAL_DAMPING] = -hdt * (wp.dot(f_td_pw, v_rel) + wp.dot(t_td_pw, w_mid))
    b[PW_ROLLING] = (ONE - share_pp) * e_roll
    b[INPUT_WORK] = hdt * wp.dot(f_wall, v_wall)
    return b


@wp.func
def add_impulse(b: ledger_vec, hdt: wp.float64, fz_wall: wp.vec3d) -> ledger_vec:
    """Book the z impulse of each wall over a half kick (columns WALL_IMPULSE)."""
    b[IMPULSE_BOTTOM] = b[IMPULSE_BOTTOM] + hdt * fz_wall[BOTTOM]
    b[IMPULSE_SIDE] = b[IMPULSE_SIDE] + hdt * fz_wall[SIDE]
    b[IMPULSE_LID] = b[IMPULSE_LID] + hdt * fz_wall[LID]
    return b


@wp.struct
class Walls:
    """The container's fixed geometry; where it is at each step comes in the drive table."""

    height: wp.float64
    radius: wp.float64
    lid: int


@wp.func
def roll_down(om: wp.vec3d, dw: wp.float64) -> wp.vec3d:
    """Reduce |ω| by dw without reversing it (regularised rolling friction)."""
    if dw == ZERO:  # no contact: skip the square root (om * (mag / mag) is om exactly anyway)
        return om
    mag = wp.length(om)
    if mag <= dw:
        return wp.vec3d(ZERO, ZERO, ZERO)
    return om * ((mag - dw) / mag)


@wp.func
def contact_energy(delta: wp.float64, r_eff: wp.float64, law: Law, spring: wp.vec4d) -> wp.float64:
    """Elastic energy stored in a contact: Hertz normal plus the tangential spring ½ S_t |δ_t|².

    Needed on record steps only, so it stays out of the per-step contact law.
    """
    h = wp.vec3d(spring[0], spring[1], spring[2])
    return hertz_energy(delta, r_eff, law.e_eff) + HALF * spring[3] * wp.dot(h, h)


@wp.func
def add_air(b: ledger_vec, hdt: wp.float64, v_mid: wp.vec3d, f_air: wp.vec3d, v_air: wp.vec3d) -> ledger_vec:
    """Book the air drag over a half kick: its work relative to the air (AIR_DRAG), and its work
    with the air, which the container does (INPUT_WORK)."""
    b[AIR_DRAG] = b[AIR_DRAG] - hdt * wp.dot(f_air, v_mid - v_air)
    b[INPUT_WORK] = b[INPUT_WORK] + hdt * wp.dot(f_air, v_air)
    return b


@wp.func_native(f"""
#if !defined(__CUDA_ARCH__)
    const char* at = (const char*)rec.data + (size_t)q * rec.strides[0];
    __builtin_prefetch(at);
    __builtin_prefetch(at + 64);
    __builtin_prefetch(at + {8 * PAIR_REC - 1});
#endif
""")
def prefetch_record(rec: wp.array(dtype=pair_vec), q: int):
    """Ask for every cache line of pair record q (a 112-byte row spans two or three) to be brought
    into the cache without waiting for it: an x86/ARM prefetch on the CPU, nothing on a GPU. No
    result depends on it."""
    ...


@functools.lru_cache(maxsize=None)
def step_kernels(heat: bool = False, air: bool = False):
    """The pair, particle and fused kernels, specialised when the module is built.

    ``heat``: also book each contact's dissipation per body (for the heat model). ``air``: the
    interstitial air's drag (dem/air.py) on every particle, at its packing fraction ``phi``.
    Off, the extra arrays are never read or written and the code for them is not generated. Each
    kernel is a module of its own, compiled when it is first launched: a run compiles only
    the kernels it launches (the fused one alone on one CPU thread).
    """
    @wp.func(module="unique")
    def pair_body(p: int, pair_i: wp.array(dtype=wp.int32), pair_j: wp.array(dtype=wp.int32),
                  x: wp.array(dtype=wp.vec3d), v: wp.array(dtype=wp.vec3d), w: wp.array(dtype=wp.vec3d),
                  v_star: wp.array(dtype=wp.vec3d), w_star: wp.array(dtype=wp.vec3d),
                  radius: wp.array(dtype=wp.float64), mass: wp.array(dtype=wp.float64),
                  law: Law, dt: wp.float64,
                  hist: wp.array(dtype=wp.vec4d), p_f: wp.array(dtype=pair_vec),
                  p_energy: wp.array(dtype=wp.float64),
                  p_on: wp.array(dtype=wp.int32), p_heat: wp.array(dtype=wp.float64),
                  touched: wp.array(dtype=wp.int32), record: int):
        """The contact of pair slot p at this step (see the module docstring)."""
        i = pair_i[p]
        j = pair_j[p]
        d = x[i] - x[j]
        dist2 = wp.dot(d, d)
        ri = radius[i]
        rj = radius[j]
        rsum = ri + rj
        if dist2 >= rsum * rsum:
            # open contact: its tangential history is removed (docs/physics.md §2). Most pairs of a Verlet
            # list are open; the flag lets them skip the record writes, their record zeroed once
            # when the contact opens.
            if p_on[p] != 0:
                p_on[p] = 0
                hist[p] = wp.vec4d()
                p_f[p] = pair_vec()  # the gathers add an open pair's zeros (see particle_body)
            if (record & RECORD_SAMPLE) != 0:
                p_energy[p] = ZERO
            return
        p_on[p] = 1
        # both bodies gather this step; racing threads all store the same value
        touched[i] = 1
        touched[j] = 1
        dist = wp.sqrt(dist2)
        n = d * (ONE / dist)
        delta = rsum - dist
        ai = ri - HALF * delta
        aj = rj - HALF * delta
        wsum_p = ai * w_star[i] + aj * w_star[j]
        wsum_h = ai * w[i] + aj * w[j]
        v_pred = v_star[i] - v_star[j] - wp.cross(wsum_p, n)
        v_half = v[i] - v[j] - wp.cross(wsum_h, n)
        r_eff = ri * rj / rsum
        mi = mass[i]
        mj = mass[j]
        m_eff = mi * mj / (mi + mj)
        c = contact_law(delta, n, v_pred, v_half, hist[p], r_eff, m_eff, law, dt)
        hist[p] = c.spring
        ft = c.f_ts + c.f_td
        td = c.f_td
        # in PAIR_* slot order
        p_f[p] = pair_vec(c.f_ne + c.f_nd, c.f_nd, c.slip, c.exchange,
                          n[0], n[1], n[2], ft[0], ft[1], ft[2], td[0], td[1], td[2], delta)
        if (record & RECORD_SAMPLE) != 0:
            p_energy[p] = contact_energy(delta, r_eff, law, c.spring)
        if wp.static(heat):
            # this step's dissipation at the contact, frame-independent and >= 0 but for the
            # sliding term's rounding: dashpots with the velocities they act on, sliding,
            # rolling resistance of both bodies (EDEM type A)
            vn = wp.dot(v_pred, n)
            q = -(c.f_nd * vn + wp.dot(c.f_td, v_pred - vn * n)) * dt + c.slip
            q += law.mu_r * (c.f_ne + c.f_nd) * (ri * wp.length(w_star[i]) + rj * wp.length(w_star[j])) * dt
            p_heat[p] = q

    @wp.func(module="unique")
    def particle_body(i: int,
                  x: wp.array(dtype=wp.vec3d), v: wp.array(dtype=wp.vec3d), w: wp.array(dtype=wp.vec3d),
                  v_star: wp.array(dtype=wp.vec3d), w_star: wp.array(dtype=wp.vec3d),
                  radius: wp.array(dtype=wp.float64), mass: wp.array(dtype=wp.float64),
                  pair_start: wp.array(dtype=wp.int32), j_start: wp.array(dtype=wp.int32),
                  j_pairs: wp.array(dtype=wp.int32), p_f: wp.array(dtype=pair_vec),
                  p_on: wp.array(dtype=wp.int32),
                  walls: Walls, law: Law, whist: wp.array2d(dtype=wp.vec4d), wmask: wp.array(dtype=wp.int32),
                  gravity: wp.float64, dt: wp.float64, pp_mu_r: wp.float64,
                  x_build: wp.array(dtype=wp.vec3d), half_skin: wp.float64, lookahead: wp.float64,
                  rebuild: wp.array(dtype=wp.int32),
                  ledger: wp.array(dtype=ledger_vec), ledger_sync: wp.array(dtype=ledger_vec),
                  x_sync: wp.array(dtype=wp.vec3d), v_sync: wp.array(dtype=wp.vec3d),
                  w_sync: wp.array(dtype=wp.vec3d), f_wall: wp.array2d(dtype=wp.vec3d),
                  e_wall: wp.array(dtype=wp.float64), f_contact: wp.array(dtype=wp.vec3d),
                  p_heat: wp.array(dtype=wp.float64),
                  heat_share_pp: wp.float64, heat_share_pw: wp.float64,
                  heat_particle: wp.array(dtype=wp.float64), heat_wall: wp.array2d(dtype=wp.float64),
                  touched: wp.array(dtype=wp.int32), air_law: Air, phi: wp.array(dtype=wp.float64),
                  first: int, record: int,
                      z_bottom: wp.float64, v_wall: wp.float64, v_half_wall: wp.float64):
        """Walls, gather, kicks and drift of particle i; the container's bottom is at z_bottom,
        moving at v_wall now and at v_half_wall on average over the last step."""
        xi = x[i]
        ri = radius[i]
        mi = mass[i]
        inertia = wp.float64(0.4) * mi * ri * ri
        zero3 = wp.vec3d(ZERO, ZERO, ZERO)

        # sums over the pair list, component by component (the same operations as the vec3d
        # expressions, in the same order, but scalars stay in registers across the loop)
        fx = ZERO
        fy = ZERO
        fz = ZERO
        tx = ZERO
        ty = ZERO
        tz = ZERO
        ndx = ZERO  # sums of the dissipative components acting on this particle
        ndy = ZERO
        ndz = ZERO
        tdsx = ZERO
        tdsy = ZERO
        tdsz = ZERO
        ttx = ZERO
        tty = ZERO
        ttz = ZERO
        roll_pp = ZERO
        slip_pp = ZERO
        exch_pp = ZERO
        q_p = ZERO  # heat booked to this particle this step
        # The two gather loops below differ only in sign and arm; they are written out with
        # scalar accumulators because Warp spills vec3 loop accumulators to the stack (-23 %).
        # A particle none of whose pairs is in contact skips the gather: in a flying or gas-like
        # bed that is most particles, and walking their pair slots was half this kernel's time.
        # The gather adds every listed slot without reading its contact flag: an open pair's
        # record is zeros, and adding a zero to a sum that started at +0 changes no bit (a sum
        # can only be -0 if all its terms were). The flag was a second scattered load and a
        # branch that went either way; without it the dense 17k lattice runs 1.18x faster
        # (bench/kernel_ab.py). The heat shares still read it: p_heat is not cleared.
        # The records the next particle gathers as second body lie far apart in memory, each
        # written by the pairs of another first body (on the dense lattice most a layer of cells
        # away, long out of the L2 cache): waiting for them was a fifth of the fused step's time
        # (bench/kernel_hotspots.py). Asked for now, they arrive while this particle is updated:
        # the particle kernel's time 0.95x on the dense 17k lattice (bench/kernel_split_ab.py),
        # the default path's rate 1.02x there (0.99-1.06 over 9 rounds of bench/kernel_ab.py),
        # 1.00x on state a and state e: a small gain. Without the contact test a gas-like bed
        # (state e) paid for the prefetches (0.84x). Two particles ahead or more gained less; the
        # same for the second bodies' positions and velocities in the pair kernel, or for the
        # first-body records, gained nothing.
        if i + 2 < j_start.shape[0]:
            if touched[i + 1] != 0:  # else it gathers nothing (the pair kernel has set the flags)
                for k in range(j_start[i + 1], j_start[i + 2]):
                    prefetch_record(p_f, j_pairs[k])
        had_pairs = touched[i]
        if had_pairs != 0:
            touched[i] = 0
            # --- as first body of its pairs
            for p in range(pair_start[i], pair_start[i + 1]):
                f = p_f[p]
                arm = ri - HALF * f[PAIR_DELTA]
                s = f[PAIR_F_N]
                ftx = f[PAIR_F_T]
                fty = f[PAIR_F_T + 1]
                ftz = f[PAIR_F_T + 2]
                tdx = f[PAIR_F_TD]
                tdy = f[PAIR_F_TD + 1]
                tdz = f[PAIR_F_TD + 2]
                nx = f[PAIR_N]
                ny = f[PAIR_N + 1]
                nz = f[PAIR_N + 2]
                fx += s * nx + ftx
                fy += s * ny + fty
                fz += s * nz + ftz
                tx -= arm * (ny * ftz - nz * fty)
                ty -= arm * (nz * ftx - nx * ftz)
                tz -= arm * (nx * fty - ny * ftx)
                ndx += f[PAIR_F_ND] * nx
                ndy += f[PAIR_F_ND] * ny
                ndz += f[PAIR_F_ND] * nz
                tdsx += tdx
                tdsy += tdy
                tdsz += tdz
                ttx -= arm * (ny * tdz - nz * tdy)
                tty -= arm * (nz * tdx - nx * tdz)
                ttz -= arm * (nx * tdy - ny * tdx)
                roll_pp += pp_mu_r * s
                slip_pp += HALF * f[PAIR_SLIP]
                exch_pp += HALF * f[PAIR_EXCHANGE]
                if wp.static(heat):
                    if p_on[p] != 0:
                        q_p += heat_share_pp * p_heat[p]
            # --- as second body: the force on j is minus the force on i, the arm is a_j
            for k in range(j_start[i], j_start[i + 1]):
                q = j_pairs[k]
                f = p_f[q]
                arm = ri - HALF * f[PAIR_DELTA]
                s = f[PAIR_F_N]
                ftx = f[PAIR_F_T]
                fty = f[PAIR_F_T + 1]
                ftz = f[PAIR_F_T + 2]
                tdx = f[PAIR_F_TD]
                tdy = f[PAIR_F_TD + 1]
                tdz = f[PAIR_F_TD + 2]
                nx = f[PAIR_N]
                ny = f[PAIR_N + 1]
                nz = f[PAIR_N + 2]
                fx -= s * nx + ftx
                fy -= s * ny + fty
                fz -= s * nz + ftz
                tx -= arm * (ny * ftz - nz * fty)
                ty -= arm * (nz * ftx - nx * ftz)
                tz -= arm * (nx * fty - ny * ftx)
                ndx -= f[PAIR_F_ND] * nx
                ndy -= f[PAIR_F_ND] * ny
                ndz -= f[PAIR_F_ND] * nz
                tdsx -= tdx
                tdsy -= tdy
                tdsz -= tdz
                ttx -= arm * (ny * tdz - nz * tdy)
                tty -= arm * (nz * tdx - nx * tdz)
                ttz -= arm * (nx * tdy - ny * tdx)
                roll_pp += pp_mu_r * s
                slip_pp += HALF * f[PAIR_SLIP]
                exch_pp += HALF * f[PAIR_EXCHANGE]
                if wp.static(heat):
                    if p_on[q] != 0:
                        q_p += (ONE - heat_share_pp) * p_heat[q]
        force = wp.vec3d(fx, fy, fz)
        torque = wp.vec3d(tx, ty, tz)
        f_nd_pp = wp.vec3d(ndx, ndy, ndz)
        f_td_pp = wp.vec3d(tdsx, tdsy, tdsz)
        t_td_pp = wp.vec3d(ttx, tty, ttz)

        # --- walls in dem.ledger.WALLS order; n points from the wall into the particle
        f_nd_pw = zero3
        f_td_pw = zero3
        t_td_pw = zero3
        f_all_w = zero3
        fz_wall = zero3  # z force of each wall (bottom, side, lid) on this particle
        roll_pw = ZERO
        slip_pw = ZERO
        exch_pw = ZERO
        e_w = ZERO
        ez = wp.vec3d(ZERO, ZERO, ONE)
        vw_pred = v_wall * ez
        vw_half = v_half_wall * ez
        rxy = wp.sqrt(xi[0] * xi[0] + xi[1] * xi[1])
        # bit k set: wall k touched this particle last step (so its spring must be cleared when
        # it lets go); interior particles then never touch the wall springs in memory
        mask = wmask[i]
        new_mask = int(0)
        d_bot = ri - (xi[2] - z_bottom)
        d_side = rxy + ri - walls.radius
        d_lid = ZERO
        if walls.lid != 0:
            d_lid = xi[2] + ri - (z_bottom + walls.height)
        # a particle touching no wall and holding no wall spring skips the loop (on plain steps:
        # record steps write its zero wall forces)
        if mask != 0 or record != 0 or d_bot > ZERO or d_side > ZERO or d_lid > ZERO:
            for wall in range(3):
                delta = ZERO
                n = ez
                r_eff = ri
                if wall == BOTTOM:
                    delta = d_bot
                elif wall == SIDE:
                    delta = d_side
                    if rxy > ZERO:
                        n = wp.vec3d(-xi[0] / rxy, -xi[1] / rxy, ZERO)
                    # sphere inside a cylinder: principal radii R/(1 - R/Rc) and R, geometric mean
                    r_eff = ri / wp.sqrt(ONE - ri / walls.radius)
                else:
                    if walls.lid != 0:
                        delta = d_lid
                        n = -ez
                fw = zero3
                if delta > ZERO:
                    arm = ri - delta
                    v_pred = v_star[i] - arm * wp.cross(w_star[i], n) - vw_pred
                    v_half = v[i] - arm * wp.cross(w[i], n) - vw_half
                    c = contact_law(delta, n, v_pred, v_half, whist[i, wall], r_eff, mi, law, dt)
                    whist[i, wall] = c.spring
                    new_mask = new_mask | (1 << wall)
                    ft = c.f_ts + c.f_td
                    fw = (c.f_ne + c.f_nd) * n + ft
                    torque -= arm * wp.cross(n, ft)
                    f_nd_pw += c.f_nd * n
                    f_td_pw += c.f_td
                    t_td_pw -= arm * wp.cross(n, c.f_td)
                    roll_pw += law.mu_r * (c.f_ne + c.f_nd)
                    slip_pw += c.slip
                    exch_pw += c.exchange
                    if wp.static(heat):
                        vn_w = wp.dot(v_pred, n)
                        q_w = -(c.f_nd * vn_w + wp.dot(c.f_td, v_pred - vn_w * n)) * dt + c.slip
                        q_w += law.mu_r * (c.f_ne + c.f_nd) * ri * wp.length(w_star[i]) * dt
                        q_p += heat_share_pw * q_w
                        heat_wall[i, wall] = heat_wall[i, wall] + (ONE - heat_share_pw) * q_w
                    if (record & RECORD_SAMPLE) != 0:
                        e_w += contact_energy(delta, r_eff, law, c.spring)
                elif (mask & (1 << wall)) != 0:
                    whist[i, wall] = wp.vec4d()
                force += fw
                f_all_w += fw
                fz_wall[wall] = fw[2]
                if record != 0:
                    f_wall[i, wall] = fw

        if new_mask != mask:
            wmask[i] = new_mask
        if wp.static(heat):
            heat_particle[i] = heat_particle[i] + q_p

        # --- velocity Verlet: finish the kick to v_k, then kick to v_{k+1/2}
        hdt = HALF * dt
        # the air's drag joins the kicks but not the contact force the records hand out
        total = force
        f_air = zero3
        if wp.static(air):
            f_air = air_force(vw_pred - v_star[i], ri + ri, phi[i], air_law)
            total = force + f_air
        acc = total / mi + wp.vec3d(ZERO, ZERO, -gravity)
        dv = hdt * acc
        dw_t = (hdt / inertia) * torque
        roll_total = ri * (roll_pp + roll_pw)
        dw_roll = (hdt / inertia) * roll_total
        share_pp = ZERO
        if roll_total > ZERO:
            share_pp = ri * roll_pp / roll_total
        vi = v[i]
        om = w[i]
        # without a contact every ledger increment is exactly zero: a flying particle's books
        # are neither computed nor read and written (a fifth of this kernel in a gas-like bed)
        booked = had_pairs != 0 or new_mask != 0
        if wp.static(air):
            booked = True  # the air drags every particle
        book = ledger_vec()
        if first == 0:
            om_b = om + dw_t
            om_c = roll_down(om_b, dw_roll)
            if booked:
                book = kick_ledger(hdt, vi + HALF * dv, HALF * (om + om_b),
                                   HALF * inertia * (wp.dot(om_b, om_b) - wp.dot(om_c, om_c)), share_pp,
                                   f_nd_pp, f_td_pp, t_td_pp, f_nd_pw, f_td_pw, t_td_pw, f_all_w, vw_pred)
                book = add_impulse(book, hdt, fz_wall)
                if wp.static(air):
                    book = add_air(book, hdt, vi + HALF * dv, f_air, vw_pred)
            vi = vi + dv
            om = om_c
        if booked:
            # sliding happens at the force evaluation, i.e. at t_k
            book[PP_SLIDING] = book[PP_SLIDING] + slip_pp
            book[PW_SLIDING] = book[PW_SLIDING] + slip_pw
            book[EXCHANGE_PP] = book[EXCHANGE_PP] + exch_pp
            book[EXCHANGE_PW] = book[EXCHANGE_PW] + exch_pw
        if booked or (record & RECORD_SAMPLE) != 0:
            book = ledger[i] + book
        if record != 0:
            x_sync[i] = xi
            f_contact[i] = force
        if (record & RECORD_SAMPLE) != 0:
            v_sync[i] = vi
            w_sync[i] = om
            e_wall[i] = e_w
            ledger_sync[i] = book
        om_b = om + dw_t
        om_c = roll_down(om_b, dw_roll)
        if booked:
            book = add_impulse(book, hdt, fz_wall) + kick_ledger(
                hdt, vi + HALF * dv, HALF * (om + om_b),
                HALF * inertia * (wp.dot(om_b, om_b) - wp.dot(om_c, om_c)), share_pp,
                f_nd_pp, f_td_pp, t_td_pp, f_nd_pw, f_td_pw, t_td_pw, f_all_w, vw_pred)
            if wp.static(air):
                book = add_air(book, hdt, vi + HALF * dv, f_air, vw_pred)
            ledger[i] = book
        vi = vi + dv
        om = om_c

        # --- drift and predict
        xn = xi + dt * vi
        x[i] = xn
        v[i] = vi
        w[i] = om
        v_star[i] = vi + dv
        w_star[i] = roll_down(om + dw_t, dw_roll)
        disp = wp.length(xn - x_build[i]) + lookahead * wp.length(vi)
        if disp > half_skin:
            rebuild[0] = 1

    @wp.kernel(enable_backward=False, module="unique")
    def pair_forces(offset: int, per: int, end: int, pair_i: wp.array(dtype=wp.int32), pair_j: wp.array(dtype=wp.int32),
                  x: wp.array(dtype=wp.vec3d), v: wp.array(dtype=wp.vec3d), w: wp.array(dtype=wp.vec3d),
                  v_star: wp.array(dtype=wp.vec3d), w_star: wp.array(dtype=wp.vec3d),
                  radius: wp.array(dtype=wp.float64), mass: wp.array(dtype=wp.float64),
                  law: Law, dt: wp.float64,
                  hist: wp.array(dtype=wp.vec4d), p_f: wp.array(dtype=pair_vec),
                  p_energy: wp.array(dtype=wp.float64),
                  p_on: wp.array(dtype=wp.int32), p_heat: wp.array(dtype=wp.float64),
                  touched: wp.array(dtype=wp.int32), ctrl: wp.array(dtype=wp.int32)):
        lo = offset + wp.tid() * per
        record = ctrl[CTRL_RECORD]
        for p in range(lo, wp.min(lo + per, end)):
            pair_body(p, pair_i, pair_j, x, v, w, v_star, w_star, radius, mass, law, dt, hist, p_f, p_energy,
                      p_on, p_heat, touched, record)

    @wp.kernel(enable_backward=False, module="unique")
    def particle_update(offset: int, per: int, end: int,
                  x: wp.array(dtype=wp.vec3d), v: wp.array(dtype=wp.vec3d), w: wp.array(dtype=wp.vec3d),
                  v_star: wp.array(dtype=wp.vec3d), w_star: wp.array(dtype=wp.vec3d),
                  radius: wp.array(dtype=wp.float64), mass: wp.array(dtype=wp.float64),
                  pair_start: wp.array(dtype=wp.int32), j_start: wp.array(dtype=wp.int32),
                  j_pairs: wp.array(dtype=wp.int32), p_f: wp.array(dtype=pair_vec),
                  p_on: wp.array(dtype=wp.int32),
                  walls: Walls, law: Law, whist: wp.array2d(dtype=wp.vec4d), wmask: wp.array(dtype=wp.int32),
                  gravity: wp.float64, dt: wp.float64, pp_mu_r: wp.float64,
                  x_build: wp.array(dtype=wp.vec3d), half_skin: wp.float64, lookahead: wp.float64,
                  rebuild: wp.array(dtype=wp.int32),
                  ledger: wp.array(dtype=ledger_vec), ledger_sync: wp.array(dtype=ledger_vec),
                  x_sync: wp.array(dtype=wp.vec3d), v_sync: wp.array(dtype=wp.vec3d),
                  w_sync: wp.array(dtype=wp.vec3d), f_wall: wp.array2d(dtype=wp.vec3d),
                  e_wall: wp.array(dtype=wp.float64), f_contact: wp.array(dtype=wp.vec3d),
                  p_heat: wp.array(dtype=wp.float64),
                  heat_share_pp: wp.float64, heat_share_pw: wp.float64,
                  heat_particle: wp.array(dtype=wp.float64), heat_wall: wp.array2d(dtype=wp.float64),
                  touched: wp.array(dtype=wp.int32), air_law: Air, phi: wp.array(dtype=wp.float64),
                  ctrl: wp.array(dtype=wp.int32), drive: wp.array2d(dtype=wp.float64)):
        row = ctrl[CTRL_ROW]
        first = ctrl[CTRL_FIRST]
        record = ctrl[CTRL_RECORD]
        z, vz, v_half = drive[row, DRIVE_Z], drive[row, DRIVE_V], drive[row, DRIVE_V_HALF]
        lo = offset + wp.tid() * per
        for i in range(lo, wp.min(lo + per, end)):
            particle_body(i, x, v, w, v_star, w_star, radius, mass, pair_start, j_start, j_pairs, p_f, p_on,
                          walls, law, whist, wmask, gravity, dt, pp_mu_r, x_build, half_skin, lookahead, rebuild,
                          ledger, ledger_sync, x_sync, v_sync, w_sync, f_wall, e_wall, f_contact, p_heat,
                          heat_share_pp, heat_share_pw, heat_particle, heat_wall, touched, air_law, phi,
                          first, record, z, vz, v_half)

    @wp.kernel(enable_backward=False, module="unique")
    def advance(npairs: int, n: int, pair_i: wp.array(dtype=wp.int32), pair_j: wp.array(dtype=wp.int32),
                x: wp.array(dtype=wp.vec3d), v: wp.array(dtype=wp.vec3d), w: wp.array(dtype=wp.vec3d),
                v_star: wp.array(dtype=wp.vec3d), w_star: wp.array(dtype=wp.vec3d),
                radius: wp.array(dtype=wp.float64), mass: wp.array(dtype=wp.float64), pp_law: Law,
                dt: wp.float64, hist: wp.array(dtype=wp.vec4d), p_f: wp.array(dtype=pair_vec),
                p_energy: wp.array(dtype=wp.float64), p_on: wp.array(dtype=wp.int32),
                p_heat: wp.array(dtype=wp.float64), touched: wp.array(dtype=wp.int32),
                pair_start: wp.array(dtype=wp.int32), j_start: wp.array(dtype=wp.int32),
                j_pairs: wp.array(dtype=wp.int32), walls: Walls, pw_law: Law,
                whist: wp.array2d(dtype=wp.vec4d), wmask: wp.array(dtype=wp.int32),
                gravity: wp.float64, x_build: wp.array(dtype=wp.vec3d), half_skin: wp.float64,
                lookahead: wp.float64, rebuild: wp.array(dtype=wp.int32),
                ledger: wp.array(dtype=ledger_vec), ledger_sync: wp.array(dtype=ledger_vec),
                x_sync: wp.array(dtype=wp.vec3d), v_sync: wp.array(dtype=wp.vec3d),
                w_sync: wp.array(dtype=wp.vec3d), f_wall: wp.array2d(dtype=wp.vec3d),
                e_wall: wp.array(dtype=wp.float64), f_contact: wp.array(dtype=wp.vec3d),
                heat_share_pp: wp.float64, heat_share_pw: wp.float64,
                heat_particle: wp.array(dtype=wp.float64), heat_wall: wp.array2d(dtype=wp.float64),
                air_law: Air, phi: wp.array(dtype=wp.float64),
                ctrl: wp.array(dtype=wp.int32), drive: wp.array2d(dtype=wp.float64)):
        """Up to ctrl[CTRL_STEPS] whole steps on one thread: every pair, then every particle, per
        step, exactly as the two kernels launched one after the other do. It stops after a step
        that asks for a list rebuild, records only at the last step (ctrl[CTRL_RECORD]) and
        leaves the number of steps done in ctrl[CTRL_DONE]."""
        k = ctrl[CTRL_STEPS]
        first = ctrl[CTRL_FIRST]
        row = ctrl[CTRL_ROW]
        done = int(0)
        for s in range(k):
            record = int(0)
            if s == k - 1:
                record = ctrl[CTRL_RECORD]
            for p in range(npairs):
                pair_body(p, pair_i, pair_j, x, v, w, v_star, w_star, radius, mass, pp_law, dt, hist, p_f,
                          p_energy, p_on, p_heat, touched, record)
            for i in range(n):
                particle_body(i, x, v, w, v_star, w_star, radius, mass, pair_start, j_start, j_pairs, p_f,
                              p_on, walls, pw_law, whist, wmask, gravity, dt, pp_law.mu_r, x_build, half_skin,
                              lookahead, rebuild, ledger, ledger_sync, x_sync, v_sync, w_sync, f_wall,
                              e_wall, f_contact, p_heat, heat_share_pp, heat_share_pw, heat_particle,
                              heat_wall, touched, air_law, phi,
                              first, record, drive[row + s, DRIVE_Z], drive[row + s, DRIVE_V],
                              drive[row + s, DRIVE_V_HALF])
            first = 0
            done = s + 1
            if rebuild[0] != 0:
                break
        ctrl[CTRL_DONE] = done

    return pair_forces, particle_update, advance

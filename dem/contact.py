"""The contact law of docs/physics.md §2, written once as Warp functions.

Hertz–Mindlin with viscous damping (EDEM convention). The same functions serve
particle–particle and particle–wall contacts: a wall is simply body j with infinite radius
and mass, which the caller folds into the effective radius and mass.

Sign convention: the unit normal ``n`` points from body j towards body i, the overlap
``delta > 0`` in contact, and ``v_n = (v_ci - v_cj) · n`` is negative while approaching.
Every force returned here is the force on body i.

Damping: F_d = -c v with c = -2 sqrt(5/6) beta sqrt(S m*) >= 0 (beta < 0 for e < 1).
"""

import warp as wp

SQRT_5_6 = wp.constant(wp.float64(0.9128709291752769))  # sqrt(5/6)


@wp.func
def hertz_normal(delta: wp.float64, r_eff: wp.float64, e_eff: wp.float64) -> wp.float64:
    """Elastic normal force magnitude F_n = 4/3 E* sqrt(R*) delta^{3/2}."""
    return wp.float64(4.0 / 3.0) * e_eff * wp.sqrt(r_eff * delta) * delta


@wp.func
def hertz_energy(delta: wp.float64, r_eff: wp.float64, e_eff: wp.float64) -> wp.float64:
    """Elastic normal energy 8/15 E* sqrt(R*) delta^{5/2}."""
    return wp.float64(8.0 / 15.0) * e_eff * wp.sqrt(r_eff * delta) * delta * delta


@wp.func
def normal_stiffness(delta: wp.float64, r_eff: wp.float64, e_eff: wp.float64) -> wp.float64:
    """Tangent normal stiffness S_n = 2 E* sqrt(R* delta)."""
    return wp.float64(2.0) * e_eff * wp.sqrt(r_eff * delta)


@wp.func
def tangential_stiffness(delta: wp.float64, r_eff: wp.float64, g_eff: wp.float64) -> wp.float64:
    """Mindlin tangential stiffness S_t = 8 G* sqrt(R* delta)."""
    return wp.float64(8.0) * g_eff * wp.sqrt(r_eff * delta)


@wp.func
def damping_coefficient(beta: wp.float64, stiffness: wp.float64, m_eff: wp.float64) -> wp.float64:
    """Viscous coefficient c = -2 sqrt(5/6) beta sqrt(S m*) (>= 0 for beta <= 0)."""
    return wp.float64(-2.0) * SQRT_5_6 * beta * wp.sqrt(stiffness * m_eff)


@wp.func
def rotate_history(hist: wp.vec3d, n: wp.vec3d) -> wp.vec3d:
    """Rotate the tangential spring into the current tangent plane, keeping its length.

    Projection alone would shorten the spring every step and leak its energy; keeping the
    length makes the rotation energy-neutral (as LIGGGHTS does).
    """
    old2 = wp.dot(hist, hist)
    if old2 == wp.float64(0.0):
        return hist
    proj = hist - wp.dot(hist, n) * n
    new2 = wp.dot(proj, proj)
    if new2 > wp.float64(0.0):
        return proj * wp.sqrt(old2 / new2)
    return proj

"""Radiation of a flat circular face by the Rayleigh integral: modal radiation matrices.

A face z = const, r ≤ a, set in an infinite rigid baffle, moving normal to itself with velocity
amplitudes v(x) = Σ_k u_k ψ_k(x), radiates (harmonic amplitudes, time factor e^(iωt))

    W = (ρc k² / 4π) ∫∫ Re(v(x) v̄(x')) sinc(k|x − x'|) dS dS' = ½ Σ_jk Re(u_j ū_k) R_jk,
    R_jk = (ρc k² / 2π) ∫∫ ψ_j(x) ψ_k(x') sinc(k|x − x'|) dS dS',

sinc(x) = sin x / x. For a uniform piston R = ρc S (1 − J₁(2ka)/(ka)). Shapes of the form
ψ(r) cos nθ or ψ(r) sin nθ (the cup's modes on a disc face) couple only at the same n and
orientation, through G_n(r, r') = ∫₀^{2π} cos(nφ) sinc(k√(r² + r'² − 2rr' cos φ)) dφ, taken by an
FFT over φ; the θ integrals give 2π G₀ at n = 0 and π G_n at n ≥ 1. The radial integrals use the
caller's quadrature points and weights (r dr).

:func:`disc_radiation_blocks` is the fast form: the same sums on the same points, but the kernel
only once for each pair of radial points (it is symmetric in r, r') and only on 0 ≤ φ ≤ π (it is
even in φ: the FFT of the 2π period is a DCT-I of its half), each harmonic's block a dense matrix
product, and nothing between different harmonics built at all. It agrees with
:func:`disc_radiation_matrices`, the direct evaluation at one frequency at a time kept as its
reference, to rounding (tests/acoustic/test_modal_response.py).

The baffle is the approximation: the cup's lid has the side wall below its rim, not an infinite
plane, and a real unbaffled disc radiates less at long wavelengths (dipole-like at ka ≪ 1).
"""

from __future__ import annotations

import numpy as np

from .sources import AIR, Air

__all__ = ["disc_radiation_matrices", "disc_radiation_blocks"]

# kernel values held at once while the fast form works through its frequencies (8 bytes each)
CHUNK_VALUES = 2**20


def disc_radiation_matrices(r, weight, shapes, harmonic, freq, medium: Air = AIR,
                            n_phi: int = 256) -> np.ndarray:
    """R_jk(f) (kg/s) of radial shapes ``shapes`` (modes, points) of harmonics ``harmonic`` (modes)
    on a disc face, at radial quadrature points ``r`` with weights ``weight`` (r dr, m²), for the
    frequencies ``freq`` (Hz): (frequencies, modes, modes); zero between different harmonics. The
    caller keeps orientations apart (cos with cos, sin with sin: the same R)."""
    r, weight = np.asarray(r, float), np.asarray(weight, float)
    shapes, harmonic = np.asarray(shapes, float), np.asarray(harmonic)
    phi = 2 * np.pi * np.arange(n_phi) / n_phi
    dist = np.sqrt(np.maximum(r[:, None, None] ** 2 + r[None, :, None] ** 2
                              - 2 * r[:, None, None] * r[None, :, None] * np.cos(phi)[None, None, :], 0.0))
    a = shapes * weight[None, :]
    out = np.zeros((len(freq), harmonic.size, harmonic.size))
    groups = [(n, np.flatnonzero(harmonic == n)) for n in np.unique(harmonic)]
    for b, f in enumerate(np.asarray(freq, float)):
        k = 2 * np.pi * f / medium.c
        if k == 0:
            continue
        g = np.fft.rfft(np.sinc(k * dist / np.pi), axis=2).real * (2 * np.pi / n_phi)  # G_n(r_i, r_i')
        for n, idx in groups:
            theta = 2 * np.pi if n == 0 else np.pi
            block = a[idx] @ g[:, :, n] @ a[idx].T
            out[b, idx[:, None], idx[None, :]] = medium.rho * medium.c * k**2 / (2 * np.pi) * theta * block
    return out


def _sinc_rows(dist, k):
    """sinc(k d) for the distances ``dist`` at each wavenumber of ``k`` in turn, (dist's shape)
    per step: when ``k`` is an arithmetic progression (the bins of a segment), e^(ikd) is carried
    from one to the next by one complex product, e^(i(k + Δk)d) = e^(ikd) e^(iΔk d), which drifts
    by about one rounding per step; else the sine is taken afresh."""
    k = np.asarray(k, float)
    zero = dist == 0
    inv = np.where(zero, 0.0, 1.0 / np.where(zero, 1.0, dist))
    steps = np.diff(k)
    even = k.size > 2 and np.all(np.abs(steps - steps.mean()) <= 1e-12 * np.abs(k).max())
    if even:
        z = np.exp(1j * k[0] * dist)
        turn = np.exp(1j * steps.mean() * dist)
    for i, kb in enumerate(k):
        if even:
            if i:
                z *= turn
            s = z.imag * inv / kb
        else:
            s = np.sin(kb * dist) * inv / kb
        s[zero] = 1.0
        yield s


def disc_radiation_blocks(r, weight, shapes, harmonic, freq, medium: Air = AIR,
                          n_phi: int = 256) -> dict[int, np.ndarray]:
    """The blocks of :func:`disc_radiation_matrices` (same arguments) that can be non-zero: for
    each harmonic n in ``harmonic``, R_jk(f) between its shapes, (frequencies, m_n, m_n) in the
    order they come in ``shapes``."""
    from scipy.fft import dct

    if n_phi % 2:
        raise ValueError(f"n_phi must be even, got {n_phi}")
    r, weight = np.asarray(r, float), np.asarray(weight, float)
    shapes, harmonic = np.asarray(shapes, float), np.asarray(harmonic)
    freq = np.asarray(freq, float)
    G = r.size
    iu, ju = np.triu_indices(G)
    phi = 2 * np.pi * np.arange(n_phi // 2 + 1) / n_phi
    dist = np.sqrt(np.maximum(r[iu, None] ** 2 + r[ju, None] ** 2
                              - 2 * r[iu, None] * r[ju, None] * np.cos(phi)[None, :], 0.0))
    a = shapes * weight[None, :]
    groups = [(int(n), np.flatnonzero(harmonic == n)) for n in np.unique(harmonic)]
    out = {n: np.zeros((freq.size, idx.size, idx.size)) for n, idx in groups}
    wanted = np.array([n for n, _ in groups])
    if wanted.max(initial=0) > n_phi // 2:
        raise ValueError(f"harmonics up to {wanted.max()} need n_phi > {2 * wanted.max()}, got {n_phi}")
    k_all = 2 * np.pi * freq / medium.c
    live = np.flatnonzero(k_all != 0)
    step = max(1, CHUNK_VALUES // dist.size)
    rows = _sinc_rows(dist, k_all[live])
    buf = np.empty((min(step, live.size),) + dist.shape)
    for c0 in range(0, live.size, step):
        sel = live[c0:c0 + step]
        for i in range(sel.size):
            buf[i] = next(rows)
        # Σ_m s_m cos(2π n m / n_phi) over the whole period, from its even half
        g = dct(buf[:sel.size], type=1, axis=2)[:, :, wanted] * (2 * np.pi / n_phi)  # G_n(r_i, r_i'), i ≤ i'
        scale = medium.rho * medium.c * k_all[sel] ** 2 / (2 * np.pi)
        g_full = np.empty((sel.size, G, G))
        for col, (n, idx) in enumerate(groups):
            g_full[:, iu, ju] = g[:, :, col]
            g_full[:, ju, iu] = g[:, :, col]
            theta = 2 * np.pi if n == 0 else np.pi
            out[n][sel] = (scale * theta)[:, None, None] * (a[idx] @ g_full @ a[idx].T)
    return out

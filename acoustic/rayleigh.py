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

The baffle is the approximation: the cup's lid has the side wall below its rim, not an infinite
plane, and a real unbaffled disc radiates less at long wavelengths (dipole-like at ka ≪ 1).
"""

from __future__ import annotations

import numpy as np

from .sources import AIR, Air

__all__ = ["disc_radiation_matrices"]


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

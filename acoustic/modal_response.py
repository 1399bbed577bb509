"""The cup's modal response to contact forces on its inner faces, in the frequency domain.

Forces and modes (:class:`acoustic.cup_modes.CupModes`, unit modal mass ∫ρ|φ_k|² dV = 1):
point forces F_p(t) act at points x_p of the inner faces along unit vectors e_p (a ball's force
on the wall in components: its normal component out of the cavity into the wall, and the two in
the face's plane, the friction force, each a point of its own). With the DFT convention of
the sound stage, F(ω) = Δt Σ f(t) e^(−iωt) (N s), mode k is driven by the generalized force

    Q_k(ω) = Σ_p F_p(ω) φ_k(x_p)·e_p

and answers with the amplitude (hysteretic modal damping, loss factor η, time factor e^(iωt))

    q_k(ω) = H_k(ω) Q_k(ω),   H_k = 1 / (ω_k² (1 + iη) − ω²).

The outer surface moves normal to itself with v_n(ω, x) = iω Σ_k q_k φ_k(x)·n(x)
(:func:`normal_velocity`). A clamped cup has no rigid-body mode, and a free
cup's are excluded from :class:`CupModes`: the drive's rigid motion is not a source.

Spectra are one-sided energy densities, as the sound stage keeps them: for a record x(t) the
density S_x(f) satisfies ∫x² dt = Σ_b S_x(f_b) Δf over the segment's bins b (Δf = 1/(N Δt)).
:class:`ModalWallResponse` accumulates, over segments of N samples,

* ``velocity_energy[face]``: the density of ∫⟨v_n²⟩ dt, ⟨⟩ the mean over the outer face
  (m² s⁻¹ Hz⁻¹; over the window's duration it is the mean-square velocity's PSD, m² s⁻² Hz⁻¹);
* ``kinetic_energy[k]``: the density of ∫ ½ q̇_k² dt (J s Hz⁻¹; its integral over frequency
  over the duration is mode k's time-averaged kinetic energy).

Both are quadratic in q and so in Q: S = Σ_jk Q_j Q̄_k K_jk(f_b) C_jk, with C_jk the face's
Gram matrix ∫ φ_j·n φ_k·n dS / S_face (by a 3-point Gauss rule on each mesh edge along the face
and the exact θ integral: modes of different harmonic or orientation are orthogonal on a face
of revolution) or ½δ_jk for the kinetic energy, and K_jk a velocity kernel ω² H_j H̄_k:

* ``kernel="bin"`` (the sound stage's): K_jk = (2/Δf) ∫ Λ_b(f) ω² H_j H̄_k df, Λ_b the hat
  function of bin b (1 at f_b, 0 at its neighbours), in closed form (partial fractions,
  ∫dω/(a − ω²) = artanh(ω/√a)/√a, ∫ω dω/(a − ω²) = −½ ln(a − ω²)). A mode's peak is η f_k wide
  (40 Hz at the paper cup's first mode), far narrower than the 1/segment bins (1 kHz), so the
  products Q_j Q̄_k are interpolated linearly between the bins and the response is integrated
  exactly against that: Σ_b S(f_b) Δf = 2∫ (Q_j Q̄_k)_lin ω² H_j H̄_k df over 0 to Nyquist. Over
  many segments this is the Welch estimate of a stationary response to stationary forcing; the
  energy of a peak lies with the bins next to it.
* ``kernel="point"``: K_jk = w_b ω_b² H_j(ω_b) H̄_k(ω_b) at the bin frequencies (w_b = 2, 1 at 0 Hz
  and Nyquist): the periodic steady state of a segment repeated forever (a harmonic force of a
  whole number of cycles).

:func:`radiated_energy` turns the faces' velocity into radiated energy with a radiation
efficiency per face (see there).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .cup_modes import CupModes
from .fastpath import Plate, plate_radiation_efficiency
from .rayleigh import disc_radiation_blocks
from .sources import AIR, Air

__all__ = ["ContactPoints", "ModalWallResponse", "modal_coupling", "receptance", "normal_velocity",
           "velocity_kernel", "face_gram", "radiated_energy", "KERNELS"]

KERNELS = ("bin", "point")
RAYLEIGH_TOP = 2.0  # Rayleigh matrices up to twice the highest mode; radiation efficiency 1 above
ACCUMULATE_BYTES = 2**21  # complex pair products per block of bins in a segment's accumulation
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(3)


@dataclass(frozen=True)
class ContactPoints:
    """Points on the inner faces, (r, θ, z) (m, rad, m), each with the unit vector its force
    acts along: (P, 2) section vectors (n_r, n_z), or (P, 3) vectors (e_r, e_θ, e_z) in the
    cylindrical frame at the point."""

    r: np.ndarray
    theta: np.ndarray
    z: np.ndarray
    normal: np.ndarray


def modal_coupling(modes: CupModes, points: ContactPoints) -> np.ndarray:
    """φ_k(x_p)·e_p, the generalized force on mode k of a unit force at point p: (modes, P)."""
    u = modes.shapes_at(points.r, points.theta, points.z)
    n = np.asarray(points.normal, dtype=float)
    if n.shape[1] == 2:
        return u[:, 0] * n[None, :, 0] + u[:, 2] * n[None, :, 1]
    return np.einsum("kcp,pc->kp", u, n)


def receptance(freq, mode_frequency, eta: float) -> np.ndarray:
    """H_k(ω) = 1/(ω_k²(1 + iη) − ω²) (s² per unit modal mass): (frequencies, modes)."""
    w = 2 * np.pi * np.asarray(freq, dtype=float)[:, None]
    wk2 = (2 * np.pi * np.asarray(mode_frequency, dtype=float))[None, :] ** 2
    return 1.0 / (wk2 * (1 + 1j * eta) - w**2)


def _antiderivative(a, w):
    """∫₀^ω dω'/(a − ω'²) for complex a off the positive real axis, real ω ≥ 0."""
    s = np.sqrt(a)
    return np.arctanh(w / s) / s


def _mode_terms(c, w0, w1):
    """For each mode's pole c (modes): ∫ dω/(c − ω²) over [w0, w1] and ln((c − w1²)/(c − w0²)), the
    parts of :func:`_moments` that belong to one mode, (intervals, modes)."""
    return (_antiderivative(c, w1) - _antiderivative(c, w0)), np.log((c - w1**2) / (c - w0**2))


def _moments(a, b, ta, tb, w0):
    """∫ K dω and ∫ (ω − w0) K dω over [w0, w1] for K = ω²/((a − ω²)(b − ω²)), by partial
    fractions K = [a/(a − ω²) − b/(b − ω²)]/(b − a) and ∫ω dω/(c − ω²) = −½ ln(c − ω²), from the
    two poles' :func:`_mode_terms` ``ta`` and ``tb``; Im(c − ω²) keeps its sign along the real
    axis, so neither artanh nor the log of the ratio crosses a cut."""
    m0 = (a * ta[0] - b * tb[0]) / (b - a)
    m1 = (-0.5 * a * ta[1] + 0.5 * b * tb[1]) / (b - a)
    return m0, m1 - w0 * m0


def velocity_kernel(n_samples: int, dt: float, mode_frequency, eta: float, j, k,
                    kernel: str = "bin", freq=None) -> np.ndarray:
    """K_jk per bin of an N-sample segment (module doc) for mode pairs (j[i], k[i]): (bins, pairs).
    ``freq``: with the point kernel, some of the segment's bins below its Nyquist bin (Hz) instead
    of all of them."""
    if kernel not in KERNELS:
        raise ValueError(f"kernel must be one of {KERNELS}, got {kernel!r}")
    wk2 = (2 * np.pi * np.asarray(mode_frequency, dtype=float)) ** 2
    j, k = np.asarray(j), np.asarray(k)
    if freq is not None and kernel != "point":
        raise ValueError("a subset of bins (freq) needs the point kernel")
    if kernel == "point":
        if freq is not None:
            freq = np.asarray(freq, dtype=float)
            H = receptance(freq, mode_frequency, eta)
            w2 = (2 * np.pi * freq) ** 2
            return (np.where(freq == 0, 1.0, 2.0) * w2)[:, None] * H[:, j] * np.conj(H[:, k])
        freq = np.fft.rfftfreq(n_samples, dt)
        H = receptance(freq, mode_frequency, eta)
        weight = np.full(freq.size, 2.0)
        weight[0] = 1.0
        if n_samples % 2 == 0:
            weight[-1] = 1.0
        w2 = (2 * np.pi * freq) ** 2
        return (weight * w2)[:, None] * H[:, j] * np.conj(H[:, k])
    freq = np.fft.rfftfreq(n_samples, dt)
    df = 1.0 / (n_samples * dt)
    am = (wk2 * (1 + 1j * eta))[None, :]            # each mode's poles, (1, modes)
    bm = (wk2 * (1 - 1j * eta))[None, :]
    a, b = am[:, j], bm[:, k]
    w = 2 * np.pi * freq[:, None]
    dw = 2 * np.pi * df
    # the transcendental parts depend on one mode each: taken per mode, then paired
    pair = lambda t, idx: (t[0][:, idx], t[1][:, idx])
    ta, tb = _mode_terms(am, w[:-1], w[1:]), _mode_terms(bm, w[:-1], w[1:])
    m0, m1 = _moments(a, b, pair(ta, j), pair(tb, k), w[:-1])  # the intervals between neighbouring bins
    out = np.zeros((freq.size, j.size), dtype=complex)
    out[:-1] += m0 - m1 / dw                         # falling half of bin b's hat
    out[1:] += m1 / dw                               # rising half of bin b + 1's
    f_top = 0.5 / dt
    if f_top > freq[-1]:                             # odd N: the last bin also holds up to f_s/2
        top = np.full((1, 1), 2 * np.pi * f_top)
        ta, tb = _mode_terms(am, w[-1:], top), _mode_terms(bm, w[-1:], top)
        out[-1] += _moments(a, b, pair(ta, j), pair(tb, k), w[-1:])[0][0]
    return (2.0 / df) * out / (2 * np.pi)            # dω = 2π df


def _face_points(modes: CupModes, face):
    """Gauss points (r, z) and weights r ds (m²/rad) along one section segment of the outer
    surface, three per mesh edge on it."""
    _, (r0, z0), (r1, z1), _ = face
    p = modes.mesh.p
    d = np.array([r1 - r0, z1 - z0])
    length = float(np.hypot(*d))
    rel = p - np.array([[r0], [z0]])
    along = d @ rel / length
    across = np.abs(d[0] * rel[1] - d[1] * rel[0]) / length
    tol = 1e-9 * max(length, modes.cup.wall_thickness)
    s = np.unique(np.round(along[(across < tol) & (along > -tol) & (along < length + tol)], 12))
    mid, half = 0.5 * (s[1:] + s[:-1]), 0.5 * np.diff(s)
    sg = (mid[:, None] + half[:, None] * _GAUSS_X[None, :]).ravel()
    wg = (half[:, None] * _GAUSS_W[None, :]).ravel()
    r = r0 + d[0] * sg / length
    z = z0 + d[1] * sg / length
    return r, z, wg * r


def face_gram(modes: CupModes, face) -> tuple[np.ndarray, float]:
    """∫ φ_j·n φ_k·n dS over one outer face (section segment (name, p0, p1, normal) of
    ``cup.outer_faces()``, revolved): (modes, modes), and the face's area (m²)."""
    r, z, w = _face_points(modes, face)
    normal = face[3]
    sv = modes.section_values(r, z)  # (section modes, 3, G)
    psi = normal[0] * sv[:, 0] + normal[1] * sv[:, 2]
    g_sec = (psi * w[None, :]) @ psi.T
    sec, n, ori = modes.section, modes.harmonic, modes.orientation
    same = (n[:, None] == n[None, :]) & (ori[:, None] == ori[None, :])
    theta = np.where(n == 0, 2 * np.pi, np.pi)[:, None]
    return np.where(same, theta * g_sec[np.ix_(sec, sec)], 0.0), float(2 * np.pi * w.sum())


class ModalWallResponse:
    """Accumulates the modal response of ``modes`` to segments of force records at ``points``
    (or of any record columns whose generalized forces per unit entry are ``coupling``, modes ×
    columns).

    Each segment holds ``n_samples`` samples ``dt`` apart. :meth:`add_segment` (a record, samples ×
    points, N) or :meth:`add_spectra` (its DFT ×Δt, bins × points, N s) adds to ``velocity_energy``
    (faces × bins, m² s⁻¹ Hz⁻¹) and ``kinetic_energy`` (modes × bins, J s Hz⁻¹); ``faces`` are the
    names of ``cup.outer_faces()``, ``face_area`` their areas (m²). See the module doc. It keeps
    arrays only, not the modes, so that a run's checkpoint can hold it. Its mode pairs are pairs
    (s, t) of section modes of one harmonic: the cos pair and the sin pair of two sections share
    their kernel, Gram and Rayleigh entries, so one weight serves Q_cs Q̄_ct + Q_ss Q̄_st.

    With a ``medium``, each flat face facing out along z (the lid's top, the bottom's underside)
    also accumulates its baffled Rayleigh radiation, ``rayleigh_energy`` (faces × bins, J/Hz; zero
    for the others, and for a clamped cup's bottom, whose underside is held fixed): Σ_jk Q_j Q̄_k
    K_jk R_jk(f_b) with the radiation matrices of :mod:`acoustic.rayleigh` up to
    :data:`RAYLEIGH_TOP` × the highest mode, and above it R_jk = ρc S C_jk (radiation efficiency
    1), where only the modes' far tails remain: there the face radiates ρc S times its
    ``velocity_energy``. The matrices are built per harmonic between section modes
    (:func:`acoustic.rayleigh.disc_radiation_blocks`; a cos and a sin mode share their section's,
    and modes of different harmonic or orientation do not couple) and kept for the response's
    pairs at those bins only. With a
    ``rayleigh_step`` (Hz) the matrices are computed that far apart and 4 to the octave and
    interpolated to the bins by a cubic spline of R/f² (a long record's many bins; coupling.stages.sound_narrowband_power). With
    ``freq`` (point kernel only) the response holds those of the segment's bins (below its
    Nyquist bin), so that a long record can be taken a block of bins at a time."""

    def __init__(self, modes: CupModes, points: ContactPoints | None, n_samples: int, dt: float,
                 eta: float, kernel: str = "bin", medium: Air | None = None, coupling=None,
                 rayleigh_step: float | None = None, freq=None):
        self.n_samples, self.dt, self.eta, self.kernel = n_samples, dt, eta, kernel
        self.rayleigh_step = rayleigh_step
        self.mode_frequency, self.mode_harmonic = modes.frequency.copy(), modes.harmonic.copy()
        self.freq = np.fft.rfftfreq(n_samples, dt) if freq is None else np.asarray(freq, dtype=float)
        # (modes, P): each record column's generalized force per unit entry
        self.coupling = modal_coupling(modes, points) if coupling is None else np.asarray(coupling, dtype=float)
        faces = modes.cup.outer_faces()
        self.faces = [f[0] for f in faces]
        grams, areas = zip(*(face_gram(modes, f) for f in faces))
        self.face_area = np.array(areas)
        mean_gram = np.stack(grams) / self.face_area[:, None, None]  # (faces, modes, modes)
        K = modes.frequency.size
        # the pairs are those of section modes: a cos and a sin mode of one section have the same
        # frequency, kernel, Gram and Rayleigh entries, so each section pair (s, t) stands for the cos
        # pair and the sin pair at once, Q_cs Q̄_ct + Q_ss Q̄_st (an n = 0 section has no sin mode)
        sec, ori, n_sec = modes.section, modes.orientation, modes.section_harmonic
        S = n_sec.size
        self._cos = np.zeros(S, dtype=int)
        self._cos[sec[ori == 0]] = np.flatnonzero(ori == 0)
        self._sin = np.full(S, K)               # column K of the padded Q: zeros
        self._sin[sec[ori == 1]] = np.flatnonzero(ori == 1)
        s, t = np.triu_indices(S)
        weight = mean_gram[:, self._cos[s], self._cos[t]]           # zero between different harmonics
        keep = np.flatnonzero(np.any(weight != 0.0, axis=0) | (s == t))
        keep = keep[np.argsort(n_sec[s[keep]] > 0, kind="stable")]  # the n = 0 pairs first
        self._s, self._t = s[keep], t[keep]
        self._n0 = int(np.count_nonzero(n_sec[self._s] == 0))
        twice = np.where(self._s == self._t, 1.0, 2.0)             # Σ_st = Σ_s=t + 2 Re Σ_s<t
        self._face_weight = weight[:, keep] * twice[None, :]        # (faces, pairs)
        self._kern = velocity_kernel(n_samples, dt, modes.section_frequency, eta, self._s, self._t, kernel, freq)
        diag = np.full(S, -1)
        diag[self._s[self._s == self._t]] = np.flatnonzero(self._s == self._t)
        self._diag = diag[sec]                                     # each mode's pair (s, s)
        self.velocity_energy = np.zeros((len(faces), self.freq.size))
        self.kinetic_energy = np.zeros((K, self.freq.size))
        self.segments = 0
        self.rayleigh_energy = None
        if medium is not None:
            top = RAYLEIGH_TOP * modes.frequency.max()
            self._n_low = int(np.searchsorted(self.freq, top, side="right"))  # freq ascending
            flat, rows = [], []
            for i, face in enumerate(faces):
                # the clamped bottom's underside is held fixed: its modal shapes are rounding there
                fixed = face[0] == "bottom" and modes.support == "clamped"
                if face[0] in ("bottom", "lid") and not fixed:
                    R = self._face_rayleigh(modes, face, medium)
                    if R is not None:
                        flat.append(i)
                        rows.append(R * twice[None, :])
            self._ray_faces = np.array(flat, dtype=int)
            self._rayleigh = np.array(rows).reshape(len(flat), self._n_low, self._s.size)
            self._ray_scale = medium.rho * medium.c * self.face_area[self._ray_faces]
            self.rayleigh_energy = np.zeros((len(faces), self.freq.size))

    def _face_rayleigh(self, modes, face, medium) -> np.ndarray | None:
        """R_jk(f_b) of one flat face for this response's pairs at its bins up to RAYLEIGH_TOP ×
        the highest mode, (those bins, pairs); None where no mode moves the face."""
        r, z, w = _face_points(modes, face)
        sv = modes.section_values(r, z)
        psi = face[3][0] * sv[:, 0] + face[3][1] * sv[:, 2]  # (section modes, points)
        if np.abs(psi).max() == 0.0:
            return None
        fl = self.freq[:self._n_low]
        step = self.rayleigh_step
        fp = fl[fl > 0]
        coarse = None
        if step is not None and fp.size > 8:
            # R varies with f on the scale c/(2π × the face's size) and as a power of f towards 0 Hz
            # (f² for a net volume velocity, f⁴ for a dipole): a cubic spline of R/f² through points
            # ``step`` apart and 4 to the octave stands in for a Rayleigh integral at every bin
            lin = np.linspace(fp[0], fp[-1], int(np.ceil((fp[-1] - fp[0]) / step)) + 1)
            geo = np.geomspace(fp[0], fp[-1], int(np.ceil(4 * np.log2(fp[-1] / fp[0]))) + 1)
            coarse = np.unique(np.concatenate([lin, geo]))
        if coarse is not None and coarse.size < fp.size:
            from scipy.interpolate import CubicSpline
            Rc = self._pair_rayleigh(modes, r, w, psi, coarse, medium)
            R = np.zeros((fl.size, self._s.size))
            R[fl > 0] = CubicSpline(coarse, Rc / coarse[:, None] ** 2, axis=0)(fp) * fp[:, None] ** 2
        else:
            R = self._pair_rayleigh(modes, r, w, psi, fl, medium)
        return R

    def _pair_rayleigh(self, modes, r, w, psi, freq, medium) -> np.ndarray:
        """R_st at ``freq`` for this response's section pairs (frequencies, pairs), from the face's
        per-harmonic blocks."""
        n_sec = modes.section_harmonic
        blocks = disc_radiation_blocks(r, w, psi, n_sec, freq, medium)  # harmonics in ascending order
        count = np.bincount(n_sec)
        offset = np.concatenate([[0], np.cumsum(count**2)[:-1]])  # each block's start, flattened
        pos = np.zeros(n_sec.size, dtype=int)  # each section mode's place in its harmonic's block
        for n in blocks:
            pos[n_sec == n] = np.arange(count[n])
        n = n_sec[self._s]
        flat = np.concatenate([B.reshape(freq.size, -1) for B in blocks.values()], axis=1)
        return flat[:, offset[n] + pos[self._s] * count[n] + pos[self._t]]

    def generalized_forces(self, spectra) -> np.ndarray:
        """Q_k(ω) (N s per √kg): (bins, modes) from point force spectra (bins, P)."""
        return np.asarray(spectra) @ self.coupling.T

    def add_segment(self, forces) -> None:
        forces = np.asarray(forces, dtype=float)
        if forces.shape[0] != self.n_samples:
            raise ValueError(f"a segment holds {self.n_samples} samples, got {forces.shape[0]}")
        on = np.flatnonzero(np.any(forces != 0.0, axis=0))  # few patches are touched in a segment
        f = forces[:, on]
        # the DFT is linear: transformed where there are fewer columns, the touched ones or the modes
        if on.size < self.coupling.shape[0]:
            F = np.fft.rfft(f, axis=0) * self.dt
            ri = np.concatenate([F.real, F.imag]) @ self.coupling[:, on].T
            self._accumulate(ri[:F.shape[0]] + 1j * ri[F.shape[0]:])
        else:
            self._accumulate(np.fft.rfft(f @ self.coupling[:, on].T, axis=0) * self.dt)

    def add_spectra(self, spectra) -> None:
        self._accumulate(self.generalized_forces(spectra))

    def _accumulate(self, Q) -> None:
        Qp = np.concatenate([Q, np.zeros((Q.shape[0], 1))], axis=1)
        n0, s, t = self._n0, self._s, self._t
        cs, ct, ss, st = self._cos[s], self._cos[t], self._sin[s[n0:]], self._sin[t[n0:]]
        nb, n_low = Q.shape[0], self._n_low if self.rayleigh_energy is not None else 0
        vel = np.empty((nb, len(self.faces)))
        ray = self.rayleigh_energy is not None and self._ray_faces.size
        # a few bins at a time: the (bins, pairs) products then stay in the cache (3x faster)
        step = max(1, ACCUMULATE_BYTES // (16 * s.size))
        for b0 in range(0, nb, step):
            b1 = min(nb, b0 + step)
            q = Qp[b0:b1]
            x = q[:, cs]
            x *= np.conj(q[:, ct])
            x[:, n0:] += q[:, ss] * np.conj(q[:, st])
            x *= self._kern[b0:b1]
            qq = np.ascontiguousarray(x.real)  # (bins, pairs), contiguous for the products below
            vel[b0:b1] = qq @ self._face_weight.T
            if ray and b0 < n_low:
                e = min(b1, n_low)
                self.rayleigh_energy[self._ray_faces, b0:e] += np.einsum("fbp,bp->fb", self._rayleigh[:, b0:e],
                                                                         qq[:e - b0])
        self.velocity_energy += vel.T
        self.kinetic_energy += 0.5 * ((Q * np.conj(Q)) * self._kern[:, self._diag]).real.T
        if ray:
            # above RAYLEIGH_TOP × the highest mode R_jk = ρc S C_jk: ρc S times the face's ⟨v_n²⟩
            f = self._ray_faces
            self.rayleigh_energy[f, n_low:] += self._ray_scale[:, None] * vel[n_low:, f].T
        self.segments += 1


def normal_velocity(modes: CupModes, points: ContactPoints, spectra, freq, eta: float,
                    at: ContactPoints) -> np.ndarray:
    """v_n(ω, x) = iω Σ_k H_k Q_k φ_k(x)·n (m/s · s) at the points ``at`` (along their normals),
    for force spectra (frequencies, P) at ``points``, at the frequencies ``freq`` (Hz):
    (frequencies, points of ``at``)."""
    Q = np.asarray(spectra) @ modal_coupling(modes, points).T
    q = Q * receptance(freq, modes.frequency, eta)
    return 1j * 2 * np.pi * np.asarray(freq)[:, None] * (q @ modal_coupling(modes, at))


def radiated_energy(freq, velocity_energy, faces, face_area, plates: dict[str, Plate],
                    medium: Air = AIR) -> np.ndarray:
    """dE/df (J/Hz) radiated by each face named in ``plates``: ρc S σ(f) × ``velocity_energy``.

    σ(f) is the radiation efficiency of a baffled finite plate of the face's size
    (:func:`acoustic.fastpath.plate_radiation_efficiency`: Maidanik's edge and corner modes below
    coincidence, piston-like 4S(f/c)² below the plate's first mode), applied to the modal
    velocity the cup really has. It is a band average over a plate's many modes: it neglects what
    a single mode's shape does to its radiation (the net volume velocity of an n = 0 lid mode,
    the cancellation between the lobes of an n ≥ 2 side mode), the curvature of the side and the
    coupling of the faces through the air; faces without a plate (an open cup's rim and inner
    faces) are left out, as the plate models leave them. Returns (len(plates), bins) in the
    order of ``plates``."""
    out = []
    for name, plate in plates.items():
        i = list(faces).index(name)
        sigma = plate_radiation_efficiency(np.maximum(freq, 1e-9), plate, medium)
        out.append(medium.rho * medium.c * face_area[i] * sigma * velocity_energy[i])
    return np.array(out)

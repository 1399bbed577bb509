"""The wall path through the cup's modes (``acoustic.wall_model = "modal"``).

The sound recorder's wall-patch forces (coupling.stages.sound: held contacts on the real
clock, impacts time-compressed for softened contacts) act at the patch centres on the inner
faces, the normal force along the face's normal out of the cavity and the friction force along
the face's two in-plane directions; the normal force's first moments about the patch centre
move it to where it acts within the patch, to first order (:func:`patch_coupling`). They drive
the modes of the case's cup
(acoustic.cup_modes: the case's inner radius and height, wall thickness, wall material and lid,
``acoustic.wall_support``: the outer bottom face clamped to the shaker table, the default, or
free; every mode below ``acoustic.modal_f_max``, default 20 kHz). Forces
within a patch add coherently, and so do the patches: all of them drive the same modes.
acoustic.modal_response accumulates the outer faces' normal-velocity spectra and each mode's
kinetic energy. The flat faces (the lid's top; the bottom's underside, still when clamped)
radiate by the baffled Rayleigh integral of their modal velocity (acoustic.rayleigh: the
baffle is the approximation); the side, curved, radiates ρc S σ(f) ⟨v_n²⟩ with the finite-plate
radiation efficiency of the plate model's side plate (acoustic.modal_response.radiated_energy
says what that neglects).

Above the highest mode the modal model has no response at all (no residual stiffness term):
with the default 20 kHz it covers the audible band only; ``modal_f_max = 50000`` takes the modes
to the top band edge, on a finer section mesh (acoustic.cup_modes.section_divisions), at about
five times the build and the work per segment of 20 kHz (docs/modal_build_cost.md). The modes
are solved once per cup and
cached in $GRAINDAMP_CACHE/cup_modes (else ~/.cache/graindamp/cup_modes).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from acoustic.axisym_elastic import Solid
from acoustic.cup_modes import Cup, cup_modes
from acoustic.modal_response import ContactPoints, ModalWallResponse, modal_coupling, radiated_energy
from dem.ledger import WALLS


def modes_cache_dir() -> Path:
    """Where cup modes are kept: $GRAINDAMP_CACHE/cup_modes, else ~/.cache/graindamp/cup_modes."""
    return Path(os.environ.get("GRAINDAMP_CACHE", Path.home() / ".cache" / "graindamp")) / "cup_modes"


def case_cup_modes(case):
    """The modes of the case's cup on its ``acoustic.wall_support`` below ``acoustic.modal_f_max``
    (cached, keyed by both)."""
    c, wm = case.container, case.wall_material
    cup = Cup(c.inner_radius, c.inner_height, c.wall_thickness, c.lid)
    solid = Solid(wm.youngs_modulus, wm.poisson_ratio, wm.density)
    a = case.acoustic
    return cup_modes(cup, solid, a.wall_support, f_max=a.modal_f_max, cache_dir=modes_cache_dir())


def patch_points(patches) -> ContactPoints:
    """The force columns of the records (coupling.stages.sound.WallPatches: normal, then in-plane)
    as points on the inner faces: each patch's centre three times, with its normal out of the
    cavity (−z on the bottom, +r on the side, +z on the lid), then its two in-plane directions
    (x and y on bottom and lid, θ and z on the side)."""
    R, H, c, n = patches.R, patches.H, patches.centre, patches.count
    disc = lambda sl: (np.hypot(c[sl, 0], c[sl, 1]), np.arctan2(c[sl, 1], c[sl, 0]))
    o = patches.offsets
    r_b, th_b = disc(slice(o[0], o[1]))
    parts = [(r_b, th_b, np.zeros_like(r_b), -1.0)]
    parts.append((np.full(o[2] - o[1], R), c[o[1]:o[2], 0], c[o[1]:o[2], 1], None))
    if patches.lid:
        r_l, th_l = disc(slice(o[2], n))
        parts.append((r_l, th_l, np.full_like(r_l, H), 1.0))
    r, th, z = (np.concatenate([q[i] for q in parts]) for i in range(3))
    e = np.zeros((n, 3, 3))  # per patch: normal, t1, t2 in (r, θ, z) at the centre
    for (rr, tt, _, nz), sl in zip(parts, (slice(o[0], o[1]), slice(o[1], o[2]), slice(o[2], n))):
        if nz is None:
            e[sl] = np.eye(3)
        else:
            cs, sn = np.cos(tt), np.sin(tt)
            e[sl, 0, 2] = nz
            e[sl, 1] = np.stack([cs, -sn, np.zeros_like(cs)], axis=1)  # x̂
            e[sl, 2] = np.stack([sn, cs, np.zeros_like(cs)], axis=1)   # ŷ
    twice = lambda a: np.repeat(a, 2)
    return ContactPoints(np.concatenate([r, twice(r)]), np.concatenate([th, twice(th)]),
                         np.concatenate([z, twice(z)]), np.concatenate([e[:, 0], e[:, 1:].reshape(-1, 3)]))


def patch_coupling(modes, patches, step: float | None = None) -> np.ndarray:
    """The generalized force on every mode of a unit entry in each record column, (modes, 5 count):
    φ_k·e at the patch centres for the force columns (:func:`patch_points`), and for the moment
    columns the derivative of φ_k·n along the in-plane axis (∂/∂x, ∂/∂y on the discs, ∂/∂(Rθ),
    ∂/∂z on the side) at the centre, by central differences ``step`` apart (default 1e-3 patch):
    a normal force F at offset d from the centre then drives F φ·n(c) + F d·∇(φ·n)(c), its value
    at the true point to first order in d."""
    if patches.components != 5:
        raise ValueError("the modal model's records have five columns per patch (WallPatches(components=5))")
    h = 1e-3 * patches.p if step is None else step
    pts = patch_points(patches)
    n, o, R = patches.count, patches.offsets, patches.R
    normal = ContactPoints(pts.r[:n], pts.theta[:n], pts.z[:n], pts.normal[:n])
    x, y = normal.r * np.cos(normal.theta), normal.r * np.sin(normal.theta)
    side = np.zeros(n, bool)
    side[o[1]:o[2]] = True
    grads = []
    for axis in (0, 1):
        moved = []
        for sign in (1.0, -1.0):
            dx = sign * h * (axis == 0)
            dy = sign * h * (axis == 1)
            r = np.where(side, normal.r, np.hypot(x + dx, y + dy))
            th = np.where(side, normal.theta + (sign * h / R if axis == 0 else 0.0), np.arctan2(y + dy, x + dx))
            z = normal.z + np.where(side & (axis == 1), sign * h, 0.0)
            moved.append(modal_coupling(modes, ContactPoints(r, th, z, normal.normal)))
        grads.append((moved[0] - moved[1]) / (2 * h))
    moment = np.stack(grads, axis=2).reshape(modes.frequency.size, 2 * n)  # columns 2 patch + axis
    return np.concatenate([modal_coupling(modes, pts), moment], axis=1)


def modal_recorder(case, patches, plan, medium) -> ModalWallResponse:
    """The modal response the sound recorder feeds, on its segment grid, in air ``medium``."""
    modes = case_cup_modes(case)
    return ModalWallResponse(modes, None, plan.segment_samples, plan.dt, case.acoustic.wall_loss_factor,
                             kernel="bin", medium=medium, coupling=patch_coupling(modes, patches))


def modal_wall_spectra(response: ModalWallResponse, plates, medium, flat: str = "rayleigh") -> np.ndarray:
    """dE/df (J/Hz) radiated by bottom, side and lid, (3, bins), summed over the segments: the
    flat faces by their Rayleigh integral (``flat="rayleigh"``, needs a response built with a
    medium) or, like the side, by the plate's radiation efficiency (``flat="plate"``)."""
    named = {w: plates[i] for i, w in enumerate(WALLS) if w in response.faces}
    out = np.zeros((len(WALLS), response.freq.size))
    rad = radiated_energy(response.freq, response.velocity_energy, response.faces,
                          response.face_area, named, medium)
    for row, w in zip(rad, named):
        out[WALLS.index(w)] = row
        if flat == "rayleigh" and w != "side":
            out[WALLS.index(w)] = response.rayleigh_energy[response.faces.index(w)]
    return out


def modal_variables(response: ModalWallResponse, duration: float) -> tuple[dict, dict]:
    """acoustic.nc's modal variables and coordinates: the outer faces' mean-square normal-velocity
    PSD and each mode's time-averaged kinetic energy over ``duration`` (s of wall record)."""
    scale = 1.0 / duration if duration > 0 else 0.0
    df = 1.0 / (response.n_samples * response.dt)
    area = response.face_area
    surface = (response.velocity_energy * area[:, None]).sum(axis=0) / area.sum()
    variables = {
        "wall_velocity_psd": (("outer_face", "frequency"), response.velocity_energy * scale, {
            "units": "m2 s-2 Hz-1", "long_name": "one-sided PSD of the outer face's normal velocity, "
            "mean square over the face (modal wall model)"}),
        "wall_velocity_psd_surface": (("frequency",), surface * scale, {
            "units": "m2 s-2 Hz-1", "long_name": "one-sided PSD of the normal velocity, mean square over "
            "the whole outer surface (modal wall model)"}),
        "modal_kinetic_energy": (("mode",), response.kinetic_energy.sum(axis=1) * df * scale, {
            "units": "J", "long_name": "time-averaged kinetic energy of each mode of the cup "
            "(unit modal mass; cos and sin orientations of a pair are separate modes)"}),
    }
    coords = {"outer_face": response.faces,
              "outer_face_area": (("outer_face",), area, {"units": "m2", "long_name": "area of the outer face"}),
              "mode": np.arange(response.mode_frequency.size),
              "mode_frequency": (("mode",), response.mode_frequency, {"units": "Hz",
                                                                       "long_name": "natural frequency of the mode"}),
              "mode_harmonic": (("mode",), response.mode_harmonic,
                                {"units": "1", "long_name": "circumferential harmonic n"})}
    return variables, coords

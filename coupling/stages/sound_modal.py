"""The wall path through the cup's modes (``acoustic.wall_model = "modal"``).

The sound recorder's wall-patch forces (coupling.stages.sound: held contacts on the real
clock, impacts time-compressed for softened contacts) act at the patch centres on the inner
faces, the normal force along the face's normal out of the cavity and the friction force along
the face's two in-plane directions, and drive the modes of the case's cup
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
with the default 20 kHz it covers the audible band only. The modes are solved once per cup and
cached in $GRAINDAMP_CACHE/cup_modes (else ~/.cache/graindamp/cup_modes).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from acoustic.axisym_elastic import Solid
from acoustic.cup_modes import Cup, cup_modes
from acoustic.modal_response import ContactPoints, ModalWallResponse, radiated_energy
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
    """The force columns of the records (coupling.stages.sound.WallPatches) as points on the
    inner faces: each patch's centre three times, with its normal out of the cavity (−z on the
    bottom, +r on the side, +z on the lid), then its two in-plane directions (x and y on bottom
    and lid, θ and z on the side). A square patch whose centre lies outside the disc is moved
    radially onto its rim."""
    R, H, p = patches.R, patches.H, patches.p
    edge = -R + p * np.arange(patches.nb)
    cx = 0.5 * (edge + np.minimum(edge + p, R))
    X, Y = np.meshgrid(cx, cx, indexing="ij")  # flat index ix * nb + iy, as WallPatches
    r_disc = np.minimum(np.hypot(X, Y).ravel(), R)
    th_disc = np.arctan2(Y, X).ravel()
    arc = p * np.arange(patches.ns) / R
    th_side = 0.5 * (arc + np.minimum(arc + p / R, 2 * math.pi))
    zc = p * np.arange(patches.nz)
    z_side = 0.5 * (zc + np.minimum(zc + p, H))
    TH, Z = np.meshgrid(th_side, z_side, indexing="ij")  # offsets[1] + js * nz + jz
    c, s, zero, one = np.cos(th_disc), np.sin(th_disc), np.zeros_like(th_disc), np.ones_like(th_disc)
    disc_x = np.stack([c, -s, zero], axis=1)  # x̂ and ŷ in (r, θ, z) at the patch centre
    disc_y = np.stack([s, c, zero], axis=1)
    ns = TH.size
    side = lambda v: np.tile(np.asarray(v, float), (ns, 1))
    parts = [(r_disc, th_disc, zero, np.stack([zero, zero, -one], axis=1), disc_x, disc_y),
             (np.full(ns, R), TH.ravel(), Z.ravel(), side((1, 0, 0)), side((0, 1, 0)), side((0, 0, 1)))]
    if patches.lid:
        parts.append((r_disc, th_disc, np.full_like(r_disc, H), np.stack([zero, zero, one], axis=1), disc_x, disc_y))
    r, th, z = (np.concatenate([q[i] for q in parts]) for i in range(3))
    normal, t1, t2 = (np.concatenate([q[i] for q in parts]) for i in (3, 4, 5))
    # columns: normal of every patch, then (t1, t2) of each patch in turn
    tangential = np.stack([t1, t2], axis=1).reshape(-1, 3)
    twice = lambda a: np.repeat(a, 2)
    return ContactPoints(np.concatenate([r, twice(r)]), np.concatenate([th, twice(th)]),
                         np.concatenate([z, twice(z)]), np.concatenate([normal, tangential]))


def modal_recorder(case, patches, plan, medium) -> ModalWallResponse:
    """The modal response the sound recorder feeds, on its segment grid, in air ``medium``."""
    modes = case_cup_modes(case)
    return ModalWallResponse(modes, patch_points(patches), plan.segment_samples, plan.dt,
                             case.acoustic.wall_loss_factor, kernel="bin", medium=medium)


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

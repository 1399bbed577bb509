"""k-Wave windows that calibrate the analytic sound sum (acoustic.method = "field").

After the analysis window the DEM runs on for ``acoustic.field_windows`` windows of
``acoustic.field_window`` (real time), spread over one drive period. In each window:

* particles path: the DEM steps in lockstep with k-Wave (acoustic.stream): before each
  k-Wave step it advances one sample interval, and each ball's dipole force on the air,
  2πρ₀a³A, goes into the grid cell it is in (balls in one cell add, so neighbours pushing
  on each other cancel as they do in air); nothing but the closed-surface record is kept;
* wall path: the window's wall-patch forces drive each wall as an infinite damped plate
  (acoustic.plate.surface_velocity) and the outer-surface velocity radiates from a
  monopole sheet in a second k-Wave run (its closed-surface energy halved: a free sheet
  radiates to both sides). It is compared with the analytic infinite-plate energy of the
  same forces, so the ratio carries what the field adds (the cup's finite, curved surface,
  interference between patches). It runs only with acoustic.wall_model = "infinite_plate":
  the finite-plate model's reverberant field has no velocity distribution to radiate from.

The ball sources are high-passed at 2 kHz (first order): a ball's net change of momentum over
a window is carried by an incompressible near-field flow, which a window of a millisecond
cannot let return and which would leak into the low bands; the analytic comparison is
filtered the same way. Impact sound below 2 kHz carries ~1e-4 of the audible band's energy
(it grows as f^4).

The same window's forces also feed a fresh analytic recorder; the field energy over the
analytic energy, per band and path, then scales the analysis window's analytic energies.
Bands above what the grid resolves (3 points per wavelength) keep the analytic value.

Approximations, stated: the container is transparent to the air field (the interior
field is the free field of the balls; the mass law or the opening then takes it outside,
as on the analytic path); the inward half of the wall sheet crosses the cup instead of
being reflected; bending waves do not cross between bottom, side and lid.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from acoustic.field import FieldGrid
from acoustic.fastpath import Plate
from acoustic.plate import plate_sheet, surface_velocity
from acoustic.stream import StepSources, run_field_streamed
from coupling.case.materials import case_air

from coupling.stages.sound import SoundRecorder, band_energies, sample_plan

if TYPE_CHECKING:  # dem.simulation imports Warp; the type alone needs none of it
    from dem.simulation import Simulation

PPW_MIN = 3.0  # points per wavelength the field is trusted to
HIGH_PASS = 2.0e3  # Hz, corner of the high-pass on the ball sources (module doc)
MARGIN = 3


def field_grid(case, dt: float, nt: int) -> FieldGrid:
    """Cubic grid holding the container's outer box strictly inside the recording surface."""
    a, c = case.acoustic, case.container
    dx = a.grid_spacing
    half = max(c.inner_radius + c.wall_thickness, 0.5 * c.inner_height + c.wall_thickness)
    n = 2 * (a.pml_size + MARGIN + int(math.ceil(half / dx)) + 2)
    return FieldGrid(n=n, dx=dx, dt=dt, nt=nt, pml_size=a.pml_size, margin=MARGIN,
                     medium=case_air(case).acoustic)


def outer_surface(case, dx: float):
    """Points on the container's outer faces (about dx apart), their wall, outward normal and area."""
    c = case.container
    R, H, h = c.inner_radius, c.inner_height, c.wall_thickness
    ro = R + h
    pts, wall, nrm, area = [], [], [], []
    g = np.arange(-ro + dx / 2, ro, dx)
    xx, yy = np.meshgrid(g, g, indexing="ij")
    disc = xx**2 + yy**2 <= ro**2
    for w, z, nz in ((0, -h, -1.0), (2, H + h, 1.0)):
        if w == 2 and not c.lid:
            continue
        k = int(disc.sum())
        pts.append(np.stack([xx[disc], yy[disc], np.full(k, z)], axis=1))
        wall.append(np.full(k, w))
        nrm.append(np.tile([0.0, 0.0, nz], (k, 1)))
        area.append(np.full(k, math.pi * ro**2 / k))
    nth = max(8, int(round(2 * math.pi * ro / dx)))
    nzs = max(1, int(round((H + 2 * h) / dx)))
    th = (np.arange(nth) + 0.5) * 2 * math.pi / nth
    zs = -h + (np.arange(nzs) + 0.5) * (H + 2 * h) / nzs
    T, Z = np.meshgrid(th, zs, indexing="ij")
    k = T.size
    pts.append(np.stack([ro * np.cos(T).ravel(), ro * np.sin(T).ravel(), Z.ravel()], axis=1))
    wall.append(np.full(k, 1))
    nrm.append(np.stack([np.cos(T).ravel(), np.sin(T).ravel(), np.zeros(k)], axis=1))
    area.append(np.full(k, 2 * math.pi * ro * (H + 2 * h) / k))
    return np.concatenate(pts), np.concatenate(wall), np.concatenate(nrm), np.concatenate(area)


def patch_centres(rec: SoundRecorder, case):
    """Outer-face position of every wall patch of the recorder (m, container frame)."""
    p = rec.patches
    c = case.container
    h = c.wall_thickness
    out = np.zeros((p.count, 3))
    ij = np.arange(p.nb * p.nb)
    x = -p.R + (ij // p.nb + 0.5) * p.p
    y = -p.R + (ij % p.nb + 0.5) * p.p
    out[: p.offsets[1]] = np.stack([x, y, np.full(ij.size, -h)], axis=1)
    js = np.arange(p.ns * p.nz)
    theta = (js // p.nz + 0.5) * p.p / p.R
    z = (js % p.nz + 0.5) * p.p
    out[p.offsets[1]: p.offsets[2]] = np.stack([(p.R + h) * np.cos(theta), (p.R + h) * np.sin(theta), z], axis=1)
    if p.lid:
        out[p.offsets[2]:] = np.stack([x, y, np.full(ij.size, p.H + h)], axis=1)
    return out


def microphones(case) -> tuple[np.ndarray, np.ndarray | None]:
    """(microphones, images) (container frame, m): the ISO 3744 positions of
    ``acoustic.measurement_surface``, then the near-field microphone 10 mm off the side wall at
    mid height. ``"hemisphere"``: the 10 key positions on 1 m about the point of the table plane
    (the cup's outer bottom face, z = −wall thickness) under the cup's axis, and every
    microphone's mirror image across that plane, where the free field is added (the rigid
    table's reflection, acoustic.levels); ``"sphere"``: the 20 free-field positions on 1 m about
    the container's centre, images None."""
    from acoustic.levels import iso3744_microphones

    c = case.container
    mid = 0.5 * c.inner_height
    near = np.array([[c.inner_radius + c.wall_thickness + 0.01, 0.0, mid]])
    surface = case.acoustic.measurement_surface
    centre = (0.0, 0.0, -c.wall_thickness) if surface == "hemisphere" else (0.0, 0.0, mid)
    mics, images = iso3744_microphones(1.0, centre, surface)
    mics = np.concatenate([mics, near])
    if images is not None:
        near_image = near.copy()
        near_image[:, 2] = 2 * centre[2] - near[:, 2]
        images = np.concatenate([images, near_image])
    return mics, images


def mic_exposures(result, points, edges, f_top, images=None) -> np.ndarray:
    """∫p² dt per band (Pa² s) at ``points`` (m, from the grid centre) by Kirchhoff-Helmholtz
    extrapolation from the recording surface, bands above f_top left at 0; with ``images``
    (the points mirrored across a rigid plane) the free field there is added to each point's."""
    from acoustic.power import kirchhoff_helmholtz, spectrum_band_energies

    freq, P = kirchhoff_helmholtz(result, points, f_max=f_top)
    if images is not None:
        P = P + kirchhoff_helmholtz(result, images, f_max=f_top)[1]
    return spectrum_band_energies(freq, P, edges)


def field_windows(case, sim: Simulation, progress=None) -> dict:
    """Per-band field/analytic ratios (path, band) from k-Wave windows after the analysis window,
    run on from ``sim`` (the DEM stage's Simulation, at the window's end)."""
    a, c = case.acoustic, case.container
    plan = sample_plan(case, sim.dt)
    dt, every, comp = plan.dt, plan.every, plan.compression
    n_samples = max(8, int(round(a.field_window / dt)))
    probe = field_grid(case, dt, 1)
    reach = math.sqrt(3) * (probe.surface_hi - probe.center) * probe.dx
    air = case_air(case).acoustic
    nt = n_samples + int(math.ceil(reach / (air.c * dt))) + 8
    grid = field_grid(case, dt, nt)
    centre = np.array([0.0, 0.0, 0.5 * c.inner_height])
    rho0 = air.rho
    edges = list(a.band_edges)
    f_top = air.c / (PPW_MIN * grid.dx)
    n_bands = len(edges) + 1
    upper = edges + [a.f_max]
    # a band is resolved when the grid carries its top and the window its bottom (a few bins)
    resolved = np.array([u <= f_top and (u >= 4.0 / (n_samples * dt)) for u in upper])
    mics, images = microphones(case)
    mics = mics - centre
    images = None if images is None else images - centre
    exposure = np.zeros((2, mics.shape[0], n_bands))
    field_e = np.zeros((2, n_bands))
    analytic_e = np.zeros((2, n_bands))
    period = 1.0 / case.drive.frequency
    t_first = sim.time
    alpha = 1.0 / (1.0 + 2 * math.pi * HIGH_PASS * dt)
    pts, wall_of_pt, _, area = outer_surface(case, grid.dx)
    # the field has wall velocities only for the infinite plate (a finite cup's shell modes would
    # need a structural model): with the finite-plate model the wall path stays analytic
    wall_field = a.wall_model == "infinite_plate"
    for w in range(a.field_windows):
        start = t_first + w * period / a.field_windows
        if sim.time < start:
            sim.run(int(round((start - sim.time) / sim.dt)))
        # the window's sources are the rows this recorder returns (block=1: one sample at a time),
        # compressed whole at softened stiffness; its analytic side must see the same, so no
        # held-contact separation here: the band ratio then calibrates the propagation, not the
        # source mapping
        rec = SoundRecorder(case, sim.dt, separate_held=False, modal=False, block=1)
        patch_series = []
        hp = {"x": None, "y": None}

        def collect(f):
            patch_series.append(rec(f))
            r = f.radius
            ids = f.ids
            accel = f.force / f.mass[:, None]
            accel[:, 2] -= case.dem.gravity  # a ball at rest pushes nothing into the air
            a_t = np.empty_like(accel)
            a_t[ids] = accel / comp
            # first-order high-pass per ball (state in original order): a ball's net impulse over
            # the window is a near-field flow, not sound, and a window too short for it to return
            # leaks it into the low bands (4.6x the energy below 5 kHz for one impact)
            if hp["x"] is None:
                hp["x"], hp["y"] = a_t, np.zeros_like(a_t)
            y = alpha * (hp["y"] + a_t - hp["x"])
            hp["x"], hp["y"] = a_t, y
            dipole = (2 * math.pi * rho0 * r**3)[:, None] * y[ids]
            rel = f.x - centre
            idx = np.rint(rel / grid.dx).astype(int) + grid.center
            return StepSources(np.ravel_multi_index(tuple(idx.T), (grid.n,) * 3), force=dipole)

        def sources_at(n):
            if n >= n_samples:
                return None
            sim.run(every - 1)
            got = []
            sim.step(on_forces=lambda f: got.append(collect(f)))
            return got[0]

        inside = run_field_streamed(grid, sources_at)
        rec.flush()
        field_e[0] += inside.band_energies(edges)
        exposure[0] += mic_exposures(inside, mics, edges, f_top, images)
        z = np.exp(-2j * math.pi * rec.freq * dt)
        h2 = np.abs(alpha * (1 - z) / (1 - alpha * z)) ** 2  # the same high-pass, on the analytic side
        analytic_e[0] += band_energies(rec.freq, rec.particles * h2, edges)
        if not wall_field:
            if progress is not None:
                progress("sound field", w + 1, a.field_windows, sim.time)
            continue
        analytic_e[1] += band_energies(rec.freq, rec.spectrum["wall"], edges)
        # wall path: the window's patch forces through each wall's plate to a radiating sheet
        forces = np.array(patch_series).T  # (patches, samples), normal force on the wall, outward
        centres = patch_centres(rec, case)
        velocity = np.zeros((pts.shape[0], n_samples))
        for wall in range(3):
            pick_p = rec.patches.wall_of == wall
            pick_s = wall_of_pt == wall
            if not pick_s.any() or not forces[pick_p].any():
                continue
            velocity[pick_s] = surface_velocity(pts[pick_s], centres[pick_p], forces[pick_p], dt, rec.plates[wall])
        sheet = plate_sheet(grid, pts - centre, velocity, area)
        outside = run_field_streamed(grid, sheet)
        field_e[1] += sheet.energy_factor * outside.band_energies(edges)
        if progress is not None:
            progress("sound field", w + 1, a.field_windows, sim.time)
        # the sheet's pressure outside is the wall's (the factor 1/2 is the inward half's energy)
        exposure[1] += mic_exposures(outside, mics, edges, f_top, images)
    ratio = np.ones((2, n_bands))
    ok = np.stack([resolved, resolved & wall_field]) & (analytic_e > 0)
    ratio[ok] = field_e[ok] / analytic_e[ok]
    method = np.where(ok, "k-Wave calibrated", "analytic").astype(object)
    if not wall_field:
        model = "finite-plate" if a.wall_model == "plate" else a.wall_model
        method[1] = f"analytic ({model} wall model; the field needs acoustic.wall_model = infinite_plate)"
    return {"ratio": ratio, "band_method": method, "field_energy": field_e, "analytic_energy": analytic_e,
            "exposure": exposure, "microphones": mics + centre, "wall_field": wall_field,
            "surface": case.acoustic.measurement_surface,
            "f_top": f_top, "windows": a.field_windows, "window": n_samples * dt, "grid_n": grid.n}

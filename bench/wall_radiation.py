"""Write docs/wall_radiation.md: the wall's radiation through k-Wave against analytic answers, and the
modal path's fast radiation against k-Wave on the paper's cup.

    python bench/wall_radiation.py [--dx 2.5e-3] [--fine 2.0e-3] [--out docs/wall_radiation.md]

1. A breathing sphere (a = 6 cells) and a baffled circular piston (a = 5 cells) on 1 mm grids
   (acoustic.wall_field), per band against W = ½ρc 4πa²|v|² (ka)²/(1 + (ka)²) and Morse's
   R = ρc πa² [1 − J₁(2ka)/(ka)]: how the error grows as the grid coarsens (points per wavelength).
2. The paper's cup (72 mm × 37.5 mm, 5 mm PMMA, lid on, bottom clamped; state c's case), driven
   by synthetic point forces on its inner faces, periodic with a 1 ms period (1 kHz harmonics,
   flat to 20 kHz, random phases): the radiated energy by octave band from k-Wave
   (acoustic.cup_field) against the modal path's analytic radiation of the same modal velocity
   (acoustic.modal_response: baffled Rayleigh integral for bottom and lid, finite-plate radiation
   efficiency for the side). Two forcings; the first also on a finer grid.
3. ISO 3744 levels from the first forcing's field: hemisphere over the table plane (the image of
   every microphone, acoustic.levels), the free-field sphere, and the microphone 10 mm off the
   side wall at mid height.
4. What each costs.
"""

from __future__ import annotations

import argparse
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from _provenance import stamp  # noqa: E402

OCTAVES = [(707.0, 1414.0), (1414.0, 2828.0), (2828.0, 5657.0), (5657.0, 11314.0), (11314.0, 20001.0)]
OCTAVE_NAMES = ["1 kHz", "2 kHz", "4 kHz", "8 kHz", "16 kHz (to 20 kHz)"]
REFERENCE_EDGES = np.array([5e3, 10e3, 20e3, 30e3, 40e3, 60e3])


def _pulse(dt, f_peak=30e3, amp=1e-3):
    tau = 2 / (2 * np.pi * f_peak)
    t0 = 4 * tau
    t = (np.arange(int(2 * t0 / dt) + 1) + 0.5) * dt
    return amp * (-(t - t0) / tau) * np.exp(-(((t - t0) / tau) ** 2))


def reference(which):
    """(band ratios field/analytic, points per wavelength at each band's top, seconds, cells)."""
    from scipy.special import j1
    from acoustic import field as F
    from acoustic import wall_field as W

    dx, cfl = 1e-3, 0.5
    dt = cfl * dx / F.AIR.c
    n = 44 if which == "sphere" else 40
    v = _pulse(dt)
    probe = F.FieldGrid(n=n, dx=dx, dt=dt, nt=1)
    reach = 2 * np.sqrt(3) * (probe.surface_hi - probe.center) * dx
    g = F.FieldGrid(n=n, dx=dx, dt=dt, nt=v.size + int(reach / (F.AIR.c * dt)) + 20)
    x, y, z = (g.coords(i) for i in np.indices((n,) * 3))
    t0 = time.perf_counter()
    if which == "sphere":
        solid = np.sqrt(x**2 + y**2 + z**2) <= 6 * dx
        nodes = W.body_nodes(g, solid)
        normal = nodes.position / np.linalg.norm(nodes.position, axis=1)[:, None]
        res = W.run_body_field(g, solid, nodes, W.node_signals(nodes, normal, np.tile(v, (nodes.count, 1))))
        a = (3 * solid.sum() / (4 * np.pi)) ** (1 / 3) * dx
        resistance = lambda ka: F.AIR.rho * F.AIR.c * 4 * np.pi * a**2 * ka**2 / (1 + ka**2)
    else:
        solid = np.zeros((n,) * 3, dtype=bool)
        solid[:, :, : g.surface_lo + 2] = True
        nodes = W.body_nodes(g, solid)
        piston = (nodes.axis == 2) & (nodes.position[:, 0] ** 2 + nodes.position[:, 1] ** 2 <= (5 * dx) ** 2)
        normal = np.tile([0.0, 0.0, 1.0], (nodes.count, 1))
        res = W.baffled_energy(W.run_body_field(g, solid, nodes,
                                                W.node_signals(nodes, normal, np.outer(piston.astype(float), v))))
        a = np.sqrt((piston & nodes.surface).sum() / np.pi) * dx
        resistance = lambda ka: F.AIR.rho * F.AIR.c * np.pi * a**2 * (1 - j1(2 * np.maximum(ka, 1e-12)) / np.maximum(ka, 1e-12))
    seconds = time.perf_counter() - t0
    freq, _, bins = res.cross_spectrum()
    V = np.fft.rfft(v, 2 * (freq.size - 1)) * dt
    w = np.full(freq.size, 2.0)
    w[0] = w[-1] = 1.0
    analytic = w * np.abs(V) ** 2 * freq[1] * resistance(2 * np.pi * freq * a / F.AIR.c)
    ratio = F.bins_to_bands(freq, bins, REFERENCE_EDGES)[1:-1] / F.bins_to_bands(freq, analytic, REFERENCE_EDGES)[1:-1]
    ka = 2 * np.pi * REFERENCE_EDGES * a / F.AIR.c
    return ratio, F.AIR.c / (REFERENCE_EDGES[1:] * dx), ka, seconds, n, g.nt, a / dx


def cup_run(case, modes, dx, forcing, period=1e-3, periods=2):
    """k-Wave and analytic energy per harmonic of the cup under one forcing; timings."""
    from acoustic import cup_field as CF
    from acoustic.cup_modes import Cup
    from acoustic.modal_response import ContactPoints, ModalWallResponse, radiated_energy
    from acoustic.walls import cup_plates
    from coupling.case.materials import case_air
    from coupling.stages.sound import wall_plate

    c = case.container
    cup = Cup(c.inner_radius, c.inner_height, c.wall_thickness, c.lid)
    air = case_air(case).acoustic
    eta = case.acoustic.wall_loss_factor
    samples = int(round(period / (0.5 * dx / air.c)))
    dt = period / samples
    grid = CF.cup_grid(cup, dx, dt, samples * periods, medium=air)
    R, H = c.inner_radius, c.inner_height
    if forcing == "A":   # one point on the lid, one on the side
        pts = ContactPoints(np.array([0.6 * R, R]), np.array([0.3, 1.0]), np.array([H, 0.6 * H]),
                            np.array([[0.0, 1.0], [1.0, 0.0]]))
    else:                # one point low on the side, one near the lid's centre
        pts = ContactPoints(np.array([R, 0.2 * R]), np.array([2.0, 4.0]), np.array([0.25 * H, H]),
                            np.array([[1.0, 0.0], [0.0, 1.0]]))
    freq = np.fft.rfftfreq(samples, dt)
    rng = np.random.default_rng(1 if forcing == "A" else 2)
    spectra = np.exp(2j * np.pi * rng.random((freq.size, 2))) * 1e-3 * ((freq > 0) & (freq <= 20e3))[:, None]
    t0 = time.perf_counter()
    field = CF.periodic_cup_field(grid, cup, modes, pts, spectra, eta, periods=periods)
    t_field = time.perf_counter() - t0
    t0 = time.perf_counter()
    resp = ModalWallResponse(modes, pts, samples, dt, eta, kernel="point", medium=air)
    resp.add_spectra(spectra)
    plates = cup_plates(R, H, wall_plate(case))
    df = 1.0 / (samples * dt)
    side = radiated_energy(resp.freq, resp.velocity_energy, resp.faces, resp.face_area, {"side": plates[1]}, air)[0]
    analytic = {"bottom": resp.rayleigh_energy[resp.faces.index("bottom")] * df, "side": side * df,
                "lid": resp.rayleigh_energy[resp.faces.index("lid")] * df}
    t_analytic = time.perf_counter() - t0
    return {"freq": freq, "field": field, "analytic": analytic, "grid": grid, "t_field": t_field,
            "t_analytic": t_analytic, "cup": cup, "air": air}


def octave(freq, x):
    return np.array([x[(freq >= lo) & (freq < hi)].sum() for lo, hi in OCTAVES])


def levels(run):
    """L_W (dB re 1 pW) by octave: closed surface, ISO 3744 hemisphere over the table plane and
    the free-field sphere; L_p (dB re 20 µPa) at the near-field microphone."""
    from acoustic.levels import iso3744_microphones, iso3744_power
    from acoustic.power import P_REF_W

    cup, field, freq, air = run["cup"], run["field"], run["freq"], run["air"]
    centre_z = 0.5 * cup.inner_height  # the grid centre in the cup frame
    period = field.samples * run["grid"].dt
    table = np.array([0.0, 0.0, -cup.wall_thickness - centre_z])  # the outer bottom's plane, grid frame
    mics, images = iso3744_microphones(1.0, table, "hemisphere")
    sphere, _ = iso3744_microphones(1.0, (0.0, 0.0, 0.0), "sphere")
    near = np.array([[cup.outer_radius + 0.01, 0.0, 0.0]])
    P = field.microphone_spectra(np.concatenate([mics, images, sphere, near]))
    df = 1.0 / period
    w = np.full(freq.size, 2.0)
    w[0] = 1.0
    exposure = lambda p: octave(freq, w * np.abs(p) ** 2 * df)  # ∫p² dt per octave, over one period
    hemi = np.array([exposure(P[i] + P[10 + i]) for i in range(10)])
    free = np.array([exposure(P[20 + i]) for i in range(20)])
    lw = lambda e: 10 * np.log10(np.maximum(e / period, 1e-300) / P_REF_W)
    return {"closed": lw(octave(freq, field.energy)), "hemisphere": lw(iso3744_power(hemi, 1.0, "hemisphere", air)),
            "sphere": lw(iso3744_power(free, 1.0, "sphere", air)),
            "near": 10 * np.log10(exposure(P[40]) / period / (20e-6) ** 2)}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dx", type=float, default=2.5e-3)
    ap.add_argument("--fine", type=float, default=2.0e-3, help="finer grid for the first forcing (0: none)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "wall_radiation.md")
    args = ap.parse_args()

    from coupling.case import resolve_case
    from coupling.stages.sound_modal import case_cup_modes

    header = stamp("python bench/wall_radiation.py")
    lines = ["# The wall's radiation through k-Wave", "", header, "",
             "How acoustic.wall_field (a k-Wave velocity source on a voxelised rigid body) and "
             "acoustic.cup_field (the cup's outer surface driven by its modal normal velocity) compare "
             "with analytic radiation, and what the modal path's fast radiation misses. Written by "
             "`python bench/wall_radiation.py`.", ""]

    lines += ["## 1. Analytic references", "",
              "Pulse peaking at 30 kHz on 1 mm cells (Courant number 0.5), radiated energy by band "
              "through the closed recording surface over the analytic energy of the same velocity, "
              "for the body the grid holds (the sphere of the voxel body's volume; the disc of the voxel "
              "piston's area). ppw: points per wavelength at the band's top.", "",
              "| band (kHz) | ppw | sphere ka | sphere field/analytic | piston ka | piston field/analytic |",
              "|---|---|---|---|---|---|"]
    sph = reference("sphere")
    pis = reference("piston")
    for i in range(REFERENCE_EDGES.size - 1):
        lines.append(f"| {REFERENCE_EDGES[i] / 1e3:g}-{REFERENCE_EDGES[i + 1] / 1e3:g} | {sph[1][i]:.1f} | "
                     f"{sph[2][i]:.2f}-{sph[2][i + 1]:.2f} | {sph[0][i]:.4f} | {pis[2][i]:.2f}-{pis[2][i + 1]:.2f} | "
                     f"{pis[0][i]:.4f} |")
    lines += ["", f"Sphere: a = {sph[6]:.3f} cells, {sph[4]}³ grid, {sph[5]} steps, {sph[3]:.1f} s. "
              f"Piston: a = {pis[6]:.3f} cells, {pis[4]}³ grid, {pis[5]} steps, {pis[3]:.1f} s. "
              "tests/acoustic/test_wall_field.py checks the bands to 30 kHz (11 points per wavelength "
              "and more) within 3 % (sphere) and 5 % (piston).", ""]

    case = resolve_case(tomllib.load(open(ROOT / "cases" / "state_c_intermediate.toml", "rb")))
    t0 = time.perf_counter()
    modes = case_cup_modes(case)
    t_modes = time.perf_counter() - t0
    runs = {("A", args.dx): cup_run(case, modes, args.dx, "A"), ("B", args.dx): cup_run(case, modes, args.dx, "B")}
    if args.fine > 0:
        runs[("A", args.fine)] = cup_run(case, modes, args.fine, "A")
    lines += ["## 2. The paper's cup: k-Wave against the modal path's analytic radiation", "",
              f"The cup of `cases/state_c_intermediate.toml` ({modes.frequency.size} modes below "
              f"{modes.f_max:g} Hz, first {modes.frequency[0]:.0f} Hz, loss factor "
              f"{case.acoustic.wall_loss_factor:g}), bottom clamped. Forcing A: point forces on the lid's "
              "inner face (r = 0.6 R) and on the side (z = 0.6 H); forcing B: low on the side (z = 0.25 H) "
              "and near the lid's centre (r = 0.2 R); each 1e-3 N s per 1 kHz harmonic to 20 kHz with "
              "random phases, periodic with a 1 ms period; two periods run, the second recorded. "
              "Energy per period by octave band; the analytic side is the modal path's "
              "(acoustic.modal_response with kernel \"point\", the same periodic steady state): baffled "
              "Rayleigh integral for bottom and lid, the side plate's radiation efficiency for the side. "
              "The clamped bottom does not move.", "",
              "| forcing | dx (mm) | octave | k-Wave (J) | analytic (J) | k-Wave / analytic | analytic share side / lid |",
              "|---|---|---|---|---|---|---|"]
    for (forcing, dx), run in runs.items():
        f = run["freq"]
        kw = octave(f, run["field"].energy)
        an = {k: octave(f, v) for k, v in run["analytic"].items()}
        tot = sum(an.values())
        for i, name in enumerate(OCTAVE_NAMES):
            lines.append(f"| {forcing} | {dx * 1e3:g} | {name} | {kw[i]:.3g} | {tot[i]:.3g} | {kw[i] / tot[i]:.2f} | "
                         f"{an['side'][i] / tot[i]:.2f} / {an['lid'][i] / tot[i]:.2f} |")
    ratio = {k: octave(r["freq"], r["field"].energy) / octave(r["freq"], sum(r["analytic"].values()))
             for k, r in runs.items()}
    spread = np.abs(ratio[("B", args.dx)] / ratio[("A", args.dx)] - 1)
    lines += ["", "Below 1 at 1-2 kHz, where the lid radiates nearly all: the Rayleigh integral's infinite "
              "baffle; the cup's lid is a disc on top of a cylinder and radiates less at long wavelengths. "
              "Above 1 at 4 kHz, where the side's n = 3 and 4 modes (3.6 and 4.3 kHz) begin to radiate: "
              "the plate efficiency is a band average over a plate's modes, not these modes' own. "
              f"Forcing B over forcing A differs by {', '.join(f'{100 * x:.0f}' for x in spread)} % per octave: "
              "the ratio is mostly the cup's, partly what drives it."]
    if args.fine > 0:
        change = np.abs(ratio[("A", args.fine)] / ratio[("A", args.dx)] - 1)
        lines += [f"The finer grid ({args.fine * 1e3:g} mm against {args.dx * 1e3:g} mm) changes the ratio by "
                  f"{', '.join(f'{100 * x:.0f}' for x in change)} % per octave: the grid is not converged to a few "
                  "per cent in every octave (the side's higher-n modes radiate through a small residue of "
                  "cancelling lobes, which the staircase surface resolves less well than a smooth one)."]
    lines.append("")
    from coupling.stages.sound import WallPatches
    from coupling.stages.sound_wall_field import OCTAVES as CAL_OCTAVES, PPW, compute_calibration
    c = case.container
    cal = compute_calibration(case, WallPatches(c.inner_radius, c.inner_height, case.acoustic.wall_patch, c.lid))
    lines += ["### The calibration `acoustic.wall_field = \"calibrate\"` applies to this cup", "",
              f"Unit forces with random phases at all {WallPatches(c.inner_radius, c.inner_height, case.acoustic.wall_patch, c.lid).count} "
              f"wall patches (coupling.stages.sound_wall_field), {PPW:g} points per wavelength at 20 kHz "
              f"({cal.grid_n}³ grid), k-Wave run {cal.seconds:.1f} s, once per cup (cached).", "",
              "| octave (Hz) | k-Wave / analytic |", "|---|---|"]
    lines += [f"| {lo:.0f}-{hi:.0f} | {r:.2f} |" for (lo, hi), r in zip(CAL_OCTAVES, cal.ratio)]
    lines.append("")

    lv = levels(runs[("A", args.dx)])
    lines += ["## 3. Levels from the field (forcing A)", "",
              "L_W (dB re 1 pW) by octave: through the closed recording surface (free field); ISO 3744 "
              "over a reflecting plane (the table's plane at the cup's outer bottom, 10 key positions on "
              "a 1 m hemisphere, each microphone's free-field pressure plus its image's); the free-field "
              "sphere of 20 positions; and L_p (dB re 20 µPa) 10 mm off the side wall at mid height. "
              "Pressures by Kirchhoff-Helmholtz extrapolation from the recording surface.", "",
              "| octave | L_W closed surface | L_W hemisphere | L_W free sphere | L_p 10 mm mic |", "|---|---|---|---|---|"]
    for i, name in enumerate(OCTAVE_NAMES):
        lines.append(f"| {name} | {lv['closed'][i]:.1f} | {lv['hemisphere'][i]:.1f} | {lv['sphere'][i]:.1f} | "
                     f"{lv['near'][i]:.1f} |")
    lines += ["", "## 4. Cost", "", f"Modes of the cup: {t_modes:.2f} s (from the cache when warm).", "",
              "| forcing | dx (mm) | grid | steps | body nodes | k-Wave (s) | analytic modal radiation (s) |",
              "|---|---|---|---|---|---|---|"]
    for (forcing, dx), run in runs.items():
        g = run["grid"]
        lines.append(f"| {forcing} | {dx * 1e3:g} | {g.n}³ | {g.nt} | {run['field'].nodes.count} | "
                     f"{run['t_field']:.1f} | {run['t_analytic']:.1f} |")
    worst = lambda i: 100 * max(abs(sph[0][i] - 1), abs(pis[0][i] - 1))
    lines += ["", "The analytic column builds the modal response (kernels, face matrices, Rayleigh matrices) "
              "and projects one segment; the k-Wave column is two 1 ms periods of the steady state. Section 1 "
              f"puts the body's field within {worst(3):.1f} % at {sph[1][3]:.1f} points per wavelength and "
              f"within {worst(4):.1f} % at {sph[1][4]:.1f}, so a 20 kHz field on this cup is a 60³ grid or finer: "
              "tens of seconds per 1 ms of steady state against seconds for the analytic path. "
              "acoustic.wall_field is therefore off by default, and its calibration runs once per cup and is "
              "cached.", ""]
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

"""The paper's cup's modes (acoustic.cup_modes): writes docs/cup_modes.md and docs/img/cup_modes_shapes.png.

Solves the cup (R = 36 mm, H = 37.5 mm, t = 5 mm, the project's PMMA) bottom clamped and free,
lid on and off, to 20 kHz on the default mesh (t/2) and on t/4 to show the mesh error; lists the
first ten modes and the cost, and draws the six lowest of each (coupling.report.modes_figure,
the drawing `graindamp report` uses). Then the modes to 50 kHz, the case's top band edge (issue
17): the clamped lidded cup on t/2, t/3 (the mesh the solve picks), t/4 and t/6, each solve in a
fresh process for its peak memory, and the others at t/3; and what they change: one short recorded
bed (2000 steel balls of 2 mm, 100 Hz, Γ = 6, fast, 4 + 3 periods, as bench/wall_path_sensitivity.py)
drives the modal wall path with modes to 20 kHz and to 50 kHz, against the plate model, by band,
with the modal response's cost per 1 ms segment.

    python bench/cup_modes.py            # from the repository root (about 6 minutes on 2 busy cores)
"""

from __future__ import annotations

import datetime
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench import _provenance  # noqa: E402
from acoustic.axisym_elastic import Solid  # noqa: E402
from acoustic.cup_modes import Cup, solve_cup_modes  # noqa: E402
from coupling.case.materials import BUILTIN_MATERIALS  # noqa: E402

F_MAX = 20e3
F_TOP = 50e3  # the case's top acoustic band edge
LADDER = (2, 3, 4, 6)  # t/m meshes of the 50 kHz convergence check; the finest is the reference


def _status_mb(field: str) -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return float(line.split()[1]) / 1e3
    return float("nan")


def _solve_in_child(cup, solid, support, f_max, mesh_size, queue):
    # the peak resident set (VmHWM) is reset to the current one after the imports (clear_refs 5)
    Path("/proc/self/clear_refs").write_text("5")
    base = _status_mb("VmRSS")
    m = solve_cup_modes(cup, solid, support, f_max, mesh_size)
    queue.put({"f": m.section_frequency, "n": m.section_harmonic, "modes": int(m.frequency.size),
               "ndofs": int(m.ndofs), "solve_s": float(m.solve_seconds), "harmonics": int(m.section_harmonic.max()),
               "base_mb": base, "peak_mb": _status_mb("VmHWM")})


def solve_measured(cup, solid, support, f_max, mesh_size) -> dict:
    """One solve in a fresh process: its section frequencies and harmonics, counts, time, and the
    process's peak resident memory (MB, ru_maxrss) before and after it."""
    import multiprocessing as mp
    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    proc = ctx.Process(target=_solve_in_child, args=(cup, solid, support, f_max, mesh_size, queue))
    proc.start()
    out = queue.get()
    proc.join()
    return out


def _band_error(coarse: dict, fine: dict, lo: float, hi: float) -> float:
    """Largest relative difference of the section modes matched by (n, order within n), for the
    fine mesh's modes in [lo, hi)."""
    worst = 0.0
    for n in np.unique(coarse["n"]):
        a, b = np.sort(coarse["f"][coarse["n"] == n]), np.sort(fine["f"][fine["n"] == n])
        k = min(a.size, b.size)
        sel = (b[:k] >= lo) & (b[:k] < hi)
        if sel.any():
            worst = max(worst, float(np.max(np.abs(a[:k][sel] / b[:k][sel] - 1))))
    return worst


def ultrasound_effect(solid) -> dict:
    """The wall path's band energies of one recorded bed with modes to 20 and to 50 kHz and by the
    plate model, and the modal responses' cost."""
    import time
    sys.path.insert(0, str(ROOT / "bench"))
    from _wall_segments import record_segments
    from modal_wall import case_dict
    from acoustic.cup_modes import cup_modes, default_mesh_size
    from acoustic.modal_response import ModalWallResponse
    from acoustic.sources import band_energies
    from coupling.case import resolve_case
    from coupling.stages.sound_modal import modal_wall_spectra, patch_coupling

    case = resolve_case(case_dict(2000, 6.0, 100.0, (4, 3), name="cup_modes_ultrasound"))
    rec, kept, t_dem = record_segments(case, time.perf_counter)
    edges = [20.0, 20e3, F_TOP]
    dense = [kept.dense(on, block) for on, block in kept.segments]  # as the recorder made them, untimed
    c = case.container
    cup = Cup(c.inner_radius, c.inner_height, c.wall_thickness, c.lid)
    rows = []
    for f_max in (F_MAX, F_TOP):
        modes = cup_modes(cup, solid, "clamped", f_max, default_mesh_size(cup, solid, f_max))
        t0 = time.perf_counter()
        resp = ModalWallResponse(modes, None, rec.plan.segment_samples, rec.plan.dt, case.acoustic.wall_loss_factor,
                                 medium=rec.medium, coupling=patch_coupling(modes, rec.patches))
        t_build = time.perf_counter() - t0
        t0 = time.perf_counter()
        for seg in dense:
            resp.add_segment(seg)
        t_seg = (time.perf_counter() - t0) / len(kept)
        spec = modal_wall_spectra(resp, rec.plates, rec.medium)
        arrays = sum(a.nbytes for a in (resp._kern, resp._rayleigh, resp._face_weight, resp.coupling))
        rows.append({"model": f"modal, modes to {f_max / 1e3:g} kHz (mesh t/{round(cup.wall_thickness / modes.mesh_size)})",
                     "modes": int(modes.frequency.size), "pairs": int(resp._s.size), "solve_s": modes.solve_seconds,
                     "build_s": t_build, "segment_ms": 1e3 * t_seg, "arrays_mb": arrays / 1e6,
                     "bands": band_energies(rec.freq, spec, edges).sum(axis=0)})
    rows.append({"model": "plate (the default wall model)",
                 "bands": band_energies(rec.freq, rec.wall_spectra("plate"), edges).sum(axis=0)})
    return {"rows": rows, "dem_s": t_dem, "segments": len(kept), "segment_samples": rec.plan.segment_samples,
            "nyquist": rec.plan.f_nyquist, "record_s": rec.wall_duration, "patches": rec.patches.count,
            "eta": case.acoustic.wall_loss_factor}


def _mesh_error(coarse, fine) -> float:
    """Largest relative difference of the section modes matched by (n, order within n)."""
    worst = 0.0
    for n in np.unique(coarse.section_harmonic):
        a = np.sort(coarse.section_frequency[coarse.section_harmonic == n])
        b = np.sort(fine.section_frequency[fine.section_harmonic == n])
        k = min(a.size, b.size)
        worst = max(worst, float(np.max(np.abs(a[:k] / b[:k] - 1))) if k else 0.0)
    return worst


def _top_band_section(solid) -> list[str]:
    """The rows to 50 kHz: mesh ladder, the other supports, and the effect on the wall path."""
    cup = Cup(0.036, 0.0375, 0.005, lid=True)
    ladder = {m: solve_measured(cup, solid, "clamped", F_TOP, cup.wall_thickness / m) for m in LADDER}
    ref = ladder[LADDER[-1]]
    out = ["## Modes to 50 kHz (the case's top band edge)", "",
           "The section mesh the solve picks (acoustic.cup_modes.section_divisions) has edge t/m, m ≥ 2 the "
           "fewest with 4 elements per Kirchhoff bending half wavelength at the limit: t/2 to 24.5 kHz, t/3 "
           "to 55 kHz on this cup. The Kirchhoff half wavelength at 50 kHz is 7.0 mm (the thick wall's real "
           "flexural wave is shorter: 4.8 mm by Rayleigh–Lamb at 50 kHz, "
           "tests/acoustic/test_cup_modes.py). Bottom clamped, lid on, each mesh solved in a fresh process "
           "(peak memory: the process's peak resident set during the solve, VmHWM reset after the imports, and in "
           f"brackets its resident set before it); mesh error against t/{LADDER[-1]}:", "",
           "| mesh | section dofs | harmonics n | section modes | 3D modes | solve (s) | peak memory (MB; "
           "before the solve) | largest change below 20 kHz | largest change 20–50 kHz |",
           "|---|---|---|---|---|---|---|---|---|"]
    for m, r in ladder.items():
        err = ("reference", "reference") if m == LADDER[-1] else tuple(
            f"{100 * _band_error(r, ref, lo, hi):.2f} %" for lo, hi in ((0, F_MAX), (F_MAX, F_TOP)))
        out.append(f"| t/{m}{' (picked)' if m == 3 else ''} | {r['ndofs']} | 0–{r['harmonics']} | {r['f'].size} | "
                   f"{r['modes']} | {r['solve_s']:.1f} | {r['peak_mb']:.0f} ({r['base_mb']:.0f}) | {err[0]} | {err[1]} |")
    out += ["", "The other supports at t/3, to 50 kHz:", "",
            "| support | lid | section dofs | section modes | 3D modes | rigid excluded | solve (s) |",
            "|---|---|---|---|---|---|---|"]
    for support, lid in [("free", True), ("clamped", False), ("free", False)]:
        c = Cup(0.036, 0.0375, 0.005, lid=lid)
        m = solve_cup_modes(c, solid, support, F_TOP, c.wall_thickness / 3)
        out.append(f"| {support} | {'on' if lid else 'off'} | {m.ndofs} | {m.section_frequency.size} | "
                   f"{m.frequency.size} | {m.rigid_modes} | {m.solve_seconds:.1f} |")
    eff = ultrasound_effect(solid)
    out += ["", "## What the modes above 20 kHz change", "",
            f"One short recorded bed drives the modal wall path (clamped, lid on, η = {eff['eta']:g}; lid and bottom "
            "by their Rayleigh integral, the side by the plate's radiation efficiency) with modes to 20 kHz and to "
            "50 kHz, and the plate model, on the very same wall forces: 2000 steel balls of 2 mm in this cup, "
            "100 Hz, Γ = 6, fast preset, 4 + 3 drive periods (DEM with the recorder "
            f"{eff['dem_s']:.0f} s), wall record {eff['record_s']:.4g} s in {eff['segments']} segments of "
            f"{eff['segment_samples']} samples (Nyquist {eff['nyquist'] / 1e3:.0f} kHz, {eff['patches']} patches). "
            "Energies radiated over the record (J); one short window, not a converged state.", "",
            "| wall model | audible 20 Hz–20 kHz (J) | 20–50 kHz (J) | > 50 kHz (J) | share above 20 kHz | "
            "modes | section mode pairs | solve (s) | response built (s) | per segment (ms) | response arrays (MB) |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in eff["rows"]:
        b = r["bands"]
        cost = (f"{r['modes']} | {r['pairs']} | {r['solve_s']:.1f} | {r['build_s']:.1f} | {r['segment_ms']:.0f} | "
                f"{r['arrays_mb']:.0f}" if "modes" in r else "– | – | – | – | – | –")
        out.append(f"| {r['model']} | {b[1]:.3g} | {b[2]:.3g} | {b[3]:.3g} | {100 * b[2:].sum() / b[1:].sum():.1f} % | {cost} |")
    lo, hi, plate = (r["bands"] for r in eff["rows"])
    r20, r50 = eff["rows"][:2]
    out += ["", f"Modes to 50 kHz raise the modal wall path's 20–50 kHz energy {hi[2] / lo[2]:.1f}-fold "
            f"({10 * np.log10(hi[2] / lo[2]):+.1f} dB) and its audible energy by {100 * (hi[1] / lo[1] - 1):.1f} % "
            "(the modes above 20 kHz answer below their resonance too); the plate model's 20–50 kHz energy is "
            f"still {plate[2] / hi[2]:.0f} times the modal one. Above 50 kHz the modal column is again only the tails "
            "of the modes below, a lower bound.", "",
            f"The cost of modes to 50 kHz, against 20 kHz: solve ×{r50['solve_s'] / r20['solve_s']:.1f} (once per cup, "
            f"cached), the response's build ×{r50['build_s'] / r20['build_s']:.0f} (kernels, face matrices and the "
            "lid's Rayleigh matrices; where the time goes: docs/modal_build_cost.md), each 1 ms segment's "
            f"projection and accumulation ×{r50['segment_ms'] / r20['segment_ms']:.0f} and the response's arrays "
            f"×{r50['arrays_mb'] / r20['arrays_mb']:.0f}, with {r50['modes'] / r20['modes']:.1f} times the modes and "
            f"{r50['pairs'] / r20['pairs']:.0f} times the section mode pairs. On this run the modal wall path then costs "
            f"{r50['build_s'] + eff['segments'] * r50['segment_ms'] / 1e3:.0f} s against "
            f"{r20['build_s'] + eff['segments'] * r20['segment_ms'] / 1e3:.0f} s, beside {eff['dem_s']:.0f} s of DEM "
            "with the recorder; per drive period of a long run the segments' share "
            f"({eff['segments'] / 3:.0f} segments a period here) is {eff['segments'] / 3 * r50['segment_ms'] / 1e3:.1f} s "
            f"against {eff['segments'] / 3 * r20['segment_ms'] / 1e3:.2f} s. acoustic.modal_f_max is 20 kHz by "
            "default (docs/physics.md §6.6/§6.7), and the modal ultrasound is a lower bound there; "
            "`acoustic.modal_f_max = 50000` takes the modes to the top band edge.", ""]
    return out


def main() -> None:
    pmma = BUILTIN_MATERIALS["pmma"]
    solid = Solid(pmma.youngs_modulus, pmma.poisson_ratio, pmma.density)
    started = datetime.datetime.now().astimezone()
    machine = _provenance.machine()
    rows, cases = [], [("clamped", True), ("free", True), ("clamped", False), ("free", False)]
    results = {}
    for support, lid in cases:
        cup = Cup(0.036, 0.0375, 0.005, lid=lid)
        coarse = solve_cup_modes(cup, solid, support, F_MAX, cup.wall_thickness / 2)
        fine = solve_cup_modes(cup, solid, support, F_MAX, cup.wall_thickness / 4)
        results[(support, lid)] = coarse
        rows.append((support, lid, coarse, fine, _mesh_error(coarse, fine)))
    out = [
        "# The paper's cup: its modes (generated)",
        "",
        f"Generated by `python bench/cup_modes.py` on {started:%Y-%m-%d %H:%M %Z}, {machine}, "
        f"commit {_provenance.commit()}. Model: `acoustic/cup_modes.py` (docs/physics.md §6.6).",
        "",
        f"Cup: inner radius 36 mm, inner height 37.5 mm, wall, bottom and lid 5 mm; PMMA "
        f"E = {solid.youngs_modulus / 1e9:.3f} GPa (the paper's DEM value; a handbook value is about "
        f"3.3 GPa, which would raise every frequency by √(3.3/1.204) ≈ 1.66), ν = {solid.poisson_ratio}, "
        f"ρ = {solid.density:.0f} kg/m³. The lid is bonded to the side wall (one solid). "
        "Clamped: the outer bottom face fixed (bolted to a rigid shaker table).",
        "",
        "## Cost and mode count below 20 kHz",
        "",
        "| support | lid | mesh (m) | section dofs | harmonics n | section modes | 3D modes (n ≥ 1 twice) "
        "| rigid excluded | solve (s) | t/4 mesh: dofs, solve (s) | largest change t/2 → t/4 |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for support, lid, c, f, err in rows:
        out.append(f"| {support} | {'on' if lid else 'off'} | {c.mesh_size:.4g} | {c.ndofs} | 0–"
                   f"{c.section_harmonic.max()} (solved to {c.harmonic_seconds.size - 1}) | "
                   f"{c.section_frequency.size} | {c.frequency.size} | {c.rigid_modes} | "
                   f"{c.solve_seconds:.1f} | {f.ndofs}, {f.solve_seconds:.1f} | {100 * err:.2f} % |")
    out += ["", "Solve times are wall-clock on the machine above, shared with other jobs; they "
            "include assembly and every harmonic's eigen-solve.", ""]
    out += _top_band_section(solid)
    for support, lid in cases:
        m = results[(support, lid)]
        labels = m.labels()
        out += [f"## First ten modes: bottom {support}, lid {'on' if lid else 'off'}", "",
                "| # | f (Hz) | n | pair | where and how it moves |", "|---|---|---|---|---|"]
        shown, k = 0, 0
        while shown < 10 and k < m.frequency.size:
            s = m.section[k]
            pair = "single" if m.harmonic[k] == 0 else "cos + sin"
            out.append(f"| {shown + 1} | {m.frequency[k]:.0f} | {m.harmonic[k]} | {pair} | {labels[s]} |")
            k += 1 if m.harmonic[k] == 0 else 2
            shown += 1
        out.append("")
    out += ["Each row is one section mode; an n ≥ 1 row is a degenerate pair of 3D modes "
            "(cos nθ and sin nθ). \"Where\" is the part holding most of the kinetic energy, "
            "\"how\" its dominant displacement component there.", "",
            "![mode shapes](img/cup_modes_shapes.png)", ""]
    from coupling.report.modes_figure import mode_shapes_figure
    mode_shapes_figure([(f"bottom {sup}, lid {'on' if lid else 'off'}", results[(sup, lid)]) for sup, lid in cases],
                       ROOT / "docs" / "img" / "cup_modes_shapes.png",
                       title="the paper's cup: six lowest modes per support, in the (r, z) section; colour "
                             "|(U, V, W)|, grey the rest shape, u_θ only in the colour")
    (ROOT / "docs" / "cup_modes.md").write_text("\n".join(out))
    print("\n".join(out))


if __name__ == "__main__":
    main()

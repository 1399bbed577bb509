"""What the modal wall response costs to build and to feed, before and after the per-harmonic
Rayleigh build (issue 17): writes docs/modal_build_cost.md.

One short recorded bed (2000 steel balls of 2 mm in the paper's closed cup, 100 Hz, Γ = 6, fast,
4 + 3 periods: bench/cup_modes.py's) gives the wall segments. The paper's cup, clamped, is taken
with modes to 20 kHz and to 50 kHz (the case's top band edge, mesh t/3); for each, the response
(acoustic.modal_response.ModalWallResponse, the sound stage's bin kernel, lid and bottom by their
Rayleigh integral) is built and fed every segment twice: by this checkout's module and by the one of
commit BEFORE (read from git, "before"). Timings are the process's CPU seconds; where the build's
time goes is cProfile's cumulative time of the named functions; memory is the response's
arrays (the pair kernel, the Rayleigh weights, the face weights, the coupling) and the peak that
tracemalloc sees while it is built (a separate build). The energies of both are compared bin by bin.

    python bench/modal_build_cost.py      # from the repository root (about 4 minutes on 2 busy cores)
"""

from __future__ import annotations

import copy
import cProfile
import datetime
import importlib.util
import pstats
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from bench import _provenance  # noqa: E402

BEFORE = "2f2f2bd"  # main before the per-harmonic build
LIMITS = (20e3, 50e3)


def before_module():
    """acoustic/modal_response.py as it was at BEFORE, imported inside the acoustic package."""
    text = subprocess.run(["git", "-C", str(ROOT), "show", f"{BEFORE}:acoustic/modal_response.py"],
                          capture_output=True, text=True, check=True).stdout
    path = Path(tempfile.mkdtemp()) / "modal_response_before.py"
    path.write_text(text)
    spec = importlib.util.spec_from_file_location("acoustic.modal_response_before", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def recorded_bed():
    from _wall_segments import record_segments
    from modal_wall import case_dict
    from coupling.case import resolve_case

    case = resolve_case(case_dict(2000, 6.0, 100.0, (4, 3), name="modal_build_cost"))
    rec, kept, dem_s = record_segments(case, time.process_time)
    return case, rec, [kept.dense(on, block) for on, block in kept.segments], dem_s


def _cumulative(prof: cProfile.Profile, names) -> dict:
    stats = pstats.Stats(prof).stats
    out = {}
    for name in names:
        out[name] = sum(v[3] for (_, _, fn), v in stats.items() if fn == name)
    return out


def measure(cls, modes, rec, case, coupling, segments) -> dict:
    args = (modes, None, rec.plan.segment_samples, rec.plan.dt, case.acoustic.wall_loss_factor)
    kw = dict(kernel="bin", medium=rec.medium, coupling=coupling)
    prof = cProfile.Profile(time.process_time)
    t0 = time.process_time()
    prof.enable()
    resp = cls(*args, **kw)
    prof.disable()
    build = time.process_time() - t0
    parts = _cumulative(prof, ("velocity_kernel", "face_gram", "_face_rayleigh", "disc_radiation_matrices",
                               "disc_radiation_blocks"))
    t0 = time.process_time()
    for seg in segments:
        resp.add_segment(seg)
    per_segment = (time.process_time() - t0) / len(segments)
    # the accumulation alone, on a copy fed the segments' generalized forces; the rest is the projection
    Qs = []
    for seg in segments:
        on = np.flatnonzero(np.any(seg != 0.0, axis=0))
        Qs.append(np.fft.rfft(seg[:, on] @ resp.coupling[:, on].T, axis=0) * resp.dt)
    spare = copy.deepcopy(resp)
    t0 = time.process_time()
    for Q in Qs:
        spare._accumulate(Q)
    projection = per_segment - (time.process_time() - t0) / len(segments)
    arrays = sum(getattr(resp, a).nbytes for a in ("_kern", "_rayleigh", "_face_weight", "coupling"))
    tracemalloc.start()
    cls(*args, **kw)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {"resp": resp, "build": build, "parts": parts, "segment": per_segment, "projection": projection,
            "arrays": arrays, "peak": peak}


def _compare(a, b) -> float:
    """Largest relative difference, bin by bin, where the reference holds more than 1e-9 of its
    largest value."""
    a, b = np.asarray(a), np.asarray(b)
    sel = np.abs(b) > 1e-9 * np.abs(b).max()
    return float(np.max(np.abs(a[sel] - b[sel]) / np.abs(b[sel])))


def main() -> None:
    from acoustic.axisym_elastic import Solid
    from acoustic.cup_modes import Cup, cup_modes, default_mesh_size
    from acoustic.modal_response import RAYLEIGH_TOP, ModalWallResponse, _face_points
    from coupling.stages.sound_modal import modes_cache_dir, patch_coupling
    from coupling.stages.sound_narrowband_power import RAYLEIGH_STEP

    started = datetime.datetime.now().astimezone()
    machine = _provenance.machine()
    old = before_module()
    case, rec, segments, dem_s = recorded_bed()
    wm, c = case.wall_material, case.container
    solid = Solid(wm.youngs_modulus, wm.poisson_ratio, wm.density)
    cup = Cup(c.inner_radius, c.inner_height, c.wall_thickness, c.lid)
    rows = []
    for f_max in LIMITS:
        modes = cup_modes(cup, solid, "clamped", f_max, default_mesh_size(cup, solid, f_max), cache_dir=modes_cache_dir())
        coupling = patch_coupling(modes, rec.patches)
        after = measure(ModalWallResponse, modes, rec, case, coupling, segments)
        before = measure(old.ModalWallResponse, modes, rec, case, coupling, segments)
        a, b = after["resp"], before["resp"]
        lid = a.faces.index("lid")
        lid_face = [f for f in cup.outer_faces() if f[0] == "lid"][0]
        fp = a.freq[(a.freq > 0) & (a.freq <= RAYLEIGH_TOP * modes.frequency.max())]
        step = RAYLEIGH_STEP * rec.medium.c / (2 * cup.outer_radius)
        coarse = np.unique(np.concatenate([
            np.linspace(fp[0], fp[-1], int(np.ceil((fp[-1] - fp[0]) / step)) + 1),
            np.geomspace(fp[0], fp[-1], int(np.ceil(4 * np.log2(fp[-1] / fp[0]))) + 1)]))
        rows.append({
            "f_max": f_max, "modes": int(modes.frequency.size), "section": int(modes.section_frequency.size),
            "harmonics": int(modes.section_harmonic.max()), "pairs": int(a._s.size), "pairs_before": int(b._j.size),
            "all_pairs": modes.frequency.size * (modes.frequency.size + 1) // 2,
            "mesh": round(cup.wall_thickness / modes.mesh_size), "points": _face_points(modes, lid_face)[0].size,
            "bins": a.freq.size, "low": int(a._n_low), "coarse": int(coarse.size), "step": step,
            "after": after, "before": before,
            "err": {"lid Rayleigh energy": _compare(a.rayleigh_energy[lid], b.rayleigh_energy[lid]),
                    "faces' velocity energy": _compare(a.velocity_energy, b.velocity_energy),
                    "modes' kinetic energy": _compare(a.kinetic_energy, b.kinetic_energy)},
            "bottom": (float(a.rayleigh_energy[0].max()), float(b.rayleigh_energy[0].max()),
                       float(b.rayleigh_energy[lid].max())),
        })
    d = case.drive
    bed_ms = 1e3 * (d.transient_periods + d.analysis_periods) / d.frequency
    write(rows, started, machine, dem_s, bed_ms, rec, len(segments))


def write(rows, started, machine, dem_s, bed_ms, rec, n_seg) -> None:
    mb = lambda x: f"{x / 1e6:.0f}"
    out = ["# The modal wall response: its build and per-segment cost (generated)", "",
           f"Generated by `python bench/modal_build_cost.py` on {started:%Y-%m-%d %H:%M %Z}, {machine}, commit "
           f"{_provenance.commit()}. Model: `acoustic/modal_response.py`, `acoustic/rayleigh.py` (docs/physics.md §6.6–6.7); "
           f"\"before\" is the same module at commit {BEFORE}, read from git and run in the same process.", "",
           "The paper's cup (R = 36 mm, H = 37.5 mm, 5 mm PMMA, lid on), clamped, on the mesh the solve picks; the "
           "response with the sound stage's bin kernel, lid and bottom by their Rayleigh integral; fed the "
           f"{n_seg} wall segments of one recorded bed (2000 steel balls of 2 mm, 100 Hz, Γ = 6, fast, 4 + 3 periods; "
           f"DEM with the recorder {dem_s:.0f} s for {bed_ms:.0f} ms of bed time), {rec.plan.segment_samples} "
           f"samples a segment (1 ms, Nyquist {rec.plan.f_nyquist / 1e3:.0f} kHz), {rec.patches.count} patches. "
           "Times are the process's CPU seconds (time.process_time, all its threads), which the other jobs on the "
           "shared machine disturb less than the wall clock (still, take differences under about 20 % as noise).", "",
           "## Before and after", "",
           "| modes to | mesh | 3D modes (section) | harmonics n | pairs kept before: 3D (of all j ≤ k) | after: section | bins (below 2 × top mode) | "
           "build before (s) | build after (s) | per segment before (ms) | per segment after (ms) | "
           "arrays before (MB) | arrays after (MB) | peak while built before (MB) | after (MB) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        b, a = r["before"], r["after"]
        out.append(f"| {r['f_max'] / 1e3:g} kHz | t/{r['mesh']} | {r['modes']} ({r['section']}) | 0–{r['harmonics']} | "
                   f"{r['pairs_before']} ({r['all_pairs']}) | {r['pairs']} | {r['bins']} ({r['low']}) | {b['build']:.1f} | {a['build']:.1f} | "
                   f"{1e3 * b['segment']:.0f} | {1e3 * a['segment']:.0f} | {mb(b['arrays'])} | {mb(a['arrays'])} | "
                   f"{mb(b['peak'])} | {mb(a['peak'])} |")
    out += ["", "## Where the build's time goes", "",
            "cProfile's cumulative time in each function during one build (CPU s); the Rayleigh matrices are the "
            "lid's (and, before, the clamped bottom's too, whose shapes are rounding there):", "",
            "| modes to | | velocity kernel | face Gram matrices | Rayleigh weights | of which the radiation matrices | rest | total |",
            "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        for label in ("before", "after"):
            m = r[label]
            p = m["parts"]
            rad = p["disc_radiation_matrices"] if label == "before" else p["disc_radiation_blocks"]
            rest = m["build"] - p["velocity_kernel"] - p["face_gram"] - p["_face_rayleigh"]
            out.append(f"| {r['f_max'] / 1e3:g} kHz | {label} | {p['velocity_kernel']:.2f} | {p['face_gram']:.2f} | "
                       f"{p['_face_rayleigh']:.2f} | {rad:.2f} | {rest:.2f} | {m['build']:.2f} |")
    out += ["", "Per segment, after: the projection of the record onto the modes with its DFT, and the rest "
            "(the pair products Q_s Q̄_t K_st, the faces' sums, the lid's Rayleigh sum):", "",
            "| modes to | per segment (ms) | projection and DFT (ms) | pair products and sums (ms) |", "|---|---|---|---|"]
    for r in rows:
        a = r["after"]
        out.append(f"| {r['f_max'] / 1e3:g} kHz | {1e3 * a['segment']:.0f} | {1e3 * a['projection']:.0f} | "
                   f"{1e3 * (a['segment'] - a['projection']):.0f} |")
    out += ["", "## The same energies", "",
            "Largest relative difference, bin by bin, after against before, over the bins holding more than 1e-9 of "
            "the largest value, after all the segments:", "",
            "| modes to | " + " | ".join(rows[0]["err"]) + " | bottom's Rayleigh energy after, before (lid's largest) (J/Hz) |",
            "|---|" + "---|" * (len(rows[0]["err"]) + 1)]
    for r in rows:
        bo = r["bottom"]
        out.append(f"| {r['f_max'] / 1e3:g} kHz | " + " | ".join(f"{e:.1e}" for e in r["err"].values())
                   + f" | {bo[0]:.3g}, {bo[1]:.3g} ({bo[2]:.3g}) |")
    r20, r50 = rows
    dem_ms = 1e3 * dem_s / bed_ms
    out += ["", "## What changed, and what was tried", "",
            "* The Rayleigh matrices are built per circumferential harmonic between section modes "
            "(acoustic.rayleigh.disc_radiation_blocks): a cos and a sin mode share their section's shape, and "
            "modes of different harmonic or orientation do not couple, so nothing between them is built. Before, "
            f"a dense (bins × 3D modes × 3D modes) array was filled and the pairs picked out of it ({r50['low']} × "
            f"{r50['modes']}² values at 50 kHz). The kernel sinc(k|x − x'|) is taken once for each pair of the "
            f"lid's {r50['points']} radial points (it is symmetric) on half the φ period (it is even; a DCT-I "
            "instead of the FFT), and on a segment's equally spaced bins e^(ikd) is carried from bin to bin by one "
            "complex product instead of a sine. The same sums on the same points: the energies agree to rounding.",
            "* The clamped bottom's underside is held fixed, so it radiates nothing; before, its Rayleigh matrices "
            "were built from shapes that are rounding there (the table's last column).",
            "* The weights are kept only for the faces that radiate by Rayleigh (the lid, clamped) and the bins "
            f"below {2:g} × the highest mode; above, R = ρc S C_jk is the face's velocity energy times ρc S.",
            "* The pairs are those of section modes: a cos and a sin mode of one section have the same frequency, "
            "kernel, Gram and Rayleigh entries, so one section pair (s, t) carries both orientations, "
            "Q_cs Q̄_ct + Q_ss Q̄_st, and the kernel, the weights and their products are half as many "
            f"({r50['pairs']} against {r50['pairs_before']} at 50 kHz).",
            "* The velocity kernel's artanh and log terms depend on one mode each: taken per mode, then paired.",
            "* A segment's pair products are taken a few bins at a time (ACCUMULATE_BYTES, 2 MB of them), so that "
            "they stay in the cache, and the faces' sums are BLAS products of a contiguous array.",
            "* A segment's record is transformed before its projection onto the modes when it touches fewer "
            "columns than there are modes (the DFT is linear): a 389-sample transform is a prime-length one.",
            f"* Not used: the cubic spline of R/f² (rayleigh_step, the narrow band's route). On the segment grid the "
            f"bins are {1 / (rec.plan.segment_samples * rec.plan.dt):.0f} Hz apart, coarser than the "
            f"narrow band's step ({r50['step']:.0f} Hz = 0.05 c/D): its points and 4 to the octave would be "
            f"{r50['coarse']} where the exact build takes {r50['low'] - 1} bins (50 kHz), so it saves nothing here.",
            "", f"Modes to 50 kHz now cost {r50['after']['build']:.1f} s to build (before {r50['before']['build']:.1f} s; "
            f"20 kHz: {r20['after']['build']:.1f} s, before {r20['before']['build']:.1f} s) and "
            f"{1e3 * r50['after']['segment']:.0f} ms per 1 ms segment (before {1e3 * r50['before']['segment']:.0f} ms; "
            f"20 kHz: {1e3 * r20['after']['segment']:.0f} ms), against {dem_ms:.0f} ms of DEM with the recorder per "
            "1 ms of bed time on this run. What is left per segment is the projection (bins × touched columns × modes) "
            f"and the pair products over bins × section pairs ({r50['bins']} × {r50['pairs']} at 50 kHz, "
            f"{r20['bins']} × {r20['pairs']} at 20 kHz).", ""]
    (ROOT / "docs" / "modal_build_cost.md").write_text("\n".join(out))
    print("\n".join(out))


if __name__ == "__main__":
    main()

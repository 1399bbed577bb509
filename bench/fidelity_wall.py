"""Write docs/fidelity_wall.md: the wall models as fidelity knobs, against the modal model on a fine mesh.

    python bench/fidelity_wall.py [--state b e] [--periods 4 4] [--write]

For each state, one short DEM run of the quickstart bed of docs/fidelity.md (2000 steel balls of
2 mm in the paper's closed cup, fast preset) records the wall-patch forces the sound stage sees
(every segment it hands to ``SoundRecorder.add_wall_segment``). Every wall model then hears those
same segments: the finite plate, the infinite plate, the modal model on its default section mesh
(edge t/2 at 20 kHz, acoustic.wall_mesh) and the reference, the modal model on a section mesh of
edge t/4 (the finest the case check allows), both to acoustic.modal_f_max = 20 kHz with the bottom
clamped. Errors are dB of each band's radiated power (and of L_W) against the reference. Cost:
CPU seconds (process time) of each model's wall path per drive period of the analysis window (the
replay of the recorded segments), of its spectra once per run, of building it (mode solve, kernels,
Rayleigh matrices), and the MB its arrays hold. docs/fidelity.md (bench/fidelity.py, an hour of
DEM) links here; this script runs in about ten CPU-minutes.

Raw numbers: out/fidelity_wall/results.json; ``--write`` rewrites the doc from it.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from _provenance import stamp  # noqa: E402
from modal_wall import case_dict, db  # noqa: E402

DOC = ROOT / "docs" / "fidelity_wall.md"
OUT = ROOT / "out" / "fidelity_wall"
STATES = {"b": (250.0, 1.2), "e": (100.0, 6.0)}  # docs/fidelity.md's drive points (Hz, Γ)
MODELS = ("plate", "infinite_plate", "modal", "modal_fine")
LABEL = {"plate": "plate (finite plate)", "infinite_plate": "infinite_plate",
         "modal": "modal, default mesh (t/2)", "modal_fine": "modal, fine mesh (t/4): reference"}
FINE_DIVISIONS = 4


def nbytes(obj) -> int:
    """Bytes of the numpy arrays an object holds as attributes."""
    return sum(v.nbytes for v in vars(obj).values() if isinstance(v, np.ndarray))


def _timed(cls):
    """``cls`` whose calls (the DEM's force samples) add up their CPU seconds in ``cpu``."""
    class Timed(cls):
        cpu = 0.0

        def __call__(self, f):
            t0 = time.process_time()
            row = super().__call__(f)
            self.cpu += time.process_time() - t0
            return row
    return Timed


def measure(state: str, periods) -> dict:
    from acoustic.axisym_elastic import Solid
    from acoustic.cup_modes import Cup, cup_modes
    from acoustic.modal_response import ModalWallResponse
    from acoustic.sources import band_energies
    from coupling.case import resolve_case
    from coupling.stages.dem import run_dem, step_plan
    from coupling.stages.sound import SoundRecorder, band_labels
    from coupling.stages.sound_modal import modal_recorder, modal_wall_spectra, patch_coupling

    f, gamma = STATES[state]
    case = resolve_case(case_dict(2000, gamma, f, periods, name=f"fidelity_wall_{state}"))
    dt = step_plan(case).time_step
    # the recording run: a plate recorder (no modes) whose wall segments are kept as they come
    rec = _timed(SoundRecorder)(case, dt, modal=False)
    kept = []
    plain = rec.add_wall_segment
    def keep(patch_force, covered):
        kept.append((np.array(patch_force, copy=True), covered))
        plain(patch_force, covered)
    rec.add_wall_segment = keep
    t0, c0 = time.perf_counter(), time.process_time()
    run_dem(case, on_forces=rec, force_every=rec.plan.every)
    t_dem, c_dem = time.perf_counter() - t0, time.process_time() - c0
    rec.flush()
    # the same bed recorded with one column per patch (what the plate models need; the modal
    # model's five add the friction forces and the normal force's moments)
    plate_case = case.with_overrides(['acoustic.wall_model="plate"'])
    rec1 = _timed(SoundRecorder)(plate_case, dt, modal=False)
    c0 = time.process_time()
    run_dem(plate_case, on_forces=rec1, force_every=rec1.plan.every)
    c_dem1 = time.process_time() - c0
    rec1.flush()
    edges = list(case.acoustic.band_edges)
    c, wm = case.container, case.wall_material
    cup = Cup(c.inner_radius, c.inner_height, c.wall_thickness, c.lid)
    solid = Solid(wm.youngs_modulus, wm.poisson_ratio, wm.density)
    a = case.acoustic
    out = {"state": state, "frequency": f, "gamma": gamma, "periods": list(periods), "dem_wall_s": t_dem,
           "segments": len(kept), "segment_samples": rec.plan.segment_samples, "patches": rec.patches.count,
           "wall_duration": rec.wall_duration,
           "record_s": {"plate": rec1.cpu / periods[1], "modal": rec.cpu / periods[1]},
           "dem_cpu_s": {"plate": c_dem1, "modal": c_dem}, "bands": band_labels(edges), "models": {}}
    analysis = periods[1]
    # the whole sound stage of a run (recording, narrow band, spectra, the dataset) with each default
    # wall model: the CPU seconds the run's manifest books to it
    from coupling.pipeline import run_case
    out["stage_s"] = {}
    for m, cs in (("plate", plate_case), ("modal", case)):
        t0 = time.process_time()
        run = run_case(cs, OUT / state / m, progress=False, resume=False)
        out["stage_s"][m] = {k: run.manifest["cpu_time"].get(k, 0.0) for k in ("analysis", "acoustic")}
        out["stage_s"][m]["total"] = time.process_time() - t0

    # plate models: a recorder without modes replays the segments (the |F|² sums), then its spectra
    replay = SoundRecorder(case, dt, modal=False)
    t0 = time.process_time()
    for seg, cov in kept:
        replay.add_wall_segment(seg, cov)
    t_f2 = time.process_time() - t0
    for m in ("plate", "infinite_plate"):
        t0 = time.process_time()
        spec = replay.wall_spectra(m)
        t_spec = time.process_time() - t0
        out["models"][m] = {"power": (band_energies(replay.freq, spec, edges) / replay.wall_duration).sum(axis=0).tolist(),
                            "per_period_s": t_f2 / analysis, "spectra_s": t_spec, "build_s": 0.0,
                            "solve_s": 0.0, "modes": 0, "mb": replay.wall_f2.nbytes / 1e6}
    # the modal models, each from a fresh solve (a private cache directory, so the solve is timed)
    with tempfile.TemporaryDirectory() as tmp:
        for m, mesh in (("modal", None), ("modal_fine", c.wall_thickness / FINE_DIVISIONS)):
            before = set(Path(tmp).iterdir())
            t0, w0 = time.process_time(), time.perf_counter()
            modes = cup_modes(cup, solid, a.wall_support, f_max=a.modal_f_max, mesh_size=mesh, cache_dir=tmp)
            t_solve, w_solve = time.process_time() - t0, time.perf_counter() - w0
            t0, w0 = time.process_time(), time.perf_counter()
            resp = ModalWallResponse(modes, None, rec.plan.segment_samples, rec.plan.dt, a.wall_loss_factor,
                                     kernel="bin", medium=rec.medium, coupling=patch_coupling(modes, rec.patches))
            t_build, w_build = time.process_time() - t0, time.perf_counter() - w0
            t0 = time.process_time()
            for seg, _ in kept:
                resp.add_segment(seg)
            t_seg = time.process_time() - t0
            t0 = time.process_time()
            spec = modal_wall_spectra(resp, rec.plates, rec.medium)
            t_spec = time.process_time() - t0
            out["models"][m] = {"power": (band_energies(rec.freq, spec, edges) / rec.wall_duration).sum(axis=0).tolist(),
                                "per_period_s": (t_f2 + t_seg) / analysis, "spectra_s": t_spec, "build_s": t_build,
                                "solve_s": t_solve, "solve_wall_s": w_solve, "build_wall_s": w_build,
                                "cache_mb": sum(q.stat().st_size for q in set(Path(tmp).iterdir()) - before) / 1e6,
                                "modes": int(modes.frequency.size),
                                "mesh": f"t/{round(c.wall_thickness / modes.mesh_size)}",
                                "ndofs": int(modes.ndofs), "mb": (nbytes(resp) + replay.wall_f2.nbytes) / 1e6}
            print(f"  {state}/{m}: {modes.frequency.size} modes, solve {t_solve:.1f} s, build {t_build:.1f} s, "
                  f"segments {t_seg:.2f} s", flush=True)
    return out


def write(results: list[dict]) -> None:
    from acoustic.power import P_REF_W
    lines = [
        "# Fidelity of the wall models (generated)", "",
        stamp("python bench/fidelity_wall.py", exclude=("docs/fidelity_wall.md",)), "",
        "The wall path's radiated power by band from each `acoustic.wall_model` on the same recorded "
        "wall forces: one short DEM run per state of the quickstart bed of docs/fidelity.md (2000 steel "
        "balls of 2 mm in the paper's closed cup, 5 mm PMMA, bottom clamped to the table) at the fast "
        "preset records the wall-patch segments the sound stage sees, and every model hears those same "
        "segments. Reference: the modal model on a section mesh of edge t/4, the finest the case check "
        "allows; the default modal mesh is t/2 at the default acoustic.modal_f_max = 20 kHz "
        "(acoustic/wall_mesh.py). Errors: dB of each band (and of L_W, re 1 pW) against the reference; "
        "a short record, so a comparison of models on the same forces, not a converged result of the "
        "state. Both modal meshes have modes only below 20 kHz: above it they hold the tails of the "
        "modes below, so the two top bands compare the plate models against those tails, not against "
        "the cup's modes there.", "",
        "Cost, CPU seconds (process time): `per period` is the wall path's work per drive period of "
        "the analysis window (the |F|² sums every model keeps, plus the projection onto the modes for "
        "the modal ones), `spectra` its radiated spectra, once per run; `solve` the cup's modes "
        "(cached on disk by geometry, material, support, limit and mesh, so once per cup), `build` the "
        "recorder's kernels, face and Rayleigh matrices (once per run); MB the arrays the model holds.", "",
    ]
    for r in results:
        ref = r["models"]["modal_fine"]
        pref = np.array(ref["power"])
        lw_ref = db(pref.sum() / P_REF_W)
        lines += [f"## State {r['state']}: {r['frequency']:g} Hz, Γ {r['gamma']:g}", "",
                  f"{r['periods'][0]} + {r['periods'][1]} drive periods; wall record {r['wall_duration']:.4g} s "
                  f"in {r['segments']} segments of {r['segment_samples']} samples, {r['patches']} patches; "
                  f"the recording DEM run took {r['dem_wall_s']:.0f} s of wall time.", "",
                  "| wall model | " + " | ".join(f"{b} (W)" for b in r["bands"]) + " | L_W (dB) | "
                  + " | ".join(f"{b} error (dB)" for b in r["bands"]) + " | L_W error (dB) |",
                  "|---|" + "---:|" * (2 * len(r["bands"]) + 2)]
        for m in MODELS:
            p = np.array(r["models"][m]["power"])
            lw = db(p.sum() / P_REF_W)
            err = " | ".join("—" if m == "modal_fine" else f"{db(x) - db(y):+.1f}" for x, y in zip(p, pref))
            lines.append(f"| {LABEL[m]} | " + " | ".join(f"{x:.3g}" for x in p) + f" | {lw:.1f} | {err} | "
                         + ("—" if m == "modal_fine" else f"{lw - lw_ref:+.1f}") + " |")
        rs = r["record_s"]
        lines += ["", f"Cost. Recording the wall forces in the DEM's callback: {rs['plate']:.3g} CPU-s per drive "
                  f"period with one column per patch (the plate models), {rs['modal']:.3g} with the modal model's "
                  "five (friction forces and the normal force's moments too); the whole DEM run "
                  f"({r['periods'][0]} + {r['periods'][1]} periods, settled bed from the cache) took "
                  f"{r['dem_cpu_s']['plate']:.1f} and {r['dem_cpu_s']['modal']:.1f} CPU-s with them. A whole run "
                  "of the same case (`run_case`, DEM and sound) books to its analysis window (DEM and recording) "
                  f"{r['stage_s']['plate']['analysis']:.1f} CPU-s with wall_model = \"plate\" and "
                  f"{r['stage_s']['modal']['analysis']:.1f} with \"modal\", and to the sound stage after it "
                  f"(spectra, narrow band, levels, outputs) {r['stage_s']['plate']['acoustic']:.1f} and "
                  f"{r['stage_s']['modal']['acoustic']:.1f} CPU-s; the whole run (recorder built, settled bed "
                  f"from the cache) {r['stage_s']['plate']['total']:.1f} and {r['stage_s']['modal']['total']:.1f} CPU-s.", "",
                  "| wall model | modes | section mesh | per period (s) | spectra (s) | solve (s) | solve, wall (s) "
                  "| build (s) | build, wall (s) | MB held | cache file (MB) |",
                  "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for m in MODELS:
            q = r["models"][m]
            modal = m.startswith("modal")
            extra = (f"{q['solve_wall_s']:.1f} | {q['build_s']:.1f} | {q['build_wall_s']:.1f} | {q['mb']:.1f} | "
                     f"{q['cache_mb']:.1f}" if modal else f"— | — | — | {q['mb']:.2f} | —")
            lines.append(f"| {LABEL[m]} | {q['modes'] if modal else '—'} | {q.get('mesh', '—')} | "
                         f"{q['per_period_s']:.3g} | {q['spectra_s']:.3g} | "
                         + (f"{q['solve_s']:.1f} | " if modal else "— | ") + extra + " |")
        audible = 1  # the 20 Hz - 20 kHz band
        err = lambda m, b: db(r["models"][m]["power"][b]) - db(ref["power"][b])
        lines += ["", f"Reading it: the default mesh is within {max(abs(err('modal', b)) for b in range(len(r['bands']))):.1f} dB "
                  "of the reference in every band; in the audible band the finite plate is "
                  f"{err('plate', audible):+.1f} dB and the infinite plate {err('infinite_plate', audible):+.1f} dB off "
                  "it (the plates let the clamped bottom radiate, docs/modal_wall.md)."]
        lines.append("")
    DOC.write_text("\n".join(lines))
    print("\n".join(lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--state", nargs="+", choices=sorted(STATES), default=sorted(STATES))
    ap.add_argument("--periods", type=int, nargs=2, default=(4, 4), metavar=("TRANSIENT", "ANALYSIS"))
    ap.add_argument("--write", action="store_true", help="rewrite the doc from out/fidelity_wall/results.json")
    args = ap.parse_args()
    raw = OUT / "results.json"
    if args.write:
        results = json.loads(raw.read_text())
    else:
        results = [measure(s, args.periods) for s in args.state]
        OUT.mkdir(parents=True, exist_ok=True)
        raw.write_text(json.dumps(results, indent=1))
    write(results)


if __name__ == "__main__":
    main()

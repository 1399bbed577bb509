"""Write docs/wall_path_sensitivity.md and bench/results/wall_path_sensitivity/<name>.json: how the
wall path's radiated sound depends on what is known least well about the cup (issue 14 point 2).

    python bench/wall_path_sensitivity.py [--count 2000] [--gamma 6] [--frequency 100] [--periods 4 3]

One short run of the paper's cup (72 mm x 37.5 mm, 5 mm PMMA, lid on) at the fast preset with
acoustic.wall_model = "modal", whose sound recorder keeps every wall segment (normal and in-plane
forces and the normal force's moments per patch). The same segments then drive every variant:

* the wall's loss factor η 0.02, 0.04, 0.06;
* PMMA's Young's modulus 1.204 GPa (the paper's DEM value, the project's) and 3.3 GPa (a handbook
  value), density and Poisson's ratio kept;
* the bottom clamped to the shaker table or free;
* the lid on or off (off: the same forces without those on the lid, on the lid-less cup's modes);
* the modal wall model against the finite-plate model (the default; it has no support, so its
  rows are the same clamped and free).

For each: the wall path's radiated energy over the window in the audible band (20 Hz - 20 kHz)
and above 20 kHz, and its sound power level L_W. Nothing else of the run changes, so the table
separates the wall model's inputs from the bed's forces; it is one short window, not a converged
result of the state.
"""

from __future__ import annotations

import itertools
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from _provenance import stamp  # noqa: E402
from modal_wall import bed_arguments, db, case_dict as modal_wall_case  # noqa: E402
from _wall_segments import KeptSegments  # noqa: E402

ETAS = (0.02, 0.04, 0.06)
MODULI = (1.204e9, 3.3e9)
SUPPORTS = ("clamped", "free")
LIDS = (True, False)
BASE = {"model": "modal", "E": 1.204e9, "eta": 0.04, "support": "clamped", "lid": True}


def case_dict(count, gamma, frequency, periods):
    return modal_wall_case(count, gamma, frequency, periods, name="wall_path_sensitivity")


def lidless_columns(on, off) -> np.ndarray:
    """For each record column of the lid-less patches ``off``, its column in the lidded ``on``."""
    p = np.arange(off.count)
    tan = np.stack([on.count + 2 * p, on.count + 2 * p + 1], axis=1).ravel()
    mom = np.stack([3 * on.count + 2 * p, 3 * on.count + 2 * p + 1], axis=1).ravel()
    return np.concatenate([p, tan, mom])


def main():
    ap = bed_arguments(__doc__.splitlines()[0], ROOT / "docs" / "wall_path_sensitivity.md")
    ap.add_argument("--json", type=Path, default=ROOT / "bench" / "results" / "wall_path_sensitivity" / "quickstart_bed.json")
    args = ap.parse_args()

    import dataclasses

    from acoustic.axisym_elastic import Solid
    from acoustic.cup_modes import Cup, cup_modes
    from acoustic.modal_response import ModalWallResponse
    from acoustic.power import P_REF_W
    from acoustic.sources import band_energies
    from acoustic.walls import cup_plates
    from coupling.case import resolve_case
    from coupling.stages.dem import run_dem, step_plan
    from coupling.stages.sound import SoundRecorder, WallPatches, band_labels, wall_plate
    from coupling.stages.sound_modal import modal_wall_spectra, modes_cache_dir, patch_coupling
    from dem.ledger import WALLS

    header = stamp("python bench/wall_path_sensitivity.py")
    cpu0 = time.process_time()
    case = resolve_case(case_dict(args.count, args.gamma, args.frequency, args.periods))
    rec = SoundRecorder(case, step_plan(case).time_step)
    kept = KeptSegments(rec)
    segments, covered = kept.segments, kept.durations
    t0 = time.process_time()
    rec = run_dem(case, on_forces=rec, force_every=rec.plan.every).on_forces
    rec.flush()
    t_dem = time.process_time() - t0
    edges = list(case.acoustic.band_edges)
    labels = band_labels(edges)
    dur = rec.wall_duration
    ns = rec.plan.segment_samples
    c, wm = case.container, case.wall_material
    p_on = rec.patches
    p_off = WallPatches(c.inner_radius, c.inner_height, case.acoustic.wall_patch, False, components=5)
    off_cols = lidless_columns(p_on, p_off)
    normal_f2 = band_energies(rec.freq, 2 * rec.wall_f2, edges)  # (wall, band), N² s
    lid_share = float(normal_f2[2].sum() / normal_f2.sum()) if normal_f2.sum() > 0 else 0.0

    full = kept.dense

    rows, mode_info, t_modes, t_build = [], {}, 0.0, 0.0
    for E, support, lid in itertools.product(MODULI, SUPPORTS, LIDS):
        solid = Solid(E, wm.poisson_ratio, wm.density)
        t0 = time.process_time()
        modes = cup_modes(Cup(c.inner_radius, c.inner_height, c.wall_thickness, lid), solid, support,
                          f_max=case.acoustic.modal_f_max, cache_dir=modes_cache_dir())
        t_modes += time.process_time() - t0
        mode_info[f"{E:.4g} {support} {'lid' if lid else 'open'}"] = {
            "modes": int(modes.frequency.size), "first_hz": float(modes.frequency[0]),
            "solve_s": float(modes.solve_seconds), "from_cache": bool(modes.from_cache)}
        patches = p_on if lid else p_off
        coupling = patch_coupling(modes, patches)
        for eta in ETAS:
            plate = dataclasses.replace(wall_plate(case), E=E, eta=eta)
            plates = cup_plates(c.inner_radius, c.inner_height, plate)
            t0 = time.process_time()
            resp = ModalWallResponse(modes, None, ns, rec.plan.dt, eta, medium=rec.medium, coupling=coupling)
            t_build += time.process_time() - t0
            for on, block in segments:
                seg = full(on, block)
                resp.add_segment(seg if lid else seg[:, off_cols])
            spec = modal_wall_spectra(resp, plates, rec.medium)
            rows.append({"model": "modal", "E": E, "eta": eta, "support": support, "lid": lid,
                         "by_wall_band_J": band_energies(rec.freq, spec, edges).tolist()})
            if support == "clamped":  # the plate model knows no support
                spec = rec.wall_spectra("plate", wall=plate)
                if not lid:
                    spec[2] = 0.0
                rows.append({"model": "plate", "E": E, "eta": eta, "support": "any", "lid": lid,
                             "by_wall_band_J": band_energies(rec.freq, spec, edges).tolist()})
    for r in rows:
        e = np.array(r["by_wall_band_J"])
        r["audible_J"] = float(e[:, 1].sum())
        r["ultrasonic_J"] = float(e[:, 2:].sum())
        r["L_W_dB"] = db(e.sum() / dur / P_REF_W)
        r["L_W_audible_dB"] = db(e[:, 1].sum() / dur / P_REF_W)
    cpu_total = time.process_time() - cpu0

    def find(**kw):
        want = {**BASE, **kw}
        if want["model"] == "plate":
            want["support"] = "any"
        return next(r for r in rows if all(r[k] == want[k] for k in ("model", "E", "eta", "support", "lid")))

    base = find()
    result = {"header": header, "bed": {"count": args.count, "gamma": args.gamma, "frequency": args.frequency,
                                        "periods": list(args.periods), "stiffness_scale": case.dem.stiffness_scale,
                                        "wall_record_s": dur, "segments": rec.segments,
                                        "bin_hz": 1 / (ns * rec.plan.dt), "lid_force_share": lid_share},
              "bands": labels, "modes": mode_info, "rows": rows,
              "cpu_s": {"dem_with_recorder": t_dem, "mode_solves": t_modes, "response_builds": t_build,
                        "total": cpu_total}}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1))

    gpa = lambda E: f"{E / 1e9:.3g}"
    lines = [
        "# The wall path's sensitivity to the cup (generated)", "",
        header, "",
        "Issue 14 point 2's table: how much of the sound the cup radiates depends on what is known least "
        "well about it. One short recorded window drives every row, so the rows differ only in the wall "
        "model and its inputs; it is not a converged result of the state. Model: `acoustic.wall_model = "
        "\"modal\"` (docs/physics.md §6.7: the cup's modes below 20 kHz driven by the balls' normal and "
        "in-plane wall forces at their positions in each patch; lid and bottom radiate by their Rayleigh "
        "integral, the side by a finite plate's radiation efficiency) against the default finite-plate "
        "model (normal forces only, each wall a plate of its area; it knows no support).", "",
        f"Bed: {args.count} steel balls of 2 mm in the paper's cup (72 mm x 37.5 mm, 5 mm PMMA, lid on), "
        f"{args.frequency:g} Hz, Γ = {args.gamma:g}, fast preset (stiffness scale {case.dem.stiffness_scale:g}), "
        f"{args.periods[0]} + {args.periods[1]} drive periods; wall record {dur:.4g} s in {rec.segments} "
        f"segments ({1 / (ns * rec.plan.dt):.4g} Hz bins). The lid carried {100 * lid_share:.2g} % of the "
        "normal force energy; lid off is the same forces without the lid's, on the open cup's modes "
        "(its open top's inner faces do not radiate here).", "",
        f"Cost: DEM with the recorder {t_dem:.0f} s, mode solves {t_modes:.0f} s "
        f"({sum(not m['from_cache'] for m in mode_info.values())} of {len(mode_info)} solved here, the others read "
        f"from the cache; each solve's own time is in the last table), modal responses built {t_build:.0f} s; "
        f"{cpu_total:.0f} s CPU in all.", "",
        "## One input at a time", "",
        f"From the modal model with E {gpa(BASE['E'])} GPa, η {BASE['eta']:g}, bottom clamped, lid on "
        f"(audible {base['audible_J']:.3g} J, above 20 kHz {base['ultrasonic_J']:.3g} J, L_W "
        f"{base['L_W_dB']:.1f} dB re 1 pW):", "",
        "| change | audible (J) | above 20 kHz (J) | L_W (dB) | Δ audible (dB) | Δ above 20 kHz (dB) |",
        "|---|---|---|---|---|---|",
    ]
    changes = [("η 0.02", {"eta": 0.02}), ("η 0.06", {"eta": 0.06}), ("E 3.3 GPa", {"E": 3.3e9}),
               ("bottom free", {"support": "free"}), ("lid off", {"lid": False}),
               ("plate model", {"model": "plate"}), ("plate model, E 3.3 GPa", {"model": "plate", "E": 3.3e9}),
               ("plate model, η 0.02", {"model": "plate", "eta": 0.02}),
               ("plate model, η 0.06", {"model": "plate", "eta": 0.06})]
    for name, kw in changes:
        r = find(**kw)
        lines.append(f"| {name} | {r['audible_J']:.3g} | {r['ultrasonic_J']:.3g} | {r['L_W_dB']:.1f} | "
                     f"{db(r['audible_J']) - db(base['audible_J']):+.1f} | "
                     f"{db(r['ultrasonic_J']) - db(base['ultrasonic_J']):+.1f} |")
    lines += ["", "## Every combination", "",
              "| model | E (GPa) | η | bottom | lid | audible (J) | above 20 kHz (J) | L_W (dB) | "
              "L_W audible (dB) |", "|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: (r["model"], r["E"], r["support"], not r["lid"], r["eta"])):
        lines.append(f"| {r['model']} | {gpa(r['E'])} | {r['eta']:g} | {r['support']} | "
                     f"{'on' if r['lid'] else 'off'} | {r['audible_J']:.3g} | {r['ultrasonic_J']:.3g} | "
                     f"{r['L_W_dB']:.1f} | {r['L_W_audible_dB']:.1f} |")
    lines += ["", "## The modes", "", "| E (GPa) | bottom | lid | modes below 20 kHz | first (Hz) | solve (s) |",
              "|---|---|---|---|---|---|"]
    for key, m in mode_info.items():
        E, sup, lid = key.split()
        lines.append(f"| {float(E) / 1e9:.3g} | {sup} | {'on' if lid == 'lid' else 'off'} | {m['modes']} | "
                     f"{m['first_hz']:.0f} | {m['solve_s']:.1f} |")
    delta = {name: db(find(**kw)["audible_J"]) - db(base["audible_J"]) for name, kw in changes}
    lines += ["", "Reading it (audible band): the support decides most. Clamped, the bottom's outer face cannot "
              "move, so the forces on the bottom, nearly all of the bed's, go into the table; free, the bottom "
              f"flexes and radiates ({delta['bottom free']:+.1f} dB), and the plate model, which lets every wall "
              f"radiate as a free plate, is then within {abs(db(find(model='plate')['audible_J']) - db(find(support='free')['audible_J'])):.1f} dB "
              f"of it. The modulus comes next on the clamped cup ({delta['E 3.3 GPa']:+.1f} dB at 3.3 GPa: fewer, "
              f"stiffer modes), far less in the plate model ({delta['plate model, E 3.3 GPa'] - delta['plate model']:+.1f} dB). "
              f"The loss factor acts as 1/η, as a resonant response does ({delta['η 0.02']:+.1f} and "
              f"{delta['η 0.06']:+.1f} dB for η 0.02 and 0.06 against 0.04; 10 lg 2 = 3.0, 10 lg(2/3) = −1.8). "
              "What a real bolted cup radiates lies between the clamped and the free rows: its bottom is held "
              "at its bolts, not over its whole face.", "",
              "The modal model has no modes above 20 kHz (acoustic.modal_f_max), so its "
              "column above 20 kHz holds only the tails of the modes below and is a lower bound, not "
              "comparable with the plate model's there. Energies are over the recorded window "
              f"({dur:.4g} s of wall record); L_W is the wall path's alone, all bands.", ""]
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()

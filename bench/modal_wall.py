"""Write docs/modal_wall.md: the modal wall model against the plate models on one recorded bed.

    python bench/modal_wall.py [--count 2000] [--gamma 6] [--frequency 100] [--periods 4 3]

One short run of the paper's cup (72 mm x 37.5 mm, 5 mm PMMA, lid on, bottom clamped) at the
fast preset with acoustic.wall_model = "modal". The wall path's band energies come from the same
SoundRecorder three ways (its patch-force spectra feed all of them): the finite plate, the
infinite plate and the modes, with the bottom clamped (the model's support) and, as a
bracket, free (the same forces on the modes of the unsupported cup); the modal flat faces by
their Rayleigh integral (the model) and, to separate the radiation model from the velocity,
by the plate's radiation efficiency. Also: each outer face's mean-square normal velocity by band, the
most energetic modes, and what the modal model costs (mode solve, per-segment projection).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from _provenance import stamp  # noqa: E402


def case_dict(count, gamma, frequency, periods, name="modal_wall"):
    """The recorded bed of the modal wall benches: 2 mm steel in the paper's closed cup, DEM + sound."""
    return {
        "case": {"name": name, "seed": 0, "physics": ["dem", "acoustic"], "fidelity": "fast"},
        "particles": {"material": "steel_304", "diameter": 2.0e-3, "count": count},
        "container": {"material": "pmma", "inner_diameter": 72.0e-3, "inner_height": 37.5e-3,
                      "wall_thickness": 5.0e-3, "lid": True},
        "drive": {"frequency": frequency, "gamma": gamma, "transient_periods": periods[0],
                  "analysis_periods": periods[1]},
        "acoustic": {"method": "analytic", "wall_model": "modal"},
    }


def db(x):
    return 10 * math.log10(x) if x > 0 else float("-inf")


def bed_arguments(description: str, out: Path) -> argparse.ArgumentParser:
    """The bed's options (balls, drive, periods) and the doc to write."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--count", type=int, default=2000)
    ap.add_argument("--gamma", type=float, default=6.0)
    ap.add_argument("--frequency", type=float, default=100.0)
    ap.add_argument("--periods", type=int, nargs=2, default=(4, 3), metavar=("TRANSIENT", "ANALYSIS"))
    ap.add_argument("--out", type=Path, default=out)
    return ap


def main():
    args = bed_arguments(__doc__.splitlines()[0], ROOT / "docs" / "modal_wall.md").parse_args()

    from acoustic.power import P_REF_W
    from acoustic.sources import band_energies
    from coupling.case import resolve_case
    from coupling.stages.dem import run_dem, step_plan
    from coupling.stages.sound import SoundRecorder, band_labels
    from acoustic.cup_modes import Cup, cup_modes
    from acoustic.axisym_elastic import Solid
    from acoustic.modal_response import ModalWallResponse
    from coupling.stages.sound_modal import case_cup_modes, modal_wall_spectra, modes_cache_dir, patch_coupling
    from dem.ledger import WALLS

    header = stamp("python bench/modal_wall.py")
    case = resolve_case(case_dict(args.count, args.gamma, args.frequency, args.periods))
    t0 = time.perf_counter()
    modes = case_cup_modes(case)
    t_modes = time.perf_counter() - t0
    t0 = time.perf_counter()
    rec = SoundRecorder(case, step_plan(case).time_step)
    t_init = time.perf_counter() - t0
    c, wm = case.container, case.wall_material
    free_modes = cup_modes(Cup(c.inner_radius, c.inner_height, c.wall_thickness, c.lid),
                           Solid(wm.youngs_modulus, wm.poisson_ratio, wm.density), "free",
                           f_max=modes.f_max, cache_dir=modes_cache_dir())
    free = ModalWallResponse(free_modes, None, rec.plan.segment_samples, rec.plan.dt,
                             case.acoustic.wall_loss_factor, medium=rec.medium,
                             coupling=patch_coupling(free_modes, rec.patches))
    clamped_segment = rec.add_wall_segment

    def both(patch_force, covered):  # the free cup sees the very forces the clamped one does
        free.add_segment(patch_force)
        clamped_segment(patch_force, covered)
    rec.add_wall_segment = both
    t0 = time.perf_counter()
    dem = run_dem(case, on_forces=rec, force_every=rec.plan.every)
    t_run = time.perf_counter() - t0
    rec = dem.on_forces
    rec.flush()
    edges = list(case.acoustic.band_edges)
    labels = band_labels(edges)
    dur = rec.wall_duration
    models = ("plate", "infinite_plate", "modal", "modal_sigma", "modal_free")
    by_model = {m: rec.wall_spectra(m) for m in models[:3]}  # (wall, f), J/Hz summed over segments
    by_model["modal_sigma"] = modal_wall_spectra(rec.modal, rec.plates, rec.medium, flat="plate")
    by_model["modal_free"] = modal_wall_spectra(free, rec.plates, rec.medium)
    power = {m: band_energies(rec.freq, s, edges) / dur for m, s in by_model.items()}  # (wall, band) W

    # the projection's cost per segment, on random patch forces of the recorder's shape
    seg = np.random.default_rng(0).normal(size=(rec.plan.segment_samples, rec.patches.columns))
    probe = type(rec.modal).__new__(type(rec.modal))
    probe.__dict__.update({k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in vars(rec.modal).items()})
    t0 = time.perf_counter()
    reps = 20
    for _ in range(reps):
        probe.add_segment(seg)
    t_seg = (time.perf_counter() - t0) / reps

    lines = [
        "# The modal wall model against the plate models (generated)", "",
        header, "",
        "Model: `acoustic.wall_model = \"modal\"` (acoustic/modal_response.py, coupling/stages/sound_modal.py, "
        "docs/physics.md §6.7). One short run, so a comparison of models on the same forces, not a "
        "converged result of the state.", "",
        f"Bed: {args.count} steel balls of 2 mm in the paper's cup (72 mm x 37.5 mm, 5 mm PMMA, lid on, "
        f"bottom clamped to the table), {args.frequency:g} Hz, Γ = {args.gamma:g}, fast preset "
        f"(stiffness scale {case.dem.stiffness_scale:g}), {args.periods[0]} + {args.periods[1]} drive periods; "
        f"wall record {dur:.4g} s in {rec.segments} segments of {rec.plan.segment_samples} samples "
        f"({1 / (rec.plan.segment_samples * rec.plan.dt):.4g} Hz bins); loss factor "
        f"{case.acoustic.wall_loss_factor:g}.", "",
        f"Modes: {modes.frequency.size} below {modes.f_max:g} Hz, first {modes.frequency[0]:.0f} Hz; solve "
        f"{modes.solve_seconds:.1f} s ({'read from the cache in ' + format(t_modes, '.2f') + ' s' if modes.from_cache else 'not cached before'}). "
        f"Building the modal recorder (kernels, face matrices, Rayleigh matrices): {t_init:.1f} s. "
        f"Projection onto the modes and accumulation: {1e3 * t_seg:.1f} ms per segment "
        f"({rec.patches.count} patches), {t_seg * rec.segments:.2f} s for this run, against {t_run:.0f} s for "
        "the DEM with the recorder.", "",
        "## Wall path: radiated power by band", "",
        "| band | plate (W) | infinite plate (W) | modal, clamped (W) | clamped, σ on the lid (W) | "
        "modal, free (W) | clamped − plate (dB) | free − plate (dB) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for b, lab in enumerate(labels):
        p = {m: power[m][:, b].sum() for m in models}
        lines.append(f"| {lab} | {p['plate']:.3g} | {p['infinite_plate']:.3g} | {p['modal']:.3g} | "
                     f"{p['modal_sigma']:.3g} | {p['modal_free']:.3g} | {db(p['modal']) - db(p['plate']):+.1f} | "
                     f"{db(p['modal_free']) - db(p['plate']):+.1f} |")
    tot = {m: power[m].sum() for m in models}
    lines.append(f"| all | {tot['plate']:.3g} | {tot['infinite_plate']:.3g} | {tot['modal']:.3g} | "
                 f"{tot['modal_sigma']:.3g} | {tot['modal_free']:.3g} | {db(tot['modal']) - db(tot['plate']):+.1f} | "
                 f"{db(tot['modal_free']) - db(tot['plate']):+.1f} |")
    lines += ["", "L_W of the wall path (dB re 1 pW): "
              + ", ".join(f"{m.replace('_', ' ')} {db(tot[m] / P_REF_W):.1f}" for m in models) + ".", "",
              "## By wall, audible band (20 Hz – 20 kHz)", "",
              "| wall | patch forces ∫|F|² df (N² s) | plate (W) | modal, clamped (W) | clamped, σ (W) "
              "| clamped ⟨v_n²⟩ (m² s⁻²) | modal, free (W) | free, σ (W) | free ⟨v_n²⟩ (m² s⁻²) |",
              "|---|---|---|---|---|---|---|---|---|"]
    free_sigma = band_energies(rec.freq, modal_wall_spectra(free, rec.plates, rec.medium, flat="plate"), edges) / dur
    v2 = band_energies(rec.freq, rec.modal.velocity_energy, edges) / dur   # (face, band)
    v2_free = band_energies(rec.freq, free.velocity_energy, edges) / dur
    f2 = band_energies(rec.freq, 2 * rec.wall_f2, edges)
    for w, name in enumerate(WALLS):
        i = rec.modal.faces.index(name)
        lines.append(f"| {name} | {f2[w, 1]:.3g} | {power['plate'][w, 1]:.3g} | {power['modal'][w, 1]:.3g} | "
                     f"{power['modal_sigma'][w, 1]:.3g} | {v2[i, 1]:.3g} | {power['modal_free'][w, 1]:.3g} | "
                     f"{free_sigma[w, 1]:.3g} | {v2_free[i, 1]:.3g} |")
    ke = rec.modal.kinetic_energy.sum(axis=1) / (rec.plan.segment_samples * rec.plan.dt) / dur
    order = np.argsort(ke)[::-1][:10]
    labels_sec = modes.labels()
    lines += ["", "## The ten most energetic modes", "",
              "| f (Hz) | n | orientation | mean kinetic energy (J) | share | where and how it moves |",
              "|---|---|---|---|---|---|"]
    for k in order:
        lines.append(f"| {modes.frequency[k]:.0f} | {modes.harmonic[k]} | "
                     f"{'cos' if modes.orientation[k] == 0 else 'sin'} | {ke[k]:.3g} | "
                     f"{100 * ke[k] / ke.sum():.1f} % | {labels_sec[modes.section[k]]} |")
    ke_free = free.kinetic_energy.sum(axis=1) / (rec.plan.segment_samples * rec.plan.dt) / dur
    lines += ["", f"All modes together: {ke.sum():.3g} J of mean kinetic energy clamped, {ke_free.sum():.3g} J "
              f"free ({free_modes.frequency.size} modes, first {free_modes.frequency[0]:.0f} Hz).", "",
              f"Reading it: {100 * f2[0, 1] / f2[:, 1].sum():.1f} % of the audible patch-force energy is on the "
              "bottom. The plate model lets the bottom radiate as a free plate of its area; clamped to the "
              "table, its outer face cannot move, so those forces go into the table and the clamped modal "
              "wall radiates through side and lid only, driven by the forces on the side (and the lid, "
              "where balls reach it). Free, the bottom flexes and radiates; the two supports bracket a "
              "real bolted cup, whose bottom is held at its bolts, not over its whole face.", "",
              "The modal model has no modes above 20 kHz: its ultrasonic band holds only the tails of the "
              "modes below, so it is not comparable with the plate models there.", ""]
    args.out.write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()

"""fidelity = "auto": its measured inputs, its calibration and its choice for the paper's states.

    python bench/fidelity_auto.py [--part data|doc|all]

* ``data``: coupling/case/data/restitution_steps.json, the rebound error against steps per
  contact that coupling.case.auto_fidelity reads, taken from table A of docs/stability.md
  (measured by bench/stability.py: head-on impacts of 2 mm steel at three speeds and two
  stiffnesses; the error depends only on e and t_c / dt). Rerun after bench/stability.py.
* ``doc``: docs/fidelity_auto.md, the model, which measured points set and check its
  constants, and what it chooses for the five paper states (on their own 557 g bed) and the
  2000-ball bed of docs/fidelity.md. No DEM runs: everything is the model's arithmetic, so
  the five states' rows are predictions, not validations.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._provenance import stamp  # noqa: E402
from bench._results import power_ratio  # noqa: E402

STABILITY = ROOT / "docs" / "stability.md"
DATA = ROOT / "coupling" / "case" / "data" / "restitution_steps.json"
DOC = ROOT / "docs" / "fidelity_auto.md"
STATE_CASES = ["state_a_solid_like", "state_b_micro_vibration", "state_c_intermediate", "state_d_strong",
               "state_e_gas_like"]


def table_a(text: str) -> dict:
    """{e: [(steps per contact, max |e_realised / e - 1|), ...]} from docs/stability.md's table A."""
    part = text.split("## A.", 1)[1].split("## B.", 1)[0]
    points: dict[float, set] = {}
    for block in re.split(r"\nstiffness_scale ", part)[1:]:
        rows = [line for line in block.splitlines() if line.startswith("|")]
        steps = [float(x) for x in rows[2].split("|")[2:-1]]
        for row in rows[3:]:
            cells = [c.strip() for c in row.split("|")[1:-1]]
            points.setdefault(float(cells[0]), set()).update(zip(steps, (float(c) for c in cells[1:])))
    return {e: sorted(p) for e, p in sorted(points.items())}


def write_data():
    text = STABILITY.read_text()
    made = next(line for line in text.splitlines() if line.startswith("Made by"))
    doc = {"about": "rebound error |e_realised / e - 1| (max over 4 first-touch phases) against steps per "
                    "contact t_c / dt, per restitution e: table A of docs/stability.md, merged over its "
                    "impact speeds and stiffnesses; written by bench/fidelity_auto.py --part data",
           "source": "docs/stability.md: " + made[:120],
           "points": {repr(e): pts for e, pts in table_a(text).items()}}
    DATA.parent.mkdir(parents=True, exist_ok=True)
    DATA.write_text(json.dumps(doc, indent=None) + "\n")
    print(f"wrote {DATA}: {sum(len(p) for p in doc['points'].values())} points")


def _pct(x: float) -> str:
    return "refused" if x == float("inf") else f"{100 * x:.2g} %"


def write_doc():
    from coupling.case import load_case
    from coupling.case import auto_fidelity as af

    lines = ["# fidelity = \"auto\": the DEM knobs chosen per scene", "",
             stamp("bench/fidelity_auto.py", exclude=("docs/fidelity_auto.md",)) + " No DEM run: every number below is the model's arithmetic on "
             "measured inputs (docs/stability.md, docs/fidelity.md), but the last section's, which reads the "
             "state runs' result files.", "",
             "`case.fidelity = \"auto\"` picks `dem.stiffness_scale` from "
             + ", ".join(f"{s:g}" for s in af.SCALES) + " and `dem.time_step_fraction` from "
             + ", ".join(f"{f:g}" for f in af.FRACTIONS) + ": the rung with the longest time step (the fewest "
             "steps) whose predicted input-power error is ≤ `fidelity.target_error` (default "
             f"{100 * af.DEFAULT_TARGET:g} %). Explicit `[dem]` keys fix their knob; the skin and the sound "
             "knobs are the nearest preset's. `graindamp check` prints the choice and why; manifest.json keeps "
             "it under `case.auto_fidelity`. The model (`coupling/case/auto_fidelity.py`):", "",
             "1. **Restitution against steps per contact.** The rebound error of a step-integrated Hertz impact "
             "depends only on e and t_c / dt (docs/stability.md, table A). The steps are those of a "
             "particle–particle impact at v = 2 A ω (the floor's peak speed, doubled). The model reads the worst "
             "error measured at the next coarser step count and the next lower e, and takes it 1:1 as the input-"
             "power error (an assumption, checked below).",
             "2. **The bed's contact resonance.** A column of N layers of balls of mass m on Hertz contacts at "
             "their static load: the contact under layer i carries i m g, the floor contact (particle–wall E*) "
             "N m g. Linearised, k_i = dF/dδ = (3/2) C^(2/3) F_i^(1/3) with C = (4/3) E* √R*, so softening by s "
             "multiplies every k_i by s^(2/3) and the lowest axial frequency f_bed (tridiagonal eigenproblem) by "
             "s^(1/3). N is the bed's count over a hexagonal monolayer of the floor, rounded up. A softened "
             f"rung needs f_bed ≥ R f with R = {af.RATIO:.3g}; above it the softening error is the quasi-static "
             f"one of a base-driven oscillator, A_res ((f/f_bed(s))² − (f/f_bed(1))²) with A_res = "
             f"{af.RESONANCE_AMPLITUDE:.3g}, zero at real stiffness. The drive's fundamental sets the bound; the "
             "impacts' harmonics are the restitution term's (their duration), and the calibration points carry "
             "both states' harmonic content. Wall (Janssen) support and the 3D contact geometry are not "
             "modelled: they scale f_bed by a factor that R absorbs for beds like the calibration bed.",
             "3. **The sound stage.** With acoustic on, one DEM step of contact time (dt s^(2/5)) must resolve "
             "acoustic.f_max and, with the field method, the k-Wave Courant bound of the rung's sound knobs "
             "(the nearest preset's: the target is on input power, which the sound knobs do not change).", "",
             "Cost: steps scale as 1 / dt with dt = fraction × t_R(s), t_R ∝ s^(-1/2) "
             "(dem.model.rayleigh_time). The cost column is the step count relative to standard; docs/fidelity.md "
             "measured smaller CPU ratios than the step counts give (fast against standard: 117 / 14 s = 8.4x at e "
             "and 65 / 16 s = 4.1x at b, where the steps give 25x), since per-step work grows with the "
             "softened overlaps and the per-step floor.", "",
             "## Calibration: which measured points set the constants, which check them", "",
             "The 2000-ball bed of docs/fidelity.md (2 layers of 2 mm steel in the paper's cup), contacts "
             "softened alone (dt 0.1 t_R of the softened contacts), error of the input power against real "
             "stiffness:", "",
             "| state | drive | stiffness_scale | f_bed / f | measured | model | role |", "|---|---|---:|---:|---:|---:|---|"]
    for c in (c for c in af.calibration() if c["bed"] == "calibration"):
        lines.append(f"| {c['state']} | {c['frequency']:g} Hz, Γ {c['gamma']:g} | {c['stiffness_scale']:g} | "
                     f"{c['ratio']:.3g} | {_pct(c['measured'])} | {_pct(c['predicted'])} | {c['role']} |")
    lines += ["", f"So R lies in ({af.RATIO_LOWER:.3g}, {af.RATIO:.3g}]: the b point at {af.RATIO_LOWER:.3g} f was 17 % "
              f"off, the e point at {af.RATIO:.3g} f 1.9 %; the model takes the upper end (the lowest ratio measured "
              "within 2 %). Only two points bracket it and they lie at different Γ (1.2 and 6): a bed that stays "
              "on its contacts (low Γ) may need more than R. Above R, A_res's quasi-static law is also no model "
              "of the b point (it would give about 2 % where 17 % was measured), which is why the ratio is a "
              "bound and not only an error term. R is calibrated for errors near 2 %; a larger target keeps it.",
              "", "Checks of the restitution term against the time-step rows of docs/fidelity.md (real stiffness, "
              "against 0.1 t_R; noise floor of a 10-period window 0.4 % at b, 0.58 % at e):", "",
              "| state | dt | steps per contact | model | measured |", "|---|---:|---:|---:|---:|"]
    measured_dt = {("b", 0.2): 0.00062, ("b", 0.5): 0.018, ("e", 0.2): 0.0056, ("e", 0.5): 0.00065}
    measured_fast = {"b": 0.31, "e": 0.0087}
    for state, f, gamma in (("b", 250.0, 1.2), ("e", 100.0, 6.0)):
        scene = af._calibration_scene(f, gamma)
        for fr in (0.2, 0.5):
            p = af.predict(scene, 1.0, fr)
            lines.append(f"| {state} | {fr:g} t_R | {p.steps_per_contact:.3g} | {_pct(p.error)} | "
                         f"{_pct(measured_dt[(state, fr)])} |")
    lines += ["", "At e the term is within the noise of both rows. At b it is not the cause: the 1.8 % at 0.5 t_R "
              "comes from something the restitution table does not hold (at Γ 1.2 impacts are slow and long, "
              "yet the step still matters), so for beds like b the model under-predicts the time-step error "
              "(by about 1.7 points at 0.5 t_R).", "",
              "The fast preset (stiffness 0.01 at 0.5 t_R) on the same bed, a check of both terms together:", "",
              "| state | f_bed / f | model | measured |", "|---|---:|---:|---:|"]
    for state, f, gamma in (("b", 250.0, 1.2), ("e", 100.0, 6.0)):
        p = af.predict(af._calibration_scene(f, gamma), 0.01, 0.5)
        lines.append(f"| {state} | {p.ratio:.3g} | {_pct(p.error)} | {_pct(measured_fast[state])} |")
    lines += ["", "At e the model over-predicts fast's error (the measured 0.87 % lies below the 1.9 % of softening "
              "alone at 0.1 t_R: the two errors partly cancel, within the 0.58 % noise), so auto does not pick fast "
              "on that scene but the next stiffer rung (below). At b both agree that the softened bed is refused.",
              "", "### The depth limit: the paper's bed", "",
              f"The paper's 557 g bed ({af.bed_layers(**af.PAPER_BED)} layers by the model's count) at state e's "
              "drive, softened rungs against standard (real stiffness, 0.2 t_R), on the runs of \"Checks on the "
              "paper's bed\" below (their values when the constants were set; the table below reads the result "
              "files as they are now):", "",
              "| state | drive | stiffness_scale | dt | f_bed / f | allowed by R | measured | model | role |",
              "|---|---|---:|---:|---:|---|---:|---:|---|"]
    for c in (c for c in af.calibration() if c["bed"] == "paper"):
        lines.append(f"| {c['state']} | {c['frequency']:g} Hz, Γ {c['gamma']:g} | {c['stiffness_scale']:g} | "
                     f"{c['time_step_fraction']:g} t_R | {c['ratio']:.3g} | {'yes' if c['allowed_by_ratio'] else 'no'} | "
                     f"{_pct(c['measured'])} | {_pct(c['predicted'])} | {c['role']} |")
    lines += ["", f"Stiffness 0.3 keeps the deep bed's column resonance at 8.03 f, above R, and R with A_res "
              "predicted 1.1 % there (the rung auto picked for state e before this limit); it measured about 10 %, "
              "beyond the 2 % target at the 95 % level. So neither R nor A_res carries over from the 2-layer bed "
              "to a 15-layer one: the one-column resonance leaves out what depth does to a softened bed (its "
              "compaction under the impacts, the phase of its flight and landing). With no softened rung "
              f"measured within the target on any bed deeper than {af.DEPTH_LIMIT} layers, the model offers "
              f"softening only on beds of at most {af.DEPTH_LIMIT} layers (`DEPTH_LIMIT`, the calibration bed's "
              "depth), at any target; deeper beds get real stiffness and the time step alone. Beds between 3 "
              "and 14 layers are not measured either way: the limit is conservative there.",
              "", "## What auto chooses", "",
              f"Target {100 * af.DEFAULT_TARGET:g} %. The five paper states on their own bed (557 g, 17 048 balls, "
              "15 layers by the model's count) are **predicted, not validated**: no reference run on that bed "
              "exists for any knob but the presets' and the runs under \"Checks on the paper's bed\" below, which "
              "say what has been measured; none was made for this table. The 2000-ball rows are the "
              "calibration bed at the calibration drives, but their chosen rungs were not measured there either: "
              "they are predictions too.", "",
              "| scene | drive | layers | f_bed(1) | chosen stiffness_scale | dt | f_bed / f | steps per contact | "
              "predicted error | sound knobs of | steps vs standard |",
              "|---|---|---:|---:|---:|---:|---:|---:|---:|---|---:|"]
    scenes = [(name, load_case(ROOT / "cases" / f"{name}.toml", ['case.fidelity="auto"'])) for name in STATE_CASES]
    for state, f, gamma in (("b", 250.0, 1.2), ("e", 100.0, 6.0)):
        scenes.append((f"2000 balls, state {state}", load_case(ROOT / "cases" / "quickstart.toml", [
            'case.fidelity="auto"', f"drive.frequency={f}", f"drive.gamma={gamma}"])))
    for name, case in scenes:
        rec = case.auto_fidelity
        scene = af.scene_of(case)
        lines.append(f"| {name} | {case.drive.frequency:g} Hz, Γ {case.drive.gamma:g} | "
                     f"{af.bed_layers(scene.count, scene.diameter, scene.inner_radius)} | "
                     f"{af.bed_frequency(scene, 1.0):.4g} Hz | {rec['stiffness_scale']:g} | "
                     f"{rec['time_step_fraction']:g} t_R | {rec['ratio']:.3g} | {rec['steps_per_contact']:.3g} | "
                     f"{_pct(float(rec['error']))}{'' if rec['met'] else ' (target not met)'} | {rec['preset']} | "
                     f"{rec['cost']:.2g}x |")
    big = af.scene_of(scenes[0][1])
    lines += ["", f"Why: the 557 g bed's column of {af.bed_layers(big.count, big.diameter, big.inner_radius)} layers "
              f"rings at {af.bed_frequency(big, 1.0):.4g} Hz with real contacts, the 2-layer bed's at "
              f"{af.bed_frequency(af._calibration_scene(100.0, 6.0), 1.0):.4g} Hz. The paper's bed is deeper "
              f"than the depth limit ({af.DEPTH_LIMIT} layers), so all five states keep real stiffness (state b's "
              "bed is below R f even then: a resonance of the real bed, no numerical error); the 2000-ball bed "
              "keeps softened rungs. The chosen steps are "
              + ", ".join(sorted({f"{c.auto_fidelity['time_step_fraction']:g} t_R" for _, c in scenes}))
              + f": the impacts of these drives last ≥ {min(c.auto_fidelity['steps_per_contact'] for _, c in scenes):.2g} "
              "steps there, where the restitution term stays small.", "",
              "What these predictions do not know, from the calibration above: the b-like time-step error "
              "(1.8 % measured at 0.5 t_R on the 2000-ball bed, 0.2 % predicted), and any Γ dependence of R "
              "beyond the two calibration drives (Γ 1.2 and 6). The five states' rungs differ from standard only "
              "in the step (0.5 against 0.2 t_R), whose error on the 2000-ball bed was 0.065 % at e and 1.8 % at "
              "b; on their own bed that is measured so far for none (state c's run at this rung has no standard "
              "run beside it). Validating the rows needs reference runs (dt 0.1 t_R, real stiffness) of each "
              "state on its own bed.", ""]
    lines += own_bed_checks(scenes)
    DOC.write_text("\n".join(lines) + "\n")
    print(DOC.read_text())


def own_bed_checks(scenes) -> list[str]:
    """The states run on their own bed at a cheaper rung and at a higher fidelity
    (bench/energy_distribution.py's result files, finished or still running): the measured
    input-power error of the cheaper run there, against what the model says of its rung now. A
    run's rung is the knobs it recorded (an "auto" run made before the model last changed keeps
    the knobs it was given)."""
    from coupling.case import auto_fidelity as af
    from coupling.case.presets import FIDELITY_PRESETS

    results = ROOT / "bench" / "results" / "energy_distribution"
    runs = [json.loads(p.read_text()) for p in sorted(results.glob("*.json")) + sorted(results.glob("partial/*.json"))]
    cases = dict(scenes)
    status = lambda r: ("stopped, not converged" if r.get("stopped") else "partial, not finished") if r.get("partial") else (
        "converged" if r["converged"] else "steady" if r["steady"] else "not steady")

    def rung(r):
        k = r.get("dem_knobs") or FIDELITY_PRESETS[r["fidelity"]]  # results before dem_knobs: presets only
        return float(k["stiffness_scale"]), float(k["time_step_fraction"])

    rows = []
    for state in sorted({r["state"] for r in runs}):
        mine = [r for r in runs if r["state"] == state]
        ref = next((r for hi in ("reference", "standard") for r in mine if r["fidelity"] == hi), None)
        if ref is None:
            continue
        name = next(n for n in STATE_CASES if n.startswith(f"state_{state}_"))
        chosen = cases[name].auto_fidelity
        now = (float(chosen["stiffness_scale"]), float(chosen["time_step_fraction"]))
        for low in sorted((r for r in mine if r is not ref and rung(r) != rung(ref)), key=rung):
            stiffness, step = rung(low)
            p = af.predict(af.scene_of(cases[name]), stiffness, step)
            q, hw = power_ratio(low, ref)
            why = (f"deeper than {af.DEPTH_LIMIT} layers" if af.softening_refused(af.scene_of(cases[name]))
                   else "f_bed / f below R")
            model = (f"refused ({why})" if p.why_not else f"{_pct(p.error)} predicted") + (
                ": auto's rung now" if (stiffness, step) == now else "")
            rows.append(f"| {state} | {low['fidelity']}: stiffness {stiffness:g}, {step:g} t_R, "
                        f"{low['transient_periods']} + {low['analysis_periods']} periods ({status(low)}) | "
                        f"{p.ratio:.3g} | {model} | {q - 1:+.1%} ± {hw:.1%} | {ref['fidelity']}, "
                        f"{ref['transient_periods']} + {ref['analysis_periods']} periods ({status(ref)}) |")
    if not rows:
        return []
    return ["## Checks on the paper's bed", "",
            "Cheaper rungs (the fast preset, the rungs \"auto\" picked) against a higher fidelity on a state's own "
            "557 g bed, from bench/energy_distribution.py's result files (a run still going is read from its "
            "checkpoint: its window so far): what the model says of the rung now, and the measured error of the "
            "rung's ⟨P_in⟩, with the 95 % intervals of both runs combined. A row with a run not finished is a "
            "reading so far, not a check. An \"auto\" row is the rung auto picked when the run started.", "",
            "| state | rung (its run) | f_bed / f | model on the rung | measured ⟨P_in⟩ error | against |",
            "|---|---|---:|---|---:|---|", *rows, ""]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=["data", "doc", "all"], default="all")
    args = ap.parse_args(argv)
    if args.part in ("data", "all"):
        write_data()
    if args.part in ("doc", "all"):
        write_doc()


if __name__ == "__main__":
    main()

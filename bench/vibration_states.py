"""docs/vibration_states.md: the state classifier's calibration and validation runs, labelled.

Reads the per-run result files of bench/vibration_states_study.py
(bench/results/vibration_states/<tag>.json: 2000-ball beds at points of the paper's Fig. 6
grid) and round 1's labels (round1_labels.json), labels every run with
coupling.analysis.states.classify and writes docs/vibration_states.md: which runs set the
thresholds, which checked them, the confusion tables against the paper's text, every run's
measures, and where the paper's own labels are doubtful. Runs no DEM. Usage:

    python bench/vibration_states.py
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from _provenance import stamp  # noqa: E402
from coupling.analysis import states as S  # noqa: E402

RESULTS = ROOT / "bench" / "results" / "vibration_states"
DOC = ROOT / "docs" / "vibration_states.md"
PAIRS = (("c_150_6", "c_150_6_fast"), ("e_100_6", "e_100_6_fast"), ("v_50_1.2", "w_50_1.2_stiff"),
         ("b_250_1.2", "w_250_1.2_standard"), ("w_20_1.2", "x_20_1.2_stiff"))
ORDER = ("solid-like", "micro-vibration", "intermediate", "strong", "gas-like")


def agrees(paper: str, label: str) -> bool:
    """The paper's text for a point names one state, or "strong or gas-like" for the low-f rows."""
    return label in paper.split(" or ")


def confusion(rows, title):
    texts = [t for t in ("solid-like", "micro-vibration", "intermediate", "strong", "gas-like",
                         "strong or gas-like") if any(r["paper"] == t for r in rows)]
    out = [f"**{title}** ({sum(agrees(r['paper'], r['label']) for r in rows)} of {len(rows)} agree with "
           "the paper's text; rows: the paper's text, columns: graindamp)", "",
           "| paper \\ graindamp | " + " | ".join(ORDER) + " |", "|---|" + "---:|" * len(ORDER)]
    for t in texts:
        cells = []
        for lab in ORDER:
            k = sum(1 for r in rows if r["paper"] == t and r["label"] == lab)
            cells.append(f"**{k}**" if k and agrees(t, lab) else str(k))
        out.append(f"| {t} | " + " | ".join(cells) + " |")
    return out + [""]


def main():
    runs = []
    for p in sorted(RESULTS.glob("*.json")):
        r = json.loads(p.read_text())
        if "tag" in r and r.get("metrics"):
            r["label"] = S.classify(r["metrics"])
            runs.append(r)
    r1 = json.loads((RESULTS / "round1_labels.json").read_text())
    by = lambda role: [r for r in runs if r["role"] == role]
    cal1 = by("calibration")
    val1 = by("validation")
    cal2 = cal1 + val1
    val2 = by("validation 2")
    cal3 = cal2 + val2
    val3 = by("validation 3")
    r2 = json.loads((RESULTS / "round2_labels.json").read_text())
    r1rows = lambda rows: [{"paper": r["paper"], "label": r1["labels"][r["tag"]]["label"]} for r in rows]
    r2rows = lambda rows: [{"paper": r["paper"], "label": r2["labels"][r["tag"]]["label"]}
                           for r in rows if r["tag"] in r2["labels"]]
    cpu = sum(r["cpu_s"] for r in runs)
    rng = lambda vals, fmt: f"{fmt.format(min(vals))}-{fmt.format(max(vals))}"
    small = [r for r in runs if r["particles"] == 2000]
    resting = [r["metrics"] for r in small if r["label"] == "solid-like"]
    lift_a = rng([r["metrics"]["lift_over_amplitude"] for r in small if r["gamma"] >= 2.5], "{:.2g}")
    low = min((r for r in small if r["gamma"] > 1), key=lambda r: r["metrics"]["lift_over_amplitude"])
    z_rest = rng([m["enduring_coordination"] for m in resting], "{:.2g}")
    g12 = {r["frequency"]: r["metrics"]["flight_fraction"] for r in cal2 if r["gamma"] == 1.2}
    g12_ze = rng([r["metrics"]["enduring_coordination"] for r in cal2 if r["gamma"] == 1.2], "{:.2g}")
    s_paper = rng([r["metrics"]["shaking_strength"] for r in cal1], "{:.2g}")
    L = ["# Vibration states: a classifier calibrated on some runs and checked on others", "",
         stamp("bench/vibration_states.py", exclude=("docs/vibration_states.md",)) +
         f" From the result files of `bench/vibration_states_study.py` ({len(runs)} DEM runs, "
         f"{cpu / 60:.1f} CPU-minutes in all): 2000 steel balls of 2 mm (cases/quickstart.toml's bed, "
         f"about two layers; the depth check: the paper's 17,048) in the paper's Φ72 mm cup, DEM only, fidelity \"auto\" unless the run's "
         "stiffness is given, 6 transient + 4 analysis periods. The classifier and the reason for "
         "each threshold: `coupling/analysis/states.py`; its measures: docs/physics.md §8.", "",
         "## The measures", "",
         "Each is set by the bed's ballistics or geometry, not by how long a contact lasts:", "",
         f"- `lift / A`: the centre of mass's excursion in the cup each period over the cup's "
         "amplitude. A bed riding with the cup moves in it only by its contacts' compression "
         "(≈ (f / f_bed)² A, under 0.03 A where the fidelity keeps the contact resonance "
         "f_bed ≥ 5.86 f); a bed that leaves the floor moves by about 2 A: its centre of mass "
         f"stays nearly still in the lab while the cup swings under it ({lift_a} A in the "
         f"2000-ball runs at Γ ≥ 2.5). Near Γ = 1 at low f a bouncing bed flies close to the floor "
         f"and moves less ({low['metrics']['lift_over_amplitude']:.2g} A at {low['frequency']:g} Hz, "
         f"Γ {low['gamma']:g}, airborne {low['metrics']['flight_fraction']:.2f} of the time): hence the "
         "flight fraction beside it.",
         "- `lift / d`: the same in diameters, ≈ 2 A / d = 2 S / Γ for a flying bed: it falls as "
         "1 / f² at fixed Γ. Half a diameter each period: the bed bounces as a whole.",
         "- `Z_e`: particle pairs per particle within 2 % of a diameter of touching in two "
         "consecutive frames (T / 50 apart, one period, frames.nc): contacts that last. Overlaps "
         "are under 0.01 d at every allowed stiffness; a binary collision lasts µs.",
         "- `flight`: fraction of the window in which the walls carry under 10 % of the bed's "
         "weight (centre of mass in free fall), from the record-interval mean wall force. Shown "
         "beside `inelastic` = the flight fraction of a completely inelastic ball at that Γ "
         "(`states.inelastic_bed_flight`): a two-layer bed flies far less than the rigid-body model.",
         "- `S` = (A ω)² / (g d), the Fig. 2 profile at 0.5 T (`pack`: particle-weighted packing "
         "fraction of the height bins, particles counted by their centres; `KE top`: energy per particle of the top tenth of the bed "
         "over the bed's) and the response period multiple (`×T`) are reported, not used.",
         "- Not used because they depend on the stiffness: contacts per particle at an instant "
         "(`Z`: a softer contact is caught in progress more often; see the stiffness pairs below) "
         "and T_g / (A ω)² (counts contact vibration speeds).", "",
         "The same points at two stiffnesses (`stiffness` = E_sim / E; one of each pair is fidelity "
         "\"auto\"'s choice, the other the fast preset's 0.01, 10x stiffer, or real):", "",
         "| point | stiffness | label | lift / A | lift / d | Z_e | flight | Z |", "|---|---|---|---|---|---|---|---|"]
    for pair in PAIRS:
        rs = [next((r for r in runs if r["tag"] == t), None) for t in pair]
        if None in rs:
            continue
        col = lambda key, fmt: " / ".join(fmt.format(r["metrics"][key]) for r in rs)
        L.append(f"| {rs[0]['frequency']:g} Hz, Γ {rs[0]['gamma']:g} | "
                 + " / ".join(f"{r['stiffness_scale']:g}" for r in rs) + " | "
                 + " / ".join(r["label"] for r in rs) + " | " + col("lift_over_amplitude", "{:.2f}") + " | "
                 + col("lift", "{:.3f}") + " | " + col("enduring_coordination", "{:.2f}") + " | "
                 + col("flight_fraction", "{:.3f}") + " | " + col("coordination", "{:.3f}") + " |")
    kept = [all(r["label"] == rs[0]["label"] for r in rs) for rs in
            ([next((r for r in runs if r["tag"] == t), None) for t in pair] for pair in PAIRS) if None not in rs]
    bb = [next((r for r in runs if r["tag"] == t), None) for t in ("b_250_1.2", "w_250_1.2_standard")]
    L += ["", f"{sum(kept)} of {len(kept)} pairs keep their label."
          + (f" The flight fraction is the least robust measure where S is tiny (250 Hz, Γ 1.2: "
             f"{bb[0]['metrics']['flight_fraction']:.3f} at {bb[0]['stiffness_scale']:g}, "
             f"{bb[1]['metrics']['flight_fraction']:.3f} at {bb[1]['stiffness_scale']:g}): round 1's flight "
             "split would have relabelled it intermediate, one more reason round 2 dropped it."
             if None not in bb else ""), ""]
    L += ["## Which runs set the thresholds and which checked them", "",
         "Three rounds. In each, thresholds were placed on a calibration set, fixed in the code, and "
         "then checked on runs not used to place them (validation); the next round's calibration "
         "set is all the runs before it. The classifier in the code is round 3's.", "",
         "Round 1: placed on the paper's five states a-e; checked on ten runs made before the "
         "thresholds were written down but looked at only after: "
         f"{', '.join(r['tag'] for r in val1)}. It split micro-vibration from intermediate by "
         "flight fraction (< 0.05).", ""]
    L += confusion(r1rows(cal1), "Round 1, calibration (a-e)")
    L += confusion(r1rows(val1), "Round 1, validation")
    L += ["Round 1 missed 3 of 10: at Γ 1.2 the bed's flight grows as f falls ("
          + ", ".join(f"{v:.2f} at {k:g} Hz" for k, v in sorted(g12.items(), reverse=True))
          + f") while its contacts last (Z_e {g12_ze}), and at 300 Hz, "
          "Γ 2.5 the bed never leaves the floor. Round 2 split micro-vibration from intermediate "
          "by Z_e instead; placed on round 1's fifteen runs, it was checked on "
          f"{len(val2)} runs started after its thresholds were set in the code (committed unchanged in 2cdc844): "
          f"{', '.join(r['tag'] for r in val2)}; two repeat points with contacts stiffer "
          "than fidelity \"auto\" chooses (`w_50_1.2_stiff`: 10x, `w_250_1.2_standard`: real stiffness), "
          "as c and e were repeated 3x and 10x softer in round 1.", ""]
    L += confusion(r2rows(cal2), "Round 2, calibration")
    L += confusion(r2rows(val2), "Round 2, validation")
    w20 = next((r["metrics"] for r in val2 if r["tag"] == "w_20_1.2"), None)
    if w20 is not None:
        L += [f"Round 2 read 20 Hz, Γ 1.2 solid-like: the bed flew {w20['flight_fraction']:.3f} of the time "
              f"(the inelastic ball: {S.inelastic_bed_flight(1.2):.3f}) as a block (Z_e "
              f"{w20['enduring_coordination']:.2f}) but moved in the cup by only "
              f"{w20['lift_over_amplitude']:.2f} A: near Γ = 1 a bouncing bed stays close to the floor. "
              "Round 3 also asks a solid-like bed never to leave the floor (flight < 0.02); placed "
              f"on the {len(cal3)} runs of rounds 1-2, it is checked on {len(val3)} runs started after it was "
              f"committed (e5f3342): {', '.join(r['tag'] for r in val3)}.", ""]
    L += confusion(cal3, "Round 3 (the classifier in the code), calibration")
    if val3:
        L += confusion(val3, "Round 3, validation")
    else:
        L += ["Round 3's validation runs have not been made yet.", ""]
    deep = by("depth check")
    if deep:
        L += ["Depth check (not a validation: these thresholds are a two-layer bed's): the paper's "
              "17,048-ball bed, about 17 layers, at states c and e, fidelity fast (softer than "
              "\"auto\" allows this bed; auto wants real or 0.3x stiffness, hours here): "
              + "; ".join(f"{r['tag']}: paper {r['paper']}, graindamp {r['label']} (lift / A "
                          f"{r['metrics']['lift_over_amplitude']:.2g}, lift {r['metrics']['lift']:.2g} d, "
                          f"Z_e {r['metrics']['enduring_coordination']:.2f})" for r in deep)
              + ". A deep bed keeps many more lasting contacts per particle than a two-layer one "
              "(its bulk particles have neighbours above and below), so the Z_e thresholds would have to "
              "be placed per depth, or Z_e taken over the bed's value at rest. "
              + ("Both runs leave the floor for " + rng([r["metrics"]["flight_fraction"] for r in deep], "{:.2f}")
                 + " of the time as a dense block (Z_e " + rng([r["metrics"]["enduring_coordination"] for r in deep], "{:.1f}")
                 + "): the bouncing bed of the published diagrams; their lifts differ as their S. "
                 if len(deep) > 1 else ""), ""]
    high_miss = [r for r in small if r["gamma"] >= 2.5 and r["paper"] == "intermediate"
                 and not agrees(r["paper"], r["label"])]
    b_s = next(r["metrics"]["shaking_strength"] for r in cal1 if r["tag"].startswith("b_"))
    L += ["## Every run", "",
          "| run | role | balls | f (Hz) | Γ | S | stiffness | paper's text | round 1 | round 2 | round 3 (graindamp) | lift / A | lift / d | Z_e | flight | inelastic | pack | KE top | ×T | Z | CPU (s) |",
          "|---|---|---:|---:|---:|---:|---:|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in sorted(runs, key=lambda r: (r["role"], r["gamma"], r["frequency"], r["tag"])):
        m = r["metrics"]
        lab1 = r1["labels"].get(r["tag"], {}).get("label", "—")
        lab2 = r2["labels"].get(r["tag"], {}).get("label", "—")
        mark = lambda lab: lab if lab == "—" or agrees(r["paper"], lab) else f"**{lab}**"
        L.append(f"| {r['tag']} | {r['role']} | {r['particles']} | {r['frequency']:g} | {r['gamma']:g} | {m['shaking_strength']:.3g} | "
                 f"{r['stiffness_scale']:g} | {r['paper']} | {mark(lab1)} | {mark(lab2)} | {mark(r['label'])} | "
                 f"{m['lift_over_amplitude']:.3g} | {m['lift']:.3g} | {m['enduring_coordination']:.2f} | "
                 f"{m['flight_fraction']:.3f} | {S.inelastic_bed_flight(r['gamma']):.2f} | "
                 f"{m['packing_half_period']:.3f} | {m['ke_top_ratio']:.2f} | {m['period_multiple']} | "
                 f"{m['coordination']:.2f} | {r['cpu_s']:.0f} |")
    L += ["", "Bold: a label the paper's text for that point contradicts. The paper's text per point: "
          "its states a-e by name; Γ 0.8 \"solid-like\" at every f; Γ 1.2 \"generally in the "
          "micro-vibration state\"; Γ 2.5 and 6 \"at a lower frequency ... strong vibrational state "
          "or a gas-like state, the frequency increases, and the intermediate vibrational state "
          "gradually appears\", read here as strong or gas-like at 20-50 Hz and intermediate from "
          "150 Hz (100 Hz, between, is left out except the paper's own state e).", "",
          "## Where the paper's labels are doubtful", "",
          "- The published phase diagrams of vertically shaken beds (Eshuis et al., Phys. Rev. Lett. "
          "95, 258001, 2005; Eshuis et al., Phys. Fluids 19, 123301, 2007) order the states in the "
          "(Γ, S) plane, not by Γ alone: above Γ = 1 a bed first moves as a *bouncing bed*, a "
          "dense block that leaves and hits the floor once per period (period-doubled at higher Γ), "
          "and the fluidised states (Leidenfrost, convection, granular gas) appear only at larger "
          f"S, the more so the more layers the bed has. The paper's states a-e sit at S = {s_paper} "
          "(the S column): a particle leaving the floor at the cup's peak speed rises S d / 2, "
          "under a diameter at every one of them. For the paper's 17-layer bed, its \"strong\" "
          "state d (S 1.24) is a bouncing bed, and its \"gas-like\" e (Γ 6, S 0.45) and "
          "\"intermediate\" c (Γ 6, S 0.20) lie, by those diagrams, in the bouncing-bed region too: "
          "their difference is one of S at equal Γ, which the paper's Γ-wise text does not name.",
          "- \"Intermediate as f rises\" at Γ 2.5 and 6: graindamp disagrees at "
          + (", ".join(f"{r['frequency']:g} Hz, Γ {r['gamma']:g} (S {r['metrics']['shaking_strength']:.2g}, "
                       f"flight {r['metrics']['flight_fraction']:.3f}, Z_e {r['metrics']['enduring_coordination']:.2f})"
                       for r in high_miss) or "no point")
          + ": the two-layer bed barely leaves the floor and keeps its contacts, as in state b "
          f"(S {b_s:.2g}), and graindamp calls it micro-vibration. At fixed Γ the high-f end of the "
          "rows has the smallest S of the grid; where a row turns from micro-vibration to "
          "intermediate is a matter of S, and the paper's text does not say where.",
          "- The paper's \"solid-like at every f for Γ 0.8\" agrees with physics for a rigid bed "
          "(Γ < 1: it cannot leave the floor); a real bed has its own contact resonance, and "
          "the fast preset's softened contacts bring it near the drive: docs/fig6.md's fast map "
          "calls Γ 0.8 micro-vibration from 100 Hz with the previous classifier.", "",
          "## What this does not show", "",
          "- The runs are two-layer beds of 2000 balls; the paper's bed has about 17 layers. Z_e's "
          f"scale ({z_rest} lasting pairs per particle in the solid-like runs here) depends on the depth, so the "
          "Z_e thresholds are this bed's. The 17-layer runs in bench/results/energy_distribution/ "
          "do not hold frames or the new measures (their folders are gone), so they could not "
          "check them.",
          "- Windows are 4 periods after 6 transient periods: enough for the measures (each period "
          "gives one excursion and 50 frames give 49 frame pairs), not for the power's "
          "confidence interval.", ""]
    DOC.write_text("\n".join(L))
    print(f"wrote {DOC}")


if __name__ == "__main__":
    main()

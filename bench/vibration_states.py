"""docs/vibration_states.md: the state classifier's calibration and validation runs, labelled.

Reads the per-run result files of bench/vibration_states_study.py
(bench/results/vibration_states/<tag>.json: 2000-ball beds at points of the paper's Fig. 6
grid, and the paper's 17,048-ball bed) and the labels of the earlier rounds' classifiers
(round1_labels.json, round2_labels.json, round3_labels.json), labels every run with
coupling.analysis.states.classify and writes docs/vibration_states.md: which runs set the
thresholds, which checked them, the confusion tables against the paper's text, every run's
measures, and where the paper's own labels are doubtful. Runs no DEM: the page is built from
the committed result files only. Usage:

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


UNMEASURED = "not measured"


def label_of(m: dict) -> str:
    """classify's label, or UNMEASURED where it would read the depth-free ratio and the run's
    result file cannot give it (a deep bed whose frames are gone: its top layers were not counted)."""
    label = S.classify(m)
    if label == "intermediate" and not math.isfinite(m.get("enduring_ratio", math.nan)):
        return UNMEASURED
    return label


def num(v, fmt="{:.2f}") -> str:
    return fmt.format(v) if math.isfinite(v) else "—"


def whole_ratio(r) -> float:
    """Z_e over the whole bed's count at rest: the ratio without the top-layer restriction."""
    rest = r.get("rest", {})
    return r["metrics"]["enduring_coordination"] / rest["whole"] if rest.get("whole") else math.nan


def main():
    runs = []
    for p in sorted(RESULTS.glob("*.json")):
        r = json.loads(p.read_text())
        if "tag" in r and r.get("metrics"):
            r["label"] = label_of(r["metrics"])
            runs.append(r)
    old = {k: json.loads((RESULTS / f"round{k}_labels.json").read_text()) for k in (1, 2, 3)}
    by = lambda role: [r for r in runs if r["role"] == role]
    cal1 = by("calibration")
    val1 = by("validation")
    cal2 = cal1 + val1
    val2 = by("validation 2")
    cal3 = cal2 + val2
    val3 = by("validation 3")
    val4 = by("validation 4")
    deep_old = by("depth check")
    rows_of = lambda k, rows: [{"paper": r["paper"], "label": old[k]["labels"][r["tag"]]["label"]}
                               for r in rows if r["tag"] in old[k]["labels"]]
    small = [r for r in runs if r["particles"] == 2000]
    deep = [r for r in runs if r["particles"] > 2000]
    cpu_small = sum(r["cpu_s"] for r in small)
    cpu_deep = sum(r["cpu_s"] for r in deep_old)
    rng = lambda vals, fmt: f"{fmt.format(min(vals))}-{fmt.format(max(vals))}"
    resting = [r for r in small if r["label"] == "solid-like"]
    lift_a = rng([r["metrics"]["lift_over_amplitude"] for r in small if r["gamma"] >= 2.5], "{:.2g}")
    low = min((r for r in small if r["gamma"] > 1), key=lambda r: r["metrics"]["lift_over_amplitude"])
    z_rest = rng([r["rest"]["whole"] for r in small], "{:.2f}")
    z_rest_deep = rng([r["rest"]["whole"] for r in deep], "{:.2f}")
    top_rest_deep = rng([r["rest"]["top"] for r in deep], "{:.2f}")
    ratio_rest = rng([r["metrics"]["enduring_ratio"] for r in resting], "{:.2f}")
    g12 = {r["frequency"]: r["metrics"]["flight_fraction"] for r in cal2 if r["gamma"] == 1.2}
    g12_ze = rng([r["metrics"]["enduring_coordination"] for r in cal2 if r["gamma"] == 1.2], "{:.2g}")
    s_paper = rng([r["metrics"]["shaking_strength"] for r in cal1], "{:.2g}")
    n_top = deep[0]["rest"]["top_particles"] if deep else 0
    L = ["# Vibration states: a classifier calibrated on some runs and checked on others", "",
         stamp("bench/vibration_states.py", exclude=("docs/vibration_states.md",)) +
         f" From the result files of `bench/vibration_states_study.py`: {len(small)} DEM runs of 2000 steel "
         f"balls of 2 mm ({cpu_small / 60:.1f} CPU-minutes in all; cases/quickstart.toml's bed, about two "
         "layers) in the paper's Φ72 mm cup, DEM only, fidelity \"auto\" unless the run's stiffness is "
         f"given, 6 transient + 4 analysis periods; and {len(deep)} runs of the paper's 17,048-ball bed "
         f"(about 17 layers): {len(deep_old)} of the study's own ({cpu_deep / 60:.1f} CPU-minutes, DEM only, "
         f"6 + 4 periods), and {len(val4)} finished runs of `bench/energy_distribution.py` (all three "
         "physics, windows until steady) measured from their folders (`--ingest`, nothing rerun). "
         "The classifier and the reason for each threshold: `coupling/analysis/states.py`; its "
         "measures: docs/physics.md §8.", "",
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
         "are under 0.01 d at every allowed stiffness; a binary collision lasts µs. It grows with "
         f"the depth: {z_rest} pairs per particle in the two-layer beds at rest, {z_rest_deep} in the "
         "17-layer ones (their bulk particles have neighbours above and below).",
         "- `ratio` (`enduring_ratio`, used since round 4): the lasting pairs of the particles in the "
         f"bed's top two layers (the {n_top} highest of the 17,048; as many as two hexagonal monolayers "
         "on the floor hold, so every ball of a 2000-ball bed), over the same count in the bed the "
         "run started from (`rest`: the settled bed, from the bed cache; "
         f"{top_rest_deep} in the 17-layer beds' top layers). A bed at rest reads 1 at any depth "
         f"({ratio_rest} in the solid-like two-layer runs: a shaken bed compacts a little). For "
         "the two-layer runs it is their Z_e over their bed's count at rest; tests/coupling/"
         "test_states.py checks on square stacks of 2 and 6 layers that it reads the same state "
         "alike where Z_e and the whole bed's ratio do not.",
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
         "| point | stiffness | label | lift / A | lift / d | Z_e | ratio | flight | Z |",
         "|---|---|---|---|---|---|---|---|---|"]
    for pair in PAIRS:
        rs = [next((r for r in runs if r["tag"] == t), None) for t in pair]
        if None in rs:
            continue
        col = lambda key, fmt: " / ".join(fmt.format(r["metrics"][key]) for r in rs)
        L.append(f"| {rs[0]['frequency']:g} Hz, Γ {rs[0]['gamma']:g} | "
                 + " / ".join(f"{r['stiffness_scale']:g}" for r in rs) + " | "
                 + " / ".join(r["label"] for r in rs) + " | " + col("lift_over_amplitude", "{:.2f}") + " | "
                 + col("lift", "{:.3f}") + " | " + col("enduring_coordination", "{:.2f}") + " | "
                 + col("enduring_ratio", "{:.2f}") + " | "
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
         "Four rounds. In each, thresholds were placed on a calibration set, fixed in the code, and "
         "then checked on runs not used to place them (validation). Rounds 2 and 3 took all the runs "
         "before them as their calibration set; round 4 took round 3's. The classifier in the code "
         "is round 4's.", "",
         "Round 1: placed on the paper's five states a-e; checked on ten runs made before the "
         "thresholds were written down but looked at only after: "
         f"{', '.join(r['tag'] for r in val1)}. It split micro-vibration from intermediate by "
         "flight fraction (< 0.05).", ""]
    L += confusion(rows_of(1, cal1), "Round 1, calibration (a-e)")
    L += confusion(rows_of(1, val1), "Round 1, validation")
    L += ["Round 1 missed 3 of 10: at Γ 1.2 the bed's flight grows as f falls ("
          + ", ".join(f"{v:.2f} at {k:g} Hz" for k, v in sorted(g12.items(), reverse=True))
          + f") while its contacts last (Z_e {g12_ze}), and at 300 Hz, "
          "Γ 2.5 the bed never leaves the floor. Round 2 split micro-vibration from intermediate "
          "by Z_e instead; placed on round 1's fifteen runs, it was checked on "
          f"{len(val2)} runs started after its thresholds were set in the code (committed unchanged in 2cdc844): "
          f"{', '.join(r['tag'] for r in val2)}; two repeat points with contacts stiffer "
          "than fidelity \"auto\" chooses (`w_50_1.2_stiff`: 10x, `w_250_1.2_standard`: real stiffness), "
          "as c and e were repeated 3x and 10x softer in round 1.", ""]
    L += confusion(rows_of(2, cal2), "Round 2, calibration")
    L += confusion(rows_of(2, val2), "Round 2, validation")
    w20 = next((r["metrics"] for r in val2 if r["tag"] == "w_20_1.2"), None)
    if w20 is not None:
        L += [f"Round 2 read 20 Hz, Γ 1.2 solid-like: the bed flew {w20['flight_fraction']:.3f} of the time "
              f"(the inelastic ball: {S.inelastic_bed_flight(1.2):.3f}) as a block (Z_e "
              f"{w20['enduring_coordination']:.2f}) but moved in the cup by only "
              f"{w20['lift_over_amplitude']:.2f} A: near Γ = 1 a bouncing bed stays close to the floor. "
              "Round 3 also asks a solid-like bed never to leave the floor (flight < 0.02); placed "
              f"on the {len(cal3)} runs of rounds 1-2, it was checked on {len(val3)} runs started after it was "
              f"committed (e5f3342): {', '.join(r['tag'] for r in val3)}.", ""]
    L += confusion(rows_of(3, cal3), "Round 3, calibration")
    L += confusion(rows_of(3, val3), "Round 3, validation")
    L += ["Round 3 called the paper's 17-layer bed micro-vibration at states c and e (fast preset: "
          + "; ".join(f"{r['tag']}: Z_e {r['metrics']['enduring_coordination']:.2f}" for r in deep_old)
          + "): its Z_e thresholds were a two-layer bed's, and a deep bed's bulk keeps its contacts "
          "whatever its top does. Round 4 keeps rounds 3's measures and order but splits micro-vibration, "
          "intermediate and gas-like by the depth-free `ratio`; its thresholds were placed on the same "
          f"{len(cal3)} runs as round 3's (their result files hold Z_e; each one's count at rest was "
          "computed from its case's cached settled bed, none settled anew), in the gaps between the "
          "paper's texts: micro-vibration from "
          f"{S.MICRO_RATIO:g} and gas-like under {S.GAS_RATIO:g} (see `states.py`). It is checked on "
          f"round 3's {len(val3)} check runs (measured before round 4, and their ratios were in view when its "
          "thresholds were placed, but not used to place them: each threshold sits midway in a gap of the "
          f"{len(cal3)}) and on "
          f"{len(val4)} runs at the paper's depth that no threshold was placed on: "
          + ", ".join(f"{r['tag']} ({r['fidelity']} fidelity, {r['transient_periods']} + "
                      f"{r['analysis_periods']} periods{', steady' if r.get('steady') else ''})" for r in val4)
          + ".", ""]
    L += confusion(cal3, "Round 4 (the classifier in the code), calibration")
    L += confusion(val3 + val4, "Round 4, validation (round 3's check runs and the 17-layer runs)")
    L += confusion(val4, "Round 4, validation at the paper's depth (17,048 balls)")
    L += confusion(small, "Round 4 over the Fig. 6 grid (every 2000-ball run, calibration and validation)")
    L += ["Agreement with the paper's text by row of the grid (2000-ball runs; round 3 beside it): "
          + "; ".join(f"Γ {g:g}: {sum(agrees(r['paper'], r['label']) for r in small if r['gamma'] == g)} of "
                      f"{sum(1 for r in small if r['gamma'] == g)} "
                      f"({sum(agrees(r['paper'], old[3]['labels'][r['tag']]['label']) for r in small if r['gamma'] == g)})"
                      for g in sorted({r['gamma'] for r in small})) + ".", ""]
    L += ["## Depth check at 17 layers", "",
          f"The paper's bed, 17,048 balls, about 17 layers. `ratio (whole)`: Z_e over the whole bed's "
          "count at rest, beside the classifier's top-layer ratio. `not measured`: the study's fast runs "
          "of c and e hold only the whole bed's Z_e (their folders are gone), so their top layers "
          "cannot be counted and round 4 cannot label them.", "",
          "| run | fidelity | periods | paper | round 3 | round 4 | lift / A | lift / d | flight | Z_e | rest (whole) | ratio (whole) | top Z_e | rest (top) | ratio | KE top | ×T |",
          "|---|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in deep_old + val4:
        m = r["metrics"]
        mark = lambda lab: lab if lab == UNMEASURED or agrees(r["paper"], lab) else f"**{lab}**"
        L.append(f"| {r['tag']} | {r['fidelity']} ({r['stiffness_scale']:g}) | {r['transient_periods']} + "
                 f"{r['analysis_periods']} | {r['paper']} | {mark(old[3]['labels'][r['tag']]['label'])} | "
                 f"{mark(r['label'])} | {m['lift_over_amplitude']:.2f} | {m['lift']:.3f} | {m['flight_fraction']:.3f} | "
                 f"{m['enduring_coordination']:.2f} | {r['rest']['whole']:.2f} | {whole_ratio(r):.2f} | "
                 f"{num(m['top_enduring_coordination'])} | {r['rest']['top']:.2f} | {num(m['enduring_ratio'])} | "
                 f"{m['ke_top_ratio']:.2f} | {m['period_multiple']} |")
    e_std = next((r for r in val4 if r["tag"].startswith("e17k")), None)
    e2 = next((r for r in small if r["tag"] == "e_100_6"), None)
    L += [""]
    if e_std is not None and e2 is not None:
        em = e_std["metrics"]
        L += [f"What it shows. At state e's drive (100 Hz, Γ 6, S {em['shaking_strength']:.2f}) the top two "
              f"layers of the 17-layer bed keep {em['enduring_ratio']:.2f} of their contacts at rest, the "
              f"two-layer bed {e2['metrics']['enduring_ratio']:.2f}: the deep bed is not fluidised at its top "
              f"either, it leaves the floor for {em['flight_fraction']:.2f} of the window as a dense block "
              f"(lift {em['lift_over_amplitude']:.1f} A, period multiple {em['period_multiple']}), and "
              f"round 4 calls it {e_std['label']}, as round 3 did; the paper says gas-like. Only its top "
              f"tenth is livelier than the bed (KE top {em['ke_top_ratio']:.1f} × the bed's mean, "
              f"against {e2['metrics']['ke_top_ratio']:.2f} in the two-layer bed): the paper read its "
              "states from the upper layer's kinetic energy and the video. The depth-free ratio "
              "removes the bulk's contacts from the count, and the deep bed still reads denser at "
              "its top than any two-layer bed the paper's text calls intermediate or gas-like; the "
              "disagreement is in the physics of a 17-layer bed at S < 1 (a bouncing bed, below), "
              "not in the bed's depth alone."
              + (" Counted over fewer or more top layers, state e's ratio reads "
                 + ", ".join(f"{v['ratio']:.2f} over the top {k} layer{'s' if k != '1' else ''} ({v['top_particles']} balls)"
                             for k, v in e_std["ratio_by_top_layers"].items())
                 + f": never under the gas-like threshold {S.GAS_RATIO:g}, and at one layer just under the "
                   f"micro-vibration one ({S.MICRO_RATIO:g}); the thresholds hold for two layers, the depth "
                   "of the beds they were placed on, whose frames are gone, so they cannot be recounted "
                   "over one." if "ratio_by_top_layers" in e_std else ""), ""]
    d17 = next((r for r in val4 if r["tag"].startswith("d17k")), None)
    if d17 is not None:
        L += [f"At state d's drive the 17-layer bed rises {d17['metrics']['lift']:.2f} d in the cup each "
              f"period: strong by its lift, as the paper says (its top layers keep "
              f"{d17['metrics']['enduring_ratio']:.2f} of their contacts, which would read gas-like).", ""]
    if not any(r["tag"].startswith("c17k") for r in val4):
        L += ["State c at the paper's depth has no run with frames and a known bed at rest yet "
              "(a fidelity \"auto\" run was under way in another session when this page was made).", ""]
    high_miss = [r for r in small if r["gamma"] >= 2.5 and r["paper"] == "intermediate"
                 and not agrees(r["paper"], r["label"])]
    b_s = next(r["metrics"]["shaking_strength"] for r in cal1 if r["tag"].startswith("b_"))
    split = [r for r in cal3 if S.classify(r["metrics"]) in ("micro-vibration", "intermediate", "gas-like")]
    inter = [r["metrics"]["enduring_ratio"] for r in split if r["paper"] == "intermediate"]
    gap_lo = max(v for v in inter if v < S.MICRO_RATIO)
    gap_hi = min(r["metrics"]["enduring_ratio"] for r in split if r["paper"] == "micro-vibration")
    near = [r for r in val3 + val4 if abs(r["metrics"].get("enduring_ratio", math.nan) - S.MICRO_RATIO) < gap_hi - gap_lo]
    L += ["## Every run", "",
          "| run | role | balls | f (Hz) | Γ | S | stiffness | paper's text | round 1 | round 2 | round 3 | round 4 (graindamp) | lift / A | lift / d | Z_e | ratio | flight | inelastic | pack | KE top | ×T | Z | CPU (s) |",
          "|---|---|---:|---:|---:|---:|---:|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in sorted(runs, key=lambda r: (r["role"], r["gamma"], r["frequency"], r["tag"])):
        m = r["metrics"]
        labs = [old[k]["labels"].get(r["tag"], {}).get("label", "—") for k in (1, 2, 3)]
        mark = lambda lab: lab if lab in ("—", UNMEASURED) or agrees(r["paper"], lab) else f"**{lab}**"
        L.append(f"| {r['tag']} | {r['role']} | {r['particles']} | {r['frequency']:g} | {r['gamma']:g} | {m['shaking_strength']:.3g} | "
                 f"{r['stiffness_scale']:g} | {r['paper']} | " + " | ".join(mark(x) for x in labs) + f" | {mark(r['label'])} | "
                 f"{m['lift_over_amplitude']:.3g} | {m['lift']:.3g} | {m['enduring_coordination']:.2f} | "
                 f"{num(m['enduring_ratio'])} | "
                 f"{m['flight_fraction']:.3f} | {S.inelastic_bed_flight(r['gamma']):.2f} | "
                 f"{m['packing_half_period']:.3f} | {m['ke_top_ratio']:.2f} | {m['period_multiple']} | "
                 f"{m['coordination']:.2f} | {r['cpu_s']:.0f} |")
    L += ["", "Bold: a label the paper's text for that point contradicts. The paper's text per point: "
          "its states a-e by name; Γ 0.8 \"solid-like\" at every f; Γ 1.2 \"generally in the "
          "micro-vibration state\"; Γ 2.5 and 6 \"at a lower frequency ... strong vibrational state "
          "or a gas-like state, the frequency increases, and the intermediate vibrational state "
          "gradually appears\", read here as strong or gas-like at 20-50 Hz and intermediate from "
          "150 Hz (100 Hz, between, is left out except the paper's own state e). A ratio of —: "
          "the top layers of a deep bed whose frames are gone.", "",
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
          "their difference is one of S at equal Γ, which the paper's Γ-wise text does not name. "
          "The 17-layer runs above are such beds: dense at the top as in the bulk, airborne half the "
          "period, state e's period-doubled.",
          "- \"Intermediate as f rises\" at Γ 2.5 and 6: graindamp disagrees at "
          + (", ".join(f"{r['frequency']:g} Hz, Γ {r['gamma']:g} (S {r['metrics']['shaking_strength']:.2g}, "
                       f"flight {r['metrics']['flight_fraction']:.3f}, ratio {r['metrics']['enduring_ratio']:.2f})"
                       for r in high_miss) or "no point")
          + ": the two-layer bed barely leaves the floor and keeps its contacts, as in state b "
          f"(S {b_s:.2g}), and graindamp calls it micro-vibration. At fixed Γ the high-f end of the "
          "rows has the smallest S of the grid; where a row turns from micro-vibration to "
          "intermediate is a matter of S, and the paper's text does not say where.",
          "- The paper's \"solid-like at every f for Γ 0.8\" agrees with physics for a rigid bed "
          "(Γ < 1: it cannot leave the floor); a real bed has its own contact resonance, and "
          "the fast preset's softened contacts bring it near the drive: docs/fig6.md's fast map "
          "calls Γ 0.8 micro-vibration from 100 Hz with an earlier classifier.", "",
          "## What this does not show", "",
          "- The thresholds were placed on two-layer beds, and the gaps they sit in are narrow: "
          f"round 4's micro-vibration threshold {S.MICRO_RATIO:g} lies between {gap_lo:.3f}, the largest ratio "
          f"the paper's text calls intermediate (leaving out {', '.join(r['tag'] for r in split if r['paper'] == 'intermediate' and r['metrics']['enduring_ratio'] >= S.MICRO_RATIO)}), "
          f"and {gap_hi:.3f}, the smallest it calls micro-vibration"
          + (", and " + ", ".join(f"{r['tag']} ({r['metrics']['enduring_ratio']:.3f}, paper {r['paper']})" for r in near)
             + " of the check runs lie" + " within that gap's width of it" if near else "") + ".",
          "- At the paper's depth the check is two or three points, one at standard fidelity; the "
          "study's own 17-layer runs of c and e cannot be relabelled (no frames left). Round 4 "
          "does not make the classifier agree with the paper at state e.",
          "- The count at rest is that of the bed the run started from, as settled (not compacted), "
          "and it depends on how that bed was settled: the two-layer beds settled at the five stiffnesses "
          f"read {z_rest}, but the 17-layer bed's top layers read {top_rest_deep} settled at real "
          "stiffness and at the fast preset's 0.01 (a likely cause, not checked: the settle's soft phase "
          "is 100x softer than the run, so a softer run's settle squeezes a deep bed harder). Each run is taken over its own bed, "
          "so the ratio compares like with like; a shaken bed compacts, so a solid-like bed reads a "
          "little over 1.",
          "- Windows of the 2000-ball runs are 4 periods after 6 transient periods: enough for the "
          "measures (each period gives one excursion and 50 frames give 49 frame pairs), not for the "
          "power's confidence interval.", ""]
    DOC.write_text("\n".join(L))
    print(f"wrote {DOC}")


if __name__ == "__main__":
    main()

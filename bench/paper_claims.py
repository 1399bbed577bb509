"""The source paper's claims, one by one, against graindamp's measured numbers: docs/paper_claims.md.

    python bench/paper_claims.py

Runs nothing. It reads the committed result files of the studies that measure each claim:
bench/results/energy_distribution/ (the paper's five states on their own 17,048-ball bed,
bench/energy_distribution.py), bench/results/vibration_states/ (the state classifier's
calibration and check runs, bench/vibration_states_study.py), and bench/results/sound_paths/
(sound generated inside the cup against sound radiated, bench/sound_paths.py), and
bench/results/fig7/ (the Fig. 7 size sweep, bench/fig7_sweep.py). Each claim gets the paper's
statement, graindamp's number with its 95 % interval and the run that gave it, and a verdict:
agrees; disagrees because of a definition; disagrees because of a documented error in the
paper; unexplained; or not measured, with what it would take. A claim is judged only on
steady windows: a window that is not steady has no distribution (docs/energy_distribution.md).
Rerun it after any of those studies adds a result file.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._provenance import stamp  # noqa: E402
from bench._results import power_ratio  # noqa: E402

RESULTS = ROOT / "bench" / "results"
DOC = ROOT / "docs" / "paper_claims.md"
RANK = {"fast": 0, "standard": 1, "reference": 2, "auto": 1}
PAPER_STATE = {"a": "solid-like", "b": "micro-vibration", "c": "intermediate", "d": "strong", "e": "gas-like"}


def state_runs() -> dict:
    """The best run of each state: steady windows first, then the highest fidelity, then the
    longest analysis window."""
    best = {}
    for p in sorted((RESULTS / "energy_distribution").glob("*.json")):
        r = json.loads(p.read_text())
        r["file"] = p.relative_to(ROOT).as_posix()
        score = (r["steady"], r["converged"], RANK.get(r["fidelity"], 0), r["analysis_periods"])
        if r["state"] not in best or score > best[r["state"]][0]:
            best[r["state"]] = (score, r)
    return {k: v[1] for k, v in sorted(best.items())}


def fidelity_caveat(runs: dict) -> list[str]:
    """What the unfinished higher-fidelity runs (bench/results/energy_distribution/partial/) say
    of the rows used: their input power against the used run's, the one check there is so far."""
    out = []
    for p in sorted((RESULTS / "energy_distribution" / "partial").glob("*.json")):
        q = json.loads(p.read_text())
        r = runs.get(q["state"])
        if r is None or RANK.get(q["fidelity"], 0) <= RANK.get(r["fidelity"], 0) or not q["input_power"]:
            continue
        ratio, hw = power_ratio(r, q)
        out.append(f"- check of state {q['state']}'s row, unfinished: at {q['fidelity']} fidelity, "
                   f"{q['transient_periods']} + {q['analysis_periods']} periods so far (`{p.relative_to(ROOT).as_posix()}`), "
                   f"⟨P_in⟩ = {q['input_power']:.4g} ± {q['input_power_half_width']:.2g} W: the {r['fidelity']} row's "
                   f"input power is {ratio:.3g} ± {hw:.2g} times it. Where a verdict rests on powers or "
                   f"on sound over input work at {r['fidelity']} fidelity, read it with that error; shares, sound "
                   "and heat at the higher fidelity are not known until the run ends.")
    return out


def steady(runs: dict) -> dict:
    return {k: r for k, r in runs.items() if r["steady"]}


def sound_paths(runs: dict | None = None) -> list[dict]:
    """bench/sound_paths.py's records, then the generated split of each state run that carries
    one (runs made after the generated/radiated ledger), in the same shape."""
    out = [json.loads(p.read_text()) for p in sorted((RESULTS / "sound_paths").glob("*.json"))]
    for k, r in (runs or {}).items():
        g = r.get("generated")
        if g:
            out.append({"scene": f"state {k} ({drive(r)}, 17,048 balls), {r['fidelity']}, "
                                 f"{r['transient_periods']} + {r['analysis_periods']} periods",
                        "steady": r["steady"], "state_bed": True,
                        "generated_above_20k_fraction": g["above_20k_fraction"],
                        "balls_generated_above_20k_fraction": g["balls_above_20k_fraction"],
                        "generated_audible_share": g["audible_share"]})
    return out


def drive(r) -> str:
    return f"{r['drive'][0]:g} Hz, Γ {r['drive'][1]:g}"


def ref(r) -> str:
    return f"state {r['state']} ({drive(r)}), {r['fidelity']}, {r['transient_periods']} + {r['analysis_periods']} periods, `{r['file']}`"


def share(r, form) -> str:
    v, h = r["share"][form], r["share_half_width"][form]
    return f"{100 * v:.3g} ± {100 * h:.2g} %"


def radiated(r) -> float:
    return r["sound_audible"] + r["sound_20_50k"] + r["sound_above_50k"]


def audible_fraction(r) -> float:
    """Radiated audible sound power over the input power: the acoustic share's audible part."""
    total = radiated(r)
    return r["share"]["acoustic"] * r["sound_audible"] / total if total > 0 else float("nan")


WALL = ("The intervals are statistical only; the wall model is the larger uncertainty: on one 2000-ball bed "
        "the clamped modal wall radiates 17 dB less audible sound than the default plate model "
        "(docs/modal_wall.md)")


def span(lo, hi, fmt=".2g") -> str:
    a, b = format(lo, fmt), format(hi, fmt)
    return a if a == b else f"{a}–{b}"


# ---- the claims -------------------------------------------------------------------------------

def claim_audible(runs, paths=()):
    st = steady(runs)
    if not st:
        return "not measured", "no state has a steady window yet", "—"
    share_in = {k: audible_fraction(r) for k, r in st.items()}
    over_q = {k: share_in[k] / r["paper_input_over_work"] for k, r in st.items()}
    text = ("radiated between 20 Hz and 20 kHz, over the input work: "
            + "; ".join(f"{k}: {100 * v:.2g} %" for k, v in share_in.items())
            + ". Over the paper's eq. 38 Q instead: " + "; ".join(f"{k}: {100 * v:.2g} %" for k, v in over_q.items())
            + " (the acoustic share's relative 95 % half-width: "
            + ", ".join(f"{k} {100 * r['share_half_width']['acoustic'] / r['share']['acoustic']:.1g} %" for k, r in st.items())
            + ")")
    for p in paths:
        if "generated_audible_share" in p:
            text += (f". Generated (by the walls and balls, before the wall's transmission) on {p['scene']}"
                     f"{'' if p['steady'] else ' (window not steady)'}: {100 * p['generated_audible_share']:.2g} %")
    near = lambda v: 1 / 3 <= v / 1e-3 <= 3
    if all(near(v) for v in share_in.values()):
        return text, "agrees", "within a factor 3 of 0.1 % of the input work in every steady state"
    lo, hi = min(share_in.values()), max(share_in.values())
    why = (f"as a share of the work the shaker does, graindamp's audible sound is {span(1e-3 / hi, 1e-3 / lo, '.1f')}× "
           "below 0.1 %. The paper divides by its eq. 38 Q, the bed's mean kinetic energy per period "
           f"({span(*(f(r['paper_input_over_work'] for r in st.values()) for f in (min, max)))} of the input work "
           "here, docs/physics.md §7)")
    if all(near(v) for v in over_q.values()):
        return text, "disagrees because of a definition", why + ", and with that divisor graindamp is within a factor 3 of 0.1 %. " + WALL
    return text, "unexplained", why + "; even with that divisor graindamp is not within a factor 3 of 0.1 %. " + WALL


def claim_ultrasound(runs, paths):
    st = steady(runs)
    if not st:
        return "not measured", "no state has a steady window yet", "—"
    rad = "; ".join(f"{k}: {100 * (r['sound_20_50k'] + r['sound_above_50k']) / radiated(r):.2g} %"
                    for k, r in st.items() if radiated(r) > 0)
    text = f"share of the radiated sound above 20 kHz: {rad}"
    gen = [p for p in paths if "generated_above_20k_fraction" in p]
    if not gen:
        return (text, "disagrees for the sound that reaches the room; not measured for the sound made inside",
                "outside the cup the audible band dominates; graindamp has no record yet of the sound generated "
                "inside the cup per band (bench/sound_paths.py)")
    g = "; ".join(f"{p['scene']}{'' if p['steady'] else ' (window not steady)'}: "
                  f"{100 * p['generated_above_20k_fraction']:.2g} % of all generated sound, "
                  f"{100 * p['balls_generated_above_20k_fraction']:.3g} % of the balls' own sound" for p in gen)
    total = max(p["generated_above_20k_fraction"] for p in gen)
    balls = min(p["balls_generated_above_20k_fraction"] for p in gen)
    text += f". Generated inside and on the cup, above 20 kHz: {g}"
    if total > 0.5:
        return text, "agrees for the sound generated", "the ultrasound is made inside the cup and held back by the wall (docs/sound_paths.md)"
    if balls > 0.5:
        return (text, "disagrees, explained in part",
                "the balls' impacts do make mostly ultrasound, as the paper says, and the closed cup lets "
                "almost none of it out; but the walls, struck by the balls, generate far more audible sound "
                "than the balls make in all bands (docs/sound_paths.md), so neither generated nor radiated sound "
                "is mostly ultrasound. The paper's statement holds for the ball–ball sound alone. "
                + ("Measured on the states' own 17,048-ball beds as well as a short 2000-ball window"
                   if any(p.get("state_bed") for p in gen) else
                   "Measured on one short 2000-ball window; the 17k states' own records do not yet carry the "
                   "generated split"))
    return text, "disagrees, unexplained", "even the balls' own sound is mostly audible"


def claim_collision_gamma(runs):
    st = steady(runs)
    if len(st) < 2:
        return "not measured", "fewer than two states have steady windows", "—"
    rows = sorted(st.values(), key=lambda r: (r["drive"][1], r["drive"][0]))
    text = "; ".join(f"Γ {r['drive'][1]:g} ({r['drive'][0]:g} Hz): collision {share(r, 'collision')}" for r in rows)
    low = [r for r in runs.values() if r["drive"][1] < 2 and not r["steady"]]
    missing = ("" if not low else " The low-Γ states (" + ", ".join(r["state"] for r in low) +
               ") have no steady window yet, so the trend below Γ 2 is untested.")
    return (text, "disagrees because of a definition",
            "in the ledger every joule the shaker puts in at steady state leaves through the contacts "
            "(collision) except the tiny acoustic part, so the collision share is 1 within its interval at "
            "every steady Γ and cannot grow; the paper's collision share is a ratio of its own quantities, "
            "not a distribution." + missing)


def claim_thermal_low_gamma(runs):
    low = [r for r in runs.values() if abs(r["drive"][1] - 0.8) < 1e-9]
    if not low or not any(r["steady"] for r in low):
        have = "; ".join(f"state {r['state']} ({drive(r)}): not steady after {r['transient_periods']} + "
                         f"{r['analysis_periods']} periods" for r in low)
        return (have or "no run at Γ 0.8", "not measured",
                "needs steady windows at Γ 0.8 and at least two frequencies; state a is not steady within 33 "
                "periods at fast fidelity with or without compaction (docs/compaction.md), and costs about "
                "40 CPU-s per period")
    r = [x for x in low if x["steady"]]
    return ("; ".join(f"{drive(x)}: thermal {100 * x['thermal_share']:.3g} %" for x in r), "partly measured",
            "one frequency at Γ 0.8 cannot show a trend with f")


def claim_acoustic_low_f(runs):
    st = [r for r in steady(runs).values() if 2.5 <= r["drive"][1] <= 6]
    if len(st) < 2:
        return "not measured", "fewer than two steady states at Γ 2.5–6", "—"
    rows = sorted(st, key=lambda r: r["drive"][0])
    text = "; ".join(f"{drive(r)}: acoustic {share(r, 'acoustic')}" for r in rows)
    same = {}
    for r in rows:
        same.setdefault(r["drive"][1], []).append(r)
    pairs = [(g, v) for g, v in same.items() if len(v) >= 2]
    if not pairs:
        return text, "not measured", "no two steady runs at the same Γ and different f"
    g, v = pairs[0]
    lo, hi = v[0], v[-1]
    a_lo, a_hi = lo["share"]["acoustic"], hi["share"]["acoustic"]
    h = np.hypot(lo["share_half_width"]["acoustic"], hi["share_half_width"]["acoustic"])
    if a_lo - a_hi > h:
        return text, "agrees", f"at Γ {g:g} the acoustic share at {lo['drive'][0]:g} Hz exceeds that at {hi['drive'][0]:g} Hz beyond the intervals"
    if a_hi - a_lo > h:
        lowest = rows[0]
        top = max(rows, key=lambda r: r["share"]["acoustic"])
        if top is lowest:
            return (text, "partly agrees",
                    f"the lowest frequency ({drive(lowest)}) has the largest acoustic share, "
                    f"{lowest['share']['acoustic'] / min(r['share']['acoustic'] for r in rows):.2g}× the smallest; but at "
                    f"the same Γ {g:g} the share at {hi['drive'][0]:g} Hz is {a_hi / a_lo:.2g}× that at "
                    f"{lo['drive'][0]:g} Hz, beyond the intervals, so the trend with f is not monotonic. "
                    "Unexplained; the radiated sound is almost all the wall path (a hypothesis, not tested: its "
                    "forcing follows the impact rate on the walls rather than the bed's violence)")
        return (text, "disagrees, unexplained",
                f"at Γ {g:g} the acoustic share at {hi['drive'][0]:g} Hz is {a_hi / a_lo:.2g}× that at "
                f"{lo['drive'][0]:g} Hz, beyond the intervals")
    return text, "not resolved", f"at Γ {g:g} the two frequencies agree within their intervals"


def size_runs() -> list[dict]:
    """The Fig. 7 sweep's sizes (bench/fig7_sweep.py), one result file each, by diameter."""
    rows = []
    for p in sorted((RESULTS / "fig7").glob("d*mm_*.json")):
        r = json.loads(p.read_text())
        r["file"] = p.relative_to(ROOT).as_posix()
        rows.append(r)
    return sorted(rows, key=lambda r: r["diameter_mm"])


WORD = {1: "up", 0: "level", -1: "down"}


def cot_steps(rows) -> dict:
    """{"a→b mm": +1 up, 0 level within the 95 % intervals, -1 down} for cot φ between
    consecutive sizes; with one side's interval unknown, the other side's alone is a lower bound
    on the step's."""
    out = {}
    for a, b in zip(rows, rows[1:]):
        d = b["loss_factor"] - a["loss_factor"]
        hw = [x for x in (a["loss_factor_half_width"], b["loss_factor_half_width"]) if np.isfinite(x)]
        h = float(np.hypot(*hw)) if len(hw) == 2 else (hw[0] if hw else float("nan"))
        out[f"{a['diameter_mm']:g}→{b['diameter_mm']:g} mm"] = 0 if np.isfinite(h) and abs(d) <= h else (1 if d > 0 else -1)
    return out


def claim_size(runs, sizes=()):
    """On the paper's own collision share, α_c = cot φ (eq. 19), which is what its Fig. 7 plots:
    the ledger's collision share is 1 within its interval at every steady window. The trend is
    read on the fast rows; a size also run at a higher fidelity checks them."""
    checks = [r for r in sizes if r["fidelity"] != "fast" and r["steady"]]
    sizes = [r for r in sizes if r["fidelity"] == "fast"]
    if not sizes:
        return ("no run", "not measured",
                "`cases/fig7_sweep.toml` (1–5 mm at 557 g) has not run to steady windows; 1 mm is 136k balls")
    st = [r for r in sizes if r["steady"]]
    fmt = lambda r: (f"{r['loss_factor']:.3g} ± {r['loss_factor_half_width']:.2g}"
                     if np.isfinite(r["loss_factor_half_width"]) else f"{r['loss_factor']:.3g} (no interval)")
    text = ("100 Hz, Γ 6, fast, auto windows; the paper's collision share α_c = cot φ: "
            + "; ".join(f"{r['diameter_mm']:g} mm ({r['particles']:,} balls): {fmt(r)}" for r in st)
            + ". Ledger collision share: " + "; ".join(f"{r['diameter_mm']:g} mm {share(r, 'collision')}" for r in st)
            + f" (`bench/results/fig7/`, docs/fig7.md)")
    not_steady = [r for r in sizes if not r["steady"]]
    if not_steady:
        text += ". Not steady: " + ", ".join(f"{r['diameter_mm']:g} mm" for r in not_steady)
    missing = sorted({1.0, 2.0, 3.0, 4.0, 5.0} - {r["diameter_mm"] for r in st})
    probe = RESULTS / "fig7" / "probe_d1mm.json"
    one = (f" (136k balls; measured {json.loads(probe.read_text())['cpu_per_period']:.0f} CPU s per period "
           "of DEM alone on a just-poured bed, hours of CPU to a steady window: docs/fig7.md)" if probe.exists()
           else " (136k balls, not run)")
    fast_at = {r["diameter_mm"]: r for r in sizes if r["steady"]}
    check = ""
    for c in checks:
        f = fast_at.get(c["diameter_mm"])
        if f is None:
            continue
        apart = abs(c["loss_factor"] - f["loss_factor"]) > np.hypot(c["loss_factor_half_width"], f["loss_factor_half_width"])
        check += (f"; at {c['fidelity']} fidelity {c['diameter_mm']:g} mm gives cot φ {fmt(c)} against fast's "
                  f"{fmt(f)} ({'beyond' if apart else 'within'} the intervals)")
    steps = cot_steps(st)
    contra = []
    for fid in sorted({c["fidelity"] for c in checks}):
        at = sorted((c for c in checks if c["fidelity"] == fid), key=lambda r: r["diameter_mm"])
        if len(at) < 2:
            continue
        theirs = cot_steps(at)
        check += f"; at {fid} fidelity, from size to size: " + ", ".join(
            f"{n} {WORD[x]}" for n, x in theirs.items())
        contra += [f"{n} (fast {WORD[steps[n]]}, {fid} {WORD[x]})" for n, x in theirs.items()
                   if n in steps and steps[n] * x < 0]
    gap = check + (f"; not measured at {', '.join(f'{m:g}' for m in missing)} mm" + (one if 1.0 in missing else "")
           if missing else "")
    if len(st) < 2:
        return text, "not measured", "fewer than two sizes have steady windows" + gap
    names = list(steps)
    steps = list(steps.values())
    lo, hi = st[0], st[-1]
    ratio = hi["loss_factor"] / lo["loss_factor"]
    span_ = f"{lo['diameter_mm']:g}–{hi['diameter_mm']:g} mm"
    others = "".join(
        f"; the paper's {name} {key_name} goes {lo[key]:.3g} → {hi[key]:.3g} over {span_} "
        f"({'up' if hi[key] > lo[key] else 'down'}; no interval)"
        for name, key_name, key in (("acoustic", "ratio α_a", "paper_acoustic_ratio"),
                                    ("thermal", "ratio α_h", "paper_thermal_ratio")))
    ledger = (others + "; the ledger's collision share is 1 within its interval at every size (every joule the shaker "
              "puts in leaves through the contacts but for the sound), so the claim is read on the paper's own "
              "ratio, a loss factor that also depends on the container's mass (the same cup at every size)")
    if contra:
        return (text, "not resolved",
                f"on the fast rows cot φ goes {', '.join(f'{n} {WORD[x]}' for n, x in zip(names, steps))} "
                f"({ratio:.2g}× over {span_}), but a higher fidelity reverses a step: {'; '.join(contra)}. The fast "
                "preset's softened contacts move cot φ by as much as the steps between sizes, so these runs do "
                "not establish its direction with size" + ledger + gap)
    if all(s > 0 for s in steps):
        return (text, "agrees", f"cot φ rises at every step of size, {ratio:.2g}× over {span_}, beyond the "
                "intervals" + ledger + gap + ". One drive only (100 Hz, Γ 6); the paper's Fig. 7 also varies the drive")
    if all(s >= 0 for s in steps) and any(s > 0 for s in steps):
        flat = ", ".join(n for n, x in zip(names, steps) if x == 0)
        return (text, "partly agrees", f"cot φ rises {ratio:.2g}× over {span_}, but is level within the intervals "
                f"at {flat}" + ledger + gap + ". One drive only (100 Hz, Γ 6); the paper's Fig. 7 also varies the drive")
    if all(s < 0 for s in steps):
        return text, "disagrees, unexplained", f"cot φ falls at every step of size ({ratio:.2g}× over {span_})" + ledger + gap
    return text, "not resolved", "cot φ does not change monotonically with size beyond its intervals" + ledger + gap


def claim_heat_time(runs):
    st = [r for r in steady(runs).values() if np.isfinite(r["thermal_time_constant"])]
    if not st:
        return "not measured", "no steady window with a heat stage", "—"
    tau = [r["thermal_time_constant"] for r in st]
    text = "; ".join(f"{r['state']}: container time constant {r['thermal_time_constant'] / 60:.0f} min, "
                     f"{100 * r['thermal_share']:.3g} % of the heat generated still stored after 2 h" for r in st)
    left = np.exp(-7200 / max(tau))
    return (text, "agrees",
            f"the cup's thermal time constant is {min(tau) / 60:.0f}–{max(tau) / 60:.0f} min, so its temperature "
            f"rise needs about an hour to show and after 2 h is within {100 * left:.0f} % of its final value")


def claim_states(runs):
    """The classifier (coupling/analysis/states.py) on the runs of bench/vibration_states_study.py:
    each round's check runs were made or measured after its thresholds were fixed; round 4's are
    round 3's check runs and the 17,048-ball runs ("validation 3", "validation 4")."""
    import math

    from coupling.analysis.states import classify

    study = []
    for p in sorted((RESULTS / "vibration_states").glob("*.json")):
        r = json.loads(p.read_text())
        if "tag" in r and r.get("metrics"):
            label = classify(r["metrics"])
            # a deep bed whose frames are gone: its top layers were never counted, so no label
            if label == "intermediate" and not math.isfinite(r["metrics"].get("enduring_ratio", math.nan)):
                continue
            study.append(dict(r, label=label))
    if not study:
        return "not measured", "no classifier study", "—"
    ok = lambda r: r["label"] in r["paper"].split(" or ")
    check = [r for r in study if r["role"] in ("validation 3", "validation 4") and r["particles"] == 2000]
    deep = [r for r in study if r["particles"] > 2000]
    grid = [r for r in study if r["particles"] == 2000]
    text = (f"on 2000-ball beds of the Fig. 6 grid, {sum(map(ok, grid))} of {len(grid)} agree with the paper's "
            f"text, {sum(map(ok, check))} of {len(check)} of the check runs (made after the thresholds were fixed)")
    if deep:
        text += "; on the paper's 17,048-ball bed: " + ", ".join(
            f"{r['frequency']:g} Hz Γ {r['gamma']:g} ({r['fidelity']}): {r['label']} (paper {r['paper']})" for r in deep)
    misses = [r for r in deep if not ok(r)]
    if not misses:
        return text, "agrees", "on runs the thresholds were not placed on (docs/vibration_states.md)"
    return (text, "disagrees on the paper's bed, explained in part",
            "the thresholds were placed on two-layer beds, on a depth-free measure (the top two layers' "
            "lasting contacts over their count at rest); on the 17-layer bed state e's top layers keep "
            + ", ".join(f"{r['metrics']['enduring_ratio']:.2f}" for r in misses if r["paper"] == "gas-like")
            + " of their contacts at rest (the two-layer bed at that drive: "
            + ", ".join(f"{r['metrics']['enduring_ratio']:.2f}" for r in grid
                        if any(r["frequency"] == m["frequency"] and r["gamma"] == m["gamma"] for m in misses))
            + ") and the bed flies as "
            "a dense, period-doubled block. At the paper's shaking strengths (S = 0.003–1.24) the published "
            "(Γ, S) diagrams put such beds in the bouncing-bed regime, so the paper's own labels there are "
            "doubtful (docs/vibration_states.md). The Fig. 6 map (docs/fig6.md) predates this classifier")


CLAIMS = [
    ("1", "In the range of 20 Hz to 20 kHz, the acoustic energy consumption [...] generally accounting for only 0.1% of the energy consumption.", claim_audible),
    ("2", "The ultrasonic loss part bears the main part of the acoustic energy consumption of the particles.", claim_ultrasound),
    ("3", "When the excitation increases [...] the proportion of collision energy dissipation of the granular assemblies increases.", claim_collision_gamma),
    ("4", "When the reduced acceleration is 0.8 [...] when the frequency increases, the internal granular will have a certain heating effect [...] the energy loss caused by the heating effect is more obvious.", claim_thermal_low_gamma),
    ("5", "When the reduced acceleration is 2.5 and 6 [...] at lower frequencies, the granular assemblies vibrate violently, and the proportion of acoustic energy consumption increases.", claim_acoustic_low_f),
    ("6", "When the size of the granular assembly increases, [...] the collision energy consumption [...] also increase accordingly (Fig. 7).", claim_size),
    ("7", "Thermal energy consumption always exists, which takes a long time to play a role (2 h of forced vibration, Fig. 5c).", claim_heat_time),
    ("8", "Points a–e are solid-like, micro-vibration, intermediate, strong and gas-like; Fig. 6 maps the states over (f, Γ).", claim_states),
]


def main() -> None:
    runs = state_runs()
    paths = sound_paths(runs)
    sizes = size_runs()
    lines = ["# The paper's claims, checked", "",
             stamp("bench/paper_claims.py") + " It runs nothing: it reads the committed result files of "
             "bench/energy_distribution.py (the five states on their own 17,048-ball bed), "
             "bench/vibration_states_study.py, bench/sound_paths.py and bench/fig7_sweep.py (the size sweep), and judges each claim of the source paper on steady windows only.", "",
             "Runs used (the best of each state: steady first, then the highest fidelity):", ""]
    for k, r in runs.items():
        win = ("steady, converged" if r["converged"] else "steady") if r["steady"] else "not steady"
        lines.append(f"- {ref(r)}: {win}; ⟨P_in⟩ = {r['input_power']:.4g} ± {r['input_power_half_width']:.2g} W")
    missing = [k for k in PAPER_STATE if k not in runs]
    if missing:
        lines.append(f"- no run yet of state{'s' if len(missing) > 1 else ''} {', '.join(missing)}")
    lines += fidelity_caveat(runs)
    lines += ["", "| # | the paper | graindamp | verdict | why |", "|---|---|---|---|---|"]
    verdicts = {}
    for n, statement, fn in CLAIMS:
        number, verdict, why = (fn(runs, paths) if fn in (claim_audible, claim_ultrasound)
                                else fn(runs, sizes) if fn is claim_size else fn(runs))
        verdicts[n] = verdict
        lines.append(f"| {n} | {statement} | {number} | {verdict} | {why} |")
    lines += ["", "Shares are fractions of the input work over the window, with their 95 % intervals "
              "(docs/energy_distribution.md, docs/physics.md); the paper's own ratios divide by its eq. 38 Q "
              "instead, which is not the work the shaker does. A claim marked not measured says what run "
              "would measure it."]
    DOC.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

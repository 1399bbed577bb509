"""The paper's five vibration states a-e as full 17,048-particle DEM runs.

Runs cases/state_*.toml (fidelity and periods can be lowered from the command line, as the
defaults take hours per state here), measures what the classifier uses, labels each run and
writes docs/vibration_states.md. Usage:

    python bench/vibration_states.py [--fidelity fast] [--transient 10] [--analysis 10] [--states a,b,c,d,e]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from coupling.case import load_case  # noqa: E402
from coupling.pipeline import run_case  # noqa: E402
from coupling.analysis.states import classify, state_metrics  # noqa: E402

CASES = {"a": "state_a_solid_like", "b": "state_b_micro_vibration", "c": "state_c_intermediate",
         "d": "state_d_strong", "e": "state_e_gas_like"}
PAPER = {"a": "solid-like", "b": "micro-vibration", "c": "intermediate", "d": "strong", "e": "gas-like"}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--fidelity", default="fast")
    ap.add_argument("--transient", type=int, default=10)
    ap.add_argument("--analysis", type=int, default=10)
    ap.add_argument("--states", default="a,b,c,d,e")
    ap.add_argument("--out", default=str(ROOT / "out" / "vibration_states"))
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args()
    rows = []
    metrics_path = Path(args.out) / "metrics.json"
    done = json.loads(metrics_path.read_text()) if metrics_path.exists() else {}
    for key in args.states.split(","):
        name = CASES[key]
        sets = [f'case.fidelity="{args.fidelity}"', f"drive.transient_periods={args.transient}",
                f"drive.analysis_periods={args.analysis}", f"dem.threads={args.threads}"]
        tag = f"{key}:{args.fidelity}:{args.transient}:{args.analysis}"
        if tag not in done:
            case = load_case(ROOT / "cases" / f"{name}.toml", sets)
            t0 = time.perf_counter()
            res = run_case(case, args.out, progress=False)
            wall = time.perf_counter() - t0
            m = state_metrics(res.dem, res.energy, case)
            m.update(wall_time=wall, input_power=float(res.energy.input_power),
                     input_power_eq15=float(res.energy.input_power_eq15),
                     loss_factor=float(res.energy.loss_factor), closure=float(res.energy.closure_relative))
            done[tag] = m
            metrics_path.parent.mkdir(parents=True, exist_ok=True)
            metrics_path.write_text(json.dumps(done, indent=2))
        m = done[tag]
        label = classify(m)
        rows.append((key, PAPER[key], label, m))
        print(f"{key}: paper {PAPER[key]:<16} graindamp {label:<16} " + " ".join(
            f"{k}={v:.4g}" for k, v in m.items() if isinstance(v, float)), flush=True)
    write_doc(rows, args)


def write_doc(rows, args):
    lines = ["# The paper's five vibration states", "",
             f"Measured by `bench/vibration_states.py --fidelity {args.fidelity} --transient {args.transient} "
             f"--analysis {args.analysis}`: 17,048 steel balls of 2 mm (557 g) in the paper's cup, "
             f"{time.strftime('%Y-%m-%d')}. The classifier and its thresholds are documented in "
             "`coupling/analysis/states.py`.", "",
             "| state | drive | paper | graindamp | P_in (W) | P_in eq. 15 (W) | loss factor | T_g / (Aω)² | flight fraction | lift / d | coordination | closure | wall time (s) |",
             "|---|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for key, paper, label, m in rows:
        lines.append(f"| {key} | {m['frequency']:g} Hz, Γ {m['gamma']:g} | {paper} | {label} | {m['input_power']:.4g} | "
                     f"{m['input_power_eq15']:.4g} | {m['loss_factor']:.3g} | {m['temperature_ratio']:.3g} | "
                     f"{m['flight_fraction']:.3f} | {m['lift']:.3g} | {m['coordination']:.2f} | "
                     f"{m['closure']:.1e} | {m['wall_time']:.0f} |")
    ok = all(p == g for _, p, g, _ in rows)
    lines += ["", f"All labels match the paper: {'yes' if ok else 'no'}.", "",
              "Reading the table:", "",
              "- The classifier's thresholds were placed after these runs (see `coupling/analysis/states.py`), so "
              "matching labels show the measured quantities separate the states, not yet that the "
              "thresholds predict new points.",
              "- `fast` softens contacts 100x. That lowers the bed's contact resonance to a few hundred Hz: "
              "at 250 Hz (state b) the dynamic mass turns negative (loss factor -13), a softening artefact; "
              "states b and c need the standard fidelity (about 25x the cost) before their power numbers "
              "are trusted.",
              "- closure = ledger residual / input work over the window; in the solid-like state the input "
              "work is tiny (0.5 mW) and the integrator's quadrature error on the loaded contacts dominates.",
              "- lift: peak-to-peak excursion of the bed's centre of mass relative to the bottom, in "
              "diameters; coordination: particle-particle contacts per particle at an instant; flight "
              "fraction: record intervals in which the bottom received no impulse.", ""]
    out = ROOT / "docs" / "vibration_states.md"
    out.parent.mkdir(exist_ok=True)
    out.write_text("\n".join(lines))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()

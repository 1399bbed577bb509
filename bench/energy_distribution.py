"""Where the shaker's energy goes in the paper's five states: the full answer, all three physics.

    python bench/energy_distribution.py [--runs a:fast:10:10,b:standard:5:10,...]

Each run is STATE:FIDELITY:TRANSIENT:ANALYSIS on the case file cases/state_*.toml (557 g of
2 mm steel balls, 17,048 particles, the paper's cup) with physics dem + thermal + acoustic.
Finished runs are reused (their manifest must match). Writes docs/energy_distribution.md
(the energy distribution with 95 % intervals, the paper's ratios, inputs, sound by band, heat,
costs) and the README's energy-distribution table between its markers. A window without a
distribution (not steady, or no input work) shows its shares as "n/a" and its share_reason.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sys
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from coupling.case import load_case  # noqa: E402
from coupling.output import cf  # noqa: E402
from coupling.pipeline import recorded_case_matches, run_case  # noqa: E402

CASES = {"a": "state_a_solid_like", "b": "state_b_micro_vibration", "c": "state_c_intermediate",
         "d": "state_d_strong", "e": "state_e_gas_like"}
PAPER = {"a": "solid-like", "b": "micro-vibration", "c": "intermediate", "d": "strong", "e": "gas-like"}
OUT = ROOT / "out" / "energy_distribution"
DOC = ROOT / "docs" / "energy_distribution.md"
README = ROOT / "README.md"
MARK = ("<!-- energy-distribution:begin -->", "<!-- energy-distribution:end -->")
DEFAULT_RUNS = "a:fast:10:10,b:fast:10:10,c:fast:10:10,d:fast:10:10,e:fast:10:10"  # standard: hours per state here


def run(key, fidelity, transient, analysis):
    case = load_case(ROOT / "cases" / f"{CASES[key]}.toml",
                     [f'case.fidelity="{fidelity}"', f"drive.transient_periods={transient}",
                      f"drive.analysis_periods={analysis}", 'case.physics=["dem", "thermal", "acoustic"]'])
    out = OUT / f"{key}_{fidelity}_{transient}_{analysis}"
    d = out / case.name
    mf = d / "manifest.json"
    if mf.exists():
        m = json.loads(mf.read_text())
        if m.get("status") == "ok" and recorded_case_matches(m.get("case"), case):
            return xr.load_dataset(d / "energy.nc"), xr.load_dataset(d / "acoustic.nc"), m
    r = run_case(case, out, progress=False, resume=True)
    print(f"{key} {fidelity}: {r.manifest['wall_time']['total']:.0f} s", flush=True)
    return r.energy, xr.load_dataset(r.directory / "acoustic.nc"), r.manifest


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default=DEFAULT_RUNS)
    args = ap.parse_args(argv)
    rows = []
    for spec in args.runs.split(","):
        key, fidelity, transient, analysis = spec.split(":")
        e, a, m = run(key, fidelity, int(transient), int(analysis))
        rows.append((key, fidelity, int(transient), int(analysis), e, a, m))
    write(rows)


RANK = {"fast": 0, "standard": 1, "reference": 2}


def fidelity_comparison(rows):
    """States run at fast and at a higher fidelity: what the fast preset gets wrong."""
    by = {}
    for key, fid, tr, an, e, a, m in rows:
        by.setdefault(key, {})[fid] = (tr, an, e, a)
    out, dlw, ratio, names = [], [], [], []
    for key, runs in by.items():
        hi = max(runs, key=RANK.get)
        if "fast" not in runs or hi == "fast":
            continue
        (tf, af, ef, acf), (th, ah, eh, ach) = runs["fast"], runs[hi]
        ledger = lambda e, f: float(e.thermal_share) if f == "thermal" else float(e.share.sel(form=f))
        lw = lambda ac: 10 * np.log10(float(ac.band_power.sum()) / 1e-12)
        steady = all(float(x.input_work) > 0 and abs(float(x.stored_energy_change) / float(x.input_work)) < 0.2
                     for x in (ef, eh))
        if steady:  # where the bed still gives back stored energy, power ratios say nothing
            dlw.append(lw(acf) - lw(ach))
            ratio.append(float(ef.input_power) / float(eh.input_power))
            names.append(key)
        out.append(f"| {key} | fast ({tf}+{af}) against {hi} ({th}+{ah}) | "
                   f"{float(ef.input_power) / float(eh.input_power):.3g} | "
                   + " | ".join(f"{100 * (ledger(ef, f) - ledger(eh, f)):+.3g}" for f in ("collision", "acoustic", "thermal"))
                   + f" | {lw(acf) - lw(ach):+.2g} | {float(ef.heat_stored) / float(eh.heat_stored):.3g} |")
    if not out:
        return []
    lines = ["## What the fast preset gets wrong", "",
            "States run at both fidelities: the fast preset's figure over (ratios) or minus (points, dB) "
            "the higher fidelity's. Different window lengths are compared as powers (input power, L_W) "
            "and fractions (shares), not totals.", "",
            "| state | runs | input power ratio | ledger collision (pp) | ledger acoustic (pp) | "
            "ledger thermal (pp) | L_W (dB) | heat stored ratio |",
            "|---|---|---:|---:|---:|---:|---:|---:|", *out, ""]
    if not names:
        return lines
    return lines + [
            f"Over the states whose windows are near steady in both runs ({', '.join(names)}: input work "
            f"positive, stored energy change under 20 % of it) the fast preset's input power is "
            f"{min(ratio):.3g}–{max(ratio):.3g} times the "
            f"higher fidelity's and its sound power level {min(dlw):+.2g} to {max(dlw):+.2g} dB off. The "
            "sound stage compresses softened impacts back to their Hertz durations (a single impact's band "
            "energies to 2 %, tests/coupling/test_sound.py) and keeps the loads of balls held against the "
            "walls on the real clock (coupling.stages.wall_events); compressing those loads too had put the fast "
            "preset 7 dB high (docs/held_contacts.md). Use fast for a first look at the motion, the heat "
            "and the sound; quote standard fidelity's sound levels.", ""]


def pct(x):
    return "n/a" if not np.isfinite(x) else f"{100 * x:.3g} %"


def pm(e, form):
    """A share with its 95 % half-width, or 'n/a' where the window has no distribution."""
    v, h = float(e.share.sel(form=form)), float(e.share_half_width.sel(form=form))
    if not np.isfinite(v):
        return "n/a"
    return f"{100 * v:.3g} ± {100 * h:.2g} %" if np.isfinite(h) else pct(v)


FORMS = ("collision", "acoustic", "spring_exchange", "other")


def write(rows):
    share_head = ("| state | drive | fidelity (periods) | label | steady | collision | acoustic | spring exchange | "
                  "other | thermal (of collision) | closure | note |\n"
                  "|---|---|---|---|---|---:|---:|---:|---:|---:|---:|---|")
    share_lines, ratio_lines = [], []
    for key, fid, tr, an, e, a, m in rows:
        case = m["case"]
        drive = f"{case['drive']['frequency']:g} Hz, Γ {case['drive']['gamma']:.3g}"
        reason = e.attrs.get("share_reason", "")
        share_lines.append(f"| {key} ({PAPER[key]}) | {drive} | {fid} ({tr}+{an}) | "
                           f"{cf.text(e, 'vibration_state', '?')} | {'yes' if int(cf.number(e, 'steady', 0)) else 'no'} | "
                           + " | ".join(pm(e, f) for f in FORMS)
                           + f" | {pct(float(e.thermal_share))} | {float(e.closure_relative):.1e} | "
                           + (reason.replace('|', '/') if reason else "") + " |")
        ratio_lines.append(f"| {key} | {fid} ({tr}+{an}) | {float(e.loss_factor):.3g} | "
                           f"{float(e.paper_acoustic_ratio):.3g} | {float(e.paper_thermal_ratio):.3g} | "
                           f"{float(e.input_energy_paper) / float(e.input_work):.3g} |")
    lines = [
        "# Energy distribution of the paper's five states",
        "",
        f"Measured by `bench/energy_distribution.py` on {datetime.date.today().isoformat()} (2-core CPU, no GPU): "
        "cases/state_*.toml, 557 g of 2 mm steel balls (17,048) in the paper's closed PMMA cup, physics dem + "
        "thermal + acoustic, 2 h of heat. Fidelity and periods per row as given (the case files ask for "
        "standard with 20 + 20 periods, which takes hours per state here: see docs/performance.md).",
        "",
        "The energy distribution (docs/physics.md §7, `coupling/analysis/share.py`): shares of the energy "
        "supplied (input work + energy released by the tangential springs), ± the 95 % half-width from batch "
        "means over response blocks; the rows sum to 1, `other` holds the stored-energy change and the closure "
        "residual (closure column: residual / input work). Thermal is the part of collision still stored as "
        "heat after 2 h (heat_stored / heat_generated), not a row. A window that is not steady, or whose input "
        "work is ≤ 0, has no distribution: n/a, with the reason in the note.",
        "",
        share_head, *share_lines, "",
        "## The paper's ratios", "",
        "cot φ (eq. 19, a loss factor that depends on the container mass), Q_A/Q (eq. 28) and Q_H/Q (eq. 36) "
        "against the paper's eq. 38 Q: ratios, not a distribution (`coupling/analysis/paper_ratios.py`).", "",
        "| state | fidelity (periods) | cot φ | Q_A / Q | Q_H / Q | Q / W_in |",
        "|---|---|---:|---:|---:|---:|", *ratio_lines, "",
        "## Inputs, sound and heat", "",
        "| state | fidelity | input power (W) | eq. 15 (W) | Q eq. 38 / W_in | stored change / W_in | closure | sound, audible (J) | "
        "20-50 kHz (J) | > 50 kHz (J) | wall path share of sound | L_W (dB) | heat stored 2 h (J) | "
        "wall time (s) | CPU (s) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for key, fid, tr, an, e, a, m in rows:
        be = a.band_energy
        total = float(be.sum())
        wall_share = float(be.sel(path="wall").sum()) / total if total > 0 else np.nan
        lw = 10 * np.log10(float(a.band_power.sum()) / 1e-12) if total > 0 else np.nan
        cpu = sum(m.get("cpu_time", {}).values())
        lines.append(
            f"| {key} | {fid} | {float(e.input_power):.4g} | {float(e.input_power_eq15):.4g} | "
            f"{float(e.input_energy_paper) / float(e.input_work):.3g} | "
            f"{float(e.stored_energy_change) / float(e.input_work):.3g} | {float(e.closure_relative):.1e} | "
            f"{float(be.isel(band=1).sum()):.3g} | {float(be.isel(band=2).sum()):.3g} | {float(be.isel(band=3).sum()):.3g} | "
            f"{pct(wall_share)} | {lw:.1f} | {float(e.heat_stored):.4g} | {m['wall_time']['total']:.0f} | {cpu:.0f} |")
    ratios = [float(e.input_energy_paper) / float(e.input_work) for *_, e, a, m in rows]
    lines += ["", f"The paper's input energy Q (eq. 38, ½ m v̄² per period) is {min(ratios):.2g}–{max(ratios):.2g} "
              "times the work the container really does on the bed (column `Q eq. 38 / W_in`), so the paper's "
              "ratios against it can exceed 1 or go negative; the distribution is taken over the true energy "
              "supplied. A negative cot φ is a negative loss factor (state b at fast fidelity: softened contacts "
              "resonate near 250 Hz, docs/fidelity.md).",
              "", "`stored change / W_in` < 0 means the bed gave back stored energy over the window (it was still "
              "compacting or losing the energy of the transient); such a window is not a steady state and its "
              "shares are n/a. Longer transients fix it at a price (docs/performance.md).", "",
              "Sound energies are over the analysis window, radiated to the room (particles path "
              "through the wall's mass law, wall path from the plate model); `acoustic.nc` holds the "
              "spectra, L_W per band and path, and the microphone levels.", ""]
    lines += fidelity_comparison(rows)
    DOC.write_text("\n".join(lines) + "\n")
    if README.exists():
        text = README.read_text()
        if MARK[0] in text and MARK[1] in text:
            head, rest = text.split(MARK[0], 1)
            _, tail = rest.split(MARK[1], 1)
            best = {}
            for k, row in enumerate(rows):  # the README shows each state at its highest fidelity
                if row[0] not in best or RANK[row[1]] > RANK[rows[best[row[0]]][1]]:
                    best[row[0]] = k
            keep = [best[k] for k in sorted(best)]
            table = "\n".join([share_head, *(share_lines[k] for k in keep)])
            README.write_text(head + MARK[0] + "\n" + table + "\n" + MARK[1] + tail)
    print(DOC.read_text())


if __name__ == "__main__":
    main()

"""Where the shaker's energy goes in the paper's five states: the full answer, all three physics.

    python bench/energy_distribution.py [--runs e:fast:auto:auto,a:standard:5:10,...] [--ingest DIR ...]

Each run is STATE:FIDELITY:TRANSIENT:ANALYSIS on the case file cases/state_*.toml (557 g of
2 mm steel balls, 17,048 particles, the paper's cup) with physics dem + thermal + acoustic;
TRANSIENT and ANALYSIS are period counts or ``auto`` (until steady, and until the 95 %
interval of <P_in> is within ``convergence.tolerance``). ``--ingest DIR`` takes a finished
run folder made elsewhere (``graindamp run`` of a state case, on another machine or in another
session) instead of running it; its case must be that state's file at some fidelity.

Every run leaves one small result file, bench/results/energy_distribution/STATE_FIDELITY_T_A.json
(the numbers this page shows, with the date, machine and commit it was measured on), which is
committed: the page is rebuilt from every result file there, so a study spread over sessions
resumes from committed state, and a run repeated at a new commit replaces its row. Writes
docs/energy_distribution.md and the README's energy-distribution table between its markers.
A window without a distribution (not steady, or no input work) shows its shares as "n/a" and
its share_reason.

``--partial STATE:FIDELITY:TRANSIENT:ANALYSIS`` reads the checkpoint of that run while it is still
going (out/energy_distribution/..., or ``--checkpoint FILE``) and keeps what its window says so
far: the run's own steadiness verdict on the periods recorded (coupling.stages.dem.window_verdict),
⟨P_in⟩ with its interval, and the periods and CPU time spent, in
bench/results/energy_distribution/partial/STATE_FIDELITY_T_A.json. The page lists such windows
apart, as not finished, and compares only their input power with the fast rows; a finished run
of the same name supersedes its partial file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._provenance import commit, machine, stamp  # noqa: E402
from bench._results import power_ratio, save_json  # noqa: E402
from coupling.case import load_case  # noqa: E402
from coupling.output.cf import number, text  # noqa: E402
from coupling.pipeline import recorded_case_matches, run_case  # noqa: E402

CASES = {"a": "state_a_solid_like", "b": "state_b_micro_vibration", "c": "state_c_intermediate",
         "d": "state_d_strong", "e": "state_e_gas_like"}
PAPER = {"a": "solid-like", "b": "micro-vibration", "c": "intermediate", "d": "strong", "e": "gas-like"}
OUT = ROOT / "out" / "energy_distribution"
RESULTS = ROOT / "bench" / "results" / "energy_distribution"
DOC = ROOT / "docs" / "energy_distribution.md"
README = ROOT / "README.md"
MARK = ("<!-- energy-distribution:begin -->", "<!-- energy-distribution:end -->")
DEFAULT_RUNS = "e:fast:auto:auto"
RANK = {"fast": 0, "auto": 0.5, "standard": 1, "reference": 2}
FORMS = ("collision", "acoustic", "spring_exchange", "other")
PHYSICS = 'case.physics=["dem", "thermal", "acoustic"]'
# the committed results were made with the plate wall model (the default until modal took over):
# pinned, so that new runs and ingested folders join them; a modal study is a re-run of all
WALL_MODEL = 'acoustic.wall_model="plate"'


def _window(value: str) -> str:
    return '"auto"' if value == "auto" else str(int(value))


def state_case(key, fidelity, transient, analysis):
    return load_case(ROOT / "cases" / f"{CASES[key]}.toml",
                     [f'case.fidelity="{fidelity}"', f"drive.transient_periods={_window(transient)}",
                      f"drive.analysis_periods={_window(analysis)}", PHYSICS, WALL_MODEL])


def run_label(case, fidelity, transient, analysis) -> str:
    """A run's name among the results: an "auto" run carries the knobs it was given, since the
    model that chooses them can change between runs (runs before this rule are "auto_…" alone)."""
    if fidelity == "auto":
        fidelity = f"auto-s{case.dem.stiffness_scale:g}-dt{case.dem.time_step_fraction:g}"
    return f"{fidelity}_{transient}_{analysis}"


def fidelity_name(r: dict) -> str:
    """A result's fidelity as a page shows it: an "auto" run with the knobs it was given."""
    k = r.get("dem_knobs")
    if r["fidelity"] != "auto" or not k:
        return r["fidelity"]
    return f"auto (stiffness {k['stiffness_scale']:g}, {k['time_step_fraction']:g} t_R)"


def knobs(dem: dict) -> dict:
    """The DEM knobs a run used (what "auto" chose is not a preset, and the model that chooses can change)."""
    return {"stiffness_scale": float(dem["stiffness_scale"]), "time_step_fraction": float(dem["time_step_fraction"])}


def result(d: Path, key: str, label: str, ingested: str | None = None) -> dict:
    """The numbers this page shows, from a finished run folder (``ingested``: the commit that
    made a folder run elsewhere, as its maker states it)."""
    e, a = xr.load_dataset(d / "energy.nc"), xr.load_dataset(d / "acoustic.nc")
    m = json.loads((d / "manifest.json").read_text())
    be = a.band_energy
    total = float(be.sum())
    share = {f: float(e.share.sel(form=f)) for f in FORMS}
    half = {f: float(e.share_half_width.sel(form=f)) for f in FORMS}
    w_in = float(e.input_work)
    return {
        "state": key, "run": label, "fidelity": m["case"]["fidelity"], "dem_knobs": knobs(m["case"]["dem"]),
        "drive": [m["case"]["drive"]["frequency"], m["case"]["drive"]["gamma"]],
        "label": text(e, "vibration_state", "?"),
        "steady": int(number(e, "steady", 0)), "converged": int(number(e, "converged", 0)),
        "reason": text(e, "steady_reason"), "share_reason": str(e.attrs.get("share_reason", "")),
        "transient_periods": int(number(e, "transient_periods", -1)),
        "analysis_periods": int(number(e, "analysis_periods", -1)),
        "response_multiple": int(number(e, "response_period_multiple", 0)),
        "input_power": float(e.input_power), "input_power_half_width": float(number(e, "input_power_half_width", np.nan)),
        "input_power_eq15": float(e.input_power_eq15), "share": share, "share_half_width": half,
        "thermal_share": float(number(e, "thermal_share", np.nan)), "thermal_time_constant": float(number(e, "thermal_time_constant", np.nan)),
        "closure_relative": float(e.closure_relative), "loss_factor": float(number(e, "loss_factor", np.nan)),
        "paper_acoustic_ratio": float(number(e, "paper_acoustic_ratio", np.nan)),
        "paper_thermal_ratio": float(number(e, "paper_thermal_ratio", np.nan)),
        "paper_input_over_work": float(e.input_energy_paper) / w_in if w_in else np.nan,
        "stored_over_work": float(e.stored_energy_change) / w_in if w_in else np.nan,
        "sound_audible": float(be.isel(band=1).sum()), "sound_20_50k": float(be.isel(band=2).sum()),
        "sound_above_50k": float(be.isel(band=3).sum()),
        "wall_share_of_sound": float(be.sel(path="wall").sum()) / total if total > 0 else np.nan,
        "sound_power_level": 10 * np.log10(float(a.band_power.sum()) / 1e-12) if total > 0 else np.nan,
        "heat_stored": float(number(e, "heat_stored", np.nan)),
        "wall_model": m["case"]["acoustic"]["wall_model"],
        **generated_split(a, w_in),
        "wall_time": m["wall_time"], "cpu_time": m.get("cpu_time", {}),
        # the run folder's own time and this checkout's commit and machine: the manifest
        # records neither; an ingested run says so
        "measured": {"date": _date(d / "manifest.json"), "machine": machine() if ingested is None else "not recorded (ingested)",
                     "commit": commit() if ingested is None else ingested},
    }


def generated_split(a, w_in: float) -> dict:
    """The sound generated into the air (before the wall: the balls' dipoles into the cup's air,
    both faces of the walls) by band, beside what reaches the room; {} for a run whose
    acoustic.nc predates the generated/radiated ledger (coupling.stages.sound_ledger)."""
    if "generated_energy" not in a:
        return {}
    g = a.generated_energy  # (band, path), J over the analysis window
    total = float(g.sum())
    balls = g.sel(path="particles")
    return {"generated": {
        "audible": float(g.isel(band=1).sum()), "20_50k": float(g.isel(band=2).sum()),
        "above_50k": float(g.isel(band=3).sum()), "interior": float(a.generated_energy_interior.sum()),
        "above_20k_fraction": float(g.isel(band=slice(2, None)).sum()) / total if total > 0 else np.nan,
        "balls_above_20k_fraction": (float(balls.isel(band=slice(2, None)).sum()) / float(balls.sum())
                                     if float(balls.sum()) > 0 else np.nan),
        "audible_share": float(g.isel(band=1).sum()) / w_in if w_in else np.nan}}


def _date(path: Path) -> str:
    import datetime
    return datetime.datetime.fromtimestamp(path.stat().st_mtime, datetime.timezone.utc).date().isoformat()


def save(res: dict) -> Path:
    return save_json(RESULTS / f"{res['state']}_{res['run']}.json", res)


def run(key, fidelity, transient, analysis) -> dict:
    case = state_case(key, fidelity, transient, analysis)
    label = run_label(case, fidelity, transient, analysis)
    d = OUT / f"{key}_{label}" / case.name
    mf = d / "manifest.json"
    if not (mf.exists() and json.loads(mf.read_text()).get("status") == "ok"
            and recorded_case_matches(json.loads(mf.read_text()).get("case"), case)):
        r = run_case(case, d.parent, progress=False, resume=True)
        print(f"{key} {label}: {r.manifest['wall_time']['total']:.0f} s", flush=True)
    return result(d, key, label)


def ingest(directory: Path, made_at: str | None = None) -> dict:
    """A finished run folder of a state case, made elsewhere: its result, after checking that
    it is that state's case file (with physics dem + thermal + acoustic) at its fidelity."""
    m = json.loads((directory / "manifest.json").read_text())
    if m.get("status") != "ok":
        raise SystemExit(f"--ingest {directory}: the run did not finish (status {m.get('status')!r})")
    rec = m["case"]
    drive = rec["drive"]
    key = next((k for k, name in CASES.items() if rec["name"].startswith(name)), None)
    window = lambda v: "auto" if isinstance(v, str) else str(v)
    label_t, label_a = window(drive.get("transient_periods")), window(drive.get("analysis_periods"))
    for k in ([key] if key else CASES):
        case = state_case(k, rec["fidelity"], label_t, label_a)
        if _same_but_name(rec, case):
            return result(directory, k, f"{rec['fidelity']}_{label_t}_{label_a}",
                          ingested=f"{made_at or 'unknown'} (ingested)")
    raise SystemExit(f"--ingest {directory}: its case is not one of cases/state_*.toml with physics "
                     "dem + thermal + acoustic at its fidelity and windows")


def _same_but_name(rec: dict, case) -> bool:
    """recorded_case_matches, with the case name (which --name changes) set aside."""
    rec = dict(rec, name=case.name)
    return recorded_case_matches(rec, case)


PARTIAL = RESULTS / "partial"


def partial(key, fidelity, transient, analysis, checkpoint_file: Path | None = None) -> dict:
    """What a run still going has measured: the verdict on its window so far, from its checkpoint."""
    import datetime
    from coupling.stages.dem import CHECKPOINT_NAME, load_checkpoint, step_plan, window_verdict

    case = state_case(key, fidelity, transient, analysis)
    label = run_label(case, fidelity, transient, analysis)
    path = checkpoint_file or OUT / f"{key}_{label}" / case.name / CHECKPOINT_NAME
    state = load_checkpoint(path, case) if Path(path).is_file() else None
    if state is None or state.get("phase") != "analysis":
        raise SystemExit(f"--partial {key}:{label}: {path} is not a checkpoint of that run's analysis window")
    v = window_verdict(case, state["recorders"], step_plan(case))
    made = datetime.datetime.fromtimestamp(Path(path).stat().st_mtime, datetime.timezone.utc)
    return {"state": key, "run": label, "fidelity": fidelity, "dem_knobs": knobs(vars(case.dem)), "partial": True,
            "drive": [case.drive.frequency, case.drive.gamma], "steady": int(v.steady), "converged": int(v.converged),
            "reason": v.reason, "response_multiple": int(v.multiple),
            "transient_periods": int(state["recorders"].get("transient_periods", -1)),
            "analysis_periods": int(v.analysis_periods), "input_power": float(v.mean_power),
            "input_power_half_width": float(v.half_width),
            "cpu_time": {k: float(x) for k, x in state["times"]["cpu"].items()},
            "measured": {"date": made.date().isoformat(), "time": made.strftime("%H:%M UTC"), "machine": machine(),
                         "commit": f"read at {commit()} (the run's own commit is not in its checkpoint)"}}


def save_partial(res: dict) -> Path:
    return save_json(PARTIAL / f"{res['state']}_{res['run']}.json", res)


def load_partials(rows) -> list[dict]:
    done = {(r["state"], r["run"]) for r in rows}
    out = [json.loads(p.read_text()) for p in sorted(PARTIAL.glob("*.json"))]
    return [r for r in out if (r["state"], r["run"]) not in done]


def partial_section(rows, partials) -> list[str]:
    """Windows of runs not finished, and their input power against the fast rows."""
    if not partials:
        return []
    fast = {r["state"]: r for r in rows if r["fidelity"] == "fast"}
    lines = ["## Runs not finished", "",
             "Read from a running run's checkpoint (`--partial`): the run's own verdict on the periods its "
             "window has so far. Not a distribution (the run has not ended, so no shares, sound or heat); the "
             "input power is the window's mean over whole response blocks with its 95 % interval.", "",
             "| state | fidelity (periods so far) | input power | verdict | fast's input power over it | CPU so far (s) "
             "| read on |", "|---|---|---:|---|---:|---:|---|"]
    for r in partials:
        f = fast.get(r["state"])
        ratio = "–"
        if f is not None and r["input_power"]:
            q, hw = power_ratio(f, r)
            ratio = f"{q:.3g} ± {hw:.2g} (fast {periods(f)})"
        stopped = f" ({r['stopped']})" if r.get("stopped") else ""
        lines.append(f"| {r['state']} ({PAPER[r['state']]}) | {fidelity_name(r)} ({periods(r)}) | {power(r)} | "
                     f"{verdict(r)}, {r['response_multiple']} T: {r['reason'].replace('|', '/')}{stopped} | {ratio} | "
                     f"{sum(r['cpu_time'].values()):.0f} | {r['measured']['date']} {r['measured']['time']} |")
    return lines + ["", "The ratio's interval combines the two relative half-widths in quadrature.", ""]


def load_results() -> list[dict]:
    rows = [json.loads(p.read_text()) for p in sorted(RESULTS.glob("*.json"))]
    return sorted(rows, key=lambda r: (r["state"], RANK.get(r["fidelity"], 9), r["run"]))


def pct(x, digits=3):
    return "n/a" if x is None or not np.isfinite(x) else f"{100 * x:.{digits}g} %"


def pm(r, form):
    """A share with its 95 % half-width, or 'n/a' where the window has no distribution."""
    v, h = r["share"][form], r["share_half_width"][form]
    if not np.isfinite(v):
        return "n/a"
    return f"{100 * v:.4g} ± {100 * h:.2g} %" if np.isfinite(h) else pct(v, 4)


def periods(r) -> str:
    return f"{r['transient_periods']}+{r['analysis_periods']}"


def power(r) -> str:
    p, h = r["input_power"], r["input_power_half_width"]
    return f"{p:.4g} ± {h:.2g} W ({pct(h / abs(p), 2)})" if np.isfinite(h) and p else f"{p:.4g} W"


def verdict(r) -> str:
    return ("converged" if r["converged"] else "steady") if r["steady"] else "not steady"


def cost(r) -> tuple[float, float]:
    return sum(r["cpu_time"].values()), r["wall_time"]["total"]


def fidelity_comparison(rows):
    """States run at fast and at a higher fidelity: what the fast preset gets wrong."""
    by = {}
    for r in rows:
        by.setdefault(r["state"], {})[r["fidelity"]] = r
    out = []
    for key, runs in by.items():
        hi = max(runs, key=RANK.get)
        if "fast" not in runs or hi == "fast":
            continue
        f, h = runs["fast"], runs[hi]
        both = f["steady"] and h["steady"]
        diff = lambda form: (f"{100 * (f['share'][form] - h['share'][form]):+.3g}" if both else "n/a")
        out.append(f"| {key} | fast ({periods(f)}) against {hi} ({periods(h)}) | "
                   f"{f['input_power'] / h['input_power']:.3g} | {diff('collision')} | {diff('acoustic')} | "
                   f"{f['sound_power_level'] - h['sound_power_level']:+.2g} | "
                   f"{f['heat_stored'] / h['heat_stored']:.3g} | {'yes' if both else 'no'} |")
    if not out:
        return []
    return ["## What the fast preset gets wrong", "",
            "States run at both fidelities: the fast preset's figure over (ratios) or minus (points, dB) the "
            "higher fidelity's; share differences only where both windows are steady.", "",
            "| state | runs | input power ratio | collision (pp) | acoustic (pp) | L_W (dB) | heat stored ratio | "
            "both steady |", "|---|---|---:|---:|---:|---:|---:|---|", *out, ""]


def generated_section(rows) -> list[str]:
    have = [r for r in rows if "generated" in r]
    if not have:
        return []
    out = ["## Sound generated and sound radiated", "",
           "The sound put into the air before any wall (the balls' impacts into the cup's air, and both faces "
           "of the walls the balls strike: `generated_energy` in acoustic.nc) against what reaches the room "
           "(docs/physics.md §6.8). Energies over the analysis window; rows "
           "whose run predates the generated/radiated ledger are left out"
           + (f" ({', '.join(sorted({r['state'] + ' ' + r['fidelity'] for r in rows if 'generated' not in r}))})"
              if len(have) < len(rows) else "") + ".", "",
           "| state | fidelity (periods) | generated, audible (J) | 20-50 kHz (J) | > 50 kHz (J) | above 20 kHz, "
           "of all generated | above 20 kHz, of the balls' own | generated audible / W_in | radiated / generated |",
           "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for r in have:
        g = r["generated"]
        made = g["audible"] + g["20_50k"] + g["above_50k"]
        sent = r["sound_audible"] + r["sound_20_50k"] + r["sound_above_50k"]
        out.append(f"| {r['state']} | {fidelity_name(r)} ({periods(r)}) | {g['audible']:.3g} | {g['20_50k']:.3g} | "
                   f"{g['above_50k']:.3g} | {pct(g['above_20k_fraction'])} | {pct(g['balls_above_20k_fraction'])} | "
                   f"{pct(g['audible_share'])} | {sent / made if made > 0 else float('nan'):.3g} |")
    return out + [""]


def write(rows):
    share_head = ("| state | drive | fidelity (periods) | input power | windows | collision | acoustic | "
                  "spring exchange | other | thermal (of collision) | closure | cost (CPU s) | note |\n"
                  "|---|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---|")
    share_lines = []
    for r in rows:
        f, g = r["drive"]
        note = r["share_reason"] or (r["reason"] if not r["converged"] else "")
        share_lines.append(
            f"| {r['state']} ({PAPER[r['state']]}) | {f:g} Hz, Γ {g:.3g} | {fidelity_name(r)} ({periods(r)}) | "
            f"{power(r)} | {verdict(r)}, {r['response_multiple']} T | " + " | ".join(pm(r, x) for x in FORMS)
            + f" | {pct(r['thermal_share'])} | {r['closure_relative']:.1e} | {cost(r)[0]:.0f} | "
            + note.replace("|", "/") + " |")
    missing = [k for k in CASES if k not in {r["state"] for r in rows}]
    measured = sorted({(r["measured"]["date"], r["measured"]["commit"]) for r in rows})
    lines = [
        "# Energy distribution of the paper's five states",
        "",
        stamp("bench/energy_distribution.py") + " The rows are rebuilt from the committed result files "
        "in bench/results/energy_distribution/, each measured on: "
        + "; ".join(f"{d} at {c}" for d, c in measured) + " (per row in its file).",
        "",
        "cases/state_*.toml: 557 g of 2 mm steel balls (17,048) in the paper's closed PMMA cup, physics dem + "
        "thermal + acoustic, 2 h of heat. Periods are transient + analysis; `auto` windows run until the bed "
        "is steady and then until the 95 % interval of ⟨P_in⟩ is within 2 % (docs/physics.md, \"Steady state, "
        "detected\"). `windows` says whether the window was steady and converged, and its response period.",
        "",
        "The energy distribution (docs/physics.md §7, `coupling/analysis/share.py`): shares of the energy "
        "supplied (input work + energy released by the tangential springs), ± the 95 % half-width from batch "
        "means over response blocks; the rows sum to 1, `other` holds the stored-energy change and the closure "
        "residual (closure column: residual / input work). Thermal is the part of collision still stored as "
        "heat after 2 h (heat_stored / heat_generated), not a row. A window that is not steady, or whose input "
        "work is ≤ 0, has no distribution: n/a, with the reason in the note. Cost: CPU seconds of the DEM, "
        "sound and heat stages (settling excluded: beds are cached).",
        "",
        share_head, *share_lines, "",
    ]
    if missing:
        lines += [f"No result file yet for state{'s' if len(missing) > 1 else ''} {', '.join(missing)}: "
                  "run them with `--runs STATE:FIDELITY:auto:auto` (results are kept per run, so a study can "
                  "be spread over sessions).", ""]
    lines += [
        "## The paper's ratios", "",
        "cot φ (eq. 19, a loss factor that depends on the container mass), Q_A/Q (eq. 28) and Q_H/Q (eq. 36) "
        "against the paper's eq. 38 Q: ratios, not a distribution (`coupling/analysis/paper_ratios.py`).", "",
        "| state | fidelity (periods) | cot φ | Q_A / Q | Q_H / Q | Q / W_in |",
        "|---|---|---:|---:|---:|---:|",
        *(f"| {r['state']} | {fidelity_name(r)} ({periods(r)}) | {r['loss_factor']:.3g} | "
          f"{r['paper_acoustic_ratio']:.3g} | {r['paper_thermal_ratio']:.3g} | {r['paper_input_over_work']:.3g} |"
          for r in rows), "",
        "## Inputs, sound and heat", "",
        "| state | fidelity (periods) | input power (W) | eq. 15 (W) | stored change / W_in | sound, audible (J) | "
        "20-50 kHz (J) | > 50 kHz (J) | wall path share of sound | L_W (dB) | heat stored 2 h (J) | "
        "container τ (s) | wall time (s) | CPU (s) | measured |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
        *(f"| {r['state']} | {fidelity_name(r)} ({periods(r)}) | {r['input_power']:.4g} | {r['input_power_eq15']:.4g} | "
          f"{r['stored_over_work']:.3g} | {r['sound_audible']:.3g} | {r['sound_20_50k']:.3g} | "
          f"{r['sound_above_50k']:.3g} | {pct(r['wall_share_of_sound'])} | {r['sound_power_level']:.1f} | "
          f"{r['heat_stored']:.4g} | {r['thermal_time_constant']:.0f} | {cost(r)[1]:.0f} | {cost(r)[0]:.0f} | "
          f"{r['measured']['date']}, {r['measured']['commit']} |" for r in rows), "",
        "Sound energies are over the analysis window, radiated to the room (particles path through the "
        # files made before rows kept the wall model were all plate (the default then)
        f"wall's mass law, wall path from the {' and '.join(sorted({r.get('wall_model', 'plate') for r in rows}))} "
        "wall model); `acoustic.nc` holds the spectra, L_W per band and "
        "path, and the microphone levels. Wall times are on a shared machine; CPU times are what the run "
        "itself cost.", "",
    ]
    lines += generated_section(rows)
    lines += fidelity_comparison(rows)
    lines += partial_section(rows, load_partials(rows))
    DOC.write_text("\n".join(lines) + "\n")
    if README.exists():
        text = README.read_text()
        if MARK[0] in text and MARK[1] in text:
            head, rest = text.split(MARK[0], 1)
            _, tail = rest.split(MARK[1], 1)
            best = {}
            for k, r in enumerate(rows):  # the README shows each state at its best run
                score = (r["steady"] + r["converged"], RANK.get(r["fidelity"], 0))
                if r["state"] not in best or score > best[r["state"]][0]:
                    best[r["state"]] = (score, k)
            table = "\n".join([share_head, *(share_lines[best[s][1]] for s in sorted(best))])
            README.write_text(head + MARK[0] + "\n" + table + "\n" + MARK[1] + tail)
    print(DOC.read_text())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default=None, help="comma-separated STATE:FIDELITY:TRANSIENT:ANALYSIS "
                    f"('' to run nothing and rebuild the page from the result files; default {DEFAULT_RUNS}, "
                    "or nothing with --ingest or --partial)")
    ap.add_argument("--ingest", nargs="*", default=[], type=Path, help="finished run folders of state cases")
    ap.add_argument("--made-at", help="the commit the ingested folders were run at (the manifest does not say)")
    ap.add_argument("--partial", default="", help="STATE:FIDELITY:TRANSIENT:ANALYSIS of a run still going: keep "
                    "its window so far from its checkpoint")
    ap.add_argument("--checkpoint", type=Path, help="the --partial run's checkpoint, where it is not under out/")
    args = ap.parse_args(argv)
    if args.runs is None:  # reading a run folder or a checkpoint must not start the default runs
        args.runs = "" if (args.ingest or args.partial) else DEFAULT_RUNS
    for spec in filter(None, args.runs.split(",")):
        key, fidelity, transient, analysis = spec.split(":")
        save(run(key, fidelity, transient, analysis))
    for d in args.ingest:
        print("ingested", save(ingest(d, args.made_at)))
    if args.partial:
        print("partial", save_partial(partial(*args.partial.split(":"), checkpoint_file=args.checkpoint)))
    write(load_results())


if __name__ == "__main__":
    main()

"""The paper's Fig. 7: the energy distribution against particle size at 557 g, all three physics.

    python bench/fig7_sweep.py [--sizes 5,4,3] [--force] [--reuse-2mm] [--probe 1:2[:0.02]]

The points are those of cases/fig7_sweep.toml (304 steel balls of 1-5 mm, always 557 g, in
the closed PMMA cup at state e's drive, 100 Hz, Γ 6), each run at fidelity "fast" with
``drive.transient_periods = "auto"`` and ``drive.analysis_periods = "auto"`` (until the bed is
steady, then until the 95 % interval of <P_in> is within ``convergence.tolerance``), physics
dem + thermal + acoustic: the setting of bench/energy_distribution.py's rows.

Every size leaves one small result file, bench/results/fig7/d<mm>mm_fast_auto_auto.json (the
numbers docs/fig7.md shows, with the date, machine and commit it was measured on), which is
committed: the page is rebuilt from every result file there (``--sizes ""`` runs nothing), so
the sweep resumes from committed state and a later session adds the sizes still missing; a size
whose result file exists is not run again unless ``--force``. A run
killed part-way continues from its checkpoint in out/fig7/ (coupling.pipeline.run_case).

``--reuse-2mm`` takes the 2 mm point from bench/results/energy_distribution/e_fast_auto_auto.json:
the 2 mm point of the sweep resolves to the same case as state e (checked here, case name
aside), so that run is this point; its file has no cot φ interval (the run folder is not here),
and its state measures come from the classifier study's shorter run of that bed. ``--sizes 2``
runs it again instead; the page then compares the two.

``--probe D:P[:SETTLE]`` measures the cost of size D mm: the lattice settled for SETTLE s (default
0.02, not the full 0.3 s), then P drive periods of DEM alone (fixed windows), and stores the CPU
seconds per period in bench/results/fig7/probe_d<mm>mm.json. The page projects from it the cost
of a steady window (the period counts of the sizes run, scaled by the probe / full-run ratio of a
size that has both).

The paper's Fig. 7 plots its own ratios per size (collision α_c = cot φ, eq. 19; acoustic
α_a = Q_A/Q, eq. 28; thermal α_h = Q_H/Q, eq. 36, with Q the eq. 38 input energy), so the page
shows those beside the ledger's distribution (docs/physics.md §7). cot φ's 95 % interval is
computed here from the window's response blocks (the impedance head applied to each block).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._provenance import commit, machine, stamp  # noqa: E402
from bench._results import save_json  # noqa: E402
from coupling import sweep as sweep_mod  # noqa: E402
from coupling.case import load_case  # noqa: E402
from coupling.output.cf import number, text  # noqa: E402
from coupling.pipeline import recorded_case_matches, run_case  # noqa: E402

SWEEP = ROOT / "cases" / "fig7_sweep.toml"
OUT = ROOT / "out" / "fig7"
RESULTS = ROOT / "bench" / "results" / "fig7"
STATE_E = ROOT / "bench" / "results" / "energy_distribution" / "e_fast_auto_auto.json"
STATE_STUDY = ROOT / "bench" / "results" / "vibration_states" / "e17k_100_6_fast.json"
DOC = ROOT / "docs" / "fig7.md"
SETTLE_TIME = 0.3  # s, the schema's dem.settle_time default: what a full run settles for
FIDELITY = "fast"
WINDOWS = ("auto", "auto")
# the committed results were made with the plate wall model (the default until modal took over)
WALL_MODEL = "plate"
EXTRA = ['drive.transient_periods="auto"', 'drive.analysis_periods="auto"', 'case.physics=["dem", "thermal", "acoustic"]',
         f'acoustic.wall_model="{WALL_MODEL}"']
RANK = {"fast": 0, "standard": 1, "reference": 2}
FORMS = ("collision", "acoustic", "air_drag", "spring_exchange", "other")
MEASURES = ("shaking_strength", "flight_fraction", "lift", "lift_over_amplitude", "enduring_coordination",
            "packing_half_period", "ke_top_ratio", "period_multiple")


def points(fidelity: str = FIDELITY) -> dict:
    """{diameter in mm: the sweep point's case at ``fidelity`` and this page's windows}."""
    sw = sweep_mod.load_sweep(SWEEP)
    key = next(a.key for a in sw.axes if a.key == "particles.diameter")
    out = {}
    for p in sw.points:
        d = float(p.values[0])
        case = load_case(sw.base, [*sw.settings, f"{key}={d!r}", f'case.fidelity="{fidelity}"', *EXTRA,
                                   f"case.name={json.dumps(p.name)}"])
        out[round(d * 1e3, 3)] = case
    return out


def label(mm: float) -> str:
    return f"d{mm:g}mm".replace(".", "p")


def out_dir(case) -> Path:
    """out/fig7/ for the fast runs, out/fig7/<fidelity>/ for the others (one name per sweep point)."""
    return OUT if case.fidelity == FIDELITY else OUT / case.fidelity


def run_dir(case) -> Path:
    return out_dir(case) / case.name


def run(case) -> Path:
    d = run_dir(case)
    mf = d / "manifest.json"
    if not (mf.exists() and json.loads(mf.read_text()).get("status") == "ok"
            and recorded_case_matches(json.loads(mf.read_text()).get("case"), case)):
        made_at = commit()
        t0 = time.perf_counter()
        run_case(case, out_dir(case), progress=False, resume=True)
        print(f"{case.name}: {time.perf_counter() - t0:.0f} s wall", flush=True)
        # the manifest records no commit; kept beside the run folder, not in it (the run owns it)
        made_at_file(case).write_text(json.dumps({"commit": made_at, "machine": machine()}))
    return d


def made_at_file(case) -> Path:
    return out_dir(case) / f"{case.name}.made_at.json"


def cot_phi_interval(d: Path, case, energy: xr.Dataset) -> tuple[float, int]:
    """95 % half-width of cot φ from batch means over the window's response blocks (the
    impedance head of coupling.analysis.vibration applied to each block; batches as for every
    other interval, coupling.analysis.intervals.mean_interval), and the block count."""
    from coupling.analysis.intervals import mean_interval
    from coupling.analysis.vibration import response_variables

    dem = xr.load_dataset(d / "dem.nc")
    t0, t1 = float(energy.window_start), float(energy.window_end)
    f = case.drive.frequency
    s = dem.sel(time=slice(t0 - 1e-9, t1 + 1e-9))
    n_periods = int(round((t1 - t0) * f))
    spp = (s.sizes["time"] - 1) // n_periods if n_periods else 0
    m = max(int(number(energy, "response_period_multiple", 1)), 1)
    blocks = n_periods // m
    if blocks < 5 or spp < 4:
        return float("nan"), blocks
    start = n_periods - blocks * m  # the last whole blocks, as coupling.analysis.blocks takes them
    vals = []
    for b in range(blocks):
        i0 = (start + b * m) * spp
        blk = s.isel(time=slice(i0, i0 + m * spp + 1))
        var, _ = response_variables(blk, container_mass=case.container.mass, frequency=f, samples_per_period=spp,
                                    gravity=case.dem.gravity, bed_mass=case.particles.total_mass,
                                    ledger_input_power=float(energy.input_power))
        vals.append(float(var["loss_factor"][1]))
    return mean_interval(vals).half_width, blocks


def result(d: Path, mm: float, case) -> dict:
    """The numbers the page shows, from a finished run folder."""
    e, a = xr.load_dataset(d / "energy.nc"), xr.load_dataset(d / "acoustic.nc")
    m = json.loads((d / "manifest.json").read_text())
    be = a.band_energy
    w_in = float(e.input_work)
    half_cot, blocks = cot_phi_interval(d, case, e)
    measures = {k: float(number(e, f"state_{k}", np.nan)) for k in MEASURES}
    mf = made_at_file(case)
    made_at = (json.loads(mf.read_text()) if mf.exists()
               else {"commit": "not recorded", "machine": "not recorded"})
    return {
        "diameter_mm": mm, "run": f"{case.fidelity}_{WINDOWS[0]}_{WINDOWS[1]}", "source": "this sweep",
        "particles": int(case.particles.count), "fidelity": m["case"]["fidelity"],
        "drive": [m["case"]["drive"]["frequency"], m["case"]["drive"]["gamma"]],
        "state": text(e, "vibration_state", "?"),
        "measures": measures,
        "steady": int(number(e, "steady", 0)), "converged": int(number(e, "converged", 0)),
        "reason": text(e, "steady_reason"), "share_reason": str(e.attrs.get("share_reason", "")),
        "transient_periods": int(number(e, "transient_periods", -1)),
        "analysis_periods": int(number(e, "analysis_periods", -1)),
        "response_multiple": int(number(e, "response_period_multiple", 0)),
        "input_power": float(e.input_power),
        "input_power_half_width": float(number(e, "input_power_half_width", np.nan)),
        "share": {f: float(e.share.sel(form=f)) for f in FORMS if f in e.share.form},
        "share_half_width": {f: float(e.share_half_width.sel(form=f)) for f in FORMS if f in e.share.form},
        "thermal_share": float(number(e, "thermal_share", np.nan)),
        "closure_relative": float(e.closure_relative),
        "loss_factor": float(number(e, "loss_factor", np.nan)), "loss_factor_half_width": half_cot,
        "loss_factor_blocks": blocks, "dynamic_mass": float(number(e, "dynamic_mass", np.nan)),
        "input_power_eq15": float(number(e, "input_power_eq15", np.nan)),
        "paper_acoustic_ratio": float(number(e, "paper_acoustic_ratio", np.nan)),
        "paper_thermal_ratio": float(number(e, "paper_thermal_ratio", np.nan)),
        "paper_input_over_work": float(e.input_energy_paper) / w_in if w_in else np.nan,
        "sound_audible": float(be.isel(band=1).sum()), "sound_above_20k": float(be.isel(band=slice(2, None)).sum()),
        "wall_time": m["wall_time"], "cpu_time": m.get("cpu_time", {}),
        "settle": m.get("settle", {}),
        "measured": {"date": time.strftime("%Y-%m-%d", time.gmtime((d / "manifest.json").stat().st_mtime)),
                     **made_at},
    }


def from_state_e(case) -> dict:
    """The 2 mm point from state e's result file, after checking that the two cases are the
    same (case name aside). That file has no state measures; they are taken from the classifier
    study's run of the same bed and drive (bench/results/vibration_states/e17k_100_6_fast.json,
    a shorter window), labelled by today's classifier."""
    from coupling.analysis.states import classify

    state = load_case(ROOT / "cases" / "state_e_gas_like.toml", [f'case.fidelity="{FIDELITY}"', *EXTRA])
    if not recorded_case_matches(dict(state.to_dict(), name=case.name), case):
        raise SystemExit("--reuse-2mm: state e's case differs from the sweep's 2 mm point; run it instead")
    r = json.loads(STATE_E.read_text())
    study = json.loads(STATE_STUDY.read_text())
    return {
        "diameter_mm": 2.0, "run": r["run"], "particles": int(case.particles.count),
        "source": f"`{STATE_E.relative_to(ROOT).as_posix()}` (state e: the same case); state measures from "
                  f"`{STATE_STUDY.relative_to(ROOT).as_posix()}` ({study['transient_periods']} + "
                  f"{study['analysis_periods']} periods)",
        "fidelity": r["fidelity"], "drive": r["drive"], "state": classify(study["metrics"]),
        "measures": {k: float(study["metrics"].get(k, np.nan)) for k in MEASURES},
        **{k: r[k] for k in ("steady", "converged", "reason", "share_reason", "transient_periods",
                             "analysis_periods", "response_multiple", "input_power", "input_power_half_width",
                             "share", "share_half_width", "thermal_share", "closure_relative", "loss_factor",
                             "paper_acoustic_ratio", "paper_thermal_ratio", "paper_input_over_work",
                             "sound_audible", "wall_time", "cpu_time", "measured")},
        "loss_factor_half_width": float("nan"), "loss_factor_blocks": 0,
        "sound_above_20k": r["sound_20_50k"] + r["sound_above_50k"],
    }


def probe(mm: float, periods: int, settle: float) -> dict:
    """CPU seconds per drive period of size ``mm``: DEM only, a short settle, fixed windows
    (1 transient period + the rest analysis). The bed is not settled, so this is the cost per
    period of a loose bed being shaken, not of its steady window."""
    c = load_case(SWEEP.parent / "state_e_gas_like.toml",
                  [*sweep_mod.load_sweep(SWEEP).settings, f"particles.diameter={mm * 1e-3!r}",
                   f'case.fidelity="{FIDELITY}"', 'case.physics=["dem"]', "drive.transient_periods=1",
                   f"drive.analysis_periods={periods - 1}", f"dem.settle_time={settle!r}",
                   f'case.name="fig7_probe_{label(mm)}"'])
    t0, w0 = time.process_time(), time.perf_counter()
    res = run_case(c, OUT, progress=False, resume=False)
    cpu_all, wall_all = time.process_time() - t0, time.perf_counter() - w0
    m = res.manifest
    driven = sum(m.get("cpu_time", {}).get(k, 0.0) for k in ("transient", "analysis"))
    return {"diameter_mm": mm, "particles": int(c.particles.count), "periods": periods, "settle_time": settle,
            "time_step": float(c.dem.time_step), "steps_per_period": 1.0 / (c.drive.frequency * c.dem.time_step),
            "cpu_per_period": driven / periods, "cpu_total": cpu_all, "wall_total": wall_all,
            "cpu_time": m.get("cpu_time", {}), "wall_time": m.get("wall_time", {}),
            "measured": {"date": time.strftime("%Y-%m-%d", time.gmtime()), "machine": machine(), "commit": commit()}}


def save(res: dict, name: str) -> Path:
    return save_json(RESULTS / f"{name}.json", res)


def load_results() -> tuple[list[dict], list[dict]]:
    """(size rows by diameter, cost probes) from the committed result files."""
    rows, probes = [], []
    for p in sorted(RESULTS.glob("*.json")):
        r = json.loads(p.read_text())
        r["file"] = p.relative_to(ROOT).as_posix()
        (probes if p.name.startswith("probe_") else rows).append(r)
    return (sorted(rows, key=lambda r: (r["diameter_mm"], RANK.get(r["fidelity"], 9))),
            sorted(probes, key=lambda r: r["diameter_mm"]))


def size(r) -> str:
    """A row's size, with its fidelity where it is not the page's."""
    return f"{r['diameter_mm']:g} mm" + ("" if r["fidelity"] == FIDELITY else f" ({r['fidelity']})")


def fin(x) -> bool:
    return x is not None and isinstance(x, (int, float)) and math.isfinite(x)


def pm(v, h, scale=100.0, unit=" %", digits=4) -> str:
    if not fin(v):
        return "n/a"
    return f"{scale * v:.{digits}g} ± {scale * h:.2g}{unit}" if fin(h) else f"{scale * v:.{digits}g}{unit}"


def windows(r) -> str:
    w = ("converged" if r["converged"] else "steady") if r["steady"] else "not steady"
    why = "; ".join(x for x in (r.get("reason"), r.get("share_reason")) if x).replace("|", "/")
    return w + (f" ({why})" if why else "") + f", {r['response_multiple']} T"


def cpu(r) -> float:
    return sum(r["cpu_time"].values())


def driven_per_period(r) -> float:
    """CPU seconds of the driven DEM (transient and analysis) per drive period of a full run."""
    return (r["cpu_time"].get("transient", 0.0) + r["cpu_time"].get("analysis", 0.0)) / (
        r["transient_periods"] + r["analysis_periods"])


def trend(rows, value, half) -> str:
    """How a quantity (``value(row)``, 95 % half-width ``half(row)``) changes from one steady
    size to the next: up, down or level within the intervals ('up?' / 'down?': neither side has one)."""
    st = [r for r in rows if r["steady"] and fin(value(r))]
    out = []
    for a, b in zip(st, st[1:]):
        d = value(b) - value(a)
        hw = [x for x in (half(a), half(b)) if fin(x)]
        # with one side's interval unknown, the other side's alone is a lower bound on the step's
        h = math.hypot(*hw) if len(hw) == 2 else (hw[0] if hw else float("nan"))
        word = "level" if fin(h) and abs(d) <= h else ("up" if d > 0 else "down") + ("" if fin(h) else "?")
        out.append(f"{a['diameter_mm']:g}→{b['diameter_mm']:g} mm {word}")
    return ", ".join(out) or "fewer than two steady sizes"


def form(name):
    return (lambda r: r["share"][name]), (lambda r: r["share_half_width"][name])


COT = (lambda r: r["loss_factor"]), (lambda r: r["loss_factor_half_width"])


def projection(probe, rows, calibration=None, case=None) -> str:
    """The cost of a steady window at a probed size: its measured CPU s per period times the
    periods the steady sizes needed, plus the full settle at the probe's measured rate.
    ``calibration``: (size, probe / full-run cost per period there), to correct for a probe's
    loose bed costing other than a steady one; ``case``: the size's case, for the estimated
    (not measured) sound and heat stages of coupling.case.run_cost."""
    st = [r for r in rows if r["steady"]]
    if not st:
        return "no steady size to take period counts from"
    n = [r["transient_periods"] + r["analysis_periods"] for r in st]
    settle_cpu = probe["cpu_total"] - sum(probe["cpu_time"].values())
    settle_full = settle_cpu * SETTLE_TIME / probe["settle_time"]
    per = probe["cpu_per_period"]
    lo, hi = min(n) * per, max(n) * per
    heat = [r["cpu_time"].get("heat", 0.0) + r["cpu_time"].get("acoustic", 0.0) for r in st]
    text = (f"{per:.0f} CPU s per period × {min(n)}–{max(n)} periods (the auto windows of the sizes run; this "
            "size's own may differ) = "
            f"{lo / 3600:.2g}–{hi / 3600:.2g} CPU-h of driven DEM")
    if calibration:
        size, ratio = calibration
        text += (f" (÷ {ratio:.2f}, the probe / full-run ratio at {size:g} mm: "
                 f"{lo / ratio / 3600:.2g}–{hi / ratio / 3600:.2g} CPU-h)")
    settled = [r["settle"]["soft"]["time"] + r["settle"]["stiff"]["time"] for r in st
               if "soft" in r.get("settle", {}) and "stiff" in r["settle"]]
    text += (f", plus a settle of at most {SETTLE_TIME:g} s (it stops at its tolerance"
             + (f": the sizes run settled in {min(settled):.2g}–{max(settled):.2g} s" if settled else "")
             + f") at the probe's rate of settling and setting up ≈ {settle_full / 3600:.2g} CPU-h at most (once: "
             f"the settled bed is cached), plus sound and heat (measured: at most {max(heat):.0f} CPU s at the "
             "sizes run")
    if case is not None:
        from coupling.case.run_cost import run_cost
        est = run_cost(case)
        text += (f"; estimated by coupling.case.run_cost for this size, not measured: heat "
                 f"{est.get('heat', 0) / 60:.2g} CPU-min, sound at most {est.get('sound', 0) / 60:.2g} CPU-min")
    return text + ")"


def two_mm_note(rows) -> str:
    """Where the 2 mm row (state e's bed) comes from, and how it compares with state e's own run
    when this sweep ran it again."""
    r = next((x for x in rows if x["diameter_mm"] == 2.0), None)
    if r is None:
        return "The 2 mm point is state e's bed; `--reuse-2mm` takes it from state e's result file."
    if r["source"] != "this sweep":
        return ("The 2 mm point is state e's bed: its row is state e's run "
                f"(`{STATE_E.relative_to(ROOT).as_posix()}`), whose case is the sweep's 2 mm point (checked, case "
                "name aside); its state measures come from the classifier study's shorter run of the same bed "
                f"(`{STATE_STUDY.relative_to(ROOT).as_posix()}`).")
    if not STATE_E.exists():
        return "The 2 mm point is state e's bed, run here."
    e = json.loads(STATE_E.read_text())
    return ("The 2 mm point is state e's bed, run here again (its state measures and cot φ's interval need the "
            f"run folder); state e's own run of the same case (`{STATE_E.relative_to(ROOT).as_posix()}`, "
            f"{e['measured']['commit']}) gave ⟨P_in⟩ = {e['input_power']:.4g} ± {e['input_power_half_width']:.2g} W, "
            f"cot φ {e['loss_factor']:.3g}, acoustic {100 * e['share']['acoustic']:.4g} %, thermal of collision "
            f"{100 * e['thermal_share']:.3g} % in {e['transient_periods']}+{e['analysis_periods']} periods; this run: "
            f"{r['input_power']:.4g} ± {r['input_power_half_width']:.2g} W, cot φ {r['loss_factor']:.3g}, acoustic "
            f"{100 * r['share']['acoustic']:.4g} %, thermal {100 * r['thermal_share']:.3g} % in "
            f"{r['transient_periods']}+{r['analysis_periods']}.")


def write(rows, probes) -> None:
    cases = points()
    fast = [r for r in rows if r["fidelity"] == FIDELITY]
    have = {r["diameter_mm"] for r in fast}
    head = ("| d | N | source | periods (T+A) | ⟨P_in⟩ | windows | collision | acoustic | other | thermal "
            "(of collision) | closure | CPU s |\n|---:|---:|---|---|---:|---|---:|---:|---:|---:|---:|---:|")
    share_lines = [
        f"| {size(r)} | {r['particles']:,} | {'this sweep' if r['source'] == 'this sweep' else 'state e'} | "
        f"{r['transient_periods']}+{r['analysis_periods']} | "
        f"{r['input_power']:.4g} ± {r['input_power_half_width']:.2g} W | {windows(r)} | "
        + " | ".join(pm(r["share"].get(f), r["share_half_width"].get(f)) for f in ("collision", "acoustic", "other"))
        + f" | {100 * r['thermal_share']:.3g} % | {r['closure_relative']:.1e} | {cpu(r):.0f} |" for r in rows]
    paper_lines = [
        f"| {size(r)} | {pm(r['loss_factor'], r['loss_factor_half_width'], 1, '', 3)}"
        f"{'' if r['loss_factor_blocks'] else ' (no interval: the run folder was not kept)'} | "
        f"{r.get('input_power_eq15', float('nan')):.4g} | {1e3 * r.get('dynamic_mass', float('nan')):.4g} | "
        f"{r['paper_acoustic_ratio']:.3g} | "
        f"{r['paper_thermal_ratio']:.3g} | {r['paper_input_over_work']:.3g} |" for r in rows]
    m = lambda r, k, f=".3g": format(r["measures"][k], f) if fin(r["measures"].get(k)) else "n/a"
    state_lines = [
        f"| {size(r)} | {r['state']} | {m(r, 'shaking_strength')} | {m(r, 'flight_fraction', '.2f')} | "
        f"{m(r, 'lift_over_amplitude')} | {m(r, 'lift')} | {m(r, 'enduring_coordination')} | "
        f"{m(r, 'packing_half_period')} | {m(r, 'ke_top_ratio')} | {m(r, 'period_multiple', '.0f')} |" for r in rows]
    measured = sorted({(r["measured"]["date"], r["measured"]["commit"]) for r in rows})
    lines = [
        "# The paper's Fig. 7: energy distribution against particle size", "",
        stamp("bench/fig7_sweep.py") + " The rows are rebuilt from the committed result files in "
        "bench/results/fig7/, each measured on: " + "; ".join(f"{d} at {c}" for d, c in measured)
        + " (per row in its file, with the machine).", "",
        "`cases/fig7_sweep.toml`: 557 g of 304 steel balls of one diameter in the paper's closed PMMA cup "
        f"(Φ72 mm × 37.5 mm), driven at state e's 100 Hz, Γ 6; physics dem + thermal + acoustic ({WALL_MODEL} wall "
        "model), 2 h of heat; "
        "fidelity fast with `auto` windows (until steady, then until the 95 % interval of ⟨P_in⟩ is within "
        "2 %), the setting of docs/energy_distribution.md. The paper's Fig. 7 has 1, 2, 3, 4 and 5 mm (no "
        "1.5 mm). " + two_mm_note(fast) + " Rows marked with another fidelity check the fast preset; the "
        "trend is read on the fast rows.", "",
        "## The ledger's distribution", "",
        "Shares of the energy supplied over the analysis window, ± the 95 % half-width from batch means over "
        "response blocks (docs/physics.md §7); `other` is the stored-energy change and the closure residual. "
        + ("The air-drag and spring-exchange rows, not shown, are 0 at every size (air drag off; the springs "
           "released energy). " if all(r["share"].get(k, 0.0) == 0.0 for r in rows for k in ("air_drag", "spring_exchange"))
           else "Air drag and spring exchange are in the result files. ")
        + "Thermal: the part of collision still stored as heat after 2 h, not a row. CPU s: the "
        "driven DEM, sound, heat and writing (settling excluded: beds are cached).", "",
        head, *share_lines, "",
        "## The paper's quantities", "",
        "What the paper's Fig. 7 plots per size is its own 'proportion of energy consumption': the collision "
        "share α_c = cot φ (eq. 19, a loss factor of the shaker force against the container's velocity, "
        "which depends on the container's mass, here the same cup at every size), the acoustic share "
        "α_a = Q_A/Q (eq. 28) and the thermal share α_h = Q_H/Q (eq. 36), both over its eq. 38 Q (the bed's "
        "mean kinetic energy per period summed over periods; Q / W_in is its ratio to the work the shaker "
        "does). These are ratios, not a distribution (docs/physics.md §7, §10). cot φ's 95 % half-width: "
        "batch means of the impedance head applied to each response block of the window "
        "(`cot_phi_interval`); α_a and α_h have none.", "",
        "cot φ = P_in / (ω · ½ m |V|²) with m the dynamic mass (eq. 18): at one drive |V| is the same at every "
        "size, so cot φ follows the eq. 15 input power over the dynamic mass; both are shown. The dynamic mass is "
        f"that of cup and bed together (the shaker force moves both; cup {points()[5.0].container.mass * 1e3:.1f} g, "
        "bed 557 g): under the cup's own mass, the bed's force on the cup at the drive frequency is in phase "
        "with the cup's acceleration, so the bed helps the shaker move the cup.", "",
        "| d | α_c = cot φ | eq. 15 P_in (W) | dynamic mass (g) | α_a = Q_A / Q | α_h = Q_H / Q | Q / W_in |",
        "|---:|---:|---:|---:|---:|---:|---:|",
        *paper_lines, "",
        "## Vibration states", "",
        "Label and measures from `coupling/analysis/states.py` (docs/vibration_states.md): S = (Aω)²/(g d), "
        "the flight fraction of the centre of mass, its lift per period over A and in diameters, the lasting "
        "(enduring) contacts per particle, the packing fraction and the top tenth's kinetic energy ratio at "
        "0.5 T (the paper's Fig. 2 measure), and the response period.", "",
        "| d | state | S | flight | lift / A | lift / d | enduring coordination | packing at 0.5 T | KE top / bed | "
        "period (T) |", "|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|", *state_lines, "",
    ]
    lines += ["## Against the paper's Fig. 7", "", *reading(fast), *fidelity_check(rows), ""]
    missing = [mm for mm in sorted(cases) if mm not in have]
    lines += ["## What is missing", ""]
    if missing:
        lines.append("No result file yet for " + ", ".join(f"{mm:g} mm ({cases[mm].particles.count:,} balls)"
                                                           for mm in missing)
                     + ": `--sizes D` runs one (one result file per size; a killed run resumes from its "
                     "checkpoint in out/fig7/).")
    by_size = {r["diameter_mm"]: r for r in rows}
    calib = next(((p["diameter_mm"], p["cpu_per_period"] / driven_per_period(by_size[p["diameter_mm"]]))
                  for p in probes if by_size.get(p["diameter_mm"], {}).get("source") == "this sweep"), None)
    for p in probes:
        full = by_size.get(p["diameter_mm"])
        if full is not None and full["source"] == "this sweep":
            per = driven_per_period(full)
            lines.append(f"- {p['diameter_mm']:g} mm, the probe against the full run: {p['cpu_per_period']:.3g} CPU s "
                         f"per period in the probe, {per:.3g} in the full run's driven DEM (probe / run = "
                         f"{p['cpu_per_period'] / per:.2f}; the full run also records the collisions for the sound and "
                         f"the contacts for the heat, the probe runs the DEM alone on a bed "
                         f"{p['settle_time']:g} s after pouring); `{p['file']}`.")
            continue
        lines.append(
            f"- {p['diameter_mm']:g} mm, cost measured: {p['particles']:,} balls, {p['steps_per_period']:.0f} steps "
            f"per period (dt {p['time_step']:.3g} s), DEM only, {p['settle_time']:g} s settle + {p['periods']} "
            f"periods: {p['cpu_per_period']:.0f} CPU s per period (a loose, just-poured bed; "
            f"{p['cpu_total']:.0f} CPU s and {p['wall_total']:.0f} s wall in all, "
            f"{p['measured']['date']} at {p['measured']['commit']}, `{p['file']}`). Projected to a steady window: "
            + projection(p, fast, calib, cases.get(p['diameter_mm'])) + ".")
    lines += [
        "- One drive only (100 Hz, Γ 6): the paper's Fig. 7 is measured 'under different reduced accelerations "
        "and frequencies'; add `drive.frequency` / `drive.gamma` axes to the sweep file for those.",
        "- The fast preset softens contacts 100×; docs/fidelity.md says what that costs in accuracy on the "
        "2 mm bed; " + (("checked here at " + ", ".join(size(r) for r in rows if r["fidelity"] != FIDELITY)
                         + " only (above)") if any(r["fidelity"] != FIDELITY for r in rows)
                        else "no size here was run at a higher fidelity") + ".", ""]
    DOC.write_text("\n".join(lines) + "\n")
    print(DOC.read_text())


def fidelity_check(rows) -> list[str]:
    """Sizes run at fast and at a higher fidelity: the paper's cot φ and the ledger's acoustic share at both."""
    out = []
    for mm in sorted({r["diameter_mm"] for r in rows}):
        at = {r["fidelity"]: r for r in rows if r["diameter_mm"] == mm and r["steady"]}
        for hi in (f for f in at if f != FIDELITY):
            if FIDELITY not in at:
                continue
            f, h = at[FIDELITY], at[hi]
            out.append(f"- Fidelity check at {mm:g} mm, fast against {hi}: cot φ "
                       f"{pm(f['loss_factor'], f['loss_factor_half_width'], 1, '', 3)} against "
                       f"{pm(h['loss_factor'], h['loss_factor_half_width'], 1, '', 3)}; ⟨P_in⟩ {f['input_power']:.4g} "
                       f"against {h['input_power']:.4g} W; acoustic {pm(f['share']['acoustic'], f['share_half_width']['acoustic'])} "
                       f"against {pm(h['share']['acoustic'], h['share_half_width']['acoustic'])}; state {f['state']} "
                       f"against {h['state']}; CPU {cpu(f):.0f} against {cpu(h):.0f} s.")
    for hi in sorted({r["fidelity"] for r in rows} - {FIDELITY}):
        at = [r for r in rows if r["fidelity"] == hi]
        if sum(r["steady"] for r in at) >= 2:
            out.append(f"- At {hi} fidelity, cot φ from size to size: {trend(at, *COT)}.")
    return out


def reading(rows) -> list[str]:
    """The page's reading of the rows against the paper's Fig. 7 claim."""
    st = [r for r in rows if r["steady"]]
    if len(st) < 2:
        return ["Fewer than two sizes have steady windows: no trend to read."]
    cot = ", ".join(f"{r['diameter_mm']:g} mm {pm(r['loss_factor'], r['loss_factor_half_width'], 1, '', 3)}" for r in st)
    coll = ", ".join(f"{r['diameter_mm']:g} mm {pm(r['share']['collision'], r['share_half_width']['collision'])}" for r in st)
    return [
        "The paper: \"when the size of the granular assembly increases, the collision between the granular "
        "assembly is more likely to occur, so that the collision energy consumption and the proportion of "
        "other energy consumption forms due to collision friction also increase accordingly\"; and for small "
        "balls \"the collision friction effect inside the granular assembly is not obvious, so the proportion "
        "of energy consumption such as collision energy consumption is not high\". The figure itself is not in "
        "the text graindamp has of the paper (its caption only), so only the direction of the trend can be "
        "compared, not its values; docs/paper_claims.md (claim 6) gives the verdict from these result files.", "",
        f"- The paper's quantity, α_c = cot φ, over the steady sizes: {cot}. From size to size: "
        f"{trend(st, *COT)}.",
        f"- The ledger's collision share: {coll}; from size to size: "
        f"{trend(st, *form('collision'))}. At a steady window every joule the shaker "
        "puts in leaves through the contacts but for the sound, so this share is 1 within its interval at "
        "every size and cannot grow: the claim can only be read on the paper's own ratio.",
        f"- The acoustic share (ledger) from size to size: {trend(st, *form('acoustic'))}; "
        "α_a = Q_A/Q: " + ", ".join(f"{r['diameter_mm']:g} mm {r['paper_acoustic_ratio']:.3g}" for r in st) + ".",
        "- Thermal (of collision, after 2 h): " + ", ".join(f"{r['diameter_mm']:g} mm {100 * r['thermal_share']:.3g} %"
                                                           for r in st) + ".",
        "- Vibration states: " + ", ".join(f"{r['diameter_mm']:g} mm {r['state']}" for r in st)
        + "; flight fraction " + spread(st, "flight_fraction", ".2f") + ", lift / A " + spread(st, "lift_over_amplitude")
        + ", lasting contacts per particle " + spread(st, "enduring_coordination") + ", S "
        + spread(st, "shaking_strength") + ".",
    ]


def spread(rows, key, fmt=".3g") -> str:
    v = [r["measures"][key] for r in rows if fin(r["measures"].get(key))]
    if not v:
        return "n/a"
    a, b = format(min(v), fmt), format(max(v), fmt)
    return a if a == b else f"{a}–{b}"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="5,4,3", help="comma-separated diameters in mm to run ('' for none)")
    ap.add_argument("--fidelity", default=FIDELITY, choices=sorted(RANK),
                    help="fidelity of the --sizes runs (the page's trend is read on fast; others check it)")
    ap.add_argument("--force", action="store_true", help="run a size again although its result file exists")
    ap.add_argument("--reuse-2mm", action="store_true", help="take 2 mm from state e's result file")
    ap.add_argument("--probe", action="append", default=[], help="D:P[:SETTLE], cost of P periods of DEM at D mm "
                    "after SETTLE s of settling (default 0.02)")
    args = ap.parse_args(argv)
    cases = points(args.fidelity)
    for s in filter(None, args.sizes.split(",")):
        mm = float(s)
        case = cases[mm]
        name = f"{label(mm)}_{args.fidelity}_auto_auto"
        if (RESULTS / f"{name}.json").is_file() and not args.force:
            # the committed result is the measurement; a fresh machine need not repeat it
            print(f"kept bench/results/fig7/{name}.json (--force runs it again)", flush=True)
            continue
        print("saved", save(result(run(case), mm, case), name), flush=True)
    if args.reuse_2mm:
        print("saved", save(from_state_e(points()[2.0]), f"{label(2.0)}_{FIDELITY}_auto_auto"))
    for spec in args.probe:
        mm, periods, settle = (spec.split(":") + ["0.02"])[:3]
        print("saved", save(probe(float(mm), int(periods), float(settle)),
                            f"probe_{label(float(mm))}"))
    write(*load_results())


if __name__ == "__main__":
    main()

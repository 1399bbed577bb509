"""Speed against accuracy: each fidelity knob alone, against the reference setting.

    python bench/fidelity.py [--state b|e ...] [--quick]

Scene: the quickstart bed (2000 steel balls of 2 mm, two layers, in the paper's cup) at two of
the paper's drive points, b (250 Hz, Γ 1.2) and e (100 Hz, Γ 6); 5 transient + 10 analysis
periods; all three physics. A full 557 g bed at the reference setting would take hours per
run on this machine, so the study uses the small bed; the vibration state the classifier
gives each scene is printed with the table.

Rows:
* DEM knobs, each alone against the reference (dt 0.1 t_R, real stiffness, skin 0.1 d): dt
  0.2 / 0.5 t_R and the paper's 1e-6 s; stiffness x0.1 and x0.01 (dt scaled with the
  softened Rayleigh time); the fast preset; skin 0.05 / 0.2 d (at 0.2 t_R, against the
  0.2 t_R row: the skin changes only the pair lists); and a different seed at the
  reference setting, which measures the statistical noise of a 10-period window (errors
  below it are not resolved).
* analysis periods 5 / 10 against 20 (at dt 0.2 t_R).
* heat knobs on the DEM window of a standard-dt (0.2 t_R) run: thermal time step 10 / 60 / 600 / 3600 s
  against 1 s, container element 2 / 4 mm against 1 mm.
* sound knobs on the same run's DEM state (restored before each row, so each row hears
  the same collisions): the analytic sum against k-Wave windows, grid spacing, PML
  size, window length.

Each row's outputs stay in out/fidelity/<state>/<row>/; a re-run reuses rows whose
manifest matches. Writes out/fidelity/fidelity.nc (raw numbers) and docs/fidelity.md.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import xarray as xr

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._provenance import stamp  # noqa: E402
from coupling.output import cf, checkpoint  # noqa: E402
from coupling.case import load_case  # noqa: E402
from coupling.pipeline import heat_stage, recorded_case_matches, run_case  # noqa: E402

OUT = ROOT / "out" / "fidelity"
DOC = ROOT / "docs" / "fidelity.md"
BASE = ROOT / "cases" / "quickstart.toml"
STATES = {
    "b": ["drive.frequency=250.0", "drive.gamma=1.2"],
    "e": ["drive.frequency=100.0", "drive.gamma=6.0"],
}
COMMON = ['case.fidelity="standard"', 'case.physics=["dem", "thermal", "acoustic"]',
          "drive.transient_periods=5", "drive.analysis_periods=10", 'acoustic.method="analytic"',
          # pinned (the DEM rows use the analytic sum, so these only keep their cases fixed)
          "acoustic.grid_spacing=2.0e-3", "acoustic.pml_size=8", "acoustic.field_windows=2",
          "thermal.time_step=10.0", "thermal.element_size=2.0e-3"]
REFERENCE = ["dem.time_step_fraction=0.1", "dem.stiffness_scale=1.0", "dem.skin=0.1"]

# (row id, knob, setting, overrides on top of the reference, reference row of this knob)
DEM_ROWS = [
    ("ref", "reference", "dt 0.1 t_R, E x1, skin 0.1 d", [], None),
    ("seed2", "noise", "reference, seed 2 (statistical scatter)", ["case.seed=2"], "ref"),
    ("dt0.2", "time step", "0.2 t_R (standard)", ["dem.time_step_fraction=0.2"], "ref"),
    ("dt0.5", "time step", "0.5 t_R", ["dem.time_step_fraction=0.5"], "ref"),
    ("dt1e-6", "time step", "paper's 1e-6 s (0.93 t_R)", ["dem.time_step=1.0e-6"], "ref"),
    ("E0.1", "stiffness", "E x0.1, dt 0.1 t_R(soft)", ["dem.stiffness_scale=0.1"], "ref"),
    ("E0.01", "stiffness", "E x0.01, dt 0.1 t_R(soft)", ["dem.stiffness_scale=0.01"], "ref"),
    ("fast", "preset", "fast: E x0.01, dt 0.5 t_R(soft)", ["dem.stiffness_scale=0.01",
                                                          "dem.time_step_fraction=0.5"], "ref"),
    ("skin0.05", "skin", "0.05 d, at 0.2 t_R (against the 0.2 t_R row)", ["dem.time_step_fraction=0.2",
                                                                         "dem.skin=0.05"], "dt0.2"),
    ("skin0.2", "skin", "0.2 d, at 0.2 t_R (against the 0.2 t_R row)", ["dem.time_step_fraction=0.2",
                                                                       "dem.skin=0.2"], "dt0.2"),
    ("p20", "periods", "20 periods, 0.2 t_R (reference of this knob)",
     ["dem.time_step_fraction=0.2", "drive.analysis_periods=20"], None),
    ("p10", "periods", "10 periods", ["dem.time_step_fraction=0.2", "drive.analysis_periods=10"], "p20"),
    ("p5", "periods", "5 periods", ["dem.time_step_fraction=0.2", "drive.analysis_periods=5"], "p20"),
]
HEAT_ROWS = [  # on the reference run's window; reference: 1 s, 1 mm
    ("h_ref", "heat", "dt 1 s, element 1 mm (reference of the heat knobs)", ["thermal.time_step=1.0",
                                                                            "thermal.element_size=1.0e-3"], None),
    ("h_dt10", "heat time step", "10 s", ["thermal.time_step=10.0", "thermal.element_size=1.0e-3"], "h_ref"),
    ("h_dt60", "heat time step", "60 s", ["thermal.time_step=60.0", "thermal.element_size=1.0e-3"], "h_ref"),
    ("h_dt600", "heat time step", "600 s", ["thermal.time_step=600.0", "thermal.element_size=1.0e-3"], "h_ref"),
    ("h_dt3600", "heat time step", "3600 s", ["thermal.time_step=3600.0", "thermal.element_size=1.0e-3"], "h_ref"),
    ("h_el2", "container mesh", "2 mm", ["thermal.time_step=1.0", "thermal.element_size=2.0e-3"], "h_ref"),
    ("h_el4", "container mesh", "4 mm", ["thermal.time_step=1.0", "thermal.element_size=4.0e-3"], "h_ref"),
]
def field_knobs(windows=4, window=5.0e-4, dx=1.5e-3, pml=12):
    """Overrides of a k-Wave sound run; the defaults are the sound knobs' reference."""
    return ['acoustic.method="field"', f"acoustic.field_windows={windows}", f"acoustic.field_window={window}",
            f"acoustic.grid_spacing={dx}", f"acoustic.pml_size={pml}"]


SOUND_ROWS = [  # on a kept run's state; reference: k-Wave, 4 windows of 0.5 ms, 1.5 mm, PML 12
    ("s_ref", "sound", "k-Wave, 4 x 0.5 ms windows, 1.5 mm grid, PML 12 (reference of the sound knobs)",
     field_knobs(), None),
    ("s_analytic", "sound method", "analytic sum, no field", ['acoustic.method="analytic"'], "s_ref"),
    ("s_dx2", "sound grid", "2 mm", field_knobs(dx=2.0e-3), "s_ref"),
    ("s_pml8", "sound PML", "8 cells", field_knobs(pml=8), "s_ref"),
    ("s_win0.25", "sound window", "4 x 0.25 ms", field_knobs(window=2.5e-4), "s_ref"),
    ("s_n2", "sound windows", "2 x 0.5 ms", field_knobs(windows=2), "s_ref"),
    # the standard preset when this study was made; its 2 mm grid was then moved to 1.5 mm
    ("s_standard", "preset", "2 x 0.5 ms, 2 mm, PML 8 (the standard preset before this study)",
     field_knobs(windows=2, dx=2.0e-3, pml=8), "s_ref"),
]
MECHANISMS = ["normal_damping", "tangential_damping", "sliding", "rolling"]


def case_for(state, overrides):
    keys = {o.split("=")[0] for o in overrides}
    if "dem.time_step" in keys:  # a fixed step replaces the reference's fraction
        keys.add("dem.time_step_fraction")
    ref = [o for o in REFERENCE if o.split("=")[0] not in keys]
    return load_case(BASE, COMMON + STATES[state] + ref + list(overrides))


def headline(energy: xr.Dataset, acoustic: xr.Dataset | None = None) -> dict:
    """The outputs a user reads, as plain floats."""
    out = {"input_power": float(energy.input_power), "loss_factor": float(energy.get("loss_factor", np.nan))}
    # rates, so that windows of different lengths (the periods knob) compare
    window = float(cf.number(energy, "window_end")) - float(cf.number(energy, "window_start"))
    diss = energy.dissipation.sum("contact") / window
    for m in MECHANISMS:
        out[f"dissipation_{m}"] = float(diss.sel(mechanism=m))
    band = (acoustic.band_energy.sum("path") if acoustic is not None else energy.acoustic_energy.sum("path"))
    for i, b in enumerate(band.values):
        out[f"acoustic_band{i}"] = float(b) / window
    out["heat_stored"] = float(energy.get("heat_stored", np.nan))
    # the distribution (NaN off steady windows) and the paper's ratios
    for form in [str(f) for f in energy.share.form.values]:
        out[f"share_ledger_{form}"] = float(energy.share.sel(form=form))
    for name in ("paper_acoustic_ratio", "paper_thermal_ratio"):
        out[f"share_paper_{name}"] = float(energy.get(name, np.nan))
    return out


def errors(h: dict, ref: dict) -> dict:
    """Relative errors of the headline outputs; shares as absolute differences."""
    rel = lambda a, b: abs(a - b) / abs(b) if b and np.isfinite(a) and np.isfinite(b) else float("nan")
    d_ref = np.array([ref[f"dissipation_{m}"] for m in MECHANISMS])
    big = d_ref >= 0.05 * d_ref.sum()
    a_ref = np.array([ref[k] for k in sorted(ref) if k.startswith("acoustic_band")])
    a = np.array([h[k] for k in sorted(h) if k.startswith("acoustic_band")])
    loud = a_ref >= 0.05 * a_ref.sum()
    def share_diff(view):
        keys = [k for k in ref if k.startswith(f"share_{view}_")]
        d = [abs(h[k] - ref[k]) for k in keys if np.isfinite(h[k]) and np.isfinite(ref[k])]
        return max(d) if d else float("nan")
    return {
        "input_power": rel(h["input_power"], ref["input_power"]),
        "loss_factor": rel(h["loss_factor"], ref["loss_factor"]),
        "dissipation": max(rel(h[f"dissipation_{m}"], ref[f"dissipation_{m}"])
                           for m, b in zip(MECHANISMS, big) if b),
        "acoustic": float(np.max(np.abs(a[loud] / a_ref[loud] - 1))) if loud.any() else float("nan"),
        "heat_stored": rel(h["heat_stored"], ref["heat_stored"]),
        "share_ledger": share_diff("ledger"),
        "share_paper": share_diff("paper"),
    }


def stage_cost(manifest: dict) -> float:
    """CPU seconds of the DEM, sound and heat stages (process time: other work on the machine
    does not inflate it; the DEM runs on one thread)."""
    w = manifest["cpu_time"]
    return sum(w.get(k, 0.0) for k in ("transient", "analysis", "acoustic", "heat"))


def run_row(state, row_id, overrides, keep=False, allow_run=True):
    """run_case for one row (reused from disk when an identical finished run exists; None when
    there is none and ``allow_run`` is off)."""
    case = case_for(state, overrides)
    out = OUT / state / row_id
    mf = out / case.name / "manifest.json"
    if not keep and mf.exists():
        m = json.loads(mf.read_text())
        if m.get("status") == "ok" and recorded_case_matches(m.get("case"), case):
            e = xr.load_dataset(out / case.name / "energy.nc")
            return {"headline": headline(e), "cost": stage_cost(m), "state": cf.text(e, "vibration_state", "?"),
                    "result": None}
    if not allow_run:
        return None
    t0 = time.perf_counter()
    r = run_case(case, out, progress=False, resume=False)
    print(f"  {state}/{row_id}: {time.perf_counter() - t0:.0f} s", flush=True)
    return {"headline": headline(r.energy), "cost": stage_cost(r.manifest),
            "state": cf.text(r.energy, "vibration_state", "?"), "result": r if keep else None}


def heat_rows(state, ref_result):
    """Heat knobs: the heat stage re-run on the reference run's DEM window."""
    out = {}
    dem = ref_result.stages["dem"]
    for row_id, knob, setting, overrides, ref in HEAT_ROWS:
        case = case_for(state, overrides)
        t0 = time.process_time()
        heat = heat_stage(case, dem, ref_result.energy, None)
        cost = time.process_time() - t0
        e = heat.energy_dataset()
        out[row_id] = {"heat_stored": float(e.heat_stored), "cost": cost}
        print(f"  {state}/{row_id}: heat stored {float(e.heat_stored):.4g} J, {cost:.1f} s", flush=True)
    return out


def sound_rows(state, ref_result):
    """Sound knobs: the sound stage on the reference run's state, restored before every row."""
    from coupling.stages.sound import acoustic_dataset
    from coupling.stages.sound_field import field_windows

    dem, sound = ref_result.stages["dem"], ref_result.stages["sound"]
    sim = dem.sim
    start = sim.state()
    window = float(cf.number(ref_result.energy, "window_end") - cf.number(ref_result.energy, "window_start"))
    out = {}
    for row_id, knob, setting, overrides, ref in SOUND_ROWS:
        case = case_for(state, overrides)
        sim.restore(start)
        t0 = time.process_time()
        calib = field_windows(case, sim) if case.acoustic.method == "field" else None
        ds = acoustic_dataset(case, sound, window, {}, field=calib)
        cost = time.process_time() - t0
        out[row_id] = {"bands": ds.band_energy.values.copy(), "cost": cost}
        print(f"  {state}/{row_id}: {ds.band_energy.sum().item():.4g} J, {cost:.1f} s", flush=True)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--state", action="append", choices=sorted(STATES), help="default: all")
    ap.add_argument("--no-sound-field", action="store_true", help="skip the k-Wave rows")
    ap.add_argument("--part", choices=["all", "dem", "stages", "write"], default="all",
                    help="dem: the DEM rows; stages: the heat and sound rows (saved to "
                         "out/fidelity/<state>/stages.pkl); write: the doc from what is saved")
    args = ap.parse_args(argv)
    states = args.state or sorted(STATES)
    rows, heat, sound, labels = {}, {}, {}, {}
    for state in states:
        print(f"state {state}", flush=True)
        if args.part in ("all", "dem", "write"):
            res, seen = {}, {}
            for row_id, knob, setting, overrides, ref in DEM_ROWS:
                key = json.dumps(case_for(state, overrides).identity(), sort_keys=True)
                res[row_id] = res[seen[key]] if key in seen else run_row(state, row_id, overrides,
                                                                         allow_run=args.part != "write")
                seen.setdefault(key, row_id)
            rows[state] = res
            labels[state] = res["ref"]["state"]
        saved = OUT / state / "stages.npz"  # data only (coupling.output.checkpoint): nothing read back runs code
        if args.part in ("all", "stages"):
            # heat and sound rows work on a standard-dt run held in memory (its DEM state and window)
            base = run_row(state, "base", ["dem.time_step_fraction=0.2"], keep=True)["result"]
            stages = {"heat": heat_rows(state, base)}
            if not args.no_sound_field:
                stages["sound"] = sound_rows(state, base)
            saved.parent.mkdir(parents=True, exist_ok=True)
            checkpoint.write(saved, {}, stages, {})
        if saved.exists():
            stages, why = checkpoint.read(saved, {}, {})
            if stages is None:
                raise SystemExit(f"{saved}: {why}; re-run with --part stages")
            heat[state], sound[state] = stages["heat"], stages.get("sound", {})
    if args.part in ("all", "write"):
        write(states, rows, heat, sound, labels)


def _pct(x):
    return "n/a" if not np.isfinite(x) else f"{100 * x:.2g} %"


def write(states, rows, heat, sound, labels):
    lines = [
        "# Fidelity: speed against accuracy, measured",
        "",
        stamp("bench/fidelity.py") + " Scene: the quickstart bed (2000 steel balls of 2 mm in the paper's cup), 5 transient + 10 analysis "
        "periods, at two of the paper's drive points: "
        + ", ".join(f"{s} ({' '.join(o.split('=')[1] for o in STATES[s])}; classified {labels[s]})" for s in states)
        + ". Each knob is changed alone; errors are against that knob's reference row. Relative errors; "
        "the share columns give the largest absolute difference of any share of that view, in percentage "
        "points. `dissipation` and `acoustic` are the largest relative errors of the mean dissipated and "
        "radiated powers over the mechanisms / bands holding ≥ 5 % of the total. Cost: CPU seconds (process time) of the DEM, sound "
        "and heat stages (settling excluded: beds are cached), so the machine's other load does not inflate "
        "it; the DEM runs on one thread. Speed-up is the reference row's cost over this row's.",
        "",
    ]
    ds_rows = []
    for s in states:
        res = rows[s]
        lines += [f"## State {s} ({labels[s]})", "",
                  "| knob | setting | input power | loss factor | dissipation | acoustic | heat stored (2 h) | "
                  "shares, ledger (pp) | shares, paper (pp) | cost (s) | speed-up |",
                  "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for row_id, knob, setting, overrides, ref in DEM_ROWS:
            if res.get(row_id) is None or (ref is not None and res.get(ref) is None):
                continue  # not run for this state (see the notes below the table)
            h = res[row_id]["headline"]
            cost = res[row_id]["cost"]
            if ref is None:
                lines.append(f"| {knob} | {setting} | {h['input_power']:.4g} W | {h['loss_factor']:.3g} | — | — | "
                             f"{h['heat_stored']:.4g} J | — | — | {cost:.0f} | 1 |")
                continue
            e = errors(h, res[ref]["headline"])
            sp = res[ref]["cost"] / cost if cost > 0 else float("nan")
            lines.append(f"| {knob} | {setting} | {_pct(e['input_power'])} | {_pct(e['loss_factor'])} | "
                         f"{_pct(e['dissipation'])} | {_pct(e['acoustic'])} | {_pct(e['heat_stored'])} | "
                         f"{100 * e['share_ledger']:.2g} | {100 * e['share_paper']:.2g} | {cost:.0f} | {sp:.2g}x |")
            ds_rows.append((s, row_id, knob, setting, e, cost))
        if s in heat:
            lines += ["", "Heat knobs (heat stage re-run on the DEM window of a 0.2 t_R run):", "",
                      "| knob | setting | heat stored (2 h) | error | cost (s) |", "|---|---|---:|---:|---:|"]
        for row_id, knob, setting, overrides, ref in (HEAT_ROWS if s in heat else []):
            hr = heat[s][row_id]
            err = "—" if ref is None else _pct(abs(hr["heat_stored"] / heat[s][ref]["heat_stored"] - 1))
            lines.append(f"| {knob} | {setting} | {hr['heat_stored']:.4g} J | {err} | {hr['cost']:.1f} |")
        if s in sound and sound[s]:
            lines += ["", "Sound knobs (sound stage on the DEM state of a 0.2 t_R run, restored before every "
                      "row, so every row hears the same collisions; energies radiated to the room over the "
                      "analysis window). The k-Wave windows calibrate the particles path; the wall path "
                      f"({case_for(s, []).acoustic.wall_model} wall model) stays analytic in every row, so only "
                      "the particles path is compared (the wall models themselves: docs/fidelity_wall.md):", "",
                      "| knob | setting | particles path | wall path | largest band error, particles path | "
                      "cost (s) |", "|---|---|---:|---:|---:|---:|"]
            for row_id, knob, setting, overrides, ref in SOUND_ROWS:
                sr = sound[s][row_id]
                part, wall = sr["bands"][:, 0], sr["bands"][:, 1]
                if ref is None:
                    err = "—"
                else:
                    rb = sound[s][ref]["bands"][:, 0]
                    loud = rb >= 0.05 * rb.sum()
                    err = _pct(float(np.max(np.abs(part[loud] / rb[loud] - 1))))
                lines.append(f"| {knob} | {setting} | {part.sum():.4g} J | {wall.sum():.4g} J | {err} | "
                             f"{sr['cost']:.1f} |")
        else:
            lines += ["", "Sound knobs: not measured for this state (its stages ran with --no-sound-field)."]
        lines.append("")
    lines += ["## The presets, as measured", "",
              "The DEM knobs of each preset are one row of the tables above (fast = `fast`, standard = "
              "`0.2 t_R`, reference = the reference row); the sound knobs of standard are the `2 x 0.5 ms` "
              "row at 1.5 mm with PML 8 (`sound PML` shows PML 8 costs 0.03 %).", "",
              "| preset | state | input power | loss factor | acoustic | shares, ledger (pp) | speed-up vs reference |",
              "|---|---|---:|---:|---:|---:|---:|"]
    for preset, row_id in (("fast", "fast"), ("standard", "dt0.2")):
        for s in states:
            res = rows[s]
            if res.get(row_id) is None or res.get("ref") is None:
                continue
            e = errors(res[row_id]["headline"], res["ref"]["headline"])
            sp = res["ref"]["cost"] / res[row_id]["cost"]
            lines.append(f"| {preset} | {s} ({labels[s]}) | {_pct(e['input_power'])} | {_pct(e['loss_factor'])} | "
                         f"{_pct(e['acoustic'])} | {100 * e['share_ledger']:.2g} | {sp:.2g}x |")
    lines += ["", "Noise floor: the `noise` rows (another seed at the reference setting) show what a 10-period "
              "window of this bed cannot resolve; errors at or below them are statistical, not the knob's.", "",
              '`case.fidelity = "auto"` chooses the DEM knobs per scene from a model calibrated on the stiffness '
              "rows above: docs/fidelity_auto.md (bench/fidelity_auto.py).", "",
              "The wall models (`acoustic.wall_model`: plate, infinite_plate and modal on its default mesh) "
              "against the modal model on a fine mesh, by band, with their cost: docs/fidelity_wall.md "
              "(bench/fidelity_wall.py, minutes of CPU where this page takes an hour).", ""]
    DOC.write_text("\n".join(lines) + "\n")
    OUT.mkdir(parents=True, exist_ok=True)
    keys = ["input_power", "loss_factor", "dissipation", "acoustic", "heat_stored", "share_ledger", "share_paper"]
    ds = xr.Dataset(
        {k: (("row",), np.array([r[4][k] for r in ds_rows]), {"units": "1"}) for k in keys}
        | {"cost": (("row",), np.array([r[5] for r in ds_rows]), {"units": "s"})},
        coords={"row": [f"{r[0]}/{r[1]}" for r in ds_rows], "knob": ("row", [r[2] for r in ds_rows]),
                "setting": ("row", [r[3] for r in ds_rows])})
    ds.to_netcdf(OUT / "fidelity.nc")
    print(DOC.read_text())


if __name__ == "__main__":
    main()

"""Calibration and validation runs of the vibration-state classifier (coupling/analysis/states.py).

2000-ball beds (cases/quickstart.toml's bed, DEM only) at points of the paper's Fig. 6 grid
with drive overrides, and the paper's 17,048-ball bed (cases/state_*.toml) at two of them. Each run's folder goes to out/vibration_states_study/<tag>/ (not
committed); its measures (coupling.analysis.states.state_metrics, recomputed from the folder's
dem.nc and frames.nc) and its cost go to one small file per run,
bench/results/vibration_states/<tag>.json (committed). Resumable: a run whose result file
exists is skipped, and ``--remeasure`` recomputes the measures from the folders without
running the DEM again. ``--rest`` adds to every result file the lasting-contact count of its
bed at rest (coupling.analysis.states.rest_coordination, from the settled bed the run started
from: ~/.cache/graindamp/beds, keyed by the run's case; no settling) and the depth-free
``enduring_ratio`` where the run's top-layer count is known (a bed of at most two layers: its
whole-bed Z_e). ``--ingest TAG=DIR`` measures a finished run folder made elsewhere (read only:
the paper's 17,048-ball bed at the states of CHECKS) into TAG's result file. Usage:

    nice -n 10 python bench/vibration_states_study.py [--only TAG,...] [--remeasure] [--rest]
    python bench/vibration_states_study.py --ingest e17k_100_6_standard=DIR

bench/vibration_states.py reads the result files, applies the classifier and writes
docs/vibration_states.md.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import math  # noqa: E402

import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402

from coupling.case import load_case  # noqa: E402
from coupling.pipeline import recorded_case_matches, run_case  # noqa: E402
from coupling.analysis.states import (enduring_coordination, rest_coordination, state_metrics,  # noqa: E402
                                     top_coordination, top_count)

RESULTS = ROOT / "bench" / "results" / "vibration_states"
OUT = ROOT / "out" / "vibration_states_study"
TRANSIENT, ANALYSIS = 6, 4

# (tag, set, f Hz, Γ, fidelity, the paper's text for the point). The calibration set is the
# paper's five named states a-e; the validation set is other Fig. 6 points whose row the
# paper's text labels, and two calibration points again with contacts 3x / 10x softer;
# "validation 2" checks the thresholds revised on the first fifteen (two of them with contacts
# 10x and 3.3x stiffer than fidelity "auto" chooses). A number for the fidelity: the fast
# preset's time step fraction at that stiffness_scale.
RUNS = [
    ("a_50_0.8", "calibration", 50, 0.8, "auto", "solid-like"),
    ("b_250_1.2", "calibration", 250, 1.2, "auto", "micro-vibration"),
    ("c_150_6", "calibration", 150, 6.0, "auto", "intermediate"),
    ("d_25_2.5", "calibration", 25, 2.5, "auto", "strong"),
    ("e_100_6", "calibration", 100, 6.0, "auto", "gas-like"),
    ("v_200_0.8", "validation", 200, 0.8, "auto", "solid-like"),
    ("v_100_1.2", "validation", 100, 1.2, "auto", "micro-vibration"),
    ("v_300_2.5", "validation", 300, 2.5, "auto", "intermediate"),
    ("v_50_6", "validation", 50, 6.0, "auto", "strong or gas-like"),
    ("v_250_6", "validation", 250, 6.0, "auto", "intermediate"),
    ("v_50_1.2", "validation", 50, 1.2, "auto", "micro-vibration"),
    ("c_150_6_fast", "validation", 150, 6.0, "fast", "intermediate"),
    ("e_100_6_fast", "validation", 100, 6.0, "fast", "gas-like"),
    ("v_100_0.8", "validation", 100, 0.8, "auto", "solid-like"),
    ("v_50_2.5", "validation", 50, 2.5, "auto", "strong or gas-like"),
    # round 2's check: run after its thresholds were fixed on the fifteen above
    ("w_20_0.8", "validation 2", 20, 0.8, "auto", "solid-like"),
    ("w_150_0.8", "validation 2", 150, 0.8, "auto", "solid-like"),
    ("w_300_0.8", "validation 2", 300, 0.8, "auto", "solid-like"),
    ("w_20_1.2", "validation 2", 20, 1.2, "auto", "micro-vibration"),
    ("w_150_1.2", "validation 2", 150, 1.2, "auto", "micro-vibration"),
    ("w_300_1.2", "validation 2", 300, 1.2, "auto", "micro-vibration"),
    ("w_20_2.5", "validation 2", 20, 2.5, "auto", "strong or gas-like"),
    ("w_150_2.5", "validation 2", 150, 2.5, "auto", "intermediate"),
    ("w_200_2.5", "validation 2", 200, 2.5, "auto", "intermediate"),
    ("w_20_6", "validation 2", 20, 6.0, "auto", "strong or gas-like"),
    ("w_200_6", "validation 2", 200, 6.0, "auto", "intermediate"),
    ("w_300_6", "validation 2", 300, 6.0, "auto", "intermediate"),
    ("w_50_1.2_stiff", "validation 2", 50, 1.2, 0.1, "micro-vibration"),
    ("w_250_1.2_standard", "validation 2", 250, 1.2, "standard", "micro-vibration"),
    # round 3's check: run after its thresholds were fixed on the twenty-nine above; the
    # paper's text for rows Γ 0.8 and 1.2 covers every frequency; x_20_1.2_stiff: 10x stiffer than "auto"
    ("x_30_1.2", "validation 3", 30, 1.2, "auto", "micro-vibration"),
    ("x_40_1.2", "validation 3", 40, 1.2, "auto", "micro-vibration"),
    ("x_75_1.2", "validation 3", 75, 1.2, "auto", "micro-vibration"),
    ("x_30_0.8", "validation 3", 30, 0.8, "auto", "solid-like"),
    ("x_250_2.5", "validation 3", 250, 2.5, "auto", "intermediate"),
    ("x_20_1.2_stiff", "validation 3", 20, 1.2, 0.1, "micro-vibration"),
    # the paper's 17,048-ball bed (about 17 layers) at c and e: whether the thresholds carry to
    # depth. At the fast preset, softer than "auto" allows this bed (which wants 0.3-1: hours here)
    ("c17k_150_6_fast", "depth check", 150, 6.0, "fast", "intermediate", "state_c_intermediate"),
    ("e17k_100_6_fast", "depth check", 100, 6.0, "fast", "gas-like", "state_e_gas_like"),
]


# round 4's check at the paper's depth: finished 17,048-ball runs of bench/energy_distribution.py
# (dem + thermal + acoustic, windows "auto"), measured from their folders with --ingest. (tag,
# set, state case, fidelity, the paper's text)
CHECKS = [
    ("e17k_100_6_standard", "validation 4", "state_e_gas_like", "standard", "gas-like"),
    ("d17k_25_2.5_fast", "validation 4", "state_d_strong", "fast", "strong"),
    ("c17k_150_6_auto", "validation 4", "state_c_intermediate", "auto", "intermediate"),
]


def case_for(f, gamma, fidelity, tag, base="quickstart"):
    knob = [f'case.fidelity="{fidelity}"'] if isinstance(fidelity, str) else \
        ['case.fidelity="fast"', f"dem.stiffness_scale={fidelity}"]
    sets = ['case.physics=["dem"]', *knob, f"drive.frequency={f}",
            f"drive.gamma={gamma}", f"drive.transient_periods={TRANSIENT}", f"drive.analysis_periods={ANALYSIS}",
            f'case.name="{tag}"']
    return load_case(ROOT / "cases" / f"{base}.toml", sets)


def measure(tag, case, folder):
    dem = xr.open_dataset(folder / "dem.nc")
    energy = xr.open_dataset(folder / "energy.nc")
    frames = xr.open_dataset(folder / "frames.nc")
    man = json.loads((folder / "manifest.json").read_text())
    # the count at rest: in the manifest of a run made since it was recorded, else from the bed cache
    rest = man.get("settle", {}).get("rest_coordination", rest_of(case).get("top"))
    m = state_metrics(dem, energy, case, frames=frames, rest_coordination=rest)
    return m, man


def rest_of(case) -> dict:
    """The bed a run of ``case`` started from, at rest: its cache key and lasting-contact counts
    (whole bed, and the top layers :func:`state_metrics` counts), from the settled-bed cache."""
    from coupling.stages.dem import build, cache_dir, compaction, step_plan
    from dem.packing import bed_key
    model, _ = build(case, step_plan(case).time_step)
    key = bed_key(model, case.seed, tolerance=case.dem.settle_tolerance, max_time=case.dem.settle_time,
                  compaction=compaction(case))
    path = cache_dir() / f"{key}.npz"
    if not path.exists():
        return {"bed": key, "cached": False}
    x = np.load(path)["positions"]
    area = math.pi * case.container.inner_radius ** 2
    return {"bed": key, "cached": True, "whole": enduring_coordination(x[None], model.radius)[1],
            "top": rest_coordination(x, model.radius, area),
            "top_particles": top_count(model.count, area, float(model.radius.mean()))}


def add_rest(path: Path, case) -> None:
    """Result file ``path`` with its bed's counts at rest, and its enduring_ratio where its top
    layers are its whole bed (the count its frames gave is then Z_e)."""
    row = json.loads(path.read_text())
    rest = rest_of(case)
    row["rest"] = rest
    m = row["metrics"]
    if rest.get("cached") and "top_enduring_coordination" not in m:
        whole = rest["top_particles"] >= row["particles"]
        m["top_enduring_coordination"] = m["enduring_coordination"] if whole else math.nan
        m["rest_coordination"] = rest["top"]
        m["enduring_ratio"] = m["top_enduring_coordination"] / rest["top"]
    path.write_text(json.dumps(row, indent=1, default=float) + "\n")
    print(f"{path.stem}: rest {rest}", flush=True)


def ingest(tag: str, folder: Path) -> None:
    """TAG's result file from a finished run folder of CHECKS (read only; nothing is run)."""
    _, role, base, fidelity, paper = next(c for c in CHECKS if c[0] == tag)
    man = json.loads((folder / "manifest.json").read_text())
    case = load_case(ROOT / "cases" / f"{base}.toml", [f'case.fidelity="{fidelity}"', 'drive.transient_periods="auto"',
                                                      'drive.analysis_periods="auto"',
                                                      'case.physics=["dem", "thermal", "acoustic"]'])
    if man.get("status") != "ok" or not recorded_case_matches(man["case"], case):
        raise SystemExit(f"{folder}: not a finished run of {base} at fidelity {fidelity}")
    cached = man["settle"].get("cached")
    if not cached:
        raise SystemExit(f"{folder}: its bed was not cached; its count at rest is unknown")
    x0 = np.load(cached)["positions"]
    area = math.pi * case.container.inner_radius ** 2
    rest = rest_coordination(x0, case.particles.radius, area)
    with xr.open_dataset(folder / "dem.nc") as dem, xr.open_dataset(folder / "energy.nc") as energy, \
            xr.open_dataset(folder / "frames.nc") as frames:
        c0 = time.process_time()
        m = state_metrics(dem, energy, case, frames=frames, rest_coordination=rest)
        measure_s = time.process_time() - c0
        # how the ratio reads with fewer or more top layers counted (the calibration beds, two
        # layers deep, cannot be recounted so: their frames are gone)
        x, r = frames.position.values, case.particles.radius
        by_layers = {}
        for layers in (1, 2, 3):
            top = top_count(case.particles.count, area, r, layers)
            by_layers[str(layers)] = {"top_particles": top, "ratio": top_coordination(x, r, top) /
                                      top_coordination(x0[None], r, top)}
    row = {"tag": tag, "role": role, "frequency": case.drive.frequency, "gamma": case.drive.gamma,
           "fidelity": fidelity, "paper": paper, "stiffness_scale": man["fidelity_knobs"]["stiffness_scale"],
           "time_step": man["fidelity_knobs"].get("time_step"), "particles": case.particles.count,
           "transient_periods": man["periods"]["transient"], "analysis_periods": man["periods"]["analysis"],
           "steady": man["periods"].get("steady"), "wall_s": man["wall_time"]["total"],
           "cpu_s": sum(man["cpu_time"].values()), "measure_cpu_s": measure_s, "metrics": m,
           "rest": {"bed": Path(cached).stem, "cached": True,
                    "whole": enduring_coordination(x0[None], case.particles.radius)[1], "top": rest,
                    "top_particles": top_count(case.particles.count, area, case.particles.radius)},
           "ratio_by_top_layers": by_layers, "run_folder": str(folder), "date": time.strftime("%Y-%m-%d")}
    (RESULTS / f"{tag}.json").write_text(json.dumps(row, indent=1, default=float) + "\n")
    print(f"{tag}: " + " ".join(f"{k}={v:.4g}" for k, v in m.items() if isinstance(v, (int, float))), flush=True)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="")
    ap.add_argument("--remeasure", action="store_true")
    ap.add_argument("--rest", action="store_true")
    ap.add_argument("--ingest", action="append", default=[], metavar="TAG=DIR")
    args = ap.parse_args()
    only = set(filter(None, args.only.split(",")))
    RESULTS.mkdir(parents=True, exist_ok=True)
    if args.ingest:
        for item in args.ingest:
            tag, folder = item.split("=", 1)
            ingest(tag, Path(folder))
        return
    if args.rest:
        for tag, role, f, gamma, fidelity, paper, *base in RUNS:
            if (not only or tag in only) and (RESULTS / f"{tag}.json").exists():
                add_rest(RESULTS / f"{tag}.json", case_for(f, gamma, fidelity, tag, *base))
        return
    for tag, role, f, gamma, fidelity, paper, *base in RUNS:
        if only and tag not in only:
            continue
        path = RESULTS / f"{tag}.json"
        old = json.loads(path.read_text()) if path.exists() else None
        if old is not None and not args.remeasure:
            continue
        case = case_for(f, gamma, fidelity, tag, *base)
        folder = OUT / tag
        if old is None:
            t0, c0 = time.perf_counter(), time.process_time()
            run_case(case, OUT, progress=False)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        else:
            if not (folder / "dem.nc").exists():
                print(f"{tag}: no run folder, kept as it is", flush=True)
                continue
            wall, cpu = old["wall_s"], old["cpu_s"]
        man = json.loads((folder / "manifest.json").read_text())
        try:
            m, man = measure(tag, case, folder)
        except Exception as err:  # the DEM is the costly part: keep its cost, measure again later
            print(f"{tag}: measures failed ({err!r}); --remeasure after the fix", flush=True)
            m = None
        row = {"tag": tag, "role": role, "frequency": f, "gamma": gamma, "fidelity": fidelity, "paper": paper,
               "stiffness_scale": man["fidelity_knobs"]["stiffness_scale"],
               "time_step": man["fidelity_knobs"].get("time_step"),
               "particles": case.particles.count, "transient_periods": TRANSIENT, "analysis_periods": ANALYSIS,
               "wall_s": wall, "cpu_s": cpu, "metrics": m, "rest": rest_of(case), "date": time.strftime("%Y-%m-%d")}
        path.write_text(json.dumps(row, indent=1, default=float) + "\n")
        print(f"{tag}: cpu {cpu:.0f} s " + " ".join(f"{k}={v:.4g}" for k, v in m.items()
                                                     if isinstance(v, (int, float))) if m else "", flush=True)


if __name__ == "__main__":
    main()

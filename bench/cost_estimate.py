"""How far `graindamp check`'s cost estimate is from what runs cost: docs/cost_estimate.md.

    python bench/cost_estimate.py [--scenes v1,v2,...] [--write-only]

Runs five scenes that the estimate's constants (coupling/case/run_cost.py) were not calibrated
on, each a short fixed window: a 10-ball bed, 60 balls of 5 mm, 300 balls at 300 Hz with
k-Wave sound, the paper's 17k bed at 25 Hz, and the 2000-ball quickstart at the standard
preset. For each it sets the estimate of every stage (coupling.case.run_cost.run_cost; for the
DEM, the driven steps only, since the settled beds come from the cache) beside the CPU time
the run's manifest records for it, and writes one result file per scene to
bench/results/cost_estimate/ (committed, so the page resumes from committed state and
``--write-only`` rebuilds it without running anything). The page sets each measurement beside
the estimate this checkout makes, so a change to the estimate's laws shows at once; the result
file also keeps the estimate of the commit that measured it (``estimate_then``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._provenance import commit, machine, stamp  # noqa: E402
from coupling.case import load_case  # noqa: E402
from coupling.case.formulas import ASSUMED_PARTICLE_STEPS_PER_S, SHAKEN_PARTICLE_STEPS_PER_S, STEP_FLOOR_S, dem_cost  # noqa: E402
from coupling.case.run_cost import run_cost  # noqa: E402

OUT = ROOT / "out" / "cost_estimate"
RESULTS = ROOT / "bench" / "results" / "cost_estimate"
DOC = ROOT / "docs" / "cost_estimate.md"
ALL = 'case.physics=["dem", "thermal", "acoustic"]'
SCENES = {
    "v1": ("10 balls, fast, 5 + 5 periods", "quickstart.toml",
           ["particles.count=10", "drive.transient_periods=5", "drive.analysis_periods=5"]),
    "v2": ("60 balls of 5 mm, standard, 3 + 5 periods", "extreme_big_balls.toml", ['acoustic.method="analytic"']),
    "v3": ("300 balls at 300 Hz, standard, 3 + 5 periods, k-Wave sound (1 window)", "extreme_high_frequency.toml",
           ['acoustic.method="field"', "acoustic.field_windows=1"]),
    "v4": ("17,048 balls at 25 Hz, Γ 2.5 (state d), fast, 1 + 1 periods", "state_d_strong.toml",
           ['case.fidelity="fast"', "drive.transient_periods=1", "drive.analysis_periods=1", ALL]),
    "v5": ("2000 balls (quickstart), standard, 1 + 2 periods", "quickstart.toml",
           ['case.fidelity="standard"', 'acoustic.method="analytic"', "drive.transient_periods=1",
            "drive.analysis_periods=2"]),
}
STAGES = ("dem", "sound", "heat", "write")


def driven_dem(case) -> tuple[float, float]:
    """The DEM estimate of the driven steps alone (shaken, dense): the settled bed is cached."""
    c = dem_cost(case)
    ps = c["drive_steps"] * case.particles.count
    floor = c["drive_steps"] * STEP_FLOOR_S
    return ps / SHAKEN_PARTICLE_STEPS_PER_S + floor, ps / ASSUMED_PARTICLE_STEPS_PER_S + floor


def scene_case(key: str):
    _, path, overrides = SCENES[key]
    return load_case(ROOT / "cases" / path, overrides)


def estimate(case) -> dict:
    """This checkout's estimate of each stage (the DEM's driven steps as a range)."""
    est = run_cost(case)
    return {"dem": list(driven_dem(case)), **{k: est[k] for k in ("sound", "heat", "write") if k in est}}


def measure(key: str) -> dict:
    from coupling.pipeline import run_case

    label = SCENES[key][0]
    case = scene_case(key)
    r = run_case(case, OUT / key, progress=False, resume=False)
    cpu = r.manifest["cpu_time"]
    measured = {"dem": cpu.get("transient", 0.0) + cpu.get("analysis", 0.0), "sound": cpu.get("acoustic"),
                "heat": cpu.get("heat"), "write": cpu.get("write")}
    res = {"scene": key, "label": label, "particles": case.particles.count,
           "drive_steps": dem_cost(case)["drive_steps"], "estimate_then": estimate(case), "measured": measured,
           "measured_at": {"machine": machine(), "commit": commit()}}
    RESULTS.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=RESULTS, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(res, f, indent=1)
    os.replace(tmp, RESULTS / f"{key}.json")
    print(f"{key}: {json.dumps(measured)}", flush=True)
    return res


def fmt(x) -> str:
    return "—" if x is None else (f"{x:.3g}" if x < 100 else f"{x:.0f}")


def write_doc() -> None:
    rows = [json.loads(p.read_text()) for p in sorted(RESULTS.glob("v*.json"))]
    lines = ["# How good is the cost estimate", "",
             stamp("bench/cost_estimate.py") + " Each scene's CPU times were measured at the commit and on the "
             "machine its result file names (bench/results/cost_estimate/); the estimates are this commit's.", "",
             "`graindamp check` prints, and `graindamp run` logs at its start, the estimated CPU time of each "
             "stage (coupling/case/run_cost.py): the DEM as a range, from a shaken, mostly flying bed to a dense "
             "one, and the sound, heat and writing stages as one figure each, from laws calibrated on other "
             "runs (the quickstart, its 500-ball and k-Wave variants, and state e, named in that module). The "
             "scenes below did not set any constant, but one shaped a law: the heat law's fixed part was added "
             "after the 10-ball scene's heat stage cost what the 2000-ball one does (the 500-ball run set its "
             "value). The DEM's per-step floor is that of plain steps (docs/performance_overhead.md); a run "
             "that records and samples sound pays more per step, which rules the smallest beds. CPU seconds on one core: the DEM's wall time on an idle core; an upper "
             "bound on the wall time of the heat and sound stages, which use both cores. The DEM's estimate "
             "here is of the driven steps alone, since the settled beds come from the cache.", "",
             "| scene | particles | stage | estimated (s) | measured CPU (s) | measured / estimated |",
             "|---|---:|---|---:|---:|---:|"]
    worst = {}
    inside = 0
    for r in rows:
        est = estimate(scene_case(r["scene"]))
        for s in STAGES:
            e, m = est.get(s), r["measured"].get(s)
            if e is None or m is None:
                continue
            if s == "dem":
                lo, hi = e
                ok = lo <= m <= hi
                inside += ok
                ratio = (f"{m / hi:.2g} of the dense end, {m / lo:.2g}× the shaken end"
                         + ("" if ok else " (outside the range)"))
                lines.append(f"| {r['label']} | {r['particles']} | DEM | {fmt(lo)} – {fmt(hi)} | {fmt(m)} | {ratio} |")
            else:
                q = m / e
                worst[s] = max(worst.get(s, 1.0), q, 1 / q)
                lines.append(f"| {r['label']} | {r['particles']} | {s} | {fmt(e)} | {fmt(m)} | {q:.2g} |")
    lines += ["", f"The DEM's measured time falls inside its estimated range in {inside} of {len(rows)} scenes."]
    if worst:
        lines.append("The largest error of the other stages, as a factor either way: "
                     + ", ".join(f"{s} {w:.2g}×" for s, w in worst.items()) + ".")
    DOC.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default=",".join(SCENES), help="comma-separated scene keys (default: all)")
    ap.add_argument("--write-only", action="store_true", help="rebuild the page from the result files")
    args = ap.parse_args(argv)
    if not args.write_only:
        for key in args.scenes.split(","):
            measure(key.strip())
    write_doc()


if __name__ == "__main__":
    main()

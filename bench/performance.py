"""Performance report: docs/performance.md.

    python bench/performance.py [--quick]

Measures, in one run on this machine:
* wall and CPU time per stage of the quickstart (all three physics, fast fidelity);
* state e (557 g bed, 100 Hz, Γ 6) at each preset over 1 transient + 2 analysis periods, and
  the cost of the full case file (20 + 20 periods) extrapolated from the per-period cost;
* the overhead of each recording on the DEM stage: the quickstart bed run with physics dem,
  dem + thermal, dem + acoustic and all three (the kernels are specialised for heat, the sound
  recorder samples forces), CPU time of the analysis periods against the DEM-only run;
* k-Wave steps on 64³ and 128³ grids and the share spent in FFTs;
* the time to a converged answer of each state run in bench/results/energy_distribution/
  (read from those files, not run here);
and links the DEM throughput page, docs/performance_dem.md (bench/dem_throughput.py). No GPU was lent to this project's sessions so far:
the CUDA row is absent until one is.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._provenance import stamp  # noqa: E402
from bench._results import power_ratio  # noqa: E402
from coupling.case import load_case  # noqa: E402
from coupling.pipeline import run_case  # noqa: E402

OUT = ROOT / "out" / "performance"
DOC = ROOT / "docs" / "performance.md"
RESULTS = ROOT / "bench" / "results" / "energy_distribution"
STAGES = ["settle", "build", "transient", "analysis", "acoustic", "heat", "write", "total"]


def run(case_path, overrides, tag):
    case = load_case(case_path, overrides)
    r = run_case(case, OUT / tag, progress=False, resume=False)
    return r.manifest, case


def stage_row(label, m):
    w, c = m["wall_time"], m.get("cpu_time", {})
    cells = [f"{w[k]:.1f}" if k in w else "—" for k in STAGES]
    cpu = sum(c.get(k, 0.0) for k in ("transient", "analysis", "acoustic", "heat"))
    return f"| {label} | " + " | ".join(cells) + f" | {cpu:.1f} |"


def kwave_steps(n, steps):
    """Seconds per k-Wave step on an n³ grid and the share of it in FFTs."""
    import scipy.fft

    from acoustic.field import PointForce, grid_for, run_field

    grid = grid_for(50e3, n=n, nt=steps)
    spent = {"fft": 0.0}
    originals = {name: getattr(scipy.fft, name) for name in ("fftn", "ifftn")}

    def timed(fn):
        def wrapper(*a, **kw):
            t = time.perf_counter()
            out = fn(*a, **kw)
            spent["fft"] += time.perf_counter() - t
            return out
        return wrapper

    sig = np.zeros(steps)
    sig[:10] = np.hanning(10)
    src = [PointForce((grid.center,) * 3, sig)]
    for name, fn in originals.items():
        setattr(scipy.fft, name, timed(fn))
    try:
        t0 = time.perf_counter()
        run_field(grid, src, record_surface=True)
        total = time.perf_counter() - t0
    finally:
        for name, fn in originals.items():
            setattr(scipy.fft, name, fn)
    return total / steps, spent["fft"] / total


def streamed_step(n, steps):
    """Seconds per step of acoustic.stream.run_field_streamed with one point force."""
    from acoustic.field import grid_for
    from acoustic.stream import StepSources, run_field_streamed

    grid = grid_for(50e3, n=n, nt=steps)
    cell = np.ravel_multi_index((grid.center,) * 3, (n,) * 3)
    t0 = time.perf_counter()
    run_field_streamed(grid, lambda k: StepSources([cell], force=np.array([[0.0, 0.0, 1.0 if k < 5 else 0.0]])))
    return (time.perf_counter() - t0) / steps


def time_to_answer() -> list[str]:
    """The cost of each state run of docs/energy_distribution.md, from its committed result file
    (bench/results/energy_distribution/, made by bench/energy_distribution.py): the figure users
    wait on, measured when the run was made rather than now."""
    rows = []
    for f in sorted(RESULTS.glob("*.json")):
        r = json.loads(f.read_text())
        cpu = sum(r["cpu_time"].values())
        wall = r["wall_time"].get("total", float("nan"))
        rel = 100 * r["input_power_half_width"] / abs(r["input_power"]) if r["input_power"] else float("nan")
        verdict = "steady, converged" if r["steady"] and r["converged"] else (
            "steady, not converged" if r["steady"] else "not steady")
        rows.append(f"| {r['state']} | {r['fidelity']} | {r['transient_periods']} + {r['analysis_periods']} "
                    f"| ±{rel:.1f} % | {verdict} | {cpu / 60:.1f} | {wall / 60:.1f} "
                    f"| {r['measured']['date']}, {r['measured']['commit']} |")
    if not rows:
        return ["No state run has a result file yet (`bench/energy_distribution.py`)."]
    checks = []
    fast = {r["state"]: r for r in (json.loads(f.read_text()) for f in sorted(RESULTS.glob("*_fast_*.json")))}
    rank = {"auto": 1, "standard": 2, "reference": 3}
    best = {}  # per state, the check run: finished before still going, then the highest fidelity
    for f in [f for f in sorted(RESULTS.glob("*.json")) if "_fast_" not in f.name] + sorted((RESULTS / "partial").glob("*.json")):
        q = json.loads(f.read_text())
        score = (not q.get("partial"), rank.get(q["fidelity"], 0))
        if q["state"] in fast and q["input_power"] and (q["state"] not in best or score > best[q["state"]][0]):
            best[q["state"]] = (score, q)
    for state, (_, q) in sorted(best.items()):
        ratio, hw = power_ratio(fast[state], q)
        which = "a run still going" if q.get("partial") else "its run"
        verdict = ("far from the 3 % a converged answer's fidelity may err by, so the fast rows above are times to "
                   "a converged answer of the fast model, not of the physics" if abs(ratio - 1) - hw > 0.03 else
                   "not shown beyond the 3 % a converged answer's fidelity may err by")
        checks.append(f"The fast preset's error on this bed, measured on state {state} against {which} at "
                      f"{q['fidelity']} fidelity ({q['transient_periods']} + {q['analysis_periods']} periods, "
                      f"{sum(q['cpu_time'].values()) / 3600:.1f} CPU-hours): fast's ⟨P_in⟩ is {ratio:.3g} ± {hw:.2g} "
                      f"times that run's, {verdict}.")
    return ["Each state of the paper on its own 17,048-ball bed, all three physics, `\"auto\"` windows "
            "(transient until steady, analysis until the 95 % interval of ⟨P_in⟩ is within ±2 %), one "
            "process on one core. CPU time is the DEM, sound, heat and write stages; wall time is what "
            "the run took on the machine as it was loaded then (the date and commit say when). The "
            "targets are a converged state e within 10 min of wall time and all five states within 1 h, "
            "on both cores.", "",
            "| state | fidelity | periods | ⟨P_in⟩ interval | window | CPU (min) | wall (min) | measured |",
            "|---|---|---:|---:|---|---:|---:|---|"] + rows + ([""] + checks if checks else [])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the reference preset (about 25 CPU minutes)")
    ap.add_argument("--time-to-answer", action="store_true",
                    help="rewrite only the doc's time-to-answer section from the result files (no runs)")
    ap.add_argument("--repeats", type=int, default=3, help="rounds of the recording-overhead runs (default 3)")
    args = ap.parse_args(argv)
    if args.time_to_answer:
        # the section reads committed result files only; the measured sections stay as they were
        text = DOC.read_text()
        head, rest = text.split("## Time to a converged answer\n", 1)
        tail = rest[rest.index("\n## "):]
        DOC.write_text(head + "## Time to a converged answer\n\n" + "\n".join(time_to_answer()) + "\n" + tail)
        print(DOC.read_text())
        return
    lines = [
        "# Performance",
        "",
        stamp("bench/performance.py" + (" --quick" if args.quick else "")) + " Wall time is what a user "
        "waits on this shared machine; CPU time (process "
        "time of the DEM, sound and heat stages) is what the other load on it does not inflate.",
        "",
        "## Stages",
        "",
        "| run | " + " | ".join(STAGES) + " | CPU (s) |",
        "|---|" + "---:|" * (len(STAGES) + 1),
    ]
    qs, _ = run(ROOT / "cases" / "quickstart.toml", [], "quickstart")
    lines.append(stage_row("quickstart (2000 balls, fast, dem + thermal + acoustic, 10 + 10 periods)", qs))
    extrap = []
    presets = ["fast", "standard"] + ([] if args.quick else ["reference"])
    for preset in presets:
        m, case = run(ROOT / "cases" / "state_e_gas_like.toml",
                      [f'case.fidelity="{preset}"', "drive.transient_periods=1", "drive.analysis_periods=2",
                       'case.physics=["dem", "thermal", "acoustic"]'], f"state_e_{preset}")
        lines.append(stage_row(f"state e, {preset}, 1 + 2 periods", m))
        c = m["cpu_time"]
        per_period = (c.get("transient", 0.0) + c.get("analysis", 0.0)) / 3
        extrap.append((preset, per_period, 40 * per_period + c.get("acoustic", 0.0) + c.get("heat", 0.0),
                       m["fidelity_knobs"]["steps_per_period"]))
    lines += ["", "State e over a fixed 20 + 20-period window, extrapolated from the per-period CPU time "
              "above (an `\"auto\"` window runs as many periods as its interval needs: see the time to "
              "answer in docs/energy_distribution.md):", "", "| preset | DEM steps per period | CPU s per period | full case (h) |",
              "|---|---:|---:|---:|"]
    for preset, pp, full, steps in extrap:
        lines.append(f"| {preset} | {steps:.0f} | {pp:.1f} | {full / 3600:.2f} |")

    lines += ["", "## What each recording costs the DEM", "",
              f"The quickstart bed, 1 transient + 4 analysis periods, each physics set run {args.repeats} times "
              "in interleaved rounds (so a change of the machine's load falls on all of them alike); CPU time "
              "of the analysis periods (records, heat booking in the kernels, sound sampling): the median, "
              "its overhead against the DEM-only median, and the range of the overhead over the rounds "
              "(each round against that round's DEM-only run).", "",
              "| physics | analysis CPU (s), median | overhead | range over rounds |", "|---|---:|---:|---:|"]
    sets = (["dem"], ["dem", "thermal"], ["dem", "acoustic"], ["dem", "thermal", "acoustic"])
    cpu = {tuple(p): [] for p in sets}
    for k in range(args.repeats):
        for phys in sets:
            m, _ = run(ROOT / "cases" / "quickstart.toml",
                       [f"case.physics={json.dumps(phys)}", "drive.transient_periods=1", "drive.analysis_periods=4"],
                       "overhead_" + "_".join(phys))
            cpu[tuple(phys)].append(m["cpu_time"]["analysis"])
    base = np.array(cpu[("dem",)])
    for phys in sets:
        a = np.array(cpu[tuple(phys)])
        rel = 100 * (a / base - 1)
        lines.append(f"| {' + '.join(phys)} | {np.median(a):.2f} | {100 * (np.median(a) / np.median(base) - 1):+.0f} % "
                     f"| {rel.min():+.0f} to {rel.max():+.0f} % |")

    lines += ["", "## k-Wave (sound field)", "",
              "Per step, set-up included, 2 FFT workers; `run_field` injects through k-Wave's k-space source "
              "filter, the streamed solver the pipeline uses (acoustic.stream) injects directly.", "",
              "| grid | run_field | share in FFTs | streamed |", "|---|---:|---:|---:|"]
    for n, steps in ((64, 40), (128, 10)):
        per, fft = kwave_steps(n, steps)
        lines.append(f"| {n}³ | {per * 1e3:.0f} ms | {100 * fft:.0f} % | {streamed_step(n, steps) * 1e3:.0f} ms |")

    lines += ["", "## Time to a converged answer", ""] + time_to_answer()

    # linked, not copied: bench/dem_throughput.py regenerates that page on its own schedule
    lines += ["", "## DEM throughput", "", "Particle-steps per second on the bench scenes and the paper's "
              "closed cup, beside LIGGGHTS where it is installed, and thread scaling: "
              "[performance_dem.md](performance_dem.md) (`bench/dem_throughput.py`). The per-step floor: "
              "[performance_overhead.md](performance_overhead.md) (`bench/dem_overhead.py`). What the sound "
              "record costs the analysis window, before and after it was made cheap: "
              "[performance_sound.md](performance_sound.md) (`bench/sound_overhead.py`)."]
    lines += ["", "## GPU", "", "No GPU has been lent to this project's sessions: the kernels have not yet "
              "been timed with `device=\"cuda\"` (the 3e8 particle-steps/s aim at 136k particles is unverified)."]
    DOC.write_text("\n".join(lines) + "\n")
    print(DOC.read_text())


if __name__ == "__main__":
    main()

"""The DEM's per-step overhead floor and what it costs small cases, before and after.

Measured, each in a fresh process (imports and compiled kernels as a user's run sees them):

- the per-step floor: CPU µs per plain step of ``Simulation.run`` (and of a loop of ``step()``)
  for 1, 10 and 100 balls in the paper's cup shaken at 100 Hz, Γ 6 (contacts softened 100x,
  dt 0.5 t_R, the quickstart's fidelity): at these sizes the step's physics costs a few µs, so
  what is left is the overhead;
- the 10-ball case end to end: ``cases/quickstart.toml`` with 10 balls and the DEM only,
  through ``coupling.stages.dem.run_dem`` with an empty settled-bed cache: imports, the model
  (restitution mapping), settle, transient, analysis;
- particle-steps per second on 2000-ball lattice beds (resting, dt 1e-6 with the real
  stiffness; and the same lattice shaken), to show the larger beds lost nothing;
- compiling: a first Simulation and 5 steps of 10 balls with an empty Warp kernel cache (what
  the first run after installing graindamp, or a new Warp, pays once).

With ``--baseline DIR`` (a checkout of older code, e.g. ``git worktree add /tmp/base 0a3384b``)
each measurement runs for the old code and this one in turn, ``--repeat`` times, and the table
gives both and their ratio per repetition (the machine is shared: ratios of neighbouring runs
are what to read). Writes docs/performance_overhead.md. Usage:
python bench/dem_overhead.py [--baseline DIR [--baseline-name NAME]] [--repeat 3] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import platform
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from bench import _provenance  # noqa: E402

# run in a fresh interpreter with the code under test first on sys.path; prints one JSON line
WORKER = r'''
import json, math, os, sys, time
t_start = time.perf_counter()
root, what, quick = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
sys.path.insert(0, root)
out = {}
cpu = time.process_time  # one thread: CPU time is what the load of a shared machine inflates least
if what == "floor":
    import numpy as np
    from dem.model import Container, Drive, Elastic, Friction, build_model, rayleigh_time
    from dem.packing import lattice_positions
    from dem.simulation import Simulation
    assert Simulation.__module__ == "dem.simulation" and sys.modules["dem"].__file__.startswith(root)
    steel, pmma, fr = Elastic(7800.0, 2.06e11, 0.3), Elastic(1190.0, 1.204e9, 0.37), Friction(0.92, 0.3, 0.01)
    steps = 1000 if quick else 3000
    for n in (1, 10, 100):
        m = build_model(np.full(n, 1e-3), steel, pmma, fr, fr, Container(0.036, 0.0375, True),
                        Drive(100.0, 6 * 9.79 / (2 * math.pi * 100) ** 2), 0.5 * rayleigh_time(1e-3, steel, 0.01),
                        stiffness_scale=0.01, restitution_mapping="edem")
        sim = Simulation(m, lattice_positions(n, 1e-3, m.container, 0))
        sim.run(300)
        best = math.inf
        for _ in range(3):
            t = cpu(); sim.run(steps); best = min(best, (cpu() - t) / steps)
        t = cpu()
        for _ in range(steps // 3):
            sim.step()
        out[f"run_{n}"] = best * 1e6
        out[f"step_{n}"] = (cpu() - t) / (steps // 3) * 1e6
elif what == "case":
    t0 = time.perf_counter()
    from coupling.case import load_case
    from coupling.stages.dem import run_dem
    import dem.simulation  # Warp
    out["import"] = time.perf_counter() - t0
    case = load_case(sys.argv[4])
    t0, c0 = time.perf_counter(), cpu()
    run = run_dem(case)
    out["dem"] = time.perf_counter() - t0
    out["dem_cpu"] = cpu() - c0
    for k in ("settle", "build", "transient", "analysis"):
        out[k] = run.times.get(k, 0.0)
    out["setup"] = out["dem"] - sum(out[k] for k in ("settle", "build", "transient", "analysis"))
    out["steps"] = run.sim.step_count
elif what == "compile":
    import tempfile
    import warp as wp
    wp.config.kernel_cache_dir = tempfile.mkdtemp(prefix="warp-cold-")  # nothing compiled yet
    import numpy as np
    from dem.model import Container, Drive, Elastic, Friction, build_model, rayleigh_time
    from dem.packing import lattice_positions
    from dem.simulation import Simulation
    steel, pmma, fr = Elastic(7800.0, 2.06e11, 0.3), Elastic(1190.0, 1.204e9, 0.37), Friction(0.92, 0.3, 0.01)
    m = build_model(np.full(10, 1e-3), steel, pmma, fr, fr, Container(0.036, 0.0375, True),
                    Drive(100.0, 1e-4), 0.5 * rayleigh_time(1e-3, steel, 0.01), stiffness_scale=0.01,
                    restitution_mapping="edem")
    t, c = time.perf_counter(), cpu()
    Simulation(m, lattice_positions(10, 1e-3, m.container, 0)).run(5)
    out["cold"], out["cold_cpu"] = time.perf_counter() - t, cpu() - c
elif what == "throughput":
    import numpy as np
    from dataclasses import replace
    from dem.model import Container, Drive, Elastic, Friction, build_model
    from dem.packing import lattice_positions
    from dem.simulation import Simulation
    steel, pmma, fr = Elastic(7800.0, 2.06e11, 0.3), Elastic(1190.0, 1.204e9, 0.37), Friction(0.92, 0.3, 0.01)
    n, rc = 2000, 0.036 * math.sqrt(2000 / 17048)
    drive = Drive(100.0, 6 * 9.79 / (2 * math.pi * 100) ** 2)
    for label, spacing, d in (("resting", 1.0, Drive(0.0, 0.0)), ("shaken", 1.06, drive)):
        m = build_model(np.full(n, 1e-3), steel, pmma, fr, fr, Container(rc, 0.0375, True), d, 1e-6)
        jitter = 0.0 if spacing == 1.0 else 0.02
        sim = Simulation(m, lattice_positions(n, 1e-3, m.container, 1, spacing=spacing, jitter=jitter))
        sim.run(300)
        steps = 300 if quick else 1500
        t = cpu(); sim.run(steps)
        out[label] = n * steps / (cpu() - t)
out["wall"] = time.perf_counter() - t_start
print(json.dumps(out))
'''

TEN_BALLS = """[case]
name = "ten"
seed = 0
physics = ["dem"]
fidelity = "fast"

[particles]
material = "steel_304"
diameter = 2.0e-3
count = 10

[container]
material = "pmma"
inner_diameter = 72.0e-3
inner_height = 37.5e-3
wall_thickness = 5.0e-3
lid = true

[drive]
frequency = 100.0
gamma = 6.0
transient_periods = 10
analysis_periods = 10
"""


def measure(root: Path, what: str, quick: bool, case: Path) -> dict:
    env = {**os.environ, "PYTHONDONTWRITEBYTECODE": "1"}
    with tempfile.TemporaryDirectory() as cache:  # no settled bed from an earlier run
        env["GRAINDAMP_CACHE"] = cache
        r = subprocess.run([sys.executable, "-c", WORKER, str(root), what, "1" if quick else "0", str(case)],
                           capture_output=True, text=True, env=env, cwd=cache)
    if r.returncode != 0:
        raise RuntimeError(f"{what} with {root} failed:\n{r.stderr[-3000:]}")
    return json.loads(r.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", type=Path, default=None, help="checkout of the code to compare with")
    ap.add_argument("--baseline-name", default=None, help="what the baseline is, for the doc (e.g. a commit)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="fewer steps (a smoke test of the script)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "performance_overhead.md")
    args = ap.parse_args()
    codes = {"before": args.baseline.resolve(), "after": ROOT} if args.baseline else {"now": ROOT}
    measures = ("floor", "case", "throughput", "compile")
    results = {c: {w: [] for w in measures} for c in codes}
    with tempfile.TemporaryDirectory() as tmp:
        case = Path(tmp) / "ten.toml"
        case.write_text(TEN_BALLS)
        for rep in range(args.repeat):
            for what in measures:
                for code, root in codes.items():
                    r = measure(root, what, args.quick, case)
                    results[code][what].append(r)
                    print(f"rep {rep + 1} {what:<10} {code:<6} " + "  ".join(
                        f"{k} {v:.4g}" for k, v in r.items()), flush=True)
    write_doc(args, codes, results)


def _cols(results, code, what, key):
    return [r[key] for r in results[code][what]]


def write_doc(args, codes, results):
    names = list(codes)
    both = len(names) == 2
    med = lambda xs: sorted(xs)[len(xs) // 2]

    def row(label, what, key, fmt, inverse=False):
        cells = [f"{med(_cols(results, c, what, key)):{fmt}}" for c in names]
        if both:  # ratio per repetition: old / new for times, new / old for rates
            a, b = (_cols(results, c, what, key) for c in names)
            ratios = [(y / x) if inverse else (x / y) for x, y in zip(a, b)]
            cells.append(", ".join(f"{q:.2f}" for q in ratios))
        return f"| {label} | " + " | ".join(cells) + " |"

    head = " | ".join(f"{c} (median)" for c in names) + (" | speed-up per repetition" if both else "")
    base = f" against {args.baseline_name or f'`{args.baseline}`'}" if both else ""
    lines = [
        "# DEM per-step overhead",
        "",
        f"Measured by `bench/dem_overhead.py` at commit {_provenance.commit()}{base} on "
        f"{platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, {time.strftime('%Y-%m-%d')}, {args.repeat} repetitions"
        f"{' (quick)' if args.quick else ''}, each measurement in a fresh process. The machine is shared "
        "and noisy: read the ratios of neighbouring runs.",
        "",
        f"| quantity | {head} |",
        "|---|" + "---:|" * (len(names) + both),
    ]
    balls = lambda n: f"{n} ball{'s' if n > 1 else ''}"
    for n in (1, 10, 100):
        lines.append(row(f"plain steps, `run`, {balls(n)}: µs/step", "floor", f"run_{n}", ".1f"))
    for n in (1, 10, 100):
        lines.append(row(f"`step()` one at a time, {balls(n)}: µs/step", "floor", f"step_{n}", ".1f"))
    for key, label in (("dem_cpu", "DEM total (run_dem), CPU time"), ("dem", "DEM total (run_dem)"), ("setup", "model and restitution mapping"),
                       ("settle", "settle (empty bed cache)"), ("transient", "transient, 10 periods"),
                       ("analysis", "analysis, 10 periods with records"), ("import", "imports (coupling, Warp)")):
        lines.append(row(f"10-ball case: {label}, s", "case", key, ".3g"))
    for key, label in (("resting", "resting lattice, dt 1e-6"), ("shaken", "shaken lattice, 100 Hz Γ 6, dt 1e-6")):
        lines.append(row(f"2000 balls, {label}: particle-steps/s", "throughput", key, ".3g", inverse=True))
    lines.append(row("first Simulation and 5 steps with an empty Warp kernel cache (compiling): CPU s",
                     "compile", "cold_cpu", ".3g"))
    lines.append(row("the same, wall s", "compile", "cold", ".3g"))
    steps = int(results[names[-1]]["case"][0]["steps"])
    lines += ["", f"The 10-ball case drives the bed for {steps} DEM steps (10 + 10 periods at dt = 0.5 t_R) "
              "after the settle. Speed-ups are old time / new time, or new rate / old rate. The per-step "
              "and particle-steps rows are CPU time of the (single-threaded) process; the 10-ball case rows "
              "wall time, as `run_dem` reports its stages, but for the CPU-time total.", ""]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

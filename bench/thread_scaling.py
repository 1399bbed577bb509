"""Threads on the scenes users run: one against two CPU threads on the paper's states, at the
knobs ``fidelity = "auto"`` gives them.

Each scene is a paper state case (cases/state_*.toml) at ``case.fidelity = "auto"`` (real
stiffness, dt 0.5 t_R on the 557 g bed), DEM only, its settled bed from graindamp's bed cache
(coupling.stages.dem: settled and cached on first use). The bed is first driven for
``--warm`` periods on one thread; every timed span then starts from that same state
(``Simulation.state`` / ``restore``), so one and two threads step the same particles through
the same part of the period, and the trajectories must agree bit for bit (checked: the
positions at the span's end, which the script compares and prints). Spans alternate 1, 2, 2,
1, ... so that a change of machine load hits both; the ratio is per adjacent pair, and the
doc gives the median and range.

One thread is graindamp's default path (the plain steps fused into one launch, issue 19 and
docs/performance_overhead.md); two threads split each launch of the per-step pair and particle
kernels in two ranges run at once (``dem.threads = 2``). Rates are wall-clock particle-steps
per second: threads only pay in wall time. A second core that is busy cannot pay: the header
gives the load at the start, and the script refuses to write the doc with ``--check-load`` when
the 1-minute load is above the core count minus one.

Writes docs/performance_threads.md. Usage:
python bench/thread_scaling.py [--states e,a] [--span 0.1] [--reps 2] [--warm 1]
"""

from __future__ import annotations

import argparse
import math
import os
from dataclasses import replace
from pathlib import Path
import sys
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench._provenance import stamp  # noqa: E402

DOC = ROOT / "docs" / "performance_threads.md"
CASES = {"a": "state_a_solid_like", "b": "state_b_micro_vibration", "c": "state_c_intermediate",
         "d": "state_d_strong", "e": "state_e_gas_like"}


def scene(key: str):
    """(case, model, settled positions) of a state at fidelity auto, DEM only."""
    from coupling.case import load_case
    from coupling.stages.dem import build, cache_dir, compaction, step_plan
    from dem.packing import settled_bed

    case = load_case(ROOT / "cases" / f"{CASES[key]}.toml", ['case.fidelity="auto"', 'case.physics=["dem"]'])
    plan = step_plan(case)
    model, _ = build(case, plan.time_step)
    x, _ = settled_bed(model, case.seed, cache_dir=cache_dir(), tolerance=case.dem.settle_tolerance,
                       max_time=case.dem.settle_time, compaction=compaction(case))
    return case, model, x, plan


def span(model, start: dict, x0, threads: int, steps: int):
    """Wall and CPU seconds of ``steps`` steps from ``start`` on ``threads`` threads, and the end positions."""
    from dem.simulation import Simulation

    sim = Simulation(replace(model, threads=threads), x0)
    sim.restore(start)
    sim.run(1)  # packs (and, the first time, compiles) the launches before the clock
    w, c = time.perf_counter(), time.process_time()
    sim.run(steps - 1)
    w, c = time.perf_counter() - w, time.process_time() - c
    return w, c, sim.x.numpy().copy(), sim.npairs / sim.n


def measure(key: str, span_periods: float, reps: int, warm: float) -> dict:
    from dem.simulation import Simulation

    case, model, x, plan = scene(key)
    sim = Simulation(model, x)
    t = time.perf_counter()
    sim.run(int(round(warm * plan.steps_per_period)))
    warm_s = time.perf_counter() - t
    start = sim.state()
    steps = max(2, int(round(span_periods * plan.steps_per_period)))
    runs = {1: [], 2: []}
    ends = {}
    for k in range(reps):
        for thr in ((1, 2) if k % 2 == 0 else (2, 1)):
            w, c, xe, pairs = span(model, start, x, thr, steps)
            runs[thr].append((w, c))
            ends.setdefault(thr, xe)
            print(f"  state {key}: {thr} thread(s), rep {k + 1}: {model.count * steps / w:.3g} particle-steps/s "
                  f"(wall {w:.1f} s, CPU {c:.1f} s)", flush=True)
    same = bool(np.array_equal(ends[1], ends[2]))
    ratios = [a[0] / b[0] for a, b in zip(runs[1], runs[2])]  # wall(1) / wall(2): the speed-up
    return {"state": key, "case": CASES[key], "drive": (case.drive.frequency, case.drive.gamma),
            "n": model.count, "dt": plan.time_step, "fraction": case.dem.time_step_fraction,
            "stiffness": case.dem.stiffness_scale, "steps": steps, "span": span_periods, "warm": warm,
            "warm_s": warm_s, "pairs": pairs, "runs": runs, "ratios": ratios, "identical": same}


def write(rows, head: str, args) -> None:
    lines = ["# Threads on the paper's states", "", head + " " + (
        "Wall-clock rates; a span of " + f"{args.span:g} period after {args.warm:g} driven from rest, "
        f"{args.reps} repetitions of each thread count, alternating."), "",
        "Each state's case at `case.fidelity = \"auto\"` (real stiffness, dt 0.5 t_R on the 557 g bed), DEM "
        "only, on its settled 17,048-ball bed; one thread is the default fused path, two threads split each "
        "launch of the per-step kernels in two ranges (`dem.threads = 2`). Every span starts from the same "
        "state, so both thread counts step the same particles through the same part of the period "
        "(bench/thread_scaling.py's docstring).", "",
        "| state | drive | dt | steps timed | pairs/particle | 1 thread (particle-steps/s) | 2 threads "
        "(particle-steps/s) | 2 threads over 1 (per pair) | CPU s per wall s, 2 threads | same bits |",
        "|---|---|---:|---:|---:|---:|---:|---|---:|---|"]
    for r in rows:
        rate = lambda thr: np.median([r["n"] * r["steps"] / w for w, _ in r["runs"][thr]])
        cpu2 = np.median([c / w for w, c in r["runs"][2]])
        q = r["ratios"]
        lines.append(f"| {r['state']} | {r['drive'][0]:g} Hz, Γ {r['drive'][1]:g} | {r['dt']:.3g} s "
                     f"({r['fraction']:g} t_R) | {r['steps']} | {r['pairs']:.2f} | {rate(1):.3g} | {rate(2):.3g} | "
                     f"{np.median(q):.2f} ({min(q):.2f}–{max(q):.2f}) | {cpu2:.2f} | "
                     f"{'yes' if r['identical'] else 'NO'} |")
    lines += ["", "`CPU s per wall s` is the process's CPU time over the span's wall time: 2.0 would be "
              "both threads busy all the span; what it lacks is the time one thread waits for the other "
              "(the ranges are split by count, not by work) or the second core is taken by other load.", ""]
    DOC.write_text("\n".join(lines) + "\n")
    print(DOC.read_text())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", default="e,a", help="comma-separated state letters (default e,a)")
    ap.add_argument("--span", type=float, default=0.1, help="periods timed per span (default 0.1)")
    ap.add_argument("--reps", type=int, default=2, help="spans of each thread count (default 2)")
    ap.add_argument("--warm", type=float, default=1.0, help="periods driven from rest first (default 1)")
    ap.add_argument("--check-load", action="store_true",
                    help="exit without writing the doc when the machine's load leaves no idle core")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    if args.check_load and load > (os.cpu_count() or 1) - 1:
        sys.exit(f"load {load:.1f} on {os.cpu_count()} cores: no idle core for a second thread; not measured")
    head = stamp("bench/thread_scaling.py", exclude=("docs/performance_threads.md",))
    rows = [measure(k, args.span, args.reps, args.warm) for k in args.states.split(",")]
    write(rows, head, args)


if __name__ == "__main__":
    main()

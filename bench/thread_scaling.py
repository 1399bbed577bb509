"""Threads on the scenes users run: one against two CPU threads on the paper's states, at the
knobs ``fidelity = "auto"`` gives them.

Each scene is a paper state case (cases/state_*.toml; ``q``: the 2000-ball quickstart) at
``case.fidelity = "auto"`` (real stiffness, dt 0.5 t_R on the 557 g bed; the quickstart's
2-layer bed is softened, docs/fidelity_auto.md), DEM only, its settled bed from graindamp's bed cache
(coupling.stages.dem: settled and cached on first use). The bed is first driven for
``--warm`` periods on one thread; every timed span then starts from that same state
(``Simulation.state`` / ``restore``), so one and two threads step the same particles through
the same part of the period, and the trajectories must agree bit for bit (checked: the
positions at the span's end, which the script compares and prints). Spans alternate 1, 2, 2,
1, ... so that a change of machine load hits both; the ratio is per adjacent pair, and the
doc gives the median and range.

One thread is graindamp's default path for the bed (dem.simulation: the per-step pair and
particle launches from ``FUSE_BELOW`` particles, the fused kernel below); two threads split
each per-step launch in two ranges run at once (``dem.threads = 2``, from ``SPLIT_MIN``
particles).

Two more tables set those two thresholds: ``--sizes``, shaken touching HCP lattices of N
balls (real stiffness, dt 0.5 t_R, 100 Hz, Γ 6, after 3000 steps) on one and two threads with
the split forced at every size; and ``--fuse``, the fused kernel against the per-step launches
on one thread for small beds (stiffness 0.01, dt 0.5 t_R, CPU time). Rates are wall-clock particle-steps
per second: threads only pay in wall time. A second core that is busy cannot pay: the header
gives the load at the start, and the script refuses to write the doc with ``--check-load`` when
the 1-minute load is above the core count minus one.

Writes docs/performance_threads.md. Usage:
python bench/thread_scaling.py [--states e,a,q] [--span 0.05] [--reps 2] [--warm 0.5]
[--sizes 2000,4000,8000] [--fuse 10,300,2000]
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
         "d": "state_d_strong", "e": "state_e_gas_like", "q": "quickstart"}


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


def _one_process(model, start, x0, steps, barrier):
    """Worker of ``two_processes``: the one-thread span, timed from a barrier both workers pass."""
    from dem.simulation import Simulation

    sim = Simulation(replace(model, threads=1), x0)
    sim.restore(start)
    sim.run(1)
    barrier.wait()
    t = time.perf_counter()
    sim.run(steps - 1)
    return time.perf_counter() - t


def two_processes(model, start, x0, steps) -> float:
    """Wall seconds of the one-thread span when two processes step it at once (the longer of
    the two): what both cores give to independent runs, the ceiling a split can aim at."""
    import multiprocessing as mp

    ctx = mp.get_context("spawn")
    with ctx.Manager() as mgr:
        barrier = mgr.Barrier(2)
        with ctx.Pool(2) as pool:
            return max(pool.starmap(_one_process, [(model, start, x0, steps, barrier)] * 2))


def measure(key: str, span_periods: float, reps: int, warm: float) -> dict:
    from dem.simulation import Simulation

    case, model, x, plan = scene(key)
    sim = Simulation(model, x)
    sim.run(int(round(warm * plan.steps_per_period)))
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
    pair = [two_processes(model, start, x, steps) for _ in range(reps)]
    print(f"  state {key}: two one-thread processes at once: {2 * model.count * steps / np.median(pair):.3g} "
          "particle-steps/s in all", flush=True)
    same = bool(np.array_equal(ends[1], ends[2]))
    ratios = [a[0] / b[0] for a, b in zip(runs[1], runs[2])]  # wall(1) / wall(2): the speed-up
    return {"state": key if key != "q" else "quickstart", "drive": (case.drive.frequency, case.drive.gamma),
            "n": model.count, "dt": plan.time_step, "fraction": case.dem.time_step_fraction, "steps": steps,
            "pairs": pairs, "runs": runs, "ratios": ratios, "identical": same, "two_processes": pair}


def _alternate(n, stiffness, settle, reps, variants, span, clock, record_every=0):
    """Seconds a step of each variant (name -> function that sets up a Simulation of the shaken
    lattice) over ``span`` steps (recorded every ``record_every``) from one state ``settle``
    steps and one untimed step in, alternating the variants."""
    from dem.simulation import Simulation

    m, x = _lattice(n, stiffness)
    sim = Simulation(m, x)
    sim.run(settle)
    start = sim.state()
    names = list(variants)
    res = {k: [] for k in names}
    for k in range(reps):
        for name in (names if k % 2 == 0 else names[::-1]):
            s = variants[name](Simulation, m, x)
            s.restore(start)
            s.run(1)
            t = clock()
            s.run(span, record_every=record_every, on_sample=(lambda q: None) if record_every else None)
            res[name].append((clock() - t) / span)
    return res


def _split_forced(threads):
    def make(Simulation, m, x):
        s = Simulation(replace(m, threads=threads), x)
        s.SPLIT_MIN, s.FUSE_BELOW = 1, 0  # per-step launches, split at any size
        return s
    return make


def _fused(on):
    def make(Simulation, m, x):
        s = Simulation(m, x)
        s.FUSE_BELOW = 10**9 if on else 0
        return s
    return make


def lattice_split(sizes, reps: int) -> list[dict]:
    """One and two threads on shaken lattices of each size, the split forced (SPLIT_MIN = 1): wall time."""
    out = []
    for n in sizes:
        res = _alternate(n, 1.0, 3000, reps, {1: _split_forced(1), 2: _split_forced(2)}, 1999, time.perf_counter)
        q = [a / b for a, b in zip(res[1], res[2])]
        print(f"  lattice {n}: {1e6 * np.median(res[1]):.0f} / {1e6 * np.median(res[2]):.0f} us a step, "
              f"x{np.median(q):.2f}", flush=True)
        out.append({"n": n, "one": res[1], "two": res[2], "ratios": q})
    return out


def fuse_rows(sizes, reps: int) -> list[dict]:
    """CPU µs a step of the fused kernel and of the per-step launches, one thread, small beds."""
    out = []
    for n in sizes:
        res = _alternate(n, 0.01, 2000, reps, {True: _fused(True), False: _fused(False)}, 3000, time.process_time, 100)
        print(f"  fuse {n}: fused {1e6 * np.median(res[True]):.1f}, per-step {1e6 * np.median(res[False]):.1f} "
              "CPU us a step", flush=True)
        out.append({"n": n, "fused": res[True], "per_step": res[False]})
    return out


def _lattice(n, stiffness):
    """A touching HCP lattice of n 2 mm steel balls in a closed cup widened to the paper's bed
    height, shaken at 100 Hz, Γ 6, dt 0.5 t_R at ``stiffness``: (model, positions)."""
    from dem.model import Container, Drive, Elastic, Friction, build_model, rayleigh_time
    from dem.packing import lattice_positions

    steel, pmma, fr = Elastic(7800.0, 2.06e11, 0.3), Elastic(1190.0, 1.204e9, 0.37), Friction(0.92, 0.3, 0.01)
    rc = 0.036 * math.sqrt(max(n, 300) / 17048)  # the paper's bed height
    m = build_model(np.full(n, 1e-3), steel, pmma, fr, fr, Container(rc, 0.0375, True),
                    Drive(100.0, 6 * 9.79 / (2 * math.pi * 100) ** 2),
                    0.5 * rayleigh_time(1e-3, steel, stiffness), stiffness_scale=stiffness)
    return m, lattice_positions(n, 1e-3, m.container, 1, spacing=1.0, jitter=0.0)


def write(rows, head: str, args, sizes=(), fuse=()) -> None:
    lines = ["# Threads on the paper's states", "", head + " " + (
        "Wall-clock rates; a span of " + f"{args.span:g} period after {args.warm:g} driven from rest, "
        f"{args.reps} repetitions of each thread count, alternating."), "",
        "Each state's case at `case.fidelity = \"auto\"` (real stiffness, dt 0.5 t_R on the 557 g bed; the "
        "2000-ball quickstart softened as auto softens its 2-layer bed), DEM only, on its settled bed; one thread "
        "is the default path (per-step launches from 1000 balls, the fused kernel below), two threads split each "
        "launch of the per-step kernels in two ranges (`dem.threads = 2`, from 8192 balls: the quickstart's row "
        "forces nothing, so there both counts run one thread). Every span starts from the same "
        "state, so both thread counts step the same particles through the same part of the period "
        "(bench/thread_scaling.py's docstring).", "",
        "| state | drive | balls | dt | steps timed | pairs/particle | 1 thread (particle-steps/s) | 2 threads "
        "(particle-steps/s) | 2 threads over 1 (per pair) | CPU s per wall s, 2 threads | two 1-thread processes "
        "at once over 1 | same bits |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---|"]
    for r in rows:
        rate = lambda thr: np.median([r["n"] * r["steps"] / w for w, _ in r["runs"][thr]])
        cpu2 = np.median([c / w for w, c in r["runs"][2]])
        q = r["ratios"]
        lines.append(f"| {r['state']} | {r['drive'][0]:g} Hz, Γ {r['drive'][1]:g} | {r['n']} | {r['dt']:.3g} s "
                     f"({r['fraction']:g} t_R) | {r['steps']} | {r['pairs']:.2f} | {rate(1):.3g} | {rate(2):.3g} | "
                     f"{np.median(q):.2f} ({min(q):.2f}–{max(q):.2f}) | {cpu2:.2f} | "
                     f"{2 * np.median([w for w, _ in r['runs'][1]]) / np.median(r['two_processes']):.2f} | "
                     f"{'yes' if r['identical'] else 'NO'} |")
    lines += ["", "`CPU s per wall s` is the process's CPU time over the span's wall time: 2.0 would be "
              "both threads busy all the span; what it lacks is the time one thread waits for the other "
              "(pairs are split by count, particles by the pair records they gather) or the second core is "
              "taken by other load. `two 1-thread processes at once` is twice the one-thread span's time over "
              "the time two processes took to step it at the same time, each on one thread (the longer of the "
              "two): what the machine's two cores give independent runs (a sweep's two workers), and so about "
              "the most a split of one run can reach here.", ""]
    if sizes:
        lines += ["## Where a split pays (`SPLIT_MIN`)", "",
                  "Shaken touching HCP lattices (2 mm steel, real stiffness, dt 0.5 t_R, 100 Hz, Γ 6, cup widened to "
                  "the paper's bed height), 1999 steps after 3000, per-step launches, the split forced at every size; "
                  "wall µs a step, medians:", "",
                  "| balls | 1 thread | 2 threads | 2 over 1 (per pair) |", "|---:|---:|---:|---|"]
        for r in sizes:
            q = r["ratios"]
            lines.append(f"| {r['n']} | {1e6 * np.median(r['one']):.0f} | {1e6 * np.median(r['two']):.0f} | "
                         f"{np.median(q):.2f} ({min(q):.2f}–{max(q):.2f}) |")
        lines += ["", "Each step hands two launches to the second thread and waits for both; below a few thousand "
                  "balls that costs more than half a step saves.", ""]
    if fuse:
        lines += ["## Where the fused kernel pays (`FUSE_BELOW`)", "",
                  "One thread, stiffness 0.01, dt 0.5 t_R, the same lattices (a 300-ball cup for the smaller beds), "
                  "3000 steps recorded every 100 after 2000; CPU µs a step, medians:", "",
                  "| balls | fused kernel | per-step launches |", "|---:|---:|---:|"]
        for r in fuse:
            lines.append(f"| {r['n']} | {1e6 * np.median(r['fused']):.1f} | {1e6 * np.median(r['per_step']):.1f} |")
        lines += ["", "The fused kernel saves the per-step Python of a launch; the per-step launches run each body "
                  "in its own loop, which on large beds is faster than the fused kernel's one loop over both.", ""]
    DOC.write_text("\n".join(lines) + "\n")
    print(DOC.read_text())


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", default="e,a,q", help="comma-separated state letters, q the quickstart (default e,a,q)")
    ap.add_argument("--span", type=float, default=0.05, help="periods timed per span (default 0.05)")
    ap.add_argument("--reps", type=int, default=2, help="spans of each thread count (default 2)")
    ap.add_argument("--warm", type=float, default=0.5, help="periods driven from rest first (default 0.5)")
    ap.add_argument("--sizes", default="2000,4000,8000", help="lattice sizes of the split table ('' for none)")
    ap.add_argument("--fuse", default="10,300,2000", help="bed sizes of the fused-kernel table ('' for none)")
    ap.add_argument("--check-load", action="store_true",
                    help="exit without writing the doc when the machine's load leaves no idle core")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    if args.check_load and load > (os.cpu_count() or 1) - 1:
        sys.exit(f"load {load:.1f} on {os.cpu_count()} cores: no idle core for a second thread; not measured")
    head = stamp("bench/thread_scaling.py", exclude=("docs/performance_threads.md",))
    rows = [measure(k, args.span, args.reps, args.warm) for k in filter(None, args.states.split(","))]
    sizes = lattice_split([int(n) for n in filter(None, args.sizes.split(","))], args.reps)
    fuse = fuse_rows([int(n) for n in filter(None, args.fuse.split(","))], args.reps)
    write(rows, head, args, sizes, fuse)


if __name__ == "__main__":
    main()

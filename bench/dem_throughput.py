"""DEM throughput: particle-steps per second, split by stage, and its growth with N.

Scene (issue 2): a settled 2 mm, 557 g steel bed (17,048 particles) in the paper's container,
shaken at 100 Hz, Γ = 6, dt = 1e-6 s, timed over one whole drive period after one transient
period (a Γ = 6 bed flies for part of each period, so a shorter sample would time either
the flight or the impact). The N-scaling rows (2k ... 136k) use touching HCP lattice beds of
2 mm spheres resting under gravity (no drive) in containers widened so that the bed height
stays that of the paper's bed: settling 136k particles would take longer than the benchmark
itself, and a resting lattice is the densest contact state (the table prints pairs and
contacts per particle so the scenes can be compared).

Prints a table and writes docs/performance_dem.md. Usage: python bench/dem_throughput.py [--quick]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import math
import os
from pathlib import Path
import platform
import sys
import time

import numpy as np
import warp as wp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from dem.model import Container, Drive, Elastic, Friction, build_model  # noqa: E402
from dem.packing import lattice_positions, settled_bed  # noqa: E402
from dem.simulation import Simulation  # noqa: E402

STEEL = Elastic(7800.0, 2.06e11, 0.3)
PMMA = Elastic(1190.0, 1.204e9, 0.37)
FR = Friction(0.92, 0.3, 0.01)
G = 9.79


def model(n, rc, threads, dt=1e-6, device="cpu"):
    f, gamma = 100.0, 6.0
    return build_model(np.full(n, 1e-3), STEEL, PMMA, FR, FR, Container(rc, 0.0375, True),
                       Drive(f, gamma * G / (2 * math.pi * f) ** 2), dt, threads=threads, device=device)


def timed_steps(sim, n_steps):
    """Wall time per kernel family over n_steps (launches are synchronous on the CPU).

    With several threads the launches overlap, so only the total is meaningful: the split is
    reported for one thread only, where the steps run through the per-step pair and particle
    kernels to be timed apart (``fuse_steps`` off: a one-thread run otherwise takes its plain
    steps in the fused kernel, the same bits at less launch overhead, docs/performance_overhead.md).
    """
    from dem import simulation as S

    orig, orig_replay = wp.launch, S._Replay.launch
    acc = {"forces": 0.0, "integration": 0.0, "neighbours": 0.0}
    fam = {id(sim.pair_kernel): "forces", id(sim.particle_kernel): "integration"}

    def timed(kernel, dim, *a, **kw):
        t = time.perf_counter()
        r = orig(kernel, dim, *a, **kw)
        acc[fam.get(id(kernel), "neighbours")] += time.perf_counter() - t
        return r

    def timed_replay(rec):  # the step kernels run as pre-packed launches
        t = time.perf_counter()
        orig_replay(rec)
        acc[fam.get(id(rec.cmd.kernel), "neighbours")] += time.perf_counter() - t

    if sim.threads == 1:
        sim.fuse_steps = False
        sim.step()  # compiles the per-step kernels before the clock starts
        wp.launch, S._Replay.launch = timed, timed_replay
    try:
        rb0 = sim.rebuilds
        t0 = time.perf_counter()
        for _ in range(n_steps):
            sim.step()
        total = time.perf_counter() - t0
    finally:
        wp.launch, S._Replay.launch = orig, orig_replay
        sim.fuse_steps = True
    acc["other"] = total - sum(acc.values())
    if sim.threads > 1:
        acc = dict.fromkeys(acc, float("nan"))
    return total, acc, sim.rebuilds - rb0


def row(label, sim, n_steps):
    sim.run(300)  # warm up: compile, first rebuild, a resting lattice compresses into contact
    total, acc, rebuilds = timed_steps(sim, n_steps)
    n = sim.n
    npair = sim.npairs / n
    contacts = float(sim.p_on.numpy()[: sim.npairs].sum()) / n  # at the end of the timed steps
    r = {"label": label, "N": n, "threads": sim.threads, "steps": n_steps,
         "rate": n * n_steps / total, "pairs": npair, "contacts": contacts, "rebuilds": rebuilds,
         **{k: v / total for k, v in acc.items()}}
    print(f"{label:<34} N={n:>7} thr={sim.threads} {r['rate']:.3g} particle-steps/s  "
          f"forces {r['forces']:.0%} integration {r['integration']:.0%} neighbours {r['neighbours']:.0%} "
          f"other {r['other']:.0%}  pairs/p {npair:.2f} contacts/p {contacts:.2f} rebuilds {rebuilds}",
          flush=True)
    return r


def _one_process(x, transient, steps, barrier, device):
    """Worker of ``two_processes``: one single-threaded run of the shaken bed."""
    sim = Simulation(model(17048, 0.036, 1, device=device), x)
    sim.run(transient)
    barrier.wait()
    t0 = time.perf_counter()
    sim.run(steps)
    return sim.n * steps, t0, time.perf_counter()


def two_processes(x, transient, steps, device):
    """Both cores through independent runs (what a sweep's two workers do): aggregate
    particle-steps per second from the first start to the last finish of two processes that
    each step the shaken bed on one thread."""
    import multiprocessing as mp
    ctx = mp.get_context("spawn")
    with ctx.Manager() as mgr:
        barrier = mgr.Barrier(2)
        with ctx.Pool(2) as pool:
            res = pool.starmap(_one_process, [(x, transient, steps, barrier, device)] * 2)
    work = sum(r[0] for r in res)
    span = max(r[2] for r in res) - min(r[1] for r in res)
    rate = work / span
    print(f"{'settled 17k, two processes at once':<34} N=  17048 x2  {rate:.3g} particle-steps/s in all", flush=True)
    return {"label": "settled 17k, 100 Hz Γ6, dt 1e-6, 1 period, two single-threaded processes at once",
            "N": 17048, "threads": "1 + 1", "steps": steps, "rate": rate, "pairs": float("nan"),
            "contacts": float("nan"), "rebuilds": "", **dict.fromkeys(("forces", "integration", "neighbours", "other"), float("nan"))}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer steps, no 136k row")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", default=str(ROOT / "docs" / "performance_dem.md"))
    args = ap.parse_args()
    steps = 100 if args.quick else 400
    rows = []
    rc_paper = 0.036
    # the paper's scene: a settled bed
    m1 = model(17048, rc_paper, 1, device=args.device)
    t0 = time.perf_counter()
    cache = Path(os.environ.get("GRAINDAMP_CACHE", Path.home() / ".cache" / "graindamp")) / "beds"
    x, rep = settled_bed(m1, 1, cache_dir=cache)
    print(f"settled bed: {time.perf_counter() - t0:.1f} s ({'cached' if rep.get('cached') else 'settled now'})")
    period_steps = 10000 if not args.quick else 2000
    for thr in (1, 2) if args.device == "cpu" else (1,):
        sim = Simulation(model(17048, rc_paper, thr, device=args.device), x)
        sim.run(period_steps if not args.quick else 500)  # transient
        rows.append(row("settled 17k, 100 Hz Γ6, dt 1e-6, 1 period", sim, period_steps))
    if args.device == "cpu":
        rows.append(two_processes(x, period_steps + 300 if not args.quick else 800, period_steps, args.device))
    # growth with N: lattice beds with the paper's bed height
    sizes = (2000, 17048, 68192) if args.quick else (2000, 17048, 68192, 136384)
    for n in sizes:
        rc = rc_paper * math.sqrt(n / 17048)
        m = replace(model(n, rc, 1, device=args.device), drive=Drive(0.0, 0.0))
        xl = lattice_positions(n, 1e-3, m.container, 1, spacing=1.0, jitter=0.0)
        rows.append(row("resting lattice, dt 1e-6", Simulation(m, xl), max(50, steps * 17048 // n // 2)))
    if args.device == "cpu":  # the dense bed with two threads
        m = replace(model(17048, rc_paper, 2, device=args.device), drive=Drive(0.0, 0.0))
        xl = lattice_positions(17048, 1e-3, m.container, 1, spacing=1.0, jitter=0.0)
        rows.append(row("resting lattice, dt 1e-6, 2 threads", Simulation(m, xl), max(50, steps // 2)))
    lat = [r for r in rows if r["label"] == "resting lattice, dt 1e-6"]
    ns = np.array([r["N"] for r in lat], float)
    cost = np.array([1.0 / r["rate"] * r["N"] for r in lat])  # seconds per step
    expo = float(np.polyfit(np.log(ns), np.log(cost), 1)[0])
    print(f"time per step grows as N^{expo:.3f}")
    write_doc(Path(args.out), rows, expo, args)


def write_doc(path, rows, expo, args):
    lines = [
        "# DEM throughput",
        "",
        f"Measured by `bench/dem_throughput.py` on {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cores, device `{args.device}`, warp {wp.config.version}, "
        f"{time.strftime('%Y-%m-%d')}. Absolute times on this shared machine are noisy; ratios in one run are not.",
        "",
        "| scene | N | threads | particle-steps/s | forces | integration + walls | neighbours | other | pairs/particle | contacts/particle | rebuilds |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    def cell(v, spec):  # stages are not split with several threads or processes
        return "–" if isinstance(v, float) and math.isnan(v) else format(v, spec)

    for r in rows:
        lines.append(f"| {r['label']} | {r['N']} | {r['threads']} | {r['rate']:.3g} | {cell(r['forces'], '.0%')} | "
                     f"{cell(r['integration'], '.0%')} | {cell(r['neighbours'], '.0%')} | {cell(r['other'], '.0%')} | "
                     f"{cell(r['pairs'], '.2f')} | {cell(r['contacts'], '.2f')} | {r['rebuilds']} |")
    for scene, label in (("shaken bed", "settled"), ("dense resting 17k lattice", "resting lattice")):
        rate = {r["threads"]: r["rate"] for r in rows if r["label"].startswith(label) and r["N"] == 17048}
        if 1 in rate and 2 in rate:
            lines += ["", f"Two threads against one on the {scene}: {rate[2] / rate[1]:.2f}x."]
        if 1 in rate and "1 + 1" in rate:
            lines += ["", f"Two single-threaded processes at once against one on the {scene}: "
                          f"{rate['1 + 1'] / rate[1]:.2f}x in all (the way `graindamp sweep` uses both cores)."]
    lines += ["", f"Time per step grows as N^{expo:.3f} over the lattice rows (1.0 is linear).", "",
              "Stages: *forces* is the pair kernel (contact law for every pair of the Verlet list); "
              "*integration + walls* is the particle kernel (wall contacts, gathering the pair forces, "
              "velocity-Verlet kicks and drift, the energy ledger); *neighbours* is every kernel of the "
              "Verlet-list rebuilds (cell sort, re-ordering, pair search, history transfer); *other* is "
              "Python-side overhead. The one-thread rows run the per-step kernels so that the stages can "
              "be timed apart; by default a one-thread run takes its plain steps in one fused kernel (the "
              "same bits, less launch overhead: `bench/dem_overhead.py`, docs/performance_overhead.md).", "",
              "Threads split each kernel launch into ranges run at once. On this machine that pays on a "
              "dense bed, where the contact law dominates, and loses on the shaken bed, where both kernels "
              "mostly stream memory: there two independent runs (sweep workers) are the way to use both "
              "cores, and `dem.threads` stays 1 by default.", ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

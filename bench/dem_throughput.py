"""DEM throughput: graindamp against LIGGGHTS 3.8 on the same scenes, then graindamp's stages and threads.

The comparison (issue 19). Both codes run the same scene on one core: the same particle
positions, container, drive, material numbers (read from the graindamp Model, written into the
LIGGGHTS deck by bench/_liggghts.py), gravity, skin and dt. Scenes:

- state e: the settled 2 mm, 557 g steel bed (17,048 particles) in the paper's closed PMMA cup,
  100 Hz, Γ = 6, timed over one whole drive period after one transient period (a Γ = 6 bed
  flies for part of each period, so a shorter sample would time either the flight or the impact);
- state a: the same bed at 50 Hz, Γ = 0.8 (dense, never leaves the floor), a tenth of a period
  after a tenth (dense all period: a full one would cost each code ten minutes here), the bed
  starting with the cup's velocity at t = 0 rather than from rest;
- the resting touching HCP lattice (below) at 17k and 136k, after 300 warm-up steps.

The codes alternate (graindamp, LIGGGHTS, LIGGGHTS, graindamp) so that a change of machine load
hits both; each timed span is the measured period only (LIGGGHTS: the loop time of the deck's
second ``run``). Per scene the doc gives both rates, the ratio of each repetition pair and, as a
check that the two simulated the same state, the mean particle–particle contacts per particle
and the mean translational kinetic energy over the measured period, sampled at the same steps.

``--mesh-check`` adds state e with a coarser LIGGGHTS cup: how much of LIGGGHTS's cost is its
mesh.

The stage split and thread rows: the state e scene again, graindamp only. The N-scaling rows
(2k ... 136k) use touching HCP lattice beds of 2 mm spheres resting under gravity (no drive) in
containers widened so that the bed height stays that of the paper's bed: settling 136k
particles would take longer than the benchmark itself, and a resting lattice is the densest
contact state (the table prints pairs and contacts per particle so the scenes can be compared).

Prints the tables and writes docs/performance_dem.md; the results also go to
$TMPDIR/dem_throughput.json, from which ``--render`` re-writes the page without measuring.
Without ``liggghts`` on PATH the LIGGGHTS rows are skipped (one printed line; the doc says so).
Usage: python bench/dem_throughput.py [--quick] [--reps N] [--mesh-check] [--skip-136k]
[--quick-stages] [--bed settled.npz] [--render results.json]
"""

from __future__ import annotations

import argparse
from dataclasses import replace
import math
import os
from pathlib import Path
import sys
import time

import numpy as np
import warp as wp

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench import _liggghts as L  # noqa: E402
from bench._provenance import stamp  # noqa: E402

from dem.model import Container, Drive, Elastic, Friction, build_model  # noqa: E402
from dem.packing import lattice_positions, settled_bed  # noqa: E402
from dem.simulation import Simulation  # noqa: E402

STEEL = Elastic(7800.0, 2.06e11, 0.3)
PMMA = Elastic(1190.0, 1.204e9, 0.37)
FR = Friction(0.92, 0.3, 0.01)
G = 9.79


# facets of the coarse cup of --mesh-check (16 times an odd number, see bench/_liggghts._cap)
MESH_CHECK = 176


def model(n, rc, threads, dt=1e-6, device="cpu", f=100.0, gamma=6.0):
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


# ------------------------------------------------------------------ graindamp against LIGGGHTS
def graindamp_span(m, x, transient, steps, every, vz=0.0):
    """graindamp's default path (fused steps, one thread): particle-steps/s over ``steps`` after
    ``transient`` from rest (or all moving up at ``vz``), with the mean contacts per particle and
    kinetic energy sampled every ``every``."""
    sim = Simulation(m, x, np.tile([0.0, 0.0, vz], (m.count, 1)))
    sim.run(transient, record_every=every, on_sample=lambda s: None)  # compiles before the clock
    seen = []
    on = lambda s: seen.append((s.pp_contacts, s.kinetic_translational))
    t0 = time.perf_counter()
    sim.run(steps, record_every=every, on_sample=on)
    dt = time.perf_counter() - t0
    c, ke = np.array(seen).T
    return {"rate": m.count * steps / dt, "contacts": float(c.mean()) / m.count, "ke": float(ke.mean())}


def liggghts_span(m, x, transient, steps, every, workdir, vz=0.0, segments=None):
    """The same span in LIGGGHTS: the loop time of the deck's second run, thermo rows of it."""
    runs = L.run(m, x, workdir, [transient, steps], every, extra=f"velocity all set 0. 0. {vz!r}" if vz else "",
                 segments=segments)
    r = runs[-1]
    th = r["thermo"]
    keep = th["step"] > th["step"][0]  # the row of the run's first step is the transient's last
    # contact/atom counts each contact for both bodies
    return {"rate": r["atoms"] * r["steps"] / r["loop"],
            "contacts": float(th["ncont"][keep].mean()) / 2.0 / r["atoms"],
            "ke": float(th["kineng"][keep].mean())}


def compare(label, m, x, transient, steps, every, reps, workdir, vz=0.0, segments=None):
    """Alternate the codes (g, L, L, g, ...) and return one row with every repetition."""
    have = L.executable() is not None
    g, lg = [], []
    for k in range(reps):
        order = ("g", "L") if k % 2 == 0 else ("L", "g")
        for code in order:
            if code == "g":
                g.append(graindamp_span(m, x, transient, steps, every, vz))
                r = g[-1]
            elif have:
                where = Path(workdir) / f"{label.split(',')[0].replace(' ', '_')}-{m.count}-{k}"
                lg.append(liggghts_span(m, x, transient, steps, every, where, vz, segments))
                r = lg[-1]
            else:
                continue
            print(f"  {label:<26} N={m.count:>7} {'graindamp' if code == 'g' else 'LIGGGHTS':<9} rep {k + 1}: "
                  f"{r['rate']:.3g} particle-steps/s, contacts/p {r['contacts']:.2f}, "
                  f"<KE> {r['ke']:.3g} J", flush=True)
    med = lambda rs, k: float(np.median([r[k] for r in rs])) if rs else float("nan")
    row = {"label": label, "N": m.count, "steps": steps, "g": g, "L": lg,
           "g_rate": med(g, "rate"), "L_rate": med(lg, "rate"),
           "ratios": [a["rate"] / b["rate"] for a, b in zip(g, lg)]}
    if lg:
        print(f"{label:<28} graindamp/LIGGGHTS {row['g_rate'] / row['L_rate']:.2f} (medians), per pair "
              + ", ".join(f"{q:.2f}" for q in row["ratios"]), flush=True)
    return row


def comparison(x, args, rc_paper):
    """The issue-19 scenes, both codes (the LIGGGHTS files in a temporary folder, removed after)."""
    import tempfile
    if L.executable() is None:
        print("liggghts is not on PATH: the LIGGGHTS rows are skipped")
    q = args.quick
    period = lambda f: int(round(1.0 / f / 1e-6))
    rows = []
    with tempfile.TemporaryDirectory(prefix="dem_vs_liggghts-") as work:
        # state e: one period after one, from rest. State a: a tenth of a period after a tenth (its
        # bed stays on the floor, dense all period: on this shared machine a full 50 Hz period of
        # it costs each code ten minutes), the bed starting with the cup's velocity at t = 0: from
        # rest the floor's jump to A ω sends a wave up the bed that leaves it with next to no
        # contacts for the first periods (0.03 per particle measured), not the dense state a
        for label, f, gamma, tr, span, moving in (("state e, 100 Hz Γ6", 100.0, 6.0, 1.0, 1.0, False),
                                                  ("state a, 50 Hz Γ0.8", 50.0, 0.8, 0.1, 0.1, True)):
            m = model(17048, rc_paper, 1, device=args.device, f=f, gamma=gamma)
            n = period(f) // (5 if q else 1)
            vz = m.drive.velocity(0.0) if moving else 0.0
            rows.append(compare(label, m, x, int(tr * n), int(span * n), int(span * n) // 10, args.reps, work, vz))
            _save(rows)
            if args.mesh_check and not moving:  # how much LIGGGHTS's rate owes to the cup's facets
                rows.append(compare(f"{label.split(',')[0]}, LIGGGHTS cup of {MESH_CHECK} facets", m, x, n, n,
                                    n // 10, args.reps, work, segments=MESH_CHECK))
                _save(rows)
        for n in (17048,) if q or args.skip_136k else (17048, 136384):
            rc = rc_paper * math.sqrt(n / 17048)
            m = replace(model(n, rc, 1, device=args.device), drive=Drive(0.0, 0.0))
            xl = lattice_positions(n, 1e-3, m.container, 1, spacing=1.0, jitter=0.0)
            steps = (100 if q else 500) * (1 if n == 17048 else 2) * 17048 // n  # 136k: a quarter
            rows.append(compare(f"resting lattice {n // 1000}k", m, xl, 300, steps, steps // 10, args.reps, work))
            _save(rows)
    return rows


def _save(what):
    """The results so far as JSON in the temporary folder (a run cut short keeps its numbers;
    ``--render`` re-writes the page from a finished run's)."""
    import json
    import tempfile
    path = Path(tempfile.gettempdir()) / "dem_throughput.json"
    path.write_text(json.dumps(what, indent=1, default=lambda v: v if isinstance(v, str) else float(v)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer steps, no 136k row")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--reps", type=int, default=2, help="repetitions of each code per scene")
    ap.add_argument("--skip-stages", action="store_true", help="only the comparison with LIGGGHTS")
    ap.add_argument("--mesh-check", action="store_true",
                    help=f"state e again with a {MESH_CHECK}-facet LIGGGHTS cup (the mesh's share of its cost)")
    ap.add_argument("--skip-136k", action="store_true", help="no 136k lattice in the comparison")
    ap.add_argument("--quick-stages", action="store_true", help="--quick for the stage and thread rows only")
    ap.add_argument("--render", help="re-write the page from the JSON a finished run saved (no measuring)")
    ap.add_argument("--bed", help="positions (.npz, key 'positions') of a settled bed to use instead of "
                                  "settling or the cache")
    ap.add_argument("--out", default=str(ROOT / "docs" / "performance_dem.md"))
    args = ap.parse_args()
    if args.render:
        import json
        d = json.loads(Path(args.render).read_text())
        args.bed_note = d["bed_note"]
        write_doc(Path(args.out), d["head"], d["vs"], d["rows"], d["expo"], args)
        return
    steps = 100 if args.quick else 400
    rows = []
    rc_paper = 0.036
    # the paper's scene: a settled bed
    m1 = model(17048, rc_paper, 1, device=args.device)
    t0 = time.perf_counter()
    cache = Path(os.environ.get("GRAINDAMP_CACHE", Path.home() / ".cache" / "graindamp")) / "beds"
    if args.bed:
        with np.load(args.bed) as f:
            x, rep = f["positions"], {"cached": args.bed}
        if x.shape != (17048, 3):
            sys.exit(f"--bed {args.bed}: {x.shape[0]} particles, the scene has 17048")
    else:
        x, rep = settled_bed(m1, 1, cache_dir=cache)
    print(f"settled bed: {time.perf_counter() - t0:.1f} s ({'cached' if rep.get('cached') else 'settled now'})")
    args.bed_note = (f"positions from `{Path(args.bed).name}` (--bed), a quiescent bed graindamp settled "
                     "(dem.packing.settle) in the paper's cup"
                     if args.bed else "graindamp's settled bed (dem.packing.settled_bed, seed 1)")
    head = stamp("bench/dem_throughput.py", exclude=("docs/performance_dem.md",))  # load at start
    vs = comparison(x, args, rc_paper)
    if args.skip_stages:
        write_doc(Path(args.out), head, vs, [], float("nan"), args)
        return
    if args.quick_stages:
        args.quick = True
        steps = 100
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
    _save({"head": head, "vs": vs, "rows": rows, "expo": expo, "bed_note": args.bed_note})
    write_doc(Path(args.out), head, vs, rows, expo, args)


def comparison_doc(vs):
    """The comparison section of the doc: the ratio table, the target, the same-state check."""
    out = ["## graindamp against LIGGGHTS 3.8, same scene, one core each", ""]
    if not any(r["L"] for r in vs):
        return out + ["`liggghts` was not on PATH when this page was made: no LIGGGHTS rows. graindamp alone:", "",
                      "| scene | N | steps timed | graindamp particle-steps/s | contacts/particle | mean KE (J) |",
                      "|---|---:|---:|---:|---:|---:|",
                      *(f"| {r['label']} | {r['N']} | {r['steps']} | {r['g_rate']:.3g} | "
                        f"{np.mean([g['contacts'] for g in r['g']]):.2f} | {np.mean([g['ke'] for g in r['g']]):.3g} |"
                        for r in vs), ""]
    reps = max(len(r["L"]) for r in vs)
    out += ["LIGGGHTS-PUBLIC 3.8.0 (the Debian package), `OMP_NUM_THREADS=1`, run from the deck "
            "`bench/_liggghts.py` writes; graindamp on its default one-thread path (fused steps). "
            f"Each code ran each scene {reps} times, alternating (graindamp, LIGGGHTS, LIGGGHTS, graindamp, ...); "
            "rates are medians, ratios are per repetition pair (the pair ran one after the other). "
            "Contacts/particle is the mean number of particle–particle contacts per particle over the "
            "measured period; KE the mean translational kinetic energy of the bed (lab frame), both sampled "
            "at the same ten steps in both codes. The scenes: the settled 17,048-ball bed of the paper "
            "(2 mm steel, 557 g) in its closed PMMA cup (Φ72 × 37.5 mm), dt 1e-6 s, unsoftened contacts; "
            "state e timed over one drive period after one, from rest; state a over a tenth of a period after "
            "a tenth, the bed starting with the cup's velocity (from rest, the floor's jump to Aω breaks "
            "the contacts up for the first periods); "
            "the resting touching HCP lattices (no drive, cup widened to keep the bed height) over the "
            "steps given after 300 warm-up steps.", "",
            "| scene | N | steps timed | graindamp p-steps/s | LIGGGHTS p-steps/s | graindamp / LIGGGHTS per pair "
            "| median ratio | contacts/particle graindamp / LIGGGHTS | mean KE (J) graindamp / LIGGGHTS |",
            "|---|---:|---:|---:|---:|---|---:|---|---|"]
    off = []
    for r in vs:
        gc, lc = np.mean([g["contacts"] for g in r["g"]]), np.mean([x["contacts"] for x in r["L"]])
        gk, lk = np.mean([g["ke"] for g in r["g"]]), np.mean([x["ke"] for x in r["L"]])
        out.append(f"| {r['label']} | {r['N']} | {r['steps']} | {r['g_rate']:.3g} | {r['L_rate']:.3g} | "
                   f"{', '.join(f'{q:.2f}' for q in r['ratios'])} | {r['g_rate'] / r['L_rate']:.2f} | "
                   f"{gc:.3g} / {lc:.3g} | {gk:.3g} / {lk:.3g} |")
        for what, a, b in (("contacts per particle", gc, lc), ("mean kinetic energy", gk, lk)):
            if not 0.8 <= a / b <= 1.25:
                off.append(f"{r['label']}: {what} {a:.3g} (graindamp) against {b:.3g} (LIGGGHTS)")
    shaken = [r for r in vs if r["label"].startswith("state") and "facets" not in r["label"]]
    met = [r["label"] for r in shaken if r["g_rate"] / r["L_rate"] >= 2.0]
    out += [""] if not shaken else ["", "**Target (issue 19): graindamp ≥ 2x LIGGGHTS per core on state e and state a.** As measured here: "
            + ("met on both." if len(met) == len(shaken) else
               f"not met ({'met on ' + ', '.join(met) if met else 'met on neither'}; median ratios "
               + ", ".join(f"{r['label']} {r['g_rate'] / r['L_rate']:.2f}x" for r in shaken) + ").")
            + "".join(f" With the coarser cup ({r['label']}) the ratio is {r['g_rate'] / r['L_rate']:.2f}x: "
                      "part of the state e margin is LIGGGHTS's mesh, not graindamp."
                      for r in vs if "facets" in r["label"] and r["L"]), ""]
    out += ["Same scene? " + ("The two codes differ by more than 20 % on: " + "; ".join(off) + ". "
                              if off else "Contacts per particle and kinetic energy agree within 20 % on every scene. ")
            + "Known differences in the setup: LIGGGHTS's container is an STL mesh (cylinder of "
            f"{L.SEGMENTS} facets straddling the inner radius by ±{L.ring_radius(0.036, L.SEGMENTS) - 0.036:.1e} m "
            "at the paper's cup; bottom and lid triangulated in rings that coarsen inwards) "
            "moved by `fix move/mesh wiggle`, graindamp's an exact cylinder and planes; LIGGGHTS's rolling "
            "friction `cdt` acts on the relative spin with the reduced radius and the elastic normal force, "
            "graindamp's (EDEM type A) on each body's own spin; LIGGGHTS is given the restitution whose "
            "EDEM damping ratio equals graindamp's calibrated one, and `limitForce on`, so both clip the "
            "normal force at zero (a ball dropped on the floor and two balls meeting head-on rebound at the "
            "same speeds in both to within 0.05 %, `tests/dem/test_liggghts_deck.py`). A shaken bed is chaotic: the two runs "
            "agree in their statistics, not ball by ball. LIGGGHTS's cost depends on the mesh: the finer "
            "the cylinder, the more triangles each ball by the wall is tested against. The facets here "
            "were chosen for a wall within a fraction of the settled bed's 0.6 µm resting overlaps. "
            + (f"The row with a {MESH_CHECK}-facet cup (sag ±{L.ring_radius(0.036, MESH_CHECK) - 0.036:.1e} m, "
               "`--mesh-check`) times LIGGGHTS on state e with a coarser wall. " if any("facets" in r["label"] for r in vs)
               else "No coarser cup was timed (`--mesh-check` does). ")
            + "With 180 facets on the radius (5.5 µm sag) the wall pushed "
            "the settled bed's outer balls inwards and state a's contacts fell to 0.24 per particle "
            "against graindamp's 2.16 (a check run while building this page). A coarser cup would make "
            "LIGGGHTS faster and its bed different.", ""]
    return out


def dense_cost(rows, vs):
    """Where a particle-step of the dense 17k lattice goes, in ns, from the one-thread stage split."""
    r = next((r for r in rows if r["label"] == "resting lattice, dt 1e-6" and r["N"] == 17048), None)
    if r is None:
        return []
    ns = 1e9 / r["rate"]
    out = [f"Where a particle-step of the dense bed goes (17k lattice, one thread, per-step kernels): "
           f"{ns:.0f} ns, of which the pair kernel {r['forces'] * ns:.0f} ns "
           f"({r['forces'] * ns / r['pairs']:.0f} ns per listed pair at {r['pairs']:.2f} listed pairs and "
           f"{r['contacts']:.2f} contacts per particle), the particle kernel {r['integration'] * ns:.0f} ns, "
           f"neighbour rebuilds {r['neighbours'] * ns:.0f} ns and Python {r['other'] * ns:.0f} ns. "
           "So the contact law at ~40 ns per contact (issue 19's estimate) is not where most of it goes: "
           "the pair kernel runs over every listed pair, touching or not, and the particle kernel "
           "(wall contacts, gathering each particle's pair forces through the second-body index, "
           f"the kicks and drift, the ledger) costs {r['integration'] / r['forces']:.2f}x the pair kernel."]
    lat = next((v for v in vs if v["label"] == "resting lattice 17k" and v["L"]), None)
    if lat:
        out[0] += (f" LIGGGHTS takes {1e9 / lat['L_rate']:.0f} ns per particle-step on the same lattice "
                   f"(fused graindamp path: {1e9 / lat['g_rate']:.0f} ns).")
    return out + [""]


def write_doc(path, head, vs, rows, expo, args):
    mode = (", --quick" if args.quick and not args.quick_stages else
            ", the stage and thread rows with --quick-stages (fewer steps, no 136k row)" if args.quick_stages else "")
    if args.skip_136k and not args.quick:
        mode += ", --skip-136k (no 136k lattice in the comparison)"
    lines = ["# DEM throughput", "", f"{head} Device `{args.device}`, warp {wp.config.version}{mode}. "
             f"The bed: {args.bed_note}. Absolute rates on this shared machine are noisy; "
             "ratios within one run are what counts.", ""]
    lines += comparison_doc(vs)
    if not rows:
        path.write_text("\n".join(lines))
        print(f"wrote {path}")
        return
    lines += ["## graindamp's stages, threads and growth with N", "", "The state e scene (one period after "
              "one) and resting lattices, graindamp only.", "",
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
    lines += ["", f"Time per step grows as N^{expo:.3f} over the lattice rows (1.0 is linear).", ""]
    lines += dense_cost(rows, vs)
    lines += ["",
              "Stages: *forces* is the pair kernel (contact law for every pair of the Verlet list); "
              "*integration + walls* is the particle kernel (wall contacts, gathering the pair forces, "
              "velocity-Verlet kicks and drift, the energy ledger); *neighbours* is every kernel of the "
              "Verlet-list rebuilds (cell sort, re-ordering, pair search, history transfer); *other* is "
              "Python-side overhead. The one-thread rows run the per-step kernels so that the stages can "
              "be timed apart; by default a one-thread run takes its plain steps in one fused kernel (the "
              "same bits, less launch overhead: `bench/dem_overhead.py`, docs/performance_overhead.md).", "",
              "Threads split each kernel launch into ranges run at once; `dem.threads` stays 1 by default. "
              "The thread and two-process rows need a second idle core: read them against the load in the "
              "header (on a machine whose other core is busy, two threads cannot pay).", ""]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()

"""How many drive periods the paper's five states need to become steady, with and without bed
compaction (dem.compaction, dem/packing.py "Compaction"); writes docs/compaction.md.

Each point (state, compaction) runs the state's own case file at the fast preset, physics
["dem"], with ``drive.transient_periods = "auto"`` up to ``--cap`` periods: the transient loop of
coupling.stages.dem.run_dem (coupling.analysis.steady.SteadyMonitor, fed each period's ledger
input work and stored energy), without the analysis window, which this question does not need.
The period at which the monitor first calls the transient over is the point's answer; a point
that reaches its cap is "not steady within the cap" with the last test's numbers.

The runs are long (the 17 048-ball bed costs 10-50 CPU-s a period), so every point resumes: its
per-period books go to out/compaction/<state>_<compaction>.json after each period, with a
checkpoint of the simulation (sim.state()) beside it, and a re-run continues where it stopped;
a finished point is reused as it is. Results measured are committed to bench/results/compaction/
(copy them there with --commit-results) and read from there too, so a later session resumes from
committed state: finished points are kept, and an unfinished one is run again from its start (its
checkpoint, megabytes for the paper's bed, stays in out/). A compacted bed that did not come to
rest, which the bed cache does not keep, is kept in out/compaction/beds for the other points. Points not run are listed in the doc with the cost per period measured on
another point of the same bed, and the cost of running them to the cap.

    python bench/compaction.py --points a:taps a:none b:taps --cap 33   # measure these
    python bench/compaction.py                                          # only write the doc
"""

from __future__ import annotations

import argparse
import json
import pickle
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from bench._provenance import stamp  # noqa: E402

STATES = {
    "a": "state_a_solid_like", "b": "state_b_micro_vibration", "c": "state_c_intermediate",
    "d": "state_d_strong", "e": "state_e_gas_like",
}
COMPACTIONS = ("none", "taps")
PAPER_COUNT = 17048
# beds: the paper's, and a smaller one of the same depth (mass and cup area scaled by the count)
BEDS = {"17k": 1.0, "2k": 2000 / PAPER_COUNT}
OUT = ROOT / "out" / "compaction"
RESULTS = ROOT / "bench" / "results" / "compaction"
DOC = ROOT / "docs" / "compaction.md"


def point_name(state: str, compaction: str, bed: str = "17k") -> str:
    return f"{state}_{compaction}" + ("" if bed == "17k" else f"_{bed}")


def load_point(state: str, compaction: str, bed: str = "17k") -> dict | None:
    """A point's books: out/compaction first (the newest), else bench/results/compaction."""
    for where in (OUT, RESULTS):
        p = where / f"{point_name(state, compaction, bed)}.json"
        if p.exists():
            return json.loads(p.read_text())
    return None


def case_for(state: str, compaction: str, cap: int, threads: int, bed: str = "17k"):
    from coupling.case import load_case

    f = BEDS[bed]
    scaled = [] if f == 1.0 else [f"particles.total_mass={0.557 * f!r}", f"container.inner_diameter={72e-3 * f**0.5!r}"]
    return load_case(ROOT / "cases" / f"{STATES[state]}.toml", scaled + [
        "case.fidelity=fast", 'case.physics=["dem"]', 'drive.transient_periods="auto"',
        f"convergence.max_transient_periods={cap}", f"dem.compaction={json.dumps(compaction)}",
        f"dem.threads={threads}"])


def bench_bed(model, case):
    """The case's bed (dem.packing.settled_bed); one that did not come to rest, which the bed
    cache does not keep, is kept under out/compaction/beds for the other points of this bed,
    its report saying so (``quiescent`` false)."""
    from dem.packing import bed_key, settled_bed

    from coupling.stages.dem import cache_dir, compaction as compaction_of

    kw = dict(tolerance=case.dem.settle_tolerance, max_time=case.dem.settle_time, compaction=compaction_of(case))
    store = OUT / "beds" / f"{bed_key(model, case.seed, **kw)}.npz"
    if store.exists():
        with np.load(store, allow_pickle=False) as f:
            return f["positions"], {**json.loads(str(f["report"])), "cached": str(store)}
    positions, report = settled_bed(model, case.seed, cache_dir=cache_dir(), **kw)
    if not report.get("quiescent"):
        store.parent.mkdir(parents=True, exist_ok=True)
        np.savez(store, positions=positions, report=json.dumps(report))
    return positions, report


def run_point(state: str, compaction: str, cap: int, threads: int, bed: str = "17k") -> dict:
    """Run (or continue) one point to steady or its cap; returns its record."""
    from dem.ledger import INPUT_WORK
    from dem.packing import bed_metrics
    from dem.simulation import Simulation

    from coupling.analysis.steady import SteadyMonitor
    from coupling.stages.dem import _stored, build, step_plan

    OUT.mkdir(parents=True, exist_ok=True)
    name = point_name(state, compaction, bed)
    rec_path, ck_path = OUT / f"{name}.json", OUT / f"{name}.ckpt.pkl"
    record = load_point(state, compaction, bed) or {}
    if record.get("done") and record.get("cap", 0) >= cap:
        return record
    case = case_for(state, compaction, cap, threads, bed)
    plan = step_plan(case)
    model, _ = build(case, plan.time_step)
    resume = ck_path.exists() and bool(record.get("work"))
    if resume:
        with open(ck_path, "rb") as f:
            saved = pickle.load(f)
        positions = saved["sim"]["arrays"]["x"]  # restore() replaces it; the bed is not needed again
    else:
        c0 = time.process_time()
        positions, settle = bench_bed(model, case)
        bed_cpu = time.process_time() - c0
        record = {"state": state, "case": STATES[state], "compaction": compaction, "bed": bed, "count": model.count,
                  "inner_diameter": case.container.inner_diameter,
                  "frequency": case.drive.frequency, "gamma": case.drive.gamma, "time_step": plan.time_step,
                  "bed_state": {**bed_metrics(model, positions), "cpu_when_made": None if settle.get("cached") else bed_cpu,
                                "settle": settle},
                  "work": [], "stored": [], "com_height": [], "cpu": [], "tests": []}
    record.update(cap=cap, done=False)
    if isinstance(record.get("bed"), dict):  # records written before there were two beds
        record["bed_state"], record["bed"] = record["bed"], "17k"
    monitor = SteadyMonitor(case.drive.period, case.convergence.tolerance, case.convergence.stored_tolerance,
                            case.convergence.drift_tolerance)
    sim = Simulation(model, positions)
    if resume:
        sim.restore(saved["sim"])
        for w, e in zip(saved["work_cumulative"], saved["stored_cumulative"]):
            monitor.add_transient(w, e)
    spp = plan.steps_per_period
    while len(record["work"]) < cap and not monitor.transient_over:
        t0 = time.process_time()
        sim.run(spp - 1)
        sim.step(record=True)
        s = sim.sample()
        monitor.add_transient(float(s.ledger[INPUT_WORK]), _stored(s))
        record["work"].append(float(s.ledger[INPUT_WORK]))
        record["stored"].append(_stored(s))
        record["com_height"].append(bed_metrics(model, s.x)["com_height"] - s.container_z)
        record["cpu"].append(time.process_time() - t0)
        record["tests"].append(monitor.last_test)
        with open(ck_path.with_suffix(".tmp"), "wb") as f:
            pickle.dump({"sim": sim.state(), "work_cumulative": monitor.work_cumulative,
                         "stored_cumulative": monitor.stored}, f)
        ck_path.with_suffix(".tmp").replace(ck_path)
        _write(rec_path, record)
        print(f"{name}: period {len(record['work'])}, {record['cpu'][-1]:.1f} CPU-s, "
              f"test: {monitor.last_test['problem'] or 'passed'}", flush=True)
    record["periods"] = len(record["work"])  # periods driven, as run_dem counts them
    record["steady"] = bool(monitor.transient_over)
    record["multiple"] = int(monitor.multiple)
    record["done"] = True
    _write(rec_path, record)
    ck_path.unlink(missing_ok=True)
    return record


def _write(path: Path, record: dict) -> None:
    tmp = path.with_suffix(".tmp.json")
    tmp.write_text(json.dumps(record, indent=1))
    tmp.replace(path)


def _state_of(rec: dict) -> dict:
    return rec.get("bed_state") or rec.get("bed")  # records of the first runs kept it as "bed"


def _cost_per_period(rec: dict | None) -> float | None:
    """Mean CPU-s of a period, the first (which starts the drive) left out."""
    if not rec or len(rec.get("cpu", [])) < 2:
        return None
    return sum(rec["cpu"][1:]) / (len(rec["cpu"]) - 1)


def _row(bed: str, state: str, compaction: str, rec: dict | None, small: dict | None, ratio: float) -> str:
    label = f"{bed} | {state} ({STATES[state].split('_', 2)[-1].replace('_', ' ')})"
    if rec is None or not rec.get("work"):
        per = _cost_per_period(small)
        if per and bed == "17k":
            scaled = per * ratio
            est = (f"not run: {per:.1f} CPU-s a period measured on the 2k bed; × {ratio:.1f} (the 17k/2k ratio "
                   f"measured on state a) ≈ {scaled:.0f} CPU-s a period, the cap of 33 periods ≈ "
                   f"{33 * scaled / 60:.0f} CPU-min (an estimate)")
        else:
            est = "not run"
        return f"| {label} | {compaction} | not run | | | | {est} |"
    w = rec["work"]  # cumulative input work at each period end
    periods = len(w)
    per_cpu = _cost_per_period(rec) or float("nan")
    last = rec["tests"][-1] or {}
    dz = (rec["com_height"][-1] - rec["com_height"][0]) * 1e6
    tail = w[-min(len(w), 9):]  # the last 8 periods
    w_in = (tail[-1] - tail[0]) / max(len(tail) - 1, 1)
    if rec.get("done"):
        verdict = f"**{periods}**" if rec.get("steady") else f"not steady within {periods}"
    else:
        verdict = f"not yet steady after {periods} (run stopped before its cap of {rec.get('cap')})"
    stored = last.get("stored_ratio", float("nan"))
    drift = last.get("drift", float("nan"))
    return (f"| {label} | {compaction} | {verdict} | {1e6 * w_in:.3g} | {100 * stored:+.1f} % / {100 * drift:+.1f} % "
            f"| {dz:+.0f} | {per_cpu:.1f} CPU-s a period |")


def _bed_text(bed: str, rec: dict) -> str:
    st = _state_of(rec)
    b = st["settle"].get("compaction")
    if not b:
        return ""
    made = st.get("cpu_when_made")
    return (f"- **{bed}** ({rec['count']} balls, cup Φ{1e3 * rec.get('inner_diameter', 72e-3):.1f} mm): centre of mass "
            f"{1e3 * b['before']['com_height']:.3f} → {1e3 * b['after']['com_height']:.3f} mm "
            f"({1e6 * b['com_drop']:.0f} µm lower), packing fraction from it {b['before']['packing_fraction']:.4f} → "
            f"{b['after']['packing_fraction']:.4f}; {b['cpu_taps']:.0f} CPU-s of taps and {b['cpu_settle']:.0f} CPU-s "
            f"of the second settle (its stiff phase {1e3 * st['settle']['stiff']['time']:.0f} ms of bed time)"
            + (f", {made:.0f} CPU-s in all (the first settle, or its loading from the cache, included)" if made else "") + "; "
            + ("at rest, so cached" if st["settle"].get("quiescent") else
               f"**not at rest** at the end of the second settle ({st['settle']['stiff']['ke_ratio']:.2g} m g d per ball, "
               "tolerance 1e-5), so not cached: every run that asks for it compacts again") + ".")


def write_doc() -> None:
    recs = {(b, s, c): load_point(s, c, b) for b in BEDS for s in STATES for c in COMPACTIONS}
    lines = [
        "# Periods to steady state, with and without bed compaction",
        "",
        stamp("bench/compaction.py", exclude=("docs/compaction.md",)),
        "",
        "Each of the paper's five states (`cases/state_*.toml`, seed 1) at the fast preset, physics `[\"dem\"]`,",
        "`drive.transient_periods = \"auto\"`: the periods until `coupling.analysis.steady` ends the transient",
        "(|ΔE_stored|/W_in ≤ 0.05 and no drift of the block-mean input power over the last 2K blocks), without",
        "and with `dem.compaction = \"taps\"` (30 annealed taps, Γ 3 → 0.4 at 50 Hz, then a second settle:",
        "docs/physics.md, bed preparation). The cap is `convergence.max_transient_periods`. Beds: **17k**, the",
        "paper's (17 048 balls of 2 mm in the Φ72 mm cup); **2k**, 2000 balls in a cup of the same bed depth",
        "(mass and cup area scaled by 2000/17 048: Φ24.7 mm), where the paper's bed was too dear for this",
        "machine. \"Last test\" is the transient test at the last period: stored-energy change over input work,",
        "and drift of the block-mean power between the halves.",
        "",
        "| bed | state | compaction | periods to steady | W_in per period over the last 8, µJ | last test: ΔE/W / drift | CoM change over the run, µm | cost |",
        "|---|---|---|---|---|---|---|---|",
    ]
    big, small = _cost_per_period(recs[("17k", "a", "taps")]), _cost_per_period(recs[("2k", "a", "taps")])
    ratio = big / small if big and small else PAPER_COUNT / 2000
    for b in BEDS:
        for s in STATES:
            for c in COMPACTIONS:
                lines.append(_row(b, s, c, recs[(b, s, c)], recs.get(("2k", s, c)), ratio))
    lines += ["", "CPU seconds are process time of one thread on a 2-core machine shared with other work. The 17k",
              "bed without compaction in state a was measured in an earlier session (issue 13): after 40 periods",
              "the input work was 10-11 µJ a period while the stored energy fell 6-11 µJ a period and the centre",
              "of mass had dropped 174 µm, so its transient test never passed.", ""]
    lines += ["The centre of mass is taken at period ends (the container at z = 0, moving up); in the states that",
              "lift off (c, d, e) its change also holds the bed's launch, not only compaction.", ""]
    compare = []
    for b in BEDS:
        for s in STATES:
            n, t = recs[(b, s, "none")], recs[(b, s, "taps")]
            if not (n and t and n.get("done") and t.get("done")):
                continue
            name = f"{b} bed, state {s}"
            if n["steady"] and t["steady"]:
                compare.append(f"- {name}: steady after {t['periods']} periods compacted, {n['periods']} without.")
            elif t["steady"] or n["steady"]:
                yes, no = ("compacted", "without") if t["steady"] else ("without", "compacted")
                k = (t if t["steady"] else n)["periods"]
                compare.append(f"- {name}: steady after {k} periods {yes}, not within {(n if t['steady'] else t)['periods']} {no}.")
            else:
                r = lambda x: 100 * abs(x["tests"][-1]["stored_ratio"])
                compare.append(f"- {name}: steady neither way within {t['periods']} periods; |ΔE|/W_in over the last tested "
                               f"span {r(t):.1f} % compacted, {r(n):.1f} % without (tolerance 5 %).")
    if compare:
        lines += ["## With and without, state by state", "", *compare, ""]
    beds = [(b, next((r for (bb, _, c), r in recs.items() if bb == b and c == "taps" and r), None)) for b in BEDS]
    texts = [t for t in (_bed_text(b, r) for b, r in beds if r) if t]
    if texts:
        lines += ["## The compacted beds", "", "One per bed and preset: the five states share it (the bed key holds no "
                  "drive). The packing fraction is that of a level bed with the same centre of mass, a relative "
                  "measure: beds start from a jittered close-packed lattice (dem.packing), so the settled 17k bed is "
                  "partly ordered and its figure exceeds random close packing.", "", *texts, ""]
    DOC.write_text("\n".join(lines))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", nargs="*", default=[], help="STATE:COMPACTION, e.g. a:taps a:none")
    ap.add_argument("--cap", type=int, default=33, help="convergence.max_transient_periods (≥ 33)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--bed", choices=sorted(BEDS), default="17k",
                    help="17k: the paper's bed; 2k: 2000 balls in a cup of the same bed depth")
    ap.add_argument("--commit-results", action="store_true", help="copy finished points to bench/results/compaction")
    args = ap.parse_args(argv)
    for p in args.points:
        s, c = p.split(":")
        run_point(s, c, args.cap, args.threads, args.bed)
        try:
            write_doc()
        except Exception as exc:  # a table that cannot be written yet must not stop the measurements
            print(f"docs/compaction.md not written: {exc!r}", flush=True)
    if args.commit_results:
        RESULTS.mkdir(parents=True, exist_ok=True)
        for f in OUT.glob("*.json"):
            if not f.name.endswith(".tmp.json"):
                (RESULTS / f.name).write_text(f.read_text())
    write_doc()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
